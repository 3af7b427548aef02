//! The fast unknowns of one macro step as a problem of their own (child
//! module `subsystem` of `multirate`): the slow unknowns follow the macro
//! step's cubic Hermite interpolant, the Jacobian is the system's of the
//! fast unknowns at each inner step's state or the macro step's restricted
//! to them (`solver.inner_jacobian`; a principal submatrix either way:
//! symmetric positive definite when the full SPD approximation is).

use crate::solvers::{hermite, Jacobian, JacobianKind, OdeSystem};

/// The macro step's data the fast unknowns are integrated against.
pub struct Macro<'a> {
    pub t0: f64,
    pub h: f64,
    pub y0: &'a [f64],
    pub f0: &'a [f64],
    pub y1: &'a [f64],
    pub f1: &'a [f64],
}

pub struct SubSystem<'a> {
    pub sys: &'a mut dyn OdeSystem,
    /// The fast unknowns (indices into the full state, ascending).
    pub comps: &'a [usize],
    pub mac: Macro<'a>,
    pub full: &'a mut [f64],
    pub dfull: &'a mut [f64],
    /// The macro step's Jacobian, and its restriction to the fast unknowns
    /// (pattern id `restricted_pattern`), made on first use.
    pub macro_jac: &'a Jacobian,
    pub restricted: &'a mut Jacobian,
    pub restricted_pattern: u64,
    pub restricted_ready: bool,
    /// `Some(pattern id)`: the inner W-matrix is the Jacobian at each inner
    /// step's state (`OdeSystem::jacobian_subset`), under that id.
    pub current: Option<u64>,
    pub scale: &'a [f64],
    pub relative: &'a [f64],
}

impl SubSystem<'_> {
    /// The full state at t: the slow unknowns on the macro interpolant, the
    /// fast ones from `y`.
    fn fill(&mut self, t: f64, y: &[f64]) {
        let m = &self.mac;
        let theta = ((t - m.t0) / m.h).clamp(0.0, 1.0);
        hermite(theta, m.h, m.y0, m.f0, m.y1, m.f1, self.full);
        for (k, &q) in self.comps.iter().enumerate() {
            self.full[q] = y[k];
        }
    }
}

impl OdeSystem for SubSystem<'_> {
    fn dim(&self) -> usize {
        self.comps.len()
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        self.fill(t, y);
        self.sys.rhs_subset(t, self.full, self.dfull);
        for (k, &q) in self.comps.iter().enumerate() {
            dy[k] = self.dfull[q];
        }
    }

    /// With `current` (`solver.inner_jacobian = "current"`): the system's
    /// Jacobian of the fast unknowns at the inner step's state (the slow
    /// ones on the interpolant), pattern `current`; otherwise, or when the
    /// system has no subset Jacobian, the macro step's restricted (made at
    /// the first such call of the macro step).
    fn jacobian(&mut self, t: f64, y: &[f64], kind: JacobianKind, jac: &mut Jacobian) -> bool {
        if let Some(pattern) = self.current {
            self.fill(t, y);
            if self.sys.jacobian_subset(t, self.full, kind, jac) {
                jac.pattern = pattern;
                return true;
            }
        }
        if !self.restricted_ready {
            restrict(
                self.macro_jac,
                self.comps,
                self.restricted_pattern,
                self.restricted,
            );
            self.restricted_ready = true;
        }
        jac.clone_from(self.restricted);
        true
    }

    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        for (k, &q) in self.comps.iter().enumerate() {
            scale[k] = self.scale[q];
            relative[k] = self.relative[q];
        }
    }
}

/// `jac` (first order) restricted to the unknowns `comps` (ascending),
/// renumbered 0..comps.len(); `pattern` is its pattern id.
fn restrict(jac: &Jacobian, comps: &[usize], pattern: u64, out: &mut Jacobian) {
    let mut map = vec![u32::MAX; jac.m];
    for (k, &q) in comps.iter().enumerate() {
        map[q] = k as u32;
    }
    out.second_order = false;
    out.m = comps.len();
    out.pattern = pattern;
    out.idx.clear();
    out.mass.clear();
    out.kx.clear();
    out.kv.clear();
    for (t, &(r, c)) in jac.idx.iter().enumerate() {
        let (a, b) = (map[r as usize], map[c as usize]);
        if a != u32::MAX && b != u32::MAX {
            out.idx.push((a, b));
            out.mass.push(jac.mass[t]);
            out.kx.push(jac.kx[t]);
            out.kv.push(jac.kv[t]);
        }
    }
}
