//! Bonds and coordination (docs/DESIGN.md §5).

use crate::neighbors::pairs_within;
use crate::system::SimBox;

/// The bond criterion of docs/DESIGN.md §5: centre distance L ≤ (1 + ε)(R_i + R_j),
/// given L² = `r2` and ε = `tolerance` (default 0.05).
#[inline]
pub fn is_bond(r2: f64, ri: f64, rj: f64, tolerance: f64) -> bool {
    let c = (1.0 + tolerance) * (ri + rj);
    c > 0.0 && r2 <= c * c
}

/// The largest contact overlap (R_i + R_j − L) / min(R_i, R_j) over the
/// touching pairs (minimum image when periodic) and its pair, or `None`
/// when no pair touches. Ties keep the first pair in sorted order.
pub fn largest_overlap(
    points: &[[f64; 2]],
    radii: &[f64],
    bbox: &SimBox,
) -> Option<(f64, [u32; 2])> {
    let mut best: Option<(f64, [u32; 2])> = None;
    for [i, j] in pairs_within(points, radii, bbox, 0.0) {
        let (a, b) = (i as usize, j as usize);
        let d = bbox.delta(points[a], points[b]);
        let o = (radii[a] + radii[b] - d[0].hypot(d[1])) / radii[a].min(radii[b]);
        if best.is_none_or(|(m, _)| o > m) {
            best = Some((o, [i, j]));
        }
    }
    best
}

/// Every bonded pair `[i, j]`, i < j, sorted, each once (minimum image when
/// periodic). Candidates come from [`pairs_within`] with the extra gap
/// max over pairs of ε(R_i + R_j) (plus a 1e-9 relative margin, so pairs
/// exactly at the bond length are not lost to the strict `<`), then each is
/// tested exactly with [`is_bond`].
pub fn bonds(points: &[[f64; 2]], radii: &[f64], bbox: &SimBox, tolerance: f64) -> Vec<[u32; 2]> {
    let n = points.len().min(radii.len());
    let (r_min, r_max) = radii[..n]
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &r| (a.min(r), b.max(r)));
    if n < 2 || tolerance.is_nan() {
        return Vec::new();
    }
    let gap = if tolerance >= 0.0 {
        tolerance * 2.0 * r_max
    } else {
        tolerance * 2.0 * r_min
    } + 1e-9 * r_max;
    let mut out = pairs_within(&points[..n], &radii[..n], bbox, gap);
    out.retain(|&[i, j]| {
        let (i, j) = (i as usize, j as usize);
        let d = bbox.delta(points[i], points[j]);
        is_bond(d[0] * d[0] + d[1] * d[1], radii[i], radii[j], tolerance)
    });
    out
}

/// Coordination number k_i (number of bonds) of each of `n` particles.
/// Bonds naming an index ≥ n are ignored.
pub fn coordination(n: usize, bonds: &[[u32; 2]]) -> Vec<u32> {
    let mut k = vec![0u32; n];
    for &[i, j] in bonds {
        if (i as usize) < n && (j as usize) < n {
            k[i as usize] += 1;
            k[j as usize] += 1;
        }
    }
    k
}
