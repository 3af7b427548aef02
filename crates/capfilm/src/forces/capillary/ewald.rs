//! The full periodic image sum of the 1/L capillary force, by Ewald
//! summation: the reference that the half-box taper of `neighbors = "all"`
//! is measured against (docs/DESIGN.md §15).
//!
//! The 1/L force (Eq. 4) is F_i = 2πγ Q_i Q_j d/|d|², d = r_j − r_i, the
//! gradient of the 2D log potential 2πγ Q_i Q_j ln L. Its sum over the
//! periodic images is only conditionally convergent (the images' charges do
//! not cancel): summed over growing squares of images it converges, but to a
//! limit with a term that depends on the shape of the summation region. The
//! reference here is the force of the periodic Green's function, ∇²G =
//! 2π(δ − 1/A) (A = side², a neutralising background, the "tin-foil" Ewald
//! sum), split with a Gaussian of width 1/α:
//!
//! f(d) = Σ_n (d + nL)/|d + nL|² · exp(−α²|d + nL|²)
//!      + (2π/A) Σ_{k ≠ 0} k/k² · exp(−k²/(4α²)) · sin(k·d),   k = 2π m/L,
//!
//! F_i = 2πγ Q_i Σ_j Q_j f(r_j − r_i). It is what either absolutely
//! convergent definition of the image sum tends to:
//!
//! - the Bessel form (Eq. 3), F = 2πγ Q_i Q_j q K1(qL), whose images decay
//!   like exp(−qL): its image sum has Fourier coefficients 2π k/(k² + q²)
//!   (the k = 0 term is a constant potential, no force), so it differs from
//!   f by a relative O((qL/2π)²) (test `k1_image_sum_tends_to_the_ewald_sum`);
//! - square-shell summation of the bare 1/L images, which converges to
//!   f(d) + π d/A: the shape term π d/A is the field of the uniform charge
//!   of the summed images, the part the background removes
//!   (test `square_shells_converge_to_ewald_plus_the_shape_term`).
//!
//! α = 6/L: the real-space images beyond the 3 × 3 around the minimum image
//! (≥ 1.5 L away) are below exp(−81), the reciprocal terms beyond |m| = 13
//! below exp(−46) of the first. Cost O(N² + N · 27²): a test reference,
//! not a force model.

use std::f64::consts::PI;

/// α L of the Gaussian split.
const ALPHA_L: f64 = 6.0;
/// Largest |m_x|, |m_y| of the reciprocal sum.
const M_MAX: i32 = 13;

/// The reciprocal vectors of one half plane (k and −k contribute alike),
/// each with its weight 2 · (2π/A) · exp(−k²/(4α²)) / k².
fn reciprocal(side: f64, alpha: f64) -> Vec<([f64; 2], f64)> {
    let a = side * side;
    let mut v = Vec::new();
    for my in 0..=M_MAX {
        for mx in -M_MAX..=M_MAX {
            if my == 0 && mx <= 0 {
                continue;
            }
            let k = [2.0 * PI * mx as f64 / side, 2.0 * PI * my as f64 / side];
            let k2 = k[0] * k[0] + k[1] * k[1];
            v.push((
                k,
                2.0 * (2.0 * PI / a) * (-k2 / (4.0 * alpha * alpha)).exp() / k2,
            ));
        }
    }
    v
}

/// The real-space part of f at the minimum image `d` (|d_x|, |d_y| ≤ L/2):
/// the 3 × 3 images around it, `skip_origin` leaves out n = 0 (the self
/// term).
fn real_space(d: [f64; 2], side: f64, alpha: f64, skip_origin: bool) -> [f64; 2] {
    let mut f = [0.0; 2];
    for ny in -1..=1 {
        for nx in -1..=1 {
            if skip_origin && nx == 0 && ny == 0 {
                continue;
            }
            let e = [d[0] + nx as f64 * side, d[1] + ny as f64 * side];
            let r2 = e[0] * e[0] + e[1] * e[1];
            let s = (-alpha * alpha * r2).exp() / r2;
            f[0] += s * e[0];
            f[1] += s * e[1];
        }
    }
    f
}

fn min_image(d: f64, side: f64) -> f64 {
    d - side * (d / side).round()
}

/// f(d) of the module doc for one displacement d (source − target, not at
/// an image of the origin), with the split `alpha_l` = α L (the result does
/// not depend on it).
pub fn kernel_with(d: [f64; 2], side: f64, alpha_l: f64) -> [f64; 2] {
    let alpha = alpha_l / side;
    let d = [min_image(d[0], side), min_image(d[1], side)];
    let mut f = real_space(d, side, alpha, false);
    for (k, w) in reciprocal(side, alpha) {
        let s = w * (k[0] * d[0] + k[1] * d[1]).sin();
        f[0] += s * k[0];
        f[1] += s * k[1];
    }
    f
}

/// f(d) with the default split α = 6/L.
pub fn kernel(d: [f64; 2], side: f64) -> [f64; 2] {
    kernel_with(d, side, ALPHA_L)
}

/// The periodic 1/L capillary force on every particle, F_i = 2πγ Q_i Σ_j
/// Q_j f(r_j − r_i) (positions in any image; non-finite ones are left out
/// and get no force).
pub fn forces(x: &[[f64; 2]], charge: &[f64], two_pi_gamma: f64, side: f64) -> Vec<[f64; 2]> {
    let alpha = ALPHA_L / side;
    let n = x.len();
    let ok: Vec<bool> = x
        .iter()
        .map(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    let mut f = vec![[0.0f64; 2]; n];
    // Σ_j Q_j f(r_j − r_i), times 2πγ Q_i at the end; real space pair by
    // pair (f(−d) = −f(d))
    for i in 0..n {
        if !ok[i] {
            continue;
        }
        for j in i + 1..n {
            if !ok[j] {
                continue;
            }
            let d = [
                min_image(x[j][0] - x[i][0], side),
                min_image(x[j][1] - x[i][1], side),
            ];
            let g = real_space(d, side, alpha, false);
            f[i][0] += charge[j] * g[0];
            f[i][1] += charge[j] * g[1];
            f[j][0] -= charge[i] * g[0];
            f[j][1] -= charge[i] * g[1];
        }
    }
    // reciprocal space through the structure factors: Σ_j Q_j sin(k·(r_j −
    // r_i)) = S_k cos(k·r_i) − C_k sin(k·r_i)
    for (k, w) in reciprocal(side, alpha) {
        let (mut sk, mut ck) = (0.0, 0.0);
        let phase: Vec<(f64, f64)> = x
            .iter()
            .map(|p| (k[0] * p[0] + k[1] * p[1]).sin_cos())
            .collect();
        for j in 0..n {
            if ok[j] {
                sk += charge[j] * phase[j].0;
                ck += charge[j] * phase[j].1;
            }
        }
        for i in 0..n {
            if ok[i] {
                let s = w * (sk * phase[i].1 - ck * phase[i].0);
                f[i][0] += s * k[0];
                f[i][1] += s * k[1];
            }
        }
    }
    for (fi, &q) in f.iter_mut().zip(charge) {
        fi[0] *= two_pi_gamma * q;
        fi[1] *= two_pi_gamma * q;
    }
    f
}

#[cfg(test)]
mod tests {
    use super::super::k1;
    use super::super::taper::{Taper, HALF_BOX_TAPER_FRACTION};
    use super::*;
    use crate::system::{Boundary, SimBox};

    const SIDE: f64 = 3.0e-5;

    fn displacements() -> Vec<[f64; 2]> {
        vec![
            [0.31 * SIDE, 0.07 * SIDE],
            [-0.12 * SIDE, 0.44 * SIDE],
            [0.02 * SIDE, -0.01 * SIDE],
            [0.49 * SIDE, -0.49 * SIDE],
        ]
    }

    fn rel(a: [f64; 2], b: [f64; 2]) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1]) / b[0].hypot(b[1])
    }

    #[test]
    fn ewald_sum_does_not_depend_on_the_split() {
        for d in displacements() {
            let a = kernel_with(d, SIDE, 6.0);
            for alpha_l in [4.5, 5.0, 7.0] {
                let e = rel(kernel_with(d, SIDE, alpha_l), a);
                assert!(e < 1e-12, "d = {d:?}, αL = {alpha_l}: {e:e}");
            }
            // periodic and odd
            let b = kernel([d[0] + SIDE, d[1] - 2.0 * SIDE], SIDE);
            assert!(rel(b, a) < 1e-12);
            let m = kernel([-d[0], -d[1]], SIDE);
            assert!(rel([-m[0], -m[1]], a) < 1e-12);
        }
    }

    #[test]
    fn square_shells_converge_to_ewald_plus_the_shape_term() {
        // Σ over |n|∞ ≤ M of (d + nL)/|d + nL|²: the tail falls like 1/M²
        // (the shells' dipole and quadrupole sums vanish by the square's
        // symmetry), so a Richardson step in 1/M² from M = 100 and 200
        // leaves ≈ 1e-6 of |f|; the limit is f(d) + π d / A
        let shells = |d: [f64; 2], m: i32| -> [f64; 2] {
            let mut s = [0.0; 2];
            for ny in -m..=m {
                for nx in -m..=m {
                    let e = [d[0] + nx as f64 * SIDE, d[1] + ny as f64 * SIDE];
                    let r2 = e[0] * e[0] + e[1] * e[1];
                    s[0] += e[0] / r2;
                    s[1] += e[1] / r2;
                }
            }
            s
        };
        let a = SIDE * SIDE;
        let mut worst = 0.0f64;
        for d in displacements() {
            let (s1, s2) = (shells(d, 100), shells(d, 200));
            let lim = [(4.0 * s2[0] - s1[0]) / 3.0, (4.0 * s2[1] - s1[1]) / 3.0];
            let f = kernel(d, SIDE);
            let want = [f[0] + PI * d[0] / a, f[1] + PI * d[1] / a];
            worst = worst.max(rel(lim, want));
        }
        eprintln!("square shells vs Ewald + π d/A: worst relative difference {worst:e}");
        assert!(worst < 1e-5, "{worst:e}");
    }

    #[test]
    fn k1_image_sum_tends_to_the_ewald_sum() {
        // The K1 images converge absolutely (to exp(−40) at q M L = 40);
        // their sum differs from f by O((qL)²): measured here at qL = 1/2
        // and 1/4, where the ratio of the differences is ≈ 4 (the default
        // scene's qL = 369 /m × 35 µm = 0.013 extrapolates to < 1e-5)
        let k1_sum = |d: [f64; 2], q: f64| -> [f64; 2] {
            let m = (40.0 / (q * SIDE)).ceil() as i32;
            let mut s = [0.0; 2];
            for ny in -m..=m {
                for nx in -m..=m {
                    let e = [d[0] + nx as f64 * SIDE, d[1] + ny as f64 * SIDE];
                    let r = e[0].hypot(e[1]);
                    let g = q * k1(q * r) / r;
                    s[0] += g * e[0];
                    s[1] += g * e[1];
                }
            }
            s
        };
        for d in displacements() {
            let f = kernel(d, SIDE);
            let e: Vec<f64> = [0.5, 0.25]
                .iter()
                .map(|ql| rel(k1_sum(d, ql / SIDE), f))
                .collect();
            eprintln!("d = {d:?}: |K1 image sum − f| / |f| at qL = 1/2, 1/4: {e:?}");
            // measured ≤ 0.055 (qL)² (largest near d = (L/2, −L/2), where f
            // → 0), ratio 3.98–4.0: asserted at 0.1 (qL)²
            assert!(e[0] < 0.1 * 0.25 && e[1] < 0.1 * 0.0625, "{e:?}");
            assert!(e[0] / e[1] > 3.5 && e[0] / e[1] < 4.5, "{e:?}");
        }
    }

    /// The half-box-tapered 1/L force of `neighbors = "all"` at θ = 0 (the
    /// weighted law the tree approximates): S_half(L) 2πγ Q_i Q_j / L over
    /// the minimum image.
    fn tapered(x: &[[f64; 2]], q: &[f64], tpg: f64, bbox: &SimBox) -> Vec<[f64; 2]> {
        let t = Taper::at(0.5 * bbox.side, HALF_BOX_TAPER_FRACTION);
        let mut f = vec![[0.0; 2]; x.len()];
        for i in 0..x.len() {
            for j in 0..x.len() {
                if i != j {
                    let d = bbox.delta(x[i], x[j]);
                    let l2 = d[0] * d[0] + d[1] * d[1];
                    let s = tpg * q[i] * q[j] * t.value(l2.sqrt()) / l2;
                    f[i][0] += s * d[0];
                    f[i][1] += s * d[1];
                }
            }
        }
        f
    }

    /// (rms, max) of |a − b| over the rms |b|.
    fn difference(a: &[[f64; 2]], b: &[[f64; 2]]) -> (f64, f64) {
        let (mut e2, mut emax, mut r2) = (0.0f64, 0.0f64, 0.0f64);
        for (u, v) in a.iter().zip(b) {
            let e = (u[0] - v[0]).hypot(u[1] - v[1]);
            e2 += e * e;
            emax = emax.max(e);
            r2 += v[0] * v[0] + v[1] * v[1];
        }
        let rms = (r2 / b.len() as f64).sqrt();
        ((e2 / b.len() as f64).sqrt() / rms, emax / rms)
    }

    #[test]
    fn half_box_taper_against_the_full_image_sum() {
        // N = 1500, R = 100 nm, Q = R sin 30°, side 30 µm (coverage 0.052):
        // random (non-overlapping) and clustered. The difference of the
        // half-box-tapered force to the periodic image sum, over the rms
        // total capillary force of the image sum
        let (n, r, side) = (1500, 1.0e-7, 3.0e-5);
        let bbox = SimBox::new(side, Boundary::Periodic);
        let q = vec![0.5 * r; n];
        let tpg = 2.0 * PI * 0.072;
        let random = crate::init::random_placement(&vec![r; n], &bbox, 7).unwrap();
        let clustered = crate::init::clustered::clustered_positions(n, r, &bbox, 7).unwrap();
        let mut got = Vec::new();
        for x in [&random, &clustered] {
            let reference = forces(x, &q, tpg, side);
            got.push(difference(&tapered(x, &q, tpg, &bbox), &reference));
        }
        eprintln!(
            "half-box taper − image sum, (rms, max) / rms total: random {:?}, clustered {:?}",
            got[0], got[1]
        );
        // measured (seed 7): random rms 0.140, max 0.246; clustered rms
        // 0.071, max 0.155 (seeds 7–11: random rms 0.094–0.156, max
        // 0.19–0.32; clustered rms 0.064–0.083, max 0.12–0.18). Asserted
        // with margin 1.5 above, and a floor: the taper is a model of its
        // own, not the image sum
        let (rand, clus) = (got[0], got[1]);
        assert!(rand.0 < 0.21 && rand.1 < 0.37, "random {rand:?}");
        assert!(clus.0 < 0.11 && clus.1 < 0.24, "clustered {clus:?}");
        assert!(rand.0 > 0.05 && clus.0 > 0.03, "{rand:?} {clus:?}");
    }

    #[test]
    fn structure_factor_sum_is_the_pair_kernel() {
        // `forces` (pairs + structure factors) against Σ_j 2πγ Q_i Q_j f(d)
        // from `kernel`, unequal charges
        let bbox = SimBox::new(SIDE, Boundary::Periodic);
        let x = crate::init::random_placement(&[1e-7; 40], &bbox, 3).unwrap();
        let q: Vec<f64> = (0..x.len()).map(|i| 3e-8 + 1e-9 * i as f64).collect();
        let f = forces(&x, &q, 0.9, SIDE);
        let scale = f.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max);
        for i in 0..x.len() {
            let mut e = [0.0; 2];
            for j in 0..x.len() {
                if i != j {
                    let g = kernel([x[j][0] - x[i][0], x[j][1] - x[i][1]], SIDE);
                    e[0] += 0.9 * q[i] * q[j] * g[0];
                    e[1] += 0.9 * q[i] * q[j] * g[1];
                }
            }
            assert!(
                (e[0] - f[i][0]).hypot(e[1] - f[i][1]) < 1e-12 * scale,
                "{i}"
            );
        }
    }
}
