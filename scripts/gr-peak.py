#!/usr/bin/env python3
"""The g(r) contact peak of run directories, as `capfilm study performance --targets` takes it.

  scripts/gr-peak.py [--against DIR,DIR,...] DIR [DIR ...]

For each run directory (rdf.csv, summary.json): the maximum of g over r/d in [0.8, 1.2] and its
position; then mean ± sd of the heights and of the final IOF and NBL, and with --against (the
runs of another configuration) z = (difference of the means) / sqrt(s1²/n1 + s2²/n2) for each.
Standard library only (docs/DESIGN.md §17, "Stop 26", the eight-seed table).
"""
import csv
import json
import math
import statistics
import sys


def run(d):
    with open(f"{d}/rdf.csv") as f:
        rows = list(csv.DictReader(f))
    g = [c for c in rows[0] if c != "r_over_d"][0]
    height, pos = max((float(r[g]), float(r["r_over_d"])) for r in rows
                      if 0.8 <= float(r["r_over_d"]) <= 1.2)
    with open(f"{d}/summary.json") as f:
        fin = json.load(f)["final"]
    return height, pos, fin["iof"], fin["nbl"]


def z(a, b):
    se = math.sqrt(statistics.variance(a) / len(a) + statistics.variance(b) / len(b))
    return (statistics.fmean(a) - statistics.fmean(b)) / se


def main():
    args = sys.argv[1:]
    against = None
    if args[:1] == ["--against"]:
        against = [run(d) for d in args[1].split(",")]
        args = args[2:]
    if not args:
        sys.exit(__doc__)
    runs = [run(d) for d in args]
    for d, r in zip(args, runs):
        print(f"{d}: peak {r[0]:.1f} at r/d {r[1]:.4f}, IOF {r[2]:.4f}, NBL {r[3]:.4f}")
    for k, name in enumerate(["peak height", "", "final IOF", "final NBL"]):
        if not name:
            continue
        v = [r[k] for r in runs]
        line = f"{name}: {statistics.fmean(v):.4g} ± {statistics.stdev(v):.3g} ({len(v)} runs)"
        if against:
            line += f", z {z(v, [r[k] for r in against]):.2f}"
        print(line)


if __name__ == "__main__":
    main()
