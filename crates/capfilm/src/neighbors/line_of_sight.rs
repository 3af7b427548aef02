//! Line-of-sight screening of the capillary pairs (`capillary.screening =
//! "line-of-sight"`, docs/DESIGN.md §14).
//!
//! The paper: "The lateral capillary force occurs only between particles
//! that are within the line of sight of each other … these screening
//! methods attempt to scale the capillary force by a ratio, which is
//! dependent on the fraction of neighbouring particles that are within
//! direct line of sight." Here each capillary pair (i, j) gets a weight
//! w_ij ∈ [0, 1], the unobstructed fraction of the band of the interface
//! that joins the two contact lines, and feels w_ij · F_ij.
//!
//! ## The weight
//!
//! With t = (x_j − x_i)/L (minimum image), the band is the strip of
//! half-width h = min(Q_i, Q_j) about the segment, between the two contact
//! lines: along-coordinate a ∈ [Q_i, L − Q_j]. An occluder k (any particle
//! other than i, j) at a = (x_k − x_i)·t, perpendicular offset
//! c = |(x_k − x_i) × t|, with radius ρ_k = Q_k, covers the fraction
//!
//! ```text
//! f_k = | [−h, h] ∩ [c − ρ_k, c + ρ_k] | / (2h)                 (width)
//! g_k = clamp01((a − Q_i + ρ_k)/(2ρ_k)) · clamp01((L − Q_j + ρ_k − a)/(2ρ_k))
//! b_k = f_k g_k,        w_ij = Π_k (1 − b_k).
//! ```
//!
//! f_k is the share of the band's width in the occluder's shadow; g_k ramps
//! linearly from 0 to 1 as the occluder's disc enters the band across a
//! contact line (over one diameter). So: no occluder → w = 1; a particle
//! centred on the segment (c = 0) with ρ_k ≥ h and wholly between the
//! contact lines (Q_i + ρ_k ≤ a ≤ L − Q_j − ρ_k) → f = g = 1 → w = 0.
//!
//! **Occluder radius ρ_k = Q_k = R_k sin φ_k** (not R_k): the capillary
//! interaction is carried by the deformed interface, which particle k
//! interrupts only inside its contact line (radius Q_k at the interface
//! plane); the cap above and the part below the interface do not cut it.
//!
//! **Properties.** w is continuous and Lipschitz in every position (f and g
//! are piecewise linear, each with slope ≤ 1/(2h) resp. 1/(2ρ_k) in c resp.
//! a; no switch as a particle drifts across a line), but not C¹ at the band
//! edges. It is symmetric, w_ij = w_ji: swapping i and j maps a → L − a,
//! keeps c and h and swaps the two ramps of g. It is applied as w·s along n
//! to i and −w·s to j, so Newton's third law holds pairwise; the force
//! −∂(wU)/∂x_k on the occluders is NOT applied, so the weighted law is not
//! conservative (the overdamped energy test applies to "gabriel" and
//! "none" only). The Jacobian (`ForceField::pair_blocks`) uses w frozen at
//! the current positions times ∂s/∂L and s/L: the derivative of w is left
//! out, a W-method approximation the Rosenbrock methods tolerate (their
//! order conditions do not need the exact Jacobian: ROS34PW2 and RODASP
//! are W-methods here).
//!
//! ## Occluder candidates
//!
//! The weight is evaluated at every right-hand side from the current
//! positions; only the candidate occluders of each pair are frozen between
//! rebuilds, like the capillary pairs. They come from a grid of cells
//! (side ≥ the reach) walked along the segment: every particle whose centre
//! lies within reach = 2 Q_max + 2 d of the segment at the build
//! ([`occluder_reach`]), where Q_max is the largest contact-line radius and
//! d the displacement that triggers a re-triangulation. Until that trigger
//! no particle has moved more than d, so the distance of any particle to
//! any segment changes by at most 2d. An occluder k blocks nothing (b_k = 0
//! exactly, so dropping it leaves the product w bit for bit the same)
//! unless |c| < h + ρ_k and Q_i − ρ_k < a < L − Q_j + ρ_k: beside the
//! segment its distance is |c| < h + ρ_k ≤ 2 Q_max, and beyond an end it is
//! below √((ρ_k − h)² + (h + ρ_k)²) = √(2h² + 2ρ_k²) ≤ 2 Q_max (h ≤ Q_i, Q_j).
//! So every occluder that can touch the band is in the list at every state
//! the displacement trigger has passed (the start of every step, and every
//! state of a step that moves no particle beyond d): the same guarantee as
//! the short-range lists and their skin. The stage states of an attempt that
//! moves particles farther (large rejected attempts of the adaptive
//! engines) see the candidates of the build, like the short-range forces.
//! Until 2026-12-18 the reach was 2 R_max + 2 d (R ≥ Q): 2 (R_max − Q_max)
//! more slack for such attempts, and on the paper scene (N = 2000, φ = 30°:
//! reach 250 nm against 150 nm now) 1406 candidates against 80 at the random
//! start and 31006 against 430 in the clustered film; the fixed-step,
//! inertial Rosenbrock and multirate runs of `scripts/check-outputs.sh` are
//! bit-identical under both reaches, overdamped dopri5 and Rosenbrock runs at
//! rtol 1e-2 are not (their large rejected attempts move particles past
//! either reach).

use crate::helper::{Lane, Task};
use crate::system::{floor_i64, round_even, SimBox};
use std::sync::Arc;

/// Candidate occluders of each capillary pair of a pair list, CSR by pair
/// index (pairs without the capillary flag have none).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Occluders {
    start: Vec<u32>,
    occ: Vec<u32>,
}

impl Occluders {
    /// The candidate occluders of pair `k`.
    #[inline]
    pub fn of(&self, k: usize) -> &[u32] {
        &self.occ[self.start[k] as usize..self.start[k + 1] as usize]
    }

    /// Total number of (pair, occluder) candidates.
    pub fn total(&self) -> usize {
        self.occ.len()
    }

    /// Candidates of `pairs` (those with `is_cap[k]`) at positions `x`:
    /// every particle other than i, j whose centre lies within `reach` of
    /// segment i–j (minimum image). Sorted per pair, deterministic.
    pub fn build(
        x: &[[f64; 2]],
        bbox: &SimBox,
        pairs: &[[u32; 2]],
        is_cap: impl Fn(usize) -> bool,
        reach: f64,
    ) -> Self {
        let mut start = Vec::with_capacity(pairs.len() + 1);
        let mut occ = Vec::new();
        start.push(0u32);
        if x.is_empty() || reach <= 0.0 || !reach.is_finite() {
            start.resize(pairs.len() + 1, 0);
            return Occluders { start, occ };
        }
        Grid::new(x, bbox, reach).walk(x, pairs, &is_cap, &mut start, &mut occ);
        Occluders { start, occ }
    }

    /// [`build`](Self::build) for every pair of `pairs`, the second half of
    /// them walked on the helper thread (`crate::helper`) when there is one:
    /// the same lists, bit for bit (each pair's list depends on the pair
    /// alone; the halves are joined in order).
    pub fn build_all(x: &[[f64; 2]], bbox: &SimBox, pairs: &[[u32; 2]], reach: f64) -> Self {
        let all = |_: usize| true;
        let helper = crate::helper::available(pairs.len());
        let (Some(helper), false) = (helper, x.is_empty() || reach <= 0.0 || !reach.is_finite())
        else {
            return Self::build(x, bbox, pairs, all, reach);
        };
        let grid = Arc::new(Grid::new(x, bbox, reach));
        let half = pairs.len() / 2;
        let mut lane = Lane::new(Walk {
            grid: Arc::clone(&grid),
            x: x.to_vec(),
            pairs: pairs[half..].to_vec(),
            start: Vec::with_capacity(pairs.len() - half),
            occ: Vec::new(),
        });
        let sent = lane.send(helper);
        let mut start = Vec::with_capacity(pairs.len() + 1);
        let mut occ = Vec::new();
        start.push(0u32);
        grid.walk(x, &pairs[..half], &all, &mut start, &mut occ);
        let fresh = || Walk {
            grid: Arc::clone(&grid),
            x: Vec::new(),
            pairs: Vec::new(),
            start: Vec::new(),
            occ: Vec::new(),
        };
        match lane.wait(fresh) {
            Some(w) if sent => {
                let off = occ.len() as u32;
                start.extend(w.start.iter().map(|s| s + off));
                occ.extend_from_slice(&w.occ);
            }
            _ => grid.walk(x, &pairs[half..], &all, &mut start, &mut occ),
        }
        Occluders { start, occ }
    }
}

/// The walk of some pairs over a grid, on the helper thread.
struct Walk {
    grid: Arc<Grid>,
    x: Vec<[f64; 2]>,
    pairs: Vec<[u32; 2]>,
    start: Vec<u32>,
    occ: Vec<u32>,
}

impl Task for Walk {
    fn run(&mut self) {
        let all = |_: usize| true;
        self.grid
            .walk(&self.x, &self.pairs, &all, &mut self.start, &mut self.occ);
    }
}

/// The walk's cheap rejections of a visited centre p (relative to end i of
/// a segment d of length l): beside the line, |p × d| > `√side2`, or beyond
/// an end, p·d < −`end` or p·d > l² + `end`. Each implies a distance from
/// the line, or from the nearer end, above the reach, so the exact test
/// (`within_reach`) would reject p as well: the kept set is the same. The
/// margin is 1e-6 of the reach where the rounding of the cross and dot
/// products (≤ 2 ε |p| l, and |p| ≤ `bound` for every centre of a visited
/// cell) is far below it, which holds for any segment shorter than ~10⁷
/// reaches; otherwise a factor 2 (a state far outside any box).
struct Prefilter {
    side2: f64,
    end: f64,
}

impl Prefilter {
    #[inline(always)]
    fn new(l: f64, reach: f64, cell: f64, hi2: f64) -> Self {
        let bound = 1.5 * l + 3.0 * (reach + 2.0 * cell);
        let margin = if bound <= 1e7 * reach {
            1.0 + 1e-6
        } else {
            2.0
        };
        Prefilter {
            side2: margin * margin * hi2 * l * l,
            end: margin * reach * l,
        }
    }
}

/// The grid of cells the pairs' walk visits (see [`Occluders::build`]).
struct Grid {
    bbox: SimBox,
    reach: f64,
    cell: f64,
    origin: [f64; 2],
    dims: [i64; 2],
    /// Particles by cell, CSR.
    cstart: Vec<u32>,
    ids: Vec<u32>,
    /// The positions folded into the box (`SimBox::wrap`; as given when
    /// open), once per grid rather than once per pair.
    xw: Vec<[f64; 2]>,
}

impl Grid {
    fn new(x: &[[f64; 2]], bbox: &SimBox, reach: f64) -> Self {
        let per = bbox.is_periodic();
        // A flat grid of cells of side ≥ reach and ≥ the mean spacing
        // √(area / N) (about one particle a cell: finer cells are mostly
        // empty and each costs a visit; periodic: an integer number per
        // side; open: over the bounding box of the points), counting sorted;
        // each pair visits the cells its band can reach, then keeps the
        // centres within `reach`. The kept set does not depend on the grid.
        let finite = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
        let (cell, origin, dims) = if per {
            let spacing = bbox.side / (x.len() as f64).sqrt();
            let n = ((bbox.side / reach.max(spacing)).floor() as i64).clamp(1, 1 << 12);
            (bbox.side / n as f64, [0.0, 0.0], [n, n])
        } else {
            let (lo, hi) = crate::system::finite_bounds(x);
            // at most ~N cells
            let cap = (x.len() as f64).sqrt().ceil().max(1.0);
            let cell = reach.max((hi[0] - lo[0]) / cap).max((hi[1] - lo[1]) / cap);
            let nx = ((hi[0] - lo[0]) / cell).floor() as i64 + 1;
            let ny = ((hi[1] - lo[1]) / cell).floor() as i64 + 1;
            (cell, lo, [nx, ny])
        };
        let coord = |v: f64, a: usize| -> i64 { floor_i64((v - origin[a]) / cell) };
        let xw: Vec<[f64; 2]> = if per {
            x.iter().map(|&p| bbox.wrap(p)).collect()
        } else {
            x.to_vec()
        };
        let slot = |(p, w): (&[f64; 2], &[f64; 2])| -> Option<usize> {
            if !finite(p) {
                return None;
            }
            let p = *w;
            let a = coord(p[0], 0).clamp(0, dims[0] - 1);
            let b = coord(p[1], 1).clamp(0, dims[1] - 1);
            Some((b * dims[0] + a) as usize)
        };
        let ncells = (dims[0] * dims[1]) as usize;
        let mut cstart = vec![0u32; ncells + 1];
        let slots: Vec<Option<usize>> = x.iter().zip(&xw).map(slot).collect();
        for c in slots.iter().flatten() {
            cstart[c + 1] += 1;
        }
        for c in 0..ncells {
            cstart[c + 1] += cstart[c];
        }
        let mut fill = cstart.clone();
        let mut ids = vec![0u32; cstart[ncells] as usize];
        for (k, c) in slots.iter().enumerate() {
            if let Some(c) = c {
                ids[fill[*c] as usize] = k as u32;
                fill[*c] += 1;
            }
        }
        Grid {
            bbox: *bbox,
            reach,
            cell,
            origin,
            dims,
            cstart,
            ids,
            xw,
        }
    }

    /// The candidates of each of `pairs` (those with `is_cap[k]`, k the
    /// index in `pairs`), appended to `occ`, each pair's end to `start`.
    fn walk(
        &self,
        x: &[[f64; 2]],
        pairs: &[[u32; 2]],
        is_cap: &dyn Fn(usize) -> bool,
        start: &mut Vec<u32>,
        occ: &mut Vec<u32>,
    ) {
        let Grid {
            bbox,
            reach,
            cell,
            origin,
            dims,
            ref cstart,
            ref ids,
            ref xw,
        } = *self;
        let bbox = &bbox;
        let per = bbox.is_periodic();
        let finite = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
        let coord = |v: f64, a: usize| -> i64 { floor_i64((v - origin[a]) / cell) };
        // squared-distance bounds of the reach test (`within_reach`)
        let (lo2, hi2) = (reach * reach * (1.0 - 1e-12), reach * reach * (1.0 + 1e-12));
        // the minimum image as `SimBox::delta` computes it (the same
        // arithmetic, the inverse side hoisted out of the loop)
        let (side, inv_side) = (bbox.side, 1.0 / bbox.side);
        let image = |a: [f64; 2], b: [f64; 2]| -> [f64; 2] {
            if per {
                delta::<true>(side, inv_side, a, b)
            } else {
                delta::<false>(side, inv_side, a, b)
            }
        };
        let mut cand: Vec<u32> = Vec::new();
        for (k, &[i, j]) in pairs.iter().enumerate() {
            if is_cap(k) {
                let (iu, ju) = (i as usize, j as usize);
                let pi = xw[iu];
                let d = bbox.delta(pi, x[ju]);
                // (a square root, not `hypot`: l only places the band, whose
                // candidates the exact test below decides with a margin)
                let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
                let l2 = l * l;
                cand.clear();
                let Prefilter { side2, end } = Prefilter::new(l, reach, cell, hi2);
                if finite(&pi) && l.is_finite() {
                    let range = |a: usize| {
                        let (u, v) = (pi[a], pi[a] + d[a]);
                        (coord(mn(u, v) - reach, a), coord(mx(u, v) + reach, a))
                    };
                    // at most one sweep of the grid per axis, whatever the
                    // segment's length (a diverging state can make it huge)
                    let bound = |(lo, hi): (i64, i64), n: i64| -> (i64, i64) {
                        if per {
                            if hi.saturating_sub(lo) >= n - 1 {
                                (0, n - 1)
                            } else {
                                (lo, hi)
                            }
                        } else {
                            (lo.max(0), hi.min(n - 1))
                        }
                    };
                    let (cols, rows) = (range(0), range(1));
                    let ((a0, a1), (b0, b1)) = (bound(cols, dims[0]), bound(rows, dims[1]));
                    // Each row of cells visits only the columns the band can
                    // reach there: the segment's points within `reach` (and
                    // one cell, for rounding) of the row's strip, grown by
                    // `reach` and one cell in x. A superset of the band, so
                    // the kept set is the same as over the whole bounding
                    // box. Periodic, not when the rows or columns wrapped (a
                    // segment about as long as the box): then every row
                    // takes the bounding box.
                    // (A band over at most two rows and three columns of
                    // cells — most Delaunay edges — takes its whole bounding
                    // box: a superset again, cheaper than the per-row
                    // arithmetic.)
                    let small = b1 - b0 <= 1 && a1 - a0 <= 2;
                    let restrict = !small && (!per || ((a0, a1) == cols && (b0, b1) == rows));
                    let columns = |b: i64| -> Option<(i64, i64)> {
                        if !restrict {
                            return Some((a0, a1));
                        }
                        let margin = reach + cell;
                        let (y0, y1) = (
                            origin[1] + b as f64 * cell - margin,
                            origin[1] + (b + 1) as f64 * cell + margin,
                        );
                        let (t0, t1) = if d[1] != 0.0 {
                            let (u, v) = ((y0 - pi[1]) / d[1], (y1 - pi[1]) / d[1]);
                            (mx(mn(u, v), 0.0), mn(mx(u, v), 1.0))
                        } else if pi[1] >= y0 && pi[1] <= y1 {
                            (0.0, 1.0)
                        } else {
                            return None;
                        };
                        if t0 > t1 {
                            return None;
                        }
                        let (u, v) = (pi[0] + t0 * d[0], pi[0] + t1 * d[0]);
                        let lo = coord(mn(u, v) - reach, 0) - 1;
                        let hi = coord(mx(u, v) + reach, 0) + 1;
                        Some(bound((lo.max(a0), hi.min(a1)), dims[0]))
                    };
                    // the reach test first, then sort the (fewer) kept ones;
                    // the visited cells are distinct, so every particle is
                    // met once (the dedup only guards that)
                    for b in b0..=b1 {
                        let bb = wrap_index(b, dims[1]);
                        let Some((a0, a1)) = columns(b) else {
                            continue;
                        };
                        // the row's cells a0..=a1 in at most two runs of
                        // consecutive cells (two when periodic and wrapped),
                        // each one slice of `ids`: no per-cell overhead
                        let mut a = a0;
                        while a <= a1 {
                            let aa = wrap_index(a, dims[0]);
                            let run = (a1 - a + 1).min(dims[0] - aa);
                            a += run;
                            let c = (bb * dims[0] + aa) as usize;
                            let e = c + run as usize;
                            for &o in &ids[cstart[c] as usize..cstart[e] as usize] {
                                if o == i || o == j {
                                    continue;
                                }
                                let p = image(pi, x[o as usize]);
                                // most visited centres lie beside the
                                // segment's line or beyond its ends by more
                                // than the reach: then they are beyond the
                                // reach from the segment, and the exact test
                                // below would reject them (`Prefilter`)
                                let cross = p[0] * d[1] - p[1] * d[0];
                                if cross * cross > side2 {
                                    continue;
                                }
                                let along = p[0] * d[0] + p[1] * d[1];
                                if along < -end || along > l2 + end {
                                    continue;
                                }
                                if within_reach(p, d, l, reach, lo2, hi2) {
                                    cand.push(o);
                                }
                            }
                        }
                    }
                    if cand.len() > 1 {
                        cand.sort_unstable();
                        cand.dedup();
                    }
                }
                occ.extend_from_slice(&cand);
            }
            start.push(occ.len() as u32);
        }
    }
}

impl Occluders {
    /// The candidates of `cap` (built for the capillary list alone, in its
    /// order) re-indexed onto a merged pair list whose capillary pairs are
    /// `cap` in the same order (`flags`: which pairs are capillary).
    pub fn remap(&self, flags: &[u8], capillary: u8) -> Self {
        let mut start = Vec::with_capacity(flags.len() + 1);
        let mut occ = Vec::with_capacity(self.occ.len());
        start.push(0u32);
        let mut c = 0usize;
        for &f in flags {
            if f & capillary != 0 && c + 1 < self.start.len() {
                occ.extend_from_slice(self.of(c));
                c += 1;
            }
            start.push(occ.len() as u32);
        }
        Occluders { start, occ }
    }
}

/// `a.rem_euclid(n)` without the integer division where `a` is in the
/// grid already (most visits; `n` > 0).
#[inline(always)]
fn wrap_index(a: i64, n: i64) -> i64 {
    if (0..n).contains(&a) {
        a
    } else {
        a.rem_euclid(n)
    }
}

/// The candidate reach of the occluder lists (module doc): 2 Q_max + 2 d,
/// `q_max` the largest occluder (contact-line) radius and `d` the
/// re-triangulation displacement, grown by a relative 1e-9 so that rounding
/// in the displacement test cannot drop an occluder at the bound (an extra
/// candidate only multiplies w by exactly 1).
pub fn occluder_reach(q_max: f64, d: f64) -> f64 {
    (2.0 * q_max + 2.0 * d) * (1.0 + 1e-9)
}

/// Distance of point `p` from the segment 0 → `d` (length `l`).
fn segment_distance(p: [f64; 2], d: [f64; 2], l: f64) -> f64 {
    if l == 0.0 {
        return p[0].hypot(p[1]);
    }
    let t = ((p[0] * d[0] + p[1] * d[1]) / (l * l)).clamp(0.0, 1.0);
    (p[0] - t * d[0]).hypot(p[1] - t * d[1])
}

/// `segment_distance(p, d, l) <= reach`, decided on the squared distance
/// where it is clear by a margin (`lo2`, `hi2`: reach² × (1 ∓ 1e-12); the
/// squared sum and `hypot` differ by a few ulp), else by `segment_distance`
/// itself: the same answer, without a `hypot` per candidate.
#[inline(always)]
fn within_reach(p: [f64; 2], d: [f64; 2], l: f64, reach: f64, lo2: f64, hi2: f64) -> bool {
    if l != 0.0 {
        // (clamp01: the same t for finite values, which these are, the sign
        // of a zero aside, which p − t d does not see)
        let t = clamp01((p[0] * d[0] + p[1] * d[1]) / (l * l));
        let e = [p[0] - t * d[0], p[1] - t * d[1]];
        let s2 = e[0] * e[0] + e[1] * e[1];
        if s2 < lo2 {
            return true;
        }
        if s2 > hi2 {
            return false;
        }
    }
    segment_distance(p, d, l) <= reach
}

/// min(a, b) for finite values: one `minsd` (`f64::min` adds NaN handling;
/// on finite inputs the two agree, up to the sign of a zero result, which
/// cannot change w: such a zero only enters as 1 − (±0) = 1 or 0 · x).
#[inline(always)]
fn mn(a: f64, b: f64) -> f64 {
    if a < b {
        a
    } else {
        b
    }
}

/// max(a, b) for finite values (see [`mn`]).
#[inline(always)]
fn mx(a: f64, b: f64) -> f64 {
    if a > b {
        a
    } else {
        b
    }
}

#[inline(always)]
fn clamp01(x: f64) -> f64 {
    mn(mx(x, 0.0), 1.0)
}

/// The blocked fraction b_k of one occluder (module doc): `a`, `c` its
/// along and perpendicular coordinates, `rho` its radius, `h` the band's
/// half-width, `qi`, `qj` the contact-line radii of the pair, `l` = L.
///
/// Branch-free (it runs once per candidate occluder at every right-hand
/// side, most of a line-of-sight force evaluation on a cut-off): where the
/// occluder misses the band's width (width = 0) f is exactly 0 and f g = 0
/// for the finite g, as the early return of the branching form gave;
/// ρ ≤ 0 or h ≤ 0 blocks nothing. Equal to that form bit for bit on finite
/// inputs (test `branch_free_blocked_matches_the_branching_form`).
#[inline(always)]
pub fn blocked(a: f64, c: f64, rho: f64, h: f64, qi: f64, qj: f64, l: f64) -> f64 {
    let c = c.abs();
    let width = mx(mn(c + rho, h) - mx(c - rho, -h), 0.0);
    let f = mn(width / (2.0 * h), 1.0);
    let inv = 0.5 / rho;
    let g = clamp01((a - qi + rho) * inv) * clamp01((l - qj + rho - a) * inv);
    if rho > 0.0 && h > 0.0 {
        f * g
    } else {
        0.0
    }
}

/// w_ij of the pair (i, j) with candidate occluders `occ` at positions `x`
/// (module doc), `q` the contact-line radii Q_k. `PER`: periodic box of
/// side `side` (`inv` = 1/side), minimum images as `SimBox::delta`. L and
/// the unit vector as the force kernel computes them (`weight_along`).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn weight<const PER: bool>(
    side: f64,
    inv: f64,
    i: usize,
    j: usize,
    occ: &[u32],
    x: &[[f64; 2]],
    q: &[f64],
) -> f64 {
    if occ.is_empty() {
        return 1.0;
    }
    let d = delta::<PER>(side, inv, x[i], x[j]);
    let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
    if l == 0.0 {
        return 1.0;
    }
    let inv_l = 1.0 / l;
    weight_along::<PER>(side, inv, i, j, [d[0] * inv_l, d[1] * inv_l], l, occ, x, q)
}

/// [`weight`] of the pair (i, j) at distance `l` along the unit vector `t`
/// from i to j (the force kernel's L and n, so that the pair's geometry is
/// computed once per pair).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn weight_along<const PER: bool>(
    side: f64,
    inv: f64,
    i: usize,
    j: usize,
    t: [f64; 2],
    l: f64,
    occ: &[u32],
    x: &[[f64; 2]],
    q: &[f64],
) -> f64 {
    let (qi, qj) = (q[i], q[j]);
    let h = qi.min(qj);
    let mut w = 1.0;
    for &o in occ {
        let o = o as usize;
        let p = delta::<PER>(side, inv, x[i], x[o]);
        let a = p[0] * t[0] + p[1] * t[1];
        let c = p[0] * t[1] - p[1] * t[0];
        // the factors are in [0, 1]: once 0 the product stays exactly 0
        // (finite states), so no test per candidate for an early stop
        w *= 1.0 - blocked(a, c, q[o], h, qi, qj, l);
    }
    w
}

/// Minimum-image vector from `a` to `b` (as `SimBox::delta`).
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

/// [`weight`] for any box (tests, Jacobian, diagnostics).
pub fn weight_in(bbox: &SimBox, i: usize, j: usize, occ: &[u32], x: &[[f64; 2]], q: &[f64]) -> f64 {
    let (s, inv) = (bbox.side, 1.0 / bbox.side);
    if bbox.is_periodic() {
        weight::<true>(s, inv, i, j, occ, x, q)
    } else {
        weight::<false>(s, inv, i, j, occ, x, q)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::Boundary;

    fn open() -> SimBox {
        SimBox::new(1.0e3, Boundary::Open)
    }

    /// All-particle weight of (i, j) (every other particle a candidate).
    fn w_all(x: &[[f64; 2]], q: &[f64], i: usize, j: usize) -> f64 {
        let occ: Vec<u32> = (0..x.len() as u32)
            .filter(|&k| k as usize != i && k as usize != j)
            .collect();
        weight_in(&open(), i, j, &occ, x, q)
    }

    // Units: R = 1, φ = 30° → Q = R sin φ = 0.5.
    const Q: f64 = 0.5;

    /// The branching form of [`blocked`] as first written (early returns,
    /// `f64::min`/`max`/`clamp`): the reference of the branch-free one.
    fn blocked_branching(a: f64, c: f64, rho: f64, h: f64, qi: f64, qj: f64, l: f64) -> f64 {
        if rho <= 0.0 || h <= 0.0 {
            return 0.0;
        }
        let c = c.abs();
        let width = ((c + rho).min(h) - (c - rho).max(-h)).max(0.0);
        if width == 0.0 {
            return 0.0;
        }
        let f = (width / (2.0 * h)).min(1.0);
        let inv = 0.5 / rho;
        let g =
            (((a - qi + rho) * inv).clamp(0.0, 1.0)) * (((l - qj + rho - a) * inv).clamp(0.0, 1.0));
        f * g
    }

    #[test]
    fn branch_free_blocked_matches_the_branching_form() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let mut cases = 0;
        for k in 0..200_000 {
            let (qi, qj) = (rng.random_range(0.2..1.5), rng.random_range(0.2..1.5));
            let h = if k % 97 == 0 { 0.0 } else { f64::min(qi, qj) };
            let rho = match k % 89 {
                0 => 0.0,
                1 => -0.3,
                _ => rng.random_range(0.1..1.6),
            };
            let l = rng.random_range(0.5..12.0);
            // exact edges too: the band's side and the contact-line ramps
            let c = match k % 5 {
                0 => h + rho,
                1 => -(h + rho),
                2 => 0.0,
                _ => rng.random_range(-4.0..4.0),
            };
            let a = match k % 7 {
                0 => qi - rho,
                1 => l - qj + rho,
                _ => rng.random_range(-3.0..l + 3.0),
            };
            let (x, y) = (
                1.0 - blocked(a, c, rho, h, qi, qj, l),
                1.0 - blocked_branching(a, c, rho, h, qi, qj, l),
            );
            assert_eq!(
                x.to_bits(),
                y.to_bits(),
                "a {a} c {c} rho {rho} h {h} qi {qi} qj {qj} l {l}"
            );
            cases += (y != 1.0) as usize;
        }
        assert!(cases > 10_000, "only {cases} blocking cases");
    }

    #[test]
    fn no_occluder_gives_one() {
        let x = [[0.0, 0.0], [3.0, 0.0], [1.5, 5.0]];
        let q = [Q; 3];
        assert_eq!(weight_in(&open(), 0, 1, &[], &x, &q), 1.0);
        // a far particle in the list: c = 5 > h + ρ = 1 → b = 0 exactly
        assert_eq!(w_all(&x, &q, 0, 1), 1.0);
    }

    #[test]
    fn centred_occluder_wider_than_band_gives_zero() {
        // Straight touching chain A(0)–B(2)–C(4): band a ∈ [0.5, 3.5],
        // half-width h = 0.5; B at a = 2, c = 0, ρ = 0.5 ≥ h: f = 1,
        // g = clamp01((2 − 0.5 + 0.5)/1)·clamp01((4 − 0.5 + 0.5 − 2)/1) = 1.
        let x = [[0.0, 0.0], [2.0, 0.0], [4.0, 0.0]];
        assert_eq!(w_all(&x, &[Q; 3], 0, 2), 0.0);
        // a wider occluder (ρ = 0.8 > h), off-centre by 0.2: still covers [−h, h]
        let x = [[0.0, 0.0], [2.0, 0.2], [4.0, 0.0]];
        assert_eq!(w_all(&x, &[Q, 0.8, Q], 0, 2), 0.0);
    }

    #[test]
    fn bent_chain_hand_value() {
        // A = (0,0), C = (3,0), B = (1.5, 0.75): L = 3, h = 0.5, band a ∈ [0.5, 2.5].
        // B: a = 1.5, c = 0.75, ρ = 0.5: shadow [0.25, 1.25] ∩ [−0.5, 0.5]
        // = [0.25, 0.5], width 0.25 → f = 0.25/1 = 0.25;
        // g = clamp01((1.5 − 0.5 + 0.5)/1)·clamp01((3 − 0.5 + 0.5 − 1.5)/1) = 1
        // → w = 1 − 0.25 = 0.75. (Angle ABC = 2·atan(1.5/0.75) = 126.9° > 90°:
        // Gabriel screens A–C.)
        let x = [[0.0, 0.0], [1.5, 0.75], [3.0, 0.0]];
        let w = w_all(&x, &[Q; 3], 0, 2);
        assert!((w - 0.75).abs() < 1e-15, "{w}");
        // Bent touching chain, |AB| = |BC| = 2, |AC| = 3 (angle 97.2°):
        // c = sqrt(4 − 2.25) = 1.3229 > h + ρ = 1 → w = 1 (A and C attract).
        let x = [[0.0, 0.0], [1.5, 1.75f64.sqrt()], [3.0, 0.0]];
        assert_eq!(w_all(&x, &[Q; 3], 0, 2), 1.0);
        // Near the end: B at a = 0.25 (ramp) with c = 0 → f = 1,
        // g = clamp01((0.25 − 0.5 + 0.5)/1) = 0.25 → w = 0.75.
        let x = [[0.0, 0.0], [0.25, 0.0], [3.0, 0.0]];
        assert!((w_all(&x, &[Q; 3], 0, 2) - 0.75).abs() < 1e-15);
    }

    #[test]
    fn two_occluders_multiply() {
        // two occluders each with f = 0.25, g = 1 → w = 0.75² = 0.5625
        let x = [[0.0, 0.0], [1.0, 0.75], [2.0, -0.75], [3.0, 0.0]];
        let w = w_all(&x, &[Q; 4], 0, 3);
        assert!((w - 0.5625).abs() < 1e-15, "{w}");
    }

    #[test]
    fn symmetric() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        for _ in 0..200 {
            let x: Vec<[f64; 2]> = (0..5)
                .map(|_| [3.0 * rng.random::<f64>(), 1.5 * rng.random::<f64>()])
                .collect();
            let q: Vec<f64> = (0..5).map(|_| 0.3 + 0.4 * rng.random::<f64>()).collect();
            let (a, b) = (w_all(&x, &q, 0, 1), w_all(&x, &q, 1, 0));
            assert!((a - b).abs() <= 1e-14, "{a} vs {b}");
            assert!((0.0..=1.0).contains(&a));
        }
    }

    #[test]
    fn continuous_across_the_band_edge() {
        // Occluder crossing the band's edge: the shadow's lower edge c − ρ
        // passes h at c = 1 (f = 1 − |c| on [0, 1], kinks at 0 and 1); the
        // step δ is 1e-6 of the band width 2h = 1. |∂b/∂c| ≤ 1/(2h) = 1
        // (f piecewise linear, g ≤ 1), so |w(c0 + δ) − w(c0 − δ)| ≤ 2δ/(2h).
        let q = [Q; 3];
        let step = 1e-6 * 2.0 * Q;
        for c0 in [1.0, 0.5, 0.0] {
            let w = |c: f64| w_all(&[[0.0, 0.0], [1.5, c], [3.0, 0.0]], &q, 0, 2);
            let jump = (w(c0 + step) - w(c0 - step)).abs();
            assert!(jump <= 2.0 * step / (2.0 * Q) + 1e-15, "c0 {c0}: {jump}");
        }
        // and along the segment across a contact line (a − Q + ρ = 0 at a = 0):
        let w = |a: f64| w_all(&[[0.0, 0.0], [a, 0.0], [3.0, 0.0]], &q, 0, 2);
        let jump = (w(step) - w(-step)).abs();
        assert!(jump <= 2.0 * step / (2.0 * Q) + 1e-15, "{jump}");
    }

    #[test]
    fn candidates_match_brute_force() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        for boundary in [Boundary::Open, Boundary::Periodic] {
            let bbox = SimBox::new(20.0, boundary);
            let mut x: Vec<[f64; 2]> = (0..300)
                .map(|_| [20.0 * rng.random::<f64>(), 20.0 * rng.random::<f64>()])
                .collect();
            let mut pairs: Vec<[u32; 2]> = (0..60).map(|k| [k, k + 100]).collect();
            // and a horizontal and a vertical segment (d_y = 0, d_x = 0)
            x.extend([[2.0, 5.0], [9.5, 5.0], [5.0, 2.0], [5.0, 11.0]]);
            // (index 60 is not capillary: k % 3 == 0)
            pairs.extend([[300, 301], [300, 301], [302, 303]]);
            // and short ones (each particle's nearest neighbour: bands over
            // one or two cells, which take their whole bounding box)
            for a in 200..260u32 {
                let near = (0..300u32)
                    .filter(|&b| b != a)
                    .min_by(|&b, &c| {
                        let e = |o: u32| {
                            let d = bbox.delta(x[a as usize], x[o as usize]);
                            d[0].hypot(d[1])
                        };
                        e(b).total_cmp(&e(c))
                    })
                    .unwrap();
                pairs.push([a.min(near), a.max(near)]);
            }
            let n = x.len() as u32;
            // a coarse grid (cells of 1.3: 15 per side) and a fine one
            // (cells of 0.3: long segments cross ~50 rows, where each row
            // visits only the band's columns)
            for reach in [1.3, 0.3] {
                let occ = Occluders::build(&x, &bbox, &pairs, |k| k % 3 != 0, reach);
                for (k, &[i, j]) in pairs.iter().enumerate() {
                    let d = bbox.delta(x[i as usize], x[j as usize]);
                    let l = d[0].hypot(d[1]);
                    let expect: Vec<u32> = if k % 3 == 0 {
                        Vec::new()
                    } else {
                        (0..n)
                            .filter(|&o| o != i && o != j)
                            .filter(|&o| {
                                segment_distance(bbox.delta(x[i as usize], x[o as usize]), d, l)
                                    <= reach
                            })
                            .collect()
                    };
                    assert_eq!(
                        occ.of(k),
                        &expect[..],
                        "{boundary:?} reach {reach} pair {k}"
                    );
                }
            }
        }
    }

    /// Centres placed at the reach from a segment, just inside and just
    /// outside it (relative 1e-7 and 1e-12), beside the segment, beyond each
    /// end and on the end caps' diagonals: the walk's cheap rejections
    /// (`Prefilter`) keep exactly the centres the exact test keeps.
    #[test]
    fn prefilter_keeps_every_centre_at_the_reach() {
        let reach = 0.15;
        for boundary in [Boundary::Open, Boundary::Periodic] {
            let bbox = SimBox::new(20.0, boundary);
            // segments of several lengths and directions (one wrapping
            // across the periodic box's edge)
            let segments = [
                ([3.0, 3.0], [3.2, 3.0]),
                ([6.0, 6.0], [6.7, 6.9]),
                ([10.0, 2.0], [10.0, 7.5]),
                ([14.0, 14.0], [11.3, 15.1]),
                ([19.9, 9.0], [0.3, 9.2]),
            ];
            let mut x: Vec<[f64; 2]> = Vec::new();
            let mut pairs: Vec<[u32; 2]> = Vec::new();
            for &(a, b) in &segments {
                let (i, j) = (x.len() as u32, x.len() as u32 + 1);
                x.extend([a, b]);
                pairs.push([i, j]);
                let d = bbox.delta(a, b);
                let l = d[0].hypot(d[1]);
                let (t, nrm) = ([d[0] / l, d[1] / l], [-d[1] / l, d[0] / l]);
                for f in [1.0 - 1e-7, 1.0 - 1e-12, 1.0, 1.0 + 1e-12, 1.0 + 1e-7] {
                    let r = reach * f;
                    let diag = std::f64::consts::FRAC_1_SQRT_2 * r;
                    // (along, beside) offsets from end i
                    let offsets = [
                        (0.5 * l, r),
                        (0.5 * l, -r),
                        (-r, 0.0),
                        (l + r, 0.0),
                        (-diag, diag),
                        (l + diag, -diag),
                    ];
                    for (u, v) in offsets {
                        x.push([a[0] + u * t[0] + v * nrm[0], a[1] + u * t[1] + v * nrm[1]]);
                    }
                }
            }
            let n = x.len() as u32;
            let occ = Occluders::build(&x, &bbox, &pairs, |_| true, reach);
            let mut kept = 0;
            for (k, &[i, j]) in pairs.iter().enumerate() {
                let d = bbox.delta(x[i as usize], x[j as usize]);
                let l = d[0].hypot(d[1]);
                let expect: Vec<u32> = (0..n)
                    .filter(|&o| o != i && o != j)
                    .filter(|&o| {
                        segment_distance(bbox.delta(x[i as usize], x[o as usize]), d, l) <= reach
                    })
                    .collect();
                assert_eq!(occ.of(k), &expect[..], "{boundary:?} pair {k}");
                kept += expect.len();
            }
            // about half of the placed centres lie within the reach
            assert!(kept >= 5 * 6 * 2, "{boundary:?}: {kept} kept");
        }
    }

    /// `n` uniform points in `bbox` and the first `take` pairs closer than
    /// 2 (as short as Delaunay edges, far below half the box).
    fn random_points_and_short_pairs(
        rng: &mut rand_pcg::Pcg64,
        bbox: &SimBox,
        n: usize,
        take: usize,
    ) -> (Vec<[f64; 2]>, Vec<[u32; 2]>) {
        use rand::RngExt;
        let side = bbox.side;
        let x: Vec<[f64; 2]> = (0..n)
            .map(|_| [side * rng.random::<f64>(), side * rng.random::<f64>()])
            .collect();
        let pairs = (0..n as u32)
            .flat_map(|i| (i + 1..n as u32).map(move |j| [i, j]))
            .filter(|&[i, j]| {
                let d = bbox.delta(x[i as usize], x[j as usize]);
                d[0].hypot(d[1]) < 2.0
            })
            .take(take)
            .collect();
        (x, pairs)
    }

    /// The lists built with the second half of the pairs on the helper
    /// thread equal the serial build's, in an open and a periodic box.
    #[test]
    fn build_on_two_threads_equals_the_serial_build() {
        use rand::SeedableRng;
        let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
        let (side, n) = (12.0, 400);
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        for boundary in [Boundary::Open, Boundary::Periodic] {
            let bbox = SimBox::new(side, boundary);
            let (x, pairs) = random_points_and_short_pairs(&mut rng, &bbox, n, 301);
            let reach = occluder_reach(0.6, 0.2);
            let serial = Occluders::build(&x, &bbox, &pairs, |_| true, reach);
            assert!(
                serial.total() > pairs.len(),
                "{} candidates",
                serial.total()
            );
            let split = two.install(|| {
                // no other test's background task on the helper meanwhile
                crate::helper::foreground_only(|| {
                    assert!(crate::helper::available(pairs.len()).is_some());
                    Occluders::build_all(&x, &bbox, &pairs, reach)
                })
            });
            assert_eq!(serial, split, "{boundary:?}");
        }
    }

    /// With the reach of [`occluder_reach`], the candidate lists give the
    /// weights of all particles bit for bit at every state where no particle
    /// has moved more than d since the build (binary contact-line radii).
    #[test]
    fn occluder_reach_is_complete_within_the_trigger() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let (side, n, d) = (12.0, 400, 0.25 * 0.8);
        let q: Vec<f64> = (0..n).map(|k| if k % 2 == 0 { 0.4 } else { 0.6 }).collect();
        for boundary in [Boundary::Open, Boundary::Periodic] {
            let bbox = SimBox::new(side, boundary);
            let (x, pairs) = random_points_and_short_pairs(&mut rng, &bbox, n, 300);
            let occ = Occluders::build(&x, &bbox, &pairs, |_| true, occluder_reach(0.6, d));
            let mut blocking = 0;
            for _ in 0..20 {
                // every particle moved by at most d
                let y: Vec<[f64; 2]> = x
                    .iter()
                    .map(|p| {
                        let (r, a) = (d * rng.random::<f64>(), 6.3 * rng.random::<f64>());
                        [p[0] + r * a.cos(), p[1] + r * a.sin()]
                    })
                    .collect();
                for (k, &[i, j]) in pairs.iter().enumerate() {
                    let (i, j) = (i as usize, j as usize);
                    let all: Vec<u32> = (0..n as u32)
                        .filter(|&o| o as usize != i && o as usize != j)
                        .collect();
                    let w_all = weight_in(&bbox, i, j, &all, &y, &q);
                    let w_list = weight_in(&bbox, i, j, occ.of(k), &y, &q);
                    assert_eq!(w_all.to_bits(), w_list.to_bits(), "{boundary:?} pair {k}");
                    blocking += (w_all < 1.0) as usize;
                }
            }
            // the check is not vacuous: many pairs are partly screened
            assert!(blocking > 1000, "{blocking}");
        }
    }
}
