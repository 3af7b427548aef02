//! `capfilm reproduce`: the paper's figures from ensembles of seeds.
//!
//! Six systems (`data/scenes/{mono-80nm, mono-100nm, mono-120nm,
//! binary-80-100nm, binary-100-120nm, binary-80-120nm}.toml`), each run for
//! K seeds in parallel ([`super::ensemble`]) with the protocol overrides of
//! [`PROTOCOL`] (then the user's `--set`s), into `DIR/runs/<system>/seed-k/`.
//! From those runs:
//!
//! - Fig. 1 (`fig1_iof_nbl_mono.{csv,svg}`): IOF and NBL against time of the
//!   three mono systems, mean and ±1 s.d. band over seeds;
//! - Fig. 2 (`fig2_iof_nbl_binary.{csv,svg}`): the same for the binary
//!   systems (80–100 first, the other two beside it);
//! - Fig. 3 (`fig3_rdf_mono-100nm.{csv,svg}`): g(r) of the final mono 100 nm
//!   structure ([`super::reproduce_rdf`]);
//! - Fig. 4a–c (`fig4{a,b,c}_rdf_<system>.{csv,svg}`): g(r) and the partials
//!   of the three binary systems;
//! - `snapshot_<system>.svg`: the final structure of seed 1;
//! - `final_structure.csv`, `plateau.csv`, `reproduce.json` and `CLAIMS.md`
//!   (every claim of the paper with our numbers and a verdict,
//!   [`super::reproduce_claims`]).

use super::ensemble::{self, band, job_dir, run_jobs, EnsembleProgress, Job, SeedRun, Stat};
use super::reproduce_claims;
use super::reproduce_rdf::{self, RdfMetrics};
use crate::error::{Error, Result};
use crate::output::atomic::write_atomic;
use crate::output::format::{csv_header_line, push_csv_field, push_f64};
use crate::output::plots::{panels, snapshot, Axis, Panel, Series};
use crate::output::summary::write_json;
use crate::scene::{Resolved, Scene};
use crate::system::SimBox;
use serde::Serialize;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// One of the paper's systems.
#[derive(Clone, Copy, Debug)]
pub struct SystemDef {
    pub name: &'static str,
    pub toml: &'static str,
    pub binary: bool,
}

/// The six systems of the paper, mono first.
pub const SYSTEMS: [SystemDef; 6] = [
    SystemDef {
        name: "mono-80nm",
        toml: include_str!("../../data/scenes/mono-80nm.toml"),
        binary: false,
    },
    SystemDef {
        name: "mono-100nm",
        toml: include_str!("../../data/scenes/mono-100nm.toml"),
        binary: false,
    },
    SystemDef {
        name: "mono-120nm",
        toml: include_str!("../../data/scenes/mono-120nm.toml"),
        binary: false,
    },
    SystemDef {
        name: "binary-80-100nm",
        toml: include_str!("../../data/scenes/binary-80-100nm.toml"),
        binary: true,
    },
    SystemDef {
        name: "binary-100-120nm",
        toml: include_str!("../../data/scenes/binary-100-120nm.toml"),
        binary: true,
    },
    SystemDef {
        name: "binary-80-120nm",
        toml: include_str!("../../data/scenes/binary-80-120nm.toml"),
        binary: true,
    },
];

/// The reproduction protocol: overrides applied to every scene before the
/// user's `--set`s. The overdamped model (ζ r' = ΣF: m/ζ ≈ 2.8 ns is far
/// below the capillary approach time; it drops the contact dashpot and
/// lubrication, and `paper/ASSUMPTIONS.md` checks it against the paper's
/// inertial model) integrated with the sparse Rosenbrock method at a loose
/// tolerance (the timestep study, `validation/timestep/REPORT.md`, checks
/// that this does not move the observables beyond the seed spread), to
/// 100 µs (10× the paper's 10 µs) on a log output grid of 10 points per
/// decade from 10 ns, without trajectory files. The inertial model at the
/// same tolerance costs ~1.6× more steps; on this shared 2-core machine the
/// 48 runs to 100 µs take about 1900 CPU-seconds overdamped.
pub const PROTOCOL: [&str; 8] = [
    "dynamics.model=\"overdamped\"",
    "solver.method=\"rosenbrock\"",
    "solver.rtol=1e-2",
    "output.time_grid=\"log\"",
    "output.interval_s=1e-8",
    "output.points_per_decade=10",
    "output.t_end_s=1e-4",
    "output.trajectory_interval_s=0",
];

/// Bond tolerances at which the final structures are re-analysed (the
/// scene's ε = 0.05 is the main one).
pub const EPS_SENSITIVITY: [f64; 3] = [0.02, 0.05, 0.10];

/// Bins of the paper g(r) (0.01 mean diameters up to 5).
pub const RDF_BINS: usize = 500;
/// Range of the paper g(r) in mean diameters.
pub const RDF_MAX_OVER_D: f64 = 5.0;

/// What `capfilm reproduce` is asked to do.
#[derive(Clone, Debug)]
pub struct ReproduceOptions {
    /// Figures to make (1–4); empty = all.
    pub figures: Vec<u8>,
    /// Systems to run (names of [`SYSTEMS`]); empty = those the figures need.
    pub systems: Vec<String>,
    /// Seeds per system (1..=K).
    pub seeds: usize,
    pub out: PathBuf,
    /// `--set` overrides, applied after the protocol.
    pub sets: Vec<String>,
    /// Particle count instead of the paper's 2000.
    pub particles: Option<usize>,
    /// End time instead of the protocol's.
    pub t_end_s: Option<f64>,
    /// Read back finished runs of identical scenes instead of running them.
    pub reuse: bool,
}

impl Default for ReproduceOptions {
    fn default() -> Self {
        ReproduceOptions {
            figures: Vec::new(),
            systems: Vec::new(),
            seeds: 8,
            out: PathBuf::from("paper"),
            sets: Vec::new(),
            particles: None,
            t_end_s: None,
            reuse: false,
        }
    }
}

/// Largest number of seeds accepted.
pub const MAX_SEEDS: usize = 1000;

impl ReproduceOptions {
    pub fn check(&self) -> Result<()> {
        if let Some(f) = self.figures.iter().find(|f| !(1..=4).contains(*f)) {
            return Err(Error::Input(format!(
                "--figure {f} is not a figure of the paper (allowed: 1, 2, 3, 4)"
            )));
        }
        if self.seeds == 0 || self.seeds > MAX_SEEDS {
            return Err(Error::Input(format!(
                "--seeds {} is out of range (allowed: 1 to {MAX_SEEDS})",
                self.seeds
            )));
        }
        if let Some(s) = self
            .systems
            .iter()
            .find(|s| !SYSTEMS.iter().any(|d| d.name == *s))
        {
            return Err(Error::Input(format!(
                "--system '{s}' is not one of the paper's systems (allowed: {})",
                SYSTEMS.map(|d| d.name).join(", ")
            )));
        }
        if let Some(n) = self.particles {
            if n < 10 {
                return Err(Error::Input(format!(
                    "--particles {n} is too few for the structure measures (allowed: at least 10)"
                )));
            }
        }
        if let Some(t) = self.t_end_s {
            if !(t.is_finite() && t > 0.0) {
                return Err(Error::Input(format!(
                    "--t-end {t} must be a positive time in seconds"
                )));
            }
        }
        Ok(())
    }

    fn wants(&self, fig: u8) -> bool {
        self.figures.is_empty() || self.figures.contains(&fig)
    }

    /// The systems to run, in [`SYSTEMS`] order.
    pub fn selected(&self) -> Vec<SystemDef> {
        SYSTEMS
            .iter()
            .copied()
            .filter(|d| {
                if !self.systems.is_empty() {
                    return self.systems.iter().any(|s| s == d.name);
                }
                (d.binary && (self.wants(2) || self.wants(4)))
                    || (!d.binary && self.wants(1))
                    || (d.name == "mono-100nm" && self.wants(3))
            })
            .collect()
    }
}

/// The resolved scene of `sys` for seed `seed` under the protocol and the
/// options.
pub fn scene_for(sys: &SystemDef, seed: u64, opts: &ReproduceOptions) -> Result<Resolved> {
    let mut sets: Vec<String> = PROTOCOL.iter().map(|s| s.to_string()).collect();
    if let Some(n) = opts.particles {
        sets.push(format!("particles.count={n}"));
    }
    if let Some(t) = opts.t_end_s {
        sets.push(format!("output.t_end_s={t:e}"));
    }
    sets.extend(opts.sets.iter().cloned());
    sets.push(format!("seed={seed}"));
    Scene::from_toml_with_sets(sys.toml, &format!("data/scenes/{}.toml", sys.name), &sets)?
        .resolve()
}

/// Time-resolved ensemble statistics of one system.
#[derive(Clone, Debug, Serialize)]
pub struct Curves {
    pub t_s: Vec<f64>,
    pub iof: Vec<(f64, f64)>,
    pub nbl: Vec<(f64, f64)>,
    pub psi6: Vec<(f64, f64)>,
    pub clusters: Vec<(f64, f64)>,
    pub mean_coordination: Vec<(f64, f64)>,
}

/// Final-structure statistics over seeds.
#[derive(Clone, Debug, Serialize)]
pub struct FinalStats {
    pub iof: Stat,
    pub nbl: Stat,
    pub psi6: Stat,
    pub psi6_local: Stat,
    pub mean_coordination: Stat,
    pub clusters: Stat,
    pub largest_cluster: Stat,
    /// (ε, IOF, NBL) re-analysed at the bond tolerances of [`EPS_SENSITIVITY`].
    pub by_bond_tolerance: Vec<(f64, Stat, Stat)>,
}

/// Plateau and equilibration-time figures of one system.
#[derive(Clone, Debug, Serialize)]
pub struct Plateau {
    pub t_end_s: f64,
    /// |m(t_end) − m(t_end/10)| / m(t_end) of the ensemble-mean IOF.
    pub iof_rel_change_last_decade: f64,
    pub nbl_rel_change_last_decade: f64,
    /// Both below [`PLATEAU_TOLERANCE`].
    pub met: bool,
    /// Ensemble-mean IOF and NBL at 1 µs and 10 µs (NaN past t_end).
    pub iof_1us: f64,
    pub iof_10us: f64,
    pub nbl_1us: f64,
    pub nbl_10us: f64,
    /// Time for each seed's IOF to reach 50 % / 90 % of its final value.
    pub t50_iof_s: Stat,
    pub t90_iof_s: Stat,
    /// Time for each seed's NBL to cover 50 % / 90 % of its total drop.
    pub t50_nbl_s: Stat,
    pub t90_nbl_s: Stat,
}

/// Relative change over the last decade below which a curve counts as a
/// plateau.
pub const PLATEAU_TOLERANCE: f64 = 0.01;

/// Everything computed for one system.
#[derive(Clone, Debug, Serialize)]
pub struct SystemResult {
    pub name: String,
    pub binary: bool,
    pub radii_m: Vec<f64>,
    pub mean_diameter_m: f64,
    pub n: usize,
    pub seeds: usize,
    pub curves: Curves,
    pub initial: FinalStats,
    #[serde(rename = "final")]
    pub fin: FinalStats,
    pub plateau: Plateau,
    pub rdf: RdfMetrics,
    /// Sum over seeds of the runs' wall times, s.
    pub run_wall_s: f64,
    #[serde(skip)]
    pub resolved: Option<Resolved>,
}

/// Linear interpolation of (t, y) at `at` (NaN outside the range).
pub fn interp(t: &[f64], y: &[f64], at: f64) -> f64 {
    if t.is_empty() || at < t[0] || at > t[t.len() - 1] {
        return f64::NAN;
    }
    let k = t.partition_point(|&x| x < at);
    if k == 0 {
        return y[0];
    }
    if t[k] == at {
        return y[k];
    }
    let (t0, t1, y0, y1) = (t[k - 1], t[k], y[k - 1], y[k]);
    y0 + (y1 - y0) * (at - t0) / (t1 - t0)
}

/// First time (linearly interpolated) at which y crosses `level` going in
/// the direction `up`; NaN if it never does.
pub fn first_crossing(t: &[f64], y: &[f64], level: f64, up: bool) -> f64 {
    let reached = |v: f64| if up { v >= level } else { v <= level };
    for k in 0..y.len() {
        if reached(y[k]) {
            if k == 0 {
                return t[0];
            }
            let (y0, y1) = (y[k - 1], y[k]);
            return t[k - 1] + (t[k] - t[k - 1]) * (level - y0) / (y1 - y0);
        }
    }
    f64::NAN
}

fn structure_stats(r: &Resolved, finals: &[Vec<[f64; 2]>]) -> Result<FinalStats> {
    let eps0 = r.scene.analysis.bond_tolerance;
    let main: Vec<_> = finals
        .iter()
        .map(|x| ensemble::structure_of(r, x, eps0))
        .collect::<Result<_>>()?;
    let col = |f: &dyn Fn(&crate::analysis::Structure) -> f64| {
        Stat::of(&main.iter().map(f).collect::<Vec<_>>())
    };
    let mut by = Vec::new();
    for &eps in &EPS_SENSITIVITY {
        let s: Vec<_> = finals
            .iter()
            .map(|x| ensemble::structure_of(r, x, eps))
            .collect::<Result<_>>()?;
        by.push((
            eps,
            Stat::of(&s.iter().map(|s| s.iof).collect::<Vec<_>>()),
            Stat::of(&s.iter().map(|s| s.nbl).collect::<Vec<_>>()),
        ));
    }
    Ok(FinalStats {
        iof: col(&|s| s.iof),
        nbl: col(&|s| s.nbl),
        psi6: col(&|s| s.psi6),
        psi6_local: col(&|s| s.psi6_local),
        mean_coordination: col(&|s| s.mean_coordination),
        clusters: col(&|s| s.n_clusters as f64),
        largest_cluster: col(&|s| s.largest_cluster as f64),
        by_bond_tolerance: by,
    })
}

fn plateau(runs: &[&SeedRun], c: &Curves) -> Result<Plateau> {
    let t = &c.t_s;
    let t_end = t.last().copied().unwrap_or(0.0);
    let im: Vec<f64> = c.iof.iter().map(|p| p.0).collect();
    let nm: Vec<f64> = c.nbl.iter().map(|p| p.0).collect();
    let rel = |y: &[f64]| {
        let a = y.last().copied().unwrap_or(f64::NAN);
        let b = interp(t, y, t_end / 10.0);
        ((a - b) / a).abs()
    };
    let (ri, rn) = (rel(&im), rel(&nm));
    let mut t50i = Vec::new();
    let mut t90i = Vec::new();
    let mut t50n = Vec::new();
    let mut t90n = Vec::new();
    for r in runs {
        let ts = r.column("t_s")?;
        let i = r.column("iof")?;
        let n = r.column("nbl")?;
        let (i0, i1) = (i[0], i[i.len() - 1]);
        let (n0, n1) = (n[0], n[n.len() - 1]);
        t50i.push(first_crossing(&ts, &i, i0 + 0.5 * (i1 - i0), true));
        t90i.push(first_crossing(&ts, &i, i0 + 0.9 * (i1 - i0), true));
        t50n.push(first_crossing(&ts, &n, n0 - 0.5 * (n0 - n1), false));
        t90n.push(first_crossing(&ts, &n, n0 - 0.9 * (n0 - n1), false));
    }
    Ok(Plateau {
        t_end_s: t_end,
        iof_rel_change_last_decade: ri,
        nbl_rel_change_last_decade: rn,
        met: ri < PLATEAU_TOLERANCE && rn < PLATEAU_TOLERANCE,
        iof_1us: interp(t, &im, 1e-6),
        iof_10us: interp(t, &im, 1e-5),
        nbl_1us: interp(t, &nm, 1e-6),
        nbl_10us: interp(t, &nm, 1e-5),
        t50_iof_s: Stat::of(&t50i),
        t90_iof_s: Stat::of(&t90i),
        t50_nbl_s: Stat::of(&t50n),
        t90_nbl_s: Stat::of(&t90n),
    })
}

fn curves(runs: &[&SeedRun]) -> Result<Curves> {
    let b = |c: &str| -> Result<Vec<(f64, f64)>> {
        Ok(band(runs, c)?.into_iter().map(|(_, m, s)| (m, s)).collect())
    };
    Ok(Curves {
        t_s: band(runs, "t_s")?.into_iter().map(|p| p.0).collect(),
        iof: b("iof")?,
        nbl: b("nbl")?,
        psi6: b("psi6")?,
        clusters: b("clusters")?,
        mean_coordination: b("mean_coordination")?,
    })
}

/// Initial positions of every seed of a system (the t = 0 structure).
fn initial_positions(r: &Resolved, seeds: usize) -> Result<Vec<Vec<[f64; 2]>>> {
    (1..=seeds as u64)
        .map(|k| {
            let mut s = r.scene.clone();
            s.seed = k;
            crate::init::initial_positions(&s.resolve()?)
        })
        .collect()
}

/// Progress of the whole reproduction (one bar).
pub type ProgressFn<'a> = &'a (dyn Fn(EnsembleProgress) + Sync);

/// Run the reproduction; returns its headline figures as JSON.
pub fn reproduce(opts: &ReproduceOptions, progress: ProgressFn) -> Result<serde_json::Value> {
    opts.check()?;
    let start = Instant::now();
    let systems = opts.selected();
    let runs_root = opts.out.join("runs");
    let mut jobs = Vec::new();
    let mut first_scene = Vec::new();
    for sys in &systems {
        for k in 1..=opts.seeds as u64 {
            let r = scene_for(sys, k, opts)?;
            if k == 1 {
                first_scene.push(r.clone());
            }
            jobs.push(Job {
                group: sys.name.to_string(),
                dir: job_dir(&runs_root, sys.name, k),
                resolved: r,
            });
        }
    }
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| Error::io("create the output directory", &opts.out, e))?;
    let results = run_jobs(&jobs, opts.reuse, progress)?;
    let sim_wall = start.elapsed().as_secs_f64();
    let mut out_sys = Vec::new();
    for (sys, r) in systems.iter().zip(&first_scene) {
        let runs: Vec<&SeedRun> = results.iter().filter(|x| x.group == sys.name).collect();
        let finals: Vec<Vec<[f64; 2]>> = runs.iter().map(|x| x.positions.clone()).collect();
        let c = curves(&runs)?;
        let rdf = reproduce_rdf::metrics(r, &finals, sys.binary)?;
        let bbox = SimBox::new(r.side, r.scene.bbox.boundary);
        if let Some(x) = finals.first() {
            snapshot(
                &opts.out.join(format!("snapshot_{}.svg", sys.name)),
                x,
                &r.radii,
                &r.species,
                &bbox,
                &format!(
                    "{}: final structure of seed 1 at t = {:.3} µs",
                    sys.name,
                    1e6 * r.scene.output.t_end_s
                ),
            )?;
        }
        out_sys.push(SystemResult {
            name: sys.name.to_string(),
            binary: sys.binary,
            radii_m: r.species_radii.clone(),
            mean_diameter_m: 2.0 * r.radii.iter().sum::<f64>() / r.n as f64,
            n: r.n,
            seeds: runs.len(),
            plateau: plateau(&runs, &c)?,
            curves: c,
            initial: structure_stats(r, &initial_positions(r, opts.seeds)?)?,
            fin: structure_stats(r, &finals)?,
            rdf,
            run_wall_s: runs.iter().map(|x| x.wall_s()).sum(),
            resolved: Some(r.clone()),
        });
    }
    let mono: Vec<&SystemResult> = out_sys.iter().filter(|s| !s.binary).collect();
    let binary: Vec<&SystemResult> = out_sys.iter().filter(|s| s.binary).collect();
    let mut files = Vec::new();
    if opts.wants(1) && !mono.is_empty() {
        files.extend(timeseries_figure(
            &opts.out,
            "fig1_iof_nbl_mono",
            "Fig. 1: IOF and NBL of the mono-disperse systems",
            &mono,
        )?);
    }
    if opts.wants(2) && !binary.is_empty() {
        files.extend(timeseries_figure(
            &opts.out,
            "fig2_iof_nbl_binary",
            "Fig. 2: IOF and NBL of the binary systems",
            &binary,
        )?);
    }
    if opts.wants(3) {
        if let Some(s) = out_sys.iter().find(|s| s.name == "mono-100nm") {
            files.extend(reproduce_rdf::figure3(&opts.out, s, &mono)?);
        }
    }
    if opts.wants(4) {
        for (k, s) in binary.iter().enumerate() {
            let letter = ["a", "b", "c"].get(k).copied().unwrap_or("x");
            files.extend(reproduce_rdf::figure4(&opts.out, letter, s)?);
        }
    }
    write_final_table(&opts.out.join("final_structure.csv"), &out_sys, &results)?;
    write_plateau_table(&opts.out.join("plateau.csv"), &out_sys)?;
    let wall = start.elapsed().as_secs_f64();
    let claims = reproduce_claims::write(&opts.out.join("CLAIMS.md"), &out_sys, opts, wall)?;
    let reused = results.iter().filter(|r| r.reused).count();
    let summary = serde_json::json!({
        "protocol": PROTOCOL,
        "sets": opts.sets,
        "seeds": opts.seeds,
        "particles": opts.particles,
        "t_end_s": opts.t_end_s,
        "threads": rayon::current_num_threads(),
        "runs": results.len(),
        "runs_reused": reused,
        "wall_time_s": wall,
        "simulation_wall_time_s": sim_wall,
        "sum_of_run_wall_times_s": results.iter().map(|r| r.wall_s()).sum::<f64>(),
        "systems": out_sys,
        "claims": claims,
        "files": files,
    });
    write_json(&opts.out.join("reproduce.json"), &summary)?;
    let verdicts: Vec<String> = claims
        .iter()
        .map(|c| format!("{}: {}", c.id, c.verdict))
        .collect();
    Ok(serde_json::json!({
        "headline": format!(
            "{} runs ({} systems × {} seeds{}) in {:.0} s wall; plateau met for {} of {} systems; verdicts: {}",
            results.len(),
            out_sys.len(),
            opts.seeds,
            if reused > 0 { format!(", {reused} read back") } else { String::new() },
            wall,
            out_sys.iter().filter(|s| s.plateau.met).count(),
            out_sys.len(),
            verdicts.join(", ")
        ),
        "wall_time_s": wall,
        "runs": results.len(),
        "files": files,
        "out": opts.out,
    }))
}

/// A CSV row of text and numbers.
pub enum Field {
    T(String),
    F(f64),
}

/// Write a CSV with text and float fields, atomically.
pub fn write_csv(path: &Path, header: &[&str], rows: &[Vec<Field>]) -> Result<()> {
    let mut out = csv_header_line(header);
    for row in rows {
        for (k, f) in row.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            match f {
                Field::T(s) => push_csv_field(&mut out, s),
                Field::F(v) => push_f64(&mut out, *v),
            }
        }
        out.push('\n');
    }
    write_atomic(path, out.as_bytes())
}

fn write_final_table(path: &Path, systems: &[SystemResult], runs: &[SeedRun]) -> Result<()> {
    let mut header: Vec<String> = [
        "system",
        "seed",
        "t_end_s",
        "iof",
        "nbl",
        "psi6",
        "psi6_local",
        "mean_coordination",
        "clusters",
        "largest_cluster",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for e in EPS_SENSITIVITY {
        header.push(format!("iof_eps{e:.2}"));
        header.push(format!("nbl_eps{e:.2}"));
    }
    header.push("wall_s".into());
    let mut rows = Vec::new();
    for s in systems {
        let Some(r) = &s.resolved else { continue };
        for run in runs.iter().filter(|x| x.group == s.name) {
            let st = ensemble::structure_of(r, &run.positions, r.scene.analysis.bond_tolerance)?;
            let mut row = vec![
                Field::T(s.name.clone()),
                Field::F(run.seed as f64),
                Field::F(s.plateau.t_end_s),
                Field::F(st.iof),
                Field::F(st.nbl),
                Field::F(st.psi6),
                Field::F(st.psi6_local),
                Field::F(st.mean_coordination),
                Field::F(st.n_clusters as f64),
                Field::F(st.largest_cluster as f64),
            ];
            for e in EPS_SENSITIVITY {
                let se = ensemble::structure_of(r, &run.positions, e)?;
                row.push(Field::F(se.iof));
                row.push(Field::F(se.nbl));
            }
            row.push(Field::F(run.wall_s()));
            rows.push(row);
        }
    }
    let h: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    write_csv(path, &h, &rows)
}

fn write_plateau_table(path: &Path, systems: &[SystemResult]) -> Result<()> {
    let header = [
        "system",
        "t_end_s",
        "iof_final_mean",
        "iof_final_sd",
        "nbl_final_mean",
        "nbl_final_sd",
        "iof_rel_change_last_decade",
        "nbl_rel_change_last_decade",
        "plateau_met",
        "t50_iof_mean_s",
        "t50_iof_sd_s",
        "t90_iof_mean_s",
        "t90_iof_sd_s",
        "t50_nbl_mean_s",
        "t50_nbl_sd_s",
        "t90_nbl_mean_s",
        "t90_nbl_sd_s",
    ];
    let rows: Vec<Vec<Field>> = systems
        .iter()
        .map(|s| {
            let p = &s.plateau;
            vec![
                Field::T(s.name.clone()),
                Field::F(p.t_end_s),
                Field::F(s.fin.iof.mean),
                Field::F(s.fin.iof.sd),
                Field::F(s.fin.nbl.mean),
                Field::F(s.fin.nbl.sd),
                Field::F(p.iof_rel_change_last_decade),
                Field::F(p.nbl_rel_change_last_decade),
                Field::F(if p.met { 1.0 } else { 0.0 }),
                Field::F(p.t50_iof_s.mean),
                Field::F(p.t50_iof_s.sd),
                Field::F(p.t90_iof_s.mean),
                Field::F(p.t90_iof_s.sd),
                Field::F(p.t50_nbl_s.mean),
                Field::F(p.t50_nbl_s.sd),
                Field::F(p.t90_nbl_s.mean),
                Field::F(p.t90_nbl_s.sd),
            ]
        })
        .collect();
    write_csv(path, &header, &rows)
}

/// Columns of the time-series figure CSVs, per system.
pub const CURVE_COLUMNS: [&str; 8] = [
    "iof_mean",
    "iof_sd",
    "nbl_mean",
    "nbl_sd",
    "psi6_mean",
    "psi6_sd",
    "clusters_mean",
    "clusters_sd",
];

fn mean_series(name: &str, t: &[f64], scale: f64, y: &[(f64, f64)], with_band: bool) -> Series {
    let pts: Vec<(f64, f64)> = t.iter().zip(y).map(|(t, p)| (t * scale, p.0)).collect();
    let s = Series::new(name, pts);
    if with_band {
        s.with_band(
            t.iter()
                .zip(y)
                .map(|(t, p)| (t * scale, p.0 - p.1, p.0 + p.1))
                .collect(),
        )
    } else {
        s
    }
}

/// IOF and NBL against time of several systems: `stem.csv` (t_s, then
/// `<system>_<CURVE_COLUMNS>`) and `stem.svg` (four panels).
fn timeseries_figure(
    out: &Path,
    stem: &str,
    title: &str,
    systems: &[&SystemResult],
) -> Result<Vec<String>> {
    let t = &systems[0].curves.t_s;
    if let Some(s) = systems.iter().find(|s| s.curves.t_s != *t) {
        return Err(Error::Input(format!(
            "{} has different output times from {}; run the systems with the same output settings",
            s.name, systems[0].name
        )));
    }
    let mut header = vec!["t_s".to_string()];
    for s in systems {
        for c in CURVE_COLUMNS {
            header.push(format!("{}_{c}", s.name));
        }
    }
    let rows: Vec<Vec<f64>> = (0..t.len())
        .map(|k| {
            let mut row = vec![t[k]];
            for s in systems {
                let c = &s.curves;
                for (m, sd) in [c.iof[k], c.nbl[k], c.psi6[k], c.clusters[k]] {
                    row.push(m);
                    row.push(sd);
                }
            }
            row
        })
        .collect();
    let h: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    crate::output::csv_out::write_table(&out.join(format!("{stem}.csv")), &h, &rows)?;
    let us = 1e6;
    let iof: Vec<Series> = systems
        .iter()
        .map(|s| mean_series(&s.name, t, us, &s.curves.iof, true))
        .collect();
    let nbl: Vec<Series> = systems
        .iter()
        .map(|s| mean_series(&s.name, t, us, &s.curves.nbl, true))
        .collect();
    let early: Vec<Series> = systems
        .iter()
        .flat_map(|s| {
            let k = t.partition_point(|&x| x <= 1e-5 * (1.0 + 1e-9));
            [
                mean_series(
                    &format!("{} IOF", s.name),
                    &t[..k],
                    us,
                    &s.curves.iof[..k],
                    false,
                ),
                mean_series(
                    &format!("{} NBL", s.name),
                    &t[..k],
                    us,
                    &s.curves.nbl[..k],
                    false,
                )
                .dashed(),
            ]
        })
        .collect();
    let scaled: Vec<Series> = systems
        .iter()
        .map(|s| {
            let f = 2e-7 / s.mean_diameter_m;
            mean_series(&s.name, t, us * f, &s.curves.iof, true)
        })
        .collect();
    let t_end_us = us * t.last().copied().unwrap_or(0.0);
    let p: Vec<Panel> = vec![
        (
            "(a) IOF, mean ± 1 s.d. over seeds".into(),
            Axis::log("t (µs)"),
            Axis::linear("IOF").with_range(0.0, 1.0),
            iof,
        ),
        (
            "(b) NBL, mean ± 1 s.d. over seeds".into(),
            Axis::log("t (µs)"),
            Axis::linear("NBL").with_range(0.0, 1.0),
            nbl,
        ),
        (
            format!(
                "(c) the paper's time axis: first {} µs (IOF solid, NBL dashed)",
                t_end_us.min(10.0)
            ),
            Axis::linear("t (µs)").with_range(0.0, t_end_us.min(10.0)),
            Axis::linear("IOF, NBL").with_range(0.0, 1.0),
            early,
        ),
        (
            "(d) IOF against t scaled by 200 nm / mean diameter".into(),
            Axis::log("t × (200 nm / d̄) (µs)"),
            Axis::linear("IOF").with_range(0.0, 1.0),
            scaled,
        ),
    ];
    panels(&out.join(format!("{stem}.svg")), title, &p, 2)?;
    Ok(vec![format!("{stem}.csv"), format!("{stem}.svg")])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolation_and_crossings() {
        let t = [0.0, 1.0, 2.0, 4.0];
        let y = [0.0, 0.5, 0.6, 1.0];
        assert_eq!(interp(&t, &y, 1.0), 0.5);
        assert!((interp(&t, &y, 3.0) - 0.8).abs() < 1e-15);
        assert!(interp(&t, &y, 5.0).is_nan());
        assert!((first_crossing(&t, &y, 0.25, true) - 0.5).abs() < 1e-15);
        assert!((first_crossing(&t, &y, 0.9, true) - 3.5).abs() < 1e-12);
        assert!(first_crossing(&t, &y, 2.0, true).is_nan());
        let down = [1.0, 0.8, 0.7, 0.2];
        assert!((first_crossing(&t, &down, 0.9, false) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn options_are_checked_and_select_the_systems_a_figure_needs() {
        let o = ReproduceOptions {
            figures: vec![3],
            ..ReproduceOptions::default()
        };
        assert_eq!(
            o.selected().iter().map(|s| s.name).collect::<Vec<_>>(),
            ["mono-100nm"]
        );
        let o = ReproduceOptions {
            figures: vec![2],
            ..ReproduceOptions::default()
        };
        assert!(o.selected().iter().all(|s| s.binary) && o.selected().len() == 3);
        assert_eq!(ReproduceOptions::default().selected().len(), 6);
        let bad = ReproduceOptions {
            figures: vec![7],
            ..ReproduceOptions::default()
        };
        assert!(bad.check().unwrap_err().to_string().contains("--figure 7"));
    }

    #[test]
    fn every_system_scene_resolves_with_the_protocol() {
        for s in SYSTEMS {
            let r = scene_for(&s, 3, &ReproduceOptions::default()).unwrap();
            assert_eq!(r.n, 2000);
            assert_eq!(r.scene.seed, 3);
            assert_eq!(r.scene.name, s.name);
            assert_eq!(r.species_radii.len(), if s.binary { 2 } else { 1 });
            // coverage 0.05: Σπ R² = 0.05 · side²
            let cov: f64 = r
                .radii
                .iter()
                .map(|x| std::f64::consts::PI * x * x)
                .sum::<f64>()
                / (r.side * r.side);
            assert!((cov - 0.05).abs() < 1e-9, "{}: coverage {cov}", s.name);
            assert_eq!(r.scene.output.t_end_s, 1e-4);
        }
    }
}
