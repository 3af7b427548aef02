//! The hot loop of the force field: the total force on every particle
//! ([`ForceField::eval`]). The geometry of the damped pairs of the damping
//! split ([`ForceField::damping_consts`], [`super::damped_pairs`]) is in
//! `damping_split.rs`; the test of the two paths in `tests_kernel.rs`.
//!
//! ## Force evaluation: one fused pass, or two passes in parallel
//!
//! Each pair contributes F_i = s n, F_j = −s n. Below [`PAR_MIN_PAIRS`]
//! pairs (at any size with one thread) one serial pass computes s n and adds it to both particles at once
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
//! With the helper thread of the serial path (`crate::helper`) the fused
//! pass is split at a pair: the helper computes the pair vectors of the tail
//! ([`ForceField::tail_values`]), the caller runs the fused pass over the
//! head ([`ForceField::eval_head`]) and then adds the tail's vectors in pair
//! order ([`ForceField::finish_split`]): each particle again gets the same
//! terms in the same order. (Test `split_pass_is_bit_identical`.)
//!
//! Under line-of-sight screening the weight w_ij of each capillary pair
//! (`neighbors/line_of_sight.rs`) is the costly part of a pair. In the
//! serial fused pass it is computed pair by pair in the loop, or — at or
//! above [`LOS_PAR_MIN_OCCLUDERS`] candidates with more than one thread —
//! by a parallel pass over the pairs first, which the fused pass then reads:
//! the same function of the same positions, so the forces are the same bit
//! for bit. (Test `parallel_weight_pass_is_bit_identical`.)
//!
//! The force law's switches (which forces are on, Bessel or 1/L) are
//! flattened into a [`Law`] of loop-invariant [`PairLaw`]s (the form a
//! const generic), each pair's force is the sum of their
//! [`PairLaw::force`]s, and every position-independent quantity of a pair is
//! a [`PairConst`] (the laws' [`PairLaw::Const`]s) computed once per
//! neighbour build.

use super::capillary::CapillaryLaw;
use super::law::{add_force, At, PairLaw};
use super::{drag, Contact, ForceField, Lubrication, PairConst, Vdw};
use crate::neighbors::line_of_sight::{self, Occluders};
use crate::neighbors::pairlist::{PairList, CAPILLARY, SHORT};
use crate::system::{round_even, Particles, SimBox};
use rayon::prelude::*;

/// At or above this many pairs the force passes run in parallel (same
/// arithmetic either way, see the module doc). Measured on the 2-core shared
/// machine (criterion, one run, load ≈ 7, clustered paper scene): serial
/// fused / parallel two-pass = 51 / 87 µs at N = 2000, 230 / 416 µs at 8000,
/// 2.0 / 2.6 ms at 32000, 12.8 / 13.5 ms at 128000 (`benches/forces.rs`), so
/// the parallel path only starts beyond N ≈ 55000. With one rayon thread
/// the serial fused pass is used at any size (the two-pass evaluation only
/// adds the buffer's memory traffic there).
pub const PAR_MIN_PAIRS: usize = 131_072;

/// The force law's loop-invariant switches and laws (small `Copy` values,
/// so the loop holds them in registers): the capillary law of form `BES`
/// and the short-range laws, each a [`PairLaw`].
#[derive(Clone, Copy, Debug)]
struct Law<'a, const BES: bool> {
    cap: Option<CapillaryLaw<'a, BES>>,
    contact: Option<Contact>,
    vdw: Option<Vdw>,
    lub: Option<Lubrication>,
}

impl<'a, const BES: bool> Law<'a, BES> {
    fn of(ff: &'a ForceField) -> Self {
        Law {
            cap: ff.capillary.as_ref().map(|c| c.law::<BES>()),
            contact: ff.contact,
            vdw: ff.vdw,
            lub: ff.lubrication,
        }
    }

    /// The scalar pair force s (> 0 attracts), each law's
    /// [`PairLaw::force`], summed in the order capillary (times the
    /// line-of-sight weight `w`, exactly 1.0 for the other rules), contact,
    /// vdw, lubrication (the viscous lubrication only with velocities, `VEL`).
    #[inline(always)]
    fn s<const VEL: bool>(&self, c: &PairConst, flags: u8, at: &At, w: f64) -> f64 {
        let mut s = 0.0;
        if let (Some(cap), true) = (&self.cap, flags & CAPILLARY != 0) {
            s += w * cap.force(&c.capillary, at);
        }
        if flags & SHORT != 0 {
            s = add_force(s, &self.contact, &c.dashpot, at, VEL);
            s = add_force(s, &self.vdw, &c.vdw, at, VEL);
            s = add_force(s, &self.lub, &c.lubrication, at, VEL);
        }
        s
    }
}

/// Vector from `a` to `b`: the minimum image when `PER` (box side `side`,
/// `inv` = 1/side), as `SimBox::delta` computes it.
#[inline(always)]
pub(super) fn delta<const PER: bool>(side: f64, inv: f64, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let mut dx = b[0] - a[0];
    let mut dy = b[1] - a[1];
    if PER {
        dx -= side * round_even(dx * inv);
        dy -= side * round_even(dy * inv);
    }
    [dx, dy]
}

/// The geometry of a pair: `r` = x_j − x_i (minimum image), `l` = |r| and
/// `inv_l` = 1/l. The fused pass computes it a block of pairs at a time
/// ([`GEOMETRY_BLOCK`]) with the same operations, so the same bits.
#[derive(Clone, Copy)]
struct Geometry {
    r: [f64; 2],
    l: f64,
    inv_l: f64,
}

impl Geometry {
    #[inline(always)]
    fn of<const PER: bool>(side: f64, inv: f64, a: [f64; 2], b: [f64; 2]) -> Self {
        let r = delta::<PER>(side, inv, a, b);
        let l = (r[0] * r[0] + r[1] * r[1]).sqrt();
        Geometry {
            r,
            l,
            inv_l: 1.0 / l,
        }
    }
}

/// s n of pair (i, j) of geometry `g`; `PER`: periodic box, `BES`: Bessel
/// capillary form, `VEL`: velocities given (`v` is then `Some`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_vector<const PER: bool, const BES: bool, const VEL: bool>(
    law: &Law<BES>,
    side: f64,
    inv: f64,
    c: &PairConst,
    flags: u8,
    i: usize,
    j: usize,
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    los: Los,
    k: usize,
    g: Geometry,
) -> [f64; 2] {
    let Geometry { r, l, inv_l } = g;
    if l == 0.0 {
        return [0.0; 2];
    }
    let n = [r[0] * inv_l, r[1] * inv_l];
    // the line-of-sight weight along this L and n (1.0 without it)
    let w = match los {
        Los::Lists(o, q) if flags & CAPILLARY != 0 => {
            let occ = o.of(k);
            if occ.is_empty() {
                1.0
            } else {
                line_of_sight::weight_along::<PER>(side, inv, i, j, n, l, occ, x, q)
            }
        }
        Los::Given(w) if flags & CAPILLARY != 0 => w[k][0],
        _ => 1.0,
    };
    let vn = if VEL {
        (v[j][0] - v[i][0]) * n[0] + (v[j][1] - v[i][1]) * n[1]
    } else {
        0.0
    };
    let at = At {
        l,
        inv_l,
        gap: l - c.rsum,
        vn,
    };
    let s = law.s::<VEL>(c, flags, &at, w);
    [s * n[0], s * n[1]]
}

/// At or above this many line-of-sight occluder candidates, with more than
/// one rayon thread, the serial fused pass takes its weights w_ij from a
/// parallel pass over the pairs that runs first ([`LOS_PAR_MIN_LEN`] pairs a
/// task). Each weight is the same function of the same positions either way,
/// so the forces are bit-identical for any thread count. The paper scene at
/// N = 2000 has ≈ 31000 candidates (the weight pass is most of its force
/// evaluation, docs/DESIGN.md §16). Not tuned: on the shared 2-core machine
/// (load 3–5 from other jobs) two threads were slower than one at every N
/// measured, the second core being busy; the gain on a free machine is not
/// measured yet (`RAYON_NUM_THREADS=1` keeps the serial path).
pub const LOS_PAR_MIN_OCCLUDERS: usize = 8192;

/// Pairs per rayon task of the parallel weight pass.
pub const LOS_PAR_MIN_LEN: usize = 512;

/// Line-of-sight screening in the force loop: off, the candidate occluders
/// of each pair with the contact-line radii Q_k, or the weights computed
/// already (`w[k][0]` for pair k, the scratch buffer of [`ForceField::eval`]).
#[derive(Clone, Copy)]
enum Los<'a> {
    Off,
    Lists(&'a Occluders, &'a [f64]),
    Given(&'a [[f64; 2]]),
}

/// The line-of-sight weight of every pair into `w[k][0]` (1.0 for pairs
/// without the capillary flag), in parallel.
fn weights<const PER: bool>(
    bbox: &SimBox,
    pl: &PairList,
    o: &Occluders,
    q: &[f64],
    x: &[[f64; 2]],
    w: &mut [[f64; 2]],
) {
    let (side, inv) = (bbox.side, 1.0 / bbox.side);
    w.par_iter_mut()
        .enumerate()
        .with_min_len(LOS_PAR_MIN_LEN)
        .for_each(|(k, s)| {
            let [i, j] = pl.pairs[k];
            s[0] = if pl.flags[k] & CAPILLARY != 0 {
                line_of_sight::weight::<PER>(side, inv, i as usize, j as usize, o.of(k), x, q)
            } else {
                1.0
            };
        });
}

/// The serial fused pass (see the module doc), monomorphised.
#[allow(clippy::too_many_arguments)]
fn fused<const PER: bool, const BES: bool, const VEL: bool>(
    ff: &ForceField,
    bbox: &SimBox,
    pl: &PairList,
    consts: &[PairConst],
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    out: &mut [[f64; 2]],
    los: Los,
    split: usize,
) {
    let law = &Law::<BES>::of(ff);
    let (side, inv) = (bbox.side, 1.0 / bbox.side);
    out.iter_mut().for_each(|f| *f = [0.0; 2]);
    let n = out.len();
    let mut cur = usize::MAX;
    let mut acc = [0.0; 2];
    let all = pl.pairs.len().min(consts.len()).min(pl.flags.len());
    let m = all.min(split);
    let mut rs = [[0.0f64; 2]; GEOMETRY_BLOCK];
    let mut ls = [0.0f64; GEOMETRY_BLOCK];
    let mut ils = [0.0f64; GEOMETRY_BLOCK];
    let mut start = 0;
    while start < m {
        let end = (start + GEOMETRY_BLOCK).min(m);
        let b = end - start;
        // the geometry of the block first: its square roots and divisions
        // are independent, so they pipeline (and vectorise) instead of each
        // pair's waiting on its own
        for ((r, l2), &[i, j]) in rs.iter_mut().zip(&mut ls).zip(&pl.pairs[start..end]) {
            *r = delta::<PER>(side, inv, x[i as usize], x[j as usize]);
            *l2 = r[0] * r[0] + r[1] * r[1];
        }
        for l in &mut ls[..b] {
            *l = l.sqrt();
        }
        for (il, &l) in ils[..b].iter_mut().zip(&ls[..b]) {
            *il = 1.0 / l;
        }
        for t in 0..b {
            let k = start + t;
            let [i, j] = pl.pairs[k];
            let (i, j) = (i as usize, j as usize);
            if i != cur {
                if cur < n {
                    out[cur] = acc;
                }
                cur = i;
                acc = out[i];
            }
            let (c, flags) = (&consts[k], pl.flags[k]);
            let g = Geometry {
                r: rs[t],
                l: ls[t],
                inv_l: ils[t],
            };
            let f = pair_vector::<PER, BES, VEL>(law, side, inv, c, flags, i, j, x, v, los, k, g);
            acc[0] += f[0];
            acc[1] += f[1];
            out[j][0] -= f[0];
            out[j][1] -= f[1];
        }
        start = end;
    }
    if cur < n {
        out[cur] = acc;
    }
}

/// Pairs whose geometry (minimum image, L, 1/L) the serial fused pass
/// computes together before their laws: the square roots and divisions of a
/// block are independent and pipeline, where one pair at a time waited on
/// its own (about a quarter of the pass in `perf annotate`, stop 18). The
/// same operations on the same values, so the forces are the same bit for
/// bit (test `serial_and_parallel_paths_are_bit_identical`).
pub const GEOMETRY_BLOCK: usize = 32;

/// Pair `k` of `pl`: its ends and its conservative pair vector (the
/// geometry and `pair_vector`), as every per-pair pass computes it.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn pair_at<const PER: bool, const BES: bool, const VEL: bool>(
    law: &Law<BES>,
    side: f64,
    inv: f64,
    pl: &PairList,
    consts: &[PairConst],
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    los: Los,
    k: usize,
) -> (usize, usize, [f64; 2]) {
    let [i, j] = pl.pairs[k];
    let (i, j, flags) = (i as usize, j as usize, pl.flags[k]);
    let g = Geometry::of::<PER>(side, inv, x[i], x[j]);
    let f = pair_vector::<PER, BES, VEL>(law, side, inv, &consts[k], flags, i, j, x, v, los, k, g);
    (i, j, f)
}

/// The pair vectors of pairs `from`, `from` + 1, … into `buf` (one slot
/// each), monomorphised: the pair pass of the two-pass evaluation (`from`
/// = 0, every pair) and the tail of a split fused pass
/// ([`ForceField::tail_values`]).
#[allow(clippy::too_many_arguments)]
fn pair_pass<const PER: bool, const BES: bool, const VEL: bool>(
    ff: &ForceField,
    bbox: &SimBox,
    pl: &PairList,
    consts: &[PairConst],
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    (from, buf): (usize, &mut [[f64; 2]]),
    parallel: bool,
    los: Los,
) {
    let law = &Law::<BES>::of(ff);
    let (side, inv) = (bbox.side, 1.0 / bbox.side);
    let pair = |t: usize, slot: &mut [f64; 2]| {
        *slot = pair_at::<PER, BES, VEL>(law, side, inv, pl, consts, x, v, los, from + t).2;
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

/// The pairs `sub[..head]` only, scattered into `out` (zeroed first at
/// every end of all the pairs of `sub`; other entries untouched),
/// monomorphised.
#[allow(clippy::too_many_arguments)]
fn subset_pass<const PER: bool, const BES: bool, const VEL: bool>(
    ff: &ForceField,
    bbox: &SimBox,
    pl: &PairList,
    consts: &[PairConst],
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    out: &mut [[f64; 2]],
    los: Los,
    (sub, head): (&[u32], usize),
) {
    let law = &Law::<BES>::of(ff);
    let (side, inv) = (bbox.side, 1.0 / bbox.side);
    for &k in sub {
        let [i, j] = pl.pairs[k as usize];
        out[i as usize] = [0.0; 2];
        out[j as usize] = [0.0; 2];
    }
    for &k in &sub[..head.min(sub.len())] {
        let (i, j, f) = pair_at::<PER, BES, VEL>(law, side, inv, pl, consts, x, v, los, k as usize);
        out[i][0] += f[0];
        out[i][1] += f[1];
        out[j][0] -= f[0];
        out[j][1] -= f[1];
    }
}

/// The pair vectors of the pairs `sub`, in order, into `buf` (the tail of a
/// split partial pass, [`ForceField::subset_values`]), monomorphised.
#[allow(clippy::too_many_arguments)]
fn subset_values_pass<const PER: bool, const BES: bool, const VEL: bool>(
    ff: &ForceField,
    bbox: &SimBox,
    pl: &PairList,
    consts: &[PairConst],
    x: &[[f64; 2]],
    v: &[[f64; 2]],
    buf: &mut [[f64; 2]],
    los: Los,
    sub: &[u32],
) {
    let law = &Law::<BES>::of(ff);
    let (side, inv) = (bbox.side, 1.0 / bbox.side);
    for (slot, &k) in buf.iter_mut().zip(sub) {
        *slot = pair_at::<PER, BES, VEL>(law, side, inv, pl, consts, x, v, los, k as usize).2;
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
    /// Whether the capillary force is on in its Bessel form.
    fn bessel(&self) -> bool {
        self.capillary.as_ref().is_some_and(|c| c.bessel())
    }

    /// The line-of-sight data of the force loop (`None` unless the pair
    /// list carries occluders and the capillary force is on).
    fn los<'a>(&'a self, pl: &'a PairList) -> Los<'a> {
        match (&pl.occluders, &self.capillary) {
            (Some(o), Some(c)) => Los::Lists(o, &c.charge),
            _ => Los::Off,
        }
    }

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
        let threads = rayon::current_num_threads();
        if pl.pairs.len() >= PAR_MIN_PAIRS && threads > 1 {
            self.eval_two_pass(p, bbox, pl, consts, x, v, out, buf, true);
        } else {
            let mut los = self.los(pl);
            if let Los::Lists(o, q) = los {
                if o.total() >= LOS_PAR_MIN_OCCLUDERS && threads > 1 {
                    buf.resize(pl.pairs.len(), [0.0; 2]);
                    if bbox.is_periodic() {
                        weights::<true>(bbox, pl, o, q, x, buf);
                    } else {
                        weights::<false>(bbox, pl, o, q, x, buf);
                    }
                    los = Los::Given(buf);
                }
            }
            self.fused_with(p, bbox, pl, consts, x, v, out, los, usize::MAX);
        }
        self.add_far_field(bbox, x, out);
    }

    /// The pair forces of the pairs `sub` (indices into `pl`) only: `out[i]`
    /// is the total force on every particle i all of whose pairs are in
    /// `sub` (the multirate scheme's partial evaluation,
    /// `solvers/multirate/`); the ends of other pairs hold partial sums.
    /// Without drag and the far field (the caller checks
    /// [`ForceField::has_far_field`]); the same pair law and weight as
    /// [`ForceField::eval`], so such a particle's force equals the full one
    /// up to the order of the additions.
    #[allow(clippy::too_many_arguments)]
    pub fn eval_subset(
        &self,
        bbox: &SimBox,
        pl: &PairList,
        consts: &[PairConst],
        x: &[[f64; 2]],
        out: &mut [[f64; 2]],
        sub: &[u32],
    ) {
        self.eval_subset_head(bbox, pl, consts, x, out, sub, sub.len());
    }

    /// [`Self::eval_subset`] split in two: every end of the pairs `sub`
    /// zeroed and the pairs `sub[..head]` added here; the others' pair
    /// vectors come from [`Self::subset_values`] (on another thread) and are
    /// added in order by [`Self::finish_subset`]: the same additions in the
    /// same order as the whole partial pass, so the same bits.
    #[allow(clippy::too_many_arguments)]
    pub fn eval_subset_head(
        &self,
        bbox: &SimBox,
        pl: &PairList,
        consts: &[PairConst],
        x: &[[f64; 2]],
        out: &mut [[f64; 2]],
        sub: &[u32],
        head: usize,
    ) {
        dispatch!(
            subset_pass,
            bbox.is_periodic(),
            self.bessel(),
            false,
            self,
            bbox,
            pl,
            consts,
            x,
            &[],
            out,
            self.los(pl),
            (sub, head)
        );
    }

    /// The conservative pair vectors of the pairs `sub` (indices into `pl`),
    /// in order, into `buf`: they read the positions of the pairs' ends and,
    /// for a capillary pair with line-of-sight lists, of its occluder
    /// candidates, and no others ([`Self::subset_reads`]).
    pub fn subset_values(
        &self,
        bbox: &SimBox,
        pl: &PairList,
        consts: &[PairConst],
        x: &[[f64; 2]],
        sub: &[u32],
        buf: &mut Vec<[f64; 2]>,
    ) {
        buf.resize(sub.len(), [0.0; 2]);
        dispatch!(
            subset_values_pass,
            bbox.is_periodic(),
            self.bessel(),
            false,
            self,
            bbox,
            pl,
            consts,
            x,
            &[],
            buf.as_mut_slice(),
            self.los(pl),
            sub
        );
    }

    /// The particles whose positions [`Self::subset_values`] reads for the
    /// pairs `sub`: their ends and their occluder candidates, ascending.
    pub fn subset_reads(&self, pl: &PairList, sub: &[u32]) -> Vec<u32> {
        let mut reads: Vec<u32> = Vec::new();
        let lists = match self.los(pl) {
            Los::Lists(o, _) => Some(o),
            _ => None,
        };
        for &k in sub {
            reads.extend_from_slice(&pl.pairs[k as usize]);
            if let Some(o) = lists {
                reads.extend_from_slice(o.of(k as usize));
            }
        }
        reads.sort_unstable();
        reads.dedup();
        reads
    }

    /// The pair vectors `tail` of the pairs `sub` added in order to `out`
    /// (after [`Self::eval_subset_head`] over the pairs before them).
    pub fn finish_subset(
        &self,
        pl: &PairList,
        sub: &[u32],
        tail: &[[f64; 2]],
        out: &mut [[f64; 2]],
    ) {
        for (&k, f) in sub.iter().zip(tail) {
            let [i, j] = pl.pairs[k as usize];
            let (i, j) = (i as usize, j as usize);
            out[i][0] += f[0];
            out[i][1] += f[1];
            out[j][0] -= f[0];
            out[j][1] -= f[1];
        }
    }

    /// Whether a Barnes–Hut far field is part of the force (`neighbors = "all"`).
    pub fn has_far_field(&self) -> bool {
        self.capillary.as_ref().is_some_and(|c| c.far.is_some())
    }

    /// `neighbors = "all"`: add the Barnes–Hut far field of the capillary
    /// force (`capillary/far_field.rs`); nothing otherwise.
    pub fn add_far_field(&self, bbox: &SimBox, x: &[[f64; 2]], out: &mut [[f64; 2]]) {
        if let Some(c) = &self.capillary {
            if let Some(far) = &c.far {
                far.add(x, &c.charge, c.two_pi_gamma, c.form, c.q, bbox, out);
            }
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
        self.fused_with(p, bbox, pl, consts, x, v, out, self.los(pl), usize::MAX);
    }

    /// The conservative forces (no velocities, no drag) of the pairs
    /// before `split` as the serial fused pass computes them: the head of a
    /// split pass, whose tail ([`Self::tail_values`], computed on the helper
    /// thread) [`Self::finish_split`] adds. Head and tail give the same bits
    /// as [`Self::eval`] (test `split_pass_is_bit_identical`).
    #[allow(clippy::too_many_arguments)]
    pub fn eval_head(
        &self,
        p: &Particles,
        bbox: &SimBox,
        pl: &PairList,
        consts: &[PairConst],
        x: &[[f64; 2]],
        split: usize,
        out: &mut [[f64; 2]],
    ) {
        self.fused_with(p, bbox, pl, consts, x, None, out, self.los(pl), split);
    }

    /// The tail's pair vectors (pairs `split`.. of `pl`) added in order to
    /// the head's forces, then the far field: what the whole pass adds after
    /// the head, in its order.
    pub fn finish_split(
        &self,
        bbox: &SimBox,
        pl: &PairList,
        x: &[[f64; 2]],
        split: usize,
        tail: &[[f64; 2]],
        out: &mut [[f64; 2]],
    ) {
        let from = split.min(pl.pairs.len());
        for (&[i, j], f) in pl.pairs[from..].iter().zip(tail) {
            let (i, j) = (i as usize, j as usize);
            out[i][0] += f[0];
            out[i][1] += f[1];
            out[j][0] -= f[0];
            out[j][1] -= f[1];
        }
        self.add_far_field(bbox, x, out);
    }

    /// The conservative pair vectors s n of the pairs from `from` on, in
    /// order, into `buf`: the tail that [`Self::finish_split`] adds.
    pub fn tail_values(
        &self,
        bbox: &SimBox,
        pl: &PairList,
        consts: &[PairConst],
        x: &[[f64; 2]],
        from: usize,
        buf: &mut Vec<[f64; 2]>,
    ) {
        let all = pl.pairs.len().min(consts.len()).min(pl.flags.len());
        let from = from.min(all);
        buf.resize(all - from, [0.0; 2]);
        dispatch!(
            pair_pass,
            bbox.is_periodic(),
            self.bessel(),
            false,
            self,
            bbox,
            pl,
            consts,
            x,
            &[],
            (from, buf.as_mut_slice()),
            false,
            self.los(pl)
        );
    }

    /// [`Self::eval_fused`] with the line-of-sight data `los`, over the
    /// pairs before `split` (`usize::MAX`: all).
    #[allow(clippy::too_many_arguments)]
    fn fused_with(
        &self,
        p: &Particles,
        bbox: &SimBox,
        pl: &PairList,
        consts: &[PairConst],
        x: &[[f64; 2]],
        v: Option<&[[f64; 2]]>,
        out: &mut [[f64; 2]],
        los: Los,
        split: usize,
    ) {
        let vs = v.unwrap_or(&[]);
        dispatch!(
            fused,
            bbox.is_periodic(),
            self.bessel(),
            v.is_some(),
            self,
            bbox,
            pl,
            consts,
            x,
            vs,
            out,
            los,
            split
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
        buf.resize(pl.pairs.len(), [0.0; 2]);
        let vs = v.unwrap_or(&[]);
        dispatch!(
            pair_pass,
            bbox.is_periodic(),
            self.bessel(),
            v.is_some(),
            self,
            bbox,
            pl,
            consts,
            x,
            vs,
            (0, buf.as_mut_slice()),
            parallel,
            self.los(pl)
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
}
