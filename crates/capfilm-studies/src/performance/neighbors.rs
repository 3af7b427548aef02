//! Part of the performance study: is the neighbour set the rebuild policy
//! uses the one a full rebuild would give?
//!
//! - Short-range pairs (contact, vdW, lubrication): exact by the skin
//!   argument (`neighbors::rebuild`). [`short_list_exactness`] checks it at
//!   every step of a run: every pair that a fresh `pairs_within` (no skin)
//!   finds within range must be in the frozen list with the short-range
//!   flag. Missing pairs must be zero.
//! - Capillary pairs (screened Delaunay edges): rebuilt only after a move of
//!   `neighbors.displacement_fraction` × R_min, so they may be stale between
//!   rebuilds. [`delaunay_staleness`] measures, at sampled steps, the
//!   fraction of the fresh screened Delaunay edges that the frozen list does
//!   not have (plus the frozen edges a fresh triangulation no longer has),
//!   and the relative size of the capillary force error this causes.

use capfilm::error::Result;
use capfilm::neighbors::pairlist::{CAPILLARY, SHORT};
use capfilm::neighbors::{capillary_edges, delaunay, pairs_within};
use capfilm::scene::Resolved;
use capfilm::setup::screening;
use capfilm::simulation::Simulation;
use capfilm::system::as_points;
use std::collections::HashSet;

/// Result of the short-range exactness check.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct ShortExactness {
    pub n: usize,
    pub steps: u64,
    /// Pair-list rebuilds of the short-range list during the run.
    pub short_builds: u64,
    /// In-range pairs (fresh, no skin) summed over steps.
    pub in_range_pairs: u64,
    /// Of those, missing from the frozen list (must be 0).
    pub missing: u64,
    /// Mean frozen short-range list size over the fresh in-range count.
    pub list_over_exact: f64,
}

/// The pairs of the simulation's list that carry the short-range flag.
fn short_pairs(sim: &Simulation) -> HashSet<[u32; 2]> {
    let pl = &sim.system().pairs;
    (pl.pairs.iter().zip(&pl.flags))
        .filter(|(_, f)| *f & SHORT != 0)
        .map(|(p, _)| *p)
        .collect()
}

/// Run `steps` steps of `r` and compare the short-range list with a fresh
/// `pairs_within` at every step (before the step, as the step sees it).
pub fn short_list_exactness(r: &Resolved, steps: u64) -> Result<ShortExactness> {
    let mut sim = Simulation::new(r)?;
    sim.rebuild()?;
    let n = r.n;
    let mut out = ShortExactness {
        n,
        ..Default::default()
    };
    let (mut list_total, mut exact_total) = (0u64, 0u64);
    let builds0 = sim.rebuilder().short_builds;
    let t_end = r.scene.output.t_end_s;
    for _ in 0..steps {
        if sim.t() >= t_end {
            break;
        }
        // the step rebuilds first when the policy asks: check what it uses
        let x = as_points(&sim.y()[..2 * n]).to_vec();
        if sim.rebuilder().needs_rebuild(&x) {
            sim.rebuild_if_stale()?;
        }
        let p = &sim.system().particles;
        let gap = sim.system().forces.short_range_gap(0.5 * p.max_radius());
        let fresh = pairs_within(&x, &p.radius, &sim.system().bbox, gap);
        let have = short_pairs(&sim);
        out.missing += fresh.iter().filter(|q| !have.contains(*q)).count() as u64;
        out.in_range_pairs += fresh.len() as u64;
        list_total += have.len() as u64;
        exact_total += fresh.len() as u64;
        sim.step(t_end)?;
        out.steps += 1;
    }
    out.short_builds = sim.rebuilder().short_builds - builds0;
    out.list_over_exact = if exact_total > 0 {
        list_total as f64 / exact_total as f64
    } else {
        f64::NAN
    };
    Ok(out)
}

/// The short-range list at the end of each accepted step, before the next
/// step's rebuild: the list the step was taken with against a fresh
/// `pairs_within` (no skin) at the step's end state. The skin argument
/// holds only while the two largest displacements since the build sum to
/// at most the skin, and the rebuilder checks that between steps; a step
/// that moves particles far (a multirate macro step: up to half the skin
/// per unknown) can end past it (docs/DESIGN.md §17, "Stop 27").
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct StepEndExactness {
    pub steps: u64,
    /// Steps that ended with an in-range pair missing from their list.
    pub steps_with_missing: u64,
    /// Missing in-range pairs summed over step ends.
    pub missing: u64,
    /// The smallest surface gap of a missing pair (m; ∞ when none).
    pub smallest_missing_gap_m: f64,
}

/// Run `r` from its start to its end time and check the short-range list at
/// every accepted step's end ([`StepEndExactness`]).
pub fn short_list_at_step_ends(r: &Resolved) -> Result<StepEndExactness> {
    let mut sim = Simulation::new(r)?;
    sim.rebuild()?;
    let n = r.n;
    let t_end = r.scene.output.t_end_s;
    let mut out = StepEndExactness {
        smallest_missing_gap_m: f64::INFINITY,
        ..Default::default()
    };
    while sim.t() < t_end {
        sim.step(t_end)?;
        out.steps += 1;
        let x = as_points(&sim.y()[..2 * n]).to_vec();
        let p = &sim.system().particles;
        let bbox = &sim.system().bbox;
        let gap = sim.system().forces.short_range_gap(0.5 * p.max_radius());
        let have = short_pairs(&sim);
        let mut any = false;
        for q in pairs_within(&x, &p.radius, bbox, gap) {
            if have.contains(&q) {
                continue;
            }
            any = true;
            out.missing += 1;
            let (i, j) = (q[0] as usize, q[1] as usize);
            let d = bbox.delta(x[i], x[j]);
            let g = (d[0] * d[0] + d[1] * d[1]).sqrt() - p.radius[i] - p.radius[j];
            out.smallest_missing_gap_m = out.smallest_missing_gap_m.min(g);
        }
        out.steps_with_missing += u64::from(any);
    }
    Ok(out)
}

/// Staleness of the capillary pairs for one displacement fraction.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct DelaunayStaleness {
    pub displacement_fraction: f64,
    pub steps: u64,
    pub samples: u64,
    /// Triangulations during the run, and how many were flip repairs.
    pub triangulations: u64,
    pub flip_repairs: u64,
    /// (missing + extra) / fresh capillary edges: mean and max over samples.
    pub mean_differing_fraction: f64,
    pub max_differing_fraction: f64,
    /// RMS over particles of |F_cap(frozen) − F_cap(fresh)| over the RMS of
    /// |F_cap(fresh)|: mean and max over samples.
    pub mean_force_rel_error: f64,
    pub max_force_rel_error: f64,
}

/// Run `steps` steps of `r` with `neighbors.displacement_fraction = f` and
/// compare the frozen capillary pairs with a fresh screened triangulation
/// every `every` steps.
pub fn delaunay_staleness(
    r: &Resolved,
    f: f64,
    steps: u64,
    every: u64,
) -> Result<DelaunayStaleness> {
    let mut r = r.clone();
    r.scene.neighbors.displacement_fraction = f;
    let mut sim = Simulation::new(&r)?;
    sim.rebuild()?;
    let n = r.n;
    let t_end = r.scene.output.t_end_s;
    let scr = screening(&r);
    let mut out = DelaunayStaleness {
        displacement_fraction: f,
        ..Default::default()
    };
    let (b0, f0) = (sim.rebuilder().builds, sim.rebuilder().flip_builds);
    let (mut sum_frac, mut sum_err) = (0.0, 0.0);
    let cap = sim.system().forces.capillary.clone();
    for k in 0..steps {
        if sim.t() >= t_end {
            break;
        }
        let x = as_points(&sim.y()[..2 * n]).to_vec();
        if sim.rebuilder().needs_rebuild(&x) {
            sim.rebuild_if_stale()?;
        }
        if k % every == 0 {
            let bbox = sim.system().bbox;
            let tri = delaunay(&x, &bbox)?;
            let fresh = capillary_edges(&tri, &x, &bbox, scr);
            let pl = &sim.system().pairs;
            let frozen: Vec<[u32; 2]> = pl
                .pairs
                .iter()
                .zip(&pl.flags)
                .filter(|(_, fl)| *fl & CAPILLARY != 0)
                .map(|(p, _)| *p)
                .collect();
            let fs: HashSet<[u32; 2]> = fresh.iter().copied().collect();
            let zs: HashSet<[u32; 2]> = frozen.iter().copied().collect();
            let differing = fs.symmetric_difference(&zs).count();
            let frac = differing as f64 / fresh.len().max(1) as f64;
            sum_frac += frac;
            out.max_differing_fraction = out.max_differing_fraction.max(frac);
            if let Some(c) = &cap {
                let force = |edges: &[[u32; 2]]| {
                    let mut fo = vec![[0.0f64; 2]; n];
                    for &[i, j] in edges {
                        let (i, j) = (i as usize, j as usize);
                        let d = bbox.delta(x[i], x[j]);
                        let l = d[0].hypot(d[1]);
                        let s = c.term(i, j, l).s;
                        fo[i][0] += s * d[0] / l;
                        fo[i][1] += s * d[1] / l;
                        fo[j][0] -= s * d[0] / l;
                        fo[j][1] -= s * d[1] / l;
                    }
                    fo
                };
                let (a, b) = (force(&frozen), force(&fresh));
                let num: f64 = a
                    .iter()
                    .zip(&b)
                    .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
                    .sum();
                let den: f64 = b.iter().map(|q| q[0] * q[0] + q[1] * q[1]).sum();
                let e = if den > 0.0 { (num / den).sqrt() } else { 0.0 };
                sum_err += e;
                out.max_force_rel_error = out.max_force_rel_error.max(e);
            }
            out.samples += 1;
        }
        sim.step(t_end)?;
        out.steps += 1;
    }
    out.triangulations = sim.rebuilder().builds - b0;
    out.flip_repairs = sim.rebuilder().flip_builds - f0;
    let s = out.samples.max(1) as f64;
    out.mean_differing_fraction = sum_frac / s;
    out.mean_force_rel_error = sum_err / s;
    Ok(out)
}
