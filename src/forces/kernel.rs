//! The hot loops of the force field: the total force on every particle
//! ([`ForceField::eval`]) and the geometry of the damped pairs of the
//! damping split ([`ForceField::damping_consts`], [`damped_pairs`]).
//!
//! ## Force evaluation: one fused pass, or two passes in parallel
//!
//! Each pair contributes F_i = s n, F_j = −s n. Below [`PAR_MIN_PAIRS`]
//! pairs one serial pass computes s n and adds it to both particles at once
//! (scatter), keeping the running sum of the pair list's current first
//! particle in registers. At or above it, a parallel pass writes s n of
//! every pair into a buffer and a parallel pass over particles gathers the
//! pair vectors incident on each particle in ascending pair order (CSR).
//!
//! Both give bit-identical forces, so the result depends neither on the
//! thread count nor on the path: the pair list is sorted by (i, j) with
//! i < j, so the contributions to particle i arrive in ascending pair order
//! in both — first the pairs (m, i), m < i, where i is second (subtracted),
//! then the pairs (i, j) (added) — starting from 0.0, with drag added last.
//! (Test `serial_and_parallel_paths_are_bit_identical`.)
//!
//! The force law's switches (which forces are on, Bessel or 1/L, lubrication
//! through contact) are flattened into a [`Law`] of loop-invariant values,
//! and every position-independent quantity of a pair is a [`PairConst`]
//! computed once per neighbour build.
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

use super::{drag, ForceField, PairConst};
use crate::neighbors::pairlist::{PairList, CAPILLARY, SHORT};
use crate::system::{round_even, Particles, SimBox};
use rayon::prelude::*;

/// At or above this many pairs the force passes run in parallel (same
/// arithmetic either way, see the module doc). Measured on the 2-core shared
/// machine (criterion, one run, load ≈ 7, clustered paper scene): serial
/// fused / parallel two-pass = 51 / 87 µs at N = 2000, 230 / 416 µs at 8000,
/// 2.0 / 2.6 ms at 32000, 12.8 / 13.5 ms at 128000 (`benches/forces.rs`), so
/// the parallel path only starts beyond N ≈ 55000.
pub const PAR_MIN_PAIRS: usize = 131_072;

/// The force law's loop-invariant switches and constants.
#[derive(Clone, Copy, Debug)]
struct Law {
    cap: bool,
    bessel: bool,
    q: f64,
    contact: bool,
    spring: f64,
    vdw: bool,
    vdw_min: f64,
    vdw_cut: f64,
    lub: bool,
    lub_min: f64,
    through: bool,
}

impl Law {
    fn of(ff: &ForceField) -> Self {
        let cap = ff.capillary.as_ref();
        Law {
            cap: cap.is_some(),
            bessel: cap.is_some_and(|c| c.form == super::CapillaryForm::Bessel),
            q: cap.map_or(0.0, |c| c.q),
            contact: ff.contact.is_some(),
            spring: ff.contact.map_or(0.0, |c| c.spring),
            vdw: ff.vdw.is_some(),
            vdw_min: ff.vdw.map_or(0.0, |v| v.min_gap),
            vdw_cut: ff.vdw.map_or(0.0, |v| v.cutoff_gap),
            lub: ff.lubrication.is_some(),
            lub_min: ff.lubrication.map_or(0.0, |l| l.min_gap),
            through: ff.lubrication.is_some_and(|l| l.through_contact),
        }
    }

    /// The scalar pair force s (> 0 attracts), the formulas of each force's
    /// `force` function (capillary, contact, vdw, lubrication) in the order
    /// of [`ForceField::pair_force`]. `vn` is `None` without velocities.
    #[inline(always)]
    fn s<const BES: bool>(
        &self,
        c: &PairConst,
        flags: u8,
        l: f64,
        inv_l: f64,
        vn: Option<f64>,
    ) -> f64 {
        let mut s = 0.0;
        if self.cap && flags & CAPILLARY != 0 {
            s += if BES {
                c.capillary * self.q * super::capillary::k1(self.q * l)
            } else {
                c.capillary * inv_l
            };
        }
        if flags & SHORT != 0 {
            let gap = l - c.rsum;
            if self.contact {
                s += if gap >= 0.0 {
                    0.0
                } else {
                    self.spring * gap + c.dashpot * vn.unwrap_or(0.0)
                };
            }
            if self.vdw {
                s += if gap >= self.vdw_cut {
                    0.0
                } else {
                    let d = gap.max(self.vdw_min);
                    c.vdw / (d * d)
                };
            }
            if let (true, Some(vn)) = (self.lub, vn) {
                s += if gap >= c.lubrication_range || (gap <= 0.0 && !self.through) {
                    0.0
                } else {
                    c.lubrication * vn / gap.max(self.lub_min)
                };
            }
        }
        s
    }
}

/// Vector from `a` to `b`: the minimum image when `PER` (box side `side`,
/// `inv` = 1/side), as `SimBox::delta` computes it.
#[inline(always)]
fn delta<const PER: bool>(side: f64, inv: f64, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let mut dx = b[0] - a[0];
    let mut dy = b[1] - a[1];
    if PER {
        dx -= side * round_even(dx * inv);
        dy -= side * round_even(dy * inv);
    }
    [dx, dy]
}

/// s n of pair (i, j); `PER`: periodic box, `BES`: Bessel capillary form,
/// `VEL`: velocities given (`v` is then `Some`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_vector<const PER: bool, const BES: bool, const VEL: bool>(
    law: &Law,
    side: f64,
    inv: f64,
    c: &PairConst,
    flags: u8,
    i: usize,
    j: usize,
    x: &[[f64; 2]],
    v: &[[f64; 2]],
) -> [f64; 2] {
    let r = delta::<PER>(side, inv, x[i], x[j]);
    let l = (r[0] * r[0] + r[1] * r[1]).sqrt();
    if l == 0.0 {
        return [0.0; 2];
    }
    let inv_l = 1.0 / l;
    let n = [r[0] * inv_l, r[1] * inv_l];
    let vn = if VEL {
        Some((v[j][0] - v[i][0]) * n[0] + (v[j][1] - v[i][1]) * n[1])
    } else {
        None
    };
    let s = law.s::<BES>(c, flags, l, inv_l, vn);
    [s * n[0], s * n[1]]
}

/// The serial fused pass (see the module doc), monomorphised.
fn fused<const PER: bool, const BES: bool, const VEL: bool>(
    law: &Law,
    bbox: &SimBox,
    pl: &PairList,
    consts: &[PairConst],
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    out: &mut [[f64; 2]],
) {
    let (side, inv) = (bbox.side, 1.0 / bbox.side);
    out.iter_mut().for_each(|f| *f = [0.0; 2]);
    let n = out.len();
    let mut cur = usize::MAX;
    let mut acc = [0.0; 2];
    for ((&[i, j], c), &flags) in pl.pairs.iter().zip(consts).zip(&pl.flags) {
        let (i, j) = (i as usize, j as usize);
        if i != cur {
            if cur < n {
                out[cur] = acc;
            }
            cur = i;
            acc = out[i];
        }
        let f = pair_vector::<PER, BES, VEL>(law, side, inv, c, flags, i, j, x, v);
        acc[0] += f[0];
        acc[1] += f[1];
        out[j][0] -= f[0];
        out[j][1] -= f[1];
    }
    if cur < n {
        out[cur] = acc;
    }
}

/// The pair pass of the two-pass evaluation into `buf`, monomorphised.
#[allow(clippy::too_many_arguments)]
fn pair_pass<const PER: bool, const BES: bool, const VEL: bool>(
    law: &Law,
    bbox: &SimBox,
    pl: &PairList,
    consts: &[PairConst],
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    buf: &mut [[f64; 2]],
    parallel: bool,
) {
    let (side, inv) = (bbox.side, 1.0 / bbox.side);
    let pair = |k: usize, slot: &mut [f64; 2]| {
        let [i, j] = pl.pairs[k];
        *slot = pair_vector::<PER, BES, VEL>(
            law,
            side,
            inv,
            &consts[k],
            pl.flags[k],
            i as usize,
            j as usize,
            x,
            v,
        );
    };
    if parallel {
        buf.par_iter_mut()
            .enumerate()
            .with_min_len(4096)
            .for_each(|(k, s)| pair(k, s));
    } else {
        buf.iter_mut().enumerate().for_each(|(k, s)| pair(k, s));
    }
}

/// Call `$f::<PER, BES, VEL>($args)` for the runtime values of the three switches.
macro_rules! dispatch {
    ($f:ident, $per:expr, $bes:expr, $vel:expr, $($args:expr),*) => {
        match ($per, $bes, $vel) {
            (true, false, false) => $f::<true, false, false>($($args),*),
            (true, false, true) => $f::<true, false, true>($($args),*),
            (true, true, false) => $f::<true, true, false>($($args),*),
            (true, true, true) => $f::<true, true, true>($($args),*),
            (false, false, false) => $f::<false, false, false>($($args),*),
            (false, false, true) => $f::<false, false, true>($($args),*),
            (false, true, false) => $f::<false, true, false>($($args),*),
            (false, true, true) => $f::<false, true, true>($($args),*),
        }
    };
}

impl ForceField {
    /// Total force on every particle. `v` is `None` in the overdamped model
    /// and in the conservative part of the damping split (velocity-dependent
    /// pair terms and drag then vanish). `buf` is scratch for the parallel
    /// path (resized when needed). See the module doc for the two paths.
    #[allow(clippy::too_many_arguments)]
    pub fn eval(
        &self,
        p: &Particles,
        bbox: &SimBox,
        pl: &PairList,
        consts: &[PairConst],
        x: &[[f64; 2]],
        v: Option<&[[f64; 2]]>,
        out: &mut [[f64; 2]],
        buf: &mut Vec<[f64; 2]>,
    ) {
        if pl.pairs.len() >= PAR_MIN_PAIRS {
            self.eval_two_pass(p, bbox, pl, consts, x, v, out, buf, true);
        } else {
            self.eval_fused(p, bbox, pl, consts, x, v, out);
        }
    }

    /// The serial fused pass (scatter with a running sum).
    #[allow(clippy::too_many_arguments)]
    pub fn eval_fused(
        &self,
        p: &Particles,
        bbox: &SimBox,
        pl: &PairList,
        consts: &[PairConst],
        x: &[[f64; 2]],
        v: Option<&[[f64; 2]]>,
        out: &mut [[f64; 2]],
    ) {
        let law = Law::of(self);
        let vs = v.unwrap_or(&[]);
        dispatch!(
            fused,
            bbox.is_periodic(),
            law.bessel,
            v.is_some(),
            &law,
            bbox,
            pl,
            consts,
            x,
            vs,
            out
        );
        if let (true, Some(v)) = (self.drag, v) {
            for ((f, &z), vi) in out.iter_mut().zip(&p.zeta).zip(v) {
                let d = drag::force(z, *vi);
                f[0] += d[0];
                f[1] += d[1];
            }
        }
    }

    /// The two-pass evaluation (pair buffer, then CSR gather), in parallel
    /// when `parallel`.
    #[allow(clippy::too_many_arguments)]
    pub fn eval_two_pass(
        &self,
        p: &Particles,
        bbox: &SimBox,
        pl: &PairList,
        consts: &[PairConst],
        x: &[[f64; 2]],
        v: Option<&[[f64; 2]]>,
        out: &mut [[f64; 2]],
        buf: &mut Vec<[f64; 2]>,
        parallel: bool,
    ) {
        let law = Law::of(self);
        buf.resize(pl.pairs.len(), [0.0; 2]);
        let vs = v.unwrap_or(&[]);
        dispatch!(
            pair_pass,
            bbox.is_periodic(),
            law.bessel,
            v.is_some(),
            &law,
            bbox,
            pl,
            consts,
            x,
            vs,
            buf,
            parallel
        );
        let buf = &*buf;
        let gather = |i: usize, f: &mut [f64; 2]| {
            let mut acc = [0.0; 2];
            for &e in pl.incident(i) {
                let fe = buf[(e >> 1) as usize];
                if e & 1 == 0 {
                    acc[0] += fe[0];
                    acc[1] += fe[1];
                } else {
                    acc[0] -= fe[0];
                    acc[1] -= fe[1];
                }
            }
            if let (true, Some(v)) = (self.drag, v) {
                let d = drag::force(p.zeta[i], v[i]);
                acc[0] += d[0];
                acc[1] += d[1];
            }
            *f = acc;
        };
        if parallel {
            out.par_iter_mut()
                .enumerate()
                .with_min_len(2048)
                .for_each(|(i, f)| gather(i, f));
        } else {
            out.iter_mut().enumerate().for_each(|(i, f)| gather(i, f));
        }
    }

    /// Position-independent constants of the short-range pairs of `pl` for
    /// the damping split, in colour order (see the module doc). Empty when
    /// no velocity-dependent pair force is on.
    pub fn damping_consts(&self, p: &Particles, pl: &PairList) -> Vec<DampConst> {
        let dashpot = self.contact.filter(|c| c.beta != 0.0);
        if dashpot.is_none() && self.lubrication.is_none() {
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
            let (ri, rj) = (p.radius[iu], p.radius[ju]);
            let rsum = ri + rj;
            let r_red = ri * rj / rsum;
            let (mi, mj) = (p.mass[iu], p.mass[ju]);
            let m_red = mi * mj / (mi + mj);
            let (lub, range) = self.lubrication.map_or((0.0, 0.0), |l| l.prefactor(r_red));
            // a hair wider, so that every skipped pair has gap ≥ range exactly
            let reach = (rsum + range.max(0.0)) * (1.0 + 1e-12);
            colored.push((
                color,
                DampConst {
                    i,
                    j,
                    rsum,
                    reach2: reach * reach,
                    dash_rate: dashpot.map_or(0.0, |c| c.damping(m_red) / m_red),
                    lub_rate: lub / m_red,
                    range,
                    ai: m_red / mi,
                    aj: m_red / mj,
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
    /// Contact dashpot 2β sqrt(m_ij k_p) / m_ij (in overlap), 1/s.
    pub dash_rate: f64,
    /// Lubrication 6πμ R_ij² / m_ij (divide by the floored gap), m/s.
    pub lub_rate: f64,
    /// Lubrication range, m.
    pub range: f64,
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
/// with damping coefficient c = dashpot (overlap) + lubrication (where it
/// acts), the formulas of [`ForceField::pair_damping`]; pairs with c = 0
/// are left out. `through` keeps lubrication on in overlap.
pub fn damped_pairs(
    consts: &[DampConst],
    bbox: &SimBox,
    x: &[[f64; 2]],
    tau: f64,
    lub: Option<(f64, bool)>,
    out: &mut Vec<DampedPair>,
) {
    out.clear();
    if bbox.is_periodic() {
        damped_pairs_in::<true>(consts, bbox, x, tau, lub, out);
    } else {
        damped_pairs_in::<false>(consts, bbox, x, tau, lub, out);
    }
}

fn damped_pairs_in<const PER: bool>(
    consts: &[DampConst],
    bbox: &SimBox,
    x: &[[f64; 2]],
    tau: f64,
    lub: Option<(f64, bool)>,
    out: &mut Vec<DampedPair>,
) {
    let (side, inv) = (bbox.side, 1.0 / bbox.side);
    let (lub_on, min_gap, through) = match lub {
        Some((m, t)) => (true, m, t),
        None => (false, 0.0, false),
    };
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
        let mut rate = if gap < 0.0 { d.dash_rate } else { 0.0 };
        if lub_on && !(gap >= d.range || (gap <= 0.0 && !through)) {
            rate += d.lub_rate / gap.max(min_gap);
        }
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
    use crate::studies::performance_config::clustered_state;

    #[test]
    fn serial_and_parallel_paths_are_bit_identical() {
        // above the parallel two-pass's own chunk sizes (4096 pairs, 2048
        // particles), so that it really splits the work
        let (r, y) = clustered_state(6000, 2, &[]).unwrap();
        let mut sim = crate::simulation::Simulation::with_state(&r, 0.0, y).unwrap();
        sim.rebuild().unwrap();
        let n = r.n;
        // some velocity so that drag, dashpot and lubrication act
        for (q, v) in sim.y[2 * n..].iter_mut().enumerate() {
            *v = 0.01 * ((q * 7919 % 101) as f64 / 50.0 - 1.0);
        }
        let sys = &sim.sys;
        let x = crate::system::as_points(&sim.y[..2 * n]);
        let v = crate::system::as_points(&sim.y[2 * n..]);
        let consts = sys.forces.pair_consts(&sys.particles, &sys.pairs);
        for vel in [None, Some(v)] {
            let mut a = vec![[0.0; 2]; n];
            let mut b = vec![[1.0; 2]; n];
            let mut c = vec![[2.0; 2]; n];
            let mut buf = Vec::new();
            let f = &sys.forces;
            f.eval_fused(
                &sys.particles,
                &sys.bbox,
                &sys.pairs,
                &consts,
                x,
                vel,
                &mut a,
            );
            f.eval_two_pass(
                &sys.particles,
                &sys.bbox,
                &sys.pairs,
                &consts,
                x,
                vel,
                &mut b,
                &mut buf,
                true,
            );
            f.eval_two_pass(
                &sys.particles,
                &sys.bbox,
                &sys.pairs,
                &consts,
                x,
                vel,
                &mut c,
                &mut buf,
                false,
            );
            let bits =
                |f: &[[f64; 2]]| -> Vec<u64> { f.iter().flatten().map(|v| v.to_bits()).collect() };
            assert_eq!(bits(&a), bits(&b));
            assert_eq!(bits(&a), bits(&c));
            assert!(a.iter().any(|f| f[0] != 0.0));
        }
    }

    #[test]
    fn colours_share_no_particle() {
        let (r, y) = clustered_state(1000, 4, &[]).unwrap();
        let mut sim = crate::simulation::Simulation::with_state(&r, 0.0, y).unwrap();
        sim.rebuild().unwrap();
        let sys = &sim.sys;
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
