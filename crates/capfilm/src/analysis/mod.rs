//! Structure measures (docs/DESIGN.md §5): bonds and coordination, IOF, NBL
//! (paper Eq. 10), g(r) and partials (paper Eq. 11), clusters, hexatic ψ6.
//!
//! A bond is a pair whose centre distance is ≤ (1 + ε)(R_i + R_j)
//! (ε = `bond_tolerance`, default 0.05), found with the cell list; IOF and
//! ψ6 use the Delaunay triangulation of `neighbors`.

pub mod analyze;
mod bonds;
mod clusters;
mod hexatic;
mod iof;
mod nbl;
mod rdf;

#[cfg(test)]
mod tests;

pub use bonds::{bonds, coordination, is_bond, largest_overlap};
pub use clusters::{clusters, Clusters};
pub use hexatic::{psi6, Psi6};
pub use iof::{bonded_triangles, iof};
pub use nbl::{coordination_histogram, nbl};
pub use rdf::{default_r_max, rdf, Rdf};

use serde::Serialize;

use crate::error::{Error, Result};
use crate::neighbors::Triangulation;
use crate::system::SimBox;

/// The scalar structure measures of one configuration (docs/DESIGN.md §5, §6
/// `timeseries.csv`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Structure {
    /// Number of particles n.
    pub n: usize,
    /// Number of bonds.
    pub n_bonds: usize,
    /// Number of Delaunay triangles (periodic: each once).
    pub n_triangles: usize,
    /// Triangles whose three edges are bonds.
    pub bonded_triangles: usize,
    /// IOF = bonded_triangles / n_triangles (0 without triangles).
    pub iof: f64,
    /// NBL, paper Eq. 10.
    pub nbl: f64,
    /// Mean coordination ⟨k⟩ = 2 n_bonds / n.
    pub mean_coordination: f64,
    /// Mean coordination of each species present, `(species, ⟨k⟩)`.
    pub mean_coordination_by_species: Vec<(u8, f64)>,
    /// N(k): particles with k bonds, k = 0..=max k.
    pub coordination_counts: Vec<usize>,
    /// Connected components of the bond graph (isolated particles count).
    pub n_clusters: usize,
    /// Size of the largest cluster.
    pub largest_cluster: usize,
    /// Global hexatic order |⟨ψ6⟩| over Delaunay neighbours ([`Psi6::global`]).
    pub psi6: f64,
    /// Local hexatic order ⟨|ψ6_i|⟩ ([`Psi6::local`]).
    pub psi6_local: f64,
}

/// All scalar measures of [`Structure`] for one configuration; `tri` is
/// the Delaunay triangulation of the same `points` (from
/// `neighbors::delaunay`).
///
/// Errors (`Error::Geometry`): no particles, slices of different lengths,
/// a radius that is not finite and positive, a tolerance that is not
/// finite and > −1, or a triangulation naming a particle beyond `points`.
pub fn measure(
    points: &[[f64; 2]],
    radii: &[f64],
    species: &[u8],
    bbox: &SimBox,
    tri: &Triangulation,
    bond_tolerance: f64,
) -> Result<Structure> {
    let n = points.len();
    if n == 0 {
        return Err(Error::Geometry(
            "structure measures need at least one particle".into(),
        ));
    }
    if radii.len() != n || species.len() != n {
        return Err(Error::Geometry(format!(
            "structure measures need one radius and one species per particle: {n} positions, \
             {} radii, {} species",
            radii.len(),
            species.len()
        )));
    }
    if let Some((i, r)) = radii
        .iter()
        .enumerate()
        .find(|(_, r)| !(r.is_finite() && **r > 0.0))
    {
        return Err(Error::Geometry(format!(
            "radius of particle {i} is {r:e} m; radii must be finite and positive"
        )));
    }
    if !(bond_tolerance.is_finite() && bond_tolerance > -1.0) {
        return Err(Error::Geometry(format!(
            "bond tolerance {bond_tolerance} must be finite and greater than -1"
        )));
    }
    let max_index = tri
        .edges
        .iter()
        .flatten()
        .chain(tri.triangles.iter().flatten())
        .copied()
        .max();
    if let Some(m) = max_index.filter(|&m| m as usize >= n) {
        return Err(Error::Geometry(format!(
            "the triangulation refers to particle {m} but only {n} particles were given"
        )));
    }
    let b = bonds(points, radii, bbox, bond_tolerance);
    let k = coordination(n, &b);
    let bonded = bonded_triangles(tri, points, radii, bbox, bond_tolerance);
    let cl = clusters(n, &b);
    let order = psi6(points, bbox, &tri.edges);
    let n_species = species.iter().map(|&s| s as usize + 1).max().unwrap_or(0);
    let mut sum_k = vec![(0usize, 0u64); n_species];
    for (&s, &ki) in species.iter().zip(&k) {
        sum_k[s as usize].0 += 1;
        sum_k[s as usize].1 += u64::from(ki);
    }
    Ok(Structure {
        n,
        n_bonds: b.len(),
        n_triangles: tri.triangles.len(),
        bonded_triangles: bonded,
        iof: if tri.triangles.is_empty() {
            0.0
        } else {
            bonded as f64 / tri.triangles.len() as f64
        },
        nbl: nbl(&k),
        mean_coordination: 2.0 * b.len() as f64 / n as f64,
        mean_coordination_by_species: sum_k
            .iter()
            .enumerate()
            .filter(|(_, (c, _))| *c > 0)
            .map(|(s, &(c, t))| (s as u8, t as f64 / c as f64))
            .collect(),
        coordination_counts: coordination_histogram(&k),
        n_clusters: cl.count,
        largest_cluster: cl.largest,
        psi6: order.global,
        psi6_local: order.local,
    })
}
