//! Outputs of `capfilm study timestep`: `runs.csv` (one row per run),
//! `summary.csv` (one row per setting, with the flags of settings that
//! change an observable beyond the seed spread), `curves.csv` and the
//! figures (IOF/NBL bands, final g(r), accuracy against cost), and
//! `REPORT.md`.

use crate::report::{sci, Report};
use crate::reproduce::{write_csv, Field};
use crate::timestep::measure::{compare, stat, Measured, OBS_NAMES};
use crate::timestep::{Size, Z_RESOLVED};
use crate::StudyOptions;
use capfilm::ensemble::SeedRun;
use capfilm::error::{Error, Result};
use capfilm::output::csv_out::write_table;
use capfilm::output::plots::{line_chart, panels, Axis, Panel, Series};
use std::path::Path;

/// What the summary table found, for the report and the headline.
pub(super) struct Findings {
    /// One line per setting and observable changed beyond the seed spread.
    pub(super) flagged: Vec<String>,
    /// Number of comparisons made (for the flags expected by chance).
    pub(super) comparisons: usize,
    /// Rows of the report's table, one per setting.
    pub(super) table: Vec<Vec<String>>,
}

/// `runs.csv` and `summary.csv`; returns what the summary found.
pub(super) fn write_tables(out: &Path, measured: &[Measured]) -> Result<Findings> {
    let global = &measured[0];
    let family_ref = |fam: &str| -> &Measured {
        measured
            .iter()
            .find(|m| m.variant.family == fam)
            .unwrap_or(global)
    };
    // per-run table
    let mut rows = Vec::new();
    for m in measured {
        for (run, o) in m.runs.iter().zip(&m.obs) {
            let mut row = vec![
                Field::T(m.variant.name.clone()),
                Field::T(m.variant.family.into()),
                Field::F(run.seed as f64),
            ];
            for k in 0..OBS_NAMES.len() {
                row.push(Field::F(o.get(k)));
            }
            row.push(Field::F(run.wall_s()));
            row.push(Field::F(run.summary["steps"].as_f64().unwrap_or(f64::NAN)));
            row.push(Field::F(
                run.summary["solver"]["f_evals"]
                    .as_f64()
                    .unwrap_or(f64::NAN),
            ));
            rows.push(row);
        }
    }
    write_csv(
        &out.join("runs.csv"),
        &[
            "variant",
            "family",
            "seed",
            "iof_mid",
            "nbl_mid",
            "iof_end",
            "nbl_end",
            "g_contact",
            "g_shell2",
            "wall_s",
            "steps",
            "f_evals",
        ],
        &rows,
    )?;
    // summary table
    let mut srows = Vec::new();
    let mut flagged = Vec::new();
    let mut comparisons = 0usize;
    let mut table = Vec::new();
    for m in measured {
        let fref = family_ref(m.variant.family);
        let mut row = vec![
            Field::T(m.variant.name.clone()),
            Field::T(m.variant.family.into()),
            Field::F(m.wall.mean),
            Field::F(m.steps.mean),
            Field::F(m.f_evals.mean),
        ];
        let mut cells = vec![m.variant.label.clone(), format!("{:.2}", m.wall.mean)];
        for k in 0..OBS_NAMES.len() {
            let s = stat(m, k);
            let cf = compare(m, fref, k);
            let cg = compare(m, global, k);
            row.extend([
                Field::F(s.mean),
                Field::F(s.sd),
                Field::F(cf.diff),
                Field::F(cf.in_sd),
                Field::F(cf.z),
                Field::F(cf.z_paired),
                Field::F(cg.diff),
                Field::F(cg.z),
                Field::F(cg.z_paired),
            ]);
            let digits = if k >= 4 { 1 } else { 3 };
            cells.push(format!(
                "{} ({:+.*}, z {:.1}, zp {:.1})",
                s.pm(digits),
                digits,
                cg.diff,
                cg.z,
                cg.z_paired
            ));
            if !std::ptr::eq(m, global) {
                comparisons +=
                    1 + usize::from(!std::ptr::eq(m, fref) && !std::ptr::eq(fref, global));
            }
            if !std::ptr::eq(m, global) && (cg.z > Z_RESOLVED || cf.z > Z_RESOLVED) {
                flagged.push(format!(
                    "{}: {} differs by {:+.4} from the global reference (z = {:.1}, paired z = {:.1}, {:.1} seed s.d.) and by {:+.4} from its family's finest setting (z = {:.1})",
                    m.variant.label, OBS_NAMES[k], cg.diff, cg.z, cg.z_paired, cg.in_sd, cf.diff, cf.z
                ));
            }
        }
        table.push(cells);
        srows.push(row);
    }
    let mut sheader: Vec<String> = ["variant", "family", "wall_s", "steps", "f_evals"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for k in [
        "iof_mid",
        "nbl_mid",
        "iof_end",
        "nbl_end",
        "g_contact",
        "g_shell2",
    ] {
        for s in [
            "mean",
            "sd",
            "diff_family",
            "diff_over_sd_family",
            "z_family",
            "zpaired_family",
            "diff_global",
            "z_global",
            "zpaired_global",
        ] {
            sheader.push(format!("{k}_{s}"));
        }
    }
    let sh: Vec<&str> = sheader.iter().map(|s| s.as_str()).collect();
    write_csv(&out.join("summary.csv"), &sh, &srows)?;
    Ok(Findings {
        flagged,
        comparisons,
        table,
    })
}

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
    let families = ["dt", "rtol", "h_max", "model", "rebuild"];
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

/// `REPORT.md`; `chance` is (degrees of freedom, P(z > [`Z_RESOLVED`])) of
/// the difference of two ensembles of the same distribution.
#[allow(clippy::too_many_arguments)]
pub(super) fn write_report(
    out: &Path,
    opts: &StudyOptions,
    size: Size,
    measured: &[Measured],
    n_runs: (usize, usize, f64),
    wall: f64,
    findings: &Findings,
    chance: (f64, f64),
) -> Result<()> {
    let global = &measured[0];
    let (df, p3) = chance;
    let flagged = &findings.flagged;
    let comparisons = findings.comparisons;
    let table = &findings.table;
    let mut rep = Report::new("Timestep sensitivity of the paper's observables");
    rep.para(&format!(
        "Reduced paper scene: mono 100 nm with Table 1's parameters, **{} particles** at coverage 0.05, inertial model (lubrication and contact dashpot on) except where a setting says overdamped, Brownian on, **{} seeds** per setting (seed k starts every setting from the same placement), to **t_end = {} s**, output on a log grid (10 points per decade from 10 ns). {} settings, {} runs ({} read back from an earlier invocation with `--reuse`; the runs' own wall times sum to {:.0} s), {:.0} s wall for this invocation on {} threads{}.",
        size.particles,
        size.seeds,
        sci(size.t_end_s, 2),
        measured.len(),
        n_runs.0,
        n_runs.1,
        n_runs.2,
        wall,
        rayon::current_num_threads(),
        if opts.sets.is_empty() { String::new() } else { format!("; user overrides `{}`", opts.sets.join(" ")) }
    ));
    rep.para(&format!(
        "Each cell: mean ± s.d. over seeds; in brackets the difference from the global reference ({}), Welch's z (difference over its standard error) and the paired z (per-seed differences, same initial placement). A setting changes an observable *beyond the seed-to-seed spread* when z > {Z_RESOLVED} against the global reference or against its family's finest setting. Wall time is per run (s).",
        global.variant.label
    ));
    rep.para(&format!(
        "How many flags chance alone gives: with {} seeds per setting, z of two ensembles of the same distribution follows Student's t with ≈ 2(K − 1) = {df:.0} degrees of freedom, so P(z > {Z_RESOLVED}) = {p3:.3}; over the {comparisons} comparisons below about {:.1} flags are expected with no effect at all. An isolated flag near z = {Z_RESOLVED} is therefore not evidence; a flag with a large paired z, or in several observables of one setting, is.",
        size.seeds,
        comparisons as f64 * p3
    ));
    let mut header = vec!["setting", "wall (s)"];
    header.extend(OBS_NAMES);
    rep.table(&header, table);
    rep.section("Conclusions");
    if flagged.is_empty() {
        rep.para(&format!("No setting changes any observable beyond the seed-to-seed spread (every z ≤ {Z_RESOLVED} against the global reference and against its family's finest setting)."));
    } else {
        rep.para(&format!(
            "Settings that change an observable beyond the seed-to-seed spread (z > {Z_RESOLVED}):\n\n{}",
            flagged.iter().map(|f| format!("- {f}")).collect::<Vec<_>>().join("\n")
        ));
        rep.para("Every other setting and observable agrees with the reference within the spread.");
        if flagged.iter().any(|f| f.starts_with("overdamped")) {
            rep.para("A flag on an overdamped setting is a difference of the model, not of the numerics: the overdamped model drops the velocity-dependent pair forces (lubrication and the contact dashpot, docs/DESIGN.md §2), so the last nanometres of each approach are not slowed and the film can run ahead early on. Compare the overdamped rows with each other (the family z) to see that the tolerance does not move it, and their t_end columns to see whether it persists.");
        }
    }
    for (name, what) in [
        (
            "overdamped-rosenbrock-rtol1e-2",
            "The reproduction protocol's setting (overdamped, rosenbrock, rtol 1e-2)",
        ),
        (
            "rosenbrock-rtol1e-2",
            "The inertial model at the protocol's tolerance (rosenbrock, rtol 1e-2)",
        ),
    ] {
        let Some(pm) = measured.iter().find(|m| m.variant.name == name) else {
            continue;
        };
        let c = compare(pm, global, 2);
        let cn = compare(pm, global, 3);
        rep.para(&format!(
            "{what} against the reference: ΔIOF(t_end) = {:+.4} (z = {:.1}, paired z = {:.1}), ΔNBL(t_end) = {:+.4} (z = {:.1}), at {:.1}× less wall time ({:.2} s against {:.2} s per run).",
            c.diff, c.z, c.z_paired, cn.diff, cn.z, global.wall.mean / pm.wall.mean, pm.wall.mean, global.wall.mean
        ));
    }
    rep.figure(
        "timestep_iof_nbl.svg",
        "IOF and NBL against time per family, ±1 s.d. bands",
    );
    rep.figure(
        "timestep_rdf.svg",
        "Final g(r) beyond the contact peak per family",
    );
    rep.figure("timestep_cost.svg", "Difference from the reference against wall time per run, with the seed s.d. and the standard error of a difference");
    rep.para("Data: `runs.csv` (one row per run), `summary.csv` (one row per setting: means, s.d., differences, z), `curves.csv` (IOF and NBL mean and s.d. against time per setting).");
    rep.command(if opts.quick {
        "cargo run --release -- study timestep --quick"
    } else {
        "cargo run --release -- study timestep"
    });
    rep.write(&out.join("REPORT.md"))
}
