//! g(r) of the final structures (paper Figs. 3 and 4) and the numbers that
//! say how ordered they are: height, position and width of the contact peak,
//! of the split second peak at √3 and 2 diameters, of the third shell
//! (√7 ≈ 2.65 and 3), and for binary systems the peaks of the partials
//! g_AA, g_AB, g_BB at 2R_A, R_A + R_B and 2R_B.
//!
//! Peak figures are measured per seed on g smoothed by a 3-bin running mean
//! (bins of 0.01 mean diameters) and given as mean ± s.d. over seeds. The
//! width is the full width at half height above the uncorrelated level 1
//! (level 1 + (h − 1)/2), walked out from the maximum and clipped to the
//! peak's window (so the width of a peak that does not fall to half height
//! inside its window is the distance to the window edge).

use crate::reproduce::{SystemResult, RDF_BINS, RDF_MAX_OVER_D};
use capfilm::ensemble::{rdf_ensemble, RdfEnsemble, Stat};
use capfilm::error::Result;
use capfilm::output::csv_out::write_table;
use capfilm::output::plots::{panels, Axis, Panel, Series};
use capfilm::scene::Resolved;
use serde::Serialize;
use std::path::Path;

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

/// A vertical reference line (no legend entry).
fn vline(x: f64, y_top: f64) -> Series {
    Series::new("", vec![(x, 0.0), (x, y_top)]).dashed()
}

fn g_series(name: &str, r: &[f64], g: &[(f64, f64)], with_band: bool) -> Series {
    let s = Series::new(name, r.iter().zip(g).map(|(x, p)| (*x, p.0)).collect());
    if with_band {
        s.with_band(
            r.iter()
                .zip(g)
                .map(|(x, p)| (*x, p.0 - p.1, p.0 + p.1))
                .collect(),
        )
    } else {
        s
    }
}

/// Top of a g axis that shows the shells beyond the contact peak
/// (r/d̄ ≥ 1.3) with room for the band.
fn later_top(r: &[f64], g: &[(f64, f64)]) -> f64 {
    let m = r
        .iter()
        .zip(g)
        .filter(|(x, _)| **x >= 1.3)
        .map(|(_, p)| p.0 + p.1)
        .fold(1.0, f64::max);
    1.1 * m
}

fn y_top(g: &[(f64, f64)]) -> f64 {
    1.05 * g.iter().map(|p| p.0 + p.1).fold(1.0, f64::max)
}

/// Fig. 3: g(r) of the final mono 100 nm structure (band over seeds) and
/// the three mono sizes side by side.
pub fn figure3(out: &Path, s: &SystemResult, mono: &[&SystemResult]) -> Result<Vec<String>> {
    let e = &s.rdf.ensemble;
    let r = &e.r_over_d;
    let mut header = vec!["r_over_d".to_string(), "g_mean".into(), "g_sd".into()];
    let others: Vec<&&SystemResult> = mono.iter().filter(|m| m.name != s.name).collect();
    for m in &others {
        header.push(format!("{}_g_mean", m.name));
        header.push(format!("{}_g_sd", m.name));
    }
    let rows: Vec<Vec<f64>> = (0..r.len())
        .map(|k| {
            let mut row = vec![r[k], e.g[k].0, e.g[k].1];
            for m in &others {
                let g = &m.rdf.ensemble.g;
                row.push(g.get(k).map_or(f64::NAN, |p| p.0));
                row.push(g.get(k).map_or(f64::NAN, |p| p.1));
            }
            row
        })
        .collect();
    let stem = format!("fig3_rdf_{}", s.name);
    let h: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    write_table(&out.join(format!("{stem}.csv")), &h, &rows)?;
    let top = y_top(&e.g);
    let mut a = vec![g_series(
        &format!("{} (mean ± 1 s.d., {} seeds)", s.name, s.seeds),
        r,
        &e.g,
        true,
    )];
    for x in [1.0, 3f64.sqrt(), 2.0, 7f64.sqrt(), 3.0] {
        a.push(vline(x, top));
    }
    let zoom_top = later_top(r, &e.g);
    let mut z = vec![g_series("mean ± 1 s.d.", r, &e.g, true)];
    for x in [1.0, 3f64.sqrt(), 2.0, 7f64.sqrt(), 3.0] {
        z.push(vline(x, zoom_top));
    }
    let b: Vec<Series> = mono
        .iter()
        .map(|m| g_series(&m.name, &m.rdf.ensemble.r_over_d, &m.rdf.ensemble.g, false))
        .collect();
    let p: Vec<Panel> = vec![
        (
            format!(
                "(a) {} at t = {:.0} µs; lines at 1, √3, 2, √7, 3",
                s.name,
                1e6 * s.plateau.t_end_s
            ),
            Axis::linear("r / d"),
            Axis::linear("g(r)").with_range(0.0, top),
            a,
        ),
        (
            "(b) the same, g axis cut to show the later shells".into(),
            Axis::linear("r / d").with_range(1.2, 5.0),
            Axis::linear("g(r)").with_range(0.0, zoom_top),
            z,
        ),
        (
            "(c) the three mono sizes (r over each system's diameter)".into(),
            Axis::linear("r / d").with_range(1.2, 5.0),
            Axis::linear("g(r)").with_range(0.0, zoom_top),
            b,
        ),
    ];
    panels(
        &out.join(format!("{stem}.svg")),
        "Fig. 3: radial distribution function of the final mono-disperse structure",
        &p,
        3,
    )?;
    Ok(vec![format!("{stem}.csv"), format!("{stem}.svg")])
}

/// Fig. 4 (panel `letter`): g(r) and the partials of one binary system.
pub fn figure4(out: &Path, letter: &str, s: &SystemResult) -> Result<Vec<String>> {
    let e = &s.rdf.ensemble;
    let r = &e.r_over_d;
    let mut header = vec!["r_over_d".to_string(), "g_mean".into(), "g_sd".into()];
    for (name, _) in &e.partial {
        header.push(format!("{name}_mean"));
        header.push(format!("{name}_sd"));
    }
    let rows: Vec<Vec<f64>> = (0..r.len())
        .map(|k| {
            let mut row = vec![r[k], e.g[k].0, e.g[k].1];
            for (_, g) in &e.partial {
                row.push(g[k].0);
                row.push(g[k].1);
            }
            row
        })
        .collect();
    let stem = format!("fig4{letter}_rdf_{}", s.name);
    let h: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    write_table(&out.join(format!("{stem}.csv")), &h, &rows)?;
    let label = |name: &str| -> String {
        let (a, b) = match name {
            "g_AA" => (0, 0),
            "g_AB" => (0, 1),
            _ => (1, 1),
        };
        let nm = |k: usize| {
            s.radii_m
                .get(k)
                .map_or("?".to_string(), |r| format!("{:.0}", r * 1e9))
        };
        format!("{name} ({}–{} nm)", nm(a), nm(b))
    };
    let mut full = vec![g_series("g (all pairs), ± 1 s.d.", r, &e.g, true)];
    for (name, g) in &e.partial {
        full.push(g_series(&label(name), r, g, false).dashed());
    }
    let top = e
        .partial
        .iter()
        .map(|(_, g)| y_top(g))
        .fold(y_top(&e.g), f64::max);
    let zoom_idx: Vec<usize> = (0..r.len())
        .filter(|&k| r[k] >= 0.6 && r[k] <= 1.5)
        .collect();
    let zoom_pts = |g: &[(f64, f64)]| -> Vec<(f64, f64)> {
        zoom_idx.iter().map(|&k| (r[k], g[k].0)).collect()
    };
    let mut zoom = vec![Series::new("g (all pairs)", zoom_pts(&e.g))];
    for (name, g) in &e.partial {
        zoom.push(Series::new(label(name), zoom_pts(g)).dashed());
    }
    for p in &s.rdf.partials {
        zoom.push(vline(p.expected_pos, top));
    }
    let zoom_top = later_top(r, &e.g);
    let mut later = vec![g_series("g (all pairs), ± 1 s.d.", r, &e.g, true)];
    for (name, g) in &e.partial {
        later.push(g_series(&label(name), r, g, false).dashed());
    }
    let p: Vec<Panel> = vec![
        (
            format!(
                "({letter}) {} at t = {:.0} µs, {} seeds",
                s.name,
                1e6 * s.plateau.t_end_s,
                s.seeds
            ),
            Axis::linear("r / mean diameter"),
            Axis::linear("g(r)").with_range(0.0, top),
            full,
        ),
        (
            "contact peaks; lines at 2R_A, R_A + R_B, 2R_B".into(),
            Axis::linear("r / mean diameter").with_range(0.6, 1.5),
            Axis::linear("g(r)").with_range(0.0, top),
            zoom,
        ),
        (
            "later shells (g axis cut)".into(),
            Axis::linear("r / mean diameter").with_range(1.3, 5.0),
            Axis::linear("g(r)").with_range(0.0, zoom_top),
            later,
        ),
    ];
    panels(
        &out.join(format!("{stem}.svg")),
        &format!(
            "Fig. 4{letter}: radial distribution functions of {}",
            s.name
        ),
        &p,
        3,
    )?;
    Ok(vec![format!("{stem}.csv"), format!("{stem}.svg")])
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
