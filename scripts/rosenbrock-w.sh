#!/usr/bin/env bash
# Two choices of the defaults, side by side on the paper scene (docs/DESIGN.md §17, "The default
# method"): the paper's scheme with its own 0.2 R list skin (capfilm::scene::PAPER_SCHEME) and
# with the multirate default's 0.8 R; rosenbrock with `solver.jacobian=auto` (every pair, one
# global Cholesky) and with the default `auto-short-range`. To 10 µs, seed 1, ROUNDS interleaved
# rounds (default 2), one thread each; prints the wall times and the medians.
#   scripts/rosenbrock-w.sh DIR
set -euo pipefail
out=${1:?usage: rosenbrock-w.sh DIR}
rounds=${ROUNDS:-2}
bin=${CAPFILM:-target/release/capfilm}
declare -A cfg
cfg[paper]="--set dynamics.model=inertial --set solver.method=verlet --set neighbors.skin_fraction=0.2"
cfg[paper-skin08]="--set dynamics.model=inertial --set solver.method=verlet"
cfg[ros-auto]="--set solver.method=rosenbrock --set solver.jacobian=auto"
cfg[ros-default]="--set solver.method=rosenbrock"
order="paper paper-skin08 ros-auto ros-default"
declare -A walls
for r in $(seq 1 "$rounds"); do
  for k in $order; do
    s=$(date +%s.%N)
    RAYON_NUM_THREADS=1 "$bin" run --out "$out/$k-r$r" --set seed=1 ${cfg[$k]} >/dev/null 2>&1
    w=$(echo "$(date +%s.%N) - $s" | bc)
    walls[$k]="${walls[$k]:-} $w"
    echo "round $r $k: $w s"
  done
done
for k in $order; do
  echo "$k median: $(echo ${walls[$k]} | tr ' ' '\n' | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}') s"
done
echo "load: $(cut -d' ' -f1-3 /proc/loadavg)"
