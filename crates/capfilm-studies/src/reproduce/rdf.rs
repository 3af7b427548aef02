//! g(r) of the final structures (paper Figs. 3 and 4, drawn by `figures`)
//! and the numbers that say how ordered they are: height, position and
//! width of the contact peak, of the split second peak at √3 and 2
//! diameters, of the third shell
//! (√7 ≈ 2.65 and 3), and for binary systems the peaks of the partials
//! g_AA, g_AB, g_BB at 2R_A, R_A + R_B and 2R_B.
//!
//! Peak figures are measured per seed on g smoothed by a 3-bin running mean
//! (bins of 0.01 mean diameters) and given as mean ± s.d. over seeds. The
//! width is the full width at half height above the uncorrelated level 1
//! (level 1 + (h − 1)/2), walked out from the maximum and clipped to the
//! peak's window (so the width of a peak that does not fall to half height
//! inside its window is the distance to the window edge).

use capfilm::ensemble::{rdf_ensemble, RdfEnsemble, Stat};
use capfilm::error::Result;
use capfilm::scene::Resolved;
use serde::Serialize;

/// Window of the contact peak, r / d̄.
pub const FIRST: (f64, f64) = (0.80, 1.20);
/// Window of the peak at √3 (second neighbours of a triangular lattice).
pub const SQRT3: (f64, f64) = (1.55, 1.865);
/// Window of the peak at 2 (collinear next neighbours).
pub const TWO: (f64, f64) = (1.865, 2.20);
/// Window of the third shell (√7 ≈ 2.65 and 3).
pub const THIRD: (f64, f64) = (2.40, 3.15);
/// Window of the whole second shell.
pub const SECOND_SHELL: (f64, f64) = (1.50, 2.25);

/// Bins of the paper g(r) (0.01 mean diameters up to 5).
pub const RDF_BINS: usize = 500;
/// Range of the paper g(r) in mean diameters.
pub const RDF_MAX_OVER_D: f64 = 5.0;

/// One peak of one g(r).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Peak {
    pub pos: f64,
    pub height: f64,
    pub fwhm: f64,
}

/// 3-bin running mean (ends kept).
pub fn smooth(g: &[f64]) -> Vec<f64> {
    let n = g.len();
    (0..n)
        .map(|k| {
            if k == 0 || k + 1 == n {
                g[k]
            } else {
                (g[k - 1] + g[k] + g[k + 1]) / 3.0
            }
        })
        .collect()
}

/// The highest point of g in [lo, hi] and its width at half height above 1.
pub fn peak(r: &[f64], g: &[f64], (lo, hi): (f64, f64)) -> Option<Peak> {
    let idx: Vec<usize> = (0..r.len()).filter(|&k| r[k] >= lo && r[k] <= hi).collect();
    let &k0 = idx.iter().max_by(|&&a, &&b| g[a].total_cmp(&g[b]))?;
    let (a, b) = (*idx.first()?, *idx.last()?);
    let h = g[k0];
    let half = 1.0 + 0.5 * (h - 1.0);
    let mut left = r[a];
    for k in (a..k0).rev() {
        if g[k] < half {
            left = r[k] + (r[k + 1] - r[k]) * (half - g[k]) / (g[k + 1] - g[k]);
            break;
        }
    }
    let mut right = r[b];
    for k in k0 + 1..=b {
        if g[k] < half {
            right = r[k - 1] + (r[k] - r[k - 1]) * (g[k - 1] - half) / (g[k - 1] - g[k]);
            break;
        }
    }
    Some(Peak {
        pos: r[k0],
        height: h,
        fwhm: right - left,
    })
}

/// Positions of the resolved maxima of g in [lo, hi]: local maxima higher
/// than 1 + 10 % of the window's highest excess, merged with a neighbour
/// unless the minimum between them is at least 5 % below the lower one.
pub fn maxima(r: &[f64], g: &[f64], (lo, hi): (f64, f64)) -> Vec<f64> {
    let idx: Vec<usize> = (1..r.len().saturating_sub(1))
        .filter(|&k| r[k] >= lo && r[k] <= hi)
        .collect();
    let top = idx.iter().map(|&k| g[k]).fold(f64::MIN, f64::max);
    let floor = 1.0 + 0.1 * (top - 1.0);
    let mut peaks: Vec<usize> = idx
        .iter()
        .copied()
        .filter(|&k| g[k] > g[k - 1] && g[k] >= g[k + 1] && g[k] > floor)
        .collect();
    loop {
        let mut merged = false;
        for w in 0..peaks.len().saturating_sub(1) {
            let (a, b) = (peaks[w], peaks[w + 1]);
            let dip = (a..=b).map(|k| g[k]).fold(f64::MAX, f64::min);
            let low = g[a].min(g[b]);
            if dip > 0.95 * low {
                // drop the lower of the two
                if g[a] < g[b] {
                    peaks.remove(w);
                } else {
                    peaks.remove(w + 1);
                }
                merged = true;
                break;
            }
        }
        if !merged {
            break;
        }
    }
    peaks.into_iter().map(|k| r[k]).collect()
}

/// Peak statistics over seeds.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PeakStat {
    pub pos: Stat,
    pub height: Stat,
    pub fwhm: Stat,
}

fn peak_stat(r: &[f64], per_seed: &[Vec<f64>], w: (f64, f64)) -> PeakStat {
    let p: Vec<Peak> = per_seed
        .iter()
        .filter_map(|g| peak(r, &smooth(g), w))
        .collect();
    PeakStat {
        pos: Stat::of(&p.iter().map(|p| p.pos).collect::<Vec<_>>()),
        height: Stat::of(&p.iter().map(|p| p.height).collect::<Vec<_>>()),
        fwhm: Stat::of(&p.iter().map(|p| p.fwhm).collect::<Vec<_>>()),
    }
}

/// The contact peak of one partial g_ab.
#[derive(Clone, Debug, Serialize)]
pub struct PartialPeak {
    pub name: String,
    /// (R_a + R_b) / d̄.
    pub expected_pos: f64,
    pub peak: PeakStat,
}

/// How ordered a final structure is, from its g(r).
#[derive(Clone, Debug, Serialize)]
pub struct RdfMetrics {
    pub first: PeakStat,
    pub sqrt3: PeakStat,
    pub two: PeakStat,
    /// Lowest g between the √3 and 2 maxima (per seed, smoothed).
    pub split_dip: Stat,
    /// Seeds whose √3 and 2 maxima are separated by a dip below both.
    pub split_resolved_seeds: usize,
    pub third: PeakStat,
    /// Highest g in the whole second shell [1.5, 2.25].
    pub second_shell_max: Stat,
    /// Resolved maxima of the seed-mean g near contact, [0.75, 1.3].
    pub maxima_near_contact: Vec<f64>,
    /// Resolved maxima of the seed-mean g in the third shell.
    pub maxima_third_shell: Vec<f64>,
    pub partials: Vec<PartialPeak>,
    #[serde(skip)]
    pub ensemble: RdfEnsemble,
}

/// g(r) of the final configurations `finals` of one system and its peak
/// figures.
pub fn metrics(r: &Resolved, finals: &[Vec<[f64; 2]>], binary: bool) -> Result<RdfMetrics> {
    let refs: Vec<&[[f64; 2]]> = finals.iter().map(|x| x.as_slice()).collect();
    let e = rdf_ensemble(r, &refs, RDF_MAX_OVER_D, RDF_BINS)?;
    let x = &e.r_over_d;
    let mut dips = Vec::new();
    let mut resolved = 0;
    for g in &e.per_seed {
        let gs = smooth(g);
        if let (Some(a), Some(b)) = (peak(x, &gs, SQRT3), peak(x, &gs, TWO)) {
            let dip = (0..x.len())
                .filter(|&k| x[k] >= a.pos && x[k] <= b.pos)
                .map(|k| gs[k])
                .fold(f64::MAX, f64::min);
            dips.push(dip);
            if dip < a.height.min(b.height) {
                resolved += 1;
            }
        }
    }
    let shell_max: Vec<f64> = e
        .per_seed
        .iter()
        .filter_map(|g| peak(x, &smooth(g), SECOND_SHELL).map(|p| p.height))
        .collect();
    let mean_g: Vec<f64> = smooth(&e.g.iter().map(|p| p.0).collect::<Vec<_>>());
    let mut partials = Vec::new();
    if binary && r.species_radii.len() == 2 {
        let d = e.mean_diameter_m;
        let (ra, rb) = (r.species_radii[0], r.species_radii[1]);
        for (p, (name, _)) in e.partial.iter().enumerate() {
            let expected = match name.as_str() {
                "g_AA" => 2.0 * ra / d,
                "g_AB" => (ra + rb) / d,
                _ => 2.0 * rb / d,
            };
            let per: Vec<Vec<f64>> = e.per_seed_partial.iter().map(|s| s[p].clone()).collect();
            partials.push(PartialPeak {
                name: name.clone(),
                expected_pos: expected,
                peak: peak_stat(x, &per, (expected - 0.08, expected + 0.04)),
            });
        }
    }
    Ok(RdfMetrics {
        first: peak_stat(x, &e.per_seed, FIRST),
        sqrt3: peak_stat(x, &e.per_seed, SQRT3),
        two: peak_stat(x, &e.per_seed, TWO),
        split_dip: Stat::of(&dips),
        split_resolved_seeds: resolved,
        third: peak_stat(x, &e.per_seed, THIRD),
        second_shell_max: Stat::of(&shell_max),
        maxima_near_contact: maxima(x, &mean_g, (0.75, 1.3)),
        maxima_third_shell: maxima(x, &mean_g, THIRD),
        partials,
        ensemble: e,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peak_height_position_and_half_width_of_a_triangle() {
        // g = 1 + 4(1 − |r − 1|/0.1)+ on bins of 0.01: FWHM 0.1, height 5
        let r: Vec<f64> = (0..300).map(|k| 0.005 + 0.01 * k as f64).collect();
        let g: Vec<f64> = r
            .iter()
            .map(|&x| 1.0 + 4.0 * (1.0 - (x - 1.0).abs() / 0.1).max(0.0))
            .collect();
        let p = peak(&r, &g, (0.8, 1.2)).unwrap();
        assert!((p.pos - 0.995).abs() < 0.011, "{p:?}");
        assert!((p.height - 4.8).abs() < 0.05, "{p:?}");
        assert!((p.fwhm - 0.1).abs() < 0.011, "{p:?}");
    }

    #[test]
    fn two_close_peaks_are_resolved_and_a_shoulder_is_not() {
        let r: Vec<f64> = (0..300).map(|k| 0.005 + 0.01 * k as f64).collect();
        let bump = |x: f64, c: f64, h: f64| h * (-((x - c) / 0.02).powi(2)).exp();
        let g: Vec<f64> = r
            .iter()
            .map(|&x| 1.0 + bump(x, 0.9, 3.0) + bump(x, 1.0, 4.0) + bump(x, 1.1, 2.0))
            .collect();
        let m = maxima(&r, &g, (0.75, 1.3));
        assert_eq!(m.len(), 3, "{m:?}");
        let g2: Vec<f64> = r
            .iter()
            .map(|&x| 1.0 + bump(x, 1.0, 4.0) + bump(x, 1.02, 1.0))
            .collect();
        assert_eq!(maxima(&r, &g2, (0.75, 1.3)).len(), 1);
    }
}
