//! Lubrication in the overdamped model as a pair resistance
//! (`lubrication.overdamped = "resistance"`; docs/DESIGN.md §2,
//! "Lubrication in the overdamped model").
//!
//! The overdamped limit of the paper's m r'' = ΣF − ζ r' + F_lub + noise,
//! with the lubrication of each pair F_lub,i = c(d) n nᵀ (v_j − v_i) and the
//! Brownian force of the Stokes drag alone (as the paper draws it), is
//!
//!   Z(x) x' = ΣF(x) + sqrt(2 k_B T ζ) ξ,
//!   Z = diag(ζ_i) ⊗ I₂ + Σ_lubricated pairs c(d) n nᵀ ⊗ [[1, −1], [−1, 1]],
//!
//! with c(d) the lubrication law's coefficient, continued into the first
//! d_min of overlap by a ramp to 0 (`Lubrication::resistance`).
//! Z is symmetric positive definite. [`Resistance::apply`] turns the
//! velocities without lubrication, u = ΣF/ζ (+ the noise's ΔW/h), into
//! x' = Z⁻¹ D u (D = diag(ζ)): a particle in no lubricated pair keeps its
//! value bit for bit; each connected group of lubricated pairs is solved as
//! one dense Cholesky system (faer), in ascending particle order, so the
//! result is the same on any thread count.

use crate::forces::{Lubrication, PairConst};
use crate::neighbors::pairlist::{PairList, SHORT};
use crate::system::SimBox;

/// Counters of the resistance solves (`summary.json`'s solver details).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ResistanceStats {
    /// Solves that met at least one lubricated pair: evaluations, and the
    /// kicks of the split noise and of the divergence guard.
    pub coupled_solves: u64,
    /// Most lubricated pairs at one evaluation.
    pub pairs_max: usize,
    /// Most particles in one coupled group.
    pub group_max: usize,
}

/// Where a lubricated pair's resistance enters the implicit solvers' mass
/// matrix ([`Resistance::add_mass`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MassPlace {
    /// W's pattern holds both off-diagonal blocks (the offset of their
    /// eight entries, ij then ji): c n nᵀ on both diagonal blocks, −c n nᵀ
    /// on both off-diagonal ones, Z exactly.
    Exact(usize),
    /// The pair's stiffness sits on the diagonal blocks alone: lumped
    /// ([[−2K, 0], [0, −2K]]), or, in a subset Jacobian, on the one end
    /// inside the subset (the partner's position frozen): c (1 + ζ_i/ζ_j)
    /// n nᵀ onto i's block and c (1 + ζ_j/ζ_i) n nᵀ onto j's, which hold
    /// the relative normal friction of an isolated pair exactly
    /// (ṙ_n (1 + c (1/ζ_i + 1/ζ_j)) = (F/ζ)_rel,n), and so −K/(ζ_i + 2c)
    /// along n for i against a frozen, equal partner, as the group solve
    /// gives it.
    Relative,
    /// The pair is not in W: c ζ_j/(ζ_j + c) n nᵀ onto i's block and
    /// c ζ_i/(ζ_i + c) n nᵀ onto j's, the inverse of each particle's own
    /// normal mobility with its partner free (the Schur complement of an
    /// isolated pair), which is how the stiff pairs W holds see it.
    Mobility,
}

/// One lubricated pair at the positions of an evaluation.
#[derive(Clone, Copy, Debug)]
struct Active {
    i: u32,
    j: u32,
    /// c(d), kg/s.
    c: f64,
    /// Unit normal from i to j.
    n: [f64; 2],
}

/// The lubrication law and the scratch of the solves.
#[derive(Debug)]
pub struct Resistance {
    law: Lubrication,
    active: Vec<Active>,
    /// Union–find parent of each particle (itself when untouched).
    parent: Vec<u32>,
    /// Particles touched by a lubricated pair this evaluation.
    touched: Vec<u32>,
    /// Position of a touched particle in its group.
    local: Vec<u32>,
    /// Scratch of `apply_to` and `solve_active`, kept between calls.
    extra: Vec<u32>,
    found: Vec<(u32, Active)>,
    stack: Vec<u32>,
    keyed: Vec<(u32, u32)>,
    by_group: Vec<(u32, usize)>,
    dense: Dense,
    pub stats: ResistanceStats,
}

impl Resistance {
    pub fn new(law: Lubrication, n: usize) -> Self {
        Resistance {
            law,
            active: Vec::new(),
            parent: (0..n as u32).collect(),
            touched: Vec::new(),
            local: vec![0; n],
            extra: Vec::new(),
            found: Vec::new(),
            stack: Vec::new(),
            keyed: Vec::new(),
            by_group: Vec::new(),
            dense: Dense::default(),
            stats: ResistanceStats::default(),
        }
    }

    fn find(&mut self, mut a: u32) -> u32 {
        while self.parent[a as usize] != a {
            let p = self.parent[a as usize];
            self.parent[a as usize] = self.parent[p as usize];
            a = p;
        }
        a
    }

    /// u ← Z(x)⁻¹ D u over the short-range pairs of `pairs` (their
    /// constants `consts`): `u` holds velocities (or displacements) without
    /// lubrication, ζ_i u_i the forces that drive them.
    pub fn apply(
        &mut self,
        bbox: &SimBox,
        pairs: &PairList,
        consts: &[PairConst],
        x: &[[f64; 2]],
        zeta: &[f64],
        u: &mut [[f64; 2]],
    ) {
        self.active.clear();
        for &k in &pairs.short {
            let k = k as usize;
            let [i, j] = pairs.pairs[k];
            if let Some((c, n)) = self.coefficient(bbox, consts, k, x, i, j) {
                self.active.push(Active { i, j, c, n });
            }
        }
        self.solve_active(zeta, u);
    }

    /// The velocities `u` of `parts` (ascending; a partial evaluation)
    /// through the resistance, the rest of their groups included: for the
    /// particles outside `parts` that a chain of lubricated short-range
    /// pairs at `x` joins to one of them (`extra`, ascending; `mark`, one
    /// flag per particle, all false on entry and on return),
    /// `forces_of(extra, u)` must put their values without lubrication into
    /// `u` before the groups are solved; their count is returned. Each group is the full
    /// evaluation's, its pairs in the same order, so its values are the
    /// same bits.
    #[allow(clippy::too_many_arguments)]
    pub fn apply_to(
        &mut self,
        bbox: &SimBox,
        pairs: &PairList,
        consts: &[PairConst],
        x: &[[f64; 2]],
        zeta: &[f64],
        parts: &[u32],
        mark: &mut [bool],
        u: &mut [[f64; 2]],
        forces_of: impl FnOnce(&[u32], &mut [[f64; 2]]),
    ) -> usize {
        for &p in parts {
            mark[p as usize] = true;
        }
        let mut extra = std::mem::take(&mut self.extra);
        let mut found = std::mem::take(&mut self.found);
        let mut stack = std::mem::take(&mut self.stack);
        extra.clear();
        found.clear();
        stack.clear();
        stack.extend_from_slice(parts);
        while let Some(p) = stack.pop() {
            for &e in pairs.incident(p as usize) {
                let k = (e >> 1) as usize;
                if pairs.flags[k] & SHORT == 0 {
                    continue;
                }
                let [i, j] = pairs.pairs[k];
                let other = if i == p { j } else { i };
                // a pair inside the set is met from both ends: kept from
                // its first particle's side only
                if mark[other as usize] && i != p {
                    continue;
                }
                let Some((c, n)) = self.coefficient(bbox, consts, k, x, i, j) else {
                    continue;
                };
                found.push((k as u32, Active { i, j, c, n }));
                if !mark[other as usize] {
                    mark[other as usize] = true;
                    extra.push(other);
                    stack.push(other);
                }
            }
        }
        for &p in parts.iter().chain(&extra) {
            mark[p as usize] = false;
        }
        extra.sort_unstable();
        if !extra.is_empty() {
            forces_of(&extra, u);
        }
        found.sort_unstable_by_key(|f| f.0);
        found.dedup_by_key(|f| f.0);
        self.active.clear();
        self.active.extend(found.iter().map(|f| f.1));
        self.solve_active(zeta, u);
        let count = extra.len();
        (self.extra, self.found, self.stack) = (extra, found, stack);
        count
    }

    /// c and the unit normal of short-range pair `k` (particles `i`, `j`)
    /// at `x`, where it is lubricated.
    #[inline]
    fn coefficient(
        &self,
        bbox: &SimBox,
        consts: &[PairConst],
        k: usize,
        x: &[[f64; 2]],
        i: u32,
        j: u32,
    ) -> Option<(f64, [f64; 2])> {
        let r = bbox.delta(x[i as usize], x[j as usize]);
        let l2 = r[0] * r[0] + r[1] * r[1];
        let pc = &consts[k];
        // beyond the range (c = 0 there, gap ≥ d_lub): no root needed
        let reach = pc.rsum + pc.lubrication.range;
        if l2 >= reach * reach || l2 == 0.0 {
            return None;
        }
        let l = l2.sqrt();
        let c = self.law.resistance(&pc.lubrication, l - pc.rsum);
        (c > 0.0).then_some((c, [r[0] / l, r[1] / l]))
    }

    /// The groups of the lubricated pairs in `self.active` (in ascending
    /// pair order) solved.
    fn solve_active(&mut self, zeta: &[f64], u: &mut [[f64; 2]]) {
        if self.active.is_empty() {
            return;
        }
        self.stats.coupled_solves += 1;
        self.stats.pairs_max = self.stats.pairs_max.max(self.active.len());
        // groups: union–find over the lubricated pairs
        self.touched.clear();
        for q in 0..self.active.len() {
            let Active { i, j, .. } = self.active[q];
            self.touched.extend([i, j]);
            let (a, b) = (self.find(i), self.find(j));
            if a != b {
                // the smaller id roots the group: independent of pair order
                let (lo, hi) = if a < b { (a, b) } else { (b, a) };
                self.parent[hi as usize] = lo;
            }
        }
        self.touched.sort_unstable();
        self.touched.dedup();
        let mut keyed = std::mem::take(&mut self.keyed);
        keyed.clear();
        for q in 0..self.touched.len() {
            let p = self.touched[q];
            keyed.push((self.find(p), p));
        }
        keyed.sort_unstable();
        // each pair's group: the root of its first particle
        let mut by_group = std::mem::take(&mut self.by_group);
        by_group.clear();
        for q in 0..self.active.len() {
            let root = self.find(self.active[q].i);
            by_group.push((root, q));
        }
        by_group.sort_unstable();
        let (mut g0, mut p0) = (0, 0);
        while g0 < keyed.len() {
            let root = keyed[g0].0;
            let mut g1 = g0;
            while g1 < keyed.len() && keyed[g1].0 == root {
                self.local[keyed[g1].1 as usize] = (g1 - g0) as u32;
                g1 += 1;
            }
            let mut p1 = p0;
            while p1 < by_group.len() && by_group[p1].0 == root {
                p1 += 1;
            }
            self.solve_group(&keyed[g0..g1], &by_group[p0..p1], zeta, u);
            self.stats.group_max = self.stats.group_max.max(g1 - g0);
            (g0, p0) = (g1, p1);
        }
        for &p in &self.touched {
            self.parent[p as usize] = p;
        }
        (self.keyed, self.by_group) = (keyed, by_group);
    }

    /// The resistance in the implicit solvers' mass matrix, W = M − hγK
    /// (`dynamics/jacobian.rs`), over the short-range pairs `cand`
    /// (ascending), each particle's 2×2 block at `4 slot(i)` of `mass`
    /// (row-major; `None`: not in the matrix), each lubricated pair at `x`
    /// as `place(k)` says ([`MassPlace`]). Any symmetric positive definite
    /// M gives a W-method of the scheme's order: the solve multiplies by
    /// the same M.
    #[allow(clippy::too_many_arguments)]
    pub fn add_mass(
        &self,
        bbox: &SimBox,
        pairs: &PairList,
        consts: &[PairConst],
        cand: &[u32],
        x: &[[f64; 2]],
        zeta: &[f64],
        slot: impl Fn(usize) -> Option<usize>,
        place: impl Fn(usize) -> MassPlace,
        mass: &mut [f64],
    ) {
        for &k in cand {
            let k = k as usize;
            let [i, j] = pairs.pairs[k];
            let Some((c, n)) = self.coefficient(bbox, consts, k, x, i, j) else {
                continue;
            };
            let (i, j) = (i as usize, j as usize);
            let nn = [n[0] * n[0], n[0] * n[1], n[1] * n[0], n[1] * n[1]];
            let (ai, aj) = match (place(k), slot(i), slot(j)) {
                (MassPlace::Exact(off), Some(si), Some(sj)) => {
                    for e in 0..4 {
                        mass[4 * si + e] += c * nn[e];
                        mass[4 * sj + e] += c * nn[e];
                        mass[off + e] = -c * nn[e];
                        mass[off + 4 + e] = -c * nn[e];
                    }
                    continue;
                }
                (MassPlace::Relative, _, _) => {
                    (c * (1.0 + zeta[i] / zeta[j]), c * (1.0 + zeta[j] / zeta[i]))
                }
                _ => (c * zeta[j] / (zeta[j] + c), c * zeta[i] / (zeta[i] + c)),
            };
            for (end, a) in [(i, ai), (j, aj)] {
                if let Some(s) = slot(end) {
                    for e in 0..4 {
                        mass[4 * s + e] += a * nn[e];
                    }
                }
            }
        }
    }

    /// One group: its members (root, id) ascending and its pairs.
    fn solve_group(
        &mut self,
        members: &[(u32, u32)],
        group_pairs: &[(u32, usize)],
        zeta: &[f64],
        u: &mut [[f64; 2]],
    ) {
        use faer::linalg::cholesky::llt;
        let m = 2 * members.len();
        let d = &mut self.dense;
        d.z.clear();
        d.z.resize(m * m, 0.0);
        d.b.clear();
        d.b.resize(m, 0.0);
        // column-major m × m
        let at = |r: usize, c: usize| r + m * c;
        for (a, &(_, p)) in members.iter().enumerate() {
            let p = p as usize;
            d.z[at(2 * a, 2 * a)] = zeta[p];
            d.z[at(2 * a + 1, 2 * a + 1)] = zeta[p];
            d.b[2 * a] = zeta[p] * u[p][0];
            d.b[2 * a + 1] = zeta[p] * u[p][1];
        }
        for &(_, q) in group_pairs {
            let Active { i, j, c, n } = self.active[q];
            let (a, bb) = (
                2 * self.local[i as usize] as usize,
                2 * self.local[j as usize] as usize,
            );
            for r in 0..2 {
                for s in 0..2 {
                    let v = c * n[r] * n[s];
                    d.z[at(a + r, a + s)] += v;
                    d.z[at(bb + r, bb + s)] += v;
                    d.z[at(a + r, bb + s)] -= v;
                    d.z[at(bb + r, a + s)] -= v;
                }
            }
        }
        if d.scratch_dim < m {
            let req = llt::factor::cholesky_in_place_scratch::<f64>(
                m,
                faer::Par::Seq,
                Default::default(),
            );
            d.mem = faer::dyn_stack::MemBuffer::new(req);
            d.scratch_dim = m;
        }
        // SPD by construction (diag(ζ) > 0 plus positive semidefinite pair
        // terms); faer's in-place LLᵀ of the lower triangle. Only a
        // non-finite state makes it fail: the group's values are then NaN,
        // which the solvers' non-finite check reports
        let mut zm = faer::MatMut::from_column_major_slice_mut(&mut d.z, m, m);
        let stack = faer::dyn_stack::MemStack::new(&mut d.mem);
        let ok = llt::factor::cholesky_in_place(
            zm.as_mut(),
            Default::default(),
            faer::Par::Seq,
            stack,
            Default::default(),
        )
        .is_ok();
        if ok {
            let rhs = faer::MatMut::from_column_major_slice_mut(&mut d.b, m, 1);
            llt::solve::solve_in_place_with_conj(
                zm.as_ref(),
                faer::Conj::No,
                rhs,
                faer::Par::Seq,
                faer::dyn_stack::MemStack::new(&mut []),
            );
        } else {
            d.b.iter_mut().for_each(|v| *v = f64::NAN);
        }
        for (a, &(_, p)) in members.iter().enumerate() {
            u[p as usize] = [d.b[2 * a], d.b[2 * a + 1]];
        }
    }
}

/// Buffers of the dense group solves.
struct Dense {
    z: Vec<f64>,
    b: Vec<f64>,
    mem: faer::dyn_stack::MemBuffer,
    /// The largest dimension `mem` holds the factorisation's scratch for.
    scratch_dim: usize,
}

impl Default for Dense {
    fn default() -> Self {
        Dense {
            z: Vec::new(),
            b: Vec::new(),
            mem: faer::dyn_stack::MemBuffer::new(faer::dyn_stack::StackReq::EMPTY),
            scratch_dim: 0,
        }
    }
}

impl std::fmt::Debug for Dense {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Dense")
            .field("scratch_dim", &self.scratch_dim)
            .finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forces::lubrication::water_law;
    use crate::forces::{Pair, PairLaw};
    use crate::system::{Boundary, Particles};

    /// Particles of radius 100 nm at `x`, every pair short-range.
    fn setup(x: &[[f64; 2]]) -> (Particles, SimBox, PairList, Vec<PairConst>) {
        let n = x.len();
        let p = Particles::new(vec![1e-7; n], vec![0; n], 1250.0, 1e-3);
        let bbox = SimBox::new(1e-5, Boundary::Periodic);
        let mut all = Vec::new();
        for i in 0..n as u32 {
            for j in i + 1..n as u32 {
                all.push([i, j]);
            }
        }
        let pl = PairList::from_sets(n, &[], &all);
        let l = water_law();
        let consts = pl
            .pairs
            .iter()
            .map(|&[i, j]| {
                let pair = Pair::of(&p, i as usize, j as usize);
                PairConst {
                    rsum: pair.rsum(),
                    lubrication: l.consts(&pair),
                    ..PairConst::default()
                }
            })
            .collect();
        (p, bbox, pl, consts)
    }

    #[test]
    fn an_isolated_pair_moves_as_its_resistance_says() {
        // two 100 nm particles 10 nm apart on x, pulled together by ±F:
        // relative normal velocity F (2/ζ) / (1 + 2c/ζ), c = 6πμ R_ij²/d;
        // the tangential motion is free
        let d = 1e-8;
        let x = [[1e-6, 1e-6], [1e-6 + 2e-7 + d, 1e-6]];
        let (p, bbox, pl, consts) = setup(&x);
        let zeta = &p.zeta;
        let f = 1e-9;
        let mut u = [[f / zeta[0], 3e-3], [-f / zeta[1], 0.0]];
        let mut r = Resistance::new(water_law(), 2);
        r.apply(&bbox, &pl, &consts, &x, zeta, &mut u);
        let c = 6.0 * std::f64::consts::PI * 1e-3 * 5e-8 * 5e-8 / d;
        let want = 2.0 * f / zeta[0] / (1.0 + 2.0 * c / zeta[0]);
        let got = u[0][0] - u[1][0];
        assert!((got - want).abs() <= 1e-12 * want, "{got} against {want}");
        // the common tangential mode is untouched: momentum of the pair
        assert!((u[0][1] + u[1][1] - 3e-3).abs() <= 1e-15);
        assert!((u[0][0] + u[1][0]).abs() <= 1e-12 * want);
        assert_eq!(r.stats.group_max, 2);
    }

    #[test]
    fn particles_out_of_range_keep_their_bits() {
        // one lubricated pair and a third particle beyond the range
        let x = [[1e-6, 1e-6], [1.21e-6, 1e-6], [2e-6, 2e-6]];
        let (p, bbox, pl, consts) = setup(&x);
        let u0 = [[0.1, 0.2], [0.3, -0.4], [1.0 / 3.0, 0.7]];
        let mut u = u0;
        let mut r = Resistance::new(water_law(), 3);
        r.apply(&bbox, &pl, &consts, &x, &p.zeta, &mut u);
        assert_eq!(u[2], u0[2]);
        assert_ne!(u[0], u0[0]);
        // and no pair in range: every bit kept
        let far = [[1e-6, 1e-6], [2e-6, 1e-6], [3e-6, 1e-6]];
        let mut u = u0;
        r.apply(&bbox, &pl, &consts, &far, &p.zeta, &mut u);
        assert_eq!(u, u0);
    }

    #[test]
    fn a_chain_solves_the_whole_resistance_matrix() {
        // three particles in a bent chain, gaps 5 and 20 nm: Z v = D u
        // checked by multiplying back
        let x = [[1e-6, 1e-6], [1.205e-6, 1e-6], [1.3e-6, 1.19e-6]];
        let (p, bbox, pl, consts) = setup(&x);
        let u0 = [[0.1, 0.2], [0.3, -0.4], [-0.2, 0.5]];
        let mut v = u0;
        let mut r = Resistance::new(water_law(), 3);
        r.apply(&bbox, &pl, &consts, &x, &p.zeta, &mut v);
        assert_eq!(r.stats.group_max, 3);
        let l = water_law();
        let mut zv = [[0.0; 2]; 3];
        for i in 0..3 {
            zv[i] = [p.zeta[i] * v[i][0], p.zeta[i] * v[i][1]];
        }
        for (k, &[i, j]) in pl.pairs.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let rr = bbox.delta(x[i], x[j]);
            let len = (rr[0] * rr[0] + rr[1] * rr[1]).sqrt();
            let c = l.resistance(&consts[k].lubrication, len - consts[k].rsum);
            let n = [rr[0] / len, rr[1] / len];
            let vn = (v[j][0] - v[i][0]) * n[0] + (v[j][1] - v[i][1]) * n[1];
            for a in 0..2 {
                zv[i][a] -= c * vn * n[a];
                zv[j][a] += c * vn * n[a];
            }
        }
        for i in 0..3 {
            for a in 0..2 {
                let want = p.zeta[i] * u0[i][a];
                assert!(
                    (zv[i][a] - want).abs() <= 1e-12 * p.zeta[i],
                    "particle {i}, component {a}: {} against {want}",
                    zv[i][a]
                );
            }
        }
    }
}
