//! One source per pair law: the [`PairLaw`] trait that the capillary
//! force (`capillary/`), the contact (`contact.rs`), van der Waals
//! (`vdw.rs`) and lubrication (`lubrication.rs`) implement, and that the
//! force loop (`kernel.rs`), the damping split (`damping_split.rs`) and the
//! pair terms of the Jacobian ([`super::ForceField::pair_term`]) call,
//! monomorphised (no `dyn`).
//!
//! A law states its per-pair constants once ([`PairLaw::consts`], computed
//! once per neighbour build from the scene), where it acts
//! ([`PairLaw::acts`]), its force s (> 0 attracts, [`PairLaw::force`], the
//! hot path), its value with derivatives ([`PairLaw::term`]) and its damping
//! coefficient ∂s/∂v_n ([`PairLaw::damping`], the damping split).

use super::PairTerm;
use crate::system::Particles;

/// The scene data of pair (i, j) a law may read: indices (the capillary law
/// reads its charges), radii and masses; the reduced quantities on demand.
#[derive(Clone, Copy, Debug)]
pub struct Pair {
    pub i: usize,
    pub j: usize,
    pub ri: f64,
    pub rj: f64,
    pub mi: f64,
    pub mj: f64,
}

impl Pair {
    /// Pair (i, j) of particles `p`.
    #[inline]
    pub fn of(p: &Particles, i: usize, j: usize) -> Self {
        Pair {
            i,
            j,
            ri: p.radius[i],
            rj: p.radius[j],
            mi: p.mass[i],
            mj: p.mass[j],
        }
    }

    /// R_i + R_j.
    #[inline]
    pub fn rsum(&self) -> f64 {
        self.ri + self.rj
    }

    /// Reduced radius R_ij = R_i R_j / (R_i + R_j).
    #[inline]
    pub fn r_red(&self) -> f64 {
        self.ri * self.rj / (self.ri + self.rj)
    }

    /// Reduced mass m_ij = m_i m_j / (m_i + m_j).
    #[inline]
    pub fn m_red(&self) -> f64 {
        self.mi * self.mj / (self.mi + self.mj)
    }
}

/// Where a pair is: centre distance L, 1/L, surface gap L − R_i − R_j and
/// normal relative velocity v_n = (v_j − v_i)·n (0 without velocities).
/// Each law reads what it needs (the capillary force L, the short-range
/// forces the gap).
#[derive(Clone, Copy, Debug)]
pub struct At {
    pub l: f64,
    pub inv_l: f64,
    pub gap: f64,
    pub vn: f64,
}

impl At {
    /// At distance `l`, gap `gap`, normal velocity `vn`.
    #[inline]
    pub fn new(l: f64, gap: f64, vn: f64) -> Self {
        At {
            l,
            inv_l: 1.0 / l,
            gap,
            vn,
        }
    }
}

/// A pair force along the line of centres.
pub trait PairLaw {
    /// Position-independent constants of one pair.
    type Const: Copy + Default + std::fmt::Debug + PartialEq;

    /// Purely velocity-dependent (zero without velocities, and then left out).
    const VISCOUS: bool = false;

    /// The constants of `pair` (once per neighbour build).
    fn consts(&self, pair: &Pair) -> Self::Const;

    /// The constants over the reduced mass m_ij where they are damping
    /// coefficients (the damping split's rates); unchanged otherwise.
    #[inline]
    fn per_mass(&self, c: Self::Const, _m_red: f64) -> Self::Const {
        c
    }

    /// Whether the law acts at surface gap `gap`: the one statement of its
    /// cut-off.
    fn acts(&self, c: &Self::Const, gap: f64) -> bool;

    /// The largest gap at which it can act.
    fn reach(&self, c: &Self::Const) -> f64;

    /// The force s (> 0 attracts) alone: the hot path (0 where it does not act).
    fn force(&self, c: &Self::Const, at: &At) -> f64;

    /// s (the value of [`PairLaw::force`]) with ∂s/∂L and ∂s/∂v_n where it acts.
    fn term(&self, c: &Self::Const, at: &At) -> PairTerm;

    /// Damping coefficient ∂s/∂v_n at gap `gap` (0 where it does not act;
    /// the constants of [`PairLaw::per_mass`] give it over m_ij).
    #[inline]
    fn damping(&self, _c: &Self::Const, _gap: f64) -> f64 {
        0.0
    }
}

/// The constants of `pair` for an optional law (the default when it is off).
#[inline(always)]
pub fn consts_of<L: PairLaw>(law: &Option<L>, pair: &Pair) -> L::Const {
    law.as_ref()
        .map_or_else(L::Const::default, |l| l.consts(pair))
}

/// `s` plus the force of an optional law (a viscous law only with
/// velocities, `vel`).
#[inline(always)]
pub fn add_force<L: PairLaw>(s: f64, law: &Option<L>, c: &L::Const, at: &At, vel: bool) -> f64 {
    match law {
        Some(l) if vel || !L::VISCOUS => s + l.force(c, at),
        _ => s,
    }
}

/// The term of an optional law where it acts (a viscous law only with
/// velocities, `vel`), else zero.
#[inline(always)]
pub fn term_of<L: PairLaw>(law: &Option<L>, pair: &Pair, at: &At, vel: bool) -> PairTerm {
    match law {
        Some(l) if vel || !L::VISCOUS => {
            let c = l.consts(pair);
            if l.acts(&c, at.gap) {
                l.term(&c, at)
            } else {
                PairTerm::default()
            }
        }
        _ => PairTerm::default(),
    }
}

/// The damping coefficient of an optional law (0 when it is off).
#[inline(always)]
pub fn damping_of<L: PairLaw>(law: &Option<L>, c: &L::Const, gap: f64) -> f64 {
    law.as_ref().map_or(0.0, |l| l.damping(c, gap))
}
