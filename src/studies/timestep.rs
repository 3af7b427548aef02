//! `capfilm study timestep`: do the time step, the tolerance, the maximum
//! step and the neighbour-rebuild policy change the paper's observables
//! beyond the seed-to-seed spread?
//!
//! A reduced paper scene (mono 100 nm, Table 1, 500 particles at coverage
//! 0.05, 4 seeds, 2 µs; `--quick`: 150 particles, 6 seeds, 1 µs, fewer
//! variants) is run as an ensemble for each setting:
//!
//! - `verlet` (the paper's scheme, inertial) at Δt ∈ {0.25, 0.5, 1, 2, 4}×1e-10 s;
//! - `rosenbrock` (inertial) at rtol ∈ {1e-2, 1e-3, 1e-4} (1e-6 took ≈ 1450 CPU-s per run here and 1e-7 is left out of
//!   the default: at 500 particles it took 41 CPU-s per 0.3 µs here, median
//!   step 6e-12 s, i.e. ~270 CPU-s per run and ~18 CPU-min for 4 seeds);
//! - `rosenbrock` at rtol = 1e-2 (the reproduction protocol) with
//!   `solver.h_max_s` ∈ {1e-8, 1e-9, 1e-10} s (h_max bounds the O(h)
//!   splitting error of the Brownian increments, DESIGN §4);
//! - the overdamped model (the reproduction protocol's) with rosenbrock at
//!   rtol ∈ {1e-3, 1e-2};
//! - the neighbour-rebuild policy at rtol = 1e-2: `every-step` against
//!   `displacement` with `displacement_fraction` ∈ {0.1, 0.25, 0.5}.
//!
//! Observables: IOF and NBL at t_end/10 and t_end, and the final g(r)
//! (contact-peak height and the second-shell maximum, from
//! [`super::reproduce_rdf`]). Each is compared with the finest setting of its
//! family and with the global reference (verlet, Δt = 0.25e-10 s): the
//! difference of ensemble means, that difference over the seed-to-seed s.d.,
//! Welch's z (difference over its standard error) and the z of the
//! differences paired by seed (every setting starts seed k from the same
//! placement).

use super::ensemble::{job_dir, mean_sd, run_jobs, z_score, EnsembleProgress, Job, SeedRun, Stat};
use super::report::{sci, Report};
use super::reproduce::{interp, write_csv, Field};
use super::reproduce_rdf;
use super::StudyOptions;
use crate::error::{Error, Result};
use crate::output::csv_out::write_table;
use crate::output::plots::{line_chart, panels, Axis, Panel, Series};
use crate::scene::{Resolved, Scene, DEFAULT_SCENE};
use serde_json::json;
use std::path::Path;
use std::time::Instant;

/// One setting of the study.
#[derive(Clone, Debug)]
pub struct Variant {
    /// Family: "dt", "rtol", "h_max", "rebuild".
    pub family: &'static str,
    /// Short name (also the run directory).
    pub name: String,
    /// Human label.
    pub label: String,
    /// The setting's `--set` overrides.
    pub sets: Vec<String>,
}

fn v(family: &'static str, name: String, label: String, sets: &[String]) -> Variant {
    Variant {
        family,
        name,
        label,
        sets: sets.to_vec(),
    }
}

/// Size of the study: particles, seeds, end time.
#[derive(Clone, Copy, Debug)]
pub struct Size {
    pub particles: usize,
    pub seeds: usize,
    pub t_end_s: f64,
}

/// The full study's size.
pub const FULL: Size = Size {
    particles: 500,
    seeds: 4,
    t_end_s: 2e-6,
};
/// The `--quick` study's size.
pub const QUICK: Size = Size {
    particles: 150,
    seeds: 6,
    t_end_s: 1e-6,
};

const PROD: [&str; 2] = ["solver.method=\"rosenbrock\"", "solver.rtol=1e-2"];

/// The settings of the study (the first of each family is its finest).
pub fn variants(quick: bool) -> Vec<Variant> {
    let prod: Vec<String> = PROD.iter().map(|s| s.to_string()).collect();
    let mut out = Vec::new();
    let dts: &[f64] = if quick {
        &[0.5, 1.0, 2.0]
    } else {
        &[0.25, 0.5, 1.0, 2.0, 4.0]
    };
    for &f in dts {
        out.push(v(
            "dt",
            format!("verlet-dt{f}e-10"),
            format!("verlet Δt = {f}e-10 s"),
            &[
                "solver.method=\"verlet\"".into(),
                format!("solver.dt_s={f}e-10"),
            ],
        ));
    }
    let rtols: &[i32] = &[4, 3, 2];
    for &k in rtols {
        out.push(v(
            "rtol",
            format!("rosenbrock-rtol1e-{k}"),
            format!("rosenbrock rtol = 1e-{k}"),
            &[
                "solver.method=\"rosenbrock\"".into(),
                format!("solver.rtol=1e-{k}"),
            ],
        ));
    }
    let hmax: &[i32] = if quick { &[9] } else { &[10, 9, 8] };
    for &k in hmax {
        let mut s = prod.clone();
        s.push(format!("solver.h_max_s=1e-{k}"));
        out.push(v(
            "h_max",
            format!("rosenbrock-hmax1e-{k}"),
            format!("rosenbrock rtol 1e-2, h_max = 1e-{k} s"),
            &s,
        ));
    }
    let od: &[i32] = if quick { &[2] } else { &[3, 2] };
    for &k in od {
        out.push(v(
            "model",
            format!("overdamped-rosenbrock-rtol1e-{k}"),
            format!("overdamped, rosenbrock rtol = 1e-{k}"),
            &[
                "dynamics.model=\"overdamped\"".into(),
                "solver.method=\"rosenbrock\"".into(),
                format!("solver.rtol=1e-{k}"),
            ],
        ));
    }
    let mut s = prod.clone();
    s.push("neighbors.rebuild=\"every-step\"".into());
    out.push(v(
        "rebuild",
        "rebuild-every-step".into(),
        "rosenbrock rtol 1e-2, rebuild every step".into(),
        &s,
    ));
    let fracs: &[f64] = if quick { &[0.25] } else { &[0.1, 0.25, 0.5] };
    for &f in fracs {
        let mut s = prod.clone();
        s.push("neighbors.rebuild=\"displacement\"".into());
        s.push(format!("neighbors.displacement_fraction={f}"));
        out.push(v(
            "rebuild",
            format!("rebuild-displacement{f}"),
            format!("rosenbrock rtol 1e-2, rebuild after {f} R_min"),
            &s,
        ));
    }
    out
}

/// The resolved scene of a variant and seed.
pub fn scene(variant: &Variant, size: Size, seed: u64, user: &[String]) -> Result<Resolved> {
    let mut sets = vec![
        format!("particles.count={}", size.particles),
        format!("output.t_end_s={:e}", size.t_end_s),
        "output.time_grid=\"log\"".into(),
        "output.interval_s=1e-8".into(),
        "output.points_per_decade=10".into(),
        "output.trajectory_interval_s=0".into(),
        "dynamics.model=\"inertial\"".into(),
    ];
    sets.extend(user.iter().cloned());
    sets.extend(variant.sets.iter().cloned());
    sets.push(format!("seed={seed}"));
    Scene::from_toml_with_sets(DEFAULT_SCENE, "data/scenes/mono-100nm.toml", &sets)?.resolve()
}

/// Observables of one run.
#[derive(Clone, Copy, Debug, Default)]
struct Obs {
    iof_mid: f64,
    nbl_mid: f64,
    iof_end: f64,
    nbl_end: f64,
    g_contact: f64,
    g_shell2: f64,
}

const OBS_NAMES: [&str; 6] = [
    "IOF(t_end/10)",
    "NBL(t_end/10)",
    "IOF(t_end)",
    "NBL(t_end)",
    "g contact peak",
    "g 2nd-shell max",
];

impl Obs {
    fn get(&self, k: usize) -> f64 {
        [
            self.iof_mid,
            self.nbl_mid,
            self.iof_end,
            self.nbl_end,
            self.g_contact,
            self.g_shell2,
        ][k]
    }
}

/// Everything the study measured for one variant.
struct Measured {
    variant: Variant,
    runs: Vec<SeedRun>,
    obs: Vec<Obs>,
    rdf: reproduce_rdf::RdfMetrics,
    wall: Stat,
    f_evals: Stat,
    steps: Stat,
}

fn measure(variant: &Variant, runs: Vec<SeedRun>, r: &Resolved, t_end: f64) -> Result<Measured> {
    let finals: Vec<Vec<[f64; 2]>> = runs.iter().map(|x| x.positions.clone()).collect();
    let rdf = reproduce_rdf::metrics(r, &finals, false)?;
    let mut obs = Vec::new();
    for (k, run) in runs.iter().enumerate() {
        let t = run.column("t_s")?;
        let i = run.column("iof")?;
        let n = run.column("nbl")?;
        let gs = reproduce_rdf::smooth(&rdf.ensemble.per_seed[k]);
        let x = &rdf.ensemble.r_over_d;
        obs.push(Obs {
            iof_mid: interp(&t, &i, t_end / 10.0),
            nbl_mid: interp(&t, &n, t_end / 10.0),
            iof_end: i.last().copied().unwrap_or(f64::NAN),
            nbl_end: n.last().copied().unwrap_or(f64::NAN),
            g_contact: reproduce_rdf::peak(x, &gs, reproduce_rdf::FIRST)
                .map_or(f64::NAN, |p| p.height),
            g_shell2: reproduce_rdf::peak(x, &gs, reproduce_rdf::SECOND_SHELL)
                .map_or(f64::NAN, |p| p.height),
        });
    }
    let num = |key: &[&str]| -> Stat {
        Stat::of(
            &runs
                .iter()
                .map(|r| {
                    let mut v = &r.summary;
                    for k in key {
                        v = &v[*k];
                    }
                    v.as_f64().unwrap_or(f64::NAN)
                })
                .collect::<Vec<_>>(),
        )
    };
    Ok(Measured {
        variant: variant.clone(),
        wall: num(&["wall_time_s"]),
        f_evals: num(&["solver", "f_evals"]),
        steps: num(&["steps"]),
        runs,
        obs,
        rdf,
    })
}

fn stat(m: &Measured, k: usize) -> Stat {
    Stat::of(&m.obs.iter().map(|o| o.get(k)).collect::<Vec<_>>())
}

/// Comparison of one observable between a variant and a reference.
#[derive(Clone, Copy, Debug)]
struct Cmp {
    diff: f64,
    /// |diff| over the pooled seed-to-seed s.d.
    in_sd: f64,
    z: f64,
    z_paired: f64,
}

fn compare(a: &Measured, b: &Measured, k: usize) -> Cmp {
    let (sa, sb) = (stat(a, k), stat(b, k));
    let pooled = ((sa.sd * sa.sd + sb.sd * sb.sd) / 2.0).sqrt();
    let diffs: Vec<f64> = a
        .obs
        .iter()
        .zip(&b.obs)
        .map(|(x, y)| x.get(k) - y.get(k))
        .collect();
    let (md, sd) = mean_sd(&diffs);
    let se = sd / (diffs.len() as f64).sqrt();
    Cmp {
        diff: sa.mean - sb.mean,
        in_sd: if pooled > 0.0 {
            (sa.mean - sb.mean).abs() / pooled
        } else {
            f64::INFINITY
        },
        z: z_score(&sa, &sb),
        z_paired: if se > 0.0 {
            md.abs() / se
        } else if md == 0.0 {
            0.0
        } else {
            f64::INFINITY
        },
    }
}

/// Statistics over seeds of the first value of a time-series column.
fn first_value(runs: &[SeedRun], col: &str) -> Stat {
    Stat::of(
        &runs
            .iter()
            .map(|r| {
                r.column(col)
                    .ok()
                    .and_then(|c| c.first().copied())
                    .unwrap_or(f64::NAN)
            })
            .collect::<Vec<_>>(),
    )
}

/// z above which a difference counts as resolved beyond the seed spread.
pub const Z_RESOLVED: f64 = 3.0;

/// Run the study into `out`.
pub fn run(out: &Path, opts: &StudyOptions) -> Result<serde_json::Value> {
    let start = Instant::now();
    let size = if opts.quick { QUICK } else { FULL };
    let vars = variants(opts.quick);
    let runs_root = out.join("runs");
    let mut jobs = Vec::new();
    let mut first = Vec::new();
    for var in &vars {
        for k in 1..=size.seeds as u64 {
            let r = scene(var, size, k, &opts.sets)?;
            if k == 1 {
                first.push(r.clone());
            }
            jobs.push(Job {
                group: var.name.clone(),
                dir: job_dir(&runs_root, &var.name, k),
                resolved: r,
            });
        }
    }
    let quiet = |_: EnsembleProgress| {};
    let results = run_jobs(&jobs, false, &quiet)?;
    let mut measured = Vec::new();
    for (var, r) in vars.iter().zip(&first) {
        let runs: Vec<SeedRun> = results
            .iter()
            .filter(|x| x.group == var.name)
            .cloned()
            .collect();
        measured.push(measure(var, runs, r, size.t_end_s)?);
    }
    let global = &measured[0];
    let family_ref = |fam: &str| -> &Measured {
        measured
            .iter()
            .find(|m| m.variant.family == fam)
            .unwrap_or(global)
    };
    // per-run table
    let mut rows = Vec::new();
    for m in &measured {
        for (run, o) in m.runs.iter().zip(&m.obs) {
            let mut row = vec![
                Field::T(m.variant.name.clone()),
                Field::T(m.variant.family.into()),
                Field::F(run.seed as f64),
            ];
            for k in 0..OBS_NAMES.len() {
                row.push(Field::F(o.get(k)));
            }
            row.push(Field::F(run.wall_s()));
            row.push(Field::F(run.summary["steps"].as_f64().unwrap_or(f64::NAN)));
            row.push(Field::F(
                run.summary["solver"]["f_evals"]
                    .as_f64()
                    .unwrap_or(f64::NAN),
            ));
            rows.push(row);
        }
    }
    write_csv(
        &out.join("runs.csv"),
        &[
            "variant",
            "family",
            "seed",
            "iof_mid",
            "nbl_mid",
            "iof_end",
            "nbl_end",
            "g_contact",
            "g_shell2",
            "wall_s",
            "steps",
            "f_evals",
        ],
        &rows,
    )?;
    // summary table
    let mut srows = Vec::new();
    let mut flagged = Vec::new();
    let mut comparisons = 0usize;
    let mut table = Vec::new();
    for m in &measured {
        let fref = family_ref(m.variant.family);
        let mut row = vec![
            Field::T(m.variant.name.clone()),
            Field::T(m.variant.family.into()),
            Field::F(m.wall.mean),
            Field::F(m.steps.mean),
            Field::F(m.f_evals.mean),
        ];
        let mut cells = vec![m.variant.label.clone(), format!("{:.2}", m.wall.mean)];
        for k in 0..OBS_NAMES.len() {
            let s = stat(m, k);
            let cf = compare(m, fref, k);
            let cg = compare(m, global, k);
            row.extend([
                Field::F(s.mean),
                Field::F(s.sd),
                Field::F(cf.diff),
                Field::F(cf.in_sd),
                Field::F(cf.z),
                Field::F(cf.z_paired),
                Field::F(cg.diff),
                Field::F(cg.z),
                Field::F(cg.z_paired),
            ]);
            let digits = if k >= 4 { 1 } else { 3 };
            cells.push(format!(
                "{} ({:+.*}, z {:.1}, zp {:.1})",
                s.pm(digits),
                digits,
                cg.diff,
                cg.z,
                cg.z_paired
            ));
            if !std::ptr::eq(m, global) {
                comparisons +=
                    1 + usize::from(!std::ptr::eq(m, fref) && !std::ptr::eq(fref, global));
            }
            if !std::ptr::eq(m, global) && (cg.z > Z_RESOLVED || cf.z > Z_RESOLVED) {
                flagged.push(format!(
                    "{}: {} differs by {:+.4} from the global reference (z = {:.1}, paired z = {:.1}, {:.1} seed s.d.) and by {:+.4} from its family's finest setting (z = {:.1})",
                    m.variant.label, OBS_NAMES[k], cg.diff, cg.z, cg.z_paired, cg.in_sd, cf.diff, cf.z
                ));
            }
        }
        table.push(cells);
        srows.push(row);
    }
    let mut sheader: Vec<String> = ["variant", "family", "wall_s", "steps", "f_evals"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for k in [
        "iof_mid",
        "nbl_mid",
        "iof_end",
        "nbl_end",
        "g_contact",
        "g_shell2",
    ] {
        for s in [
            "mean",
            "sd",
            "diff_family",
            "diff_over_sd_family",
            "z_family",
            "zpaired_family",
            "diff_global",
            "z_global",
            "zpaired_global",
        ] {
            sheader.push(format!("{k}_{s}"));
        }
    }
    let sh: Vec<&str> = sheader.iter().map(|s| s.as_str()).collect();
    write_csv(&out.join("summary.csv"), &sh, &srows)?;
    // curves
    let t = global.runs[0].column("t_s")?;
    let mut cheader = vec!["t_s".to_string()];
    let mut cols: Vec<Vec<f64>> = Vec::new();
    let mut curves = Vec::new();
    for m in &measured {
        let refs: Vec<&SeedRun> = m.runs.iter().collect();
        let bi = super::ensemble::band(&refs, "iof")?;
        let bn = super::ensemble::band(&refs, "nbl")?;
        if bi.len() != t.len() {
            return Err(Error::Input(format!(
                "{} has {} output times, the reference {}",
                m.variant.name,
                bi.len(),
                t.len()
            )));
        }
        for (name, b) in [("iof", &bi), ("nbl", &bn)] {
            cheader.push(format!("{}_{name}_mean", m.variant.name));
            cheader.push(format!("{}_{name}_sd", m.variant.name));
            cols.push(b.iter().map(|p| p.1).collect());
            cols.push(b.iter().map(|p| p.2).collect());
        }
        curves.push((m, bi, bn));
    }
    let crow: Vec<Vec<f64>> = (0..t.len())
        .map(|i| {
            let mut r = vec![t[i]];
            r.extend(cols.iter().map(|c| c[i]));
            r
        })
        .collect();
    let ch: Vec<&str> = cheader.iter().map(|s| s.as_str()).collect();
    write_table(&out.join("curves.csv"), &ch, &crow)?;
    // figures
    let families = ["dt", "rtol", "h_max", "model", "rebuild"];
    let mut p: Vec<Panel> = Vec::new();
    for fam in families {
        let mut iof = Vec::new();
        let mut nbl = Vec::new();
        for (m, bi, bn) in curves.iter().filter(|c| c.0.variant.family == fam) {
            let s = |b: &[(f64, f64, f64)], name: &str| {
                Series::new(name, b.iter().map(|p| (p.0 * 1e6, p.1)).collect::<Vec<_>>()).with_band(
                    b.iter()
                        .map(|p| (p.0 * 1e6, p.1 - p.2, p.1 + p.2))
                        .collect(),
                )
            };
            iof.push(s(bi, &m.variant.label));
            nbl.push(s(bn, &m.variant.label));
        }
        p.push((
            format!("IOF, {fam}"),
            Axis::log("t (µs)"),
            Axis::linear("IOF"),
            iof,
        ));
        p.push((
            format!("NBL, {fam}"),
            Axis::log("t (µs)"),
            Axis::linear("NBL"),
            nbl,
        ));
    }
    panels(
        &out.join("timestep_iof_nbl.svg"),
        &format!(
            "IOF and NBL, mean ± 1 s.d. over {} seeds ({} particles)",
            size.seeds, size.particles
        ),
        &p,
        2,
    )?;
    let mut gp: Vec<Panel> = Vec::new();
    for fam in families {
        let series: Vec<Series> = measured
            .iter()
            .filter(|m| m.variant.family == fam)
            .map(|m| {
                let e = &m.rdf.ensemble;
                Series::new(
                    m.variant.label.clone(),
                    e.r_over_d
                        .iter()
                        .zip(&e.g)
                        .filter(|(x, _)| **x >= 1.3)
                        .map(|(x, g)| (*x, g.0))
                        .collect::<Vec<_>>(),
                )
            })
            .collect();
        gp.push((
            format!("final g(r) beyond contact, {fam}"),
            Axis::linear("r / d"),
            Axis::linear("g(r)"),
            series,
        ));
    }
    panels(
        &out.join("timestep_rdf.svg"),
        "Final g(r), mean over seeds",
        &gp,
        2,
    )?;
    // accuracy against cost
    let k_end = 2;
    let g_sd = stat(global, k_end).sd;
    let mut cost = Vec::new();
    for fam in families {
        let pts: Vec<(f64, f64)> = measured
            .iter()
            .filter(|m| m.variant.family == fam && !std::ptr::eq(*m, global))
            .map(|m| (m.wall.mean, compare(m, global, k_end).diff.abs().max(1e-5)))
            .collect();
        cost.push(Series::new(fam, pts).with_markers());
    }
    let walls: Vec<f64> = measured.iter().map(|m| m.wall.mean).collect();
    let (lo, hi) = (
        walls.iter().copied().fold(f64::MAX, f64::min),
        walls.iter().copied().fold(0.0, f64::max),
    );
    cost.push(Series::new("seed s.d. of IOF(t_end)", vec![(lo, g_sd), (hi, g_sd)]).dashed());
    cost.push(
        Series::new(
            "standard error of the difference",
            vec![
                (lo, g_sd * (2.0 / size.seeds as f64).sqrt()),
                (hi, g_sd * (2.0 / size.seeds as f64).sqrt()),
            ],
        )
        .dashed(),
    );
    line_chart(
        &out.join("timestep_cost.svg"),
        "|ΔIOF(t_end)| against the reference (verlet, finest Δt) vs wall time per run",
        &Axis::log("wall time per run (s)"),
        &Axis::log("|Δ IOF(t_end)|"),
        &cost,
    )?;
    // report
    let wall = start.elapsed().as_secs_f64();
    let mut rep = Report::new("Timestep sensitivity of the paper's observables");
    rep.para(&format!(
        "Reduced paper scene: mono 100 nm with Table 1's parameters, **{} particles** at coverage 0.05, inertial model (lubrication and contact dashpot on) except where a setting says overdamped, Brownian on, **{} seeds** per setting (seed k starts every setting from the same placement), to **t_end = {} s**, output on a log grid (10 points per decade from 10 ns). {} settings, {} runs, {:.0} s wall on {} threads{}.",
        size.particles,
        size.seeds,
        sci(size.t_end_s, 2),
        measured.len(),
        results.len(),
        wall,
        rayon::current_num_threads(),
        if opts.sets.is_empty() { String::new() } else { format!("; user overrides `{}`", opts.sets.join(" ")) }
    ));
    if !opts.quick {
        rep.para("rtol ≤ 1e-5 is not in the default set: a probe of this study at 500 particles took ≈ 1450 CPU-s per run to 2 µs at rtol = 1e-6 (seed 1; 170 CPU-s at 1e-4) and 41 CPU-s per 0.3 µs at 1e-7 (median step 6e-12 s, 16× below the paper's Verlet step), i.e. ~1.6 CPU-hours for 4 seeds at 1e-6 alone, which the shared 2-core budget did not allow beside the reproduction. The trend from 1e-2 to 1e-4 below shows whether tighter tolerances would be needed.");
    }
    rep.para(&format!(
        "Each cell: mean ± s.d. over seeds; in brackets the difference from the global reference ({}), Welch's z (difference over its standard error) and the paired z (per-seed differences, same initial placement). A setting changes an observable *beyond the seed-to-seed spread* when z > {Z_RESOLVED} against the global reference or against its family's finest setting. Wall time is per run (s).",
        global.variant.label
    ));
    let df = 2.0 * (size.seeds as f64 - 1.0);
    let p3 = super::ensemble::student_t_two_sided_p(Z_RESOLVED, df);
    rep.para(&format!(
        "How many flags chance alone gives: with {} seeds per setting, z of two ensembles of the same distribution follows Student's t with ≈ 2(K − 1) = {df:.0} degrees of freedom, so P(z > {Z_RESOLVED}) = {p3:.3}; over the {comparisons} comparisons below about {:.1} flags are expected with no effect at all. An isolated flag near z = {Z_RESOLVED} is therefore not evidence; a flag with a large paired z, or in several observables of one setting, is.",
        size.seeds,
        comparisons as f64 * p3
    ));
    let mut header = vec!["setting", "wall (s)"];
    header.extend(OBS_NAMES);
    rep.table(&header, &table);
    rep.section("Conclusions");
    if flagged.is_empty() {
        rep.para(&format!("No setting changes any observable beyond the seed-to-seed spread (every z ≤ {Z_RESOLVED} against the global reference and against its family's finest setting)."));
    } else {
        rep.para(&format!(
            "Settings that change an observable beyond the seed-to-seed spread (z > {Z_RESOLVED}):\n\n{}",
            flagged.iter().map(|f| format!("- {f}")).collect::<Vec<_>>().join("\n")
        ));
        rep.para("Every other setting and observable agrees with the reference within the spread.");
    }
    for (name, what) in [
        (
            "overdamped-rosenbrock-rtol1e-2",
            "The reproduction protocol's setting (overdamped, rosenbrock, rtol 1e-2)",
        ),
        (
            "rosenbrock-rtol1e-2",
            "The inertial model at the protocol's tolerance (rosenbrock, rtol 1e-2)",
        ),
    ] {
        let Some(pm) = measured.iter().find(|m| m.variant.name == name) else {
            continue;
        };
        let c = compare(pm, global, 2);
        let cn = compare(pm, global, 3);
        rep.para(&format!(
            "{what} against the reference: ΔIOF(t_end) = {:+.4} (z = {:.1}, paired z = {:.1}), ΔNBL(t_end) = {:+.4} (z = {:.1}), at {:.1}× less wall time ({:.2} s against {:.2} s per run).",
            c.diff, c.z, c.z_paired, cn.diff, cn.z, global.wall.mean / pm.wall.mean, pm.wall.mean, global.wall.mean
        ));
    }
    rep.figure(
        "timestep_iof_nbl.svg",
        "IOF and NBL against time per family, ±1 s.d. bands",
    );
    rep.figure(
        "timestep_rdf.svg",
        "Final g(r) beyond the contact peak per family",
    );
    rep.figure("timestep_cost.svg", "Difference from the reference against wall time per run, with the seed s.d. and the standard error of a difference");
    rep.para("Data: `runs.csv` (one row per run), `summary.csv` (one row per setting: means, s.d., differences, z), `curves.csv` (IOF and NBL mean and s.d. against time per setting).");
    rep.command(if opts.quick {
        "cargo run --release -- study timestep --quick"
    } else {
        "cargo run --release -- study timestep"
    });
    rep.write(&out.join("REPORT.md"))?;
    let verlet_pair = |a: &str, b: &str| -> Option<serde_json::Value> {
        let ma = measured.iter().find(|m| m.variant.name == a)?;
        let mb = measured.iter().find(|m| m.variant.name == b)?;
        Some(json!({
            "iof_end": [stat(ma, 2).mean, stat(mb, 2).mean],
            "iof_end_sd": [stat(ma, 2).sd, stat(mb, 2).sd],
            "z_iof_end": compare(ma, mb, 2).z,
            "nbl_end": [stat(ma, 3).mean, stat(mb, 3).mean],
            "z_nbl_end": compare(ma, mb, 3).z,
            "z_iof_mid": compare(ma, mb, 0).z,
            "z_nbl_mid": compare(ma, mb, 1).z,
        }))
    };
    Ok(json!({
        "headline": format!("{} settings × {} seeds in {:.0} s; {} observable(s) changed beyond the seed spread (z > {Z_RESOLVED}; {:.1} expected by chance)", measured.len(), size.seeds, wall, flagged.len(), comparisons as f64 * p3),
        "wall_time_s": wall,
        "particles": size.particles,
        "seeds": size.seeds,
        "t_end_s": size.t_end_s,
        "flagged": flagged,
        "comparisons": comparisons,
        "expected_chance_flags": comparisons as f64 * p3,
        "verlet_0.5_vs_1": verlet_pair("verlet-dt0.5e-10", "verlet-dt1e-10"),
        "rosenbrock_1e-2_vs_verlet_1": verlet_pair("rosenbrock-rtol1e-2", "verlet-dt1e-10"),
        "overdamped_1e-2_vs_verlet_1": verlet_pair("overdamped-rosenbrock-rtol1e-2", "verlet-dt1e-10"),
        "settings": measured.iter().map(|m| json!({
            "name": m.variant.name,
            "family": m.variant.family,
            "wall_s": m.wall.mean,
            "iof_end": stat(m, 2),
            "nbl_end": stat(m, 3),
            "iof_start": first_value(&m.runs, "iof"),
            "nbl_start": first_value(&m.runs, "nbl"),
        })).collect::<Vec<_>>(),
    }))
}
