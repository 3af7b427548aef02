//! The Jacobian of [`ParticleSystem`] (child module `jacobian` of
//! `dynamics`): its sparsity pattern over the pairs (kept while it still
//! contains every pair, see [`ParticleSystem::update_pairs`]) and the
//! assembly of the mass, stiffness and damping triplets from the pair
//! blocks of the force field.

use super::{MassPlace, ParticleSystem};
use crate::neighbors::pairlist::{JACOBIAN_SKIP, SHORT};
use crate::scene::DynamicsModel;
use crate::solvers::{Jacobian, JacobianKind};
use crate::system::as_points;
use std::time::Instant;

/// The share of the contact spring below which a short-range pair's
/// stiffness leaves it out of the stiff short-range W-matrix
/// (`ParticleSystem::jacobian_stiff_min`). A W-method keeps its order with
/// any matrix; a pair left out is integrated explicitly within the stage
/// equations, which is stable while h·k/ζ stays well below 1: at the paper's
/// 1 N/m spring, ζ = 6πηR = 1.9e-9 kg/s (R = 100 nm) and a macro step of
/// 1e-7 s (the default output interval), h·k/ζ ≤ 0.05 for the pairs left
/// out. On the paper scene to 10 µs this halves the W-matrix's pairs (about
/// 10 400 → 5 300: van der Waals pairs beyond a few nm of gap leave) and
/// made the default run 0.84× as long (median of 6 alternated runs, seeds 1
/// and 3; docs/DESIGN.md §17, "Stop 29").
pub const STIFF_PAIR_FRACTION: f64 = 1e-3;

/// The share of the contact spring below which a pair that became stiff
/// while the W-matrix's pattern lacks it is lumped onto its two particles'
/// diagonal blocks instead of changing the pattern
/// (`ParticleSystem::jacobian_lump_max`; docs/DESIGN.md §17, "Stop 33").
/// The pair's block [[−K, K], [K, −K]] is replaced by [[−2K, 0], [0, −2K]]:
/// the two particles' relative mode keeps its exact eigenvalue −2k/ζ in W,
/// and the common mode, which the pair does not move (eigenvalue 0), gets
/// −2k/ζ in W, where the W-method's stability function is 1 whatever W
/// holds (R(0, w) = 1). So an isolated lumped pair is as stable as one in
/// the pattern, where a pair left out of W would be explicit (ROS34PW2's
/// explicit interval ends at hλ ≈ −2). The order is kept (a W-method). The
/// limit, 5e-2 N/m at the paper's spring (van der Waals pairs from a gap of
/// ≈ 1.5 nm on), keeps contacts out of the lumping: lumping a cluster's
/// contacts too changed the film (one seed to 10 µs: IOF 0.42 against 0.57).
/// On the paper scene to 10 µs it takes the macro W's symbolic analyses
/// from 229 to 80 (`solver.details.macro_pattern_analyses`).
pub const LUMPED_PAIR_FRACTION: f64 = 5e-2;

/// The largest h·k·(1/ζ_i + 1/ζ_j) of a lumped pair, h the macro step the
/// solver announced (`OdeSystem::begin_interval`). The lumped W is exact
/// for the relative mode of an isolated pair, but where one particle is held
/// by a stiff cluster the pair's mode has half that eigenvalue, and W twice
/// it: ROS34PW2's R(z, 2z) is −0.30 at z = −5 against e^z = 0.007, an error
/// the estimate then refines. Below this bound the relative mode's z is at
/// least −2.5 there (R(−2.5, −5) = −0.04 against e^z = 0.08), and an isolated
/// pair's is at least −5 (R(−5, −5) = −0.11, the method's own); at the default output interval
/// (h ≤ 1e-7 s) it is about [`LUMPED_PAIR_FRACTION`]'s limit, and it takes
/// the lumping back as the film's macro steps grow (mono 100 nm to 1 ms,
/// seed 4: 1 230 macro steps, against 1 522 without the bound and 1 260
/// before the lumping).
pub const LUMPED_PAIR_H_LAMBDA: f64 = 5.0;

/// The slot of a pair lumped onto the diagonal (see [`LUMPED_PAIR_FRACTION`]).
const LUMPED: u32 = u32::MAX;

/// Whether a stiffness block has an entry above `k_min` (always, without
/// a threshold).
fn stiff(b: &crate::forces::PairBlocks, k_min: Option<f64>) -> bool {
    k_min.is_none_or(|k| b.k.iter().any(|v| v.abs() > k))
}

impl ParticleSystem {
    /// Settle the Jacobian pattern for the current pairs (see
    /// [`ParticleSystem::update_pairs`]); returns whether it changed.
    pub fn settle_jacobian_pattern(&mut self) -> bool {
        self.settle_pattern(false)
    }

    /// `settle_jacobian_pattern`; `blocks_current`: `self.blocks` hold the
    /// current pairs' stiffness blocks, so that the stiff W-matrix can be
    /// sorted out (`jacobian_stiff_min`).
    fn settle_pattern(&mut self, blocks_current: bool) -> bool {
        let Some(keep) = self.jac_pending.take() else {
            return false;
        };
        // `neighbors = "cutoff" | "all"`: the pairs flagged JACOBIAN_SKIP
        // are left out of the pattern (docs/DESIGN.md §15); with
        // `solver.jacobian = "short-range"` also every pair that is not a
        // short-range pair (§17)
        // with `jacobian_stiff_min`, also the short-range pairs that are not
        // stiff at this state
        let short_only = self.jacobian_short_range_only;
        let k_min = self
            .jacobian_stiff_min
            .filter(|_| short_only && blocks_current);
        let blocks = &self.blocks;
        self.jac_kept = (short_only || self.pairs.has_jacobian_skips()).then(|| {
            (0..self.pairs.len() as u32)
                .filter(|&k| {
                    let f = self.pairs.flags[k as usize];
                    f & JACOBIAN_SKIP == 0
                        && (!short_only || f & SHORT != 0)
                        && blocks.get(k as usize).is_none_or(|b| stiff(b, k_min))
                })
                .collect()
        });
        let kept_pairs: Vec<[u32; 2]>;
        let pairs = match &self.jac_kept {
            None => &self.pairs.pairs,
            Some(kept) => {
                kept_pairs = kept.iter().map(|&k| self.pairs.pairs[k as usize]).collect();
                &kept_pairs
            }
        };
        // a stiff pair the pattern lacks is lumped onto the diagonal while
        // its stiffness stays below `jacobian_lump_max` (only where the
        // stiff pairs are sorted out at this state)
        let lump_max = self.jacobian_lump_max.filter(|_| k_min.is_some());
        let (kept_idx, zeta, all) = (&self.jac_kept, &self.particles.zeta, &self.pairs.pairs);
        let lumpable = |m: usize| {
            let (Some(lim), Some(h)) = (lump_max, self.interval) else {
                return false;
            };
            let k = kept_idx.as_ref().map_or(m, |kept| kept[m] as usize);
            blocks.get(k).is_some_and(|b| {
                let largest = b.k.iter().fold(0.0f64, |a, v| a.max(v.abs()));
                let [i, j] = all[k];
                let rate = largest * (1.0 / zeta[i as usize] + 1.0 / zeta[j as usize]);
                largest <= lim && h * rate <= LUMPED_PAIR_H_LAMBDA
            })
        };
        let kept = keep
            && !self.jac_pairs.is_empty()
            && map_into(
                &self.jac_pairs,
                pairs,
                lumpable,
                &mut self.jac_slot,
                &mut self.jac_absent,
            );
        if !kept {
            let union = if keep {
                merge_union(&self.jac_pairs, pairs)
            } else {
                Vec::new()
            };
            self.jac_pairs = if keep && union.len() * 4 <= pairs.len() * 5 {
                union
            } else {
                pairs.clone()
            };
            let ok = map_into(
                &self.jac_pairs,
                pairs,
                |_| false,
                &mut self.jac_slot,
                &mut self.jac_absent,
            );
            debug_assert!(ok, "a pattern built from the pairs contains them");
            self.jac_pattern += 1;
        }
        !kept
    }

    /// The Jacobian at state `y` into `jac` (its pattern rebuilt when
    /// [`ParticleSystem::jac_pattern`] changed); `OdeSystem::jacobian`.
    pub(super) fn assemble_jacobian(
        &mut self,
        y: &[f64],
        kind: JacobianKind,
        jac: &mut Jacobian,
    ) -> bool {
        let start = Instant::now();
        let n = self.n();
        let x = as_points(&y[..2 * n]);
        let v = match self.model {
            DynamicsModel::Inertial => Some(as_points(&y[2 * n..])),
            DynamicsModel::Overdamped => None,
        };
        // only the blocks the assembly reads: with `solver.jacobian =
        // "short-range" | "stiff-short-range"` the short-range pairs while
        // the pattern is to be settled, and the kept pairs once it is (the
        // other pairs' blocks are never read; the same bits either way)
        let psd = kind == JacobianKind::SpdApprox;
        let from_kept = self.jac_kept.is_some() && self.jac_pending.is_none();
        // (with the helper thread: half of the blocks there, the same bits)
        if !(self.jacobian_short_range_only && v.is_none() && self.split_blocks(x, psd, from_kept))
        {
            let only = match (&self.jac_kept, self.jac_pending.is_some()) {
                _ if !self.jacobian_short_range_only => None,
                (Some(kept), false) => Some(kept.as_slice()),
                _ => Some(self.pairs.short.as_slice()),
            };
            self.forces.pair_blocks(
                &self.particles,
                &self.bbox,
                &self.pairs,
                x,
                v,
                psd,
                only,
                &mut self.blocks,
            );
        }
        self.settle_pattern(true);
        let np = self.jac_pairs.len();
        let nt = 4 * n + 8 * np;
        let p = &self.particles;
        if jac.pattern != self.jac_pattern || jac.idx.len() != nt || jac.m != 2 * n {
            jac.idx.clear();
            for i in 0..n as u32 {
                for (a, b) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    jac.idx.push((2 * i + a, 2 * i + b));
                }
            }
            for &[i, j] in &self.jac_pairs {
                for (a, b) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    jac.idx.push((2 * i + a, 2 * j + b));
                }
                for (a, b) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    jac.idx.push((2 * j + a, 2 * i + b));
                }
            }
            jac.pattern = self.jac_pattern;
            jac.m = 2 * n;
            jac.mass.clear();
            jac.mass.resize(nt, 0.0);
            jac.kx.clear();
            jac.kx.resize(nt, 0.0);
            jac.kv.clear();
            jac.kv.resize(nt, 0.0);
        }
        jac.second_order = self.model == DynamicsModel::Inertial;
        // diagonal blocks: mass, drag; the pair blocks are subtracted below
        for i in 0..n {
            let m = match self.model {
                DynamicsModel::Inertial => p.mass[i],
                DynamicsModel::Overdamped => p.zeta[i],
            };
            let drag = if self.model == DynamicsModel::Inertial && self.forces.drag {
                -p.zeta[i]
            } else {
                0.0
            };
            jac.mass[4 * i..4 * i + 4].copy_from_slice(&[m, 0.0, 0.0, m]);
            jac.kx[4 * i..4 * i + 4].copy_from_slice(&[0.0; 4]);
            jac.kv[4 * i..4 * i + 4].copy_from_slice(&[drag, 0.0, 0.0, drag]);
        }
        if let Some(res) = &self.resistance {
            // the lubrication resistance: exact on the pairs W holds,
            // lumped on the others (`Resistance::add_mass`)
            jac.mass[4 * n..].iter_mut().for_each(|v| *v = 0.0);
            let count = self.jac_kept.as_ref().map_or(self.pairs.len(), Vec::len);
            let mut place = vec![MassPlace::Mobility; self.pairs.len()];
            for m in 0..count {
                let k = self.jac_kept.as_ref().map_or(m, |kept| kept[m] as usize);
                place[k] = match self.jac_slot[m] {
                    LUMPED => MassPlace::Relative,
                    s => MassPlace::Exact(4 * n + 8 * s as usize),
                };
            }
            res.add_mass(
                &self.bbox,
                &self.pairs,
                &self.consts,
                &self.pairs.short,
                x,
                &p.zeta,
                Some,
                |k| place[k],
                &mut jac.mass,
            );
        }
        for &slot in &self.jac_absent {
            let off = 4 * n + 8 * slot as usize;
            jac.kx[off..off + 8].copy_from_slice(&[0.0; 8]);
            jac.kv[off..off + 8].copy_from_slice(&[0.0; 8]);
        }
        let count = self.jac_kept.as_ref().map_or(self.pairs.len(), Vec::len);
        for m in 0..count {
            let k = self.jac_kept.as_ref().map_or(m, |kept| kept[m] as usize);
            let [i, j] = self.pairs.pairs[k];
            let b = &self.blocks[k];
            let (i, j) = (i as usize, j as usize);
            if self.jac_slot[m] == LUMPED {
                // [[−2K, 0], [0, −2K]] in place of [[−K, K], [K, −K]]
                for e in 0..4 {
                    jac.kx[4 * i + e] -= 2.0 * b.k[e];
                    jac.kx[4 * j + e] -= 2.0 * b.k[e];
                    jac.kv[4 * i + e] -= 2.0 * b.d[e];
                    jac.kv[4 * j + e] -= 2.0 * b.d[e];
                }
                continue;
            }
            let off = 4 * n + 8 * self.jac_slot[m] as usize;
            for e in 0..4 {
                // ∂F_i/∂x_j = K, ∂F_j/∂x_i = K, ∂F_i/∂x_i = ∂F_j/∂x_j = −K
                jac.kx[off + e] = b.k[e];
                jac.kx[off + 4 + e] = b.k[e];
                jac.kx[4 * i + e] -= b.k[e];
                jac.kx[4 * j + e] -= b.k[e];
                jac.kv[off + e] = b.d[e];
                jac.kv[off + 4 + e] = b.d[e];
                jac.kv[4 * i + e] -= b.d[e];
                jac.kv[4 * j + e] -= b.d[e];
            }
        }
        self.timing.jacobian += start.elapsed();
        true
    }
}

impl ParticleSystem {
    /// The Jacobian at state `y` of the prepared subset's particles alone
    /// (`OdeSystem::prepare_subset`, both coordinates of each; otherwise
    /// false): the principal submatrix of [`ParticleSystem::assemble_jacobian`]'s
    /// at the same state, the particles renumbered in ascending order.
    /// Triplets: the diagonal blocks, then both blocks of each Jacobian pair
    /// with both ends in the subset, in pair order. Only the pairs incident
    /// to the subset are evaluated, and each diagonal block sums them in
    /// pair order as the full assembly does, so the values are those of the
    /// full Jacobian bit for bit (test `subset_jacobian_is_the_principal_submatrix`).
    /// `jac.pattern` is the caller's to set.
    pub(super) fn assemble_jacobian_subset(
        &mut self,
        y: &[f64],
        kind: JacobianKind,
        jac: &mut Jacobian,
    ) -> bool {
        let Some(mut sub) = self.subset.take() else {
            return false;
        };
        if sub.pattern != self.pattern || !sub.whole || self.model != DynamicsModel::Overdamped {
            self.subset = Some(sub);
            return false;
        }
        let start = Instant::now();
        let n = self.n();
        let x = as_points(&y[..2 * n]);
        self.sub_index.clear();
        self.sub_index.resize(n, u32::MAX);
        for (a, &i) in sub.parts.iter().enumerate() {
            self.sub_index[i as usize] = a as u32;
        }
        let m = sub.parts.len();
        jac.second_order = false;
        jac.m = 2 * m;
        jac.idx.clear();
        jac.mass.clear();
        jac.kx.clear();
        jac.kv.clear();
        for (a, &i) in sub.parts.iter().enumerate() {
            let z = self.particles.zeta[i as usize];
            let a = a as u32;
            for (r, c) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                jac.idx.push((2 * a + r, 2 * a + c));
            }
            jac.mass.extend_from_slice(&[z, 0.0, 0.0, z]);
        }
        jac.kx.resize(4 * m, 0.0);
        let short_only = self.jacobian_short_range_only;
        let psd = kind == JacobianKind::SpdApprox;
        // the stiff W-matrix: its pairs sorted out at the first Jacobian
        // of the subset, the same ones after (one pattern per subset)
        let k_min = self.jacobian_stiff_min.filter(|_| short_only);
        let sorting = k_min.is_some() && sub.w_pairs.is_none();
        let mut w_pairs = Vec::new();
        // the pairs with both blocks in the matrix and their mass offsets
        let mut pushed: Vec<(u32, usize)> = Vec::new();
        // the pairs with one end in it, their stiffness on that end's block
        let mut one_sided: Vec<u32> = Vec::new();
        let candidates = sub.w_pairs.as_deref().unwrap_or(&sub.pairs);
        for &k in candidates {
            let k = k as usize;
            let f = self.pairs.flags[k];
            if f & JACOBIAN_SKIP != 0 || (short_only && f & SHORT == 0) {
                continue;
            }
            let b =
                self.forces
                    .pair_block(&self.particles, &self.bbox, &self.pairs, x, None, psd, k);
            if sorting {
                if !stiff(&b, k_min) {
                    continue;
                }
                w_pairs.push(k as u32);
            }
            let [i, j] = self.pairs.pairs[k];
            let (a, c) = (self.sub_index[i as usize], self.sub_index[j as usize]);
            for end in [a, c] {
                if end != u32::MAX {
                    let d = 4 * end as usize;
                    for q in 0..4 {
                        jac.kx[d + q] -= b.k[q];
                    }
                }
            }
            if a == u32::MAX || c == u32::MAX {
                one_sided.push(k as u32);
            }
            if a != u32::MAX && c != u32::MAX {
                pushed.push((k as u32, jac.mass.len()));
                for (r, cc) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    jac.idx.push((2 * a + r, 2 * c + cc));
                }
                for (r, cc) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                    jac.idx.push((2 * c + r, 2 * a + cc));
                }
                jac.mass.extend_from_slice(&[0.0; 8]);
                jac.kx.extend_from_slice(&b.k);
                jac.kx.extend_from_slice(&b.k);
            }
        }
        jac.kv.resize(jac.kx.len(), 0.0);
        if let Some(res) = &self.resistance {
            // the lubrication resistance of the parts (`Resistance::add_mass`)
            let short: Vec<u32> = (sub.pairs.iter().copied())
                .filter(|&k| self.pairs.flags[k as usize] & SHORT != 0)
                .collect();
            let index = &self.sub_index;
            res.add_mass(
                &self.bbox,
                &self.pairs,
                &self.consts,
                &short,
                x,
                &self.particles.zeta,
                |i| (index[i] != u32::MAX).then_some(index[i] as usize),
                |k| match pushed.binary_search_by_key(&(k as u32), |p| p.0) {
                    Ok(q) => MassPlace::Exact(pushed[q].1),
                    // the partner's position frozen, the pair's stiffness
                    // on this end alone: −K/(ζ_i + 2c) along n for an
                    // isolated pair, as the relative lumping holds it
                    Err(_) if one_sided.binary_search(&(k as u32)).is_ok() => MassPlace::Relative,
                    Err(_) => MassPlace::Mobility,
                },
                &mut jac.mass,
            );
        }
        if sorting {
            sub.w_pairs = Some(w_pairs);
        }
        self.subset = Some(sub);
        self.timing.jacobian += start.elapsed();
        true
    }
}

/// Slot in the sorted `pattern` of each pair of the sorted `pairs` (merge
/// walk), and the slots no pair fills; a pair m not in `pattern` gets
/// [`LUMPED`] when `lump(m)`, and otherwise the answer is false.
fn map_into(
    pattern: &[[u32; 2]],
    pairs: &[[u32; 2]],
    lump: impl Fn(usize) -> bool,
    slot: &mut Vec<u32>,
    absent: &mut Vec<u32>,
) -> bool {
    slot.clear();
    absent.clear();
    let mut s = 0usize;
    for (m, q) in pairs.iter().enumerate() {
        while s < pattern.len() && pattern[s] < *q {
            absent.push(s as u32);
            s += 1;
        }
        if s == pattern.len() || pattern[s] != *q {
            if lump(m) {
                slot.push(LUMPED);
                continue;
            }
            return false;
        }
        slot.push(s as u32);
        s += 1;
    }
    absent.extend(s as u32..pattern.len() as u32);
    true
}

/// Sorted union of two sorted pair lists.
fn merge_union(a: &[[u32; 2]], b: &[[u32; 2]]) -> Vec<[u32; 2]> {
    let mut out = Vec::with_capacity(a.len() + b.len());
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        match (a.get(i), b.get(j)) {
            (Some(x), Some(y)) if x == y => {
                out.push(*x);
                i += 1;
                j += 1;
            }
            (Some(x), Some(y)) if x < y => {
                out.push(*x);
                i += 1;
            }
            (Some(_), Some(y)) | (None, Some(y)) => {
                out.push(*y);
                j += 1;
            }
            (Some(x), None) => {
                out.push(*x);
                i += 1;
            }
            (None, None) => break,
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::LUMPED_PAIR_H_LAMBDA;
    use crate::init::clustered::clustered_state;
    use crate::neighbors::pairlist::PairList;
    use crate::solvers::{Jacobian, JacobianKind, OdeSystem};
    use crate::system::as_points;
    use std::collections::BTreeMap;

    /// Sum the triplets of `jac` into a map (row, col) → (kx, kv, mass).
    fn dense(jac: &Jacobian) -> BTreeMap<(u32, u32), [f64; 3]> {
        let mut m = BTreeMap::new();
        for (t, &rc) in jac.idx.iter().enumerate() {
            let e = m.entry(rc).or_insert([0.0; 3]);
            e[0] += jac.kx[t];
            e[1] += jac.kv[t];
            e[2] += jac.mass[t];
        }
        m.retain(|_, v| v.iter().any(|x| *x != 0.0));
        m
    }

    /// The clustered overdamped state of 300 particles, its simulation with
    /// the lists built, and their pair list.
    fn clustered_overdamped() -> (crate::simulation::Simulation, Vec<f64>, PairList) {
        let (r, y) = clustered_state(300, 9, &["dynamics.model=overdamped".to_string()]).unwrap();
        let mut sim = crate::simulation::Simulation::with_state(&r, 0.0, y.clone()).unwrap();
        sim.rebuild().unwrap();
        let full = sim.system_mut().pairs.clone();
        (sim, y, full)
    }

    /// The largest |entry| of each short-range pair's SPD stiffness block at
    /// `x` (`None`: not a short-range pair), and those values sorted.
    fn largest_short_entries(
        sys: &crate::dynamics::ParticleSystem,
        full: &PairList,
        x: &[[f64; 2]],
    ) -> (Vec<Option<f64>>, Vec<f64>) {
        use crate::neighbors::pairlist::SHORT;
        let largest: Vec<Option<f64>> = (0..full.len())
            .map(|k| {
                (full.flags[k] & SHORT != 0).then(|| {
                    let b =
                        sys.forces
                            .pair_block(&sys.particles, &sys.bbox, full, x, None, true, k);
                    b.k.iter().fold(0.0, |m: f64, v| m.max(v.abs()))
                })
            })
            .collect();
        let mut sorted: Vec<f64> = largest.iter().flatten().copied().collect();
        sorted.sort_by(f64::total_cmp);
        (largest, sorted)
    }

    #[test]
    fn superset_pattern_is_kept_and_gives_the_same_jacobian() {
        let (r, mut y) = clustered_state(300, 9, &[]).unwrap();
        let n = r.n;
        for (q, v) in y[2 * n..].iter_mut().enumerate() {
            *v = 0.01 * ((q * 31 % 17) as f64 / 8.0 - 1.0);
        }
        let mut sim = crate::simulation::Simulation::with_state(&r, 0.0, y.clone()).unwrap();
        sim.rebuild().unwrap();
        let sys = sim.system_mut();
        let full = sys.pairs.clone();
        // a sub-list: every third pair dropped
        let keep: Vec<usize> = (0..full.len()).filter(|k| k % 3 != 0).collect();
        let cap: Vec<[u32; 2]> = keep
            .iter()
            .filter(|&&k| full.flags[k] & crate::neighbors::pairlist::CAPILLARY != 0)
            .map(|&k| full.pairs[k])
            .collect();
        let short: Vec<[u32; 2]> = keep
            .iter()
            .filter(|&&k| full.flags[k] & crate::neighbors::pairlist::SHORT != 0)
            .map(|&k| full.pairs[k])
            .collect();
        let sub = crate::neighbors::pairlist::PairList::from_sets(n, &cap, &short);
        sys.settle_jacobian_pattern();
        let id = sys.jac_pattern;
        sys.update_pairs(sub.clone(), true);
        assert!(!sys.settle_jacobian_pattern(), "sub-list: pattern kept");
        assert_eq!(sys.jac_pattern, id);
        let mut kept = Jacobian::default();
        sys.jacobian(0.0, &y, JacobianKind::Exact, &mut kept);
        assert_eq!(kept.idx.len(), 4 * n + 8 * full.len());
        sys.update_pairs(sub, false);
        assert!(sys.settle_jacobian_pattern(), "fresh pattern");
        let mut fresh = Jacobian::default();
        sys.jacobian(0.0, &y, JacobianKind::Exact, &mut fresh);
        assert_eq!(
            fresh.idx.len(),
            4 * n + 8 * (full.len() - full.len().div_ceil(3))
        );
        assert_eq!(dense(&kept), dense(&fresh));
        // the full list again: not covered by the fresh (sub) pattern
        sys.update_pairs(full, true);
        assert!(sys.settle_jacobian_pattern());
    }

    /// `solver.jacobian = "short-range"`: the pattern holds the short-range
    /// pairs only, and their blocks are those of the full Jacobian (the
    /// capillary-only pairs' blocks are left out, and with them their
    /// contributions to the diagonal blocks).
    #[test]
    fn short_range_jacobian_keeps_exactly_the_short_range_blocks() {
        use crate::neighbors::pairlist::{CAPILLARY, SHORT};
        let (r, y) = clustered_state(300, 9, &["dynamics.model=overdamped".to_string()]).unwrap();
        let n = r.n;
        let mut sim = crate::simulation::Simulation::with_state(&r, 0.0, y.clone()).unwrap();
        sim.rebuild().unwrap();
        let sys = sim.system_mut();
        let full = sys.pairs.clone();
        let short = full.flags.iter().filter(|&&f| f & SHORT != 0).count();
        let cap_only = full.flags.iter().filter(|&&f| f == CAPILLARY).count();
        assert!(
            short > 0 && cap_only > 0,
            "{short} short, {cap_only} capillary-only"
        );
        let mut all = Jacobian::default();
        sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut all);
        sys.jacobian_short_range_only = true;
        sys.update_pairs(full.clone(), false);
        let mut part = Jacobian::default();
        sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut part);
        assert_eq!(part.idx.len(), 4 * n + 8 * short);
        // the off-diagonal blocks of the kept pairs are the full ones
        let (da, dp) = (dense(&all), dense(&part));
        let mut checked = 0;
        for (k, &[i, j]) in full.pairs.iter().enumerate() {
            if full.flags[k] & SHORT == 0 {
                continue;
            }
            for (a, b) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                let rc = (2 * i + a, 2 * j + b);
                assert_eq!(da.get(&rc), dp.get(&rc), "pair {i}-{j} entry {rc:?}");
                checked += 1;
            }
        }
        assert_eq!(checked, 4 * short);
    }

    /// `solver.jacobian = "stiff-short-range"` (the multirate default):
    /// the pattern holds exactly the short-range pairs with a stiffness
    /// entry above the threshold at the state of the first Jacobian; their
    /// off-diagonal blocks are the short-range W-matrix's, the others are
    /// absent, and each diagonal block lacks exactly the left-out pairs'
    /// stiffness.
    #[test]
    fn stiff_jacobian_keeps_exactly_the_stiff_short_range_blocks() {
        use crate::neighbors::pairlist::SHORT;
        let (mut sim, y, full) = clustered_overdamped();
        let sys = sim.system_mut();
        let n = sys.n();
        sys.jacobian_short_range_only = true;
        sys.jacobian_stiff_min = None;
        sys.update_pairs(full.clone(), false);
        let mut short = Jacobian::default();
        sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut short);
        let x = as_points(&y[..2 * n]);
        let (largest, sorted) = largest_short_entries(sys, &full, x);
        // every pair of this clustered state is stiff at the default
        // threshold (STIFF_PAIR_FRACTION of the spring): the mechanism is
        // tested at the median of the pairs' largest entries instead
        let k_min = sorted[sorted.len() / 2];
        let stiff: Vec<bool> = largest
            .iter()
            .map(|l| l.is_some_and(|v| v > k_min))
            .collect();
        let (kept, shorts) = (
            stiff.iter().filter(|&&s| s).count(),
            full.flags.iter().filter(|&&f| f & SHORT != 0).count(),
        );
        assert!(
            0 < kept && kept < shorts,
            "{kept} stiff of {shorts} short-range pairs"
        );
        sys.jacobian_stiff_min = Some(k_min);
        sys.update_pairs(full.clone(), false);
        let mut part = Jacobian::default();
        sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut part);
        assert_eq!(part.idx.len(), 4 * n + 8 * kept);
        let (ds, dp) = (dense(&short), dense(&part));
        // the diagonal blocks: the short-range W's plus the left-out pairs'
        // stiffness back (kx = −Σ k over the pairs at a particle)
        let mut diag: BTreeMap<(u32, u32), f64> = BTreeMap::new();
        for (k, &[i, j]) in full.pairs.iter().enumerate() {
            if full.flags[k] & SHORT == 0 {
                continue;
            }
            let b = sys
                .forces
                .pair_block(&sys.particles, &sys.bbox, &full, x, None, true, k);
            for (a, bb) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                let rc_ij = (2 * i + a, 2 * j + bb);
                if stiff[k] {
                    assert_eq!(ds.get(&rc_ij), dp.get(&rc_ij), "pair {i}-{j} {rc_ij:?}");
                } else {
                    assert_eq!(dp.get(&rc_ij), None, "left-out pair {i}-{j} {rc_ij:?}");
                    for p in [i, j] {
                        *diag.entry((2 * p + a, 2 * p + bb)).or_default() +=
                            b.k[2 * a as usize + bb as usize];
                    }
                }
            }
        }
        for p in 0..n as u32 {
            for (a, bb) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                let rc = (2 * p + a, 2 * p + bb);
                let s = ds.get(&rc).map_or(0.0, |v| v[0]);
                let q = dp.get(&rc).map_or(0.0, |v| v[0]);
                let back = diag.get(&rc).copied().unwrap_or(0.0);
                assert!(
                    (q - (s + back)).abs() <= 1e-12 * (s.abs() + back.abs() + 1e-30),
                    "diagonal {rc:?}: {q:e} against {s:e} + {back:e}"
                );
            }
        }
    }

    /// A pair that turns stiff while W's pattern lacks it is lumped onto
    /// its particles' diagonal blocks while its stiffness is at most
    /// `jacobian_lump_max` and the announced step's h·k·(1/ζ_i + 1/ζ_j) at
    /// most `LUMPED_PAIR_H_LAMBDA`: the pattern (and its id) stays, the pair
    /// has no off-diagonal block, and each of its particles' diagonal blocks
    /// holds −2K for it. Past either limit the pattern changes (and the
    /// Jacobian is the fresh stiff one).
    #[test]
    fn a_pair_turning_stiff_is_lumped_below_the_limit() {
        let (mut sim, y, full) = clustered_overdamped();
        let sys = sim.system_mut();
        let n = sys.n();
        sys.jacobian_short_range_only = true;
        let x = as_points(&y[..2 * n]);
        let block = |sys: &crate::dynamics::ParticleSystem, k: usize| {
            sys.forces
                .pair_block(&sys.particles, &sys.bbox, &full, x, None, true, k)
        };
        let (largest, sorted) = largest_short_entries(sys, &full, x);
        // the pattern at the 60 % quantile, then the threshold lowered to
        // the 40 % one: the pairs in between turn stiff
        let (hi, lo) = (sorted[sorted.len() * 6 / 10], sorted[sorted.len() * 4 / 10]);
        let new: Vec<usize> = (0..full.len())
            .filter(|&k| largest[k].is_some_and(|v| v > lo && v <= hi))
            .collect();
        assert!(new.len() > 10, "{} pairs turn stiff", new.len());
        sys.jacobian_stiff_min = Some(hi);
        sys.jacobian_lump_max = Some(hi);
        // a step short enough for every pair's h·k·(1/ζ_i + 1/ζ_j)
        let zeta_min = sys
            .particles
            .zeta
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        let h_short = 0.5 * LUMPED_PAIR_H_LAMBDA * zeta_min / (2.0 * hi);
        sys.interval = Some(h_short);
        sys.update_pairs(full.clone(), false);
        let mut jac = Jacobian::default();
        sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut jac);
        let (id, before) = (sys.jac_pattern, dense(&jac));
        sys.jacobian_stiff_min = Some(lo);
        sys.update_pairs(full.clone(), true);
        let mut lumped = Jacobian::default();
        sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut lumped);
        assert_eq!(sys.jac_pattern, id, "the pattern is kept");
        let after = dense(&lumped);
        // off the diagonal nothing changes; on it, −2K for each new pair
        let mut diag: BTreeMap<(u32, u32), f64> = BTreeMap::new();
        for &k in &new {
            let [i, j] = full.pairs[k];
            let b = block(sys, k);
            for (a, bb) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
                assert_eq!(after.get(&(2 * i + a, 2 * j + bb)), None);
                for p in [i, j] {
                    *diag.entry((2 * p + a, 2 * p + bb)).or_default() -=
                        2.0 * b.k[2 * a as usize + bb as usize];
                }
            }
        }
        let mut changed = 0;
        for (rc, v) in &after {
            let old = before.get(rc).map_or(0.0, |w| w[0]);
            let add = diag.get(rc).copied().unwrap_or(0.0);
            if rc.0 / 2 != rc.1 / 2 {
                assert_eq!(v[0], old, "off-diagonal {rc:?}");
            } else {
                assert!(
                    (v[0] - (old + add)).abs() <= 1e-12 * (old.abs() + add.abs()),
                    "diagonal {rc:?}: {:e} against {old:e} + {add:e}",
                    v[0]
                );
                changed += usize::from(add != 0.0);
            }
        }
        assert!(changed > 0);
        // a step too long for the stiffest new pair: the pattern changes
        let h_long = 2.0 * LUMPED_PAIR_H_LAMBDA * zeta_min / (2.0 * lo);
        sys.interval = Some(h_long);
        sys.update_pairs(full.clone(), true);
        let mut long = Jacobian::default();
        sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut long);
        assert_ne!(sys.jac_pattern, id, "a new pattern for the long step");
        // the same pairs with a limit below them: the pattern changes, and
        // the Jacobian is the fresh one at the lower threshold
        sys.jacobian_stiff_min = Some(hi);
        sys.update_pairs(full.clone(), false);
        sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut jac);
        let id = sys.jac_pattern;
        sys.interval = Some(h_short);
        sys.jacobian_stiff_min = Some(lo);
        sys.jacobian_lump_max = Some(lo);
        sys.update_pairs(full.clone(), true);
        let mut grown = Jacobian::default();
        sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut grown);
        assert_ne!(sys.jac_pattern, id, "a new pattern");
        sys.update_pairs(full.clone(), false);
        let mut fresh = Jacobian::default();
        sys.jacobian(0.0, &y, JacobianKind::SpdApprox, &mut fresh);
        assert_eq!(dense(&grown), dense(&fresh));
    }
}
