#!/usr/bin/python3
"""fb-bench's Python side (bench/python_cases.cpp starts it with the build's followball package):

  python_peer.py calls BB BATCHES N   ns per bb.get / bb.set by name, one figure per batch (JSON)
  python_peer.py echo BB ROUNDS       echoes Ping/x to Pong/x, woken by a subscription
  python_peer.py frames BB FRAMES     ms per frame of the Python BallPerception on Camera/image
"""
import importlib.util
import json
import os
import sys
import time

import followball
from followball import nao


def calls(bb, batches, n):
    bb.set("Py/x", 0.5)
    out = {"get": [], "set": []}
    for b in range(batches + 2):  # two warm-up batches
        t0 = time.perf_counter_ns()
        for _ in range(n):
            bb.get("Py/x")
        t1 = time.perf_counter_ns()
        for _ in range(n):
            bb.set("Py/x", 0.25)
        t2 = time.perf_counter_ns()
        if b >= 2:
            out["get"].append((t1 - t0) / n)
            out["set"].append((t2 - t1) / n)
    print(json.dumps(out))


def echo(bb, rounds):
    sub = bb.subscribe("Ping/x", on="write")
    bb.set("Echo/ready", True)
    k = 1
    while k <= rounds:
        if bb.get("Ping/x") == k:
            bb.set("Pong/x", k)
            k += 1
        elif not sub.wait(10):
            return 1
    return 0


def frames(bb, n):
    import cv2
    cv2.setNumThreads(1)  # per core, as the C++ row
    path = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "python",
                        "ball_perception.py")
    spec = importlib.util.spec_from_file_location("ball_perception", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    p = mod.BallPerception()
    defaults = {q.name: q.default for q in mod.BallPerception.params}
    p.param = defaults.__getitem__  # the contract's defaults, no runtime
    ms = []
    for i in range(n + 10):
        t0 = time.perf_counter_ns()
        with bb.view("Camera/image") as img:
            # where the bench's frame was rendered from: the top camera, head pitch 0.3
            gate = nao.BallGate(width=img.shape[1], height=img.shape[0], pitch=0.3)
            seen = p.detect(img, False, gate)
            if not seen.seen:
                seen = p.faint(img, seen, gate)
        t1 = time.perf_counter_ns()
        if not seen.seen:
            return 6
        if i >= 10:
            ms.append((t1 - t0) / 1e6)
    print(json.dumps({"ms": ms}))
    return 0


def main():
    mode, name = sys.argv[1], sys.argv[2]
    bb = followball.attach(name, "python-bench")
    if mode == "calls":
        return calls(bb, int(sys.argv[3]), int(sys.argv[4]))
    if mode == "echo":
        return echo(bb, int(sys.argv[3]))
    return frames(bb, int(sys.argv[3]))


if __name__ == "__main__":
    raise SystemExit(main())
