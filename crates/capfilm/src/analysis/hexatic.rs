//! Hexatic bond-orientational order ψ6 over Delaunay neighbours.

use crate::system::SimBox;

/// Hexatic order of a configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Psi6 {
    /// Global order |⟨ψ6⟩| = |(1/M) Σ_i ψ6_i|: 1 for one perfect crystal,
    /// → 0 for differently oriented grains or disorder.
    pub global: f64,
    /// Local order ⟨|ψ6_i|⟩ = (1/M) Σ_i |ψ6_i|: 1 when every particle's
    /// neighbourhood is hexagonal, whatever the grain orientations.
    pub local: f64,
    /// M: particles with at least one neighbour (the others are skipped).
    pub particles: usize,
}

/// ψ6_i = (1/n_i) Σ_j exp(6iθ_ij) over the Delaunay neighbours j of i
/// (θ_ij the angle of the minimum-image vector i→j, n_i their number; the
/// standard hexatic order parameter, e.g. Halperin & Nelson), combined into
/// [`Psi6`]. exp(6iθ) is computed as ((dx + i dy)/r)⁶. Each edge adds the
/// same term to both ends (6(θ + π) ≡ 6θ mod 2π). Both values are 0 when
/// no particle has a neighbour; edges naming an index beyond `points` or
/// joining coincident points are skipped.
pub fn psi6(points: &[[f64; 2]], bbox: &SimBox, edges: &[[u32; 2]]) -> Psi6 {
    let n = points.len();
    let mut sum = vec![[0.0f64; 2]; n];
    let mut deg = vec![0u32; n];
    for &[i, j] in edges {
        let (i, j) = (i as usize, j as usize);
        let (Some(&pi), Some(&pj)) = (points.get(i), points.get(j)) else {
            continue;
        };
        let d = bbox.delta(pi, pj);
        let r = d[0].hypot(d[1]);
        if !(r.is_finite() && r > 0.0) {
            continue;
        }
        let (c, s) = (d[0] / r, d[1] / r);
        let (c2, s2) = (c * c - s * s, 2.0 * c * s);
        let (c4, s4) = (c2 * c2 - s2 * s2, 2.0 * c2 * s2);
        let z6 = [c4 * c2 - s4 * s2, c4 * s2 + s4 * c2];
        for k in [i, j] {
            sum[k][0] += z6[0];
            sum[k][1] += z6[1];
            deg[k] += 1;
        }
    }
    let (mut g, mut local, mut m) = ([0.0f64; 2], 0.0, 0usize);
    for (s, &k) in sum.iter().zip(&deg) {
        if k == 0 {
            continue;
        }
        let psi = [s[0] / f64::from(k), s[1] / f64::from(k)];
        g[0] += psi[0];
        g[1] += psi[1];
        local += psi[0].hypot(psi[1]);
        m += 1;
    }
    if m == 0 {
        return Psi6 {
            global: 0.0,
            local: 0.0,
            particles: 0,
        };
    }
    let mf = m as f64;
    Psi6 {
        global: (g[0] / mf).hypot(g[1] / mf),
        local: local / mf,
        particles: m,
    }
}
