//! The force field: one file per force (its equation in the doc comment),
//! assembled here into the total force on each particle and its Jacobian.
//!
//! All pair forces act along the line of centres. With r = x_j − x_i
//! (minimum image), L = |r|, n = r/L and v_n = (v_j − v_i)·n, each pair
//! contributes F_i = s n, F_j = −s n, where the scalar s (> 0 attracts) is
//! the sum of the forces' [`PairTerm`]s. Newton's third law holds exactly
//! (the same number is added and subtracted).
//!
//! Evaluation (`kernel.rs`) is one fused serial pass below
//! [`PAR_MIN_PAIRS`] pairs and two parallel passes (pair buffer, then a
//! gather per particle in the fixed order of the pair list) above it; both
//! give bit-identical forces whatever the thread count.
//! The damped pairs of the damping split are in `damping_split.rs`.

pub mod bridge;
pub mod brownian;
pub mod capillary;
pub mod contact;
mod damping_split;
pub mod drag;
mod kernel;
pub mod law;
pub mod lubrication;
pub mod vdw;
pub mod vertical;

#[cfg(test)]
mod tests_kernel;

use crate::neighbors::pairlist::JACOBIAN_SKIP;
use crate::neighbors::pairlist::{PairList, CAPILLARY, SHORT};
use crate::neighbors::rebuild::{Candidates, PairRanges};
use crate::system::{Particles, SimBox};
use rayon::prelude::*;

pub use brownian::Brownian;
pub use capillary::{Capillary, CapillaryForm};
pub use contact::Contact;
pub use damping_split::{damped_pairs, damped_pairs_with, sweep, DampConst, DampedPair};
pub use kernel::PAR_MIN_PAIRS;
pub use law::{At, Pair, PairLaw};
pub use lubrication::{LubConst, Lubrication};
pub use vdw::Vdw;

/// Scalar pair force along n (s > 0 attracts i towards j) and its
/// derivatives with respect to L and v_n.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairTerm {
    pub s: f64,
    pub ds_dl: f64,
    pub ds_dvn: f64,
}

impl std::ops::AddAssign for PairTerm {
    #[inline]
    fn add_assign(&mut self, o: PairTerm) {
        self.s += o.s;
        self.ds_dl += o.ds_dl;
        self.ds_dvn += o.ds_dvn;
    }
}

/// The forces a scene switched on.
#[derive(Clone, Debug, Default)]
pub struct ForceField {
    pub capillary: Option<Capillary>,
    pub contact: Option<Contact>,
    pub vdw: Option<Vdw>,
    pub lubrication: Option<Lubrication>,
    /// Stokes drag −ζv in the force sum (inertial model).
    pub drag: bool,
}

/// Constants of one pair, computed once per neighbour build so the force
/// loop does no division that does not depend on the positions: each law's
/// [`PairLaw::Const`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairConst {
    /// 2πγ Q_i Q_j (capillary).
    pub capillary: f64,
    /// R_i + R_j.
    pub rsum: f64,
    /// Dashpot coefficient 2β sqrt(m_ij k_p).
    pub dashpot: f64,
    /// A R_ij / 6 (vdW).
    pub vdw: f64,
    /// 6πμ R_ij² and the range d_lub (lubrication).
    pub lubrication: LubConst,
}

/// 2×2 blocks of one pair: K = ∂F_i/∂r (r = x_j − x_i) and D = ∂F_i/∂(v_j − v_i),
/// row-major [a00, a01, a10, a11].
#[derive(Clone, Copy, Debug, Default)]
pub struct PairBlocks {
    pub k: [f64; 4],
    pub d: [f64; 4],
}

impl ForceField {
    /// Largest surface gap at which any short-range force acts, for a pair
    /// with reduced radius `r_red` (the pair-list range).
    pub fn short_range_gap(&self, r_red_max: f64) -> f64 {
        let mut g: f64 = 0.0;
        if let Some(v) = &self.vdw {
            g = g.max(v.cutoff_gap);
        }
        if let Some(l) = &self.lubrication {
            g = g.max(l.range_factor * r_red_max);
        }
        g
    }

    /// What the neighbour rebuilder needs of the field, for particles `p`.
    pub fn pair_ranges(&self, p: &Particles) -> PairRanges {
        // a tapered capillary force has cut-off candidates (its r_out);
        // Delaunay candidates otherwise
        let candidates = match self.capillary.as_ref().and_then(|c| c.taper) {
            Some(t) => Candidates::Cutoff {
                reach: t.r_out,
                jacobian_reach: capillary::taper::JACOBIAN_REACH_DIAMETERS * 2.0 * p.max_radius(),
            },
            None => Candidates::Delaunay,
        };
        PairRanges {
            capillary: self.capillary.is_some(),
            short_range: self.has_short_range(),
            short_gap: self.short_range_gap(0.5 * p.max_radius()),
            candidates,
            occluder_radius: self
                .capillary
                .as_ref()
                .map_or(0.0, |c| c.charge.iter().fold(0.0, |m: f64, &q| m.max(q))),
        }
    }

    /// Whether any short-range force is on.
    pub fn has_short_range(&self) -> bool {
        self.contact.is_some() || self.vdw.is_some() || self.lubrication.is_some()
    }

    /// The summed pair term of pair (i, j) at distance `l` and normal
    /// velocity `vn` (`None`: velocity-dependent terms left out, as in the
    /// overdamped model and the conservative part of the damping split).
    /// Each short-range force is evaluated only where it acts.
    #[inline]
    pub fn pair_term(
        &self,
        p: &Particles,
        flags: u8,
        i: usize,
        j: usize,
        l: f64,
        vn: Option<f64>,
    ) -> PairTerm {
        let mut t = PairTerm::default();
        if flags & CAPILLARY != 0 {
            if let Some(c) = &self.capillary {
                t += c.term(i, j, l);
            }
        }
        if flags & SHORT != 0 {
            let pair = Pair::of(p, i, j);
            let at = At::new(l, l - pair.rsum(), vn.unwrap_or(0.0));
            let vel = vn.is_some();
            t += law::term_of(&self.contact, &pair, &at, vel);
            t += law::term_of(&self.vdw, &pair, &at, vel);
            t += law::term_of(&self.lubrication, &pair, &at, vel);
        }
        t
    }

    /// Per-pair constants of a pair list.
    pub fn pair_consts(&self, p: &Particles, pl: &PairList) -> Vec<PairConst> {
        pl.pairs
            .iter()
            .map(|&[i, j]| {
                let pair = Pair::of(p, i as usize, j as usize);
                PairConst {
                    capillary: self
                        .capillary
                        .as_ref()
                        .map_or(0.0, |c| c.law::<false>().consts(&pair)),
                    rsum: pair.rsum(),
                    dashpot: law::consts_of(&self.contact, &pair),
                    vdw: law::consts_of(&self.vdw, &pair),
                    lubrication: law::consts_of(&self.lubrication, &pair),
                }
            })
            .collect()
    }

    /// Jacobian blocks (see [`ForceField::pair_block`]) of the pairs `only`
    /// (indices into `pl`) when given, the others' entries of `out` left as
    /// they were; of every pair when `None`. Each block is the same bit for
    /// bit either way.
    #[allow(clippy::too_many_arguments)]
    pub fn pair_blocks(
        &self,
        p: &Particles,
        bbox: &SimBox,
        pl: &PairList,
        x: &[[f64; 2]],
        v: Option<&[[f64; 2]]>,
        psd: bool,
        only: Option<&[u32]>,
        out: &mut Vec<PairBlocks>,
    ) {
        out.resize(pl.pairs.len(), PairBlocks::default());
        let block = |k: usize, b: &mut PairBlocks| *b = self.pair_block(p, bbox, pl, x, v, psd, k);
        if let Some(only) = only {
            for &k in only {
                block(k as usize, &mut out[k as usize]);
            }
            return;
        }
        if pl.pairs.len() >= PAR_MIN_PAIRS {
            out.par_iter_mut()
                .enumerate()
                .with_min_len(4096)
                .for_each(|(k, b)| block(k, b));
        } else {
            out.iter_mut().enumerate().for_each(|(k, b)| block(k, b));
        }
    }

    /// Jacobian blocks of pair `k` of `pl` (see [`PairBlocks`]):
    /// K = s_L n nᵀ + (s/L)(I − n nᵀ) + (s_v/L) n v_tᵀ, D = s_v n nᵀ,
    /// where v_t = v_rel − v_n n. Drag adds −ζ I to ∂F_i/∂v_i (not included).
    /// With `psd`, K is replaced by its positive semi-definite part
    /// max(s_L, 0) n nᵀ + max(s/L, 0)(I − n nᵀ) (the tangential-velocity term
    /// dropped), which makes M − hγKv − (hγ)²Kx symmetric positive definite
    /// (a W-method Jacobian for a Cholesky factorisation).
    #[allow(clippy::too_many_arguments)]
    pub fn pair_block(
        &self,
        p: &Particles,
        bbox: &SimBox,
        pl: &PairList,
        x: &[[f64; 2]],
        v: Option<&[[f64; 2]]>,
        psd: bool,
        k: usize,
    ) -> PairBlocks {
        if pl.flags[k] & JACOBIAN_SKIP != 0 {
            return PairBlocks::default();
        }
        let [i, j] = pl.pairs[k];
        let (i, j) = (i as usize, j as usize);
        let r = bbox.delta(x[i], x[j]);
        let l = (r[0] * r[0] + r[1] * r[1]).sqrt();
        if l == 0.0 {
            return PairBlocks::default();
        }
        let n = [r[0] / l, r[1] / l];
        let (vn, vrel) = match v {
            Some(v) => {
                let vr = [v[j][0] - v[i][0], v[j][1] - v[i][1]];
                (vr[0] * n[0] + vr[1] * n[1], vr)
            }
            None => (0.0, [0.0; 2]),
        };
        let mut t = self.pair_term(p, pl.flags[k], i, j, l, v.map(|_| vn));
        // Line-of-sight: w (frozen) times the capillary term; ∂w/∂x is
        // left out (a W-method Jacobian, neighbors/line_of_sight.rs).
        if let (Some(o), Some(c), true) =
            (&pl.occluders, &self.capillary, pl.flags[k] & CAPILLARY != 0)
        {
            let w = crate::neighbors::line_of_sight::weight_in(bbox, i, j, o.of(k), x, &c.charge);
            let tc = c.term(i, j, l);
            t.s -= (1.0 - w) * tc.s;
            t.ds_dl -= (1.0 - w) * tc.ds_dl;
        }
        let (a, b_, c, vt) = if psd {
            (t.ds_dl.max(0.0), (t.s / l).max(0.0), 0.0, [0.0; 2])
        } else {
            (
                t.ds_dl,
                t.s / l,
                t.ds_dvn / l,
                [vrel[0] - vn * n[0], vrel[1] - vn * n[1]],
            )
        };
        let nn = [n[0] * n[0], n[0] * n[1], n[1] * n[0], n[1] * n[1]];
        let sv = t.ds_dvn.max(0.0);
        PairBlocks {
            k: [
                a * nn[0] + b_ * (1.0 - nn[0]) + c * n[0] * vt[0],
                a * nn[1] - b_ * nn[1] + c * n[0] * vt[1],
                a * nn[2] - b_ * nn[2] + c * n[1] * vt[0],
                a * nn[3] + b_ * (1.0 - nn[3]) + c * n[1] * vt[1],
            ],
            d: [sv * nn[0], sv * nn[1], sv * nn[2], sv * nn[3]],
        }
    }

    /// Magnitude of each force family's total on particle `i` (fault
    /// messages): capillary, contact, vdW, lubrication, drag.
    #[allow(clippy::too_many_arguments)]
    pub fn breakdown(
        &self,
        p: &Particles,
        bbox: &SimBox,
        pl: &PairList,
        x: &[[f64; 2]],
        v: Option<&[[f64; 2]]>,
        i: usize,
    ) -> Vec<(&'static str, f64)> {
        let mut acc = [[0.0f64; 2]; 5];
        for &e in pl.incident(i) {
            let k = (e >> 1) as usize;
            let [a, b] = pl.pairs[k];
            let (a, b) = (a as usize, b as usize);
            let r = bbox.delta(x[a], x[b]);
            let l = (r[0] * r[0] + r[1] * r[1]).sqrt();
            if l == 0.0 {
                continue;
            }
            let sign = if e & 1 == 0 { 1.0 } else { -1.0 };
            let n = [sign * r[0] / l, sign * r[1] / l];
            let vn = v.map_or(0.0, |v| {
                (v[b][0] - v[a][0]) * r[0] / l + (v[b][1] - v[a][1]) * r[1] / l
            });
            let pair = Pair::of(p, a, b);
            let at = At::new(l, l - pair.ri - pair.rj, vn);
            let flags = pl.flags[k];
            let mut terms = [0.0; 4];
            if flags & CAPILLARY != 0 {
                if let Some(c) = &self.capillary {
                    terms[0] = c.term(a, b, l).s;
                    if let Some(o) = &pl.occluders {
                        terms[0] *= crate::neighbors::line_of_sight::weight_in(
                            bbox,
                            a,
                            b,
                            o.of(k),
                            x,
                            &c.charge,
                        );
                    }
                }
            }
            if flags & SHORT != 0 {
                terms[1] = law::term_of(&self.contact, &pair, &at, true).s;
                terms[2] = law::term_of(&self.vdw, &pair, &at, true).s;
                terms[3] = law::term_of(&self.lubrication, &pair, &at, true).s;
            }
            for (f, s) in terms.iter().enumerate() {
                acc[f][0] += s * n[0];
                acc[f][1] += s * n[1];
            }
        }
        if let (true, Some(v)) = (self.drag, v) {
            acc[4] = drag::force(p.zeta[i], v[i]);
        }
        ["capillary", "contact", "vdw", "lubrication", "drag"]
            .iter()
            .zip(acc.iter())
            .map(|(name, f)| (*name, f[0].hypot(f[1])))
            .collect()
    }

    /// Potential energy of the conservative forces (capillary, contact
    /// spring, vdW) over the pair list, J.
    pub fn potential(&self, p: &Particles, bbox: &SimBox, pl: &PairList, x: &[[f64; 2]]) -> f64 {
        let mut u = 0.0;
        for (k, &[i, j]) in pl.pairs.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let r = bbox.delta(x[i], x[j]);
            let l = (r[0] * r[0] + r[1] * r[1]).sqrt();
            let flags = pl.flags[k];
            if flags & CAPILLARY != 0 {
                if let Some(c) = &self.capillary {
                    u += c.potential(i, j, l);
                }
            }
            if flags & SHORT != 0 {
                let rsum = p.radius[i] + p.radius[j];
                let gap = l - rsum;
                if let Some(c) = &self.contact {
                    u += c.potential(gap);
                }
                if let Some(v) = &self.vdw {
                    u += v.potential(gap, p.radius[i] * p.radius[j] / rsum);
                }
            }
        }
        u
    }
}
