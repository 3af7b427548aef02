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
//! The compressed pattern is built by a counting sort of the triplets on
//! their columns (`compress`: the pattern of faer's `try_new_from_indices`,
//! without its global sort and a search per triplet). For a simplicial
//! Cholesky analysis with an ordering (the particle scenes' case), the
//! triplets are assembled straight into the permuted matrix that faer's
//! numeric factorisation would otherwise build from A at every call
//! (`Permuted`): faer's permutation is applied once per analysis to the value
//! positions, and the same simplicial factorisation then runs on the same
//! matrix in the same entry order, so the factor is unchanged bit for bit
//! (docs/DESIGN.md §17; `validation/performance/PROFILE.md`). With a reused
//! ordering, the analysis itself starts from that permuted matrix
//! (`simplicial_analysis`: faer's elimination tree, column counts and
//! simplicial structure, the permutation done once instead of twice) when
//! faer would make the factor simplicial; the analysis is the same.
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
use faer::sparse::linalg::cholesky::simplicial::SymbolicSimplicialCholesky;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, simplicial, LltRef, SymbolicCholesky, SymbolicCholeskyRaw,
    SymmetricOrdering,
};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu, SymbolicLu};
use faer::sparse::linalg::LuError;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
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
    /// The diagonal triplets (index, row), in triplet order.
    diag: Vec<(usize, usize)>,
}

/// A simplicial Cholesky analysis's permuted matrix, assembled directly:
/// faer's numeric factorisation with an ordering first permutes A into the
/// upper triangle of P A Pᵀ (`permute_self_adjoint_to_unsorted`) and then
/// runs the simplicial factorisation on it; here that permutation is done
/// once per analysis on the positions, and each factorisation assembles the
/// triplets straight into the permuted values and calls the same simplicial
/// factorisation on the same matrix, entry order included (so the factor is
/// the same bit for bit; test `direct_assembly_matches_the_permuting_path`).
struct Permuted {
    csc: SymbolicSparseColMat<usize>,
    /// Position in the permuted values of each triplet, or usize::MAX for a
    /// triplet of the strict upper triangle of A (which faer does not read).
    slot: Vec<usize>,
    vals: Vec<f64>,
}

/// A Cholesky analysis: faer's (`factorize_symbolic_cholesky`: AMD, or a
/// supernodal factor), or, for a reused ordering whose factor faer would
/// make simplicial, the same simplicial analysis computed from the permuted
/// matrix of the direct assembly (`simplicial_analysis`).
enum LltAnalysis {
    Faer(SymbolicCholesky<usize>),
    Simplicial {
        simp: SymbolicSimplicialCholesky<usize>,
        fwd: Vec<usize>,
        inv: Vec<usize>,
    },
}

impl LltAnalysis {
    fn simplicial(&self) -> Option<&SymbolicSimplicialCholesky<usize>> {
        match self {
            LltAnalysis::Faer(sym) => match sym.raw() {
                SymbolicCholeskyRaw::Simplicial(simp) => Some(simp),
                SymbolicCholeskyRaw::Supernodal(_) => None,
            },
            LltAnalysis::Simplicial { simp, .. } => Some(simp),
        }
    }
}

/// Stage-matrix factorisation and solves; see the module doc.
#[derive(Default)]
pub struct StageSolver {
    pat: Option<Pattern>,
    llt: Option<(LltAnalysis, MemBuffer)>,
    llt_vals: Vec<f64>,
    /// The direct assembly of a simplicial analysis (None: supernodal, or no
    /// ordering; faer then permutes at each factorisation).
    permuted: Option<Permuted>,
    /// Tests: factorise through faer's permuting path only.
    #[cfg(test)]
    permuting_only: bool,
    lu: Option<(SymbolicLu<usize>, MemBuffer)>,
    lu_num: NumericLu<usize, f64>,
    vals: Vec<f64>,
    mdiag: Vec<f64>,
    /// The mass matrix has off-diagonal entries (first order): the solve
    /// multiplies by M, not by its diagonal.
    full_mass: bool,
    work: Vec<f64>,
    /// The permuted right-hand side of a solve with an own analysis.
    permuted_rhs: Vec<f64>,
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
        self.permuted = None;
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
            for &(r, c) in &jac.idx {
                if r as usize >= m || c as usize >= m {
                    return Err(setup_err(&format!(
                        "Jacobian entry ({r}, {c}) lies outside the {m}×{m} matrix"
                    )));
                }
            }
            let (csc, slot) = compress(m, &jac.idx);
            let diag = (jac.idx.iter().enumerate())
                .filter(|(_, &(r, c))| r == c)
                .map(|(t, &(r, _))| (t, r as usize))
                .collect();
            self.mdiag = vec![0.0; m];
            self.work = vec![0.0; m];
            self.pat = Some(Pattern {
                key,
                csc,
                slot,
                diag,
            });
        }
        let pat = self.pat.as_ref().ok_or_else(|| setup_err("no pattern"))?;
        self.mdiag.iter_mut().for_each(|v| *v = 0.0);
        for &(t, r) in &pat.diag {
            self.mdiag[r] += jac.mass[t];
        }
        // a first-order mass matrix with off-diagonal entries (the
        // overdamped model's lubrication resistance): the solve multiplies
        // by all of it
        self.full_mass = !jac.second_order
            && (jac.idx.iter().zip(&jac.mass)).any(|(&(r, c), &v)| r != c && v != 0.0);
        if let Some(i) = self.mdiag.iter().position(|v| !(*v > 0.0 && v.is_finite())) {
            return Err(setup_err(&format!(
                "the Jacobian's mass on diagonal {i} is {:e}; it must be positive and finite",
                self.mdiag[i]
            )));
        }
        Ok(())
    }

    /// The Cholesky analysis of the current pattern (AMD, or the reused
    /// ordering), its workspace and, for a simplicial analysis with an
    /// ordering, the direct assembly (`Permuted`).
    fn analyse_llt(&mut self, m: usize) -> Result<(), LinError> {
        let Some(pat) = self.pat.as_ref() else {
            return Err(setup_err("no pattern"));
        };
        let par = Par::Seq;
        let analyse = |ordering: SymmetricOrdering<'_, usize>| {
            factorize_symbolic_cholesky(pat.csc.as_ref(), Side::Lower, ordering, Default::default())
                .map_err(|e| setup_err(&format!("Cholesky analysis failed ({e:?})")))
        };
        // reuse the last ordering while the factor stays within
        // HINT_MAX_GROWTH of the last fresh one (the symbolic analysis is
        // then ~4× cheaper than with AMD)
        let mut chosen = None;
        if let Some((fwd, inv)) = &self.order_hint {
            if self.hint_uses < HINT_MAX_USES && fwd.len() == m {
                let perm = PermRef::new_checked(fwd, inv, m);
                #[cfg(test)]
                let own = !self.permuting_only;
                #[cfg(not(test))]
                let own = true;
                let within = |len: usize| (len as f64) <= HINT_MAX_GROWTH * self.amd_len_val as f64;
                match own
                    .then(|| simplicial_analysis(pat, perm))
                    .transpose()?
                    .flatten()
                {
                    Some((simp, pm)) => {
                        if within(simp.len_val()) {
                            let (fwd, inv) = (fwd.clone(), inv.clone());
                            chosen = Some((LltAnalysis::Simplicial { simp, fwd, inv }, Some(pm)));
                        }
                    }
                    None => {
                        let s = analyse(SymmetricOrdering::Custom(perm))?;
                        if within(s.len_val()) {
                            chosen = Some((LltAnalysis::Faer(s), None));
                        }
                    }
                }
            }
        }
        let (sym, pm) = match chosen {
            Some(c) => {
                self.hint_uses += 1;
                self.reordered_analyses += 1;
                c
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
                (LltAnalysis::Faer(s), None)
            }
        };
        let (req, len_val) = match &sym {
            LltAnalysis::Faer(sym) => (
                StackReq::any_of(&[
                    sym.factorize_numeric_llt_scratch::<f64>(par, Default::default()),
                    sym.solve_in_place_scratch::<f64>(1, par),
                ]),
                sym.len_val(),
            ),
            LltAnalysis::Simplicial { simp, .. } => (
                simplicial::factorize_simplicial_numeric_llt_scratch::<usize, f64>(m),
                simp.len_val(),
            ),
        };
        let buf = MemBuffer::try_new(req)
            .map_err(|_| setup_err("out of memory for the Cholesky workspace"))?;
        self.permuted = match (&sym, pm) {
            (LltAnalysis::Simplicial { .. }, pm) => pm,
            (LltAnalysis::Faer(s), _) => match (s.raw(), s.perm()) {
                (SymbolicCholeskyRaw::Simplicial(_), Some(perm)) => Some(permuted(pat, perm)?),
                _ => None,
            },
        };
        #[cfg(test)]
        if self.permuting_only {
            self.permuted = None;
        }
        if matches!(sym, LltAnalysis::Simplicial { .. }) {
            self.permuted_rhs.resize(m, 0.0);
        }
        self.llt_vals = vec![0.0; len_val];
        self.llt = Some((sym, buf));
        Ok(())
    }

    /// Assemble A for `hg` = hγ and factorise it.
    pub fn factor(&mut self, jac: &Jacobian, hg: f64, kind: Factorization) -> Result<(), LinError> {
        self.current = None;
        self.prepare(jac)?;
        if kind == Factorization::Llt && self.llt.is_none() {
            self.analyse_llt(jac.m)?;
        }
        let Some(pat) = self.pat.as_ref() else {
            return Err(setup_err("no pattern"));
        };
        let hg2 = hg * hg;
        let value = |t: usize| -> f64 {
            if jac.second_order {
                jac.mass[t] - hg * jac.kv[t] - hg2 * jac.kx[t]
            } else {
                jac.mass[t] - hg * jac.kx[t]
            }
        };
        if let (Factorization::Llt, Some(pm), Some((sym, buf))) =
            (kind, self.permuted.as_mut(), self.llt.as_mut())
        {
            // the direct assembly: the same sums, in the same triplet order,
            // as the CSC assembly below followed by faer's permutation
            pm.vals.iter_mut().for_each(|v| *v = 0.0);
            let mut finite = true;
            for (t, &p) in pm.slot.iter().enumerate() {
                let v = value(t);
                if p == usize::MAX {
                    finite &= v.is_finite();
                } else {
                    pm.vals[p] += v;
                }
            }
            if !finite || pm.vals.iter().any(|v| !v.is_finite()) {
                return Err(setup_err("the stage matrix has a non-finite entry"));
            }
            let Some(simp) = sym.simplicial() else {
                return Err(setup_err("no simplicial analysis"));
            };
            let a = SparseColMatRef::new(pm.csc.as_ref(), &pm.vals);
            return match simplicial::factorize_simplicial_numeric_llt::<usize, f64>(
                &mut self.llt_vals,
                a,
                LltRegularization::default(),
                simp,
                MemStack::new(buf),
            ) {
                Ok(_) => {
                    self.current = Some((hg, kind));
                    Ok(())
                }
                // the only numeric failure is a non-positive pivot
                Err(_) => Err(LinError::NotPositiveDefinite),
            };
        }
        // A's values (sized here: the direct path above does not use them)
        self.vals.clear();
        self.vals.resize(pat.csc.row_idx().len(), 0.0);
        for (t, &p) in pat.slot.iter().enumerate() {
            self.vals[p] += value(t);
        }
        if self.vals.iter().any(|v| !v.is_finite()) {
            return Err(setup_err("the stage matrix has a non-finite entry"));
        }
        let a = SparseColMatRef::new(pat.csc.as_ref(), &self.vals);
        let par = Par::Seq;
        match kind {
            Factorization::Llt => {
                let Some((LltAnalysis::Faer(sym), buf)) = self.llt.as_mut() else {
                    return Err(setup_err("no Cholesky analysis for faer's permuting path"));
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
        } else if self.full_mass {
            self.work.iter_mut().for_each(|w| *w = 0.0);
            for (t, &(row, col)) in jac.idx.iter().enumerate() {
                self.work[row as usize] += jac.mass[t] * r[col as usize];
            }
        } else {
            for ((w, d), ri) in self.work.iter_mut().zip(&self.mdiag).zip(r) {
                *w = d * ri;
            }
        }
        match kind {
            Factorization::Llt => {
                match self.llt.as_mut() {
                    Some((LltAnalysis::Faer(sym), buf)) => {
                        let rhs = MatMut::from_column_major_slice_mut(&mut self.work[..], m, 1);
                        LltRef::new(sym, &self.llt_vals).solve_in_place_with_conj(
                            Conj::No,
                            rhs,
                            Par::Seq,
                            MemStack::new(buf),
                        );
                    }
                    Some((LltAnalysis::Simplicial { simp, fwd, inv }, buf)) => {
                        // faer's `LltRef` solve: permute, the simplicial
                        // solve, permute back
                        let x = &mut self.permuted_rhs;
                        for (xi, &f) in x.iter_mut().zip(fwd.iter()) {
                            *xi = self.work[f];
                        }
                        let xm = MatMut::from_column_major_slice_mut(&mut x[..], m, 1);
                        simplicial::SimplicialLltRef::new(simp, &self.llt_vals)
                            .solve_in_place_with_conj(Conj::No, xm, Par::Seq, MemStack::new(buf));
                        for (w, &i) in self.work.iter_mut().zip(inv.iter()) {
                            *w = x[i];
                        }
                    }
                    None => {}
                }
            }
            Factorization::Lu => {
                let rhs = MatMut::from_column_major_slice_mut(&mut self.work[..], m, 1);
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

/// The compressed-column pattern of the triplet positions `idx` of an m×m
/// matrix (rows sorted, duplicates merged: the pattern faer's
/// `try_new_from_indices` builds) and the value position of each triplet; by
/// a counting sort on the columns and a sort of each (short) column.
fn compress(m: usize, idx: &[(u32, u32)]) -> (SymbolicSparseColMat<usize>, Vec<usize>) {
    let mut start = vec![0usize; m + 1];
    for &(_, c) in idx {
        start[c as usize + 1] += 1;
    }
    for c in 0..m {
        start[c + 1] += start[c];
    }
    // (row, triplet) of each column, columns in order
    let mut fill = start.clone();
    let mut by_col = vec![(0u32, 0u32); idx.len()];
    for (t, &(r, c)) in idx.iter().enumerate() {
        by_col[fill[c as usize]] = (r, t as u32);
        fill[c as usize] += 1;
    }
    let mut col_ptr = Vec::with_capacity(m + 1);
    let mut row_idx = Vec::with_capacity(idx.len());
    let mut slot = vec![0usize; idx.len()];
    col_ptr.push(0);
    for c in 0..m {
        let col = &mut by_col[start[c]..start[c + 1]];
        col.sort_unstable();
        let mut last = None;
        for &(r, t) in col.iter() {
            if last != Some(r) {
                row_idx.push(r as usize);
                last = Some(r);
            }
            slot[t as usize] = row_idx.len() - 1;
        }
        col_ptr.push(row_idx.len());
    }
    let csc = SymbolicSparseColMat::<usize>::new_checked(m, m, col_ptr, None, row_idx);
    (csc, slot)
}

/// faer's Cholesky analysis with the ordering `perm` when it is simplicial
/// (`factorize_symbolic_cholesky` with `SymmetricOrdering::Custom`: the
/// permuted upper triangle, its elimination tree and column counts, the
/// flop ratio that decides simplicial against supernodal, the simplicial
/// structure), computed from the direct assembly's permuted matrix so that
/// the permutation is done once; `None` where faer would go supernodal.
fn simplicial_analysis(
    pat: &Pattern,
    perm: PermRef<'_, usize>,
) -> Result<Option<(SymbolicSimplicialCholesky<usize>, Permuted)>, LinError> {
    /// faer 0.24's `CHOLESKY_SUPERNODAL_RATIO_FACTOR` (private there).
    const SUPERNODAL_RATIO_FACTOR: f64 = 40.0;
    let pm = permuted(pat, perm)?;
    let m = pat.csc.ncols();
    let nnz = pm.csc.row_idx().len();
    let mut etree = vec![0isize; m];
    let mut counts = vec![0usize; m];
    let mut buf = MemBuffer::try_new(StackReq::any_of(&[
        simplicial::prefactorize_symbolic_cholesky_scratch::<usize>(m, nnz),
        simplicial::factorize_simplicial_symbolic_cholesky_scratch::<usize>(m),
    ]))
    .map_err(|_| setup_err("out of memory for the Cholesky analysis"))?;
    let tree = simplicial::prefactorize_symbolic_cholesky(
        &mut etree,
        &mut counts,
        pm.csc.as_ref(),
        MemStack::new(&mut buf),
    );
    let l_nnz: usize = counts.iter().sum();
    let (mut n_div, mut n_mult) = (0u128, 0u128);
    for &c in &counts {
        n_div += c as u128;
        n_mult += (c as u128 * (c as u128 + 1)) / 2;
    }
    let flops = n_div as f64 + n_mult as f64;
    if flops / l_nnz as f64 > SupernodalThreshold::AUTO.0 * SUPERNODAL_RATIO_FACTOR {
        return Ok(None);
    }
    let simp = simplicial::factorize_simplicial_symbolic_cholesky(
        pm.csc.as_ref(),
        tree,
        &counts,
        MemStack::new(&mut buf),
    )
    .map_err(|e| setup_err(&format!("Cholesky analysis failed ({e:?})")))?;
    Ok(Some((simp, pm)))
}

/// The direct assembly of P A Pᵀ (upper triangle, faer's entry order) for the
/// pattern `pat` and ordering `perm` (see [`Permuted`]): faer's permutation
/// rule applied once to the positions of A's values (written out: faer's
/// generic version on f64 positions cost as much as a numeric factorisation
/// here; the same entries in the same order, test
/// `direct_assembly_matches_the_permuting_path`).
fn permuted(pat: &Pattern, perm: PermRef<'_, usize>) -> Result<Permuted, LinError> {
    let m = pat.csc.ncols();
    let (col_ptr_a, row_a) = (pat.csc.col_ptr(), pat.csc.row_idx());
    let (_, inv) = perm.arrays();
    // faer's `permute_self_adjoint_to_unsorted` (lower triangle in, upper
    // out), on the positions: the lower entry (i, j) of A goes to column
    // max(p_i, p_j), row min(p_i, p_j) of P A Pᵀ, each column filled in
    // the order of A's columns and rows (faer's entry order)
    let mut col_ptr = vec![0usize; m + 1];
    for j in 0..m {
        let pj = inv[j];
        for &i in &row_a[col_ptr_a[j]..col_ptr_a[j + 1]] {
            if i >= j {
                col_ptr[pj.max(inv[i]) + 1] += 1;
            }
        }
    }
    for c in 0..m {
        col_ptr[c + 1] += col_ptr[c];
    }
    let used = col_ptr[m];
    let mut fill = col_ptr[..m].to_vec();
    let mut row_idx = vec![0usize; used];
    let mut dst = vec![usize::MAX; row_a.len()];
    for j in 0..m {
        let pj = inv[j];
        for (p, &i) in (col_ptr_a[j]..col_ptr_a[j + 1]).zip(&row_a[col_ptr_a[j]..col_ptr_a[j + 1]])
        {
            if i >= j {
                let pi = inv[i];
                let (col, row) = if pi <= pj { (pj, pi) } else { (pi, pj) };
                let at = fill[col];
                fill[col] += 1;
                row_idx[at] = row;
                dst[p] = at;
            }
        }
    }
    let csc = SymbolicSparseColMat::<usize>::new_unsorted_checked(m, m, col_ptr, None, row_idx);
    Ok(Permuted {
        csc,
        slot: pat.slot.iter().map(|&p| dst[p]).collect(),
        vals: vec![0.0; used],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    /// A particle-shaped stage Jacobian (the layout of
    /// `ParticleSystem::assemble_jacobian`): n particles, 2×2 blocks, random
    /// pairs with a stiffness block k n nᵀ (M − hγ Kx is SPD for Kx the
    /// negative of a sum of such Laplacian blocks), first or second order.
    fn jacobian(n: usize, pairs: usize, second_order: bool, rng: &mut Pcg64) -> Jacobian {
        let mut list: Vec<[u32; 2]> = (0..pairs)
            .map(|_| {
                let i = rng.random_range(0..n as u32);
                let j = (i + rng.random_range(1..n as u32)) % n as u32;
                [i.min(j), i.max(j)]
            })
            .collect();
        list.sort_unstable();
        list.dedup();
        let mut jac = Jacobian {
            second_order,
            m: 2 * n,
            pattern: 1,
            ..Default::default()
        };
        let mut diag = vec![[0.0f64; 4]; n];
        let mut off = Vec::new();
        for &[i, j] in &list {
            let a: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let k = rng.random_range(0.1..10.0);
            let (c, s) = (a.cos(), a.sin());
            let b = [k * c * c, k * c * s, k * c * s, k * s * s];
            for q in 0..4 {
                diag[i as usize][q] -= b[q];
                diag[j as usize][q] -= b[q];
            }
            off.push(b);
        }
        let push = |jac: &mut Jacobian, r: u32, c: u32, mass: f64, kx: f64, kv: f64| {
            jac.idx.push((r, c));
            jac.mass.push(mass);
            jac.kx.push(kx);
            jac.kv.push(kv);
        };
        for (i, d) in diag.iter().enumerate() {
            let zeta = rng.random_range(0.5..2.0);
            for (q, (a, b)) in [(0, 0), (0, 1), (1, 0), (1, 1)].into_iter().enumerate() {
                let m = if a == b { zeta } else { 0.0 };
                let kv = if a == b { -0.3 * zeta } else { 0.0 };
                push(&mut jac, 2 * i as u32 + a, 2 * i as u32 + b, m, d[q], kv);
            }
        }
        for (&[i, j], b) in list.iter().zip(&off) {
            for (r, c) in [(i, j), (j, i)] {
                for (q, (a, e)) in [(0, 0), (0, 1), (1, 0), (1, 1)].into_iter().enumerate() {
                    push(&mut jac, 2 * r + a, 2 * c + e, 0.0, -b[q], 0.0);
                }
            }
        }
        jac
    }

    /// `compress` builds faer's pattern (`try_new_from_indices`) and finds
    /// each triplet where a search of that pattern does, duplicates included.
    #[test]
    fn compress_matches_faers_pattern() {
        use faer::sparse::Pair;
        let mut rng = Pcg64::seed_from_u64(5);
        for n in [2, 7, 300] {
            let mut jac = jacobian(n, 2 * n, false, &mut rng);
            // duplicates and an unsorted tail
            for _ in 0..n {
                let t = rng.random_range(0..jac.idx.len());
                jac.idx.push(jac.idx[t]);
            }
            let m = jac.m;
            let (csc, slot) = compress(m, &jac.idx);
            let pairs: Vec<_> = jac
                .idx
                .iter()
                .map(|&(r, c)| Pair::new(r as usize, c as usize))
                .collect();
            let (faer, _) =
                SymbolicSparseColMat::<usize>::try_new_from_indices(m, m, &pairs).unwrap();
            assert_eq!(csc.col_ptr(), faer.col_ptr());
            assert_eq!(csc.row_idx(), faer.row_idx());
            for (t, &(r, c)) in jac.idx.iter().enumerate() {
                let (lo, hi) = (faer.col_ptr()[c as usize], faer.col_ptr()[c as usize + 1]);
                let p = lo + faer.row_idx()[lo..hi].binary_search(&(r as usize)).unwrap();
                assert_eq!(slot[t], p);
            }
        }
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// The direct assembly into faer's permuted matrix gives the factor and
    /// the solutions of faer's own permuting path bit for bit: fresh AMD
    /// analyses, reused orderings after a pattern change, first and second
    /// order, sparse and denser patterns.
    #[test]
    fn direct_assembly_matches_the_permuting_path() {
        let mut rng = Pcg64::seed_from_u64(17);
        let mut direct_used = 0;
        let mut own_used = 0;
        for case in 0..24 {
            let n = [3, 40, 400][case % 3];
            let pairs = n * [1, 3][(case / 3) % 2];
            let second = case % 4 >= 2;
            let mut jac = jacobian(n, pairs, second, &mut rng);
            let mut direct = StageSolver::default();
            let mut permuting = StageSolver {
                permuting_only: true,
                ..Default::default()
            };
            let dim = if second { 4 * n } else { 2 * n };
            let r: Vec<f64> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
            for round in 0..3 {
                let hg = rng.random_range(1e-3..1.0);
                if round == 2 {
                    // a new pattern id: the analysis reuses the ordering
                    jac.pattern += 1;
                }
                direct.factor(&jac, hg, Factorization::Llt).unwrap();
                permuting.factor(&jac, hg, Factorization::Llt).unwrap();
                direct_used += usize::from(direct.permuted.is_some());
                own_used += usize::from(matches!(
                    direct.llt,
                    Some((LltAnalysis::Simplicial { .. }, _))
                ));
                assert!(permuting.permuted.is_none());
                assert_eq!(
                    bits(&direct.llt_vals),
                    bits(&permuting.llt_vals),
                    "case {case}"
                );
                let (mut u1, mut u2) = (vec![0.0; r.len()], vec![0.0; r.len()]);
                direct.solve(&jac, &r, &mut u1);
                permuting.solve(&jac, &r, &mut u2);
                assert_eq!(bits(&u1), bits(&u2), "case {case} round {round}");
                assert!(u1.iter().all(|v| v.is_finite()));
            }
        }
        // the comparison is not vacuous: most analyses are simplicial with
        // an ordering (a supernodal one falls back to faer's path)
        assert!(
            direct_used >= 36,
            "direct path used {direct_used} of 72 times"
        );
        // and the reused orderings of round 2 were analysed by
        // `simplicial_analysis`, not by faer's permuting analysis
        assert!(own_used >= 12, "own analysis used {own_used} of 24 times");
    }
}
