#!/usr/bin/python3
"""BallPerception in Python (OpenCV's bindings, numpy): the same contract as the C++ one
(components/followball/ball_perception.cpp) and its detector's steps (the brightness floor, the
noise allowance, solid blobs, the ground gate through followball.nao, the SDK's own), so
FollowBall can use it instead (launch/followball_python.toml). The frame is read in place: a
zero-copy numpy view of the camera's chunk.

    examples/python/ball_perception.py -b followball      # then: fbctl activate BallPerception
"""
import math
import os
import sys
import time

try:
    import followball
except ImportError:  # run from a source tree: the package is in the build folder
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "build", "python"))
    import followball
from followball import nao
import cv2
import numpy as np


class Seen:
    """What one frame showed: the ball (x, y in [-1, 1], n pixels) or not, and what was refused."""

    def __init__(self, v_floor=0, noise=0.0):
        self.x = self.y = 0.0
        self.n, self.seen = 0, False
        self.rejected_horizon = self.rejected_size = self.rejected_shape = 0
        self.v_floor, self.noise = v_floor, noise

    def refuse(self, why):
        if why == "above_horizon":
            self.rejected_horizon += 1
        else:
            self.rejected_size += 1


class BallPerception(followball.Component):
    name = "BallPerception"
    doc = "finds the orange ball in the camera image (Python, OpenCV)"
    freq_hz = 10
    Port, Param = followball.Port, followball.Param
    inputs = [
        Port("Camera/image", "blob", doc="camera frame (BGR, HSV or YUV422)"),
        Port("HeadYaw/position", float, doc="rad"),
        Port("HeadPitch/position", float, doc="rad"),
        # FollowBall picks the camera from this percept: the frame's camera is the one it picked.
        Port("Camera/active", str, doc="top / bottom (the frame's camera)", feedback=True),
        Port("Camera/model", str, doc="v3 / v4 / v6: the field of view"),
        Port("IMU/angles", list, doc="the torso's roll, pitch (rad)")]
    outputs = [
        Port("./ball", list, doc="the percept, one record: [x, y, n, seen (1/0), Camera/image seq]"),
        Port("./x", float, doc="ball centroid, -1 left .. 1 right", min=-1, max=1),
        Port("./y", float, doc="ball centroid, -1 top .. 1 bottom", min=-1, max=1),
        Port("./n", int, doc="pixels of the ball blob"),
        Port("./seen", bool, doc="n >= min_pixels, or a faint smudge"),
        Port("./ms", float, doc="processing time of the last frame, ms"),
        Port("./bearing", float, doc="the ball's bearing from the body on the ground, rad, + left "
             "(0: not seen)", min=-math.pi, max=math.pi),
        Port("./distance", float, doc="the ball's ground distance from the body, m (0: not seen)"),
        Port("./rejected", int, doc="blobs refused as the ball in this frame"),
        Port("./rejected/horizon", int,
             doc="of them: above the horizon (their ray meets no ground)"),
        Port("./rejected/size", int, doc="of them: too small or large for their ground distance"),
        Port("./v_floor", int, doc="the brightness floor of this frame")]
    params = [
        Param("h_min", int, default=5, min=0, max=179, doc="hue lower bound (OpenCV 0..179)"),
        Param("h_max", int, default=25, min=0, max=179, doc="hue upper bound"),
        Param("s_min", int, default=80, min=0, max=255, doc="saturation lower bound"),
        Param("v_min", int, default=70, min=0, max=255, doc="value lower bound"),
        Param("min_pixels", int, default=8, min=1, max=100000,
              doc="smallest blob that counts as the ball"),
        Param("faint_contrast", int, default=10, min=0, max=255,
              doc="no blob: a warm smudge this much warmer (R - B) than all around it is the ball "
                  "(far, blurred); 0 off"),
        Param("v_relative", float, default=0.5, min=0, max=4,
              doc="brightness floor: min(v_min, this x the frame's mean V); 0: v_min"),
        Param("v_floor", int, default=16, min=0, max=255, doc="the floor's lowest value"),
        Param("ground_gate", bool, default=1, min=0, max=1,
              doc="refuse blobs above the horizon or of a size no ball there has"),
        Param("gate_margin", float, default=0.08, min=0, max=1,
              doc="rad of error allowed in a blob's ray (joint lag, sway)")]

    # As the C++ detector's (components/followball/ball_detector.hpp): the blobs looked at, the
    # part of a blob's pixels that must lie in its disc, and what noise adds to the thresholds.
    CANDIDATES, MIN_SOLIDITY, NOISE_PIXELS, FAINT_NOISE = 6, 0.55, 1.0, 0.6

    def __init__(self):
        super().__init__()
        self.last_t = self.last_pitch = 0.0
        self.warned = False  # one line for joint readings that are no angles, not one per frame

    def step(self):
        t0 = time.perf_counter()
        try:
            view = self.bb.view("Camera/image")
        except followball.Error:  # no frame yet, or a header that lies about its bytes
            return self.publish(Seen(), 0, t0)
        seq, fmt = view.seq, view.header["format"]
        with view as img:
            if fmt == "yuv422":
                img, fmt = cv2.cvtColor(img, cv2.COLOR_YUV2BGR_YUYV), "bgr8"
            if fmt not in ("bgr8", "hsv8"):
                return self.publish(Seen(), seq, t0)
            gate = self.gate_for(img.shape)
            checked = gate if self.param("ground_gate") else None
            seen = self.detect(img, fmt == "hsv8", checked)
            if not seen.seen and fmt == "bgr8":
                seen = self.faint(img, seen, checked)
        self.publish(seen, seq, t0, gate)

    def gate_for(self, shape):
        """Where the camera looked: the head's joints now, the pitch's motion since the last step
        widening the margin (the frame is up to a frame period older than the readings)."""
        pitch, t = float(self.read("HeadPitch/position", 0.0)), self.now_s()
        rate = (pitch - self.last_pitch) / (t - self.last_t) if 0 < self.last_t < t else 0.0
        if math.isfinite(pitch):
            self.last_t, self.last_pitch = t, pitch
        model = self.read("Camera/model", "v3")
        bottom = self.read("Camera/active") == "bottom"
        try:
            return nao.BallGate(model=model if model in ("v4", "v6") else "v3", width=shape[1],
                                height=shape[0], yaw=float(self.read("HeadYaw/position", 0.0)),
                                pitch=pitch, imu=self.read("IMU/angles", []),
                                camera="bottom" if bottom else "top",
                                margin=self.param("gate_margin") + min(0.3, abs(rate) * 0.05))
        except followball.InvalidArgument as e:  # a joint reading that is no angle (NaN)
            if not self.warned:
                followball.log.warn(f"no ground gate or bearing: {e}")
            self.warned = True
            return None

    @staticmethod
    def noise_sigma(img, channel):
        """The median difference of horizontal neighbours (every 8th pixel) is 0.954 sigma for
        Gaussian noise; edges and texture are too few to move a median."""
        xs = np.arange(4, img.shape[1] - 1, 8)
        rows = img[4::8, :, channel].astype(np.int16)
        d = np.abs(rows[:, xs] - rows[:, xs + 1]).ravel()
        return float(np.partition(d, d.size // 2)[d.size // 2]) / 0.954 if d.size else 0.0

    def thresholds(self, img, is_hsv):
        """The frame's noise and brightness floor, and the thresholds they make (as in C++)."""
        p = self.param
        sigma = self.noise_sigma(img, 2 if is_hsv else 1)
        min_pixels = int(p("min_pixels")) + round(max(0.0, sigma - 12) * self.NOISE_PIXELS)
        v = v_min = int(p("v_min"))
        if p("v_relative") > 0:
            s = img[4::8, 4::8]
            mean = float((s[..., 2] if is_hsv else s.max(axis=2)).mean())
            v = int(np.clip(int(p("v_relative") * mean), min(int(p("v_floor")), v_min), v_min))
        return sigma, min_pixels, v

    def detect(self, img, is_hsv, gate):
        """As the C++ detector: blobs on a half-resolution grid, the six largest, each one's box
        in full resolution for its pixel count, centroid and solidity; the first that passes
        (min_pixels, solid, and the gate) is the ball."""
        p = self.param
        sigma, min_pixels, v = self.thresholds(img, is_hsv)
        lo = np.array([p("h_min"), p("s_min"), v], np.uint8)
        hi = np.array([p("h_max"), 255, 255], np.uint8)

        def mask(part):
            part = np.ascontiguousarray(part)
            return cv2.inRange(part if is_hsv else cv2.cvtColor(part, cv2.COLOR_BGR2HSV), lo, hi)
        grid = mask(img[::2, ::2])
        k, _, stats, _ = cv2.connectedComponentsWithStats(grid, connectivity=8)
        seen = Seen(v, sigma)
        order = sorted(range(1, k), key=lambda i: -int(stats[i, cv2.CC_STAT_AREA]))
        for rank, i in enumerate(order[:self.CANDIDATES]):
            x, y, w, h = (int(c) for c in stats[i, :4])
            x0, y0 = max(0, 2 * x - 2), max(0, 2 * y - 2)
            ys, xs = np.nonzero(mask(img[y0:2 * (y + h) + 2, x0:2 * (x + w) + 2]))
            n = int(xs.size)
            if rank == 0:
                seen.n = n
            if n < min_pixels:
                break  # the others are smaller still
            cx, cy = float(xs.mean()), float(ys.mean())
            r = math.sqrt(n / math.pi) + 0.5
            if int(((xs - cx) ** 2 + (ys - cy) ** 2 <= r * r).sum()) < self.MIN_SOLIDITY * n:
                seen.rejected_shape += 1
                continue
            border = x == 0 or y == 0 or x + w >= grid.shape[1] or y + h >= grid.shape[0]
            bx, by, _ = self.normalised((x0 + cx, y0 + cy), img.shape, n)
            why = gate.check(bx, by, n, border) if gate else None
            if why:
                seen.refuse(why)
                continue
            seen.x, seen.y, seen.n, seen.seen = bx, by, n, True
            return seen
        return seen

    def faint(self, bgr, seen, gate):
        """The C++ detector's faint-smudge search (ball_detector.hpp), in numpy."""
        contrast = self.param("faint_contrast")
        if contrast <= 0:
            return seen
        contrast = max(contrast, round(self.FAINT_NOISE * seen.noise))
        f = bgr.astype(np.float32)
        w = f[..., 2] - f[..., 0] - 0.1 * f.mean(axis=2)  # warmth; white and grey below carpet
        cells = cv2.resize(w, (w.shape[1] // 2, w.shape[0] // 2), interpolation=cv2.INTER_AREA)
        box = cv2.boxFilter(cells, -1, (7, 7))
        r = 8
        c = box[r:-r, r:-r]
        ring = np.minimum(np.minimum(c - box[r:-r, :-2 * r], c - box[r:-r, 2 * r:]),
                          np.minimum(c - box[:-2 * r, r:-r], c - box[2 * r:, r:-r]))
        y, x = np.unravel_index(int(np.argmax(ring)), ring.shape)
        peak = float(ring[y, x])
        if peak < contrast:
            return seen
        y, x = y + r, x + r
        base = box[y, x] - peak
        win = cells[max(0, y - 7):y + 8, max(0, x - 7):x + 8] - base
        wpos = np.clip(win, 0, None)
        if wpos.sum() <= 0:
            return seen
        ys, xs = np.mgrid[max(0, y - 7):max(0, y - 7) + win.shape[0],
                          max(0, x - 7):max(0, x - 7) + win.shape[1]]
        cx = float((wpos * (2 * xs + 0.5)).sum() / wpos.sum())
        cy = float((wpos * (2 * ys + 0.5)).sum() / wpos.sum())
        fx, fy, n = self.normalised((cx, cy), bgr.shape, 4 * int((win >= peak / 2).sum()))
        why = gate.check_faint(fx, fy) if gate else None
        if why:
            seen.refuse(why)
            return seen
        seen.x, seen.y, seen.n, seen.seen = fx, fy, max(seen.n, n), True
        return seen

    @staticmethod
    def normalised(c, shape, n):
        h, w = shape[0], shape[1]
        return ((c[0] - (w - 1) / 2) / (w / 2), (c[1] - (h - 1) / 2) / (h / 2), n)

    def publish(self, seen, seq, t0, gate=None):
        # Where on the ground, from the same joints the gate used: the bearing FollowBall's final
        # alignment connects to Turn.
        at = gate.ground(seen.x, seen.y) if seen.seen and gate else None
        self.write("./bearing", math.atan2(at[1], at[0]) if at else 0.0)
        self.write("./distance", math.hypot(*at) if at else 0.0)
        x, y = (seen.x, seen.y) if seen.seen else (0.0, 0.0)
        self.write("./ball", [x, y, float(seen.n), 1.0 if seen.seen else 0.0, float(seq)])
        self.write("./x", x)
        self.write("./y", y)
        self.write("./n", seen.n)
        self.write("./seen", seen.seen)
        self.write("./rejected", seen.rejected_horizon + seen.rejected_size)
        self.write("./rejected/horizon", seen.rejected_horizon)
        self.write("./rejected/size", seen.rejected_size)
        self.write("./v_floor", seen.v_floor)
        self.write("./ms", (time.perf_counter() - t0) * 1e3)


if __name__ == "__main__":
    raise SystemExit(followball.run(BallPerception))
