//! Running a work–precision problem and reading its result: L on the
//! reference grid (as stops and from the dense output), final positions,
//! and the distances between solutions.

use crate::work_precision::limits::MANY_THRESHOLD;
use capfilm::error::Result;
use capfilm::scene::Resolved;
use capfilm::simulation::Simulation;

/// L on the grid from one run of `r` to `t_end`, two ways:
///
/// - `tstop`: the method's own solution at t_k, as if t_k had been a stop:
///   a fresh solver of the same method takes the partial step from the start
///   of the accepted step that contains t_k to t_k (adaptive: first trial
///   step t_k − t_n; fixed-step: Δt = t_k − t_n), without changing the run's
///   step sequence. This is what a run that stops at output times reports
///   (`capfilm run` does), with no interpolation error.
/// - `dense`: the solver's dense output at t_k (its continuous extension:
///   DOPRI5's native 4th-order one, cubic Hermite for the others).
#[derive(Clone, Debug, Default)]
pub struct Sampled {
    pub tstop: Vec<f64>,
    pub dense: Vec<f64>,
}

pub fn sample_separation(
    r: &Resolved,
    y0: &[f64],
    threshold: f64,
    t_end: f64,
    grid: &[f64],
) -> Result<Sampled> {
    let mut sim = Simulation::with_state(r, 0.0, y0.to_vec())?;
    sim.disable_noise();
    sim.rebuilder_mut().threshold = threshold;
    sim.rebuilder_mut().skin = 2.0 * threshold;
    sim.rebuild()?;
    let mut out = Sampled {
        tstop: Vec::with_capacity(grid.len()),
        dense: Vec::with_capacity(grid.len()),
    };
    let mut buf = vec![0.0; sim.y().len()];
    let mut k = 0;
    while k < grid.len() && grid[k] <= sim.t() {
        out.tstop.push(distance(sim.y()));
        out.dense.push(distance(sim.y()));
        k += 1;
    }
    let adaptive = r.scene.solver.method.is_adaptive();
    while sim.t() < t_end {
        let (t_start, y_start) = (sim.t(), sim.y().to_vec());
        sim.step(t_end)?;
        let (t0, h) = sim.solver().last_step();
        while k < grid.len() && grid[k] <= sim.t() {
            let tk = grid[k];
            let theta = if h > 0.0 {
                ((tk - t0) / h).clamp(0.0, 1.0)
            } else {
                1.0
            };
            let (solver, sys) = sim.solver_and_system_mut();
            solver.dense(sys, theta, &mut buf);
            out.dense.push(distance(&buf));
            if tk >= sim.t() {
                out.tstop.push(distance(sim.y()));
            } else {
                let mut rk = r.clone();
                if adaptive {
                    rk.scene.solver.h_init_s = Some(tk - t_start);
                } else {
                    rk.scene.solver.dt_s = tk - t_start;
                }
                let mut solver = capfilm::setup::build_solver(&rk)?;
                let (mut t, mut y) = (t_start, y_start.clone());
                while t < tk {
                    solver.step(sim.system_mut(), &mut t, &mut y, tk)?;
                }
                out.tstop.push(distance(&y));
            }
            k += 1;
        }
    }
    Ok(out)
}

/// Centre distance of the two particles of a state.
pub fn distance(y: &[f64]) -> f64 {
    let dx = y[2] - y[0];
    let dy = y[3] - y[1];
    (dx * dx + dy * dy).sqrt()
}

/// Final positions of a many-particle run.
pub fn final_positions(r: &Resolved, y0: &[f64], t_end: f64) -> Result<(Vec<[f64; 2]>, u64)> {
    let mut sim = Simulation::with_state(r, 0.0, y0.to_vec())?;
    sim.disable_noise();
    sim.rebuilder_mut().threshold = MANY_THRESHOLD;
    sim.rebuild()?;
    sim.advance_to(t_end)?;
    Ok((sim.positions().to_vec(), sim.rebuilder().builds))
}

/// Number of overlapping pairs (minimum image).
pub fn contacts(x: &[[f64; 2]], radii: &[f64], bbox: &capfilm::system::SimBox) -> usize {
    let mut c = 0;
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            let d = bbox.delta(x[i], x[j]);
            if d[0] * d[0] + d[1] * d[1] < (radii[i] + radii[j]).powi(2) {
                c += 1;
            }
        }
    }
    c
}

/// RMS over particles of the minimum-image distance between two position sets.
pub fn rms_diff(a: &[[f64; 2]], b: &[[f64; 2]], bbox: &capfilm::system::SimBox) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| {
            let d = bbox.delta(*p, *q);
            d[0] * d[0] + d[1] * d[1]
        })
        .sum();
    (s / a.len().max(1) as f64).sqrt()
}
