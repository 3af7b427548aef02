//! One step attempt of the Rosenbrock engine (child module `stages` of
//! `rosenbrock.rs`): the Jacobian evaluation and its checks, the
//! factorisation of the stage matrix with the fallback from Cholesky to the
//! exact Jacobian and LU, and the stages, new solution and error vector.

use super::linsolve::{Factorization, LinError};
use super::Rosenbrock;
use crate::error::{Error, Result};
use crate::solvers::{JacobianKind, OdeSystem};

impl Rosenbrock {
    pub(super) fn eval_jacobian(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        y: &[f64],
        kind: JacobianKind,
    ) -> Result<()> {
        let name = self.co.name;
        if !sys.jacobian(t, y, kind, &mut self.jac) {
            return Err(Error::Solver(format!(
                "{name}: the problem provides no Jacobian, which Rosenbrock methods need"
            )));
        }
        self.stats.jac_evals += 1;
        self.lin.invalidate();
        let n = y.len();
        let want = if self.jac.second_order {
            2 * self.jac.m
        } else {
            self.jac.m
        };
        if want != n {
            return Err(Error::Solver(format!(
                "{name}: the Jacobian is for {want} unknowns but the state has {n}"
            )));
        }
        let bad = |v: &[f64]| v.iter().any(|x| !x.is_finite());
        if bad(&self.jac.kx) || (self.jac.second_order && bad(&self.jac.kv)) {
            return Err(Error::Solver(format!(
                "{name}: the Jacobian has a non-finite entry at t = {t:e} s"
            )));
        }
        self.jac_kind = kind;
        self.have_jac = true;
        Ok(())
    }

    /// Factorise for step h, falling back from Cholesky to exact J + LU.
    /// Ok(false): the matrix is singular at this h (reject and shrink).
    pub(super) fn factorize(
        &mut self,
        sys: &mut dyn OdeSystem,
        t: f64,
        y: &[f64],
        h: f64,
    ) -> Result<bool> {
        let hg = h * self.co.gamma;
        let kind = match self.jac_kind {
            JacobianKind::SpdApprox => Factorization::Llt,
            JacobianKind::Exact => Factorization::Lu,
        };
        if self.lin.current() == Some((hg, kind)) {
            return Ok(true);
        }
        self.stats.factorizations += 1;
        match self.lin.factor(&self.jac, hg, kind) {
            Ok(()) => Ok(true),
            Err(LinError::NotPositiveDefinite) => {
                self.eval_jacobian(sys, t, y, JacobianKind::Exact)?;
                self.stats.factorizations += 1;
                match self.lin.factor(&self.jac, hg, Factorization::Lu) {
                    Ok(()) => Ok(true),
                    Err(LinError::Singular) => Ok(false),
                    Err(LinError::NotPositiveDefinite) => Ok(false),
                    Err(LinError::Setup(s)) => Err(Error::Solver(s)),
                }
            }
            Err(LinError::Singular) => Ok(false),
            Err(LinError::Setup(s)) => Err(Error::Solver(s)),
        }
    }

    /// Stages and the new solution for step h from (t, y); fills `ynew`, `errv`.
    pub(super) fn attempt(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64], h: f64) {
        let co = self.co;
        let hg = h * co.gamma;
        for i in 0..co.stages {
            let (done, rest) = self.w.u.split_at_mut(i);
            if i == 0 {
                self.w.g.copy_from_slice(&self.w.fy);
            } else {
                if !co.same_point(i) {
                    self.w.ytmp.copy_from_slice(y);
                    for (j, uj) in done.iter().enumerate() {
                        let a = co.a[i][j];
                        if a != 0.0 {
                            axpy(&mut self.w.ytmp, a, uj);
                        }
                    }
                    sys.rhs(t + co.alpha[i] * h, &self.w.ytmp, &mut self.w.fs);
                    self.stats.f_evals += 1;
                }
                self.w.g.copy_from_slice(&self.w.fs);
                for (j, uj) in done.iter().enumerate() {
                    let c = co.c[i][j] / h;
                    if c != 0.0 {
                        axpy(&mut self.w.g, c, uj);
                    }
                }
            }
            // (I/(hγ) − J) U = g  ⇔  (I − hγJ) U = hγ g
            self.w.g.iter_mut().for_each(|v| *v *= hg);
            self.lin.solve(&self.jac, &self.w.g, &mut rest[0]);
            self.stats.solves += 1;
        }
        self.w.ynew.copy_from_slice(y);
        self.w.errv.iter_mut().for_each(|v| *v = 0.0);
        for (j, uj) in self.w.u.iter().enumerate() {
            axpy(&mut self.w.ynew, co.m[j], uj);
            axpy(&mut self.w.errv, co.e[j], uj);
        }
        if self.filter && self.sc.fixed.is_none() {
            self.w.g.copy_from_slice(&self.w.errv);
            self.lin.solve(&self.jac, &self.w.g, &mut self.w.errv);
            self.stats.solves += 1;
        }
    }
}

/// y += a x.
#[inline]
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    for (yq, xq) in y.iter_mut().zip(x) {
        *yq += a * xq;
    }
}
