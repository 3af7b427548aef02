#!/usr/bin/env bash
# Output-preservation check for refactors (docs/ARCHITECTURE.md, "Changing the code").
#   scripts/check-outputs.sh DIR            run the reference runs and quick studies into DIR
#   scripts/check-outputs.sh DIR BASELINE   ... and compare DIR with BASELINE byte for byte
# Compared: every run output (final.csv, timeseries.csv, rdf.csv, trajectory.xyz, checkpoints, the
# resolved scene, summary.json) and the numeric columns of the quick studies' CSVs and JSON.
# Exempt: wall-clock columns and keys (listed below), SVG and Markdown (rendered prose).
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:?usage: check-outputs.sh DIR [BASELINE]}
base=${2:-}
cargo build --release -q
bin=${CARGO_TARGET_DIR:-target}/release/capfilm
rm -rf "$out"; mkdir -p "$out"
# the paper's scheme and the list settings of the defaults before multirate (capfilm::scene::PAPER_SCHEME)
paper=(--set dynamics.model=inertial --set solver.method=verlet --set solver.rtol=1e-6
       --set solver.jacobian=auto --set neighbors.skin_fraction=0.2)
# 0. the default run (multirate overdamped) to 1 µs
"$bin" run --out "$out/default" --set output.t_end_s=1e-6 >/dev/null
# 1. the paper scene to 1 µs with the paper's scheme (verlet, 1e-10 s)
"$bin" run --out "$out/verlet" "${paper[@]}" --set output.t_end_s=1e-6 >/dev/null
# 2. an adaptive run with rejections (inertial rosenbrock, 300 particles)
"$bin" run --out "$out/rosenbrock" "${paper[@]}" --set particles.count=300 --set solver.method=rosenbrock \
  --set solver.rtol=1e-3 --set output.t_end_s=5e-7 --set output.interval_s=1e-7 >/dev/null
# 3. dopri5 overdamped (the explicit adaptive engine)
"$bin" run --out "$out/dopri5" "${paper[@]}" --set particles.count=300 --set solver.method=dopri5 \
  --set dynamics.model=overdamped --set solver.rtol=1e-2 --set output.t_end_s=5e-7 >/dev/null
# 4. a checkpointed run, stopped and resumed
# (stopped by the test hook CAPFILM_STOP_AFTER_CHECKPOINTS right after its 2nd checkpoint, exit 3)
CAPFILM_STOP_AFTER_CHECKPOINTS=2 "$bin" run --out "$out/resumed" "${paper[@]}" --set particles.count=300 \
  --set solver.method=rosenbrock --set solver.rtol=1e-3 --set output.t_end_s=5e-7 \
  --set output.checkpoint_interval_s=1.5e-7 >/dev/null || [ $? -eq 3 ]
"$bin" run --resume "$out/resumed" >/dev/null
# 5. the quick studies (numeric columns)
for s in two-particle convergence stability work-precision timestep performance; do
  "$bin" study "$s" --quick --out "$out/study-$s" >/dev/null
done
if [ -n "$base" ]; then
  python3 - "$base" "$out" <<'PY'
import csv, json, os, sys
base, new = sys.argv[1], sys.argv[2]
# wall-clock fields (the machine is shared: they never repeat); everything else must
# The performance study picks which variants get more seeds, and which is "fastest", by wall
# time: those choices are exempt too (its methods.csv is compared on the rows both runs have).
exempt_sub = ("wall", "per_step_us", "particle_steps_per_s", "time_split", "load", "vm_hwm",
              "fastest", "best_adaptive", "vs_lammps", "scaling_exponent", "peak_memory",
              "lammps", "floor", "loop_s", "_us", "speedup", "cost_per_attempt", "pct_",
              # performance.json: present when the wall-time scaling exponent exceeds N log N
              "steeper")
exempt_exact = {"setup_s", "us_per_step", "ns_per_particle_step", "forces_s", "rebuild_s",
                "noise_s", "time_s", "timed_runs",
                # work-precision.json: its --json keys chosen or measured by wall time
                "headline", "winners", "seconds",
                # summary.json: how many outputs the helper thread took, which depends on
                # when it was free (run/record.rs), not on the results
                "outputs_on_helper"}
def is_exempt(k):
    k = k.lower()
    return k in exempt_exact or any(e in k for e in exempt_sub)
def strip(o):
    if isinstance(o, dict): return {k: strip(v) for k, v in o.items() if not is_exempt(k)}
    if isinstance(o, list): return [strip(v) for v in o]
    return o
def load(path):
    if path.endswith(".json"):
        with open(path) as f: return strip(json.load(f))
    if path.endswith(".csv") and "/study-" in path:
        with open(path, newline="") as f: rows = list(csv.reader(f))
        if not rows: return rows
        keep = [i for i, h in enumerate(rows[0]) if not is_exempt(h)]
        # rows are compared as a set: some studies order rows by wall time
        return sorted([r[i] for i in keep if i < len(r)] for r in rows)
    if os.path.basename(path).startswith("checkpoint"):
        # MAGIC line, u64 length + JSON metadata (wall time inside: stripped), u64 count + f64 state
        with open(path, "rb") as f: b = f.read()
        k = b.index(b"\n") + 1
        m = int.from_bytes(b[k:k + 8], "little")
        return (b[:k], strip(json.loads(b[k + 8:k + 8 + m])), b[k + 8 + m:])
    with open(path, "rb") as f: return f.read()
bad = 0; n = 0
for root, _, files in os.walk(base):
    for fn in files:
        # the LAMMPS side by side is timings only (and absent where LAMMPS is not installed)
        if fn.endswith((".svg", ".md")) or fn.startswith("lammps"): continue
        p = os.path.join(root, fn); q = os.path.join(new, os.path.relpath(p, base))
        n += 1
        if not os.path.exists(q): print("missing:", q); bad += 1; continue
        a, b = load(p), load(q)
        if p.endswith("study-performance/methods.csv"):
            a, b = [r for r in a if r in b], [r for r in b if r in a]
        if a != b: print("differs:", os.path.relpath(p, base)); bad += 1
for root, _, files in os.walk(new):
    for fn in files:
        q = os.path.join(root, fn)
        if not fn.endswith((".svg", ".md")) and not os.path.exists(os.path.join(base, os.path.relpath(q, new))):
            print("new file:", os.path.relpath(q, new))
print(f"{n} files compared, {bad} differ")
sys.exit(1 if bad else 0)
PY
fi
