#!/usr/bin/env python3
"""Turns fb-bench's JSON into a Markdown table (ratios ours/peer) and PNG plots (gnuplot)."""
import json
import os
import subprocess
import sys

src, out = sys.argv[1], sys.argv[2]
data = json.load(open(src))
rows = data["rows"]


def val(r, q):
    # Keys are QUANTILE_UNIT: us, ns, ms, x, and the recorder's and fb-web's pct_core, MB_per_s...
    for k, v in r.items():
        if k.startswith(q + "_"):
            return v, k[len(q) + 1:]
    return None, None


def find(case, system):
    for r in rows:
        if r["case"] == case and r["system"] == system:
            return r
    return None


def ratio(case, ours, peer):
    a, b = find(case, ours), find(case, peer)
    if not a or not b:
        return None
    return val(a, "p50")[0] / val(b, "p50")[0]


md = [f"Machine: {data['machine']}" + (" (quick run: few samples)" if data.get("quick") else ""), ""]
md += ["| case | system | p50 | p90 | p99 | max | unit | n |", "|---|---|---:|---:|---:|---:|---|---:|"]
for r in rows:
    p50, u = val(r, "p50")
    md.append(f"| {r['case']} | {r['system']} | {p50:.3f} | {val(r,'p90')[0]:.3f} | "
              f"{val(r,'p99')[0]:.3f} | {val(r,'max')[0]:.3f} | {u} | {r['n']} |")
md += ["", "Ratios of p50 (ours / reference; targets in brackets):", ""]
for case, ours, peer, target in [
        ("pingpong_8B", "fb-blocking", "limit-futex", "<= 1.15"),
        ("pingpong_8B", "fb-blocking", "iceoryx-waitset", "0.6 withdrawn: at the futex limit"),
        ("pingpong_8B", "fb-spin", "limit-spin", "<= 2"),
        ("pingpong_8B", "fb-spin", "iceoryx-spin", ""),
        ("pingpong_8B", "fb-blocking", "cyclonedds", ""),
        ("pingpong_8B", "fb-bridge-x2", "cyclonedds", "<= 1.5"),
        ("pingpong_8B", "fb-bridge-x2-secure", "fb-bridge-x2", ""),
        ("pingpong_8B", "fb-bridge-x2", "cyclonedds-ddsperf", "<= 2.5"),
        ("pingpong_8B", "cyclonedds", "cyclonedds-ddsperf", ""),
        ("payload_921600", "fb-blob", "memcpy", ""),
        ("payload_921600", "fb-blob", "iceoryx-loan", ""),
        ("payload_4194304", "fb-blob", "memcpy", ""),
        ("mcap_write_mb_per_s_10000B", "fb_mcap none", "write(2)", ""),
        ("mcap_write_mb_per_s_100B", "fb_mcap none", "write(2)", ""),
        ("web_write_to_browser", "fb-web", "limit-rate-cap", "<= 1.5"),
        ("step_jitter_10hz", "fb", "limit-nanosleep", "<= 1.2"),
        ("step_jitter_100hz", "fb", "limit-nanosleep", "<= 1.2"),
        ("step_jitter_1000hz", "fb", "limit-nanosleep", "<= 1.2"),
        ("fanout_64", "fb-blocking", "limit-futex", ""),
        ("fanout_64", "fb-blocking-writer", "limit-futex-writer", ""),
        ("python_get", "python", "c++", ""),
        ("python_set", "python", "c++", ""),
        ("python_wakeup_rtt", "python-echo", "c++-echo", ""),
        ("ballperception_frame", "python", "fb-bgr", ""),
        ("followball_time_to_ball", "fb-remote", "fb", "<= 1.2"),
        ("followball_time_to_ball", "fb-remote-wifi50", "fb", "<= 1.5"),
        ("followball_time_to_ball", "fb-remote-wifi100", "fb", ""),
        ("camera_to_head_command", "fb-remote", "fb", "")]:
    x = ratio(case, ours, peer)
    if x is not None:
        md.append(f"- {case}: {ours} / {peer} = **{x:.2f}**" + (f" [{target}]" if target else ""))
# Aims on a figure of their own (not a ratio): the bridge's share of a 20 kHz offer, the
# lockstep scenario's real-time factor, the SCHED_FIFO writer's cost with 64 subscribers.
for case, system, target, scale, unit in [
        ("bridge_updates_20000", "fb-bridge", ">= 95%", 100 / 20000, "%"),
        ("followball_rtf", "fb-eval", ">= 25x", 1, "x"),
        ("fanout_64", "fb-blocking-writer-fifo", "<= 70 us", 1, " us")]:
    r = find(case, system)
    if r:
        md.append(f"- {case}: {system} = **{val(r, 'p50')[0] * scale:.1f}{unit}** [{target}]")
a, b = find("payload_921600", "fb-blob"), find("payload_8", "fb-blob")
if a and b:
    md.append(f"- fb-blob 640x480x3 frame / 8 B = **{val(a,'p50')[0]/val(b,'p50')[0]:.2f}** [<= 2]")
md += ["", "Methods:", ""]
seen = set()
for r in rows:
    key = (r["case"].rstrip("0123456789_hzB"), r["system"])
    if key in seen:
        continue
    seen.add(key)
    md.append(f"- `{r['case']}` / `{r['system']}`: {r['method']}")
open(os.path.join(out, "latest.md"), "w").write("\n".join(md) + "\n")


def gnuplot(script):
    try:
        subprocess.run(["gnuplot"], input=script.encode(), check=True)
    except (OSError, subprocess.CalledProcessError) as e:
        print(f"report.py: gnuplot failed: {e}", file=sys.stderr)


# 1. ping-pong latency distribution per system (p50 / p90 / p99), log scale.
pp = [r for r in rows if r["case"] == "pingpong_8B"]
if pp:
    dat = os.path.join(out, "pingpong.dat")
    with open(dat, "w") as f:
        for r in pp:
            f.write(f"\"{r['system']}\" {r['p50_us']} {r['p90_us']} {r['p99_us']}\n")
    gnuplot(f"""set terminal pngcairo size 900,500
set output '{out}/pingpong.png'
set title 'Cross-process ping-pong RTT, 8 bytes ({data['machine']})' noenhanced
set style data histograms
set style histogram clustered gap 1
set style fill solid 0.8 border -1
set logscale y
set ylabel 'round trip [us]'
set xtics rotate by -30 noenhanced
set key top left
plot '{dat}' using 2:xtic(1) title 'p50', '' using 3 title 'p90', '' using 4 title 'p99'
""")
# 2. cost against payload size.
series = {}
for r in rows:
    if r["case"].startswith("payload_"):
        series.setdefault(r["system"], []).append((int(r["case"].split("_")[1]), r["p50_us"]))
if series:
    plots = []
    for sys_, pts in series.items():
        dat = os.path.join(out, f"payload_{sys_}.dat")
        with open(dat, "w") as f:
            for b, v in sorted(pts):
                f.write(f"{b} {v}\n")
        plots.append(f"'{dat}' using 1:2 with linespoints title '{sys_}'")
    gnuplot(f"""set terminal pngcairo size 900,500
set output '{out}/payload.png'
set title 'Publish N bytes, echo answers: p50 round trip'
set logscale xy
set xlabel 'payload [bytes]'
set ylabel 'round trip p50 [us]'
set key top left
plot {', '.join(plots)}
""")
# 3. fan-out: latency to the last subscriber and writer cost against subscribers.
fan = sorted((int(r["case"].split("_")[1]), r) for r in rows
             if r["case"].startswith("fanout_") and r["system"] == "fb-blocking")
if fan:
    dat = os.path.join(out, "fanout.dat")
    with open(dat, "w") as f:
        for k, r in fan:
            w = find(f"fanout_{k}", "fb-blocking-writer")
            f.write(f"{k} {r['p50_us']} {r['p99_us']} {w['p50_us'] if w else 0}\n")
    gnuplot(f"""set terminal pngcairo size 900,500
set output '{out}/fanout.png'
set title 'Fan-out to k subscriber processes (2 cores)'
set logscale xy
set xlabel 'subscribers'
set ylabel 'us'
set key top left
plot '{dat}' using 1:2 with linespoints title 'latency to last wake p50', '' using 1:3 with linespoints title 'latency to last wake p99', '' using 1:4 with linespoints title 'writer cost p50'
""")
# 4. variables: lookup and write cost against table size.
vs = sorted((int(r["case"].split("_")[1]), r) for r in rows if r["case"].startswith("vars_") and r["system"] == "fb-lookup")
if vs:
    dat = os.path.join(out, "vars.dat")
    with open(dat, "w") as f:
        for k, r in vs:
            w = find(f"vars_{k}", "fb-write")
            f.write(f"{k} {r['p50_ns']} {w['p50_ns'] if w else 0}\n")
    gnuplot(f"""set terminal pngcairo size 900,500
set output '{out}/vars.png'
set title 'Cost against number of variables'
set logscale x
set xlabel 'variables declared'
set ylabel 'ns (p50, includes the clock read)'
set yrange [0:*]
plot '{dat}' using 1:2 with linespoints title 'find(name)', '' using 1:3 with linespoints title 'write(handle)'
""")
print("\n".join(md))
