//! Event location (contact onset, two-particle contact time) with a
//! *relative* time tolerance (docs/DESIGN.md §4): SI times are ~1e-7 s, so an
//! absolute tolerance of a few ε would limit contact times to ~1e-9
//! relative.
//!
//! A sign change of g over an accepted step [t0, t1] is bracketed on the
//! solver's dense output (Illinois method), then polished on the solver's own
//! solution: the state at a trial time t is obtained by integrating from
//! (t0, y0) to t with the same method, so the located time carries the
//! method's accuracy, not the interpolant's.

use super::{OdeSystem, Solver};
use crate::error::{Error, Result};

/// One Illinois (modified regula falsi) iteration on a bracket.
#[derive(Clone, Copy, Debug)]
struct Bracket {
    a: f64,
    ga: f64,
    b: f64,
    gb: f64,
    side: i8,
}

impl Bracket {
    fn guess(&self) -> f64 {
        let t = self.b - self.gb * (self.b - self.a) / (self.gb - self.ga);
        if t.is_finite() && t > self.a.min(self.b) && t < self.a.max(self.b) {
            t
        } else {
            0.5 * (self.a + self.b)
        }
    }

    fn update(&mut self, t: f64, g: f64) {
        if g * self.gb < 0.0 {
            self.a = self.b;
            self.ga = self.gb;
            self.b = t;
            self.gb = g;
            self.side = 0;
        } else {
            self.b = t;
            self.gb = g;
            if self.side == 1 {
                self.ga *= 0.5;
            }
            self.side = 1;
        }
    }
}

/// Integrate from (t0, y0) to exactly `t` with `solver` (taking as many
/// steps as its controller wants), leaving the solver's saved state as it was.
pub fn integrate_to(
    solver: &mut dyn Solver,
    sys: &mut dyn OdeSystem,
    t0: f64,
    y0: &[f64],
    t: f64,
) -> Result<Vec<f64>> {
    let saved = solver.save();
    solver.invalidate();
    let mut tt = t0;
    let mut y = y0.to_vec();
    let mut guard = 0u64;
    while tt < t {
        solver.step(sys, &mut tt, &mut y, t)?;
        guard += 1;
        if guard > 10_000_000 {
            return Err(Error::Solver(
                "event polishing took more than 1e7 steps".into(),
            ));
        }
    }
    let stats = solver.stats();
    let mut restored = saved;
    restored.stats = stats;
    solver.restore(&restored);
    Ok(y)
}

/// Locate the root of g on the last accepted step [t0, t1] of `solver`
/// (g(y0) and g(y1) of opposite signs). Returns (t*, y(t*)).
#[allow(clippy::too_many_arguments)]
pub fn locate(
    solver: &mut dyn Solver,
    sys: &mut dyn OdeSystem,
    g: &dyn Fn(&[f64]) -> f64,
    t0: f64,
    y0: &[f64],
    t1: f64,
    y1: &[f64],
    rel_tol: f64,
) -> Result<(f64, Vec<f64>)> {
    let (g0, g1) = (g(y0), g(y1));
    if g1 == 0.0 {
        return Ok((t1, y1.to_vec()));
    }
    if g0 * g1 > 0.0 {
        return Err(Error::Solver(
            "event location: no sign change on the step".into(),
        ));
    }
    let h = t1 - t0;
    // 1. bracket on the dense output
    let mut yd = vec![0.0; y0.len()];
    let mut br = Bracket {
        a: 0.0,
        ga: g0,
        b: 1.0,
        gb: g1,
        side: 0,
    };
    for _ in 0..100 {
        let th = br.guess();
        solver.dense(sys, th, &mut yd);
        let gt = g(&yd);
        br.update(th, gt);
        if (br.b - br.a).abs() * h <= 1e-3 * rel_tol * t1.abs() || gt == 0.0 {
            break;
        }
    }
    let mut t_star = t0 + br.b * h;
    // 2. polish on the method's own solution (Illinois on G(t) = g(y(t)))
    let mut pb = Bracket {
        a: t0,
        ga: g0,
        b: t1,
        gb: g1,
        side: 0,
    };
    let mut best = (t1, y1.to_vec(), g1.abs());
    for it in 0..100 {
        if it > 0 {
            t_star = pb.guess();
        }
        let y_star = integrate_to(solver, sys, t0, y0, t_star)?;
        let gs = g(&y_star);
        if gs.abs() <= best.2 {
            best = (t_star, y_star, gs.abs());
        }
        if gs == 0.0 {
            break;
        }
        pb.update(t_star, gs);
        if (pb.b - pb.a).abs() <= rel_tol * t_star.abs() {
            break;
        }
    }
    Ok((best.0, best.1))
}
