//! `capillary.neighbors = "all"`: the far field of the pairwise-superposed
//! capillary force by a Barnes–Hut quadtree (docs/DESIGN.md §15).
//!
//! Every pair (i, j) attracts with s(L) = 2πγ Q_i Q_j g(L), g = 1/L or
//! q K1(qL); in a periodic box weighted by S_half(L), a C¹ taper on
//! [1/2, 1] × half the box side (`HALF_BOX_TAPER_FRACTION`; wide, so that
//! cells of the tree's size can stand for their members inside it) (so that the minimum image is the only image
//! and no pair switches when it crosses half the box). The sum is split
//! exactly as S_half s = S_near S_half s + (1 − S_near) S_half s with a C¹
//! taper S_near at the near reach: the near part is summed pair by pair over
//! the pair list (the `cutoff` candidates at the near reach, where S_half =
//! 1); this module adds the far part
//!
//! F_i^far = Σ_j (1 − S_near(L_ij)) S_half(L_ij) s(L_ij) n_ij
//!
//! by a quadtree over the wrapped positions, walked under each of the 3 × 3
//! image shifts of the box: S_half vanishes beyond half the side and two
//! images of a pair are a side apart, so at most one image of a pair has a
//! weight (the minimum image), and the sum over the shifted copies is the
//! minimum-image sum exactly, with every cell seen under one shift (no cell
//! straddles the minimum-image line |dx| = L/2). A cell whose every member is
//! beyond the near reach (weight 1 − S_near = 1), that is seen under an
//! angle size / distance < θ and, where it reaches into the half-box taper,
//! is also smaller than θ × the taper's width, acts as one charge Σ Q_m at
//! its charge centroid, times S_half there (the dipole term vanishes at the
//! centroid; the error is second order in the cell size over the kernel's
//! length scale, the distance or the taper width: O(θ²) per cell);
//! otherwise it is opened, and a leaf is summed pair by pair with the exact
//! weights. θ = 0 opens every cell: the direct sum of the same weighted law.
//!
//! Cost: O(N log N) at fixed θ (the tree is rebuilt at every evaluation,
//! O(N log N); each target visits O(log N / θ²) cells: a shifted copy
//! beyond half the side is dropped at its root or first levels, and the
//! cells in the half-box taper, of size ≤ θ × its width, are O(1/θ²)
//! whatever N). Each target's sum
//! runs in a fixed order, so the result does not depend on the thread
//! count. Newton's third law holds only to the tree's accuracy; the far
//! field is not in the Jacobian (it is smooth and soft: a W-method
//! approximation).

use super::taper::Taper;
use super::{k1, CapillaryForm};
use crate::system::SimBox;
use rayon::prelude::*;

/// Members of a leaf cell.
const LEAF_SIZE: usize = 8;
/// Depth bound (coincident points).
const MAX_DEPTH: u32 = 48;
/// No child.
const NONE: u32 = u32::MAX;

/// The far-field evaluator of `neighbors = "all"`.
#[derive(Clone, Debug, PartialEq)]
pub struct FarField {
    /// Opening angle θ (cell size over distance to its centroid).
    pub theta: f64,
    /// The hand-over from the direct near sum: W_near = 1 − S_near.
    pub near: Taper,
    /// Periodic box: the taper below half the box side (`None`: open box).
    pub half: Option<Taper>,
}

#[derive(Clone, Copy, Debug)]
struct Node {
    center: [f64; 2],
    half: f64,
    charge: f64,
    centroid: [f64; 2],
    start: u32,
    end: u32,
    children: [u32; 4],
}

/// A quadtree of the wrapped positions and charges.
struct Tree {
    nodes: Vec<Node>,
    /// Particle id of each slot (slots of a node are contiguous).
    ids: Vec<u32>,
    pos: Vec<[f64; 2]>,
    q: Vec<f64>,
}

impl Tree {
    fn build(x: &[[f64; 2]], charge: &[f64], bbox: &SimBox) -> Tree {
        let n = x.len();
        let wrapped: Vec<[f64; 2]> = x.iter().map(|&p| bbox.wrap(p)).collect();
        let (lo, side) = if bbox.is_periodic() {
            ([0.0, 0.0], bbox.side)
        } else {
            let (lo, hi) = crate::system::finite_bounds(&wrapped);
            let s = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(f64::MIN_POSITIVE);
            (lo, s * (1.0 + 1e-12))
        };
        let mut ids: Vec<u32> = (0..n as u32)
            .filter(|&i| wrapped[i as usize][0].is_finite() && wrapped[i as usize][1].is_finite())
            .collect();
        let mut nodes = Vec::with_capacity(2 * n / LEAF_SIZE + 1);
        let h = 0.5 * side;
        nodes.push(Node {
            center: [lo[0] + h, lo[1] + h],
            half: h,
            charge: 0.0,
            centroid: [0.0; 2],
            start: 0,
            end: ids.len() as u32,
            children: [NONE; 4],
        });
        // breadth-first split, each node's slots partitioned by quadrant
        // (stable: ascending id within a quadrant), so the tree is a pure
        // function of the positions
        let mut k = 0;
        let mut depth = vec![0u32];
        let mut scratch: Vec<u32> = Vec::new();
        while k < nodes.len() {
            let nd = nodes[k];
            let (s, e) = (nd.start as usize, nd.end as usize);
            if e - s > LEAF_SIZE && depth[k] < MAX_DEPTH {
                let quad = |id: u32| -> usize {
                    let p = wrapped[id as usize];
                    usize::from(p[0] >= nd.center[0]) | (usize::from(p[1] >= nd.center[1]) << 1)
                };
                let mut counts = [0usize; 4];
                for &id in &ids[s..e] {
                    counts[quad(id)] += 1;
                }
                scratch.clear();
                for qd in 0..4 {
                    scratch.extend(ids[s..e].iter().copied().filter(|&id| quad(id) == qd));
                }
                ids[s..e].copy_from_slice(&scratch);
                let mut at = s;
                let ch = 0.5 * nd.half;
                for (qd, &c) in counts.iter().enumerate() {
                    if c == 0 {
                        continue;
                    }
                    let dx = if qd & 1 == 1 { ch } else { -ch };
                    let dy = if qd & 2 == 2 { ch } else { -ch };
                    nodes[k].children[qd] = nodes.len() as u32;
                    nodes.push(Node {
                        center: [nd.center[0] + dx, nd.center[1] + dy],
                        half: ch,
                        charge: 0.0,
                        centroid: [0.0; 2],
                        start: at as u32,
                        end: (at + c) as u32,
                        children: [NONE; 4],
                    });
                    depth.push(depth[k] + 1);
                    at += c;
                }
            }
            k += 1;
        }
        let pos: Vec<[f64; 2]> = ids.iter().map(|&i| wrapped[i as usize]).collect();
        let q: Vec<f64> = ids.iter().map(|&i| charge[i as usize]).collect();
        // charges and centroids, children before parents (reverse BFS order)
        for k in (0..nodes.len()).rev() {
            let nd = nodes[k];
            let (mut qs, mut cx, mut cy) = (0.0, 0.0, 0.0);
            if nd.children == [NONE; 4] {
                for m in nd.start as usize..nd.end as usize {
                    qs += q[m];
                    cx += q[m] * pos[m][0];
                    cy += q[m] * pos[m][1];
                }
            } else {
                for &c in nd.children.iter().filter(|&&c| c != NONE) {
                    let cn = &nodes[c as usize];
                    qs += cn.charge;
                    cx += cn.charge * cn.centroid[0];
                    cy += cn.charge * cn.centroid[1];
                }
            }
            let centroid = if qs > 0.0 {
                [cx / qs, cy / qs]
            } else {
                nd.center
            };
            nodes[k].charge = qs;
            nodes[k].centroid = centroid;
        }
        Tree { nodes, ids, pos, q }
    }
}

/// The work of one far-field evaluation, summed over the targets: a
/// load-independent measure of its cost (the `far_field` benchmark prints
/// it per target).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FarWork {
    /// Cells visited (under any image shift).
    pub cells: u64,
    /// Kernel evaluations: cells used as one charge, and leaf members.
    pub kernels: u64,
}

impl FarField {
    /// Add F^far (see the module doc) to `out`, for positions `x`
    /// (unwrapped state positions), charges Q, prefactor 2πγ and the form.
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &self,
        x: &[[f64; 2]],
        charge: &[f64],
        two_pi_gamma: f64,
        form: CapillaryForm,
        q: f64,
        bbox: &SimBox,
        out: &mut [[f64; 2]],
    ) {
        self.add_counted(x, charge, two_pi_gamma, form, q, bbox, out);
    }

    /// [`FarField::add`], returning the work it did.
    #[allow(clippy::too_many_arguments)]
    pub fn add_counted(
        &self,
        x: &[[f64; 2]],
        charge: &[f64],
        two_pi_gamma: f64,
        form: CapillaryForm,
        q: f64,
        bbox: &SimBox,
        out: &mut [[f64; 2]],
    ) -> FarWork {
        // the walk over the image shifts counts every image with a weight:
        // the minimum image must be the only one (S_half = 0 from half the
        // side on)
        assert!(
            !bbox.is_periodic() || self.half.is_some_and(|t| t.r_out <= 0.5 * bbox.side),
            "neighbors = \"all\" in a periodic box needs the half-box taper"
        );
        let tree = Tree::build(x, charge, bbox);
        if tree.nodes[0].start == tree.nodes[0].end {
            return FarWork::default();
        }
        // The image shifts the walk sees the tree under: S_half vanishes
        // beyond half the box side, and two images of a pair are a side
        // apart, so at most one image of each pair has a weight, and it is
        // the minimum image. The minimum-image sum is therefore exactly the
        // sum over the 9 shifted copies of the tree (wrapped positions in
        // [0, side)², target in the same cell), each cell seen under one
        // shift: no cell straddles the minimum-image line.
        let shifts: Vec<[f64; 2]> = if bbox.is_periodic() {
            let s = bbox.side;
            let mut v = Vec::with_capacity(9);
            for sy in [-s, 0.0, s] {
                for sx in [-s, 0.0, s] {
                    v.push([sx, sy]);
                }
            }
            v
        } else {
            vec![[0.0, 0.0]]
        };
        // g(L)/L: the force vector of unit prefactor along d is d · g(L)/L
        let g_over_l = |l2: f64| -> f64 {
            match form {
                CapillaryForm::Asymptotic => 1.0 / l2,
                CapillaryForm::Bessel => {
                    let l = l2.sqrt();
                    q * k1(q * l) / l
                }
            }
        };
        let r_full = self.half.map_or(f64::INFINITY, |t| t.r_in);
        let r_zero = self.half.map_or(f64::INFINITY, |t| t.r_out);
        let half_width = self.half.map_or(f64::INFINITY, |t| t.r_out - t.r_in);
        let far_of = |i: usize| -> ([f64; 2], FarWork) {
            let p = bbox.wrap(x[i]);
            let mut work = FarWork::default();
            if !(p[0].is_finite() && p[1].is_finite()) {
                return ([0.0; 2], work);
            }
            let mut acc = [0.0f64; 2];
            let mut stack: Vec<(u32, u8)> = Vec::with_capacity(64);
            for k in (0..shifts.len()).rev() {
                stack.push((0, k as u8));
            }
            while let Some((k, si)) = stack.pop() {
                work.cells += 1;
                let nd = &tree.nodes[k as usize];
                let sh = shifts[si as usize];
                // target → this image of the cell (no minimum image)
                let o = [sh[0] - p[0], sh[1] - p[1]];
                let h = nd.half;
                let dc = [nd.center[0] + o[0], nd.center[1] + o[1]];
                let (ax, ay) = (dc[0].abs(), dc[1].abs());
                let (ex, ey) = ((ax - h).max(0.0), (ay - h).max(0.0));
                let rmin = (ex * ex + ey * ey).sqrt();
                if rmin >= r_zero {
                    continue;
                }
                let (fx, fy) = (ax + h, ay + h);
                let rmax = (fx * fx + fy * fy).sqrt();
                // a cell that touches the half-box taper must also be
                // smaller than θ × the taper width (the kernel's
                // curvature scale there)
                let tapered = rmax > r_full;
                if rmin >= self.near.r_out && (!tapered || 2.0 * h <= self.theta * half_width) {
                    let d = [nd.centroid[0] + o[0], nd.centroid[1] + o[1]];
                    let l2 = d[0] * d[0] + d[1] * d[1];
                    if 4.0 * h * h < self.theta * self.theta * l2 {
                        work.kernels += 1;
                        let mut s = nd.charge * g_over_l(l2);
                        if tapered {
                            s *= self.half.map_or(1.0, |t| t.value(l2.sqrt()));
                        }
                        acc[0] += s * d[0];
                        acc[1] += s * d[1];
                        continue;
                    }
                }
                if nd.children == [NONE; 4] {
                    for m in nd.start as usize..nd.end as usize {
                        if tree.ids[m] as usize == i {
                            // the target itself (its other images are a
                            // side away, where S_half = 0)
                            continue;
                        }
                        let d = [tree.pos[m][0] + o[0], tree.pos[m][1] + o[1]];
                        let l2 = d[0] * d[0] + d[1] * d[1];
                        if l2 == 0.0 || !l2.is_finite() {
                            continue;
                        }
                        let l = l2.sqrt();
                        if l >= r_zero {
                            continue;
                        }
                        let mut w = 1.0 - self.near.value(l);
                        if let Some(t) = &self.half {
                            w *= t.value(l);
                        }
                        if w > 0.0 {
                            work.kernels += 1;
                            let s = w * tree.q[m] * g_over_l(l2);
                            acc[0] += s * d[0];
                            acc[1] += s * d[1];
                        }
                    }
                } else {
                    for &c in nd.children.iter().rev() {
                        if c != NONE {
                            stack.push((c, si));
                        }
                    }
                }
            }
            let c = two_pi_gamma * charge[i];
            ([c * acc[0], c * acc[1]], work)
        };
        let far: Vec<([f64; 2], FarWork)> = (0..x.len())
            .into_par_iter()
            .with_min_len(64)
            .map(far_of)
            .collect();
        let mut total = FarWork::default();
        for (o, (f, w)) in out.iter_mut().zip(&far) {
            o[0] += f[0];
            o[1] += f[1];
            total.cells += w.cells;
            total.kernels += w.kernels;
        }
        total
    }
}

#[cfg(test)]
mod tests {
    use super::super::taper::HALF_BOX_TAPER_FRACTION;
    use super::*;
    use crate::system::Boundary;
    use rand::{RngExt, SeedableRng};

    fn field(theta: f64, side: f64, per: bool) -> FarField {
        FarField {
            theta,
            near: Taper::at(6.0e-7, 0.5),
            half: per.then(|| Taper::at(0.5 * side, HALF_BOX_TAPER_FRACTION)),
        }
    }

    fn points(n: usize, side: f64, seed: u64) -> Vec<[f64; 2]> {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
        (0..n)
            .map(|_| [side * rng.random::<f64>(), side * rng.random::<f64>()])
            .collect()
    }

    /// The direct sum of the weighted law, written out pair by pair: the
    /// far part (1 − S_near) S_half s, or with `near` the near part
    /// S_near S_half s.
    fn direct(
        ff: &FarField,
        x: &[[f64; 2]],
        q: &[f64],
        bbox: &SimBox,
        near: bool,
    ) -> Vec<[f64; 2]> {
        let mut out = vec![[0.0; 2]; x.len()];
        for i in 0..x.len() {
            for j in 0..x.len() {
                if i == j {
                    continue;
                }
                let d = if bbox.is_periodic() {
                    bbox.delta(x[i], x[j])
                } else {
                    [x[j][0] - x[i][0], x[j][1] - x[i][1]]
                };
                let l = d[0].hypot(d[1]);
                let sn = ff.near.value(l);
                let w = if near { sn } else { 1.0 - sn } * ff.half.map_or(1.0, |t| t.value(l));
                let s = 2.0 * std::f64::consts::PI * 0.072 * q[i] * q[j] / l * w;
                out[i][0] += s * d[0] / l;
                out[i][1] += s * d[1] / l;
            }
        }
        out
    }

    /// rms |a − b| over rms |total|.
    fn rel_rms(a: &[[f64; 2]], b: &[[f64; 2]], total: &[[f64; 2]]) -> f64 {
        let (mut e, mut r) = (0.0, 0.0);
        for ((u, v), t) in a.iter().zip(b).zip(total) {
            e += (u[0] - v[0]).powi(2) + (u[1] - v[1]).powi(2);
            r += t[0] * t[0] + t[1] * t[1];
        }
        (e / r).sqrt()
    }

    #[test]
    fn tree_matches_the_direct_sum() {
        // N = 1500 at coverage ≈ 0.05 for R = 100 nm (side 30 µm), charges
        // Q = R sin 30°, random; θ = 0 is the direct sum up to summation
        // order. The tree's error is measured against the total capillary
        // force on each particle (near + far), the force the dynamics sees,
        // and falls like θ² (monopole cells)
        let side = 3.0e-5;
        let n = 1500;
        let q = vec![5.0e-8; n];
        let tpg = 2.0 * std::f64::consts::PI * 0.072;
        for per in [true, false] {
            let bbox = SimBox::new(
                side,
                if per {
                    Boundary::Periodic
                } else {
                    Boundary::Open
                },
            );
            let x = points(n, side, 3);
            let ff = field(0.0, side, per);
            let exact = direct(&ff, &x, &q, &bbox, false);
            let near = direct(&ff, &x, &q, &bbox, true);
            let total: Vec<[f64; 2]> = exact
                .iter()
                .zip(&near)
                .map(|(a, b)| [a[0] + b[0], a[1] + b[1]])
                .collect();
            let mut errs = Vec::new();
            for theta in [0.0, 0.25, 0.5] {
                let mut out = vec![[0.0; 2]; n];
                field(theta, side, per).add(
                    &x,
                    &q,
                    tpg,
                    CapillaryForm::Asymptotic,
                    0.0,
                    &bbox,
                    &mut out,
                );
                errs.push(rel_rms(&out, &exact, &total));
            }
            eprintln!("periodic {per}: rms error / rms total capillary force at θ = 0, 0.25, 0.5: {errs:?}");
            assert!(errs[0] < 1e-12, "θ = 0 is the direct sum: {}", errs[0]);
            // bound 0.2 θ²: the measured constant is 0.08–0.11 periodic
            // (0.0051 at 0.25, 0.029 at 0.5), margin 2
            assert!(errs[1] < 0.2 * 0.25f64.powi(2), "{errs:?}");
            assert!(errs[2] < 0.2 * 0.5f64.powi(2), "{errs:?}");
            assert!(errs[2] > errs[1], "error grows with θ: {errs:?}");
        }
    }

    #[test]
    fn per_particle_error_near_the_half_box_line() {
        // 100 targets in a band around x = 0.3 L and a dense band of 500
        // sources straddling their half-box line x = 0.8 L (not a cell
        // boundary of the coarse levels), over 900 random particles: every
        // cell there lies in the half-box taper, seen under one image shift.
        // The error of each target's far field, over the rms total
        // capillary force (as in `tree_matches_the_direct_sum`), stays
        // within the bound of the rms test, 0.2 θ²
        let side = 3.0e-5;
        let bbox = SimBox::new(side, Boundary::Periodic);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(9);
        let mut band = |n: usize, x0: f64, w: f64| -> Vec<[f64; 2]> {
            (0..n)
                .map(|_| {
                    [
                        x0 + w * (rng.random::<f64>() - 0.5),
                        side * rng.random::<f64>(),
                    ]
                })
                .collect()
        };
        let targets = band(100, 0.3 * side, 1.0e-6);
        let mut x = targets.clone();
        x.extend(band(500, 0.8 * side, 3.0e-6));
        x.extend(points(900, side, 4));
        let n = x.len();
        let q = vec![5.0e-8; n];
        let tpg = 2.0 * std::f64::consts::PI * 0.072;
        let ff = field(0.0, side, true);
        let exact = direct(&ff, &x, &q, &bbox, false);
        let near = direct(&ff, &x, &q, &bbox, true);
        let rms_total = (exact
            .iter()
            .zip(&near)
            .map(|(a, b)| (a[0] + b[0]).powi(2) + (a[1] + b[1]).powi(2))
            .sum::<f64>()
            / n as f64)
            .sqrt();
        for theta in [0.25, 0.5] {
            let mut out = vec![[0.0; 2]; n];
            field(theta, side, true).add(
                &x,
                &q,
                tpg,
                CapillaryForm::Asymptotic,
                0.0,
                &bbox,
                &mut out,
            );
            let worst = (0..targets.len())
                .map(|i| (out[i][0] - exact[i][0]).hypot(out[i][1] - exact[i][1]))
                .fold(0.0, f64::max)
                / rms_total;
            let all = (0..n)
                .map(|i| (out[i][0] - exact[i][0]).hypot(out[i][1] - exact[i][1]))
                .fold(0.0, f64::max)
                / rms_total;
            eprintln!("θ = {theta}: max error / rms total: targets {worst:e}, all {all:e}, over θ²: {:.3} / {:.3}", worst / theta / theta, all / theta / theta);
            assert!(worst < 0.2 * theta * theta, "θ = {theta}: {worst:e}");
        }
    }

    #[test]
    fn work_per_target_grows_like_log_n() {
        // The load-free cost measure (cells visited + kernel evaluations per
        // target, θ = 0.3) at coverage 0.05 for N = 2000, 8000, 32000:
        // N log N means a constant increment per 4× N. Measured: 866, 1111,
        // 1355, increments 244.7 and 244.3 (ratio 1.00); the walk that
        // opened the cells on the minimum-image line to their leaves did
        // 865, 1336, 1995 (ratio 1.40: O(√N) per target). Asserted ≤ 1.1
        let work = |n: usize| -> f64 {
            let side = (n as f64 * std::f64::consts::PI * 1e-14 / 0.05).sqrt();
            let bbox = SimBox::new(side, Boundary::Periodic);
            let x = points(n, side, 6);
            let q = vec![5.0e-8; n];
            let mut out = vec![[0.0; 2]; n];
            let w = field(0.3, side, true).add_counted(
                &x,
                &q,
                1.0,
                CapillaryForm::Asymptotic,
                0.0,
                &bbox,
                &mut out,
            );
            (w.cells + w.kernels) as f64 / n as f64
        };
        let w: Vec<f64> = [2000, 8000, 32000].iter().map(|&n| work(n)).collect();
        let (d1, d2) = (w[1] - w[0], w[2] - w[1]);
        eprintln!("work per target at N = 2000, 8000, 32000: {w:?}; increments {d1:.1}, {d2:.1} (ratio {:.3})", d2 / d1);
        assert!(d1 > 0.0 && d2 <= 1.1 * d1, "{w:?}");
    }

    #[test]
    fn thread_count_does_not_change_the_far_field() {
        let side = 2.0e-5;
        let bbox = SimBox::new(side, Boundary::Periodic);
        let x = points(700, side, 5);
        let q = vec![5.0e-8; x.len()];
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut out = vec![[0.0; 2]; x.len()];
                field(0.5, side, true).add(
                    &x,
                    &q,
                    1.0,
                    CapillaryForm::Asymptotic,
                    0.0,
                    &bbox,
                    &mut out,
                );
                out
            })
        };
        assert_eq!(run(1), run(2));
    }
}
