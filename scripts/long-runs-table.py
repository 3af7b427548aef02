#!/usr/bin/env python3
"""The table of a long-runs directory (validation/performance/long-runs/*/README.md).

  scripts/long-runs-table.py DIR REF [OTHER] [--times 1e-6,1e-5,...]

DIR, REF and OTHER hold seed-K/ run directories (timeseries.csv, summary.json). For each time,
the output nearest it in the timeseries.csv of every seed still running then (the seeds
column counts them); mean ± sd over those seeds of DIR (sd 0 for one); the means
of REF; z = (mean_DIR − mean_REF) / sqrt(s_DIR²/n_DIR + s_REF²/n_REF) for IOF and NBL; the means
of OTHER when given. Then each seed's wall time (summary.json) and their median. Standard library
only.
"""
import csv
import json
import math
import os
import statistics
import sys


def seeds(d):
    out = []
    for name in sorted(os.listdir(d)):
        p = os.path.join(d, name)
        if name.startswith("seed-") and os.path.isfile(os.path.join(p, "timeseries.csv")):
            out.append(p)
    if not out:
        sys.exit(f"{d}: no seed-K/timeseries.csv")
    return out


def nearest(rows, t):
    return min(rows, key=lambda r: abs(math.log(float(r["t_s"]) or 1e-30) - math.log(t)))


def at(d, t, key):
    """The values of `key` at the output nearest t of every seed still running at t (a run
    stopped early, `output.stop_at_largest_cluster`, has no output within 5 % of t)."""
    vals = []
    for s in seeds(d):
        with open(os.path.join(s, "timeseries.csv")) as f:
            rows = list(csv.DictReader(f))
        if float(rows[-1]["t_s"]) * 1.05 < t:
            continue
        vals.append(float(nearest(rows, t)[key]))
    return vals


def ms(v):
    if not v:
        return math.nan, math.nan
    m = statistics.fmean(v)
    sd = statistics.stdev(v) if len(v) > 1 else 0.0
    return m, sd


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--times")]
    times = [1e-6, 1e-5, 1e-4, 2e-4, 5.01e-4, 1e-3]
    for a in sys.argv[1:]:
        if a.startswith("--times"):
            times = [float(x) for x in a.split("=", 1)[1].split(",")]
    if len(args) < 2:
        sys.exit(__doc__)
    d, ref = args[0], args[1]
    other = args[2] if len(args) > 2 else None
    head = "| t (s) | seeds | IOF | NBL | clusters | largest cluster | reference IOF / NBL | z IOF / NBL |"
    rule = "| --- | --- | --- | --- | --- | --- | --- | --- |"
    if other:
        head += " other IOF / NBL |"
        rule += " --- |"
    print(head)
    print(rule)
    for t in times:
        cells = [f"{t:g}", str(len(at(d, t, "iof")))]
        z = []
        refm = []
        for key in ("iof", "nbl", "clusters", "largest_cluster"):
            v = at(d, t, key)
            m, sd = ms(v)
            cells.append(f"{m:.3f} ± {sd:.3f}" if key in ("iof", "nbl") else f"{m:.1f} ± {sd:.1f}")
            if key in ("iof", "nbl"):
                r = at(ref, t, key)
                rm, rsd = ms(r)
                refm.append(f"{rm:.3f}")
                se = math.sqrt(sd**2 / len(v) + rsd**2 / len(r)) if v and r else math.nan
                z.append(f"{(m - rm) / se:+.1f}" if se > 0 else "–")
        cells.append(" / ".join(refm))
        cells.append(" / ".join(z))
        if other:
            cells.append(" / ".join(f"{ms(at(other, t, k))[0]:.3f}" for k in ("iof", "nbl")))
        print("| " + " | ".join(cells) + " |")
    walls = []
    for s in seeds(d):
        with open(os.path.join(s, "summary.json")) as f:
            walls.append(json.load(f)["wall_time_s"])
    print()
    print("wall times (s): " + ", ".join(f"{w:.1f}" for w in walls)
          + f"; median {statistics.median(walls):.1f}")


if __name__ == "__main__":
    main()
