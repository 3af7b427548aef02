//! CSV tables and SVG figures of `capfilm study performance`: the runs of
//! the method ladders (`methods.csv`), the scaling points, the Delaunay
//! staleness sweep and the accepted-step histograms of the adaptive solvers,
//! with the figures drawn from them. The Markdown report is in
//! `report`.

use crate::performance::methods::{AdaptiveDiagnostics, RunResult};
use crate::performance::neighbors::DelaunayStaleness;
use crate::performance::scaling::ScalingPoint;
use crate::report::sci;
use capfilm::error::Result;
use capfilm::output::atomic::write_atomic;
use capfilm::output::plots::{line_chart, Axis, Series};
use std::path::Path;

pub(super) fn opt(x: Option<f64>, d: usize) -> String {
    x.map_or("failed".into(), |v| sci(v, d))
}

fn write_csv(path: &Path, header: &[&str], rows: &[Vec<String>]) -> Result<()> {
    let mut s = header.join(",");
    s.push('\n');
    for r in rows {
        s.push_str(&r.join(","));
        s.push('\n');
    }
    write_atomic(path, s.as_bytes())
}

fn run_row(r: &RunResult) -> Vec<String> {
    vec![
        format!("\"{}\"", r.label),
        r.knob.clone(),
        sci(r.value, 3),
        r.seed.to_string(),
        opt(r.wall_s, 4),
        r.steps.to_string(),
        r.accepted.to_string(),
        r.rejected.to_string(),
        r.f_evals.to_string(),
        r.jac_evals.to_string(),
        r.factorizations.to_string(),
        sci(r.h_median_s, 3),
        r.rebuilds.to_string(),
        format!("{:.4}", r.iof),
        format!("{:.4}", r.nbl),
        r.matches.map_or("-".into(), |m| m.to_string()),
        format!(
            "\"{}\"",
            r.error.clone().unwrap_or_default().replace('"', "'")
        ),
    ]
}

const RUN_HEADER: [&str; 17] = [
    "label",
    "knob",
    "value",
    "seed",
    "wall_s",
    "steps",
    "accepted",
    "rejected",
    "f_evals",
    "jac_evals",
    "factorizations",
    "h_median_s",
    "triangulations",
    "iof",
    "nbl",
    "matches",
    "error",
];

#[allow(clippy::too_many_arguments)]
pub(super) fn write_outputs(
    out: &Path,
    reference: &[RunResult],
    ladder: &[RunResult],
    fastest_seeds: &[RunResult],
    scaling: &[ScalingPoint],
    stale: &[DelaunayStaleness],
    diags: &[AdaptiveDiagnostics],
) -> Result<Vec<String>> {
    let rows: Vec<Vec<String>> = reference
        .iter()
        .chain(ladder)
        .chain(fastest_seeds.iter().skip(1))
        .map(run_row)
        .collect();
    write_csv(&out.join("methods.csv"), &RUN_HEADER, &rows)?;
    let rows: Vec<Vec<String>> = scaling
        .iter()
        .map(|p| {
            vec![
                p.n.to_string(),
                p.steps.to_string(),
                p.pairs.to_string(),
                format!("{:.4}", p.setup_s),
                format!("{:.5}", p.wall_s),
                format!("{:.2}", p.us_per_step),
                format!("{:.2}", p.ns_per_particle_step),
                format!("{:.4e}", p.particle_steps_per_s),
                p.triangulations.to_string(),
                p.flip_repairs.to_string(),
                p.short_builds.to_string(),
                format!("{:.5}", p.forces_s),
                format!("{:.5}", p.rebuild_s),
                format!("{:.5}", p.noise_s),
                p.vm_hwm_kb.map_or("-".into(), |v| v.to_string()),
            ]
        })
        .collect();
    write_csv(
        &out.join("scaling.csv"),
        &[
            "n",
            "steps",
            "pairs",
            "setup_s",
            "wall_s",
            "us_per_step",
            "ns_per_particle_step",
            "particle_steps_per_s",
            "triangulations",
            "flip_repairs",
            "short_builds",
            "forces_s",
            "rebuild_s",
            "noise_s",
            "vm_hwm_kb",
        ],
        &rows,
    )?;
    let rows: Vec<Vec<String>> = stale
        .iter()
        .map(|s| {
            vec![
                s.displacement_fraction.to_string(),
                s.steps.to_string(),
                s.samples.to_string(),
                s.triangulations.to_string(),
                s.flip_repairs.to_string(),
                format!("{:.4e}", s.mean_differing_fraction),
                format!("{:.4e}", s.max_differing_fraction),
                format!("{:.4e}", s.mean_force_rel_error),
                format!("{:.4e}", s.max_force_rel_error),
            ]
        })
        .collect();
    write_csv(
        &out.join("delaunay_staleness.csv"),
        &[
            "displacement_fraction",
            "steps",
            "samples",
            "triangulations",
            "flip_repairs",
            "mean_differing_fraction",
            "max_differing_fraction",
            "mean_force_rel_error",
            "max_force_rel_error",
        ],
        &rows,
    )?;
    let mut rows = Vec::new();
    for d in diags {
        for (h, c) in &d.h_hist {
            rows.push(vec![
                format!("\"{}\"", d.label),
                sci(d.rtol, 2),
                sci(*h, 4),
                c.to_string(),
            ]);
        }
    }
    write_csv(
        &out.join("adaptive_step_histogram.csv"),
        &["label", "rtol", "h_bin_lo_s", "count"],
        &rows,
    )?;
    let mut figures = Vec::new();
    // scaling
    let pts = |g: fn(&ScalingPoint) -> f64| -> Vec<(f64, f64)> {
        scaling.iter().map(|p| (p.n as f64, g(p))).collect()
    };
    line_chart(
        &out.join("scaling.svg"),
        "Verlet step cost against N (clustered paper scene)",
        &Axis::log("particles N"),
        &Axis::log("ns per particle-step / µs per step"),
        &[
            Series::new("ns per particle-step", pts(|p| p.ns_per_particle_step)).with_markers(),
            Series::new("µs per step", pts(|p| p.us_per_step))
                .with_markers()
                .dashed(),
        ],
    )?;
    figures.push("scaling.svg".to_string());
    // observables against time: reference seeds and the chosen runs
    let chosen: Vec<&RunResult> = ladder.iter().filter(|r| r.matches == Some(true)).collect();
    for (col, name, file) in [
        (1usize, "IOF", "iof_methods.svg"),
        (2, "NBL", "nbl_methods.svg"),
    ] {
        let mut series = Vec::new();
        for r in reference.iter() {
            let pts: Vec<(f64, f64)> = r
                .series
                .iter()
                .map(|s| (s.0 * 1e6, if col == 1 { s.1 } else { s.2 }))
                .collect();
            let mut srs = Series::new(
                if r.seed == 1 {
                    "verlet 1e-10 (reference seeds)".to_string()
                } else {
                    String::new()
                },
                pts,
            );
            if r.seed != 1 {
                srs = srs.dashed();
            }
            series.push(srs);
        }
        for r in &chosen {
            let pts: Vec<(f64, f64)> = r
                .series
                .iter()
                .map(|s| (s.0 * 1e6, if col == 1 { s.1 } else { s.2 }))
                .collect();
            series.push(Series::new(
                format!("{} {}={:e}", r.label, r.knob, r.value),
                pts,
            ));
        }
        line_chart(
            &out.join(file),
            &format!("{name} against time: reference seeds and matching candidates"),
            &Axis::linear("t (µs)"),
            &Axis::linear(name),
            &series,
        )?;
        figures.push(file.to_string());
    }
    if !diags.is_empty() {
        let series: Vec<Series> = diags
            .iter()
            .map(|d| {
                Series::new(
                    format!("{} rtol {:e}", d.label, d.rtol),
                    d.h_hist.iter().map(|(h, c)| (*h, *c as f64)).collect(),
                )
                .with_markers()
            })
            .collect();
        line_chart(
            &out.join("adaptive_step_histogram.svg"),
            "Accepted step sizes of the adaptive solvers (early phase), 5 bins per decade",
            &Axis::log("h (s)"),
            &Axis::log("accepted steps"),
            &series,
        )?;
        figures.push("adaptive_step_histogram.svg".to_string());
    }
    if stale.len() > 1 {
        line_chart(
            &out.join("delaunay_staleness.svg"),
            "Stale capillary neighbours against the re-triangulation threshold",
            &Axis::log("neighbors.displacement_fraction (× R_min)"),
            &Axis::log("fraction of differing edges / relative force error"),
            &[
                Series::new(
                    "mean differing edge fraction",
                    stale
                        .iter()
                        .map(|s| (s.displacement_fraction, s.mean_differing_fraction))
                        .collect(),
                )
                .with_markers(),
                Series::new(
                    "max differing edge fraction",
                    stale
                        .iter()
                        .map(|s| (s.displacement_fraction, s.max_differing_fraction))
                        .collect(),
                )
                .with_markers()
                .dashed(),
                Series::new(
                    "mean relative capillary force error",
                    stale
                        .iter()
                        .map(|s| (s.displacement_fraction, s.mean_force_rel_error))
                        .collect(),
                )
                .with_markers(),
            ],
        )?;
        figures.push("delaunay_staleness.svg".to_string());
    }
    Ok(figures)
}
