//! The damping split's pair geometry: the position-independent constants
//! of the damped short-range pairs ([`ForceField::damping_consts`]), the
//! damped pairs at frozen positions ([`damped_pairs`]) and the exact
//! pairwise velocity flow over them ([`sweep`]).
//!
//! ## Damped pairs: order for instruction-level parallelism
//!
//! The damping split updates the velocities pair by pair in a fixed order
//! (Shardlow); in the pair list's sorted order consecutive pairs share a
//! particle, so each update waits for the previous one. Any fixed order is a
//! valid splitting (the reverse sweep undoes the order, keeping the step
//! symmetric), so the short-range pairs are sorted by a greedy edge colouring
//! (pairs of one colour share no particle): updates within a colour are
//! independent and overlap in the pipeline. Colours and per-pair constants
//! are computed once per neighbour build.

use super::kernel::delta;
use super::law::{consts_of, damping_of, Pair, PairLaw};
use super::{Contact, ForceField, LubConst, Lubrication};
use crate::neighbors::pairlist::PairList;
use crate::system::{Particles, SimBox};

impl ForceField {
    /// Position-independent constants of the short-range pairs of `pl` for
    /// the damping split, in colour order (see the module doc). Empty when
    /// no velocity-dependent pair force is on.
    pub fn damping_consts(&self, p: &Particles, pl: &PairList) -> Vec<DampConst> {
        let (dashpot, lub) = self.damping_laws();
        if dashpot.is_none() && lub.is_none() {
            return Vec::new();
        }
        let n = pl.n();
        let mut used = vec![0u64; n];
        let mut colored: Vec<(u8, DampConst)> = Vec::with_capacity(pl.short.len());
        for &k in &pl.short {
            let [i, j] = pl.pairs[k as usize];
            let (iu, ju) = (i as usize, j as usize);
            let free = !(used[iu] | used[ju]);
            // 63 colours, then one overflow colour (still a valid order)
            let color = free.trailing_zeros().min(63) as u8;
            if color < 63 {
                used[iu] |= 1 << color;
                used[ju] |= 1 << color;
            }
            let pair = Pair::of(p, iu, ju);
            let m_red = pair.m_red();
            let dash = rates(&dashpot, &pair, m_red);
            let lubc = rates(&lub, &pair, m_red);
            let reach_gap = reach(&dashpot, &dash).max(reach(&lub, &lubc));
            // a hair wider, so that every skipped pair has gap ≥ range exactly
            let reach = (pair.rsum() + reach_gap) * (1.0 + 1e-12);
            colored.push((
                color,
                DampConst {
                    i,
                    j,
                    rsum: pair.rsum(),
                    reach2: reach * reach,
                    dash,
                    lub: lubc,
                    ai: m_red / pair.mi,
                    aj: m_red / pair.mj,
                },
            ));
        }
        // counting sort by colour (stable: ascending pair index within a colour)
        let mut start = [0usize; 65];
        for (c, _) in &colored {
            start[*c as usize + 1] += 1;
        }
        for c in 0..64 {
            start[c + 1] += start[c];
        }
        let mut out = vec![DampConst::default(); colored.len()];
        for (c, d) in colored {
            out[start[c as usize]] = d;
            start[c as usize] += 1;
        }
        out
    }

    /// The velocity-dependent laws of the damping split: the contact when
    /// its dashpot is on, and lubrication.
    pub fn damping_laws(&self) -> (Option<Contact>, Option<Lubrication>) {
        (self.contact.filter(|c| c.beta != 0.0), self.lubrication)
    }
}

/// A law's constants of `pair` over the reduced mass (its damping rates).
fn rates<L: PairLaw>(law: &Option<L>, pair: &Pair, m_red: f64) -> L::Const {
    match law {
        Some(l) => l.per_mass(l.consts(pair), m_red),
        None => consts_of(law, pair),
    }
}

/// The largest gap at which an optional law can damp (0 when it is off).
fn reach<L: PairLaw>(law: &Option<L>, c: &L::Const) -> f64 {
    law.as_ref().map_or(0.0, |l| l.reach(c))
}

/// Position-independent constants of one short-range pair for the damping
/// split: rates are damping coefficients over the reduced mass m_ij.
#[derive(Clone, Copy, Debug, Default)]
pub struct DampConst {
    pub i: u32,
    pub j: u32,
    pub rsum: f64,
    /// (R_i + R_j + lubrication range)²: beyond it the pair is undamped.
    pub reach2: f64,
    /// The contact's constant over m_ij: 2β sqrt(m_ij k_p) / m_ij (in
    /// overlap), 1/s.
    pub dash: f64,
    /// Lubrication's constants, the prefactor over m_ij: 6πμ R_ij² / m_ij
    /// (divided by the floored gap), m/s, and the range, m.
    pub lub: LubConst,
    /// m_ij / m_i and m_ij / m_j.
    pub ai: f64,
    pub aj: f64,
}

/// One damped pair at frozen positions: normal, decay − 1 of the normal
/// relative velocity over τ, and the normal times the mass ratios.
#[derive(Clone, Copy, Debug)]
pub struct DampedPair {
    pub i: u32,
    pub j: u32,
    pub n: [f64; 2],
    /// exp(−c τ / m_ij) − 1.
    pub g: f64,
    /// n m_ij/m_i and n m_ij/m_j.
    pub ni: [f64; 2],
    pub nj: [f64; 2],
}

/// The damped pairs at positions `x` over `tau` (in the order of `consts`),
/// with damping coefficient c = dashpot + lubrication, the laws'
/// [`PairLaw::damping`] of their constants over m_ij (each where it acts);
/// pairs with c = 0 are left out. `forces` gives the laws
/// ([`ForceField::damping_laws`]).
pub fn damped_pairs(
    consts: &[DampConst],
    bbox: &SimBox,
    x: &[[f64; 2]],
    tau: f64,
    forces: &ForceField,
    out: &mut Vec<DampedPair>,
) {
    damped_pairs_with(consts, bbox, x, tau, forces.damping_laws(), out);
}

/// [`damped_pairs`] with the laws given ([`ForceField::damping_laws`]): what
/// the damping helper thread computes (`dynamics/helper.rs`).
pub fn damped_pairs_with(
    consts: &[DampConst],
    bbox: &SimBox,
    x: &[[f64; 2]],
    tau: f64,
    (dash, lub): (Option<Contact>, Option<Lubrication>),
    out: &mut Vec<DampedPair>,
) {
    out.clear();
    if bbox.is_periodic() {
        damped_pairs_in::<true, _, _>(consts, bbox, x, tau, (dash, lub), out);
    } else {
        damped_pairs_in::<false, _, _>(consts, bbox, x, tau, (dash, lub), out);
    }
}

/// [`damped_pairs`] for two laws `A` (the contact) and `B` (lubrication),
/// whose constants the [`DampConst`]s hold.
fn damped_pairs_in<const PER: bool, A, B>(
    consts: &[DampConst],
    bbox: &SimBox,
    x: &[[f64; 2]],
    tau: f64,
    (a, b): (Option<A>, Option<B>),
    out: &mut Vec<DampedPair>,
) where
    A: PairLaw<Const = f64>,
    B: PairLaw<Const = LubConst>,
{
    let (side, inv) = (bbox.side, 1.0 / bbox.side);
    // the same rate gives the same factor: mono-disperse contacts share one
    let mut memo = (f64::NAN, 0.0);
    for d in consts {
        let r = delta::<PER>(side, inv, x[d.i as usize], x[d.j as usize]);
        let l2 = r[0] * r[0] + r[1] * r[1];
        if l2 >= d.reach2 || l2 == 0.0 {
            continue;
        }
        let l = l2.sqrt();
        let gap = l - d.rsum;
        let rate = damping_of(&a, &d.dash, gap) + damping_of(&b, &d.lub, gap);
        if rate == 0.0 {
            continue;
        }
        if memo.0 != rate {
            memo = (rate, (-rate * tau).exp() - 1.0);
        }
        let inv_l = 1.0 / l;
        let n = [r[0] * inv_l, r[1] * inv_l];
        out.push(DampedPair {
            i: d.i,
            j: d.j,
            n,
            g: memo.1,
            ni: [n[0] * d.ai, n[1] * d.ai],
            nj: [n[0] * d.aj, n[1] * d.aj],
        });
    }
}

/// Apply the exact flow w' = −(c/m_ij) w of the normal relative velocity w
/// of each damped pair, in order or in reverse order; momentum conserving.
pub fn sweep(pairs: &[DampedPair], v: &mut [[f64; 2]], reverse: bool) {
    let apply = |v: &mut [[f64; 2]], d: &DampedPair| {
        let (i, j) = (d.i as usize, d.j as usize);
        let (vi, vj) = (v[i], v[j]);
        let w = (vj[0] - vi[0]) * d.n[0] + (vj[1] - vi[1]) * d.n[1];
        let dw = w * d.g;
        v[i] = [vi[0] - dw * d.ni[0], vi[1] - dw * d.ni[1]];
        v[j] = [vj[0] + dw * d.nj[0], vj[1] + dw * d.nj[1]];
    };
    if reverse {
        pairs.iter().rev().for_each(|d| apply(v, d));
    } else {
        pairs.iter().for_each(|d| apply(v, d));
    }
}

#[cfg(test)]
mod tests {
    use crate::init::clustered::clustered_state;

    #[test]
    fn colours_share_no_particle() {
        let (r, y) = clustered_state(1000, 4, &[]).unwrap();
        let mut sim = crate::simulation::Simulation::with_state(&r, 0.0, y).unwrap();
        sim.rebuild().unwrap();
        let sys = sim.system();
        let dc = sys.forces.damping_consts(&sys.particles, &sys.pairs);
        assert_eq!(dc.len(), sys.pairs.short.len());
        // split into maximal runs without a repeated particle: their number
        // is at most the number of colours (≤ 2 × max degree − 1)
        let mut seen = std::collections::HashSet::new();
        let mut runs = 1;
        for d in &dc {
            if !seen.insert(d.i) || !seen.insert(d.j) {
                runs += 1;
                seen.clear();
                seen.insert(d.i);
                seen.insert(d.j);
            }
        }
        let mut deg = vec![0usize; r.n];
        for d in &dc {
            deg[d.i as usize] += 1;
            deg[d.j as usize] += 1;
        }
        let max_deg = deg.iter().copied().max().unwrap();
        assert!(runs < 2 * max_deg, "{runs} runs, max degree {max_deg}");
    }
}
