#!/usr/bin/python3
"""The independent check of our LoLA packets: Python's msgpack (Debian's python3-msgpack, not
msgpack-c) against LoLA's layout as the teams' open code gives it.

    lola_check.py SENSORS_IN COMMANDS_OUT

Reads a sensor packet fb_lola encoded (every value i-th of its array set to BASE + i / 100 by the
test, BASE the key's place in the table below), checks its keys, lengths, types and order, and
writes a command packet of its own for fb_lola to decode. Exit 0 when all holds; else one line.

Sources of the layout:
- keys, lengths and joint order: ros-sports/nao_lola, nao_lola_client/include/nao_lola_client/
  lola_enums.hpp ("exactly as defined (and in the same order) as what's provided in 'Lola
  RoboCupper Official Documentation.pdf'") and its test_msgpack_parser.cpp (the sensor map:
  Status, Stiffness, Accelerometer, Battery, Current, Touch, FSR, Angles, Position, Sonar,
  Gyroscope, Temperature, RobotConfig);
- command keys: the same package's msgpack_packer.cpp (Position, Stiffness, Chest, LEar, REar,
  LEye, REye, LFoot, RFoot, Skull, Sonar);
- floats travel as float32 (the HULKs' LoLA backend reads f32; B-Human's NaoProvider floats).
"""
import struct
import sys

import msgpack

JOINTS = ["HeadYaw", "HeadPitch", "LShoulderPitch", "LShoulderRoll", "LElbowYaw", "LElbowRoll",
          "LWristYaw", "LHipYawPitch", "LHipRoll", "LHipPitch", "LKneePitch", "LAnklePitch",
          "LAnkleRoll", "RHipRoll", "RHipPitch", "RKneePitch", "RAnklePitch", "RAnkleRoll",
          "RShoulderPitch", "RShoulderRoll", "RElbowYaw", "RElbowRoll", "RWristYaw", "LHand",
          "RHand"]
SENSORS = [("Position", 25), ("Stiffness", 25), ("Current", 25), ("Temperature", 25),
           ("Status", 25), ("Accelerometer", 3), ("Gyroscope", 3), ("Angles", 2), ("FSR", 8),
           ("Touch", 14), ("Sonar", 2), ("Battery", 4), ("RobotConfig", 4)]
COMMANDS = [("Position", 25), ("Stiffness", 25), ("Chest", 3), ("LEar", 10), ("REar", 10),
            ("LEye", 24), ("REye", 24), ("LFoot", 3), ("RFoot", 3), ("Skull", 12), ("Sonar", 2)]


def fail(msg):
    print(f"lola_check.py: {msg}")
    sys.exit(1)


def f32(x):
    return struct.unpack("f", struct.pack("f", x))[0]


def main():
    raw = open(sys.argv[1], "rb").read()
    # strict_map_key off: LoLA's keys are strings anyway; raw=False decodes them as str.
    m = msgpack.unpackb(raw, raw=False)
    if not isinstance(m, dict):
        fail("the sensor packet is not a map")
    if sorted(m) != sorted(k for k, _ in SENSORS):
        fail(f"keys {sorted(m)} are not LoLA's {sorted(k for k, _ in SENSORS)}")
    if len(JOINTS) != 25:
        fail("the joint table is wrong")
    for base, (key, n) in enumerate(SENSORS):
        v = m[key]
        if not isinstance(v, list) or len(v) != n:
            fail(f"{key}: expected an array of {n}, got {v!r}")
        for i, x in enumerate(v):
            if key == "RobotConfig":
                want = f"id{i}"
                ok = x == want
            elif key == "Status":
                want = base * 100 + i
                ok = isinstance(x, int) and x == want
            else:
                want = f32(base + i / 100)
                ok = isinstance(x, float) and x == want
            if not ok:
                name = JOINTS[i] if n == 25 else str(i)
                fail(f"{key}[{name}] = {x!r}, expected {want!r}")
    # The raw bytes use float32 (0xca), as the robot's do.
    if b"\xca" not in raw or b"\xcb" in raw:
        fail("numbers are not all float32")
    cmd = {}
    for base, (key, n) in enumerate(COMMANDS):
        if key == "Sonar":
            cmd[key] = [True, False]
        else:
            cmd[key] = [f32(base + i / 100) for i in range(n)]
    open(sys.argv[2], "wb").write(msgpack.packb(cmd, use_single_float=True))
    print("lola_check.py: ok")


main()
