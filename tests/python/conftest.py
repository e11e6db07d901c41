"""Fixtures of the Python package's tests: a real fbd per test, on a name of its own."""
import os
import subprocess
import time

import pytest

import followball

BIN = os.path.join(os.environ.get("FB_BUILD_DIR", os.path.join(os.path.dirname(__file__), "..",
                                                                "..", "build")), "bin")
ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))


def attach_when_up(name, proc, process="pytest", within=10.0):
    """fbd's segment appears when it is ready: attach as soon as it does (or fail the test)."""
    end = time.monotonic() + within
    while True:
        try:
            return followball.attach(name, process)
        except followball.NoDaemon:
            if proc.poll() is not None or time.monotonic() > end:
                raise
            time.sleep(0.01)  # polling for readiness; nothing to wait on before it exists


class Fbd:
    def __init__(self, name, *args):
        self.name = name
        self.proc = subprocess.Popen([os.path.join(BIN, "fbd"), "--name", name, *args],
                                     stderr=subprocess.PIPE, text=True)
        self.bb = attach_when_up(name, self.proc)

    def stop(self):
        self.bb = None
        if self.proc.poll() is None:
            self.proc.terminate()
        self.proc.wait(10)


@pytest.fixture
def fbd(request):
    d = Fbd(f"py{os.getpid()}_{request.node.name[:20]}")
    yield d
    d.stop()


def fbctl(bb_name, *args, check=True):
    r = subprocess.run([os.path.join(BIN, "fbctl"), "-b", bb_name, *args], capture_output=True,
                       text=True, timeout=30)
    if check:
        assert r.returncode == 0, r.stderr
    return r


def py_env():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        [os.path.join(os.path.dirname(BIN), "python"), env.get("PYTHONPATH", "")])
    return env
