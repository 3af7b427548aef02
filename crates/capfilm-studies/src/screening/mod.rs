//! `capfilm study screening` (issue 12 part 4; docs/DESIGN.md §15): which
//! screening rule and candidate set of the capillary force lets the film
//! order as the paper describes.
//!
//! Mono 100 nm, the reproduction protocol (`crate::reproduce::PROTOCOL`),
//! [`limits::SEEDS`] seeds to [`limits::T_END_S`], for each rule of
//! [`RULES`]. Each seed runs on its own, so a seed that stops (diverges)
//! is recorded with its error in `<rule>/runs/mono-100nm/seed-k/failed.txt`
//! and its partial time series, and does not cancel the others; with
//! `--reuse` finished and failed seeds are read back. A rule with
//! [`Rule::stop_on_collapse`] ends each seed at its collapse (a finished
//! run that did not reach the end time: its final state is the collapsed
//! one). A rule whose seeds all reach the end time also gets the reproduction's figures in `<rule>/` (IOF/NBL
//! curves, g(r), snapshot, final structure). The study writes
//! `screening.json`, `summary.csv`, `curves.csv`, `iof_nbl.svg` and
//! `REPORT.md`, and chooses the default by the two criteria of
//! docs/DESIGN.md §15.

pub mod limits;
pub mod result;

use crate::reproduce::{self, scene_for, ReproduceOptions, SYSTEMS};
use crate::StudyOptions;
use capfilm::analysis::{bonds, clusters, coordination};
use capfilm::ensemble::{job_dir, run_jobs, Job, SeedRun, Stat};
use capfilm::error::{Error, Result};
use capfilm::output::plots::{panels, Axis, Panel, Series};
use capfilm::system::SimBox;
use limits::*;
use rayon::prelude::*;
use result::{RuleResult, ScreeningResult, SeedResult};
use std::path::Path;
use std::time::Instant;

/// One screening rule and candidate set.
#[derive(Clone, Copy, Debug)]
pub struct Rule {
    /// Directory and report name.
    pub name: &'static str,
    pub label: &'static str,
    /// Scene overrides.
    pub sets: &'static [&'static str],
    /// Closeness to the paper's words, 0 closest (docs/DESIGN.md §15).
    pub words_rank: usize,
    /// End each seed once its film has collapsed (`output.stop_at_overlap`
    /// = [`COLLAPSE_OVERLAP`]): past that the contact model is out of its
    /// range and the run only crawls at ever smaller steps.
    pub stop_on_collapse: bool,
}

/// The six rules of the study, in the order.
pub const RULES: [Rule; 6] = [
    Rule {
        name: "gabriel",
        label: "Gabriel on Delaunay",
        sets: &["capillary.screening=\"gabriel\""],
        words_rank: 3,
        stop_on_collapse: false,
    },
    Rule {
        name: "none",
        label: "none on Delaunay",
        sets: &["capillary.screening=\"none\""],
        words_rank: 4,
        stop_on_collapse: false,
    },
    Rule {
        name: "line-of-sight",
        label: "line-of-sight on Delaunay",
        sets: &["capillary.screening=\"line-of-sight\""],
        words_rank: 0,
        stop_on_collapse: false,
    },
    Rule {
        name: "line-of-sight-cutoff-2um",
        label: "line-of-sight on a 2 µm cut-off",
        sets: &[
            "capillary.screening=\"line-of-sight\"",
            "capillary.neighbors=\"cutoff\"",
            "capillary.cutoff_m=2e-6",
        ],
        words_rank: 1,
        stop_on_collapse: false,
    },
    Rule {
        name: "line-of-sight-cutoff-5um",
        label: "line-of-sight on a 5 µm cut-off",
        // its seeds take hours (≈ 10⁵ occluder candidates): a checkpoint
        // every 5 µs lets an interrupted study resume them (bit-identically)
        sets: &[
            "capillary.screening=\"line-of-sight\"",
            "capillary.neighbors=\"cutoff\"",
            "capillary.cutoff_m=5e-6",
            "output.checkpoint_interval_s=5e-6",
        ],
        words_rank: 2,
        stop_on_collapse: false,
    },
    Rule {
        name: "all",
        label: "all pairs (superposition)",
        // the film collapses (particles pile into each other) and the step
        // shrinks without bound: stop once it falls below 1e-12 s, 30× below
        // the smallest step of the screened rules (3e-11 s)
        sets: &[
            "capillary.screening=\"none\"",
            "capillary.neighbors=\"all\"",
            "solver.h_min_s=1e-12",
        ],
        words_rank: 5,
        stop_on_collapse: true,
    },
];

/// The system of the study.
const SYSTEM: &str = "mono-100nm";

/// Marker of a seed that stopped early (its error message).
const FAILED: &str = "failed.txt";

/// Run (or read back) every rule and write the outputs into `out`; with
/// `opts.variants`, run only the rules named there and read the others
/// back where their seeds finished (the rest show as not run).
pub fn run(out: &Path, opts: &StudyOptions) -> Result<ScreeningResult> {
    if let Some(v) = opts
        .variants
        .iter()
        .find(|v| !RULES.iter().any(|r| r.name == v.as_str()))
    {
        return Err(Error::Input(format!(
            "--variant '{v}' is not a rule of the screening study (allowed: {})",
            RULES.map(|r| r.name).join(", ")
        )));
    }
    run_rules(out, opts, &RULES)
}

/// [`run`] for the rules `rules`.
pub fn run_rules(out: &Path, opts: &StudyOptions, rules: &[Rule]) -> Result<ScreeningResult> {
    let start = Instant::now();
    let (particles, seeds, t_end) = if opts.quick {
        (Some(QUICK_PARTICLES), QUICK_SEEDS, QUICK_T_END_S)
    } else {
        (None, SEEDS, T_END_S)
    };
    let sys = *SYSTEMS
        .iter()
        .find(|d| d.name == SYSTEM)
        .ok_or_else(|| Error::Input(format!("no system {SYSTEM}")))?;
    let mut results = Vec::new();
    let mut n = 0;
    for rule in rules {
        let mut sets: Vec<String> = rule.sets.iter().map(|s| s.to_string()).collect();
        if rule.stop_on_collapse {
            sets.push(format!("output.stop_at_overlap={COLLAPSE_OVERLAP}"));
        }
        sets.extend(opts.sets.iter().cloned());
        let rep = ReproduceOptions {
            figures: vec![1, 3],
            systems: vec![SYSTEM.to_string()],
            seeds,
            out: out.join(rule.name),
            sets,
            particles,
            t_end_s: Some(t_end),
            reuse: opts.reuse,
        };
        rep.check()?;
        let jobs: Vec<Job> = (1..=seeds as u64)
            .map(|k| {
                Ok(Job {
                    group: SYSTEM.to_string(),
                    dir: job_dir(&rep.out.join("runs"), SYSTEM, k),
                    resolved: scene_for(&sys, k, &rep)?,
                })
            })
            .collect::<Result<_>>()?;
        n = jobs[0].resolved.n;
        eprintln!("study screening: {} ({} seeds)", rule.name, jobs.len());
        let not_run =
            |r: &std::result::Result<SeedRun, String>| matches!(r, Err(e) if e == NOT_RUN);
        let selected = opts.variants.is_empty() || opts.variants.iter().any(|v| v == rule.name);
        let runs: Vec<std::result::Result<SeedRun, String>> = if selected {
            jobs.par_iter()
                .map(|j| capfilm::helper::without(|| run_seed(j, opts.reuse)))
                .collect()
        } else {
            jobs.iter().map(read_seed).collect()
        };
        let completed = runs.iter().all(reached_the_end);
        if runs.iter().all(not_run) {
            eprintln!("study screening: {} not run (no finished seeds)", rule.name);
        }
        if completed {
            // the reproduction's figures from the finished runs (read back)
            let figs = ReproduceOptions {
                reuse: true,
                ..rep.clone()
            };
            reproduce::reproduce(&figs, &|_| {})?;
        }
        results.push(rule_result(rule, &jobs, &runs, t_end)?);
    }
    decide(&mut results);
    let choice = results
        .iter()
        .filter(|r| r.supported)
        .min_by_key(|r| r.words_rank)
        .map(|r| r.name.clone());
    let result = ScreeningResult {
        particles: n,
        seeds,
        t_end_s: t_end,
        protocol: reproduce::PROTOCOL.iter().map(|s| s.to_string()).collect(),
        meeting_by_paper_time: results
            .iter()
            .filter(|r| r.within_paper_time)
            .map(|r| r.name.clone())
            .collect(),
        rules: results,
        choice,
        limits: Limits::default(),
        wall_s: start.elapsed().as_secs_f64(),
    };
    write(out, &result)?;
    Ok(result)
}

/// What a seed that was neither run nor found says.
const NOT_RUN: &str = "not run";

/// A seed read back without running it: finished, stopped (its
/// [`FAILED`] message) or not run.
fn read_seed(job: &Job) -> std::result::Result<SeedRun, String> {
    if let Ok(msg) = std::fs::read_to_string(job.dir.join(FAILED)) {
        return Err(msg);
    }
    match capfilm::ensemble::read_back(job) {
        Some(Ok(r)) => Ok(r),
        Some(Err(e)) => Err(e.to_string()),
        None => {
            // an interrupted run leaves its time series up to where it was
            let (h, rows) = read_timeseries(&job.dir);
            match column(&h, &rows, "t_s").last() {
                Some(t) => Err(format!(
                    "interrupted at t = {t:e} s, before the end time (no final state; the run was stopped from outside)"
                )),
                None => Err(NOT_RUN.to_string()),
            }
        }
    }
}

/// Run one seed (or read it back), recording a stop in [`FAILED`].
fn run_seed(job: &Job, reuse: bool) -> std::result::Result<SeedRun, String> {
    let marker = job.dir.join(FAILED);
    if reuse {
        if let Ok(msg) = std::fs::read_to_string(&marker) {
            return Err(msg);
        }
    }
    match run_jobs(std::slice::from_ref(job), reuse, &|_| {}) {
        Ok(mut v) if !v.is_empty() => {
            let _ = std::fs::remove_file(&marker);
            Ok(v.remove(0))
        }
        Ok(_) => Err("no run".into()),
        Err(e) => {
            let msg = e.to_string();
            let _ = std::fs::create_dir_all(&job.dir);
            let _ = std::fs::write(&marker, &msg);
            Err(msg)
        }
    }
}

/// Why a finished seed ended before the end time (`output.stop_at_overlap`).
fn stopped_early(r: &SeedRun) -> Option<String> {
    r.summary["stopped_early"]["reason"]
        .as_str()
        .map(|why| format!("the film collapsed: {why}"))
}

/// Whether a seed finished at the end time (not stopped, not ended early).
fn reached_the_end(r: &std::result::Result<SeedRun, String>) -> bool {
    r.as_ref().is_ok_and(|s| stopped_early(s).is_none())
}

/// The time series of a run directory (possibly partial): header and rows.
fn read_timeseries(dir: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let Ok(text) = std::fs::read_to_string(dir.join("timeseries.csv")) else {
        return (Vec::new(), Vec::new());
    };
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .map(|h| h.split(',').map(str::to_string).collect())
        .unwrap_or_default();
    let rows = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .filter(|r: &Vec<f64>| r.len() == header.len())
        .collect();
    (header, rows)
}

fn column(header: &[String], rows: &[Vec<f64>], name: &str) -> Vec<f64> {
    match header.iter().position(|h| h == name) {
        Some(k) => rows.iter().map(|r| r[k]).collect(),
        None => Vec::new(),
    }
}

/// The largest contact overlap R_i + R_j − L over min(R_i, R_j) (0 when
/// nothing touches).
pub fn max_overlap(x: &[[f64; 2]], radii: &[f64], bbox: &SimBox) -> f64 {
    capfilm::analysis::largest_overlap(x, radii, bbox).map_or(0.0, |(o, _)| o.max(0.0))
}

/// Particles with exactly [`CHAIN_BONDS`] bonds in clusters of at least
/// [`CHAIN_MIN_CLUSTER`], over N.
pub fn chain_fraction(x: &[[f64; 2]], radii: &[f64], bbox: &SimBox) -> f64 {
    let b = bonds(x, radii, bbox, BOND_TOLERANCE);
    let k = coordination(x.len(), &b);
    let c = clusters(x.len(), &b);
    let mut size = vec![0usize; c.count];
    for &l in &c.label {
        size[l as usize] += 1;
    }
    let chains = (0..x.len())
        .filter(|&i| k[i] == CHAIN_BONDS && size[c.label[i] as usize] >= CHAIN_MIN_CLUSTER)
        .count();
    chains as f64 / x.len().max(1) as f64
}

fn rule_result(
    rule: &Rule,
    jobs: &[Job],
    runs: &[std::result::Result<SeedRun, String>],
    t_end: f64,
) -> Result<RuleResult> {
    let mut seeds = Vec::new();
    let mut series: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = Vec::new();
    let mut finals = Vec::new();
    for (job, run) in jobs.iter().zip(runs) {
        let (header, rows) = match run {
            Ok(r) => (r.header.clone(), r.rows.clone()),
            Err(_) => read_timeseries(&job.dir),
        };
        let t = column(&header, &rows, "t_s");
        let iof = column(&header, &rows, "iof");
        let nbl = column(&header, &rows, "nbl");
        let last = |c: &str| {
            column(&header, &rows, c)
                .last()
                .copied()
                .unwrap_or(f64::NAN)
        };
        let r = &job.resolved;
        let (psi6_local, chain, overlap, wall) = match run {
            Ok(s) => {
                let bbox = SimBox::new(r.side, r.scene.bbox.boundary);
                finals.push(s.positions.clone());
                (
                    s.summary["final"]["psi6_local"].as_f64(),
                    Some(chain_fraction(&s.positions, &r.radii, &bbox)),
                    Some(max_overlap(&s.positions, &r.radii, &bbox)),
                    s.summary["wall_time_s"].as_f64().unwrap_or(f64::NAN),
                )
            }
            Err(_) => (None, None, None, f64::NAN),
        };
        seeds.push(SeedResult {
            seed: r.scene.seed,
            completed: reached_the_end(run),
            not_run: matches!(run, Err(e) if e == NOT_RUN),
            error: match run {
                Ok(s) => stopped_early(s),
                Err(e) => Some(e.clone()),
            },
            t_reached_s: t.last().copied().unwrap_or(0.0),
            iof: last("iof"),
            nbl: last("nbl"),
            clusters: last("clusters"),
            largest_cluster: last("largest_cluster"),
            psi6_local,
            chain_fraction: chain,
            max_overlap: overlap,
            wall_s: wall,
        });
        series.push((t, iof, nbl));
    }
    // ensemble-mean curves on the shared output grid, over the seeds that
    // reached each output
    let (t_grid, mean_iof, mean_nbl) = mean_curves(&series);
    let t_thresholds_s = t_grid
        .iter()
        .zip(mean_iof.iter().zip(&mean_nbl))
        .find(|(_, (i, b))| **i >= IOF_THRESHOLD && **b <= NBL_THRESHOLD)
        .map(|(t, _)| *t);
    let at_paper = |y: &[f64]| {
        (t_grid
            .last()
            .is_some_and(|&t| t >= PAPER_TIME_S * (1.0 - 1e-9)))
        .then(|| reproduce::results::interp(&t_grid, y, PAPER_TIME_S))
    };
    let completed = runs.iter().all(reached_the_end);
    let stat = |f: &dyn Fn(&SeedResult) -> Option<f64>| {
        Stat::of(
            &seeds
                .iter()
                .filter(|s| s.completed)
                .filter_map(f)
                .collect::<Vec<_>>(),
        )
    };
    let iof = stat(&|s| Some(s.iof));
    let worst = seeds
        .iter()
        .filter_map(|s| s.max_overlap)
        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
    let (peak_pos, peak_height) = match (completed, jobs.first()) {
        (true, Some(j)) => {
            let m = reproduce::rdf::metrics(&j.resolved, &finals, false)?;
            (Some(m.first.pos), Some(m.first.height))
        }
        _ => (None, None),
    };
    Ok(RuleResult {
        name: rule.name.to_string(),
        label: rule.label.to_string(),
        sets: rule.sets.iter().map(|s| s.to_string()).collect(),
        words_rank: rule.words_rank,
        completed,
        not_run: runs.iter().all(|r| matches!(r, Err(e) if e == NOT_RUN)),
        iof_se: iof.sd / (iof.n.max(1) as f64).sqrt(),
        iof,
        nbl: stat(&|s| Some(s.nbl)),
        clusters: stat(&|s| Some(s.clusters)),
        largest_cluster: stat(&|s| Some(s.largest_cluster)),
        psi6_local: stat(&|s| s.psi6_local),
        chain_fraction: stat(&|s| s.chain_fraction),
        max_overlap: worst,
        collapsed: worst.is_some_and(|w| w > COLLAPSE_OVERLAP),
        rdf_peak_pos: peak_pos,
        rdf_peak_height: peak_height,
        within_paper_time: t_thresholds_s.is_some_and(|t| t <= PAPER_TIME_S * (1.0 + 1e-9)),
        t_thresholds_s: t_thresholds_s.filter(|&t| t <= t_end * (1.0 + 1e-9)),
        iof_at_paper_time: at_paper(&mean_iof),
        nbl_at_paper_time: at_paper(&mean_nbl),
        supported: false,
        wall_s: seeds
            .iter()
            .map(|s| s.wall_s)
            .filter(|w| w.is_finite())
            .fold(0.0, |a, w| a + w),
        seeds,
    })
}

/// Mean IOF and NBL at each output index over the seeds that have it (the
/// seeds share the output grid; a stopped seed has a prefix of it).
fn mean_curves(series: &[(Vec<f64>, Vec<f64>, Vec<f64>)]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let len = series.iter().map(|s| s.0.len()).max().unwrap_or(0);
    let mut t = Vec::with_capacity(len);
    let (mut mi, mut mn) = (Vec::with_capacity(len), Vec::with_capacity(len));
    for k in 0..len {
        let have: Vec<&(Vec<f64>, Vec<f64>, Vec<f64>)> =
            series.iter().filter(|s| s.0.len() > k).collect();
        let c = have.len() as f64;
        t.push(have[0].0[k]);
        mi.push(have.iter().map(|s| s.1[k]).sum::<f64>() / c);
        mn.push(have.iter().map(|s| s.2[k]).sum::<f64>() / c);
    }
    (t, mi, mn)
}

/// Criterion 1 of the default (docs/DESIGN.md §15): completed and not
/// collapsed ([`COLLAPSE_OVERLAP`]), and meets
/// the thresholds by the end time — or, when no completed rule does, mean
/// final IOF within [`SUPPORT_SE`] standard errors of the best.
fn decide(rules: &mut [RuleResult]) {
    let ok = |r: &RuleResult| r.completed && !r.collapsed;
    let any_meets = rules.iter().any(|r| ok(r) && r.t_thresholds_s.is_some());
    let best = rules
        .iter()
        .filter(|r| ok(r))
        .max_by(|a, b| a.iof.mean.total_cmp(&b.iof.mean))
        .map(|r| (r.iof.mean, r.iof_se));
    for r in rules.iter_mut() {
        r.supported = ok(r)
            && if any_meets {
                r.t_thresholds_s.is_some()
            } else {
                best.is_some_and(|(m, se)| {
                    m - r.iof.mean <= SUPPORT_SE * (se * se + r.iof_se * r.iof_se).sqrt()
                })
            };
    }
}

fn write(out: &Path, r: &ScreeningResult) -> Result<()> {
    std::fs::create_dir_all(out).map_err(|e| Error::io("create the output directory", out, e))?;
    let json = serde_json::to_string_pretty(r).map_err(|e| Error::Input(e.to_string()))?;
    capfilm::output::atomic::write_atomic(&out.join("screening.json"), json.as_bytes())?;
    let header = [
        "rule",
        "completed",
        "iof_mean",
        "iof_sd",
        "nbl_mean",
        "nbl_sd",
        "clusters_mean",
        "largest_cluster_mean",
        "psi6_local_mean",
        "chain_fraction_mean",
        "t_thresholds_s",
        "iof_at_paper_time",
        "nbl_at_paper_time",
        "supported",
        "wall_s",
    ];
    let rows: Vec<Vec<f64>> = r
        .rules
        .iter()
        .enumerate()
        .map(|(k, x)| {
            vec![
                k as f64,
                f64::from(u8::from(x.completed)),
                x.iof.mean,
                x.iof.sd,
                x.nbl.mean,
                x.nbl.sd,
                x.clusters.mean,
                x.largest_cluster.mean,
                x.psi6_local.mean,
                x.chain_fraction.mean,
                x.t_thresholds_s.unwrap_or(f64::NAN),
                x.iof_at_paper_time.unwrap_or(f64::NAN),
                x.nbl_at_paper_time.unwrap_or(f64::NAN),
                f64::from(u8::from(x.supported)),
                x.wall_s,
            ]
        })
        .collect();
    capfilm::output::csv_out::write_table(&out.join("summary.csv"), &header, &rows)?;
    curves(out, r)?;
    let text = crate::template::render("screening", include_str!("REPORT.md.j2"), r)?;
    capfilm::output::atomic::write_atomic(&out.join("REPORT.md"), text.as_bytes())
}

/// `curves.csv` (t, then mean IOF and NBL of each rule over the seeds that
/// reached t) and `iof_nbl.svg`.
fn curves(out: &Path, r: &ScreeningResult) -> Result<()> {
    let mut all = Vec::new();
    for rule in &r.rules {
        let series: Vec<(Vec<f64>, Vec<f64>, Vec<f64>)> = (1..=r.seeds as u64)
            .map(|k| {
                let (h, rows) =
                    read_timeseries(&job_dir(&out.join(&rule.name).join("runs"), SYSTEM, k));
                (
                    column(&h, &rows, "t_s"),
                    column(&h, &rows, "iof"),
                    column(&h, &rows, "nbl"),
                )
            })
            .filter(|s| !s.0.is_empty())
            .collect();
        all.push(mean_curves(&series));
    }
    let len = all.iter().map(|c| c.0.len()).max().unwrap_or(0);
    let Some(grid) = all.iter().find(|c| c.0.len() == len).map(|c| c.0.clone()) else {
        return Ok(());
    };
    let mut header = vec!["t_s".to_string()];
    for rule in &r.rules {
        header.push(format!("{}_iof", rule.name));
        header.push(format!("{}_nbl", rule.name));
    }
    let rows: Vec<Vec<f64>> = (0..len)
        .map(|k| {
            let mut row = vec![grid[k]];
            for c in &all {
                row.push(c.1.get(k).copied().unwrap_or(f64::NAN));
                row.push(c.2.get(k).copied().unwrap_or(f64::NAN));
            }
            row
        })
        .collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    capfilm::output::csv_out::write_table(&out.join("curves.csv"), &h, &rows)?;
    let line = |c: &(Vec<f64>, Vec<f64>, Vec<f64>), iof: bool, name: &str| {
        let y = if iof { &c.1 } else { &c.2 };
        Series::new(
            name.to_string(),
            c.0.iter()
                .zip(y)
                .filter(|(t, _)| **t > 0.0)
                .map(|(t, v)| (t * 1e6, *v))
                .collect(),
        )
    };
    let names: Vec<&str> = r.rules.iter().map(|x| x.name.as_str()).collect();
    let p: Vec<Panel> = vec![
        (
            "IOF (ensemble mean)".to_string(),
            Axis::log("t (µs)"),
            Axis::linear("IOF").with_range(0.0, 1.0),
            all.iter()
                .zip(&names)
                .map(|(c, n)| line(c, true, n))
                .collect(),
        ),
        (
            "NBL (ensemble mean)".to_string(),
            Axis::log("t (µs)"),
            Axis::linear("NBL").with_range(0.0, 1.0),
            all.iter()
                .zip(&names)
                .map(|(c, n)| line(c, false, n))
                .collect(),
        ),
    ];
    panels(
        &out.join("iof_nbl.svg"),
        &format!("Screening rules, mono 100 nm, {} seeds", r.seeds),
        &p,
        2,
    )
}
