//! `capfilm sweep collect DIR`: the aggregate tables of a sweep, from the
//! run folders alone, so they are byte-identical whatever engine ran the
//! runs (no wall times in them):
//!
//! - `final_structure.csv`: every run's final structure (the last row of its
//!   `timeseries.csv`) by id, seed and grid values, in manifest order;
//! - `ensemble_means.csv`: mean and sample s.d. over the seeds of each grid
//!   point.

use super::manifest::Manifest;
use super::state::{stderr_tail, RunState};
use crate::ensemble::Stat;
use crate::error::{Error, Result};
use crate::output::atomic::write_atomic;
use crate::output::csv_out::read_table;
use crate::output::format::{push_csv_field, push_f64};
use std::path::Path;

/// Final-structure columns taken from the last row of `timeseries.csv`.
pub const MEASURES: [&str; 8] = [
    "t_s",
    "iof",
    "nbl",
    "mean_coordination",
    "clusters",
    "largest_cluster",
    "psi6",
    "potential_J",
];

/// Aggregate files written by [`write_tables`].
pub const FINAL_TABLE: &str = "final_structure.csv";
pub const MEANS_TABLE: &str = "ensemble_means.csv";

/// A run that is not done, for the report.
#[derive(Clone, Debug, serde::Serialize)]
pub struct NotDone {
    pub id: String,
    pub state: &'static str,
    pub stderr_tail: String,
}

/// The runs of `m` that are not done (with the tail of their stderr).
pub fn not_done(dir: &Path, m: &Manifest, states: &[RunState]) -> Vec<NotDone> {
    m.rows
        .iter()
        .zip(states)
        .filter(|(_, s)| **s != RunState::Done)
        .map(|(r, s)| NotDone {
            id: r.id.clone(),
            state: s.name(),
            stderr_tail: stderr_tail(&dir.join("runs").join(&r.id), 5),
        })
        .collect()
}

fn final_row(run_dir: &Path) -> Result<Vec<f64>> {
    let p = run_dir.join("timeseries.csv");
    let (header, rows) = read_table(&p)?;
    let last = rows
        .last()
        .ok_or_else(|| Error::Input(format!("'{}' has no rows", p.display())))?;
    MEASURES
        .iter()
        .map(|name| {
            header
                .iter()
                .position(|h| h == name)
                .map(|k| last[k])
                .ok_or_else(|| Error::Input(format!("'{}' has no column '{name}'", p.display())))
        })
        .collect()
}

fn line(out: &mut String, text: &[String], nums: &[f64]) {
    for (k, t) in text.iter().enumerate() {
        if k > 0 {
            out.push(',');
        }
        push_csv_field(out, t);
    }
    for x in nums {
        out.push(',');
        push_f64(out, *x);
    }
    out.push('\n');
}

/// Write the aggregate tables over the done runs of `m` (in manifest
/// order). Returns the number of runs in the tables.
pub fn write_tables(dir: &Path, m: &Manifest, states: &[RunState]) -> Result<usize> {
    let mut runs = Vec::new();
    for (r, s) in m.rows.iter().zip(states) {
        if *s == RunState::Done {
            runs.push((r, final_row(&dir.join("runs").join(&r.id))?));
        }
    }
    // per run
    let mut text = String::new();
    let mut h: Vec<String> = vec!["id".into(), "seed".into()];
    h.extend(m.grid_keys.iter().cloned());
    h.extend(MEASURES.iter().map(|s| s.to_string()));
    line(&mut text, &h, &[]);
    for (r, v) in &runs {
        let mut t = vec![r.id.clone(), r.seed.to_string()];
        t.extend(r.values.iter().cloned());
        line(&mut text, &t, v);
    }
    // per grid point, in order of first appearance
    let mut points: Vec<(Vec<String>, Vec<Vec<f64>>)> = Vec::new();
    for (r, v) in &runs {
        match points.iter_mut().find(|(p, _)| *p == r.values) {
            Some((_, vs)) => vs.push(v.clone()),
            None => points.push((r.values.clone(), vec![v.clone()])),
        }
    }
    let mut means = String::new();
    let mut h: Vec<String> = m.grid_keys.clone();
    h.push("runs".into());
    for name in &MEASURES[1..] {
        h.push(format!("{name}_mean"));
        h.push(format!("{name}_sd"));
    }
    line(&mut means, &h, &[]);
    for (p, vs) in &points {
        let mut t = p.clone();
        t.push(vs.len().to_string());
        let mut nums = Vec::new();
        for k in 1..MEASURES.len() {
            let col: Vec<f64> = vs.iter().map(|v| v[k]).collect();
            let s = Stat::of(&col);
            nums.push(s.mean);
            nums.push(s.sd);
        }
        line(&mut means, &t, &nums);
    }
    write_atomic(&dir.join(FINAL_TABLE), text.as_bytes())?;
    write_atomic(&dir.join(MEANS_TABLE), means.as_bytes())?;
    Ok(runs.len())
}
