#!/usr/bin/env bash
# Median CPU-time ratio B/A of two commands run alternately on one core: the
# way validation/performance/PROFILE.md compares two binaries on this shared
# machine, where back-to-back wall times differ by up to ±30 %.
#   scripts/alternate.sh ROUNDS BIN_A BIN_B [ARGS...]
# Each round runs `BIN_A ARGS` then `BIN_B ARGS` on core 0 (taskset) with one
# rayon thread, timed by `perf stat -e task-clock`; the environment passes
# through (e.g. PROBE=verlet PROBE_N=2000 PROBE_ITERS=1500 for the probe of
# crates/capfilm-studies/benches/probe.rs). Prints the CPU ms of each round
# and the median, min and max of the per-round ratios.
set -euo pipefail
rounds=${1:?usage: alternate.sh ROUNDS BIN_A BIN_B [ARGS...]}
a=${2:?BIN_A}; b=${3:?BIN_B}; shift 3
command -v perf >/dev/null || { echo "alternate.sh: needs perf (apt-get install linux-perf)" >&2; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
cpu() { # BIN ARGS... -> CPU ms
    RAYON_NUM_THREADS=1 taskset -c 0 perf stat -x, -e task-clock -o "$tmp/stat" "$@" >/dev/null 2>&1
    awk -F, '/task-clock/{print $1}' "$tmp/stat"
}
ratios=()
for _ in $(seq 1 "$rounds"); do
    ta=$(cpu "$a" "$@"); tb=$(cpu "$b" "$@")
    printf '%.0f/%.0f ' "$ta" "$tb"
    ratios+=("$(awk -v x="$ta" -v y="$tb" 'BEGIN{printf "%.4f", y / x}')")
done
echo
printf '%s\n' "${ratios[@]}" | sort -n | awk '{r[NR] = $1} END {
    m = (NR % 2) ? r[(NR + 1) / 2] : (r[NR / 2] + r[NR / 2 + 1]) / 2
    printf "median B/A %.4f, min %.4f, max %.4f over %d rounds\n", m, r[1], r[NR], NR }'
