//! Island order fraction (docs/DESIGN.md §5).

use super::bonds::is_bond;
use crate::neighbors::Triangulation;
use crate::system::SimBox;

/// Number of triangles of `tri` whose three edges are all bonds
/// ([`is_bond`], minimum-image lengths). A triangle naming an index beyond
/// `points` or `radii` does not count.
pub fn bonded_triangles(
    tri: &Triangulation,
    points: &[[f64; 2]],
    radii: &[f64],
    bbox: &SimBox,
    tolerance: f64,
) -> usize {
    let bonded = |a: u32, b: u32| -> bool {
        let (a, b) = (a as usize, b as usize);
        match (points.get(a), points.get(b), radii.get(a), radii.get(b)) {
            (Some(&pa), Some(&pb), Some(&ra), Some(&rb)) => {
                let d = bbox.delta(pa, pb);
                is_bond(d[0] * d[0] + d[1] * d[1], ra, rb, tolerance)
            }
            _ => false,
        }
    };
    tri.triangles
        .iter()
        .filter(|t| bonded(t[0], t[1]) && bonded(t[1], t[2]) && bonded(t[2], t[0]))
        .count()
}

/// IOF (docs/DESIGN.md §5): the fraction of Delaunay triangles (periodic, each
/// once) whose three edges are all bonds; 0 for a dispersed system, 1 for
/// perfect hexagonal packing. Defined as 0 when there are no triangles
/// (N < 3 or collinear centres).
pub fn iof(
    tri: &Triangulation,
    points: &[[f64; 2]],
    radii: &[f64],
    bbox: &SimBox,
    tolerance: f64,
) -> f64 {
    if tri.triangles.is_empty() {
        return 0.0;
    }
    bonded_triangles(tri, points, radii, bbox, tolerance) as f64 / tri.triangles.len() as f64
}
