#!/usr/bin/env bash
# The integration methods side by side on the 5 um line-of-sight cut-off scene (the screening
# study's most ordered rule; not the default): seed 1, to T (default 2 us), one thread each,
# two interleaved rounds, then a Markdown table of the medians (validation/performance/methods-5um.md).
#   scripts/methods-5um.sh DIR            run into DIR and print the table
#   scripts/methods-5um.sh DIR --table    only print the table of the runs already in DIR
set -euo pipefail
cd "$(dirname "$0")/.."
dir=${1:?usage: methods-5um.sh DIR [--table]}
T=${T:-2e-6}
bin=${CAPFILM:-target/release/capfilm}
# the list settings it was made with (the defaults before multirate: capfilm::scene::PAPER_SCHEME)
scene="--set dynamics.model=inertial --set solver.rtol=1e-6 --set solver.jacobian=auto --set neighbors.skin_fraction=0.2 --set capillary.neighbors=cutoff --set capillary.cutoff_m=5e-6 --set output.t_end_s=$T --set seed=1"
declare -A cfg
cfg[verlet-1e-10]="--set solver.method=verlet --set solver.dt_s=1e-10"
cfg[verlet-1e-9]="--set solver.method=verlet --set solver.dt_s=1e-9"
cfg[ros-1e-2]="--set solver.method=rosenbrock --set dynamics.model=overdamped --set solver.rtol=1e-2"
cfg[mr-1e-1]="--set solver.method=multirate --set dynamics.model=overdamped --set solver.jacobian=short-range --set neighbors.skin_fraction=0.8 --set solver.rtol=1e-1"
cfg[mr-1e-2]="--set solver.method=multirate --set dynamics.model=overdamped --set solver.jacobian=short-range --set neighbors.skin_fraction=0.8 --set solver.rtol=1e-2"
order="verlet-1e-10 verlet-1e-9 ros-1e-2 mr-1e-1 mr-1e-2"
if [ "${2:-}" != "--table" ]; then
  [ -x "$bin" ] || cargo build --release -q
  mkdir -p "$dir"
  for round in 1 2; do
    for k in $order; do
      # shellcheck disable=SC2086
      RAYON_NUM_THREADS=1 "$bin" run --out "$dir/$k-r$round" $scene ${cfg[$k]} >/dev/null
    done
  done
fi
python3 - "$dir" $order <<'PY'
import csv, json, statistics, sys, os
d, keys = sys.argv[1], sys.argv[2:]
rows = {}
for k in keys:
    runs = [os.path.join(d, f"{k}-r{r}") for r in (1, 2) if os.path.exists(os.path.join(d, f"{k}-r{r}", "summary.json"))]
    walls, last = [], None
    for r in runs:
        s = json.load(open(os.path.join(r, "summary.json")))
        walls.append(s["wall_time_s"])
        last = (s["solver"], list(csv.DictReader(open(os.path.join(r, "timeseries.csv"))))[-1])
    rows[k] = (statistics.median(walls), walls, last)
ref = rows[keys[0]][0]
v9 = rows[keys[1]][0]
print("| configuration | accepted / rejected | f-evals | wall (s), rounds | median wall | vs verlet 1e-10 | vs verlet 1e-9 | final IOF / NBL |")
print("| --- | --- | --- | --- | --- | --- | --- | --- |")
for k in keys:
    med, walls, (s, r) = rows[k]
    print(f"| {k} | {s['accepted_steps']} / {s['rejected_steps']} | {s['f_evals']} | {', '.join(f'{w:.1f}' for w in walls)} | {med:.1f} | {ref / med:.2f}× | {v9 / med:.2f}× | {float(r['iof']):.3f} / {float(r['nbl']):.3f} |")
PY
