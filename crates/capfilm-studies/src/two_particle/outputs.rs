//! CSV tables and SVG figures of `capfilm study two-particle`.

use crate::two_particle::measure::{CaseRun, InertialGap, K1Point};
use crate::two_particle::overrides::OverrideRow;
use capfilm::error::Result;
use capfilm::output::plots::{line_chart, panels, Axis, Series};
use capfilm::verify::cases::{cell, write_text_table};
use std::path::Path;

/// Write `cases.csv`, `trajectories.csv`, `k1_gap.csv`, `inertial_gap.csv`
/// and `verify_overrides.csv`.
pub fn write_tables(
    out: &Path,
    runs: &[CaseRun],
    sweep: &[K1Point],
    gaps: &[InertialGap],
    overrides: &[OverrideRow],
) -> Result<()> {
    let rows: Vec<Vec<String>> = runs
        .iter()
        .map(|r| {
            vec![
                r.case.to_string(),
                r.method.clone(),
                // every solver is built: the column stays for readers of cases.csv
                "true".to_string(),
                cell(r.t_contact),
                cell(r.t_contact_ref),
                cell(r.rel_error),
                r.f_evals.to_string(),
                r.accepted.to_string(),
                r.rejected.to_string(),
                cell(r.traj_max_abs),
                cell(r.t_dmin),
                cell(r.t_dmin_ref),
                cell(r.overlap),
                cell(r.overlap_ref),
                cell(r.wall_s),
            ]
        })
        .collect();
    write_text_table(
        &out.join("cases.csv"),
        &[
            "case",
            "method",
            "available",
            "contact_time_s",
            "reference_s",
            "rel_error",
            "f_evals",
            "accepted",
            "rejected",
            "trajectory_max_abs_m",
            "t_gap_dmin_s",
            "t_gap_dmin_reference_s",
            "overlap_2us_m",
            "overlap_reference_m",
            "wall_s",
        ],
        &rows,
    )?;
    let mut traj = Vec::new();
    for r in runs.iter() {
        for &(t, l, lr) in &r.samples {
            traj.push(vec![
                r.case.to_string(),
                r.method.clone(),
                cell(t),
                cell(l),
                cell(lr),
            ]);
        }
    }
    write_text_table(
        &out.join("trajectories.csv"),
        &["case", "method", "t_s", "L_m", "L_reference_m"],
        &traj,
    )?;
    let rows: Vec<Vec<String>> = sweep
        .iter()
        .map(|p| {
            vec![
                cell(p.q_l0),
                cell(p.q),
                cell(p.t_asym),
                cell(p.t_k1),
                cell(p.gap),
                cell(p.num_stiff),
                cell(p.num_dopri5),
            ]
        })
        .collect();
    write_text_table(
        &out.join("k1_gap.csv"),
        &[
            "qL0",
            "q_per_m",
            "t_1overL_s",
            "t_K1_s",
            "gap",
            "numeric_stiff_rel_error",
            "numeric_dopri5_rel_error",
        ],
        &rows,
    )?;
    let rows: Vec<Vec<String>> = gaps
        .iter()
        .map(|g| {
            vec![
                cell(g.radius),
                cell(g.tau),
                cell(g.t_overdamped),
                cell(g.t_inertial),
                g.reference.clone(),
                cell(g.reference_spread),
                cell(g.cross_check),
                cell(g.gap_over_tau),
                cell(g.eps),
                cell(g.series[0]),
                cell(g.series[1]),
                cell(g.series[2]),
            ]
        })
        .collect();
    write_text_table(
        &out.join("inertial_gap.csv"),
        &[
            "radius_m",
            "tau_s",
            "t_overdamped_s",
            "t_inertial_s",
            "reference",
            "reference_spread",
            "ode_solvers_cross_check",
            "gap_over_tau",
            "eps",
            "series1",
            "series2",
            "series3",
        ],
        &rows,
    )?;
    let rows: Vec<Vec<String>> = overrides
        .iter()
        .map(|o| {
            vec![
                o.label.clone(),
                o.sets.join(" "),
                o.l0.map(cell).unwrap_or_default(),
                cell(o.q_l0),
                o.reference.clone(),
                cell(o.stiff.0),
                o.stiff.1.to_string(),
                cell(o.dopri5.0),
                o.dopri5.1.to_string(),
                cell(o.cross_check),
            ]
        })
        .collect();
    write_text_table(
        &out.join("verify_overrides.csv"),
        &[
            "override",
            "sets",
            "l0_m",
            "qL0",
            "reference",
            "rel_error_stiff",
            "f_evals_stiff",
            "rel_error_dopri5",
            "f_evals_dopri5",
            "cross_check_rel",
        ],
        &rows,
    )
}

/// Write `trajectory_error.svg`, `caseE.svg`, `k1_gap.svg` and
/// `inertial_gap.svg`.
pub fn write_figures(
    out: &Path,
    runs: &[CaseRun],
    sweep: &[K1Point],
    threshold: f64,
    water: (f64, f64),
    gaps: &[InertialGap],
) -> Result<()> {
    // trajectory errors, one panel per case
    let mut ps = Vec::new();
    let cases: Vec<char> = runs
        .iter()
        .map(|r| r.case)
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    for c in &cases {
        let series: Vec<Series> = runs
            .iter()
            .filter(|r| r.case == *c)
            .map(|r| {
                Series::new(
                    r.method.clone(),
                    r.samples
                        .iter()
                        .map(|&(t, l, lr)| (t, ((l - lr).abs() / r.l0).max(1e-17)))
                        .collect(),
                )
            })
            .collect();
        if series.is_empty() {
            continue;
        }
        ps.push((
            format!("case {c}"),
            Axis::linear("t (s)"),
            Axis::log("|L − L_ref| / L0"),
            series,
        ));
    }
    if !ps.is_empty() {
        panels(
            &out.join("trajectory_error.svg"),
            "Trajectory error at the reference rows (rtol 1e-10)",
            &ps,
            3,
        )?;
    }
    // case E
    if let Some(e) = runs.iter().find(|r| r.case == 'E') {
        let lc = 200e-9;
        let reference: Vec<(f64, f64)> = e
            .samples
            .iter()
            .map(|&(t, _, lr)| (t, (lr - lc) * 1e9))
            .collect();
        let mut full = vec![Series::new("reference (mpmath)", reference.clone())];
        let mut zoom = vec![Series::new(
            "reference (mpmath)",
            reference
                .iter()
                .copied()
                .filter(|p| p.0 > 4.85e-7 && p.0 < 5.4e-7)
                .collect(),
        )];
        for r in runs.iter().filter(|r| r.case == 'E') {
            let pts: Vec<(f64, f64)> = r
                .samples
                .iter()
                .map(|&(t, l, _)| (t, (l - lc) * 1e9))
                .collect();
            full.push(Series::new(r.method.clone(), pts.clone()).dashed());
            zoom.push(
                Series::new(
                    r.method.clone(),
                    pts.into_iter()
                        .filter(|p| p.0 > 4.85e-7 && p.0 < 5.4e-7)
                        .collect(),
                )
                .dashed(),
            );
        }
        panels(
            &out.join("caseE.svg"),
            "Case E: surface gap L − 2R",
            &[
                (
                    "0 – 2 µs".into(),
                    Axis::linear("t (s)"),
                    Axis::linear("gap (nm)"),
                    full,
                ),
                (
                    "around contact".into(),
                    Axis::linear("t (s)"),
                    Axis::linear("gap (nm)"),
                    zoom,
                ),
            ],
            2,
        )?;
    }
    // K1 gap
    let pts: Vec<(f64, f64)> = sweep.iter().map(|p| (p.q_l0, p.gap.abs())).collect();
    let (lo, hi) = (
        sweep.first().map(|p| p.q_l0).unwrap_or(1e-4),
        sweep.last().map(|p| p.q_l0).unwrap_or(3.0),
    );
    line_chart(
        &out.join("k1_gap.svg"),
        "Contact-time gap t_K1/t_1/L − 1 (L0 = 1 µm, L_c = 200 nm)",
        &Axis::log("q L0"),
        &Axis::log("relative gap"),
        &[
            Series::new("GK15 quadrature vs closed form", pts).with_markers(),
            Series::new("1 %", vec![(lo, 0.01), (hi, 0.01)]).dashed(),
            Series::new(
                format!("1% at qL0 = {threshold:.3}"),
                vec![(threshold, 0.01)],
            )
            .scatter(),
            Series::new("water, q = 369 /m", vec![water]).scatter(),
        ],
    )?;
    // inertial gap
    let r_nm = |g: &InertialGap| g.radius * 1e9;
    line_chart(
        &out.join("inertial_gap.svg"),
        "Inertial − overdamped contact time in units of m/ζ",
        &Axis::linear("R (nm)"),
        &Axis::linear("Δt / (m/ζ)"),
        &[
            Series::new(
                "measured",
                gaps.iter().map(|g| (r_nm(g), g.gap_over_tau)).collect(),
            )
            .scatter(),
            Series::new(
                "1 + ln(L0/Lc)",
                gaps.iter().map(|g| (r_nm(g), g.series[0])).collect(),
            )
            .dashed(),
            Series::new(
                "+ O(ε)",
                gaps.iter().map(|g| (r_nm(g), g.series[1])).collect(),
            )
            .dashed(),
            Series::new(
                "+ O(ε²)",
                gaps.iter().map(|g| (r_nm(g), g.series[2])).collect(),
            )
            .dashed(),
        ],
    )?;
    Ok(())
}
