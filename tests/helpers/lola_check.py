#!/usr/bin/python3
"""The independent check of our LoLA packets: Python's msgpack (Debian's python3-msgpack, not
msgpack-c) against LoLA's layout as the teams' open code gives it.

    lola_check.py SENSORS_IN COMMANDS_OUT
    lola_check.py --client SOCKET


Reads a sensor packet fb_lola encoded (every value i-th of its array set to BASE + i / 100 by the
test, BASE the key's place in the table below), checks its keys, lengths, types and order, and
writes a command packet of its own for fb_lola to decode. Exit 0 when all holds; else one line.

--client: a LoLA client of its own on fb-sim --lola's socket (a stream: msgpack's Unpacker cuts
the packets out of it). It checks each sensor packet's layout, that the standing Nao's joints
are in LoLA's order (StandInit's signature: each shoulder pitch ~1.4, the left shoulder's roll
and the right elbow's positive, their mirrors negative, both knees ~0.7), and the reverse: it
commands the standing posture with LShoulderPitch at 0 (the arm forward), and the simulated left
arm must go there while the right one stays down. Exit 0 when all holds; else one line.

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


def check_layout(m, what):
    if not isinstance(m, dict) or sorted(m) != sorted(k for k, _ in SENSORS):
        fail(f"{what}: keys {sorted(m) if isinstance(m, dict) else m!r} are not LoLA's")
    for key, n in SENSORS:
        if not isinstance(m[key], list) or len(m[key]) != n:
            fail(f"{what}: {key}: expected an array of {n}")


STAND = [0.0, 0.0, 1.40, 0.25, -1.20, -0.50, 0.0, 0.0, 0.0, -0.45, 0.70, -0.35, 0.0, 0.0, -0.45,
         0.70, -0.35, 0.0, 1.40, -0.25, 1.20, 0.50, 0.0, 0.0, 0.0]


def client(path):
    import socket
    import time
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    for _ in range(300):  # fb-sim may not serve yet
        try:
            sock.connect(path)
            break
        except OSError:
            time.sleep(0.01)
    else:
        fail(f"no LoLA at {path}")
    sock.settimeout(10)
    unpacker = msgpack.Unpacker(raw=False)
    pos = {j: i for i, j in enumerate(JOINTS)}
    command = list(STAND)
    command[pos["LShoulderPitch"]] = 0.0
    cmd = {k: [0.0] * n for k, n in COMMANDS}
    cmd["Position"], cmd["Stiffness"], cmd["Sonar"] = command, [1.0] * 25, [True, True]
    packets, first = 0, None
    while packets < 250:  # 3 s of cycles
        data = sock.recv(65536)
        if not data:
            fail("fb-sim closed the socket")
        unpacker.feed(data)
        for m in unpacker:
            packets += 1
            check_layout(m, f"packet {packets}")
            if first is None:
                first = m["Position"]
            sock.sendall(msgpack.packb(cmd, use_single_float=True))
    q = first
    signature = [("LShoulderPitch", 1.4, 0.15), ("RShoulderPitch", 1.4, 0.15),
                 ("LKneePitch", 0.7, 0.15), ("RKneePitch", 0.7, 0.15)]
    for j, want, tol in signature:
        if abs(q[pos[j]] - want) > tol:
            fail(f"standing, {j} (Position[{pos[j]}]) = {q[pos[j]]:.3f}, expected ~{want}")
    for j, sign in [("LShoulderRoll", 1), ("RShoulderRoll", -1), ("LElbowRoll", -1),
                    ("RElbowRoll", 1)]:
        if q[pos[j]] * sign <= 0:
            fail(f"standing, {j} (Position[{pos[j]}]) = {q[pos[j]]:.3f}: the wrong sign")
    last = m["Position"]
    if abs(last[pos["LShoulderPitch"]]) > 0.2 or abs(last[pos["RShoulderPitch"]] - 1.4) > 0.15:
        fail(f"commanded LShoulderPitch 0: it is {last[pos['LShoulderPitch']]:.3f}, "
             f"RShoulderPitch {last[pos['RShoulderPitch']]:.3f} (expected 0 and ~1.4)")
    print(f"lola_check.py: ok, {packets} packets")


def main():
    if sys.argv[1] == "--client":
        return client(sys.argv[2])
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
