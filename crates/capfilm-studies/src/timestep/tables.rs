//! The tables of `capfilm study timestep`: `runs.csv` (one row per run)
//! and `summary.csv` (one row per setting: means, s.d., differences and z
//! against the family's finest setting and the global reference, the
//! numbers of the report's table, `TimestepResult::table`).

use crate::reproduce::{write_csv, Field};
use crate::timestep::measure::{Measured, OBS_NAMES};
use crate::timestep::result::TimestepResult;
use capfilm::error::Result;
use std::path::Path;

/// `runs.csv`: one row per run.
pub(super) fn write_runs(out: &Path, measured: &[Measured]) -> Result<()> {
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
    )
}

/// `summary.csv`: one row per setting, from the result's table.
pub(super) fn write_summary(out: &Path, res: &TimestepResult) -> Result<()> {
    let mut srows = Vec::new();
    for s in &res.table {
        let mut row = vec![
            Field::T(s.name.clone()),
            Field::T(s.family.clone()),
            Field::F(s.wall_s),
            Field::F(s.steps),
            Field::F(s.f_evals),
        ];
        for o in &s.obs {
            row.extend([
                Field::F(o.mean),
                Field::F(o.sd),
                Field::F(o.family.diff),
                Field::F(o.family.in_sd),
                Field::F(o.family.z),
                Field::F(o.family.z_paired),
                Field::F(o.global.diff),
                Field::F(o.global.z),
                Field::F(o.global.z_paired),
            ]);
        }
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
    write_csv(&out.join("summary.csv"), &sh, &srows)
}
