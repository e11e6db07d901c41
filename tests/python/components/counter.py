#!/usr/bin/python3
"""A Python component for the tests: counts its steps, fails on demand, refuses when asked."""
import followball


class Counter(followball.Component):
    doc = "counts its steps (a test component)"
    freq_hz = 20
    inputs = [followball.Port("./fail", bool, "raise in step() while true")]
    outputs = [followball.Port("./count", int, "steps so far"),
               followball.Port("./t", float, "blackboard time of the last step, s")]
    params = [followball.Param("refuse", bool, False, 0, 1, "on_activate refuses"),
              followball.Param("gain", float, 1.0, 0, 10, "a parameter to modulate")]

    def __init__(self):
        self.n = 0

    def on_activate(self):
        if self.param("refuse"):
            return "asked to refuse (param refuse)"

    def step(self):
        if self.read("./fail", False):
            raise ValueError("asked to fail (./fail)")
        self.n += 1
        if self.n == 1:
            followball.log.warn(f"first step at gain {self.param('gain')}")
        self.write("./count", self.n)
        self.write("./t", self.now_s())


if __name__ == "__main__":
    raise SystemExit(followball.run(Counter))
