//! Tables and figures of `capfilm reproduce`: the text-and-number CSV
//! writer, `final_structure.csv` (per seed), `plateau.csv` (per system) and
//! the IOF/NBL time-series figures (Figs. 1 and 2, CSV and SVG) and the
//! g(r) figures (Figs. 3 and 4, CSV and SVG, from the measures of `rdf`).

use crate::reproduce::limits::EPS_SENSITIVITY;
use crate::reproduce::results::SystemResult;
use capfilm::ensemble::{self, SeedRun};
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use capfilm::output::csv_out::write_table;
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
