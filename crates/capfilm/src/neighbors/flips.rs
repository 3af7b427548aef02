//! Delaunay repair by edge flips (Lawson 1977) on the periodic tiling: the
//! cheap path of a re-triangulation (~20× fewer instructions than spade's
//! bulk load at N = 2000, see `benches/neighbors.rs`).
//!
//! Between two rebuilds the particles move a little (the rebuild policy
//! bounds it), so the previous triangulation is still a valid triangulation
//! of the torus (every triangle positively oriented) that has lost the
//! Delaunay property on a few edges. Lawson's algorithm restores it: an
//! edge whose quadrilateral is not locally Delaunay (the far apex lies
//! inside the circumcircle) is flipped and its four outer edges re-tested,
//! until every edge is locally Delaunay. A triangulation whose edges are all
//! locally Delaunay is the Delaunay triangulation (Delaunay's lemma), so the
//! result equals a fresh one wherever the configuration is not degenerate:
//! an apex within a relative 1e-10 of the circumcircle is taken as on it,
//! and such near-cocircular quadrilaterals may keep either diagonal. The
//! repaired set is tested against spade's (`tests_delaunay.rs`).
//!
//! The mesh works on the torus directly (no ghosts): each triangle holds
//! three particle ids and its geometry is taken by minimum images: every
//! edge's vector is the minimum image of its two ends (the same vector in
//! both triangles that share it), and a triangle is placed by its edges from
//! its first vertex. [`FlipMesh::new`] accepts only simplicial periodic
//! triangulations ([`super::DelaunayInfo::is_simplicial`]: every edge its
//! minimum image at the build). [`FlipMesh::repair`] first checks that these
//! vectors still make a triangulation of the torus: each triangle closes
//! (its third edge is the minimum image of its ends) and is positively
//! oriented, and the triangles' areas add up to the box's. Edge vectors that
//! close around every triangle differ from the true ones by a closed
//! lattice-valued cochain; with every triangle positive, the area sum is the
//! box area times the covering's degree, and a degree-1 covering of the
//! torus by positive triangles is a triangulation of it, of the same points
//! (each vertex at its position modulo the box): Lawson's flips on it reach
//! the Delaunay triangulation. A flip's new edge must be the minimum image
//! too (the two-edge path from p to q across the flipped edge). The repair
//! gives up — the caller then triangulates afresh — when a check fails (a
//! particle crossed an edge, a sliver, an edge that stopped being its
//! minimum image) or when the flips do not converge.
//!
//! Until 2026-12-24 it also gave up on any triangle with an edge longer
//! than a quarter of the box side (a margin that kept every minimum image
//! exact without the checks above). In the aggregated film the
//! triangles across the voids between clusters are that long: on
//! mono-100nm (seed 1, default run to 300 µs) 1742 of 1771 repairs failed
//! for it, and each fell back to spade.

use super::Triangulation;
use crate::system::SimBox;

/// Intermediate configurations of [`FlipMesh::repair_along`] (its last is
/// the target).
pub const REPAIR_STAGES: usize = 4;

/// A periodic triangulation with triangle adjacency, kept between rebuilds.
#[derive(Clone, Debug, Default)]
pub struct FlipMesh {
    /// Vertex ids of each triangle, counter-clockwise.
    tri: Vec<[u32; 3]>,
    /// `adj[t][k]` = (neighbour << 2) | slot: the triangle across the edge
    /// opposite vertex k, and the slot of its vertex opposite that edge.
    adj: Vec<[u32; 3]>,
    stack: Vec<(u32, u8)>,
}

#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

#[inline]
fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

impl FlipMesh {
    /// The mesh of a simplicial periodic triangulation (each undirected edge
    /// shared by exactly two triangles, in opposite directions); `None`
    /// otherwise.
    pub fn new(t: &Triangulation) -> Option<FlipMesh> {
        let nt = t.triangles.len();
        if nt == 0 || nt >= (1 << 30) {
            return None;
        }
        // directed edge key (a << 32 | b) → (t << 2 | slot)
        let mut keys: Vec<(u64, u32)> = Vec::with_capacity(3 * nt);
        for (ti, v) in t.triangles.iter().enumerate() {
            for k in 0..3 {
                let (a, b) = (v[(k + 1) % 3], v[(k + 2) % 3]);
                if a == b {
                    return None;
                }
                keys.push((
                    (u64::from(a) << 32) | u64::from(b),
                    ((ti as u32) << 2) | k as u32,
                ));
            }
        }
        keys.sort_unstable();
        if keys.windows(2).any(|w| w[0].0 == w[1].0) {
            return None;
        }
        let mut adj = vec![[u32::MAX; 3]; nt];
        for &(key, tk) in &keys {
            let twin = key.rotate_right(32);
            let pos = keys.binary_search_by_key(&twin, |e| e.0).ok()?;
            adj[(tk >> 2) as usize][(tk & 3) as usize] = keys[pos].1;
        }
        Some(FlipMesh {
            tri: t.triangles.clone(),
            adj,
            stack: Vec::new(),
        })
    }

    /// [`FlipMesh::repair`] at `to` for a mesh of the positions `from`
    /// (both unwrapped, one entry per particle), and where that gives up
    /// (a particle crossed an edge: a macro step of the multirate method
    /// moves particles up to a skin, 1.6 R), the same repair through
    /// [`REPAIR_STAGES`] intermediate configurations on the straight paths
    /// from `from` to `to`: Lawson's flips keep each stage Delaunay, so that
    /// a particle that would cross an edge first enters the circumcircle
    /// and the edge flips away (the kinetic view). The flips of all stages;
    /// `None` when the staged repair gives up too (the mesh is then
    /// unusable; the caller triangulates afresh).
    pub fn repair_along(
        &mut self,
        from: &[[f64; 2]],
        to: &[[f64; 2]],
        bbox: &SimBox,
    ) -> Option<usize> {
        if from.len() != to.len() {
            return self.repair(to, bbox);
        }
        let start = self.clone();
        if let Some(f) = self.repair(to, bbox) {
            return Some(f);
        }
        *self = start;
        let mut stage = vec![[0.0; 2]; to.len()];
        let mut flips = 0;
        for s in 1..=REPAIR_STAGES {
            let w = s as f64 / REPAIR_STAGES as f64;
            for ((p, a), b) in stage.iter_mut().zip(from).zip(to) {
                *p = if s == REPAIR_STAGES {
                    *b
                } else {
                    [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1])]
                };
            }
            flips += self.repair(&stage, bbox)?;
        }
        Some(flips)
    }

    /// Restore the Delaunay property at positions `x` (periodic `bbox`) by
    /// flips. Returns the number of flips, or `None` when the mesh cannot be
    /// repaired (see the module doc); the mesh is then unusable.
    pub fn repair(&mut self, x: &[[f64; 2]], bbox: &SimBox) -> Option<usize> {
        if !bbox.is_periodic() {
            return None;
        }
        let n = x.len();
        let side = bbox.side;
        let d = |a: u32, b: u32| bbox.delta(x[a as usize], x[b as usize]);
        // two vectors between the same ends: equal up to rounding, or apart
        // by a lattice vector (at least a box side in one component)
        let same = |u: [f64; 2], w: [f64; 2]| {
            (u[0] - w[0]).abs() < 0.5 * side && (u[1] - w[1]).abs() < 0.5 * side
        };
        // every triangle closed by minimum images and positively oriented,
        // and their areas (twice, `twice_area`) adding up to the box's. A
        // triangle with every edge within a quarter box closes by itself,
        // and a flip across its edges has its diagonal within half a box:
        // while every edge of the mesh is that short (`small`, updated as
        // flips add edges), the two checks are skipped.
        let lim2 = (0.25 * side) * (0.25 * side);
        let mut small = true;
        let mut twice_area = 0.0;
        for v in &self.tri {
            if v.iter().any(|&i| i as usize >= n) {
                return None;
            }
            let (ab, ac) = (d(v[0], v[1]), d(v[0], v[2]));
            let bc = [ac[0] - ab[0], ac[1] - ab[1]];
            if dot(ab, ab) > lim2 || dot(ac, ac) > lim2 || dot(bc, bc) > lim2 {
                small = false;
                if !same(bc, d(v[1], v[2])) {
                    return None;
                }
            }
            // relative to the edge lengths, so that slivers count as degenerate
            let c = cross(ab, ac);
            if c <= 1e-12 * (dot(ab, ab) + dot(ac, ac)) {
                return None;
            }
            twice_area += c;
        }
        // a covering of degree k has k times the box's area
        if (twice_area - 2.0 * side * side).abs() > 1e-6 * side * side {
            return None;
        }
        self.stack.clear();
        for (t, a) in self.adj.iter().enumerate() {
            for (k, &nb) in a.iter().enumerate() {
                // each edge once: from the triangle with the smaller index
                if ((nb >> 2) as usize) > t || ((nb >> 2) as usize == t && (nb & 3) as usize > k) {
                    self.stack.push((t as u32, k as u8));
                }
            }
        }
        let mut flips = 0usize;
        let max_flips = 20 * self.tri.len() + 100;
        while let Some((t, k)) = self.stack.pop() {
            let (t, k) = (t as usize, k as usize);
            let nb = self.adj[t][k];
            let (t2, k2) = ((nb >> 2) as usize, (nb & 3) as usize);
            let vt = self.tri[t];
            let (p, u, w) = (vt[k], vt[(k + 1) % 3], vt[(k + 2) % 3]);
            let q = self.tri[t2][k2];
            let (a, b, c) = (d(p, u), d(p, w), d(p, q));
            // q seen from p along the mesh: the path p → u → q (two edges
            // of the mesh). The minimum image p–q is that vector unless p
            // and q lie more than half a box apart across a long edge; the
            // test then takes the path, and a flip there is refused (its
            // new edge would not be its minimum image).
            let (c, direct) = if small {
                (c, true)
            } else {
                let uq = d(u, q);
                let path = [a[0] + uq[0], a[1] + uq[1]];
                if same(c, path) {
                    (c, true)
                } else {
                    (path, false)
                }
            };
            let (aa, bb, cc) = (dot(a, a), dot(b, b), dot(c, c));
            // incircle determinant: < 0 when q lies inside the circumcircle
            // of the counter-clockwise (p, u, w)
            let det = aa * cross(b, c) - bb * cross(a, c) + cc * cross(a, b);
            let scale = (aa + bb + cc) * (aa + bb + cc);
            if det >= -1e-10 * scale {
                continue;
            }
            // flip (u, w) → (p, q): t = (p, u, q), t2 = (q, w, p)
            if !direct || cross(a, c) <= 0.0 || cross(c, b) <= 0.0 {
                return None;
            }
            flips += 1;
            if flips > max_flips {
                return None;
            }
            // a new diagonal beyond a quarter box ends the short cut: the
            // diagonals of later tests across it need the path check
            if cc > lim2 {
                small = false;
            }
            let outer_a = self.adj[t][(k + 1) % 3]; // edge (w, p)
            let outer_b = self.adj[t][(k + 2) % 3]; // edge (p, u)
            let outer_c = self.adj[t2][(k2 + 1) % 3]; // edge (u, q)
            let outer_d = self.adj[t2][(k2 + 2) % 3]; // edge (q, w)
            if [outer_a, outer_b, outer_c, outer_d]
                .iter()
                .any(|&o| (o >> 2) as usize == t || (o >> 2) as usize == t2)
            {
                return None;
            }
            let (t32, t232) = (t as u32, t2 as u32);
            self.tri[t] = [p, u, q];
            self.adj[t] = [outer_c, (t232 << 2) | 1, outer_b];
            self.tri[t2] = [q, w, p];
            self.adj[t2] = [outer_a, (t32 << 2) | 1, outer_d];
            for (outer, me) in [
                (outer_c, (t32 << 2)),
                (outer_b, (t32 << 2) | 2),
                (outer_a, (t232 << 2)),
                (outer_d, (t232 << 2) | 2),
            ] {
                let (ot, ok) = ((outer >> 2) as usize, (outer & 3) as usize);
                self.adj[ot][ok] = me;
                self.stack.push(((me >> 2), (me & 3) as u8));
            }
        }
        Some(flips)
    }

    /// The triangulation in the canonical form of [`Triangulation`]: edges
    /// `[i, j]`, i < j, sorted; triangles rotated to the smallest id first,
    /// sorted.
    pub fn triangulation(&self) -> Triangulation {
        let mut triangles: Vec<[u32; 3]> = self
            .tri
            .iter()
            .map(|v| {
                let k = (0..3).min_by_key(|&k| v[k]).unwrap_or(0);
                [v[k], v[(k + 1) % 3], v[(k + 2) % 3]]
            })
            .collect();
        sort_triples(&mut triangles);
        Triangulation {
            edges: self.edges(),
            triangles,
        }
    }

    /// The edges of [`Self::triangulation`] alone (sorted, each once).
    pub fn edges(&self) -> Vec<[u32; 2]> {
        let mut e: Vec<[u32; 2]> = Vec::with_capacity(3 * self.tri.len() / 2);
        for v in &self.tri {
            for k in 0..3 {
                let (a, b) = (v[(k + 1) % 3], v[(k + 2) % 3]);
                if a < b {
                    e.push([a, b]);
                }
            }
        }
        super::pairlist::sort_pairs(&e)
    }
}

/// Sort index triples lexicographically (by one packed integer key when the
/// indices fit in 21 bits, which sorts several times faster than arrays).
fn sort_triples(t: &mut [[u32; 3]]) {
    if t.iter().flatten().all(|&i| i < (1 << 21)) {
        let key =
            |v: &[u32; 3]| (u64::from(v[0]) << 42) | (u64::from(v[1]) << 21) | u64::from(v[2]);
        let mut k: Vec<u64> = t.iter().map(key).collect();
        k.sort_unstable();
        let m = (1u64 << 21) - 1;
        for (v, k) in t.iter_mut().zip(k) {
            *v = [(k >> 42) as u32, ((k >> 21) & m) as u32, (k & m) as u32];
        }
    } else {
        t.sort_unstable();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::neighbors::{delaunay, delaunay_with_info};
    use crate::system::Boundary;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn repaired_mesh_equals_a_fresh_triangulation() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let side = 1.0;
        let bbox = SimBox::new(side, Boundary::Periodic);
        let n = 1500;
        // hard discs (as particles are): centres at least 0.6 spacings apart
        let spacing = side / (n as f64).sqrt();
        let mut x = crate::init::random_placement(&vec![0.3 * spacing; n], &bbox, 3).unwrap();
        let (t0, info) = delaunay_with_info(&x, &bbox).unwrap();
        assert!(info.is_simplicial());
        let mut mesh = FlipMesh::new(&t0).unwrap();
        assert_eq!(mesh.triangulation(), t0);
        let mut total = 0;
        for round in 0..20 {
            // move every particle by up to 0.025 spacings (positions unwrapped)
            for p in x.iter_mut() {
                p[0] += 0.05 * spacing * (rng.random::<f64>() - 0.5);
                p[1] += 0.05 * spacing * (rng.random::<f64>() - 0.5);
            }
            let flips = mesh.repair(&x, &bbox).expect("repairable");
            total += flips;
            assert_eq!(
                mesh.triangulation(),
                delaunay(&x, &bbox).unwrap(),
                "round {round}"
            );
        }
        assert!(
            total > 100,
            "{total} flips: the motion should change the triangulation"
        );
    }

    /// Motions that invert triangles (a particle crosses an edge: what a
    /// multirate macro step of a skin does) defeat the direct repair; the
    /// staged repair along the straight paths gets through most of them,
    /// to spade's triangulation, and the others are reported.
    #[test]
    fn the_staged_repair_gets_through_motions_that_cross_edges() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let side = 1.0;
        let bbox = SimBox::new(side, Boundary::Periodic);
        let n = 1500;
        let spacing = side / (n as f64).sqrt();
        let mut x = crate::init::random_placement(&vec![0.3 * spacing; n], &bbox, 3).unwrap();
        let (t0, _) = delaunay_with_info(&x, &bbox).unwrap();
        let mut mesh = FlipMesh::new(&t0).unwrap();
        let (mut direct_failed, mut rescued) = (0, 0);
        for round in 0..20 {
            // 5 % of the particles move by up to 0.375 spacings per axis
            let from = x.clone();
            for p in x.iter_mut() {
                if rng.random::<f64>() < 0.05 {
                    p[0] += 0.75 * spacing * (rng.random::<f64>() - 0.5);
                    p[1] += 0.75 * spacing * (rng.random::<f64>() - 0.5);
                }
            }
            let direct = mesh.clone().repair(&x, &bbox).is_some();
            direct_failed += usize::from(!direct);
            match mesh.repair_along(&from, &x, &bbox) {
                Some(_) => {
                    rescued += usize::from(!direct);
                    assert_eq!(
                        mesh.triangulation(),
                        delaunay(&x, &bbox).unwrap(),
                        "round {round}"
                    );
                }
                None => mesh = FlipMesh::new(&delaunay(&x, &bbox).unwrap()).unwrap(),
            }
        }
        // (14 and 11 at this seed)
        assert!(
            direct_failed >= 10,
            "{direct_failed} of 20 direct repairs failed"
        );
        assert!(
            2 * rescued >= direct_failed,
            "the stages rescued {rescued} of {direct_failed} failed direct repairs"
        );
    }

    #[test]
    fn a_mesh_with_long_triangles_is_repaired() {
        // an aggregated film: four round clusters in the unit torus, so
        // the triangles across the voids are longer than a quarter box
        let mut rng = rand_pcg::Pcg64::seed_from_u64(7);
        let bbox = SimBox::new(1.0, Boundary::Periodic);
        let centres = [[0.25, 0.25], [0.75, 0.3], [0.3, 0.75], [0.7, 0.8]];
        let mut x: Vec<[f64; 2]> = (0..600)
            .map(|k| {
                let c = centres[k % 4];
                let (r, a) = (
                    0.15 * rng.random::<f64>().sqrt(),
                    std::f64::consts::TAU * rng.random::<f64>(),
                );
                [c[0] + r * a.cos(), c[1] + r * a.sin()]
            })
            .collect();
        let (t0, info) = delaunay_with_info(&x, &bbox).unwrap();
        assert!(info.is_simplicial());
        let longest = t0
            .edges
            .iter()
            .map(|&[i, j]| {
                let d = bbox.delta(x[i as usize], x[j as usize]);
                dot(d, d).sqrt()
            })
            .fold(0.0, f64::max);
        assert!(longest > 0.3, "longest edge {longest}: no long triangles");
        let mut mesh = FlipMesh::new(&t0).unwrap();
        let mut total = 0;
        for round in 0..10 {
            for p in x.iter_mut() {
                p[0] += 5e-4 * (rng.random::<f64>() - 0.5);
                p[1] += 5e-4 * (rng.random::<f64>() - 0.5);
            }
            total += mesh.repair(&x, &bbox).expect("repairable");
            assert_eq!(
                mesh.triangulation(),
                delaunay(&x, &bbox).unwrap(),
                "round {round}"
            );
        }
        assert!(total > 10, "{total} flips: the motion should flip edges");
    }

    #[test]
    fn an_inverted_triangle_is_refused() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let bbox = SimBox::new(1.0, Boundary::Periodic);
        let mut x: Vec<[f64; 2]> = (0..200)
            .map(|_| [rng.random::<f64>(), rng.random::<f64>()])
            .collect();
        let t0 = delaunay(&x, &bbox).unwrap();
        let mut mesh = FlipMesh::new(&t0).unwrap();
        // push a vertex of the first triangle across its opposite edge
        let [a, b, c] = t0.triangles[0];
        let (pb, pc) = (x[b as usize], x[c as usize]);
        let d = |p: [f64; 2], q: [f64; 2]| bbox.delta(p, q);
        let ab = d(x[a as usize], pb);
        let ac = d(x[a as usize], pc);
        let mid = [0.5 * (ab[0] + ac[0]), 0.5 * (ab[1] + ac[1])];
        let pa = x[a as usize];
        x[a as usize] = [pa[0] + 1.5 * mid[0], pa[1] + 1.5 * mid[1]];
        assert!(mesh.repair(&x, &bbox).is_none());
        assert!(FlipMesh::new(&Triangulation::default()).is_none());
    }
}
