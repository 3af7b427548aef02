//! `capfilm analyze`: structure measures of a configuration from a CSV.

use crate::analysis;
use crate::error::{Error, Result};
use crate::neighbors::delaunay;
use crate::output::csv_out::{read_positions, write_table};
use crate::system::{Boundary, SimBox};
use serde_json::{json, Value};
use std::path::Path;

/// Measure the configuration in `positions` (columns x_m, y_m, radius_m) in a
/// square box of side `side`; writes `rdf.csv` (r_over_d, g) into `out`.
pub fn analyze(
    positions: &Path,
    side: f64,
    bond_tolerance: f64,
    periodic: bool,
    out: &Path,
) -> Result<Value> {
    if !(side.is_finite() && side > 0.0 && side <= 1.0) {
        return Err(Error::Input(format!(
            "--box = {side:e} is out of range: the box side must be finite, > 0 and ≤ 1 m"
        )));
    }
    if !(bond_tolerance.is_finite() && (0.0..=1.0).contains(&bond_tolerance)) {
        return Err(Error::Input(format!(
            "--bond-tolerance = {bond_tolerance} is out of range: allowed 0 ≤ ε ≤ 1"
        )));
    }
    let (pts, radii) = read_positions(positions)?;
    if pts.len() < 2 {
        return Err(Error::Input(format!(
            "positions file '{}' has {} particle(s): at least 2 are needed",
            positions.display(),
            pts.len()
        )));
    }
    let bbox = SimBox::new(
        side,
        if periodic {
            Boundary::Periodic
        } else {
            Boundary::Open
        },
    );
    if periodic {
        if let Some(i) = pts.iter().position(|p| {
            !(p[0] >= -side && p[0] <= 2.0 * side && p[1] >= -side && p[1] <= 2.0 * side)
        }) {
            return Err(Error::Input(format!(
                "positions file '{}': particle {i} at ({:e}, {:e}) m lies more than one box side outside the box [0, {side:e}) m",
                positions.display(),
                pts[i][0],
                pts[i][1]
            )));
        }
    }
    let species = vec![0u8; pts.len()];
    let tri = delaunay(&pts, &bbox)?;
    let s = analysis::measure(&pts, &radii, &species, &bbox, &tri, bond_tolerance)?;
    let d_mean = 2.0 * radii.iter().sum::<f64>() / radii.len() as f64;
    let mut r_max = 5.0 * d_mean;
    if periodic {
        r_max = r_max.min(0.5 * side * (1.0 - 1e-12));
    }
    let rdf = analysis::rdf(&pts, &radii, &species, &bbox, r_max, 200)?;
    std::fs::create_dir_all(out).map_err(|e| Error::io("create the output directory", out, e))?;
    let rows: Vec<Vec<f64>> = rdf
        .r_over_d
        .iter()
        .zip(&rdf.g)
        .map(|(r, g)| vec![*r, *g])
        .collect();
    write_table(&out.join("rdf.csv"), &["r_over_d", "g"], &rows)?;
    Ok(json!({
        "n": s.n,
        "iof": s.iof,
        "nbl": s.nbl,
        "mean_coordination": s.mean_coordination,
        "clusters": s.n_clusters,
        "largest_cluster": s.largest_cluster,
        "psi6": s.psi6,
    }))
}
