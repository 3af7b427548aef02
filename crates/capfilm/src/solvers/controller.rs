//! Step-size control: a PI controller (Gustafsson; Hairer & Wanner II §IV.2)
//! on a scaled maximum error norm, and Hairer's starting-step heuristic.
//!
//! Error norm: err = max_i |e_i| / w_i, with the weight
//! w_i = rtol · (scale_i + relative_i · max(|y_i|, |ŷ_i|)). The problem sets
//! `scale` and `relative` (`OdeSystem::error_scale`): for particles,
//! positions get a pure absolute tolerance rtol·R_min (a coordinate's value
//! is arbitrary, so it must not widen its own tolerance) and velocities
//! rtol·(V0 + |v|) with V0 = R_min/(m/ζ).
//!
//! Why the maximum and not Hairer's RMS over all n unknowns: in a system of
//! N particles the RMS lets a single particle carry an error sqrt(4N) times
//! its tolerance (≈ 90× at N = 2000). Seen here: DOPRI5 at rtol 1e-2 on an
//! aggregated 2000-particle state accepted steps that pushed single pairs
//! 50–90 nm into overlap at its stability limit and triggered a
//! re-triangulation every second step. The maximum holds every particle to
//! its tolerance whatever N.

/// Default safety factor of the step proposals (`solver.safety`).
pub const SAFETY: f64 = 0.9;

/// Default largest growth of the step after an accepted one
/// (`solver.fac_max`).
pub const FAC_MAX: f64 = 10.0;

/// The scene's controller settings (`solver.controller`, `fac_max`,
/// `safety`); the default leaves every controller as [`Controller::new`]
/// makes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlOptions {
    /// `None`: the method's own choice; `Some(false)`: I control;
    /// `Some(true)`: Gustafsson's PI, β = 0.4/k.
    pub pi: Option<bool>,
    pub fac_max: f64,
    pub safety: f64,
}

impl Default for ControlOptions {
    fn default() -> Self {
        ControlOptions {
            pi: None,
            fac_max: FAC_MAX,
            safety: SAFETY,
        }
    }
}

/// PI step-size controller.
#[derive(Clone, Debug)]
pub struct Controller {
    /// Exponent denominator k (lower order of the pair + 1).
    pub k: f64,
    /// PI memory exponent (Hairer's β = 0.04 for DOPRI5; 0 gives I control).
    pub beta: f64,
    pub safety: f64,
    pub fac_min: f64,
    pub fac_max: f64,
    pub h_max: f64,
    pub h_min: f64,
}

impl Controller {
    /// A controller for an error estimator of order `k − 1`.
    pub fn new(k: u32, h_max: f64, h_min: f64) -> Self {
        Controller {
            k: k as f64,
            beta: if k >= 4 { 0.04 } else { 0.0 },
            safety: SAFETY,
            fac_min: 0.2,
            fac_max: FAC_MAX,
            h_max,
            h_min,
        }
    }

    /// This controller with the scene's settings `o`: PI memory exponent
    /// β = 0.4/k (Gustafsson; α = 1/k − 0.75 β = 0.7/k) or 0 (I control)
    /// when `o.pi` says so, and `o`'s growth limit and safety factor.
    pub fn configured(mut self, o: &ControlOptions) -> Self {
        if let Some(pi) = o.pi {
            self.beta = if pi { 0.4 / self.k } else { 0.0 };
        }
        self.fac_max = o.fac_max;
        self.safety = o.safety;
        self
    }

    /// Next step after an accepted step of size `h` with error `err` ≤ 1.
    pub fn accepted(&self, h: f64, err: f64, err_prev: f64, after_reject: bool) -> f64 {
        let alpha = 1.0 / self.k - 0.75 * self.beta;
        let e = err.max(1e-10);
        let fac = self.safety * e.powf(-alpha) * err_prev.max(1e-4).powf(self.beta);
        let mut fac = fac.clamp(self.fac_min, self.fac_max);
        if after_reject {
            fac = fac.min(1.0);
        }
        (h * fac).min(self.h_max)
    }

    /// Next trial after a rejected step of size `h` with error `err` > 1.
    pub fn rejected(&self, h: f64, err: f64) -> f64 {
        let fac = if err.is_finite() {
            (self.safety * err.powf(-1.0 / self.k)).clamp(self.fac_min, 1.0)
        } else {
            self.fac_min
        };
        h * fac
    }
}

/// What the controller remembers between attempts: the next step to try,
/// the previous accepted error (PI memory) and whether the last attempt was
/// rejected (limits growth right after a rejection). Saved in checkpoints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepMemory {
    pub h: f64,
    pub err_prev: f64,
    pub last_rejected: bool,
}

impl Default for StepMemory {
    fn default() -> Self {
        StepMemory {
            h: 0.0,
            err_prev: 1e-4,
            last_rejected: false,
        }
    }
}

impl Controller {
    /// Bookkeeping after an accepted adaptive step of size `h` with error
    /// `err`: the next step (a step `clipped` to reach a stop time does not
    /// shrink the one after it), the PI memory, and the rejection flag.
    pub fn accept(&self, m: &mut StepMemory, h: f64, err: f64, clipped: bool) {
        let proposal = self.accepted(h, err, m.err_prev, m.last_rejected);
        m.h = if clipped {
            proposal.max(m.h).min(self.h_max)
        } else {
            proposal
        };
        m.err_prev = err.max(1e-4);
        m.last_rejected = false;
    }

    /// Bookkeeping after a rejected attempt of size `h` with error `err`
    /// (infinite for a non-finite attempt). Returns whether the next trial
    /// collapsed below `h_min` (the caller reports it).
    pub fn reject(&self, m: &mut StepMemory, h: f64, err: f64) -> bool {
        m.last_rejected = true;
        m.h = self.rejected(h, err);
        m.h < self.h_min
    }
}

/// |e_i| / w_i with w_i = rtol · (scale_i + relative_i · max(|y0_i|, |y1_i|)):
/// the per-unknown term of [`error_norm`] (also [`error_argmax`] and the
/// multirate refinement test).
#[inline(always)]
pub fn weighted_error(
    e: &[f64],
    y0: &[f64],
    y1: &[f64],
    rtol: f64,
    scale: &[f64],
    relative: &[f64],
    i: usize,
) -> f64 {
    let w = rtol * (scale[i] + relative[i] * y0[i].abs().max(y1[i].abs()));
    (e[i] / w).abs()
}

/// Weighted maximum norm of `e` with weights from `y0`, `y1`.
#[inline]
pub fn error_norm(
    e: &[f64],
    y0: &[f64],
    y1: &[f64],
    rtol: f64,
    scale: &[f64],
    relative: &[f64],
) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..e.len() {
        let r = weighted_error(e, y0, y1, rtol, scale, relative, i);
        // NaN propagates (a NaN error must reject the step)
        if r > worst || r.is_nan() {
            worst = r;
        }
    }
    worst
}

/// The component that decides [`error_norm`] (its largest weighted
/// error), for diagnostics.
pub fn error_argmax(
    e: &[f64],
    y0: &[f64],
    y1: &[f64],
    rtol: f64,
    scale: &[f64],
    relative: &[f64],
) -> Option<usize> {
    let mut worst = (-1.0, None);
    for i in 0..e.len() {
        let r = weighted_error(e, y0, y1, rtol, scale, relative, i);
        if r > worst.0 {
            worst = (r, Some(i));
        }
    }
    worst.1
}

/// Hairer's initial step (Solving ODEs I, §II.4): from ‖y0‖, ‖f0‖ and a
/// second derivative estimate. `f1` is f at y0 + h0 f0 (the caller evaluates
/// it); returns (h0, h).
pub fn initial_step_h0(y0: &[f64], f0: &[f64], rtol: f64, scale: &[f64], relative: &[f64]) -> f64 {
    let zero = vec![0.0; y0.len()];
    let d0 = error_norm(y0, y0, &zero, rtol, scale, relative) * rtol;
    let d1 = error_norm(f0, y0, &zero, rtol, scale, relative) * rtol;
    if d0 < 1e-5 || d1 < 1e-5 {
        1e-6 * d0.max(1e-12) / d1.max(1e-300)
    } else {
        0.01 * d0 / d1
    }
}

/// Second half of Hairer's initial step given f1 = f(y0 + h0 f0).
#[allow(clippy::too_many_arguments)]
pub fn initial_step_finish(
    h0: f64,
    y0: &[f64],
    f0: &[f64],
    f1: &[f64],
    order: u32,
    rtol: f64,
    scale: &[f64],
    relative: &[f64],
) -> f64 {
    let zero = vec![0.0; y0.len()];
    let diff: Vec<f64> = f1.iter().zip(f0).map(|(a, b)| a - b).collect();
    let d1 = error_norm(f0, y0, &zero, rtol, scale, relative) * rtol;
    let d2 = error_norm(&diff, y0, &zero, rtol, scale, relative) * rtol / h0;
    let h1 = if d1.max(d2) <= 1e-15 {
        (h0 * 1e-3).max(1e-6 * h0)
    } else {
        (0.01 / d1.max(d2)).powf(1.0 / (order as f64 + 1.0))
    };
    (100.0 * h0).min(h1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grows_on_small_error_and_shrinks_on_large() {
        let c = Controller::new(5, 1.0, 1e-20);
        assert!(c.accepted(1e-3, 1e-3, 1e-3, false) > 1e-3);
        assert!(c.accepted(1e-3, 1e-3, 1e-3, true) <= 1e-3);
        assert!(c.rejected(1e-3, 10.0) < 1e-3);
        assert_eq!(c.rejected(1e-3, f64::NAN), 2e-4);
        assert!(c.accepted(0.9, 1e-8, 1e-8, false) <= 1.0, "h_max");
    }

    #[test]
    fn scene_settings_configure_the_controller() {
        let c = Controller::new(3, 1.0, 1e-20);
        // the default options leave the controller as it was
        let d = c.clone().configured(&ControlOptions::default());
        assert_eq!((d.beta, d.fac_max, d.safety), (c.beta, c.fac_max, c.safety));
        let o = ControlOptions {
            pi: Some(true),
            fac_max: 5.0,
            safety: 0.8,
        };
        let p = c.clone().configured(&o);
        assert_eq!((p.beta, p.fac_max, p.safety), (0.4 / 3.0, 5.0, 0.8));
        // α = 1/k − 0.75 β = 0.7/k: err 0.5, previous error 1 → 0.8 · 0.5^(−0.7/3)
        let h = p.accepted(1.0, 0.5, 1.0, false);
        assert!((h - 0.8 * 0.5f64.powf(-0.7 / 3.0)).abs() < 1e-12, "{h}");
        let i = Controller::new(5, 1.0, 1e-20).configured(&ControlOptions {
            pi: Some(false),
            ..ControlOptions::default()
        });
        assert_eq!(i.beta, 0.0);
    }

    #[test]
    fn memory_bookkeeping() {
        let c = Controller::new(5, 1.0, 1e-6);
        let mut m = StepMemory {
            h: 1e-2,
            ..StepMemory::default()
        };
        // a step clipped to a stop time does not shrink the next one
        c.accept(&mut m, 1e-4, 0.5, true);
        assert_eq!(m.h, 1e-2f64.max(c.accepted(1e-4, 0.5, 1e-4, false)));
        assert_eq!((m.err_prev, m.last_rejected), (0.5, false));
        assert!(!c.reject(&mut m, 1e-3, 10.0));
        assert!(m.last_rejected && m.h == c.rejected(1e-3, 10.0));
        // growth after a rejection is capped at 1
        c.accept(&mut m, 1e-3, 1e-6, false);
        assert!(m.h <= 1e-3 && !m.last_rejected);
        // collapse below h_min is reported
        assert!(c.reject(&mut m, 2e-6, f64::INFINITY));
    }

    #[test]
    fn norm_is_weighted_max() {
        let e = [1e-6, -2e-6, 1e-7];
        let y = [0.0, 0.0, 3.0];
        let n = error_norm(&e, &y, &y, 1e-6, &[1.0, 1.0, 1.0], &[1.0, 1.0, 1.0]);
        assert!((n - 2.0).abs() < 1e-12);
        let nan = error_norm(
            &[f64::NAN, 1.0],
            &[0.0; 2],
            &[0.0; 2],
            1.0,
            &[1.0; 2],
            &[0.0; 2],
        );
        assert!(nan.is_nan());
    }
}
