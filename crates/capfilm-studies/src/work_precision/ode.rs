//! The `ode_solvers` rows of the work–precision study: its Dopri5 and Dop853
//! (an independent implementation of the same pairs) wrapped around the same
//! particle right-hand side, non-dimensionalised (lengths / L0, time / a unit
//! ≈ t_end chosen so that the grid times are exact binary fractions) as in
//! `two_particle::dop853_cross_check`. Error at the grid times as stops (a
//! restart from the enclosing step's start) and from ode_solvers' dense
//! output; time from runs that store step ends only.

use crate::work_precision::point::{max_rel, Algo, Point, Timing};
use crate::work_precision::problems::{distance, Measure, Problem};
use capfilm::error::{Error, Result};
use capfilm::solvers::OdeSystem;
use std::cell::RefCell;
use std::time::Instant;

/// The particle ODE for ode_solvers: y holds positions / len and
/// velocities · time / len; time is in units of `time`.
struct OdeWrap {
    sys: RefCell<capfilm::dynamics::ParticleSystem>,
    len: f64,
    time: f64,
    half: usize,
    second_order: bool,
    buf: RefCell<(Vec<f64>, Vec<f64>)>,
}

impl OdeWrap {
    fn to_si(&self, y: &[f64], out: &mut [f64]) {
        for q in 0..y.len() {
            out[q] = if q < self.half || !self.second_order {
                y[q] * self.len
            } else {
                y[q] * self.len / self.time
            };
        }
    }
}

impl ode_solvers::System<f64, ode_solvers::DVector<f64>> for OdeWrap {
    fn system(&self, _x: f64, y: &ode_solvers::DVector<f64>, dy: &mut ode_solvers::DVector<f64>) {
        let mut b = self.buf.borrow_mut();
        let (ys, dys) = &mut *b;
        self.to_si(y.as_slice(), ys);
        self.sys.borrow_mut().rhs(0.0, ys, dys);
        for q in 0..y.len() {
            dy[q] = if q < self.half || !self.second_order {
                dys[q] * self.time / self.len
            } else {
                dys[q] * self.time * self.time / self.len
            };
        }
    }
}

fn ode_wrap(p: &Problem, time: f64) -> Result<(OdeWrap, Vec<f64>)> {
    let r = &p.resolved;
    let (mut sys, _) = capfilm::setup::build_system(r)?;
    let n = r.n;
    let x = capfilm::system::as_points(&p.y0[..2 * n]).to_vec();
    let mut rb = capfilm::neighbors::rebuild::Rebuilder::new(
        capfilm::scene::RebuildPolicy::Displacement,
        p.rebuild_threshold,
        p.skin.unwrap_or(2.0 * p.rebuild_threshold),
        capfilm::setup::screening(r),
        sys.forces.pair_ranges(&sys.particles),
    );
    let pl = rb.build(&x, &sys.particles, &sys.bbox)?;
    sys.set_pairs(pl);
    let len = match &p.measure {
        Measure::Separation { l0, .. } => *l0,
        Measure::FinalPositions { .. } => r.side,
    };
    let second_order = sys.second_order().is_some();
    let dim = p.y0.len();
    let half = 2 * n;
    let ys =
        p.y0.iter()
            .enumerate()
            .map(|(q, v)| {
                if q < half || !second_order {
                    v / len
                } else {
                    v * time / len
                }
            })
            .collect();
    Ok((
        OdeWrap {
            sys: RefCell::new(sys),
            len,
            time,
            half,
            second_order,
            buf: RefCell::new((vec![0.0; dim], vec![0.0; dim])),
        },
        ys,
    ))
}

/// The wrapper borrowed (ode_solvers takes its system by value).
struct Borrowed<'a>(&'a OdeWrap);

impl ode_solvers::System<f64, ode_solvers::DVector<f64>> for Borrowed<'_> {
    fn system(&self, x: f64, y: &ode_solvers::DVector<f64>, dy: &mut ode_solvers::DVector<f64>) {
        self.0.system(x, y, dy)
    }
}

type Trajectory = (Vec<f64>, Vec<ode_solvers::DVector<f64>>);

/// One ode_solvers integration from (x0, y0) to x_end (first trial step `h`,
/// 0 = automatic), output at step ends or every `dx` (dense).
#[allow(clippy::too_many_arguments)]
fn integrate(
    wrap: &OdeWrap,
    algo: Algo,
    x0: f64,
    y0: ode_solvers::DVector<f64>,
    x_end: f64,
    dx: f64,
    tol: f64,
    h: f64,
    dense: bool,
) -> Result<(ode_solvers::dop_shared::Stats, Trajectory)> {
    use ode_solvers::dop_shared::OutputType;
    let out = if dense {
        OutputType::Dense
    } else {
        OutputType::Sparse
    };
    let n_max = 50_000_000;
    let h_max = x_end - x0;
    let f = Borrowed(wrap);
    match algo {
        Algo::OdeDopri5 => {
            let mut s = ode_solvers::Dopri5::from_param(
                f,
                x0,
                x_end,
                dx,
                y0,
                tol,
                tol,
                0.9,
                0.04,
                0.2,
                10.0,
                h_max,
                h,
                n_max,
                u32::MAX,
                out,
            );
            let st = s
                .integrate()
                .map_err(|e| Error::Solver(format!("ode_solvers Dopri5 failed: {e:?}")))?;
            Ok((st, (s.x_out().clone(), s.y_out().clone())))
        }
        _ => {
            let mut s = ode_solvers::Dop853::from_param(
                f,
                x0,
                x_end,
                dx,
                y0,
                tol,
                tol,
                0.9,
                0.0,
                0.333,
                6.0,
                h_max,
                h,
                n_max,
                u32::MAX,
                out,
            );
            let st = s
                .integrate()
                .map_err(|e| Error::Solver(format!("ode_solvers Dop853 failed: {e:?}")))?;
            Ok((st, (s.x_out().clone(), s.y_out().clone())))
        }
    }
}

/// The time unit (spacing · 2^m ≈ t_end, so that grid times k · 2^-m are
/// exact) and the dense step.
fn ode_units(p: &Problem, spacing: f64) -> (f64, f64) {
    let m = (p.t_end / spacing).log2().round();
    (spacing * 2f64.powf(m), 2f64.powf(-m))
}

/// Timed ode_solvers run to t_end with output at step ends only: wall time
/// and (f-evals, accepted, rejected).
fn timed_ode_solvers(p: &Problem, algo: Algo, tol: f64) -> Result<(f64, [u64; 3])> {
    let Measure::Separation { index, spacing, .. } = &p.measure else {
        return Err(Error::Input(
            "ode_solvers rows are run on the two-particle problems only".into(),
        ));
    };
    let (unit, dx) = ode_units(p, *spacing);
    let x_end = *index.last().unwrap_or(&0) as f64 * dx;
    let (wrap, ys) = ode_wrap(p, unit)?;
    let y0 = ode_solvers::DVector::from_vec(ys);
    let start = Instant::now();
    let (st, _) = integrate(&wrap, algo, 0.0, y0, x_end, dx, tol, 0.0, false)?;
    let elapsed = start.elapsed().as_secs_f64();
    Ok((
        elapsed,
        [
            st.num_eval as u64,
            st.accepted_steps as u64,
            st.rejected_steps as u64,
        ],
    ))
}

/// L on the grid from ode_solvers, as stops (a restart from the step start
/// with first trial step t_k − t_n, as for the native methods) and from the
/// dense output.
fn sampled_ode_solvers(p: &Problem, algo: Algo, tol: f64) -> Result<(Vec<f64>, Vec<f64>)> {
    let Measure::Separation { index, spacing, .. } = &p.measure else {
        return Err(Error::Input(
            "ode_solvers rows are run on the two-particle problems only".into(),
        ));
    };
    let (unit, dx) = ode_units(p, *spacing);
    let x_end = *index.last().unwrap_or(&0) as f64 * dx;
    let (wrap, ys) = ode_wrap(p, unit)?;
    let y0 = ode_solvers::DVector::from_vec(ys);
    let mut si = vec![0.0; p.y0.len()];
    let mut l_of = |y: &ode_solvers::DVector<f64>| {
        wrap.to_si(y.as_slice(), &mut si);
        distance(&si)
    };
    // dense output
    let (_, (xd, yd)) = integrate(&wrap, algo, 0.0, y0.clone(), x_end, dx, tol, 0.0, true)?;
    let mut by_index = std::collections::HashMap::with_capacity(xd.len());
    for (x, y) in xd.iter().zip(&yd) {
        by_index.insert((x / dx).round() as u64, l_of(y));
    }
    let dense: Vec<f64> = index
        .iter()
        .map(|k| by_index.get(k).copied().unwrap_or(f64::NAN))
        .collect();
    // stops
    let (_, (xs, ys)) = integrate(&wrap, algo, 0.0, y0, x_end, dx, tol, 0.0, false)?;
    let mut tstop = Vec::with_capacity(index.len());
    let mut n = 0;
    for &k in index {
        let xk = k as f64 * dx;
        while n + 1 < xs.len() && xs[n + 1] < xk {
            n += 1;
        }
        if xk <= xs[n] {
            tstop.push(l_of(&ys[n]));
        } else if n + 1 < xs.len() && xs[n + 1] == xk {
            tstop.push(l_of(&ys[n + 1]));
        } else {
            let (_, (_, yk)) = integrate(
                &wrap,
                algo,
                xs[n],
                ys[n].clone(),
                xk,
                dx,
                tol,
                xk - xs[n],
                false,
            )?;
            tstop.push(yk.last().map(&mut l_of).unwrap_or(f64::NAN));
        }
    }
    Ok((tstop, dense))
}

pub fn measure_ode_solvers(p: &Problem, algo: Algo, tol: f64, timing: Timing) -> Result<Point> {
    let Measure::Separation { l_ref, l0, .. } = &p.measure else {
        return Err(Error::Input(
            "ode_solvers rows are run on the two-particle problems only".into(),
        ));
    };
    let (tstop, dense) = sampled_ode_solvers(p, algo, tol)?;
    let error = max_rel(&tstop, l_ref, *l0);
    let error_dense = max_rel(&dense, l_ref, *l0);
    let (first, st) = timed_ode_solvers(p, algo, tol)?;
    let reps = timing.reps(first);
    let mut best = first;
    for _ in 1..reps {
        best = best.min(timed_ode_solvers(p, algo, tol)?.0);
    }
    Ok(Point {
        problem: p.key.into(),
        method: algo.name(),
        param_kind: "rtol",
        param: tol,
        error,
        error_dense,
        time_s: best,
        timed_runs: reps,
        f_evals: st[0],
        jac_evals: 0,
        factorizations: 0,
        accepted: st[1],
        rejected: st[2],
        status: if error.is_finite() {
            "ok".into()
        } else {
            "no solution at some grid time".into()
        },
    })
}
