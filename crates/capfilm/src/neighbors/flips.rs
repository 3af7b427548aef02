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
//! three particle ids and, for each, the lattice shift (in box sides) of the
//! image it uses, relative to the unwrapped positions the mesh is repaired
//! at, so that an edge's vector is explicit and the same in both triangles
//! that share it. [`FlipMesh::new`] takes the shifts from the ghost copies
//! spade triangulated (`delaunay_with_shifts`), so the mesh also holds a
//! film whose voids span half a box, where some edges are not the minimum
//! image of their pair (until stop 29 the shifts were taken from minimum
//! images, no mesh was kept there, and every re-triangulation of the
//! aggregated film was a bulk load; docs/DESIGN.md §17, "Stop 29").
//! [`FlipMesh::repair`] first checks that these vectors still make a
//! triangulation of the torus: each triangle positively oriented, and the
//! triangles' areas adding up to the box's. With every edge's vector the
//! same in its two triangles and every triangle positive, the area sum is
//! the box area times the covering's degree, and a degree-1 covering of the
//! torus by positive triangles is a triangulation of it, of the same points
//! (each vertex at its position modulo the box): Lawson's flips on it reach
//! the Delaunay triangulation. The repair gives up — the caller then
//! triangulates afresh — when a check fails (a particle crossed an edge, a
//! sliver) or when the flips do not converge.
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

/// How a repair gave up: before any flip (the mesh is unchanged) or during
/// the flips (the mesh is a valid triangulation of no configuration we know).
enum Failure {
    Untouched,
    Spoiled,
}

/// A periodic triangulation with triangle adjacency, kept between rebuilds.
#[derive(Clone, Debug, Default)]
pub struct FlipMesh {
    /// Vertex ids of each triangle, counter-clockwise.
    tri: Vec<[u32; 3]>,
    /// The lattice shift (in box sides) of each vertex of each triangle:
    /// vertex k of triangle t lies at x[tri[t][k]] + L · sh[t][k], for the
    /// unwrapped positions x the mesh was built at and is repaired at (each
    /// triangle in its own frame; an edge has the same vector in both its
    /// triangles).
    sh: Vec<[[i32; 2]; 3]>,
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
    /// The mesh of a periodic triangulation whose vertices carry the image
    /// shifts of the ghost copies they were triangulated as
    /// (`delaunay_with_shifts`: relative to the wrapped positions), for the
    /// unwrapped positions `x`: any periodic Delaunay triangulation, also
    /// one with edges that are not their minimum image (an aggregated film
    /// with voids of half a box), repeated pairs or self-edges; `None` in an
    /// open box, or when an undirected edge is not shared by exactly two
    /// triangles in opposite directions.
    pub fn new(
        t: &Triangulation,
        shifts: &[[[i8; 2]; 3]],
        x: &[[f64; 2]],
        bbox: &SimBox,
    ) -> Option<FlipMesh> {
        if shifts.len() != t.triangles.len() || !bbox.is_periodic() {
            return None;
        }
        let side = bbox.side;
        // x = wrap(x) + L · k: the wrapped copy's shift s is s − k from x
        let k: Vec<[i32; 2]> = x
            .iter()
            .map(|p| {
                let w = bbox.wrap(*p);
                [
                    ((p[0] - w[0]) / side).round() as i32,
                    ((p[1] - w[1]) / side).round() as i32,
                ]
            })
            .collect();
        let mut sh = Vec::with_capacity(shifts.len());
        for (v, s) in t.triangles.iter().zip(shifts) {
            let mut out = [[0i32; 2]; 3];
            for m in 0..3 {
                let km = k.get(v[m] as usize)?;
                out[m] = [i32::from(s[m][0]) - km[0], i32::from(s[m][1]) - km[1]];
            }
            sh.push(out);
        }
        Self::from_parts(t.triangles.clone(), sh)
    }

    /// The adjacency of the triangles: each directed edge (a, b, the shift
    /// of b relative to a) has its reverse in exactly one other triangle.
    fn from_parts(tri: Vec<[u32; 3]>, sh: Vec<[[i32; 2]; 3]>) -> Option<FlipMesh> {
        let nt = tri.len();
        if nt == 0 || nt >= (1 << 30) {
            return None;
        }
        type Key = (u32, u32, i32, i32);
        let mut keys: Vec<(Key, u32)> = Vec::with_capacity(3 * nt);
        for (ti, (v, s)) in tri.iter().zip(&sh).enumerate() {
            for k in 0..3 {
                let (i, j) = ((k + 1) % 3, (k + 2) % 3);
                let rel = [s[j][0] - s[i][0], s[j][1] - s[i][1]];
                if v[i] == v[j] && rel == [0, 0] {
                    return None;
                }
                keys.push(((v[i], v[j], rel[0], rel[1]), ((ti as u32) << 2) | k as u32));
            }
        }
        keys.sort_unstable();
        if keys.windows(2).any(|w| w[0].0 == w[1].0) {
            return None;
        }
        let mut adj = vec![[u32::MAX; 3]; nt];
        for &((a, b, dx, dy), tk) in &keys {
            let twin = (b, a, -dx, -dy);
            let pos = keys.binary_search_by_key(&twin, |e| e.0).ok()?;
            adj[(tk >> 2) as usize][(tk & 3) as usize] = keys[pos].1;
        }
        Some(FlipMesh {
            tri,
            sh,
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
        match self.try_repair(to, bbox) {
            Ok(f) => return Some(f),
            // the mesh is as it was: a triangle would be inverted at `to`
            Err(Failure::Untouched) if from.len() == to.len() => {}
            Err(_) => return None,
        }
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
            flips += self.try_repair(&stage, bbox).ok()?;
        }
        Some(flips)
    }

    /// Restore the Delaunay property at positions `x` (periodic `bbox`) by
    /// flips. Returns the number of flips, or `None` when the mesh cannot be
    /// repaired (see the module doc); the mesh is then unusable.
    pub fn repair(&mut self, x: &[[f64; 2]], bbox: &SimBox) -> Option<usize> {
        self.try_repair(x, bbox).ok()
    }

    /// [`FlipMesh::repair`], saying whether a failure left the mesh as it
    /// was (the checks before any flip) or spoiled it (during the flips).
    fn try_repair(&mut self, x: &[[f64; 2]], bbox: &SimBox) -> Result<usize, Failure> {
        use Failure::{Spoiled, Untouched};
        if !bbox.is_periodic() {
            return Err(Untouched);
        }
        let n = x.len();
        let side = bbox.side;
        // the position of a vertex with its shift
        let at = |i: u32, s: [i32; 2]| {
            let p = x[i as usize];
            [p[0] + f64::from(s[0]) * side, p[1] + f64::from(s[1]) * side]
        };
        let sub = |a: [f64; 2], b: [f64; 2]| [a[0] - b[0], a[1] - b[1]];
        // every triangle positively oriented, and their areas (twice,
        // `twice_area`) adding up to the box's
        let mut twice_area = 0.0;
        for (v, s) in self.tri.iter().zip(&self.sh) {
            if v.iter().any(|&i| i as usize >= n) {
                return Err(Untouched);
            }
            let a = at(v[0], s[0]);
            let (ab, ac) = (sub(at(v[1], s[1]), a), sub(at(v[2], s[2]), a));
            // relative to the edge lengths, so that slivers count as degenerate
            let c = cross(ab, ac);
            if c <= 1e-12 * (dot(ab, ab) + dot(ac, ac)) {
                return Err(Untouched);
            }
            twice_area += c;
        }
        // a covering of degree k has k times the box's area
        if (twice_area - 2.0 * side * side).abs() > 1e-6 * side * side {
            return Err(Untouched);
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
            let (vt, st) = (self.tri[t], self.sh[t]);
            let (p, u, w) = (vt[k], vt[(k + 1) % 3], vt[(k + 2) % 3]);
            let (sp, su, sw) = (st[k], st[(k + 1) % 3], st[(k + 2) % 3]);
            // t2 = (q, w, u) from slot k2: its frame moved onto t's by the
            // shift that brings its u onto t's u
            let (v2, s2) = (self.tri[t2], self.sh[t2]);
            let q = v2[k2];
            let su2 = s2[(k2 + 2) % 3];
            let delta = [su[0] - su2[0], su[1] - su2[1]];
            let sq = [s2[k2][0] + delta[0], s2[k2][1] + delta[1]];
            let pp = at(p, sp);
            let (a, b, c) = (sub(at(u, su), pp), sub(at(w, sw), pp), sub(at(q, sq), pp));
            let (aa, bb, cc) = (dot(a, a), dot(b, b), dot(c, c));
            // incircle determinant: < 0 when q lies inside the circumcircle
            // of the counter-clockwise (p, u, w)
            let det = aa * cross(b, c) - bb * cross(a, c) + cc * cross(a, b);
            let scale = (aa + bb + cc) * (aa + bb + cc);
            if det >= -1e-10 * scale {
                continue;
            }
            // flip (u, w) → (p, q): t = (p, u, q), t2 = (q, w, p)
            if cross(a, c) <= 0.0 || cross(c, b) <= 0.0 {
                return Err(Spoiled);
            }
            flips += 1;
            if flips > max_flips {
                return Err(Spoiled);
            }
            let outer_a = self.adj[t][(k + 1) % 3]; // edge (w, p)
            let outer_b = self.adj[t][(k + 2) % 3]; // edge (p, u)
            let outer_c = self.adj[t2][(k2 + 1) % 3]; // edge (u, q)
            let outer_d = self.adj[t2][(k2 + 2) % 3]; // edge (q, w)
            if [outer_a, outer_b, outer_c, outer_d]
                .iter()
                .any(|&o| (o >> 2) as usize == t || (o >> 2) as usize == t2)
            {
                return Err(Spoiled);
            }
            let (t32, t232) = (t as u32, t2 as u32);
            self.tri[t] = [p, u, q];
            self.sh[t] = [sp, su, sq];
            self.adj[t] = [outer_c, (t232 << 2) | 1, outer_b];
            self.tri[t2] = [q, w, p];
            self.sh[t2] = [sq, sw, sp];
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
        Ok(flips)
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
        // a pair joined by two images of an edge (voids of half a box) once
        let mut e = super::pairlist::sort_pairs(&e);
        e.dedup();
        e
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

    /// `n` points uniform in discs of radius `r` about `centres`, point k
    /// in disc k mod the number of discs (round clusters of a film).
    fn discs(rng: &mut rand_pcg::Pcg64, centres: &[[f64; 2]], r: f64, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|k| {
                let c = centres[k % centres.len()];
                let (r, a) = (
                    r * rng.random::<f64>().sqrt(),
                    std::f64::consts::TAU * rng.random::<f64>(),
                );
                [c[0] + r * a.cos(), c[1] + r * a.sin()]
            })
            .collect()
    }

    /// Spade's triangulation of `x` and the mesh made from it.
    fn mesh_of(x: &[[f64; 2]], bbox: &SimBox) -> (Triangulation, FlipMesh) {
        let (t, _, shifts) = crate::neighbors::delaunay_with_shifts(x, bbox).unwrap();
        let mesh = FlipMesh::new(&t, &shifts, x, bbox).expect("a mesh");
        (t, mesh)
    }

    #[test]
    fn repaired_mesh_equals_a_fresh_triangulation() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        let side = 1.0;
        let bbox = SimBox::new(side, Boundary::Periodic);
        let n = 1500;
        // hard discs (as particles are): centres at least 0.6 spacings apart
        let spacing = side / (n as f64).sqrt();
        let mut x = crate::init::random_placement(&vec![0.3 * spacing; n], &bbox, 3).unwrap();
        assert!(delaunay_with_info(&x, &bbox).unwrap().1.is_simplicial());
        let (t0, mut mesh) = mesh_of(&x, &bbox);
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
        let (_, mut mesh) = mesh_of(&x, &bbox);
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
                None => mesh = mesh_of(&x, &bbox).1,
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
        let mut x = discs(&mut rng, &centres, 0.15, 600);
        assert!(delaunay_with_info(&x, &bbox).unwrap().1.is_simplicial());
        let (t0, mut mesh) = mesh_of(&x, &bbox);
        let longest = t0
            .edges
            .iter()
            .map(|&[i, j]| {
                let d = bbox.delta(x[i as usize], x[j as usize]);
                dot(d, d).sqrt()
            })
            .fold(0.0, f64::max);
        assert!(longest > 0.3, "longest edge {longest}: no long triangles");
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

    /// Two round clusters in the unit torus leave voids of more than half a
    /// box: the periodic Delaunay triangulation then has edges that are not
    /// their minimum image (`is_simplicial` false). The mesh built from
    /// spade's image shifts holds it, on unwrapped positions (a third of
    /// the particles a box side or two away), and its repairs give spade's
    /// triangulation.
    #[test]
    fn a_film_with_voids_of_half_a_box_keeps_its_mesh() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(3);
        let bbox = SimBox::new(1.0, Boundary::Periodic);
        let centres = [[0.25, 0.5], [0.75, 0.5]];
        let mut x = discs(&mut rng, &centres, 0.12, 400);
        for (k, p) in x.iter_mut().enumerate() {
            let unwrap = [[0.0, 0.0], [1.0, 0.0], [-2.0, 1.0]][k % 3];
            *p = [p[0] + unwrap[0], p[1] + unwrap[1]];
        }
        let info = delaunay_with_info(&x, &bbox).unwrap().1;
        assert!(info.non_minimum_image_edges > 0, "{info:?}");
        let (t0, mut mesh) = mesh_of(&x, &bbox);
        assert_eq!(mesh.triangulation(), t0);
        // motions of up to a tenth of the clusters' spacing (about 0.015);
        // three nearly collinear points on a cluster's rim make a sliver
        // that a motion can invert before any flip would remove it: those
        // rounds start afresh, as the rebuild does
        let (mut total, mut repaired) = (0, 0);
        for round in 0..20 {
            let from = x.clone();
            for p in x.iter_mut() {
                p[0] += 1.5e-3 * (rng.random::<f64>() - 0.5);
                p[1] += 1.5e-3 * (rng.random::<f64>() - 0.5);
            }
            let fresh = delaunay(&x, &bbox).unwrap();
            match mesh.repair_along(&from, &x, &bbox) {
                Some(f) => {
                    total += f;
                    repaired += 1;
                    assert_eq!(mesh.triangulation(), fresh, "round {round}");
                }
                None => mesh = mesh_of(&x, &bbox).1,
            }
        }
        // (16 at this seed)
        assert!(repaired >= 15, "{repaired} of 20 rounds repaired");
        assert!(total > 10, "{total} flips: the motion should flip edges");
    }

    #[test]
    fn an_inverted_triangle_is_refused() {
        let mut rng = rand_pcg::Pcg64::seed_from_u64(5);
        let bbox = SimBox::new(1.0, Boundary::Periodic);
        let mut x: Vec<[f64; 2]> = (0..200)
            .map(|_| [rng.random::<f64>(), rng.random::<f64>()])
            .collect();
        let (t0, mut mesh) = mesh_of(&x, &bbox);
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
        assert!(FlipMesh::new(&Triangulation::default(), &[], &[], &bbox).is_none());
    }
}
