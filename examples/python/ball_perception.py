#!/usr/bin/python3
"""BallPerception in Python (OpenCV's bindings, numpy): the same contract as the C++ one
(components/followball/ball_perception.cpp), so FollowBall can use it instead
(launch/followball_python.toml). The frame is read in place: a zero-copy numpy view of the
camera's chunk.

    examples/python/ball_perception.py -b followball      # then: fbctl activate BallPerception
"""
import os
import sys
import time

try:
    import followball
except ImportError:  # run from a source tree: the package is in the build folder
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "build", "python"))
    import followball
import cv2
import numpy as np


class BallPerception(followball.Component):
    name = "BallPerception"
    doc = "finds the orange ball in the camera image (Python, OpenCV)"
    freq_hz = 10
    Port, Param = followball.Port, followball.Param
    inputs = [Port("Camera/image", "blob", doc="camera frame (BGR, HSV or YUV422)")]
    outputs = [
        Port("./ball", list, doc="the percept, one record: [x, y, n, seen (1/0), Camera/image seq]"),
        Port("./x", float, doc="ball centroid, -1 left .. 1 right", min=-1, max=1),
        Port("./y", float, doc="ball centroid, -1 top .. 1 bottom", min=-1, max=1),
        Port("./n", int, doc="pixels of the ball blob"),
        Port("./seen", bool, doc="n >= min_pixels, or a faint smudge"),
        Port("./ms", float, doc="processing time of the last frame, ms")]
    params = [
        Param("h_min", int, default=5, min=0, max=179, doc="hue lower bound (OpenCV 0..179)"),
        Param("h_max", int, default=25, min=0, max=179, doc="hue upper bound"),
        Param("s_min", int, default=80, min=0, max=255, doc="saturation lower bound"),
        Param("v_min", int, default=70, min=0, max=255, doc="value lower bound"),
        Param("min_pixels", int, default=8, min=1, max=100000,
              doc="smallest blob that counts as the ball"),
        Param("faint_contrast", int, default=10, min=0, max=255,
              doc="no blob: a warm smudge this much warmer (R - B) than all around it is the ball "
                  "(far, blurred); 0 off")]

    def step(self):
        t0 = time.perf_counter()
        try:
            view = self.bb.view("Camera/image")
        except followball.Error:  # no frame yet, or a header that lies about its bytes
            return self.publish(None, 0, t0)
        seq, fmt = view.seq, view.header["format"]
        with view as img:
            if fmt == "yuv422":
                img, fmt = cv2.cvtColor(img, cv2.COLOR_YUV2BGR_YUYV), "bgr8"
            if fmt not in ("bgr8", "hsv8"):
                return self.publish(None, seq, t0)
            found = self.detect(img, fmt == "hsv8") or (fmt == "bgr8" and self.faint(img))
        self.publish(found, seq, t0)

    def detect(self, img, is_hsv):
        """As the C++ detector: blobs on a half-resolution grid, then the largest one's box in
        full resolution for its pixel count and centroid (4x less colour conversion)."""
        p = self.param
        lo = np.array([p("h_min"), p("s_min"), p("v_min")], np.uint8)
        hi = np.array([p("h_max"), 255, 255], np.uint8)

        def mask(part):
            part = np.ascontiguousarray(part)
            return cv2.inRange(part if is_hsv else cv2.cvtColor(part, cv2.COLOR_BGR2HSV), lo, hi)
        k, _, stats, _ = cv2.connectedComponentsWithStats(mask(img[::2, ::2]), connectivity=8)
        if k < 2:
            return None
        best = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))  # the largest blob, as in C++
        x, y, w, h = (int(v) for v in stats[best, :4])
        x0, y0 = max(0, 2 * x - 2), max(0, 2 * y - 2)
        box = mask(img[y0:2 * (y + h) + 2, x0:2 * (x + w) + 2])
        n = int(cv2.countNonZero(box))
        if n < p("min_pixels"):
            return None
        m = cv2.moments(box, binaryImage=True)
        return self.normalised((x0 + m["m10"] / m["m00"], y0 + m["m01"] / m["m00"]), img.shape, n)

    def faint(self, bgr):
        """The C++ detector's faint-smudge search (ball_detector.hpp), in numpy."""
        contrast = self.param("faint_contrast")
        if contrast <= 0:
            return None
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
            return None
        y, x = y + r, x + r
        base = box[y, x] - peak
        win = cells[max(0, y - 7):y + 8, max(0, x - 7):x + 8] - base
        wpos = np.clip(win, 0, None)
        if wpos.sum() <= 0:
            return None
        ys, xs = np.mgrid[max(0, y - 7):max(0, y - 7) + win.shape[0],
                          max(0, x - 7):max(0, x - 7) + win.shape[1]]
        cx = float((wpos * (2 * xs + 0.5)).sum() / wpos.sum())
        cy = float((wpos * (2 * ys + 0.5)).sum() / wpos.sum())
        return self.normalised((cx, cy), bgr.shape, 4 * int((win >= peak / 2).sum()))

    @staticmethod
    def normalised(c, shape, n):
        h, w = shape[0], shape[1]
        return ((c[0] - (w - 1) / 2) / (w / 2), (c[1] - (h - 1) / 2) / (h / 2), n)

    def publish(self, found, seq, t0):
        x, y, n = found if found else (0.0, 0.0, 0)
        self.write("./ball", [x, y, float(n), 1.0 if found else 0.0, float(seq)])
        self.write("./x", x)
        self.write("./y", y)
        self.write("./n", n)
        self.write("./seen", bool(found))
        self.write("./ms", (time.perf_counter() - t0) * 1e3)


if __name__ == "__main__":
    raise SystemExit(followball.run(BallPerception))
