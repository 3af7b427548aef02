//! Screening of the capillary interaction between Delaunay neighbours
//! (docs/DESIGN.md §3; the rule and its rationale are in the `neighbors` module
//! documentation).

use super::Triangulation;
use crate::system::SimBox;

/// Which Delaunay edges carry the lateral capillary force.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Screening {
    /// Every Delaunay edge interacts (un-screened variant).
    #[default]
    None,
    /// Gabriel screening: edge (i, j) is dropped when a third particle lies
    /// in the closed disk with diameter ij (assumed rule, after Uzi,
    /// Ostrovski & Levy; see the module documentation).
    Gabriel,
    /// Line-of-sight weight: every Delaunay edge is a candidate and carries
    /// w_ij ∈ [0, 1], the unobstructed fraction of the band between the two
    /// contact lines, evaluated from the current positions
    /// (`line_of_sight.rs`).
    LineOfSight,
}

/// The Delaunay edges of `tri` that interact under `screening`, as a sorted
/// subset of `tri.edges` (`[i, j]`, `i < j`).
///
/// ## Gabriel test: only the two apexes need testing
///
/// Edge (i, j) is screened iff some particle k lies in the closed disk D
/// with diameter ij, i.e. sees ij under an angle ≥ 90° (Thales):
/// (p_i − p_k)·(p_j − p_k) ≤ 0. For a Delaunay edge it suffices to test the
/// apexes a, b of its (at most two) adjacent triangles. Proof: let k lie in
/// D on the left of the line ij and let (i, j, a) be the adjacent triangle
/// on that side (one exists: ij is not a hull edge with empty left side,
/// since k is there). The circles through i and j form a pencil; on the
/// left of ij their caps are nested. If a were outside D (angle at a
/// < 90°), the arc of the circumcircle C through a would pass outside D's
/// arc, so C's left cap would contain D's left half-disk and hence k in its
/// interior (or k on the segment ij itself, which a Delaunay edge cannot
/// pass through) — contradicting the empty-circle property of the Delaunay
/// triangle. So a lies in D, and testing the apexes finds every screened
/// edge. Points exactly on a circle count as inside (closed disk); e.g. the
/// diagonals of an exact square lattice are screened.
///
/// Periodic boxes: the apex vectors are minimum images, exact whenever the
/// triangulation is simplicial (`DelaunayInfo::is_simplicial`). Triangles
/// naming an index beyond `points` are ignored (no panic).
pub fn capillary_edges(
    tri: &Triangulation,
    points: &[[f64; 2]],
    bbox: &SimBox,
    screening: Screening,
) -> Vec<[u32; 2]> {
    match screening {
        Screening::None | Screening::LineOfSight => tri.edges.clone(),
        Screening::Gabriel => {
            let mut screened = vec![false; tri.edges.len()];
            for t in &tri.triangles {
                let Some(p) = triangle_points(t, points) else {
                    continue;
                };
                // One consistent image of the triangle: q0 = 0, q1, q2.
                let q = [[0.0, 0.0], bbox.delta(p[0], p[1]), bbox.delta(p[0], p[2])];
                for k in 0..3 {
                    let (u, v) = ((k + 1) % 3, (k + 2) % 3);
                    let du = [q[u][0] - q[k][0], q[u][1] - q[k][1]];
                    let dv = [q[v][0] - q[k][0], q[v][1] - q[k][1]];
                    if du[0] * dv[0] + du[1] * dv[1] <= 0.0 {
                        if let Some(e) = tri.edge_index(t[u], t[v]) {
                            screened[e] = true;
                        }
                    }
                }
            }
            tri.edges
                .iter()
                .zip(&screened)
                .filter(|(_, &s)| !s)
                .map(|(e, _)| *e)
                .collect()
        }
    }
}

fn triangle_points(t: &[u32; 3], points: &[[f64; 2]]) -> Option<[[f64; 2]; 3]> {
    Some([
        *points.get(t[0] as usize)?,
        *points.get(t[1] as usize)?,
        *points.get(t[2] as usize)?,
    ])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbors::delaunay;
    use crate::system::Boundary;

    fn open() -> SimBox {
        SimBox::new(1.0e-5, Boundary::Open)
    }

    #[test]
    fn nearly_collinear_triple_screens_the_long_edge() {
        // k sits 1 nm off the midpoint of a 1 µm segment: angle ≈ 180° > 90°.
        let p = [[0.0, 0.0], [1.0e-6, 0.0], [0.5e-6, 1.0e-9]];
        let tri = delaunay(&p, &open()).unwrap();
        assert_eq!(tri.edges.len(), 3);
        let kept = capillary_edges(&tri, &p, &open(), Screening::Gabriel);
        assert_eq!(kept, vec![[0, 2], [1, 2]]);
        let all = capillary_edges(&tri, &p, &open(), Screening::None);
        assert_eq!(all, tri.edges);
    }

    #[test]
    fn equilateral_triangle_screens_nothing() {
        let a = 2.0e-7;
        let p = [[0.0, 0.0], [a, 0.0], [0.5 * a, 0.5 * 3f64.sqrt() * a]];
        let tri = delaunay(&p, &open()).unwrap();
        let kept = capillary_edges(&tri, &p, &open(), Screening::Gabriel);
        assert_eq!(kept, vec![[0, 1], [0, 2], [1, 2]]);
    }

    #[test]
    fn gabriel_matches_brute_force_on_random_points() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        for boundary in [Boundary::Open, Boundary::Periodic] {
            let bbox = SimBox::new(1.0, boundary);
            let p: Vec<[f64; 2]> = (0..300)
                .map(|_| [rng.random::<f64>(), rng.random::<f64>()])
                .collect();
            let tri = delaunay(&p, &bbox).unwrap();
            let kept = capillary_edges(&tri, &p, &bbox, Screening::Gabriel);
            // Brute force: test every third particle against the diametral disk.
            let expect: Vec<[u32; 2]> = tri
                .edges
                .iter()
                .copied()
                .filter(|&[i, j]| {
                    let (pi, pj) = (p[i as usize], p[j as usize]);
                    !(0..p.len() as u32).any(|k| {
                        if k == i || k == j {
                            return false;
                        }
                        let pk = p[k as usize];
                        // One image of k relative to the segment: k→i, then i→j.
                        let du = bbox.delta(pk, pi);
                        let dij = bbox.delta(pi, pj);
                        let dv = [du[0] + dij[0], du[1] + dij[1]];
                        du[0] * dv[0] + du[1] * dv[1] <= 0.0
                    })
                })
                .collect();
            assert_eq!(kept, expect, "{boundary:?}");
            assert!(kept.len() < tri.edges.len());
        }
    }

    #[test]
    fn square_lattice_diagonals_are_screened() {
        // 2x2 square (cocircular): the diagonal sees both corners at exactly 90°.
        let p = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let bbox = SimBox::new(10.0, Boundary::Open);
        let tri = delaunay(&p, &bbox).unwrap();
        assert_eq!(tri.edges.len(), 5);
        let kept = capillary_edges(&tri, &p, &bbox, Screening::Gabriel);
        assert_eq!(kept, vec![[0, 1], [0, 3], [1, 2], [2, 3]]);
    }
}
