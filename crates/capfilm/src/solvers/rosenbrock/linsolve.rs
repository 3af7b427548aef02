//! Sparse linear systems (I − hγJ) u = r of the Rosenbrock stages, reduced
//! to one m×m matrix with the block structure of [`Jacobian`]:
//!
//! - first order (J = M⁻¹Kx): (M − hγ Kx) u = M r;
//! - second order (J = [[0, I], [M⁻¹Kx, M⁻¹Kv]], u = (u_x, u_v),
//!   r = (a, b)): (M − hγ Kv − (hγ)² Kx) u_v = M b + hγ Kx a, then
//!   u_x = a + hγ u_v.
//!
//! The matrix A is assembled per triplet into a fixed compressed-column
//! pattern through a triplet → slot map built once per `Jacobian::pattern`
//! (duplicates summed), and factorised with faer: sparse Cholesky (LLᵀ,
//! AMD ordering) when A is symmetric positive definite, sparse LU (COLAMD,
//! partial pivoting) otherwise. The symbolic analyses and the work buffers
//! are kept while the pattern is unchanged; everything runs with
//! `Par::Seq`, so results do not depend on the thread count.
//!
//! When the pattern changes (a neighbour rebuild that the Jacobian's
//! superset pattern no longer covers, `ParticleSystem::update_pairs`), the
//! Cholesky analysis reuses the previous fill-reducing ordering instead of a
//! new AMD ordering while the factor stays within 15 % of the last AMD
//! factor's size (64 reuses at most): at N = 2000 the AMD analysis costs
//! ~2.3 numeric factorisations, the analysis with a given ordering a
//! fraction of one (`benches/steps.rs`). `invalidate_pattern` drops the
//! reused ordering too, so a restart (which starts from AMD) and the
//! uninterrupted run (which calls it at the same point) agree bit for bit.
//!
//! Allocation: none in `factor`/`solve` on our side after the first call for
//! a pattern; faer's supernodal LU may grow its internal factor storage on a
//! numeric factorisation (it reuses the previous capacity).

use super::Jacobian;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::LltRegularization;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, LltRef, SymbolicCholesky, SymmetricOrdering,
};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu, SymbolicLu};
use faer::sparse::linalg::LuError;
use faer::sparse::{Pair, SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side};

/// Which factorisation to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Factorization {
    /// Sparse Cholesky; needs A symmetric positive definite.
    Llt,
    /// Sparse LU with partial pivoting.
    Lu,
}

/// Why a factorisation failed.
#[derive(Clone, Debug, PartialEq)]
pub enum LinError {
    /// Cholesky met a non-positive pivot.
    NotPositiveDefinite,
    /// LU found the matrix (structurally) singular.
    Singular,
    /// The Jacobian is malformed or memory ran out (one sentence).
    Setup(String),
}

struct Pattern {
    key: (u64, usize, usize, bool),
    csc: SymbolicSparseColMat<usize>,
    /// CSC value index of each triplet.
    slot: Vec<usize>,
    /// Row of each diagonal triplet, else usize::MAX.
    diag_row: Vec<usize>,
}

/// Stage-matrix factorisation and solves; see the module doc.
#[derive(Default)]
pub struct StageSolver {
    pat: Option<Pattern>,
    llt: Option<(SymbolicCholesky<usize>, MemBuffer)>,
    llt_vals: Vec<f64>,
    lu: Option<(SymbolicLu<usize>, MemBuffer)>,
    lu_num: NumericLu<usize, f64>,
    vals: Vec<f64>,
    mdiag: Vec<f64>,
    work: Vec<f64>,
    /// hγ and kind of the current factorisation.
    current: Option<(f64, Factorization)>,
    /// Fill-reducing ordering (forward, inverse) of the last Cholesky
    /// analysis, reused after a pattern change (see `factor`).
    order_hint: Option<(Vec<usize>, Vec<usize>)>,
    /// Factor size of the last fresh (AMD) analysis, and analyses since.
    amd_len_val: usize,
    hint_uses: u32,
    /// Symbolic analyses so far: fresh AMD orderings, reused orderings.
    pub amd_analyses: u64,
    pub reordered_analyses: u64,
}

/// A reused ordering is dropped for a fresh AMD analysis when the factor
/// has grown by more than this ratio over the last AMD factor, or after
/// this many reuses.
const HINT_MAX_GROWTH: f64 = 1.15;
const HINT_MAX_USES: u32 = 64;

fn setup_err(what: &str) -> LinError {
    LinError::Setup(format!("rosenbrock: {what}"))
}

impl StageSolver {
    /// Forget symbolic analyses and the ordering hint (a fresh start: the
    /// next analysis is a fresh AMD ordering, as after a restart).
    pub fn invalidate_pattern(&mut self) {
        self.drop_symbolic();
        self.order_hint = None;
    }

    /// Forget the symbolic analyses, keep the ordering hint.
    fn drop_symbolic(&mut self) {
        self.pat = None;
        self.llt = None;
        self.lu = None;
        self.current = None;
    }

    /// Forget the numeric factorisation (new Jacobian values).
    pub fn invalidate(&mut self) {
        self.current = None;
    }

    /// The hγ and kind of the valid factorisation, if any.
    pub fn current(&self) -> Option<(f64, Factorization)> {
        self.current
    }

    /// Build the pattern for `jac` when it changed, and M's diagonal.
    fn prepare(&mut self, jac: &Jacobian) -> Result<(), LinError> {
        let nt = jac.idx.len();
        let m = jac.m;
        if jac.mass.len() != nt || jac.kx.len() != nt || (jac.second_order && jac.kv.len() != nt) {
            return Err(setup_err(
                "the Jacobian's mass/kx/kv arrays must have one value per triplet index",
            ));
        }
        let key = (jac.pattern, nt, m, jac.second_order);
        if self.pat.as_ref().map(|p| p.key) != Some(key) {
            // a changed pattern (same size): the previous ordering is a good
            // start for the new one
            if self.pat.as_ref().is_none_or(|p| p.key.2 != m) {
                self.order_hint = None;
            }
            self.drop_symbolic();
            let mut pairs = Vec::with_capacity(nt);
            for &(r, c) in &jac.idx {
                if r as usize >= m || c as usize >= m {
                    return Err(setup_err(&format!(
                        "Jacobian entry ({r}, {c}) lies outside the {m}×{m} matrix"
                    )));
                }
                pairs.push(Pair::new(r as usize, c as usize));
            }
            let (csc, _) = SymbolicSparseColMat::<usize>::try_new_from_indices(m, m, &pairs)
                .map_err(|e| setup_err(&format!("cannot build the sparse pattern ({e:?})")))?;
            let mut slot = Vec::with_capacity(nt);
            let mut diag_row = Vec::with_capacity(nt);
            for &(r, c) in &jac.idx {
                let (r, c) = (r as usize, c as usize);
                let (lo, hi) = (csc.col_ptr()[c], csc.col_ptr()[c + 1]);
                match csc.row_idx()[lo..hi].binary_search(&r) {
                    Ok(p) => slot.push(lo + p),
                    Err(_) => return Err(setup_err("sparse pattern lost an entry")),
                }
                diag_row.push(if r == c { r } else { usize::MAX });
            }
            self.vals = vec![0.0; csc.row_idx().len()];
            self.mdiag = vec![0.0; m];
            self.work = vec![0.0; m];
            self.pat = Some(Pattern {
                key,
                csc,
                slot,
                diag_row,
            });
        }
        let pat = self.pat.as_ref().ok_or_else(|| setup_err("no pattern"))?;
        self.mdiag.iter_mut().for_each(|v| *v = 0.0);
        for (t, &r) in pat.diag_row.iter().enumerate() {
            if r != usize::MAX {
                self.mdiag[r] += jac.mass[t];
            }
        }
        if let Some(i) = self.mdiag.iter().position(|v| !(*v > 0.0 && v.is_finite())) {
            return Err(setup_err(&format!(
                "the Jacobian's mass on diagonal {i} is {:e}; it must be positive and finite",
                self.mdiag[i]
            )));
        }
        Ok(())
    }

    /// Assemble A for `hg` = hγ and factorise it.
    pub fn factor(&mut self, jac: &Jacobian, hg: f64, kind: Factorization) -> Result<(), LinError> {
        self.current = None;
        self.prepare(jac)?;
        let Some(pat) = self.pat.as_ref() else {
            return Err(setup_err("no pattern"));
        };
        self.vals.iter_mut().for_each(|v| *v = 0.0);
        if jac.second_order {
            let hg2 = hg * hg;
            for (t, &p) in pat.slot.iter().enumerate() {
                self.vals[p] += jac.mass[t] - hg * jac.kv[t] - hg2 * jac.kx[t];
            }
        } else {
            for (t, &p) in pat.slot.iter().enumerate() {
                self.vals[p] += jac.mass[t] - hg * jac.kx[t];
            }
        }
        if self.vals.iter().any(|v| !v.is_finite()) {
            return Err(setup_err("the stage matrix has a non-finite entry"));
        }
        let a = SparseColMatRef::new(pat.csc.as_ref(), &self.vals);
        let par = Par::Seq;
        match kind {
            Factorization::Llt => {
                if self.llt.is_none() {
                    let analyse = |ordering: SymmetricOrdering<'_, usize>| {
                        factorize_symbolic_cholesky(
                            pat.csc.as_ref(),
                            Side::Lower,
                            ordering,
                            Default::default(),
                        )
                        .map_err(|e| setup_err(&format!("Cholesky analysis failed ({e:?})")))
                    };
                    // reuse the last ordering while the factor stays within
                    // HINT_MAX_GROWTH of the last fresh one (the symbolic
                    // analysis is then ~4× cheaper than with AMD)
                    let mut sym = None;
                    if let Some((fwd, inv)) = &self.order_hint {
                        if self.hint_uses < HINT_MAX_USES && fwd.len() == jac.m {
                            let perm = PermRef::new_checked(fwd, inv, jac.m);
                            let s = analyse(SymmetricOrdering::Custom(perm))?;
                            if (s.len_val() as f64) <= HINT_MAX_GROWTH * self.amd_len_val as f64 {
                                sym = Some(s);
                            }
                        }
                    }
                    let sym = match sym {
                        Some(s) => {
                            self.hint_uses += 1;
                            self.reordered_analyses += 1;
                            s
                        }
                        None => {
                            let s = analyse(SymmetricOrdering::Amd)?;
                            self.amd_len_val = s.len_val();
                            self.hint_uses = 0;
                            self.amd_analyses += 1;
                            self.order_hint = s.perm().map(|p| {
                                let (f, i) = p.arrays();
                                (f.to_vec(), i.to_vec())
                            });
                            s
                        }
                    };
                    let req = StackReq::any_of(&[
                        sym.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
                        sym.solve_in_place_scratch::<f64>(1, par),
                    ]);
                    let buf = MemBuffer::try_new(req)
                        .map_err(|_| setup_err("out of memory for the Cholesky workspace"))?;
                    self.llt_vals = vec![0.0; sym.len_val()];
                    self.llt = Some((sym, buf));
                }
                let Some((sym, buf)) = self.llt.as_mut() else {
                    return Err(setup_err("no Cholesky analysis"));
                };
                match sym.factorize_numeric_llt::<f64>(
                    &mut self.llt_vals,
                    a,
                    Side::Lower,
                    LltRegularization::default(),
                    par,
                    MemStack::new(buf),
                    Default::default(),
                ) {
                    Ok(_) => {}
                    // the only numeric failure is a non-positive pivot
                    Err(_) => return Err(LinError::NotPositiveDefinite),
                }
            }
            Factorization::Lu => {
                if self.lu.is_none() {
                    let sym = factorize_symbolic_lu(pat.csc.as_ref(), Default::default())
                        .map_err(|e| setup_err(&format!("LU analysis failed ({e:?})")))?;
                    let req = StackReq::any_of(&[
                        sym.factorize_numeric_lu_scratch::<f64>(par, Default::default()),
                        sym.solve_in_place_scratch::<f64>(1, par),
                    ]);
                    let buf = MemBuffer::try_new(req)
                        .map_err(|_| setup_err("out of memory for the LU workspace"))?;
                    self.lu = Some((sym, buf));
                }
                let Some((sym, buf)) = self.lu.as_mut() else {
                    return Err(setup_err("no LU analysis"));
                };
                match sym.factorize_numeric_lu::<f64>(
                    &mut self.lu_num,
                    a,
                    par,
                    MemStack::new(buf),
                    Default::default(),
                ) {
                    Ok(_) => {}
                    Err(LuError::SymbolicSingular { .. }) => return Err(LinError::Singular),
                    Err(LuError::Generic(e)) => {
                        return Err(setup_err(&format!("LU failed ({e:?})")))
                    }
                }
            }
        }
        self.current = Some((hg, kind));
        Ok(())
    }

    /// Solve (I − hγJ) u = r with the current factorisation (`factor` must
    /// have succeeded for this `jac`). `r` and `u` have the full dimension.
    pub fn solve(&mut self, jac: &Jacobian, r: &[f64], u: &mut [f64]) {
        let Some((hg, kind)) = self.current else {
            u.iter_mut().for_each(|v| *v = f64::NAN);
            return;
        };
        let m = jac.m;
        if jac.second_order {
            let (a, b) = r.split_at(m);
            for ((w, d), bi) in self.work.iter_mut().zip(&self.mdiag).zip(b) {
                *w = d * bi;
            }
            for (t, &(row, col)) in jac.idx.iter().enumerate() {
                self.work[row as usize] += hg * jac.kx[t] * a[col as usize];
            }
        } else {
            for ((w, d), ri) in self.work.iter_mut().zip(&self.mdiag).zip(r) {
                *w = d * ri;
            }
        }
        let rhs = MatMut::from_column_major_slice_mut(&mut self.work[..], m, 1);
        match kind {
            Factorization::Llt => {
                if let Some((sym, buf)) = self.llt.as_mut() {
                    LltRef::new(sym, &self.llt_vals).solve_in_place_with_conj(
                        Conj::No,
                        rhs,
                        Par::Seq,
                        MemStack::new(buf),
                    );
                }
            }
            Factorization::Lu => {
                if let Some((sym, buf)) = self.lu.as_mut() {
                    LuRef::new_unchecked(sym, &self.lu_num).solve_in_place_with_conj(
                        Conj::No,
                        rhs,
                        Par::Seq,
                        MemStack::new(buf),
                    );
                }
            }
        }
        if jac.second_order {
            let (ux, uv) = u.split_at_mut(m);
            uv.copy_from_slice(&self.work);
            for ((x, ri), w) in ux.iter_mut().zip(r).zip(&self.work) {
                *x = ri + hg * w;
            }
        } else {
            u[..m].copy_from_slice(&self.work);
        }
    }
}
