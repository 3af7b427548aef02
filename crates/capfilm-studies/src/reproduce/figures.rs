//! Tables and figures of `capfilm reproduce`: the text-and-number CSV
//! writer, `final_structure.csv` (per seed), `plateau.csv` (per system) and
//! the IOF/NBL time-series figures (Figs. 1 and 2, CSV and SVG). The g(r)
//! figures are in `rdf`.

use crate::reproduce::results::SystemResult;
use crate::reproduce::EPS_SENSITIVITY;
use capfilm::ensemble::{self, SeedRun};
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use capfilm::output::format::{csv_header_line, push_csv_field, push_f64};
use capfilm::output::plots::{panels, Axis, Panel, Series};
use std::path::Path;

/// A CSV row of text and numbers.
pub enum Field {
    T(String),
    F(f64),
}

/// Write a CSV with text and float fields, atomically.
pub fn write_csv(path: &Path, header: &[&str], rows: &[Vec<Field>]) -> Result<()> {
    let mut out = csv_header_line(header);
    for row in rows {
        for (k, f) in row.iter().enumerate() {
            if k > 0 {
                out.push(',');
            }
            match f {
                Field::T(s) => push_csv_field(&mut out, s),
                Field::F(v) => push_f64(&mut out, *v),
            }
        }
        out.push('\n');
    }
    write_atomic(path, out.as_bytes())
}

pub(super) fn write_final_table(
    path: &Path,
    systems: &[SystemResult],
    runs: &[SeedRun],
) -> Result<()> {
    let mut header: Vec<String> = [
        "system",
        "seed",
        "t_end_s",
        "iof",
        "nbl",
        "psi6",
        "psi6_local",
        "mean_coordination",
        "clusters",
        "largest_cluster",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for e in EPS_SENSITIVITY {
        header.push(format!("iof_eps{e:.2}"));
        header.push(format!("nbl_eps{e:.2}"));
    }
    header.push("wall_s".into());
    let mut rows = Vec::new();
    for s in systems {
        let Some(r) = &s.resolved else { continue };
        for run in runs.iter().filter(|x| x.group == s.name) {
            let st = ensemble::structure_of(r, &run.positions, r.scene.analysis.bond_tolerance)?;
            let mut row = vec![
                Field::T(s.name.clone()),
                Field::F(run.seed as f64),
                Field::F(s.plateau.t_end_s),
                Field::F(st.iof),
                Field::F(st.nbl),
                Field::F(st.psi6),
                Field::F(st.psi6_local),
                Field::F(st.mean_coordination),
                Field::F(st.n_clusters as f64),
                Field::F(st.largest_cluster as f64),
            ];
            for e in EPS_SENSITIVITY {
                let se = ensemble::structure_of(r, &run.positions, e)?;
                row.push(Field::F(se.iof));
                row.push(Field::F(se.nbl));
            }
            row.push(Field::F(run.wall_s()));
            rows.push(row);
        }
    }
    let h: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    write_csv(path, &h, &rows)
}

pub(super) fn write_plateau_table(path: &Path, systems: &[SystemResult]) -> Result<()> {
    let header = [
        "system",
        "t_end_s",
        "iof_final_mean",
        "iof_final_sd",
        "nbl_final_mean",
        "nbl_final_sd",
        "iof_rel_change_last_decade",
        "nbl_rel_change_last_decade",
        "plateau_met",
        "t50_iof_mean_s",
        "t50_iof_sd_s",
        "t90_iof_mean_s",
        "t90_iof_sd_s",
        "t50_nbl_mean_s",
        "t50_nbl_sd_s",
        "t90_nbl_mean_s",
        "t90_nbl_sd_s",
    ];
    let rows: Vec<Vec<Field>> = systems
        .iter()
        .map(|s| {
            let p = &s.plateau;
            vec![
                Field::T(s.name.clone()),
                Field::F(p.t_end_s),
                Field::F(s.fin.iof.mean),
                Field::F(s.fin.iof.sd),
                Field::F(s.fin.nbl.mean),
                Field::F(s.fin.nbl.sd),
                Field::F(p.iof_rel_change_last_decade),
                Field::F(p.nbl_rel_change_last_decade),
                Field::F(if p.met { 1.0 } else { 0.0 }),
                Field::F(p.t50_iof_s.mean),
                Field::F(p.t50_iof_s.sd),
                Field::F(p.t90_iof_s.mean),
                Field::F(p.t90_iof_s.sd),
                Field::F(p.t50_nbl_s.mean),
                Field::F(p.t50_nbl_s.sd),
                Field::F(p.t90_nbl_s.mean),
                Field::F(p.t90_nbl_s.sd),
            ]
        })
        .collect();
    write_csv(path, &header, &rows)
}

/// Columns of the time-series figure CSVs, per system.
pub const CURVE_COLUMNS: [&str; 8] = [
    "iof_mean",
    "iof_sd",
    "nbl_mean",
    "nbl_sd",
    "psi6_mean",
    "psi6_sd",
    "clusters_mean",
    "clusters_sd",
];

fn mean_series(name: &str, t: &[f64], scale: f64, y: &[(f64, f64)], with_band: bool) -> Series {
    let pts: Vec<(f64, f64)> = t.iter().zip(y).map(|(t, p)| (t * scale, p.0)).collect();
    let s = Series::new(name, pts);
    if with_band {
        s.with_band(
            t.iter()
                .zip(y)
                .map(|(t, p)| (t * scale, p.0 - p.1, p.0 + p.1))
                .collect(),
        )
    } else {
        s
    }
}

/// IOF and NBL against time of several systems: `stem.csv` (t_s, then
/// `<system>_<CURVE_COLUMNS>`) and `stem.svg` (four panels).
pub(super) fn timeseries_figure(
    out: &Path,
    stem: &str,
    title: &str,
    systems: &[&SystemResult],
) -> Result<Vec<String>> {
    let t = &systems[0].curves.t_s;
    if let Some(s) = systems.iter().find(|s| s.curves.t_s != *t) {
        return Err(Error::Input(format!(
            "{} has different output times from {}; run the systems with the same output settings",
            s.name, systems[0].name
        )));
    }
    let mut header = vec!["t_s".to_string()];
    for s in systems {
        for c in CURVE_COLUMNS {
            header.push(format!("{}_{c}", s.name));
        }
    }
    let rows: Vec<Vec<f64>> = (0..t.len())
        .map(|k| {
            let mut row = vec![t[k]];
            for s in systems {
                let c = &s.curves;
                for (m, sd) in [c.iof[k], c.nbl[k], c.psi6[k], c.clusters[k]] {
                    row.push(m);
                    row.push(sd);
                }
            }
            row
        })
        .collect();
    let h: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    capfilm::output::csv_out::write_table(&out.join(format!("{stem}.csv")), &h, &rows)?;
    let us = 1e6;
    let iof: Vec<Series> = systems
        .iter()
        .map(|s| mean_series(&s.name, t, us, &s.curves.iof, true))
        .collect();
    let nbl: Vec<Series> = systems
        .iter()
        .map(|s| mean_series(&s.name, t, us, &s.curves.nbl, true))
        .collect();
    let early: Vec<Series> = systems
        .iter()
        .flat_map(|s| {
            let k = t.partition_point(|&x| x <= 1e-5 * (1.0 + 1e-9));
            [
                mean_series(
                    &format!("{} IOF", s.name),
                    &t[..k],
                    us,
                    &s.curves.iof[..k],
                    false,
                ),
                mean_series(
                    &format!("{} NBL", s.name),
                    &t[..k],
                    us,
                    &s.curves.nbl[..k],
                    false,
                )
                .dashed(),
            ]
        })
        .collect();
    let scaled: Vec<Series> = systems
        .iter()
        .map(|s| {
            let f = 2e-7 / s.mean_diameter_m;
            mean_series(&s.name, t, us * f, &s.curves.iof, true)
        })
        .collect();
    let t_end_us = us * t.last().copied().unwrap_or(0.0);
    let p: Vec<Panel> = vec![
        (
            "(a) IOF, mean ± 1 s.d. over seeds".into(),
            Axis::log("t (µs)"),
            Axis::linear("IOF").with_range(0.0, 1.0),
            iof,
        ),
        (
            "(b) NBL, mean ± 1 s.d. over seeds".into(),
            Axis::log("t (µs)"),
            Axis::linear("NBL").with_range(0.0, 1.0),
            nbl,
        ),
        (
            format!(
                "(c) the paper's time axis: first {} µs (IOF solid, NBL dashed)",
                t_end_us.min(10.0)
            ),
            Axis::linear("t (µs)").with_range(0.0, t_end_us.min(10.0)),
            Axis::linear("IOF, NBL").with_range(0.0, 1.0),
            early,
        ),
        (
            "(d) IOF against t scaled by 200 nm / mean diameter".into(),
            Axis::log("t × (200 nm / d̄) (µs)"),
            Axis::linear("IOF").with_range(0.0, 1.0),
            scaled,
        ),
    ];
    panels(&out.join(format!("{stem}.svg")), title, &p, 2)?;
    Ok(vec![format!("{stem}.csv"), format!("{stem}.svg")])
}
