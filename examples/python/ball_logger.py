#!/usr/bin/python3
"""Logs what BallPerception sees and where the robot walks (fb-sim's sim/robot), one line per
percept; with --plot FILE, draws BallPerception/x over time and the trajectory with matplotlib
if it is installed (and says so, and skips it, if not).

    examples/python/ball_logger.py -b followball --samples 100 --plot ball.png
"""
import argparse
import os
import sys

try:
    import followball
except ImportError:  # run from a source tree: the package is in the build folder
    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "build", "python"))
    import followball


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("-b", "--blackboard", default=None)
    ap.add_argument("--samples", type=int, default=0, help="stop after this many (0: never)")
    ap.add_argument("--timeout", type=float, default=None, help="stop after this long idle, s")
    ap.add_argument("--plot", default=None, help="write a plot here (needs matplotlib)")
    a = ap.parse_args()
    try:
        bb = followball.attach(a.blackboard, "ball_logger")
        percepts = bb.watch("BallPerception/ball", on="write", timeout=a.timeout)
    except followball.Error as e:
        print(f"ball_logger: {e}", file=sys.stderr)
        return e.exit_status
    t, xs, path = [], [], []
    try:
        for s in percepts:
            x, y, n, seen, frame = s.value
            robot = bb.get("sim/robot") if bb.list("sim/robot") else None
            t.append(s.stamp_ns / 1e9)
            xs.append(x if seen else float("nan"))
            if robot:
                path.append(robot[:2])
            print(f"{t[-1]:8.2f} s  frame {int(frame):5d}  "
                  + (f"x {x:+.3f} y {y:+.3f} n {int(n):5d}" if seen else "no ball")
                  + (f"  robot {robot[0]:+.2f} {robot[1]:+.2f}" if robot else ""), flush=True)
            if a.samples and len(t) >= a.samples:
                break
    except KeyboardInterrupt:
        pass
    except followball.Error as e:  # fbd went away
        print(f"ball_logger: {e}", file=sys.stderr)
    if a.plot:
        plot(a.plot, t, xs, path)
    return 0


def plot(file, t, xs, path):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("ball_logger: no matplotlib: no plot", file=sys.stderr)
        return
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    a1.plot(t, xs)
    a1.set_xlabel("blackboard time, s")
    a1.set_ylabel("BallPerception/x")
    if path:
        a2.plot([p[0] for p in path], [p[1] for p in path])
        a2.set_aspect("equal")
        a2.set_title("sim/robot")
    fig.savefig(file)


if __name__ == "__main__":
    raise SystemExit(main())
