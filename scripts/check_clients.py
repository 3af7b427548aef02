#!/usr/bin/env python3
"""Read capfilm runs back with ASE and OVITO and check what they see.

Usage: check_clients.py RUN_DIR [RUN_DIR ...]   (run by scripts/check-clients.sh)

For each run directory (a finished `capfilm run --out DIR`), both clients
read `trajectory.xyz` and the script asserts:

* the frame count and each frame's time against the output grid of
  `scene.resolved.toml` (output.t_end_s, interval_s, trajectory_interval_s,
  time_grid, points_per_decade; the same formula as `capfilm::run::output_times`);
* the last frame (t = t_end) against `final.csv`: ids, positions and radii;
* every frame's cell (the box side, z nominal) and pbc against the scene
  (`box.side_m`, `box.boundary`);
* the species: the symbols are the documented element symbols
  (species index 0 -> Au, 1 -> W, ...), the comment line's `species_map`
  and length unit are there, each particle's symbol is the one of its
  radius in `particles.radii_m`, and the number of types (1 for mono,
  2 for binary: ASE symbols and OVITO particle types) is the number of radii,
  each OVITO type with its own colour.

Tolerances: the file prints every float in shortest round-trip form, so a
reader that parses into float64 must give back the exact value; the
assertion allows 2 ulp of the largest magnitude (the parse of a correctly
rounded decimal is exact, the margin covers a reader that goes through
one more rounding). A reader that stores float32 gets half an ulp of
float32 at that magnitude instead; the dtype each client used is printed.
"""

import csv
import math
import sys
import tomllib
from pathlib import Path

import numpy as np

# src/output/xyz_species.rs: XYZ_SYMBOLS (first entries)
XYZ_SYMBOLS = ["Au", "W", "Ni", "Fe", "Mn", "Pd", "Ag", "Pb"]


def fail(msg):
    raise AssertionError(msg)


def check(cond, msg):
    if not cond:
        fail(msg)


def output_times(o):
    """capfilm::run::output_times."""
    t = [0.0]
    t_end, dt = o["t_end_s"], o["interval_s"]
    if o.get("time_grid", "linear") == "linear":
        k = max(round(t_end / dt), 1)
        for i in range(1, k + 1):
            ti = i * dt
            if ti < t_end * (1.0 - 1e-12):
                t.append(ti)
    else:
        ppd = o["points_per_decade"]
        m = max(math.ceil(math.log10(t_end / dt) * ppd), 0)
        for i in range(m):
            ti = dt * 10.0 ** (i / ppd)
            if ti < t_end * (1.0 - 1e-12):
                t.append(ti)
    t.append(t_end)
    return t


def frame_times(o):
    """Times of the trajectory frames (capfilm::run::frame_stride)."""
    times = output_times(o)
    ti = o.get("trajectory_interval_s")
    if ti is not None and ti <= 0:
        return []
    stride = 1
    if ti is not None and o.get("time_grid", "linear") == "linear":
        stride = max(round(ti / o["interval_s"]), 1)
    return [t for k, t in enumerate(times) if k % stride == 0]


def tolerance(array, scale):
    a = np.asarray(array)
    if a.dtype == np.float32:
        return 0.5 * np.finfo(np.float32).eps * scale
    return 2.0 * np.spacing(scale)


def read_final(run):
    with open(run / "final.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    ids = np.array([int(r["id"]) for r in rows])
    xy = np.array([[float(r["x_m"]), float(r["y_m"])] for r in rows])
    radius = np.array([float(r["radius_m"]) for r in rows])
    return ids, xy, radius


class Expected:
    def __init__(self, run):
        self.run = run
        scene = tomllib.loads((run / "scene.resolved.toml").read_text())
        self.scene = scene
        self.side = scene["box"]["side_m"]
        self.periodic = scene["box"]["boundary"] == "periodic"
        self.times = frame_times(scene["output"])
        self.radii = scene["particles"]["radii_m"]
        self.ids, self.xy, self.radius = read_final(run)
        self.n = len(self.ids)
        check(
            self.n == scene["particles"]["count"],
            f"{run}: final.csv has {self.n} rows, the scene {scene['particles']['count']} particles",
        )
        self.species_map = " ".join(f"{s}:{XYZ_SYMBOLS[s]}" for s in range(len(self.radii)))


def check_frame(name, exp, k, t, cell, pbc, pos, radius, ids, symbols):
    """Checks common to both clients for frame k."""
    where = f"{exp.run.name}: {name}: frame {k}"
    tt = exp.times[k]
    check(
        abs(t - tt) <= 2.0 * np.spacing(max(tt, 1e-300)),
        f"{where}: Time = {t!r}, the output grid says {tt!r}",
    )
    cell = np.asarray(cell, dtype=float)
    want_cell = np.diag([exp.side, exp.side, exp.side])
    check(
        np.array_equal(cell, want_cell),
        f"{where}: cell {cell.tolist()} is not diag({exp.side}) x 3",
    )
    want_pbc = [exp.periodic, exp.periodic, False]
    check(list(map(bool, pbc)) == want_pbc, f"{where}: pbc {list(pbc)}, want {want_pbc}")
    check(len(pos) == exp.n, f"{where}: {len(pos)} particles, want {exp.n}")
    check(np.array_equal(np.asarray(ids), np.arange(exp.n)), f"{where}: ids are not 0..N-1")
    check(np.all(np.asarray(pos)[:, 2] == 0.0), f"{where}: z is not 0")
    if exp.periodic:
        p = np.asarray(pos)[:, :2]
        check(
            np.all((p >= 0.0) & (p < exp.side)),
            f"{where}: periodic positions not wrapped into [0, L)",
        )
    rtol = tolerance(radius, max(exp.radii))
    for i, (s, r) in enumerate(zip(symbols, radius)):
        near = [k for k, rk in enumerate(exp.radii) if abs(float(r) - rk) <= rtol]
        check(len(near) == 1, f"{where}: particle {i} has radius {r}, not one of {exp.radii}")
        want = XYZ_SYMBOLS[near[0]]
        check(want == s, f"{where}: particle {i} of radius {r} is '{s}', want '{want}'")


def check_last(name, exp, pos, radius):
    where = f"{exp.run.name}: {name}: last frame vs final.csv"
    tol = tolerance(pos, exp.side)
    dev = np.max(np.abs(np.asarray(pos)[:, :2] - exp.xy))
    check(dev <= tol, f"{where}: positions differ by {dev:e} m (tolerance {tol:e})")
    rtol = tolerance(radius, max(exp.radii))
    rdev = np.max(np.abs(np.asarray(radius) - exp.radius))
    check(rdev <= rtol, f"{where}: radii differ by {rdev:e} m (tolerance {rtol:e})")
    return dev, f"positions {np.asarray(pos).dtype}, radii {np.asarray(radius).dtype}"


def check_ase(exp):
    import ase.io

    frames = ase.io.read(exp.run / "trajectory.xyz", index=":")
    check(
        len(frames) == len(exp.times),
        f"{exp.run.name}: ASE reads {len(frames)} frames, the output grid has {len(exp.times)}",
    )
    kinds = set()
    for k, a in enumerate(frames):
        check(
            a.info.get("length_unit") == "m" and a.info.get("time_unit") == "s",
            f"{exp.run.name}: ASE frame {k}: length_unit/time_unit missing: {a.info}",
        )
        check(
            a.info.get("species_map") == exp.species_map,
            f"{exp.run.name}: ASE frame {k}: species_map {a.info.get('species_map')!r}, want {exp.species_map!r}",
        )
        symbols = a.get_chemical_symbols()
        kinds |= set(symbols)
        check_frame(
            "ASE", exp, k, a.info["Time"], a.cell.array, a.pbc,
            a.positions, a.arrays["radius"], a.arrays["id"], symbols,
        )
    last = frames[-1]
    dev, dtype = check_last("ASE", exp, last.positions, last.arrays["radius"])
    check(
        len(kinds) == len(exp.radii),
        f"{exp.run.name}: ASE sees species {sorted(kinds)}, the scene has {len(exp.radii)}",
    )
    return len(frames), sorted(kinds), dev, dtype


def check_ovito(exp):
    from ovito.io import import_file

    pipeline = import_file(str(exp.run / "trajectory.xyz"))
    nframes = pipeline.num_frames
    check(
        nframes == len(exp.times),
        f"{exp.run.name}: OVITO reads {nframes} frames, the output grid has {len(exp.times)}",
    )
    kinds = None
    for k in range(nframes):
        data = pipeline.compute(k)
        parts = data.particles
        types = parts.particle_types
        names = {t.id: t.name for t in types.types}
        symbols = [names[i] for i in np.asarray(types)]
        kinds = sorted(names.values())
        cell = np.asarray(data.cell)
        # OVITO's cell is 3x4: three cell vectors as columns, then the origin
        check(
            np.array_equal(cell[:, 3], [0.0, 0.0, 0.0]),
            f"{exp.run.name}: OVITO frame {k}: cell origin {cell[:, 3]}",
        )
        check(
            data.attributes.get("length_unit") == "m",
            f"{exp.run.name}: OVITO frame {k}: no length_unit attribute",
        )
        check_frame(
            "OVITO", exp, k, data.attributes["Time"], cell[:, :3].T, data.cell.pbc,
            parts.positions, parts["Radius"], parts.identifiers, symbols,
        )
    data = pipeline.compute(nframes - 1)
    dev, dtype = check_last("OVITO", exp, data.particles.positions, data.particles["Radius"])
    check(
        len(kinds) == len(exp.radii),
        f"{exp.run.name}: OVITO sees particle types {kinds}, the scene has {len(exp.radii)}",
    )
    # each type gets its own colour (a shared dummy symbol would lose this)
    colours = {t.name: tuple(np.round(t.color, 3)) for t in data.particles.particle_types.types}
    check(
        len(set(colours.values())) == len(colours),
        f"{exp.run.name}: OVITO gives types the same colour: {colours}",
    )
    return nframes, kinds, dev, dtype


def main(runs):
    if not runs:
        sys.exit("usage: check_clients.py RUN_DIR [RUN_DIR ...]")
    import ase
    import ovito

    print(f"ASE {ase.__version__}, OVITO {'.'.join(map(str, ovito.version))}")
    for run in map(Path, runs):
        exp = Expected(run)
        for name, fn in [("ASE", check_ase), ("OVITO", check_ovito)]:
            nframes, kinds, dev, dtype = fn(exp)
            print(
                f"{run.name}: {name}: {nframes} frames at the output grid, "
                f"{exp.n} particles, types {kinds}, box {exp.side:e} m "
                f"pbc {'periodic' if exp.periodic else 'open'}, last frame = final.csv "
                f"to {dev:e} m ({dtype})"
            )
    print("check_clients: ASE and OVITO read every run correctly")


if __name__ == "__main__":
    main(sys.argv[1:])
