"""A lockstep FollowBall session in which the Python BallPerception (examples/python/) replaces
the C++ one, through fb-launch: FollowBall still reaches the ball, the ground bearing its final
alignment links to Turn is there, and the ball logger example logs the session."""
import os
import signal
import subprocess
import time

import followball
from conftest import BIN, ROOT, attach_when_up, py_env


def until(cond, within, what):
    """Polls a condition that has nothing to wait on (a process's start-up), bounded."""
    end = time.monotonic() + within
    while not cond():
        assert time.monotonic() < end, what
        time.sleep(0.01)


def test_python_ballperception_replaces_the_cpp_one_and_followball_reaches_the_ball(tmp_path):
    name = f"pysession{os.getpid()}"
    launch = open(os.path.join(ROOT, "launch", "followball_python.toml")).read()
    launch = launch[:launch.index("[[process]]")]  # the sim (the file's last entry): below
    assert 'binary = "fb-sim"' not in launch and "[[component]]" in launch
    f = tmp_path / "session.toml"
    f.write_text(launch)
    env = py_env()
    fl = subprocess.Popen([os.path.join(BIN, "fb-launch"), str(f), "--name", name], env=env,
                          stderr=subprocess.PIPE, text=True, start_new_session=True)
    logger = None
    try:
        bb = attach_when_up(name, fl, within=30)

        def active():
            try:
                return followball.component(bb, "FollowBall")["state"] == "active"
            except followball.NotFound:
                return False
        until(active, 60, "FollowBall active")
        subs = bb.daemon_info()["subscriptions"]
        logger = subprocess.Popen([os.path.join(ROOT, "examples/python/ball_logger.py"), "-b", name,
                                   "--samples", "20"], env=env, stdout=subprocess.PIPE, text=True)
        until(lambda: bb.daemon_info()["subscriptions"] > subs, 60, "the logger subscribed")
        sim = subprocess.run([os.path.join(BIN, "fb-sim"), "-b", name, "--scenario",
                              os.path.join(ROOT, "launch/demo_scenario.toml"), "--until",
                              "FollowBall/state=STOP", "--hold", "2"], capture_output=True,
                             text=True, timeout=240)
        assert sim.returncode == 0, sim.stderr
        pid = followball.component(bb, "BallPerception")["pid"]
        assert "ball_perception.py" in open(f"/proc/{pid}/cmdline").read()
        assert bb.get("FollowBall/state") == "STOP"
        assert bb.get("sim/ball_distance") <= 0.25
        assert abs(bb.get("sim/ball_bearing")) <= 0.175
        assert bb.sample("BallPerception/ball").seq > 50  # the Python one's percepts
        # Its ground bearing, which FollowBall's final alignment links to Turn/rotation: written
        # every frame, and the link is one the blackboard takes (numbers into a double).
        assert bb.sample("BallPerception/bearing").seq > 50
        assert abs(bb.get("BallPerception/bearing")) < 0.2  # the ball ahead at STOP
        bb.connect("BallPerception/bearing", "Turn/rotation", -0.5)
        bb.disconnect("Turn/rotation")
        out = logger.communicate(timeout=60)[0].splitlines()
        assert logger.returncode == 0 and len(out) == 20 and any(" x " in l for l in out), out
    finally:
        if logger and logger.poll() is None:
            logger.kill()
        os.killpg(fl.pid, signal.SIGTERM)
        fl.wait(30)
