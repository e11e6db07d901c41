"""followball.Blackboard against a real fbd: every type, errors with codes, zero-copy views."""
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

import followball
from conftest import BIN, ROOT, fbctl, py_env


def test_every_type_round_trips_and_cpp_reads_it(fbd):
    bb = fbd.bb
    values = {"T/b": True, "T/i": -(2**62), "T/f": 0.1, "T/s": "héllo", "T/v": [1.5, -2.0, 3.25],
              "T/e": [], "T/big": [float(i) for i in range(64)]}
    for n, v in values.items():
        bb.set(n, v)
    for n, v in values.items():
        got = bb.get(n)
        assert got == v and type(got) is type(v), n
    # The C++ side sees the same values (fbctl is C++).
    assert fbctl(fbd.name, "get", "T/i").stdout.split()[-1] == str(-(2**62))
    assert fbctl(fbd.name, "get", "T/v").stdout.strip().endswith("[1.5,-2,3.25]")
    s = bb.sample("T/f")
    assert s.seq == 1 and s.writer == "pytest" and s.type == "float" and s.writer_pid == os.getpid()
    bb.set("T/f", 3)  # an int into a float variable is a float
    assert bb.get("T/f") == 3.0 and isinstance(bb.get("T/f"), float)
    bb.declare("T/never", float)
    assert bb.get("T/never") is None and bb.sample("T/never").seq == 0
    assert [v.name for v in bb.list("T/?")] == ["T/b", "T/e", "T/f", "T/i", "T/s", "T/v"]
    assert bb.daemon_info()["name"] == fbd.name


def test_errors_are_exceptions_with_the_cpp_code_and_message(fbd):
    bb = fbd.bb
    bb.set("T/i", 1)
    cases = [
        (lambda: bb.get("No/such"), followball.NotFound, "not_found", 2, "no variable 'No/such'"),
        (lambda: bb.set("T/i", "text"), followball.TypeMismatch, "type_mismatch", 1,
         "exists as int"),
        (lambda: bb.set("bad name!", 1), followball.InvalidArgument, "invalid_argument", 1, "name"),
        (lambda: bb.set("T/v", [0.0] * 65), followball.TooLarge, "too_large", 1, "at most 64"),
        (lambda: bb.set("T/s", "x" * 300), followball.TooLarge, "too_large", 1, "255"),
        (lambda: bb.set("T/o", object()), followball.InvalidArgument, "invalid_argument", 1,
         "expected bool, int, float, str or a list of numbers"),
        (lambda: bb.declare("T/i", str), followball.TypeMismatch, "type_mismatch", 1, "T/i"),
        (lambda: bb.declare("T/q", "complex"), followball.InvalidArgument, "invalid_argument", 1,
         "expected bool, int, float, str, list or blob"),
        (lambda: followball.attach("no_fbd_here_py"), followball.NoDaemon, "no_daemon", 4,
         "no_fbd_here_py"),
        (lambda: bb.connect("T/i", "T/i"), followball.Error, None, None, "T/i"),
        (lambda: followball.activate(bb, "NoSuchComponent"), followball.NotFound, "not_found", 2,
         "NoSuchComponent"),
    ]
    for call, cls, code, status, text in cases:
        with pytest.raises(cls) as e:
            call()
        assert isinstance(e.value, followball.Error)
        if code:
            assert e.value.code == code and e.value.exit_status == status
        msg = str(e.value)
        assert text in msg and "\n" not in msg, msg
    assert bb.get("T/i") == 1  # nothing changed by the calls that raised
    assert issubclass(followball.NotFound, LookupError)
    assert issubclass(followball.InvalidArgument, ValueError)


def segment_range(name):
    """Where /dev/shm/fb.NAME is mapped in this process."""
    for line in open("/proc/self/maps"):
        if line.rstrip().endswith(f"/dev/shm/fb.{name}"):
            lo, hi = line.split()[0].split("-")
            return int(lo, 16), int(hi, 16)
    raise AssertionError(f"segment of {name} not mapped")


def test_a_view_is_zero_copy_into_the_segment_and_sees_cpp_frames(fbd):
    bb = fbd.bb
    scen = os.path.join(ROOT, "launch", "demo_scenario.toml")

    def sim():  # fb-sim (C++) publishes Camera/image, then exits
        subprocess.run([os.path.join(BIN, "fb-sim"), "-b", fbd.name, "--scenario", scen,
                        "--duration", "0.3"], check=True, capture_output=True, timeout=60)

    sim()
    lo, hi = segment_range(fbd.name)
    first = bb.view("Camera/image")
    a = first.array
    assert a.shape == (480, 640, 3) and a.dtype == np.uint8 and not a.flags.writeable
    assert lo <= a.ctypes.data and a.ctypes.data + a.nbytes <= hi  # the chunk itself: no copy
    with pytest.raises(ValueError):
        a[0, 0, 0] = 1  # read-only
    before = a.copy()
    sim()  # C++ writes new frames while we hold the first one
    with bb.view("Camera/image") as b:
        assert lo <= b.ctypes.data < hi and b.ctypes.data != a.ctypes.data
        assert bb.sample("Camera/image").seq > first.seq
    assert np.array_equal(a, before)  # a held view's chunk is pinned: its bytes never change


def test_a_loan_publishes_an_image_cpp_reads(fbd):
    bb = fbd.bb
    bb.declare("Cam/image", "blob")
    with bb.loan("Cam/image", (48, 64, 3), format="bgr8") as img:
        img[:] = (0, 110, 255)
    with bb.view("Cam/image") as v:
        assert v.shape == (48, 64, 3) and (v[..., 2] == 255).all()
    h = bb.view("Cam/image").header
    assert (h["width"], h["height"], h["stride"], h["format"]) == (64, 48, 192, "bgr8")
    out = fbctl(fbd.name, "get", "Cam/image").stdout
    assert "64x48" in out or "9216" in out, out
    with pytest.raises(followball.InvalidArgument):
        bb.loan("Cam/image", (0, 4), format="gray8")
    with pytest.raises(followball.InvalidArgument) as e:  # 3 bytes a row cannot hold 3 BGR pixels
        bb.loan("Cam/image", (2, 3), format="bgr8")
    assert "stride" in str(e.value), str(e.value)
    with pytest.raises(RuntimeError):  # an exception inside the block: nothing published
        with bb.loan("Cam/image", (2, 2), format="gray8"):
            raise RuntimeError("camera failed")
    assert bb.view("Cam/image").header["width"] == 64


def test_a_loan_takes_numpy_dtypes_and_declares_a_new_name(fbd):
    """[daily-use] 9: as set() declares a value, loan() declares a blob; dtype as numpy takes it."""
    bb = fbd.bb
    with bb.loan("Fresh/frame", (4, 6), dtype=np.uint8) as a:  # never declared before
        assert a.dtype == np.uint8
        a[:] = 7
    with bb.view("Fresh/frame") as v:
        assert (np.asarray(v) == 7).all() and v.nbytes == 24
    with bb.loan("Fresh/floats", (3,), dtype=np.dtype("float32")) as f:
        assert f.dtype == np.float32 and f.nbytes == 12
        f[:] = 0.5
    with bb.loan("Fresh/str", (2,), dtype="int16") as s:
        assert s.dtype == np.int16
    with pytest.raises(TypeError):
        bb.loan("Fresh/bad", (2,), dtype=object())


def test_subscribe_wait_and_watch(fbd):
    bb = fbd.bb
    bb.set("W/x", 0.0)
    sub = bb.subscribe("W/x", on="change")
    assert sub.wait(0.05) is False
    bb.set("W/x", 0.0)  # the same value: no wake on change
    assert sub.wait(0.05) is False
    writer = subprocess.Popen([os.path.join(BIN, "fbctl"), "-b", fbd.name, "set", "W/x", "2.5"])
    assert sub.wait(10) is True
    writer.wait(10)
    assert bb.get("W/x") == 2.5
    bb.set("W/y", 1)
    got = bb.watch("W/y", on="write", timeout=30)  # subscribed from here on
    fbctl(fbd.name, "set", "W/y", "2")
    first = next(got)
    assert first.value == 2 and first.writer == "fbctl"
    bb.set("W/y", 3)
    assert next(got).value == 3
    assert list(bb.watch("W/y", timeout=0.1)) == []  # 0.1 s without a write ends it


# Published is immutable: the array of a published loan refuses writes, so another process's
# view of the chunk keeps the value it was published with.
HOLDER = """
import sys, followball
bb = followball.Blackboard.attach(sys.argv[1], "holder")
with bb.view("Held/b") as v:
    print(int(v[0]), flush=True)
    sys.stdin.readline()
    print(int(v[0]), flush=True)
"""


def test_a_published_loan_is_read_only_and_a_held_view_never_changes(fbd):
    bb = fbd.bb
    bb.declare("Held/b", "blob")
    loan = bb.loan("Held/b", (16,))
    arr = loan.array
    arr[:] = 10
    loan.publish()
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, fbd.name], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, env=py_env())
    assert holder.stdout.readline().strip() == "10"
    with pytest.raises(ValueError, match="read-only"):
        arr[0] = 99
    with pytest.raises(ValueError):
        arr.setflags(write=True)  # and it cannot be made writable again
    with pytest.raises(followball.InvalidArgument):
        loan.publish()
    out, _ = holder.communicate("go\n", timeout=30)
    assert out.strip() == "10" and holder.returncode == 0


def test_a_blob_that_is_no_image_is_its_bytes(fbd):
    bb = fbd.bb
    bb.declare("B/raw", "blob")
    with bb.loan("B/raw", (10,)) as a:
        a[:] = range(10)
    with bb.view("B/raw") as v:
        assert v.shape == (10,) and list(v) == list(range(10))
    with bb.view("B/raw", raw=True) as v:
        assert v.dtype.name == "uint8" and v.nbytes == 10
    with pytest.raises(followball.TypeMismatch):
        bb.set("B/raw", 1.0)  # a blob takes no scalar


def test_a_periodic_subscription_ticks_on_the_blackboard_clock(fbd):
    bb = fbd.bb
    sub = bb.subscribe_periodic(50, lockstep=False)
    ticks = []
    for _ in range(6):
        assert sub.wait(5)
        ticks.append(sub.tick_ns)
        sub.ack()  # this tick is done: the next one is due a period later
    periods = {b - a for a, b in zip(ticks, ticks[1:])}
    assert periods == {20_000_000}, periods  # due times are exact multiples; lateness is not here


def test_ctrl_c_interrupts_a_wait_that_holds_no_gil(fbd):
    code = ("import followball, sys\n"
            "bb = followball.attach(sys.argv[1])\n"
            "bb.declare('I/x', float)\n"
            "sub = bb.subscribe('I/x')\n"
            "print('waiting', flush=True)\n"
            "sub.wait()\n")
    p = subprocess.Popen(["/usr/bin/python3", "-c", code, fbd.name], env=py_env(),
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert p.stdout.readline() == "waiting\n"
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=10)
    assert p.returncode != 0 and "KeyboardInterrupt" in err, err
