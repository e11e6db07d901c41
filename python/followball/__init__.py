"""followball for Python: the shared-memory blackboard, the activation tree and components.

    import followball
    bb = followball.attach()                 # $FB_BLACKBOARD or "default"
    bb.set("Demo/x", 0.25)
    print(bb.get("BallPerception/x"))
    with bb.view("Camera/image") as img:     # numpy, zero-copy, read-only
        print(img.shape, img.mean())

Errors are followball.Error subclasses (NotFound, TypeMismatch, Refused, NoDaemon, ...) with
.code and .exit_status, and the C++ API's one-line message.
"""
import dataclasses
import sys

from ._followball import (  # noqa: F401
    BlobRef, Blackboard, Cycle, Error, Exists, Full, InvalidArgument, Link, Loan, NoDaemon,
    NotFound, PermissionDenied, PoolExhausted, Refused, Removed, Sample, Subscription,
    SystemFailure, Timeout, TooLarge, TypeMismatch, VarInfo, VersionMismatch, View, _Type,
    activate, component, components, deactivate, modulate)
from . import _followball

__all__ = [
    "attach", "watch", "log", "Blackboard", "Sample", "VarInfo", "Link", "BlobRef", "View", "Loan",
    "Subscription", "activate", "deactivate", "modulate", "component", "components",
    "Component", "Port", "Param", "run", "Error", "InvalidArgument", "NotFound", "TypeMismatch",
    "Full", "PoolExhausted", "TooLarge", "NoDaemon", "VersionMismatch", "PermissionDenied",
    "Exists", "Cycle", "Removed", "Timeout", "Refused", "SystemFailure"]


class _Log:
    """followball.log.info(f"ball at {d:.2f} m"): one line at that level, from this process (a
    component's lines carry its name), to stderr and, inside a component, to the blackboard's
    log (fbctl log, fb-web, fb/log in recordings). The level is --log-level or $FB_LOG_LEVEL
    (else info); each returns whether the line was written (the level and the rate limit)."""

    def debug(self, text):
        return _followball._log("debug", str(text))

    def info(self, text):
        return _followball._log("info", str(text))

    def warn(self, text):
        return _followball._log("warn", str(text))

    def error(self, text):
        return _followball._log("error", str(text))

    def fatal(self, text):
        return _followball._log("fatal", str(text))


log = _Log()


def attach(name=None, process="python"):
    """Attaches to blackboard `name` ($FB_BLACKBOARD or "default" when None) as `process` (the
    writer name others see). Raises NoDaemon when no fbd serves it."""
    return Blackboard.attach(name, process)


def watch(bb, name, on="change", max_hz=0.0, timeout=None):
    """Yields a Sample of `name` at each write (on="write") or changed value (on="change"),
    blocking without the GIL in between; ends after `timeout` seconds without one (None: never).
    Also bb.watch(name, ...)."""
    sub = bb.subscribe(name, on=on, max_hz=max_hz)  # now: writes from here on are seen

    def samples():
        while sub.wait(timeout):
            yield bb.sample(name)
    return samples()


Blackboard.watch = watch

_TYPES = {bool: "bool", int: "int", float: "float", str: "str", list: "list"}


def _type(t, what):
    t = _TYPES.get(t, t)
    try:
        return getattr(_Type, {"double": "float", "string": "str", "vector": "list",
                               "boolean": "bool", "int64": "int", "float64": "float"}.get(t, t))
    except (AttributeError, TypeError):
        raise InvalidArgument(f"{what}: type {t!r}: expected bool, int, float, str, list or 'blob'")


@dataclasses.dataclass(frozen=True)
class Port:
    """A contract's input or output: blackboard variable `name` ("./x" is Name/x), e.g.
    Port("./x", float, doc="ball centroid", min=-1, max=1). A misspelt keyword is a TypeError."""
    name: str
    type: object = float
    doc: str = ""
    min: float = 0.0
    max: float = 0.0
    feedback: bool = False


@dataclasses.dataclass(frozen=True)
class Param:
    """A contract's parameter (Name/param/NAME), range-checked by activate/modulate, e.g.
    Param("kp", float, default=2.0, min=0, max=10, doc="gain")."""
    name: str
    type: object = float
    default: float = 0.0
    min: float = 0.0
    max: float = 0.0
    doc: str = ""


def _fields(p, cls, what):
    """A Port or Param as a dict, from one, a dict of its keywords or (older) a positional tuple."""
    try:
        if isinstance(p, cls):
            return dataclasses.asdict(p)
        if isinstance(p, (tuple, list)):
            return dataclasses.asdict(cls(*p))
        return dataclasses.asdict(cls(**p))
    except TypeError as e:  # a misspelt keyword, too many values: named, not a traceback
        raise InvalidArgument(f"{what}: {e} (expected a followball.{cls.__name__})") from None


def _port(p, what):
    p = _fields(p, Port, what)
    p["type"] = _type(p["type"], f"{what} '{p['name']}'")
    return p


def _param(p, what):
    p = _fields(p, Param, what)
    p["type"] = _type(p["type"], f"{what} '{p['name']}'")
    p["default"], p["min"], p["max"] = float(p["default"]), float(p["min"]), float(p["max"])
    return p


class Component:
    """A behaviour component in Python, run as its own process by followball.run(Class).

    Its contract is class attributes (or a `contract` dict): name, doc, freq_hz, order, inputs
    and outputs (followball.Port or (name, type, doc, min, max) tuples), params (followball.Param
    or (name, type, default, min, max, doc)), actuators (names: "head", "legs" come with their
    commands and safe values), children. step() runs at freq_hz while active (lockstep under
    fb-sim); on_activate() may return a reason (str) or False to refuse; an exception in step()
    puts the component in state error, its actuators safe, the process alive.
    """
    name = None
    doc = ""
    freq_hz = 10.0
    order = 0
    inputs = ()
    outputs = ()
    params = ()
    actuators = ()
    children = ()
    contract = None

    @classmethod
    def _contract(cls):
        c = {k: getattr(cls, k) for k in ("name", "doc", "freq_hz", "order", "inputs", "outputs",
                                            "params", "actuators", "children")}
        c.update(cls.contract or {})
        if not c["name"]:
            c["name"] = cls.__name__
        what = f"{c['name']}'s contract"
        c["inputs"] = [_port(p, what + ": input") for p in c["inputs"]]
        c["outputs"] = [_port(p, what + ": output") for p in c["outputs"]]
        c["params"] = [_param(p, what + ": param") for p in c["params"]]
        c["freq_hz"], c["order"] = float(c["freq_hz"]), int(c["order"])
        c["actuators"], c["children"] = list(c["actuators"]), list(c["children"])
        return c

    # --- what the runtime calls -------------------------------------------------------------
    def on_activate(self):
        return None

    def step(self):
        raise NotImplementedError(f"{type(self).__name__}.step()")

    def on_deactivate(self):
        pass

    # --- what a component calls on itself ----------------------------------------------------
    def read(self, port, default=None, max_age=float("inf")):
        """The input's value, or `default` if never written or older than max_age seconds."""
        return self._core.read(port, default, max_age)

    def write(self, port, value):
        """Writes an output (a failed write raises: TypeMismatch, Refused for an actuator)."""
        self._core.write(port, value)

    def param(self, name):
        """A parameter's current value (float)."""
        return self._core.param(name)

    def activate(self, child, freq_hz=None, params=None):
        self._core.activate(child, freq_hz, params)

    def deactivate(self, child):
        self._core.deactivate(child)

    def modulate(self, child, freq_hz=None, params=None):
        self._core.modulate(child, freq_hz, params)

    def connect(self, src, dst, gain=1.0, offset=0.0):
        self._core.connect(src, dst, gain, offset)

    @property
    def bb(self):
        """The component's own attachment (valid while it runs)."""
        return self._core.bb()

    @property
    def full_name(self):
        return self._core.name()

    def now_s(self):
        return self._core.now_s()

    @property
    def steps(self):
        return self._core.steps()


def run(cls, argv=None):
    """Runs Component class `cls` as this process, like C++'s fb::run_component<T>: options
    -b/--blackboard NAME, --name NAME, --reattach, --heartbeat-ms MS, --contract, --help; until
    SIGTERM/SIGINT or fbd goes away. Returns the exit status (0 clean, 1 bad contract or options,
    3 name already running, 4 no blackboard or fbd gone): `raise SystemExit(followball.run(C))`.
    """
    argv = list(sys.argv if argv is None else argv)
    if not argv:
        argv = [cls.__name__]
    try:
        contract = cls._contract()
    except (KeyError, TypeError, ValueError) as e:
        print(f"{argv[0]}: {cls.__name__}: bad contract: {e}", file=sys.stderr)
        return 1
    return _followball._run(cls(), contract, argv)
