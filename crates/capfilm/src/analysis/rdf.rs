//! Radial distribution function g(r) and its partials (paper Eq. 11,
//! docs/DESIGN.md §5).

use crate::error::{Error, Result};
use crate::neighbors::CellList;
use crate::system::SimBox;

/// A radial distribution function on uniform bins.
#[derive(Clone, Debug, PartialEq)]
pub struct Rdf {
    /// Bin centres r_k + δr/2 divided by the mean diameter d̄ = 2 mean(R).
    pub r_over_d: Vec<f64>,
    /// g(r) of all pairs, one value per bin.
    pub g: Vec<f64>,
    /// Partial g_ab for species a ≤ b, in order (0,0), (0,1), …; empty when
    /// fewer than two species are present. Pairs of species that cannot
    /// form a pair (N_a N_b = 0, or N_a < 2 for a = b) are left out.
    pub partial: Vec<((u8, u8), Vec<f64>)>,
    /// Unordered pair count of each bin (for error bars: the relative
    /// standard deviation of g in a bin is ≈ 1/√count for uncorrelated
    /// points).
    pub counts: Vec<u64>,
    /// Mean diameter d̄ = 2 mean(R) in metres (the unit of `r_over_d`).
    pub mean_diameter: f64,
    /// Bin width δr in metres.
    pub bin_width: f64,
}

/// The default and largest histogram range for a periodic box: half the
/// side, so that every shell lies inside one periodic cell and the minimum
/// image counts each pair at most once.
pub fn default_r_max(bbox: &SimBox) -> f64 {
    0.5 * bbox.side
}

/// g(r) of all pairs (minimum image) with centre distance r < `r_max`
/// (metres) on `n_bins` uniform bins [r_k, r_k + δr), δr = r_max / n_bins.
///
/// Normalisation (paper Eq. 11: g = A_0 n_i(r) / (π(δr² + 2rδr)) averaged
/// over i, A_0 = A/N, with the N(N−1) pair normalisation so that g → 1 at
/// large r for any N), counting unordered pairs:
///
///   g(r_k) = A / (N(N−1)) · 2 count_k / (π((r_k + δr)² − r_k²)),
///
/// A the box area. Partials, count_ab the unordered pairs of one a and one
/// b particle:
///
///   g_ab(r_k) = A / (N_a N_b) · count_ab,k / shell_k            (a ≠ b),
///   g_aa(r_k) = A / (N_a (N_a − 1)) · 2 count_aa,k / shell_k.
///
/// For uniform random points each shell then has expectation 1. Open box:
/// the same formula with A = side²; shells reaching past the edge of the
/// particle set make g fall below 1 there (no edge correction).
///
/// Errors (`Error::Geometry`): fewer than 2 points, mismatched lengths,
/// non-positive or non-finite radii, `n_bins` = 0, `r_max` not finite and
/// positive, or above half the side of a periodic box.
pub fn rdf(
    points: &[[f64; 2]],
    radii: &[f64],
    species: &[u8],
    bbox: &SimBox,
    r_max: f64,
    n_bins: usize,
) -> Result<Rdf> {
    let n = points.len();
    if radii.len() != n || species.len() != n {
        return Err(Error::Geometry(format!(
            "g(r) needs one radius and one species per particle: {n} positions, {} radii, {} species",
            radii.len(),
            species.len()
        )));
    }
    if n < 2 {
        return Err(Error::Geometry(format!(
            "g(r) needs at least 2 particles, got {n}"
        )));
    }
    if let Some((i, r)) = radii
        .iter()
        .enumerate()
        .find(|(_, r)| !(r.is_finite() && **r > 0.0))
    {
        return Err(Error::Geometry(format!(
            "radius of particle {i} is {r:e} m; radii must be finite and positive"
        )));
    }
    if n_bins == 0 {
        return Err(Error::Geometry("g(r) needs at least one bin".into()));
    }
    let area = bbox.area();
    if !(area.is_finite() && area > 0.0) {
        return Err(Error::Geometry(format!(
            "box side {:e} m must be finite, positive and small enough that its area is finite for g(r)",
            bbox.side
        )));
    }
    let half = default_r_max(bbox);
    if !(r_max.is_finite() && r_max > 0.0) || (bbox.is_periodic() && r_max > half * (1.0 + 1e-12)) {
        return Err(Error::Geometry(format!(
            "g(r) range r_max = {r_max} m must be positive{}",
            if bbox.is_periodic() {
                format!(" and at most half the periodic box side ({half} m)")
            } else {
                String::new()
            }
        )));
    }
    let dr = r_max / n_bins as f64;
    // Species present, in increasing order, and each species' slot among them.
    let mut per_species = [0usize; 256];
    for &s in species {
        per_species[s as usize] += 1;
    }
    let present: Vec<u8> = (0..=255u8)
        .filter(|&s| per_species[s as usize] > 0)
        .collect();
    let mut slot = [0usize; 256];
    for (k, &s) in present.iter().enumerate() {
        slot[s as usize] = k;
    }
    let np = present.len();
    // Pair-type index of slots (a, b), a ≤ b, in row-major upper-triangle order.
    let pair_index = |a: usize, b: usize| a * np - a * (a + 1) / 2 + b;
    let mut counts = vec![0u64; n_bins];
    let mut typed = if np >= 2 {
        vec![0u64; np * (np + 1) / 2 * n_bins]
    } else {
        Vec::new()
    };
    let cl = CellList::new(points, bbox, r_max);
    cl.for_each_pair(|i, j, _, r2| {
        let k = (r2.sqrt() / dr) as usize;
        if k >= n_bins {
            return;
        }
        counts[k] += 1;
        if !typed.is_empty() {
            let a = slot[species[i as usize] as usize];
            let b = slot[species[j as usize] as usize];
            typed[pair_index(a.min(b), a.max(b)) * n_bins + k] += 1;
        }
    });
    let shell: Vec<f64> = (0..n_bins)
        .map(|k| {
            let r = k as f64 * dr;
            std::f64::consts::PI * (dr * dr + 2.0 * r * dr)
        })
        .collect();
    let nf = n as f64;
    let norm = |pairs_norm: f64, c: &[u64]| -> Vec<f64> {
        c.iter()
            .zip(&shell)
            .map(|(&c, &s)| area / pairs_norm * c as f64 / s)
            .collect()
    };
    let g = norm(nf * (nf - 1.0) / 2.0, &counts);
    let mut partial = Vec::new();
    if np >= 2 {
        for a in 0..np {
            for b in a..np {
                let na = per_species[present[a] as usize] as f64;
                let nb = per_species[present[b] as usize] as f64;
                // Unordered pairs of the type: N_a N_b, or N_a(N_a − 1)/2.
                let pairs = if a == b {
                    na * (na - 1.0) / 2.0
                } else {
                    na * nb
                };
                if pairs <= 0.0 {
                    continue;
                }
                let t = pair_index(a, b) * n_bins;
                partial.push(((present[a], present[b]), norm(pairs, &typed[t..t + n_bins])));
            }
        }
    }
    let mean_diameter = 2.0 * radii.iter().sum::<f64>() / nf;
    Ok(Rdf {
        r_over_d: (0..n_bins)
            .map(|k| (k as f64 + 0.5) * dr / mean_diameter)
            .collect(),
        g,
        partial,
        counts,
        mean_diameter,
        bin_width: dr,
    })
}
