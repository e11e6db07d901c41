"""followball.nao: the C++ ground gate (fb/nao/ball_gate.hpp) for perception in Python, and the
Python BallPerception example, which with it refuses and finds the same balls as the C++ one
(the same frame and joints given to both processes)."""
import math
import os
import subprocess

import numpy as np
import pytest

import followball
from conftest import BIN, ROOT, fbctl, py_env
from followball import nao

FX_V3 = 320 / math.tan(math.radians(47.8) / 2)  # the V3 top camera at 640x480, px


def test_the_gate_refuses_a_ball_above_the_horizon_and_of_the_wrong_size():
    up = nao.BallGate(pitch=-0.4)  # the top camera looking up: its centre sees the wall
    assert up.check(0.0, 0.0, 300) == "above_horizon"
    assert up.ground(0.0, 0.0) is None
    down = nao.BallGate(pitch=0.4, imu=(0.0, 0.0))
    gx, gy = down.ground(0.0, 0.0)
    assert 0.5 < gx < 2.0 and abs(gy) < 1e-9, (gx, gy)
    assert down.ground(0.0, 0.9)[0] < gx, "lower in the image is nearer"
    disc = math.pi * (FX_V3 * nao.BALL_RADIUS / gx) ** 2  # what a ball there shows, about
    assert down.check(0.0, 0.0, round(disc)) is None
    assert down.check(0.0, 0.0, 3) == "too_small"
    assert down.check(0.0, 0.0, round(10 * disc)) == "too_large"  # the margin allows a nearer one
    assert down.check(0.0, 0.0, 3, at_border=True) in (None, "too_small")
    left = nao.BallGate(pitch=0.4, yaw=0.5).ground(0.0, 0.0)
    assert abs(math.atan2(left[1], left[0]) - 0.5) < 0.05, "the head's yaw turns the bearing"
    tilted = nao.BallGate(pitch=0.4, imu=(0.0, 0.1)).ground(0.0, 0.0)
    assert tilted[0] < gx, "a torso leaning forward looks nearer"


@pytest.mark.parametrize("kw, said", [
    ({"camera": "left"}, "camera 'left': expected top or bottom"),
    ({"model": "v5"}, "model 'v5': expected v3, v4 or v6"),
    ({"width": 0}, "image 0x480: expected positive sizes"),
    ({"pitch": float("nan")}, "expected finite angles")])
def test_a_bad_gate_argument_is_named(kw, said):
    with pytest.raises(followball.InvalidArgument, match=said.replace("(", r"\(")):
        nao.BallGate(**kw)


def frame(bb, radius):
    """A grey field with an orange disc of `radius` px at the image's centre, 640x480 BGR."""
    with bb.loan("Camera/image", (480, 640, 3), format="bgr8") as img:
        img[:] = (90, 90, 90)
        yy, xx = np.mgrid[0:480, 0:640]
        img[(xx - 319.5) ** 2 + (yy - 239.5) ** 2 <= radius * radius] = (0, 110, 255)


def after_steps(bb, names, k=3):
    """Waits until each component has finished k more steps (its ./ms written k times)."""
    subs = {n: bb.subscribe(f"{n}/ms", on="write") for n in names}
    start = {n: bb.sample(f"{n}/ms").seq for n in names}
    for n, s in subs.items():
        while bb.sample(f"{n}/ms").seq < start[n] + k:
            assert s.wait(10), f"{n} steps"


def test_the_python_ballperception_refuses_and_finds_what_the_cpp_one_does(fbd):
    bb = fbd.bb
    for k, v in (("Camera/model", "v3"), ("Camera/active", "top"), ("HeadYaw/position", 0.0),
                 ("HeadPitch/position", -0.4), ("IMU/angles", [0.0, 0.0])):
        bb.set(k, v)
    gx, _ = nao.BallGate(pitch=0.4).ground(0.0, 0.0)
    frame(bb, FX_V3 * nao.BALL_RADIUS / gx)
    procs = [subprocess.Popen([os.path.join(BIN, "fb-ballperception"), "-b", fbd.name]),
             subprocess.Popen([os.path.join(ROOT, "examples/python/ball_perception.py"), "-b",
                               fbd.name, "--name", "PyBall"], env=py_env())]
    names = ("BallPerception", "PyBall")
    try:
        for n in names:
            fbctl(fbd.name, "wait", f"{n}/state", "--until", "== inactive", "--timeout", "30")
            followball.activate(bb, n)
        after_steps(bb, names)
        for n in names:  # looking up, the ball at the centre is on the wall
            assert not bb.get(f"{n}/seen"), n
            assert bb.get(f"{n}/rejected/horizon") >= 1, n
        assert bb.get("PyBall/rejected/horizon") == bb.get("BallPerception/rejected/horizon")
        bb.set("HeadPitch/position", 0.4)
        after_steps(bb, names)
        for n in names:  # looking down, it is a ball of the right size on the ground
            assert bb.get(f"{n}/seen"), n
            assert bb.get(f"{n}/rejected") == 0, n
            assert abs(bb.get(f"{n}/bearing")) < 0.01, n
            assert abs(bb.get(f"{n}/distance") - gx) < 0.02, n
        for v in ("x", "y", "distance"):
            assert abs(bb.get(f"PyBall/{v}") - bb.get(f"BallPerception/{v}")) < 0.01, v
        assert abs(bb.get("PyBall/n") - bb.get("BallPerception/n")) <= 0.05 * bb.get(
            "BallPerception/n")  # the C++ colour table rounds each channel to 6 bits
        assert bb.get("PyBall/v_floor") == bb.get("BallPerception/v_floor")
        bb.set("HeadPitch/position", float("nan"))  # a reading that is no angle: no gate, no
        after_steps(bb, names)                       # bearing (never NaN), and both step on
        log = fbctl(fbd.name, "log").stdout
        for n in names:
            assert followball.component(bb, n)["state"] == "active", n
            assert bb.get(f"{n}/seen") and bb.get(f"{n}/bearing") == 0.0, n
            assert bb.get(f"{n}/distance") == 0.0, n
            assert f"WARN  {n}: " in log and "no ground gate or bearing" in log, log
        assert log.count("no ground gate or bearing") == 2, "once each, not once per frame"
    finally:
        for p in procs:
            p.terminate()
        for p in procs:
            assert p.wait(10) == 0
