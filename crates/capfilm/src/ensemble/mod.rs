//! Ensembles of independent seeds run in parallel (rayon), and the
//! statistics over them (mean and sample standard deviation per output
//! time, seed-averaged g(r)).
//!
//! Each job is one complete, deterministic `capfilm run` of a resolved scene
//! into its own directory ([`crate::run::run`]); jobs share nothing, so the
//! results do not depend on the number of threads or on the order in which
//! the jobs finish (results are returned in job order). With `reuse`, a job
//! whose directory already holds a finished run (`summary.json`) of exactly
//! the same resolved scene (`scene.resolved.toml` byte-identical) is read
//! back instead of run again.

pub mod job;

pub use job::Job;

use crate::analysis::{self, Structure};
use crate::error::{Error, Result};
use crate::neighbors::delaunay;
use crate::output::csv_out::{read_positions, read_table};
use crate::scene::Resolved;
use crate::system::SimBox;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// What a finished job left behind.
#[derive(Clone, Debug)]
pub struct SeedRun {
    pub group: String,
    pub seed: u64,
    /// Columns of `timeseries.csv`.
    pub header: Vec<String>,
    /// Rows of `timeseries.csv`.
    pub rows: Vec<Vec<f64>>,
    /// Final positions (wrapped into the box), in particle order.
    pub positions: Vec<[f64; 2]>,
    /// `summary.json` of the run.
    pub summary: serde_json::Value,
    /// Whether the run was read back instead of run (`reuse`).
    pub reused: bool,
}

impl SeedRun {
    /// Column `name` of the time series.
    pub fn column(&self, name: &str) -> Result<Vec<f64>> {
        let k = self.header.iter().position(|h| h == name).ok_or_else(|| {
            Error::Input(format!(
                "timeseries of {} seed {} has no column '{name}'",
                self.group, self.seed
            ))
        })?;
        Ok(self.rows.iter().map(|r| r[k]).collect())
    }

    /// Wall time of the run in seconds (from `summary.json`).
    pub fn wall_s(&self) -> f64 {
        self.summary["wall_time_s"].as_f64().unwrap_or(0.0)
    }
}

/// Overall progress of an ensemble.
#[derive(Clone, Copy, Debug)]
pub struct EnsembleProgress {
    /// Work done, 0..=1 (simulated time weighted by particles × t_end).
    pub fraction: f64,
    pub jobs_done: usize,
    pub jobs: usize,
    pub wall_s: f64,
}

/// A finished run of the job's scene read back, if there is one (`None`:
/// not run, or run with another scene).
pub fn read_back(job: &Job) -> Option<Result<SeedRun>> {
    reusable(job).then(|| load(job, true))
}

fn reusable(job: &Job) -> bool {
    let Ok(toml) = std::fs::read_to_string(job.dir.join("scene.resolved.toml")) else {
        return false;
    };
    job.dir.join("summary.json").exists()
        && crate::scene::same_scene(&toml, &job.resolved.scene.to_toml())
}

/// Whether the job's folder holds a scheduled checkpoint of its scene (a
/// run stopped or killed after it): the job then resumes from it, which
/// gives the same outputs as running it from the start (`run --resume` is
/// bit-identical), so an interrupted ensemble continues where it stopped.
pub fn resumable(job: &Job) -> bool {
    let p = job.dir.join(crate::run::CHECKPOINT);
    p.exists()
        && crate::output::checkpoint::read(&p).is_ok_and(|(meta, _)| {
            crate::scene::same_scene(&meta.scene_toml, &job.resolved.scene.to_toml())
        })
}

fn load(job: &Job, reused: bool) -> Result<SeedRun> {
    let (header, rows) = read_table(&job.dir.join("timeseries.csv"))?;
    let (positions, _) = read_positions(&job.dir.join("final.csv"))?;
    let p = job.dir.join("summary.json");
    let text = std::fs::read_to_string(&p).map_err(|e| Error::io("read", &p, e))?;
    let summary: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::Input(format!("'{}' is not valid JSON: {e}", p.display())))?;
    if positions.len() != job.resolved.n {
        return Err(Error::Input(format!(
            "'{}' has {} particles but the scene has {}",
            job.dir.join("final.csv").display(),
            positions.len(),
            job.resolved.n
        )));
    }
    Ok(SeedRun {
        group: job.group.clone(),
        seed: job.resolved.scene.seed,
        header,
        rows,
        positions,
        summary,
        reused,
    })
}

/// Run every job (in parallel on the global rayon pool) and return the
/// results in job order. `progress` is called from the worker threads.
pub fn run_jobs(
    jobs: &[Job],
    reuse: bool,
    progress: &(dyn Fn(EnsembleProgress) + Sync),
) -> Result<Vec<SeedRun>> {
    // `--engine slurm`: the jobs go to a job array instead (crate::sweep::jobs)
    let reuse = match crate::sweep::jobs::hand_off(jobs) {
        crate::sweep::jobs::Decision::Local => reuse,
        crate::sweep::jobs::Decision::AllDone => true,
        crate::sweep::jobs::Decision::Stop(e) => return Err(e),
    };
    let weights: Vec<f64> = jobs
        .iter()
        .map(|j| j.resolved.n as f64 * j.resolved.scene.output.t_end_s)
        .collect();
    let total: f64 = weights.iter().sum::<f64>().max(f64::MIN_POSITIVE);
    let state = Mutex::new((vec![0.0f64; jobs.len()], 0usize));
    let start = Instant::now();
    let report = |k: usize, frac: f64, done: bool| {
        let (f, d) = {
            let Ok(mut s) = state.lock() else { return };
            s.0[k] = frac.clamp(0.0, 1.0);
            if done {
                s.1 += 1;
            }
            let f: f64 = s.0.iter().zip(&weights).map(|(f, w)| f * w).sum();
            (f / total, s.1)
        };
        progress(EnsembleProgress {
            fraction: f,
            jobs_done: d,
            jobs: jobs.len(),
            wall_s: start.elapsed().as_secs_f64(),
        });
    };
    jobs.par_iter()
        .enumerate()
        .map(|(k, job)| {
            let res = if reuse && reusable(job) {
                load(job, true)
            } else {
                let mut cb = |p: crate::run::Progress| report(k, p.t / p.t_end, false);
                // the runs go on in parallel, a core each: no helper thread
                let done = crate::helper::without(|| {
                    if resumable(job) {
                        crate::run::resume(&job.dir, &mut cb)
                    } else {
                        crate::run::run(&job.resolved, &job.dir, &mut cb)
                    }
                });
                done.and_then(|_| load(job, false))
            };
            report(k, 1.0, true);
            res.map_err(|e| {
                Error::Solver(format!(
                    "{} seed {} (in '{}'): {e}",
                    job.group,
                    job.resolved.scene.seed,
                    job.dir.display()
                ))
            })
        })
        .collect()
}

/// Mean, sample standard deviation and count of a set of values (one per
/// seed).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stat {
    pub mean: f64,
    pub sd: f64,
    pub n: usize,
}

impl Stat {
    /// Statistics of `x` (non-finite values are left out).
    pub fn of(x: &[f64]) -> Stat {
        let v: Vec<f64> = x.iter().copied().filter(|v| v.is_finite()).collect();
        let (mean, sd) = mean_sd(&v);
        Stat {
            mean,
            sd,
            n: v.len(),
        }
    }

    /// Standard error of the mean, sd/√n.
    pub fn sem(&self) -> f64 {
        if self.n == 0 {
            f64::NAN
        } else {
            self.sd / (self.n as f64).sqrt()
        }
    }

    /// "m ± s" with `digits` decimals.
    pub fn pm(&self, digits: usize) -> String {
        format!("{:.*} ± {:.*}", digits, self.mean, digits, self.sd)
    }
}

/// Difference of two ensemble means in units of its standard error,
/// |m_a − m_b| / sqrt(s_a²/n_a + s_b²/n_b) (Welch's t); infinite when the
/// means differ and both spreads are zero, 0 when they are equal.
pub fn z_score(a: &Stat, b: &Stat) -> f64 {
    let d = (a.mean - b.mean).abs();
    let se = (a.sem().powi(2) + b.sem().powi(2)).sqrt();
    if d == 0.0 {
        0.0
    } else if se > 0.0 {
        d / se
    } else {
        f64::INFINITY
    }
}

/// Two-sided tail probability P(|T| > t) of Student's t with `df` degrees
/// of freedom, I_{df/(df+t²)}(df/2, 1/2) with the regularized incomplete
/// beta function of `puruspe`. Used to say how many of a study's
/// comparisons exceed a z threshold by chance alone.
pub fn student_t_two_sided_p(t: f64, df: f64) -> f64 {
    if t.is_infinite() {
        return 0.0;
    }
    if !(t.is_finite() && df > 0.0) {
        return f64::NAN;
    }
    puruspe::betai(0.5 * df, 0.5, df / (df + t * t))
}

/// Median (the mean of the two middle values for an even count; NaN when
/// empty). Sorts `v`.
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let k = v.len();
    match k {
        0 => f64::NAN,
        _ if k % 2 == 1 => v[k / 2],
        _ => 0.5 * (v[k / 2 - 1] + v[k / 2]),
    }
}

/// Mean and sample standard deviation (0 for fewer than two values).
pub fn mean_sd(x: &[f64]) -> (f64, f64) {
    let n = x.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let m = x.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (m, 0.0);
    }
    let v = x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (n - 1) as f64;
    (m, v.sqrt())
}

/// Mean ± s.d. over seeds of one time-series column, per output time:
/// rows (t, mean, sd). All runs must share the output times.
pub fn band(runs: &[&SeedRun], col: &str) -> Result<Vec<(f64, f64, f64)>> {
    let Some(first) = runs.first() else {
        return Ok(Vec::new());
    };
    let t = first.column("t_s")?;
    let cols: Vec<Vec<f64>> = runs.iter().map(|r| r.column(col)).collect::<Result<_>>()?;
    for (r, c) in runs.iter().zip(&cols) {
        if c.len() != t.len() {
            return Err(Error::Input(format!(
                "{} seed {} has {} output times but seed {} has {}",
                r.group,
                r.seed,
                c.len(),
                first.seed,
                t.len()
            )));
        }
    }
    Ok((0..t.len())
        .map(|i| {
            let v: Vec<f64> = cols.iter().map(|c| c[i]).collect();
            let (m, s) = mean_sd(&v);
            (t[i], m, s)
        })
        .collect())
}

/// Structure measures of a final configuration with bond tolerance `eps`.
pub fn structure_of(r: &Resolved, x: &[[f64; 2]], eps: f64) -> Result<Structure> {
    let bbox = SimBox::new(r.side, r.scene.bbox.boundary);
    let tri = delaunay(x, &bbox)?;
    analysis::measure(x, &r.radii, &r.species, &bbox, &tri, eps)
}

/// Seed-averaged g(r) and partials of final configurations.
#[derive(Clone, Debug)]
pub struct RdfEnsemble {
    pub r_over_d: Vec<f64>,
    /// Mean and s.d. over seeds of g, per bin.
    pub g: Vec<(f64, f64)>,
    /// Names ("g_AA", ...) and mean/s.d. per bin of each partial.
    pub partial: Vec<(String, Vec<(f64, f64)>)>,
    /// Per-seed g (for per-seed peak statistics).
    pub per_seed: Vec<Vec<f64>>,
    /// Per-seed partials, in the order of `partial`.
    pub per_seed_partial: Vec<Vec<Vec<f64>>>,
    pub mean_diameter_m: f64,
}

/// g(r) of each seed's final configuration up to `max_over_d` mean
/// diameters (capped at half the box) on `bins` bins, averaged over seeds.
pub fn rdf_ensemble(
    r: &Resolved,
    finals: &[&[[f64; 2]]],
    max_over_d: f64,
    bins: usize,
) -> Result<RdfEnsemble> {
    let bbox = SimBox::new(r.side, r.scene.bbox.boundary);
    let d_mean = 2.0 * r.radii.iter().sum::<f64>() / r.radii.len().max(1) as f64;
    let mut r_max = max_over_d * d_mean;
    if bbox.is_periodic() {
        r_max = r_max.min(0.5 * bbox.side * (1.0 - 1e-12));
    }
    let all: Vec<analysis::Rdf> = finals
        .iter()
        .map(|x| analysis::rdf(x, &r.radii, &r.species, &bbox, r_max, bins))
        .collect::<Result<_>>()?;
    let Some(first) = all.first() else {
        return Err(Error::Input("g(r) of an empty ensemble".into()));
    };
    let stat = |get: &dyn Fn(&analysis::Rdf) -> &[f64]| -> Vec<(f64, f64)> {
        (0..bins)
            .map(|k| mean_sd(&all.iter().map(|a| get(a)[k]).collect::<Vec<_>>()))
            .collect()
    };
    let partial = first
        .partial
        .iter()
        .enumerate()
        .map(|(p, ((a, b), _))| {
            let name = format!(
                "g_{}{}",
                crate::output::xyz::species_symbol(*a),
                crate::output::xyz::species_symbol(*b)
            );
            (name, stat(&|x: &analysis::Rdf| x.partial[p].1.as_slice()))
        })
        .collect();
    Ok(RdfEnsemble {
        r_over_d: first.r_over_d.clone(),
        g: stat(&|x: &analysis::Rdf| x.g.as_slice()),
        partial,
        per_seed: all.iter().map(|a| a.g.clone()).collect(),
        per_seed_partial: all
            .iter()
            .map(|a| a.partial.iter().map(|p| p.1.clone()).collect())
            .collect(),
        mean_diameter_m: first.mean_diameter,
    })
}

/// The job directory `root/group/seed-K`.
pub fn job_dir(root: &Path, group: &str, seed: u64) -> PathBuf {
    root.join(group).join(format!("seed-{seed}"))
}

#[cfg(test)]
mod tests {
    #[test]
    fn median_of_odd_even_and_empty() {
        assert_eq!(super::median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(super::median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(super::median(&mut []).is_nan());
    }

    #[test]
    fn student_t_tails_match_tables() {
        // two-sided critical values of Student's t (standard tables)
        for (t, df, p) in [
            (2.776_445, 4.0, 0.05),
            (4.604_095, 4.0, 0.01),
            (3.169_273, 10.0, 0.01),
            (1.959_964, 1e6, 0.05),
        ] {
            let got = super::student_t_two_sided_p(t, df);
            assert!((got - p).abs() < 1e-5 * p.max(1e-3), "t={t} df={df}: {got}");
        }
    }

    use super::*;

    #[test]
    fn mean_and_sample_sd() {
        let (m, s) = mean_sd(&[1.0, 2.0, 3.0, 4.0]);
        assert!((m - 2.5).abs() < 1e-15);
        assert!((s - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(mean_sd(&[7.0]), (7.0, 0.0));
        assert!(mean_sd(&[]).0.is_nan());
    }
}
