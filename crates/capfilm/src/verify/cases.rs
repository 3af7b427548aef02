//! The reference cases of `data/reference/two_particle` (mpmath; embedded
//! with `include_str!`, so that the binary and the tests need no files at run
//! time), the scenes that reproduce them, trajectories with event location,
//! and the CSV helpers of the two-particle and convergence studies.

use super::two_particle::{load_scene, pair_distance};
use crate::error::{Error, Result};
use crate::scene::Resolved;
use crate::simulation::Simulation;
use crate::solvers::events::locate;

/// The reference cases of `data/reference/two_particle` (see its README).
pub const REFERENCE_CASES: [char; 5] = ['A', 'B', 'C', 'D', 'E'];

/// The embedded parameter file (JSON) and trajectory table (CSV) of a
/// reference case, if `case` is one of [`REFERENCE_CASES`].
pub fn reference_files(case: char) -> Option<(&'static str, &'static str)> {
    Some(match case {
        'A' => (
            include_str!("../../data/reference/two_particle/caseA_params.json"),
            include_str!("../../data/reference/two_particle/caseA_ref.csv"),
        ),
        'B' => (
            include_str!("../../data/reference/two_particle/caseB_params.json"),
            include_str!("../../data/reference/two_particle/caseB_ref.csv"),
        ),
        'C' => (
            include_str!("../../data/reference/two_particle/caseC_params.json"),
            include_str!("../../data/reference/two_particle/caseC_ref.csv"),
        ),
        'D' => (
            include_str!("../../data/reference/two_particle/caseD_params.json"),
            include_str!("../../data/reference/two_particle/caseD_ref.csv"),
        ),
        'E' => (
            include_str!("../../data/reference/two_particle/caseE_params.json"),
            include_str!("../../data/reference/two_particle/caseE_ref.csv"),
        ),
        _ => return None,
    })
}

/// One reference case: its parameters (JSON) and its trajectory table.
#[derive(Clone, Debug)]
pub struct ReferenceCase {
    pub case: char,
    pub params: serde_json::Value,
    pub header: Vec<String>,
    pub rows: Vec<Vec<f64>>,
}

impl ReferenceCase {
    /// The value of `key`, parsed from its long decimal string `key_str`
    /// when the file has one (correctly rounded to f64), else the float.
    pub fn number(&self, key: &str) -> Result<f64> {
        if let Some(s) = self
            .params
            .get(format!("{key}_str"))
            .and_then(|v| v.as_str())
        {
            if let Ok(v) = s.trim().parse::<f64>() {
                return Ok(v);
            }
        }
        self.params
            .get(key)
            .and_then(|v| v.as_f64())
            .ok_or_else(|| {
                Error::Input(format!(
                    "reference case {}: parameter '{key}' is missing",
                    self.case
                ))
            })
    }

    /// Index of column `name` of the trajectory table.
    pub fn column(&self, name: &str) -> Result<usize> {
        self.header.iter().position(|h| h == name).ok_or_else(|| {
            Error::Input(format!(
                "reference case {}: the table has no column '{name}'",
                self.case
            ))
        })
    }
}

/// Load reference case `case` ('A' … 'E').
pub fn reference_case(case: char) -> Result<ReferenceCase> {
    let (json, csv) = reference_files(case).ok_or_else(|| {
        Error::Input(format!(
            "unknown two-particle reference case '{case}' (allowed: A, B, C, D, E)"
        ))
    })?;
    let params: serde_json::Value = serde_json::from_str(json)
        .map_err(|e| Error::Input(format!("reference case {case}: bad parameter file: {e}")))?;
    let mut lines = csv.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<String> = lines
        .next()
        .unwrap_or("")
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate() {
        let row = line
            .split(',')
            .map(|s| s.trim().parse::<f64>())
            .collect::<std::result::Result<Vec<f64>, _>>()
            .map_err(|_| {
                Error::Input(format!(
                    "reference case {case}: row {} of the table is not numeric",
                    k + 2
                ))
            })?;
        if row.len() != header.len() {
            return Err(Error::Input(format!(
                "reference case {case}: row {} has {} values for {} columns",
                k + 2,
                row.len(),
                header.len()
            )));
        }
        rows.push(row);
    }
    Ok(ReferenceCase {
        case,
        params,
        header,
        rows,
    })
}

/// `--set` overrides that turn the embedded two-particle scene into
/// reference case `case`, and its centre distance L0.
pub fn case_sets(case: char) -> Result<(Vec<String>, Option<f64>)> {
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    Ok(match case {
        'A' => (Vec::new(), None),
        'B' => (s(&["particles.radii_m=[8e-8, 1.2e-7]"]), None),
        'C' => (
            s(&[
                "capillary.model=\"bessel\"",
                "capillary.inverse_capillary_length_per_m=1.5e6",
                "output.t_end_s=1e-5",
            ]),
            Some(2e-6),
        ),
        'D' => (s(&["dynamics.model=\"inertial\""]), None),
        'E' => (
            s(&[
                "dynamics.model=\"inertial\"",
                "contact.enabled=true",
                "contact.spring_N_m=1.0",
                "contact.restitution=0.5",
                "contact.damping=true",
                "vdw.enabled=true",
                "vdw.hamaker_J=1e-20",
                "vdw.min_gap_m=1e-9",
                "vdw.cutoff_gap_m=1e-3",
                "lubrication.enabled=true",
                "lubrication.min_gap_m=1e-9",
                "lubrication.range_over_reduced_radius=100",
                "lubrication.through_contact=false",
                "output.t_end_s=2e-6",
            ]),
            None,
        ),
        other => {
            return Err(Error::Input(format!(
                "unknown two-particle reference case '{other}' (allowed: A, B, C, D, E)"
            )))
        }
    })
}

/// The scene of reference case `case` with extra overrides `sets` applied
/// after the case's own (so they win).
pub fn case_scene(case: char, sets: &[String]) -> Result<Resolved> {
    let (mut all, l0) = case_sets(case)?;
    all.extend(sets.iter().cloned());
    load_scene(None, &all, l0)
}

/// Result of [`trajectory`].
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// Centre distance at each requested time (NaN past a terminal event).
    pub l: Vec<f64>,
    /// First crossing time of each event function (located on the solver's
    /// own solution, relative tolerance 1e-14), if it crossed.
    pub events: Vec<Option<f64>>,
    /// Time and state where the integration ended.
    pub t_end: f64,
    pub y_end: Vec<f64>,
    pub stats: crate::solvers::StepStats,
    pub wall_s: f64,
}

/// An event function of the state: a crossing is a change of sign from
/// positive to non-positive.
pub type EventFn<'a> = &'a dyn Fn(&[f64]) -> f64;

/// Integrate a two-particle scene (Brownian motion off) to `t_end`, stopping
/// at each of `times` (ascending; the solver's steps are clipped there, so
/// the values are the method's own solution, not an interpolant), locating
/// the first crossing of each of `events`, and stopping early right after
/// event `terminal` has been located.
pub fn trajectory(
    r: &Resolved,
    times: &[f64],
    events: &[EventFn],
    terminal: Option<usize>,
    t_end: f64,
) -> Result<Trajectory> {
    let start = std::time::Instant::now();
    let mut sim = Simulation::new(r)?;
    sim.disable_noise();
    sim.rebuild()?;
    let mut found: Vec<Option<f64>> = vec![None; events.len()];
    let mut l = vec![f64::NAN; times.len()];
    let mut next = 0usize;
    while next < times.len() && times[next] <= sim.t() {
        l[next] = pair_distance(sim.y());
        next += 1;
    }
    let mut guard = 0u64;
    'outer: while sim.t() < t_end {
        let stop = if next < times.len() {
            times[next].min(t_end)
        } else {
            t_end
        };
        let (t0, y0) = (sim.t(), sim.y().to_vec());
        sim.step(stop)?;
        guard += 1;
        if guard > 50_000_000 {
            return Err(Error::Solver(
                "two-particle trajectory: more than 5e7 steps".into(),
            ));
        }
        for (k, g) in events.iter().enumerate() {
            if found[k].is_none() && g(&y0) > 0.0 && g(sim.y()) <= 0.0 {
                let (t1, y1) = (sim.t(), sim.y().to_vec());
                let (solver, sys) = sim.solver_and_system_mut();
                let (tc, _) = locate(solver, sys, *g, t0, &y0, t1, &y1, 1e-14)?;
                found[k] = Some(tc);
                if terminal == Some(k) {
                    break 'outer;
                }
            }
        }
        while next < times.len() && times[next] <= sim.t() {
            l[next] = pair_distance(sim.y());
            next += 1;
        }
    }
    Ok(Trajectory {
        l,
        events: found,
        t_end: sim.t(),
        y_end: sim.y().to_vec(),
        stats: sim.stats(),
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// Write a CSV table of preformatted text cells (quoted where needed),
/// atomically; for study tables that mix names and numbers.
pub fn write_text_table(
    path: &std::path::Path,
    header: &[&str],
    rows: &[Vec<String>],
) -> Result<()> {
    use crate::output::format::{csv_header_line, push_csv_field};
    let mut out = csv_header_line(header);
    for (k, row) in rows.iter().enumerate() {
        if row.len() != header.len() {
            return Err(Error::Input(format!(
                "cannot write '{}': row {} has {} cells but the header has {} columns",
                path.display(),
                k + 1,
                row.len(),
                header.len()
            )));
        }
        for (c, cell) in row.iter().enumerate() {
            if c > 0 {
                out.push(',');
            }
            push_csv_field(&mut out, cell);
        }
        out.push('\n');
    }
    crate::output::atomic::write_atomic(path, out.as_bytes())
}

/// A float in the round-trip CSV format (`{:e}`), or an empty cell for NaN.
pub fn cell(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        crate::output::format::fmt_f64(x)
    }
}
