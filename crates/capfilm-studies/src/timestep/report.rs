//! The report of `capfilm study timestep`: the typed result assembled from
//! the measurements, written as `timestep.json` and rendered into REPORT.md
//! from the template `REPORT.md.j2` (the prose lives there, not here).

use crate::timestep::limits::Z_RESOLVED;
use crate::timestep::measure::{compare, first_value, stat, Measured, OBS_NAMES};
use crate::timestep::result::{
    Flag, Limits, ObsRow, Pair, Protocol, SettingRow, SettingSummary, Summary, TimestepResult,
};
use crate::timestep::settings::Size;
use crate::StudyOptions;
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use std::path::Path;

/// The report's template (Markdown with MiniJinja tags).
pub const TEMPLATE: &str = include_str!("REPORT.md.j2");
/// The one-line headline (`capfilm study timestep` prints it).
pub const HEADLINE: &str = include_str!("headline.txt.j2");
/// One line per flagged setting and observable (`flagged`).
pub const FLAG: &str = include_str!("flag.txt.j2");

/// How the runs went: runs made, of them read back with `--reuse`, the sum
/// of their own wall times (s), and the wall time of this invocation (s).
pub struct RunCounts {
    pub runs: usize,
    pub reused: usize,
    pub wall_runs_sum_s: f64,
    pub wall_s: f64,
}

fn pair(measured: &[Measured], a: &str, b: &str) -> Option<Pair> {
    let ma = measured.iter().find(|m| m.variant.name == a)?;
    let mb = measured.iter().find(|m| m.variant.name == b)?;
    Some(Pair {
        iof_end: [stat(ma, 2).mean, stat(mb, 2).mean],
        iof_end_sd: [stat(ma, 2).sd, stat(mb, 2).sd],
        z_iof_end: compare(ma, mb, 2).z,
        nbl_end: [stat(ma, 3).mean, stat(mb, 3).mean],
        z_nbl_end: compare(ma, mb, 3).z,
        z_iof_mid: compare(ma, mb, 0).z,
        z_nbl_mid: compare(ma, mb, 1).z,
    })
}

fn protocol(measured: &[Measured], name: &str) -> Option<Protocol> {
    let global = measured.first()?;
    let pm = measured.iter().find(|m| m.variant.name == name)?;
    Some(Protocol {
        iof_end: compare(pm, global, 2),
        nbl_end: compare(pm, global, 3),
        speedup: global.wall.mean / pm.wall.mean,
        wall_s: pm.wall.mean,
        wall_reference_s: global.wall.mean,
    })
}

/// The typed result of the study from its measurements (headline and flag
/// lines included). `measured[0]` is the global reference.
pub(super) fn result(
    opts: &StudyOptions,
    size: Size,
    measured: &[Measured],
    counts: &RunCounts,
) -> Result<TimestepResult> {
    let global = measured
        .first()
        .ok_or_else(|| Error::Input("timestep study: no settings".into()))?;
    let family_ref = |fam: &str| -> &Measured {
        measured
            .iter()
            .find(|m| m.variant.family == fam)
            .unwrap_or(global)
    };
    let mut table = Vec::new();
    let mut flags = Vec::new();
    let mut comparisons = 0usize;
    for m in measured {
        let fref = family_ref(m.variant.family);
        let mut obs = Vec::new();
        for k in 0..OBS_NAMES.len() {
            let s = stat(m, k);
            let cf = compare(m, fref, k);
            let cg = compare(m, global, k);
            if !std::ptr::eq(m, global) {
                comparisons +=
                    1 + usize::from(!std::ptr::eq(m, fref) && !std::ptr::eq(fref, global));
            }
            if !std::ptr::eq(m, global) && (cg.z > Z_RESOLVED || cf.z > Z_RESOLVED) {
                flags.push(Flag {
                    setting: m.variant.label.clone(),
                    family: m.variant.family.into(),
                    observable: OBS_NAMES[k].into(),
                    global: cg,
                    family_cmp: cf,
                });
            }
            obs.push(ObsRow {
                mean: s.mean,
                sd: s.sd,
                family: cf,
                global: cg,
            });
        }
        table.push(SettingRow {
            name: m.variant.name.clone(),
            family: m.variant.family.into(),
            label: m.variant.label.clone(),
            wall_s: m.wall.mean,
            steps: m.steps.mean,
            f_evals: m.f_evals.mean,
            obs,
        });
    }
    let default_name = format!(
        "{}{:e}",
        super::settings::DEFAULT_PREFIX,
        capfilm::setup::DEFAULT_RTOL
    );
    let df = 2.0 * (size.seeds as f64 - 1.0);
    let p_chance = capfilm::ensemble::student_t_two_sided_p(Z_RESOLVED, df);
    let flagged = flags
        .iter()
        .map(|f| {
            Ok(crate::template::render("flag.txt.j2", FLAG, f)?
                .trim_end()
                .to_string())
        })
        .collect::<Result<Vec<_>>>()?;
    let mut res = TimestepResult {
        summary: Summary {
            headline: String::new(),
            wall_time_s: counts.wall_s,
            particles: size.particles,
            seeds: size.seeds,
            t_end_s: size.t_end_s,
            flagged,
            comparisons,
            expected_chance_flags: comparisons as f64 * p_chance,
            verlet_half_vs_1: pair(measured, "verlet-dt0.5e-10", "verlet-dt1e-10"),
            rosenbrock_vs_verlet: pair(measured, "rosenbrock-rtol1e-2", "verlet-dt1e-10"),
            overdamped_vs_verlet: pair(
                measured,
                "overdamped-rosenbrock-rtol1e-2",
                "verlet-dt1e-10",
            ),
            default_vs_verlet: pair(measured, &default_name, "verlet-dt1e-10"),
            settings: measured
                .iter()
                .map(|m| SettingSummary {
                    name: m.variant.name.clone(),
                    family: m.variant.family.into(),
                    wall_s: m.wall.mean,
                    iof_end: stat(m, 2),
                    nbl_end: stat(m, 3),
                    iof_start: first_value(&m.runs, "iof"),
                    nbl_start: first_value(&m.runs, "nbl"),
                })
                .collect(),
        },
        quick: opts.quick,
        command: format!(
            "cargo run --release -- study timestep{}",
            if opts.quick { " --quick" } else { "" }
        ),
        limits: Limits::new(),
        threads: rayon::current_num_threads(),
        user_sets: opts.sets.join(" "),
        runs: counts.runs,
        reused: counts.reused,
        wall_runs_sum_s: counts.wall_runs_sum_s,
        df,
        p_chance,
        reference: global.variant.label.clone(),
        observables: OBS_NAMES.iter().map(|s| s.to_string()).collect(),
        table,
        overdamped_flagged: flags.iter().any(|f| f.setting.starts_with("overdamped")),
        flags,
        protocol_overdamped: protocol(measured, "overdamped-rosenbrock-rtol1e-2"),
        protocol_inertial: protocol(measured, "rosenbrock-rtol1e-2"),
        protocol_default: protocol(measured, &default_name),
    };
    res.summary.headline = crate::template::render("headline.txt.j2", HEADLINE, &res)?
        .trim_end()
        .to_string();
    Ok(res)
}

/// Write `timestep.json` and REPORT.md (rendered from [`TEMPLATE`]) into `out`.
pub(super) fn write(out: &Path, res: &TimestepResult) -> Result<()> {
    let json = out.join("timestep.json");
    let text = serde_json::to_string_pretty(res)
        .map_err(|e| Error::Input(format!("timestep result as JSON: {e}")))?;
    write_atomic(&json, format!("{text}\n").as_bytes())?;
    let md = crate::template::render("REPORT.md.j2", TEMPLATE, res)?;
    write_atomic(&out.join("REPORT.md"), md.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both branches of the template render: no flags and no protocol rows,
    /// the user's overrides shown; the numbers as the filters format them.
    #[test]
    fn template_renders_without_flags() {
        let opts = StudyOptions {
            quick: true,
            sets: vec!["seed=1".into()],
            reuse: false,
            variants: Vec::new(),
        };
        let mut res = TimestepResult {
            summary: Summary {
                headline: String::new(),
                wall_time_s: 12.4,
                particles: 150,
                seeds: 6,
                t_end_s: 1e-6,
                flagged: Vec::new(),
                comparisons: 0,
                expected_chance_flags: 0.0,
                verlet_half_vs_1: None,
                rosenbrock_vs_verlet: None,
                overdamped_vs_verlet: None,
                default_vs_verlet: None,
                settings: Vec::new(),
            },
            quick: opts.quick,
            command: "cargo run --release -- study timestep --quick".into(),
            limits: Limits::new(),
            threads: 2,
            user_sets: opts.sets.join(" "),
            runs: 0,
            reused: 0,
            wall_runs_sum_s: 0.0,
            df: 10.0,
            p_chance: 0.0133,
            reference: "verlet Δt = 0.5e-10 s".into(),
            observables: OBS_NAMES.iter().map(|s| s.to_string()).collect(),
            table: Vec::new(),
            flags: Vec::new(),
            overdamped_flagged: false,
            protocol_overdamped: None,
            protocol_inertial: None,
            protocol_default: None,
        };
        res.summary.headline = crate::template::render("headline.txt.j2", HEADLINE, &res)
            .unwrap()
            .trim_end()
            .to_string();
        assert!(res
            .summary
            .headline
            .starts_with("0 settings × 6 seeds in 12 s; 0 observable(s)"));
        let md = crate::template::render("REPORT.md.j2", TEMPLATE, &res).unwrap();
        assert!(md.contains("P(z > 3) = 0.013") && md.contains("`seed=1`"));
        assert!(md.ends_with("```\n\n"));
    }
}
