"""Python components as processes: registered, activated by fbctl, stepping at their frequency,
shown by fbctl info/ps/tree, a failing step() is state error with the Python message."""
import os
import subprocess

import pytest

import followball
from conftest import fbctl, py_env

COUNTER = os.path.join(os.path.dirname(__file__), "components", "counter.py")


@pytest.fixture
def counter(fbd):
    p = subprocess.Popen([COUNTER, "-b", fbd.name], env=py_env(), stderr=subprocess.PIPE,
                         text=True)
    # Registered once its state reads inactive (fbctl wait also waits for the variable to exist).
    fbctl(fbd.name, "wait", "Counter/state", "--until", "== inactive", "--timeout", "20")
    assert p.poll() is None
    yield p
    if p.poll() is None:
        p.terminate()
        assert p.wait(10) == 0


def test_activated_by_fbctl_it_steps_at_its_frequency(fbd, counter):
    bb = fbd.bb
    info = fbctl(fbd.name, "info", "Counter").stdout
    assert "counts its steps" in info and "gain" in info and "Counter/count" in info
    sub = bb.subscribe("Counter/t", on="write")
    fbctl(fbd.name, "activate", "Counter", "--freq", "40")
    stamps = []
    while len(stamps) < 41:
        assert sub.wait(5)
        stamps.append(bb.get("Counter/t"))
    hz = 40 / (stamps[-1] - stamps[0])
    # 40 Hz on the blackboard clock: never faster; slower only by ticks a loaded machine skipped
    assert 26 < hz < 41, hz
    # followball.log from its step(): in the blackboard's log under the component's name
    log = fbctl(fbd.name, "log", "Counter", "--level", "warn").stdout
    assert "WARN  Counter: first step at gain 1.0\n" in log, log
    ps = fbctl(fbd.name, "ps").stdout
    line = next(l for l in ps.splitlines() if l.startswith("Counter"))
    assert "active" in line, ps
    assert "Counter" in fbctl(fbd.name, "tree").stdout
    c = followball.component(bb, "Counter")
    assert c["state"] == "active" and c["pid"] == counter.pid and c["freq_hz"] == 40
    followball.modulate(bb, "Counter", params={"gain": 2.5})
    assert bb.get("Counter/param/gain") == 2.5
    with pytest.raises(followball.InvalidArgument):
        followball.modulate(bb, "Counter", params={"gain": 11})  # out of its range
    assert bb.get("Counter/param/gain") == 2.5
    followball.deactivate(bb, "Counter")
    assert followball.component(bb, "Counter")["state"] in ("inactive", "deactivating")


def test_a_step_that_raises_is_state_error_with_the_python_message(fbd, counter):
    bb = fbd.bb
    followball.activate(bb, "Counter")
    sub = bb.subscribe("Counter/state", on="write")
    bb.set("Counter/fail", True)
    while bb.get("Counter/state") != "error":
        assert sub.wait(5)
    assert "asked to fail" in bb.get("Counter/error")
    assert counter.poll() is None  # the process lives on
    bb.set("Counter/fail", False)
    followball.activate(bb, "Counter")  # activatable again, a retry
    assert followball.component(bb, "Counter")["state"] == "active"


def test_on_activate_can_refuse_with_a_reason(fbd, counter):
    bb = fbd.bb
    with pytest.raises(followball.Refused) as e:
        followball.activate(bb, "Counter", params={"refuse": True})
    assert "asked to refuse" in str(e.value) and e.value.exit_status == 3
    r = fbctl(fbd.name, "activate", "Counter", "refuse=1", check=False)
    assert r.returncode == 3 and "asked to refuse" in r.stderr


def test_killed_with_sigkill_it_reads_crashed_and_its_name_is_free_again(fbd, counter):
    bb = fbd.bb
    followball.activate(bb, "Counter")
    counter.kill()
    counter.wait(10)
    fbctl(fbd.name, "wait", "Counter/state", "--until", "== crashed", "--timeout", "10")
    assert followball.component(bb, "Counter")["state"] == "crashed"
    again = subprocess.Popen([COUNTER, "-b", fbd.name], env=py_env())
    fbctl(fbd.name, "wait", "Counter/state", "--until", "== inactive", "--timeout", "20")
    followball.activate(bb, "Counter")
    assert followball.component(bb, "Counter")["pid"] == again.pid
    again.terminate()
    assert again.wait(10) == 0


def test_a_contract_is_declared_by_keyword_and_a_misspelt_keyword_is_named():
    class Keyed(followball.Component):
        inputs = [followball.Port("./x", float, doc="x", min=-1, max=1)]
        params = [followball.Param("kp", float, default=2.0, min=0, max=10, doc="gain"),
                  {"name": "ki", "default": 0.5, "max": 1}]  # a dict of the same keywords

    c = Keyed._contract()
    assert c["inputs"][0]["min"] == -1 and c["inputs"][0]["doc"] == "x"
    assert c["params"][0]["default"] == 2.0 and c["params"][1]["max"] == 1.0
    with pytest.raises(TypeError):
        followball.Param("kp", deafult=2.0)  # a dataclass: an unknown keyword is refused at once

    class Misspelt(followball.Component):
        params = [{"name": "kp", "deafult": 2.0}]

    with pytest.raises(followball.InvalidArgument, match="Misspelt's contract: param: .*deafult"):
        Misspelt._contract()
