#!/bin/sh
# Cyclone DDS's own latency test as the reference row: `ddsperf ping waitset` against
# `ddsperf pong waitset`, two processes on daemon/bridge/loopback.xml (the bridges' config).
#   ddsperf_pp.sh SECONDS LOOPBACK_XML
# Prints one line as the other peers do: p50 p90 p99 max mean n (microseconds): the median over
# ddsperf's one-second reports of their 50/90/99% (the first second, discovery, left out), the
# largest max, the mean of the means, the round trips counted.
set -eu
secs="$1"; export CYCLONEDDS_URI="file://$2"
command -v ddsperf > /dev/null || exit 1
out=$(mktemp)
timeout $((secs + 5)) ddsperf -D $((secs + 2)) pong waitset > /dev/null 2>&1 &
timeout $((secs + 4)) ddsperf -D "$secs" ping waitset > "$out" 2>&1 || true
wait
awk '/ size [0-9]+ mean / {
  for (i = 1; i <= NF; i++) {
    v = $(i + 1); sub(/us$/, "", v)
    if ($i == "mean") m[n] = v; else if ($i == "50%") a[n] = v; else if ($i == "90%") b[n] = v
    else if ($i == "99%") c[n] = v; else if ($i == "max") x[n] = v; else if ($i == "cnt") k[n] = $(i + 1)
  }
  n++
}
function med(arr, lo, hi,   t, i, j, cnt, s) {
  cnt = 0; for (i = lo; i < hi; i++) s[cnt++] = arr[i]
  for (i = 0; i < cnt; i++) for (j = i + 1; j < cnt; j++) if (s[j] + 0 < s[i] + 0) { t = s[i]; s[i] = s[j]; s[j] = t }
  return s[int(cnt / 2)]
}
END {
  if (n < 2) exit 1
  mx = 0; mm = 0; cn = 0
  for (i = 1; i < n; i++) { if (x[i] + 0 > mx) mx = x[i] + 0; mm += m[i]; cn += k[i] }
  printf "%s %s %s %.3f %.3f %d\n", med(a, 1, n), med(b, 1, n), med(c, 1, n), mx, mm / (n - 1), cn
}' "$out"
rm -f "$out"
