//! `capfilm reproduce --sensitivity`: do the values the paper does not give
//! change the final IOF and NBL beyond the seed-to-seed spread?
//!
//! The mono 100 nm scene under the reproduction protocol, reduced to 500
//! particles (coverage 0.05 kept), 4 seeds, 30 µs (each overridable with
//! `--particles`, `--seeds`, `--t-end`), against variants of one assumption
//! each: the filling angle φ (20°, 40° against 30°), the paper's inertial
//! model (Rosenbrock at the same tolerance, and the paper's own scheme,
//! velocity Verlet at Δt = 1e-10 s), the exact K1 capillary force against the
//! 1/L asymptote, no screening of the Delaunay neighbours, and a gap floor of
//! 0.2 nm instead of 0.4 nm. The bond tolerance ε needs no new runs: the
//! baseline's final configurations are re-analysed at ε = 0.02 and 0.10.
//!
//! The filling angle sets the capillary force ∝ sin²φ and hence the time
//! unit: those variants are also compared at equal scaled time
//! τ = t · sin²φ / sin²30°.

use crate::reproduce::figures::{write_csv, Field};
use crate::reproduce::limits::{Limits, EPS_SENSITIVITY, Z_BEYOND};
use crate::reproduce::options::ReproduceOptions;
use crate::reproduce::protocol::scene_for;
use crate::reproduce::results::interp;
use crate::timestep::settings::Variant;
use capfilm::ensemble::{
    job_dir, run_jobs, structure_of, z_score, EnsembleProgress, Job, SeedRun, Stat,
};
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use capfilm::output::plots::{panels, Axis, Panel, Series};
use capfilm::output::summary::write_json;
use capfilm::scene::systems::SYSTEMS;
use serde::Serialize;
use serde_json::json;
use std::time::Instant;

/// The template of SENSITIVITY.md (rendered from a [`SensitivityResult`]).
pub const TEMPLATE: &str = include_str!("SENSITIVITY.md.j2");

/// Default size of the sensitivity runs (`capfilm reproduce --sensitivity`
/// without `--particles`, `--seeds`, `--t-end`).
pub const PARTICLES: usize = 500;
pub const SEEDS: usize = 4;
pub const T_END_S: f64 = 3e-5;

fn var(family: &'static str, name: &str, label: &str, sets: &[&str]) -> Variant {
    Variant {
        family,
        name: name.into(),
        label: label.into(),
        sets: sets.iter().map(|s| s.to_string()).collect(),
    }
}

/// The variants, baseline first.
pub fn variants() -> Vec<Variant> {
    vec![
        var(
            "baseline",
            "baseline",
            "protocol (φ = 30°, overdamped, 1/L, line-of-sight screening, gap floor 0.4 nm)",
            &[],
        ),
        var(
            "filling angle",
            "phi20",
            "φ = 20°",
            &["capillary.filling_angle_deg=20.0"],
        ),
        var(
            "filling angle",
            "phi40",
            "φ = 40°",
            &["capillary.filling_angle_deg=40.0"],
        ),
        var(
            "dynamics",
            "inertial-rosenbrock",
            "inertial model (rosenbrock rtol 1e-2)",
            &["dynamics.model=\"inertial\""],
        ),
        var(
            "dynamics",
            "inertial-verlet",
            "inertial model, the paper's scheme (verlet Δt = 1e-10 s)",
            &[
                "dynamics.model=\"inertial\"",
                "solver.method=\"verlet\"",
                "solver.dt_s=1e-10",
            ],
        ),
        var(
            "capillary form",
            "bessel",
            "exact K1 force (capillary.model = bessel)",
            &["capillary.model=\"bessel\""],
        ),
        var(
            "screening",
            "no-screening",
            "every Delaunay edge (screening = none)",
            &["capillary.screening=\"none\""],
        ),
        var(
            "gap floor",
            "gap0.2nm",
            "vdW and lubrication gap floor 0.2 nm",
            &["vdw.min_gap_m=0.2e-9", "lubrication.min_gap_m=0.2e-9"],
        ),
    ]
}

/// The filling-angle variants against the baseline at equal scaled time
/// τ = t · sin²φ / sin²30°.
#[derive(Clone, Debug, Serialize)]
pub struct ScaledTime {
    /// τ, µs.
    pub tau_us: f64,
    pub iof: Stat,
    pub iof_baseline: Stat,
    pub z_iof: f64,
    pub nbl: Stat,
    pub nbl_baseline: Stat,
    pub z_nbl: f64,
}

/// One variant at t_end, against the baseline.
#[derive(Clone, Debug, Serialize)]
pub struct VariantRow {
    pub family: String,
    pub name: String,
    pub label: String,
    pub iof: Stat,
    pub nbl: Stat,
    pub psi6: Stat,
    /// Differences of the means from the baseline's, and their z.
    pub d_iof: f64,
    pub z_iof: f64,
    pub d_nbl: f64,
    pub z_nbl: f64,
    /// Mean wall time per run, s.
    pub wall_per_run_s: f64,
    /// z > [`Z_BEYOND`] for IOF or NBL (never the baseline).
    pub beyond: bool,
    pub scaled: Option<ScaledTime>,
}

/// The baseline's final configurations re-analysed at bond tolerance ε.
#[derive(Clone, Debug, Serialize)]
pub struct BondToleranceRow {
    pub eps: f64,
    pub iof: Stat,
    pub nbl: Stat,
    pub d_iof: f64,
    pub z_iof: f64,
    pub d_nbl: f64,
    pub z_nbl: f64,
}

/// Everything SENSITIVITY.md shows, written as `sensitivity.json`.
#[derive(Clone, Debug, Serialize)]
pub struct SensitivityResult {
    pub particles: usize,
    pub seeds: usize,
    pub t_end_s: f64,
    /// t_end, µs.
    pub t_end_us: f64,
    pub runs: usize,
    pub wall_s: f64,
    pub variants: Vec<VariantRow>,
    pub bond_tolerance: Vec<BondToleranceRow>,
    /// One line per variant beyond the seed spread.
    pub flagged: Vec<String>,
    /// The command that regenerates the report.
    pub command: String,
    pub limits: Limits,
}

/// Render SENSITIVITY.md from `res`.
pub fn render(res: &SensitivityResult) -> Result<String> {
    crate::template::render("SENSITIVITY.md.j2", TEMPLATE, res)
}

fn time_scale(v: &Variant) -> f64 {
    let s30 = 30f64.to_radians().sin().powi(2);
    match v.name.as_str() {
        "phi20" => 20f64.to_radians().sin().powi(2) / s30,
        "phi40" => 40f64.to_radians().sin().powi(2) / s30,
        _ => 1.0,
    }
}

fn at(run: &SeedRun, col: &str, t: f64) -> Result<f64> {
    Ok(interp(&run.column("t_s")?, &run.column(col)?, t))
}

/// Run the sensitivity study into `opts.out/sensitivity`.
pub fn run(
    opts: &ReproduceOptions,
    progress: &(dyn Fn(EnsembleProgress) + Sync),
) -> Result<serde_json::Value> {
    opts.check()?;
    let start = Instant::now();
    let out = opts.out.join("sensitivity");
    std::fs::create_dir_all(&out).map_err(|e| Error::io("create the output directory", &out, e))?;
    let sys = SYSTEMS
        .iter()
        .find(|s| s.name == "mono-100nm")
        .copied()
        .ok_or_else(|| Error::Input("mono-100nm scene missing".into()))?;
    let n = opts.particles.unwrap_or(PARTICLES);
    let seeds = opts.seeds;
    let t_end = opts.t_end_s.unwrap_or(T_END_S);
    let vars = variants();
    let mut jobs = Vec::new();
    for v in &vars {
        let mut o = opts.clone();
        o.particles = Some(n);
        o.t_end_s = Some(t_end);
        o.sets = opts
            .sets
            .iter()
            .cloned()
            .chain(v.sets.iter().cloned())
            .collect();
        for k in 1..=seeds as u64 {
            jobs.push(Job {
                group: v.name.clone(),
                dir: job_dir(&out.join("runs"), &v.name, k),
                resolved: scene_for(&sys, k, &o)?,
            });
        }
    }
    let results = run_jobs(&jobs, opts.reuse, progress)?;
    let by = |name: &str| -> Vec<&SeedRun> { results.iter().filter(|r| r.group == name).collect() };
    let base = by("baseline");
    let mut rows = Vec::new();
    let mut table: Vec<VariantRow> = Vec::new();
    let mut flagged = Vec::new();
    let mut summary = Vec::new();
    let stat_at = |runs: &[&SeedRun], col: &str, t: f64| -> Result<Stat> {
        Ok(Stat::of(
            &runs
                .iter()
                .map(|r| at(r, col, t))
                .collect::<Result<Vec<_>>>()?,
        ))
    };
    let b_iof = stat_at(&base, "iof", t_end)?;
    let b_nbl = stat_at(&base, "nbl", t_end)?;
    for v in &vars {
        let runs = by(&v.name);
        let iof = stat_at(&runs, "iof", t_end)?;
        let nbl = stat_at(&runs, "nbl", t_end)?;
        let psi = Stat::of(
            &runs
                .iter()
                .map(|r| {
                    r.column("psi6")
                        .map(|c| c.last().copied().unwrap_or(f64::NAN))
                })
                .collect::<Result<Vec<_>>>()?,
        );
        let wall = Stat::of(&runs.iter().map(|r| r.wall_s()).collect::<Vec<_>>());
        let (zi, zn) = (z_score(&iof, &b_iof), z_score(&nbl, &b_nbl));
        // equal scaled time for the filling-angle variants
        let s = time_scale(v);
        let scaled = if (s - 1.0).abs() > 1e-12 {
            let tau = t_end * s.min(1.0);
            let vi = stat_at(&runs, "iof", tau / s)?;
            let vn = stat_at(&runs, "nbl", tau / s)?;
            let bi = stat_at(&base, "iof", tau)?;
            let bn = stat_at(&base, "nbl", tau)?;
            Some(ScaledTime {
                tau_us: tau * 1e6,
                iof: vi,
                iof_baseline: bi,
                z_iof: z_score(&vi, &bi),
                nbl: vn,
                nbl_baseline: bn,
                z_nbl: z_score(&vn, &bn),
            })
        } else {
            None
        };
        let beyond = v.name != "baseline" && (zi > Z_BEYOND || zn > Z_BEYOND);
        if beyond {
            flagged.push(format!(
                "{}: ΔIOF = {:+.3} (z = {zi:.1}), ΔNBL = {:+.3} (z = {zn:.1})",
                v.label,
                iof.mean - b_iof.mean,
                nbl.mean - b_nbl.mean
            ));
        }
        table.push(VariantRow {
            family: v.family.to_string(),
            name: v.name.clone(),
            label: v.label.clone(),
            iof,
            nbl,
            psi6: psi,
            d_iof: iof.mean - b_iof.mean,
            z_iof: zi,
            d_nbl: nbl.mean - b_nbl.mean,
            z_nbl: zn,
            wall_per_run_s: wall.mean,
            beyond,
            scaled,
        });
        rows.push(vec![
            Field::T(v.name.clone()),
            Field::T(v.family.into()),
            Field::F(iof.mean),
            Field::F(iof.sd),
            Field::F(nbl.mean),
            Field::F(nbl.sd),
            Field::F(psi.mean),
            Field::F(psi.sd),
            Field::F(zi),
            Field::F(zn),
            Field::F(wall.mean),
        ]);
        summary.push(json!({"name": v.name, "iof": iof, "nbl": nbl, "z_iof": zi, "z_nbl": zn}));
    }
    // bond tolerance: re-analysis of the baseline's final configurations
    let r0 = scene_for(
        &sys,
        1,
        &ReproduceOptions {
            particles: Some(n),
            t_end_s: Some(t_end),
            ..opts.clone()
        },
    )?;
    let mut eps_rows = Vec::new();
    for eps in EPS_SENSITIVITY {
        let s: Vec<_> = base
            .iter()
            .map(|r| structure_of(&r0, &r.positions, eps))
            .collect::<Result<_>>()?;
        let iof = Stat::of(&s.iter().map(|x| x.iof).collect::<Vec<_>>());
        let nbl = Stat::of(&s.iter().map(|x| x.nbl).collect::<Vec<_>>());
        eps_rows.push(BondToleranceRow {
            eps,
            iof,
            nbl,
            d_iof: iof.mean - b_iof.mean,
            z_iof: z_score(&iof, &b_iof),
            d_nbl: nbl.mean - b_nbl.mean,
            z_nbl: z_score(&nbl, &b_nbl),
        });
    }
    write_csv(
        &out.join("sensitivity.csv"),
        &[
            "variant",
            "family",
            "iof_mean",
            "iof_sd",
            "nbl_mean",
            "nbl_sd",
            "psi6_mean",
            "psi6_sd",
            "z_iof",
            "z_nbl",
            "wall_s",
        ],
        &rows,
    )?;
    // figure: IOF and NBL bands per variant
    let mut iof_s = Vec::new();
    let mut nbl_s = Vec::new();
    for v in &vars {
        let runs = by(&v.name);
        for (col, dst) in [("iof", &mut iof_s), ("nbl", &mut nbl_s)] {
            let b = capfilm::ensemble::band(&runs, col)?;
            dst.push(
                Series::new(v.name.clone(), b.iter().map(|p| (p.0 * 1e6, p.1)).collect())
                    .with_band(
                        b.iter()
                            .map(|p| (p.0 * 1e6, p.1 - p.2, p.1 + p.2))
                            .collect(),
                    ),
            );
        }
    }
    let p: Vec<Panel> = vec![
        (
            "IOF".into(),
            Axis::log("t (µs)"),
            Axis::linear("IOF"),
            iof_s,
        ),
        (
            "NBL".into(),
            Axis::log("t (µs)"),
            Axis::linear("NBL"),
            nbl_s,
        ),
    ];
    panels(
        &out.join("sensitivity.svg"),
        &format!("Sensitivity to the assumed values: mono 100 nm, {n} particles, {seeds} seeds, mean ± 1 s.d."),
        &p,
        2,
    )?;
    let wall = start.elapsed().as_secs_f64();
    let res = SensitivityResult {
        particles: n,
        seeds,
        t_end_s: t_end,
        t_end_us: t_end * 1e6,
        runs: results.len(),
        wall_s: wall,
        variants: table,
        bond_tolerance: eps_rows,
        flagged,
        command: format!(
            "cargo run --release -- reproduce --sensitivity{}",
            if n != PARTICLES || seeds != SEEDS || t_end != T_END_S {
                format!(" --particles {n} --seeds {seeds} --t-end {t_end:e}")
            } else {
                String::new()
            }
        ),
        limits: Limits::new(),
    };
    write_json(&out.join("sensitivity.json"), &res)?;
    write_atomic(&out.join("SENSITIVITY.md"), render(&res)?.as_bytes())?;
    let flagged = &res.flagged;
    Ok(json!({
        "headline": format!("{} variants × {seeds} seeds ({n} particles, {:.0} µs) in {wall:.0} s; beyond the seed spread: {}", vars.len(), t_end * 1e6, if flagged.is_empty() { "none".to_string() } else { flagged.join("; ") }),
        "wall_time_s": wall,
        "variants": summary,
        "flagged": flagged,
    }))
}
