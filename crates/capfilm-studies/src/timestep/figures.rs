//! The figures of `capfilm study timestep` and the curves they draw:
//! `curves.csv` (IOF and NBL mean and s.d. against time per setting),
//! `timestep_iof_nbl.svg` (bands per family), `timestep_rdf.svg` (final
//! g(r)) and `timestep_cost.svg` (accuracy against cost).

use crate::timestep::measure::{compare, stat, Measured};
use crate::timestep::settings::Size;
use capfilm::ensemble::SeedRun;
use capfilm::error::{Error, Result};
use capfilm::output::csv_out::write_table;
use capfilm::output::plots::{line_chart, panels, Axis, Panel, Series};
use std::path::Path;

/// `curves.csv` and the figures (IOF/NBL bands, final g(r), accuracy
/// against cost).
pub(super) fn write_figures(out: &Path, size: Size, measured: &[Measured]) -> Result<()> {
    let global = &measured[0];
    // curves
    let t = global.runs[0].column("t_s")?;
    let mut cheader = vec!["t_s".to_string()];
    let mut cols: Vec<Vec<f64>> = Vec::new();
    let mut curves = Vec::new();
    for m in measured {
        let refs: Vec<&SeedRun> = m.runs.iter().collect();
        let bi = capfilm::ensemble::band(&refs, "iof")?;
        let bn = capfilm::ensemble::band(&refs, "nbl")?;
        if bi.len() != t.len() {
            return Err(Error::Input(format!(
                "{} has {} output times, the reference {}",
                m.variant.name,
                bi.len(),
                t.len()
            )));
        }
        for (name, b) in [("iof", &bi), ("nbl", &bn)] {
            cheader.push(format!("{}_{name}_mean", m.variant.name));
            cheader.push(format!("{}_{name}_sd", m.variant.name));
            cols.push(b.iter().map(|p| p.1).collect());
            cols.push(b.iter().map(|p| p.2).collect());
        }
        curves.push((m, bi, bn));
    }
    let crow: Vec<Vec<f64>> = (0..t.len())
        .map(|i| {
            let mut r = vec![t[i]];
            r.extend(cols.iter().map(|c| c[i]));
            r
        })
        .collect();
    let ch: Vec<&str> = cheader.iter().map(|s| s.as_str()).collect();
    write_table(&out.join("curves.csv"), &ch, &crow)?;
    // figures
    let families = [
        "dt",
        "rtol",
        "h_max",
        "model",
        super::settings::DEFAULT_FAMILY,
        "rebuild",
    ];
    let mut p: Vec<Panel> = Vec::new();
    for fam in families {
        let mut iof = Vec::new();
        let mut nbl = Vec::new();
        for (m, bi, bn) in curves.iter().filter(|c| c.0.variant.family == fam) {
            let s = |b: &[(f64, f64, f64)], name: &str| {
                Series::new(name, b.iter().map(|p| (p.0 * 1e6, p.1)).collect::<Vec<_>>()).with_band(
                    b.iter()
                        .map(|p| (p.0 * 1e6, p.1 - p.2, p.1 + p.2))
                        .collect(),
                )
            };
            iof.push(s(bi, &m.variant.label));
            nbl.push(s(bn, &m.variant.label));
        }
        p.push((
            format!("IOF, {fam}"),
            Axis::log("t (µs)"),
            Axis::linear("IOF"),
            iof,
        ));
        p.push((
            format!("NBL, {fam}"),
            Axis::log("t (µs)"),
            Axis::linear("NBL"),
            nbl,
        ));
    }
    panels(
        &out.join("timestep_iof_nbl.svg"),
        &format!(
            "IOF and NBL, mean ± 1 s.d. over {} seeds ({} particles)",
            size.seeds, size.particles
        ),
        &p,
        2,
    )?;
    let mut gp: Vec<Panel> = Vec::new();
    for fam in families {
        let series: Vec<Series> = measured
            .iter()
            .filter(|m| m.variant.family == fam)
            .map(|m| {
                let e = &m.rdf.ensemble;
                Series::new(
                    m.variant.label.clone(),
                    e.r_over_d
                        .iter()
                        .zip(&e.g)
                        .filter(|(x, _)| **x >= 1.3)
                        .map(|(x, g)| (*x, g.0))
                        .collect::<Vec<_>>(),
                )
            })
            .collect();
        gp.push((
            format!("final g(r) beyond contact, {fam}"),
            Axis::linear("r / d"),
            Axis::linear("g(r)"),
            series,
        ));
    }
    panels(
        &out.join("timestep_rdf.svg"),
        "Final g(r), mean over seeds",
        &gp,
        2,
    )?;
    // accuracy against cost
    let k_end = 2;
    let g_sd = stat(global, k_end).sd;
    let mut cost = Vec::new();
    for fam in families {
        let pts: Vec<(f64, f64)> = measured
            .iter()
            .filter(|m| m.variant.family == fam && !std::ptr::eq(*m, global))
            .map(|m| (m.wall.mean, compare(m, global, k_end).diff.abs().max(1e-5)))
            .collect();
        cost.push(Series::new(fam, pts).with_markers());
    }
    let walls: Vec<f64> = measured.iter().map(|m| m.wall.mean).collect();
    let (lo, hi) = (
        walls.iter().copied().fold(f64::MAX, f64::min),
        walls.iter().copied().fold(0.0, f64::max),
    );
    cost.push(Series::new("seed s.d. of IOF(t_end)", vec![(lo, g_sd), (hi, g_sd)]).dashed());
    cost.push(
        Series::new(
            "standard error of the difference",
            vec![
                (lo, g_sd * (2.0 / size.seeds as f64).sqrt()),
                (hi, g_sd * (2.0 / size.seeds as f64).sqrt()),
            ],
        )
        .dashed(),
    );
    line_chart(
        &out.join("timestep_cost.svg"),
        "|ΔIOF(t_end)| against the reference (verlet, finest Δt) vs wall time per run",
        &Axis::log("wall time per run (s)"),
        &Axis::log("|Δ IOF(t_end)|"),
        &cost,
    )?;
    Ok(())
}
