#!/usr/bin/env bash
# Median time ratio B/A of two commands run alternately: the way
# validation/performance/PROFILE.md compares two binaries (or one binary at
# two thread counts) on this shared machine, where back-to-back wall times
# differ by up to ±30 %.
#   scripts/alternate.sh ROUNDS BIN_A BIN_B [ARGS...]
# Each round runs `BIN_A ARGS` then `BIN_B ARGS`, timed by `perf stat`; the
# environment passes through (e.g. PROBE=verlet PROBE_N=2000 PROBE_ITERS=1500
# for the probe of crates/capfilm-studies/benches/probe.rs).
#   THREADS_A, THREADS_B  rayon threads of each command (default 1). With 1
#                         and 1, both run on core 0 (taskset) and the CPU time
#                         (task-clock) is compared; otherwise the wall time
#                         (duration_time), on every core.
#   CLEAN=DIR             removed before every run (for `capfilm run --out DIR`,
#                         which refuses a directory that exists).
# Prints the ms of each round and the median, min and max of the per-round
# ratios.
set -euo pipefail
rounds=${1:?usage: alternate.sh ROUNDS BIN_A BIN_B [ARGS...]}
a=${2:?BIN_A}; b=${3:?BIN_B}; shift 3
ta_threads=${THREADS_A:-1}; tb_threads=${THREADS_B:-1}
command -v perf >/dev/null || { echo "alternate.sh: needs perf (apt-get install linux-perf)" >&2; exit 2; }
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
if [ "$ta_threads" = 1 ] && [ "$tb_threads" = 1 ]; then
    event=task-clock; pin=(taskset -c 0); unit=1; what="CPU"
else
    event=duration_time; pin=(); unit=1000000; what="wall"
fi
run() { # THREADS BIN ARGS... -> ms
    local threads=$1; shift
    [ -n "${CLEAN:-}" ] && rm -rf "$CLEAN"
    RAYON_NUM_THREADS=$threads ${pin[@]+"${pin[@]}"} perf stat -x, -e "$event" -o "$tmp/stat" "$@" >/dev/null 2>&1
    awk -F, -v e="$event" -v u="$unit" '$3 == e || $3 ~ "^"e {printf "%.3f", $1 / u}' "$tmp/stat"
}
ratios=()
for _ in $(seq 1 "$rounds"); do
    ta=$(run "$ta_threads" "$a" "$@"); tb=$(run "$tb_threads" "$b" "$@")
    printf '%.0f/%.0f ' "$ta" "$tb"
    ratios+=("$(awk -v x="$ta" -v y="$tb" 'BEGIN{printf "%.4f", y / x}')")
done
echo "($what ms, A/B)"
printf '%s\n' "${ratios[@]}" | sort -n | awk '{r[NR] = $1} END {
    m = (NR % 2) ? r[(NR + 1) / 2] : (r[NR / 2] + r[NR / 2 + 1]) / 2
    printf "median B/A %.4f, min %.4f, max %.4f over %d rounds\n", m, r[1], r[NR], NR }'
