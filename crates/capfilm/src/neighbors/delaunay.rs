//! Delaunay triangulation of the particle centres with spade (docs/DESIGN.md §3),
//! periodic by ghost copies.
//!
//! ## Periodic boundary: ghosts and the margin rule
//!
//! The points are wrapped into `[0, s)²` (s = box side) and every periodic
//! image lying in the enlarged square `[−m, s + m)²` is inserted as well
//! (a *ghost*, tagged with its particle id and its image shift in box
//! sides). The first margin is m = 3 a, a = s/√N the mean spacing (or the
//! full 3×3 tiling, m = s, when 3a ≥ s). The result is then *verified*:
//! no real (unshifted) vertex may lie on the convex hull, and the
//! circumdisk of every triangle with a real vertex must lie inside
//! `[−m, s + m]²` (minus a relative 1e-9 of the side). Such a disk holds
//! every periodic image that could fall into it, and it is empty of the
//! inserted points, so it is empty of the whole infinite periodic set: the
//! triangle is a Delaunay triangle of the tiling. A real vertex off the hull
//! whose fan of triangles all pass the test therefore has its true star.
//! If the test fails the margin is doubled (capped at the full 3×3 tiling,
//! m = s) and, as a last resort, the 5×5 tiling (m = 2s) is used. The last
//! step always suffices: an empty circle of the periodic set has radius
//! ≤ s/√2 (a larger disk contains a whole square of side s, hence an image
//! of every point), so a circumdisk through a vertex in `[0, s)²` lies in
//! `[−√2 s, (1 + √2) s]² ⊂ [−2s, 3s]²`.
//!
//! ## Counting each periodic edge and triangle once
//!
//! Order the vertices of the extended set by the key (particle id, shift x,
//! shift y). A triangle (edge) of the extended triangulation is kept iff its
//! smallest-key vertex is the real copy (shift 0). The periodic images of a
//! triangle are its translates by whole box sides; translating changes all
//! shifts by the same amount and keeps ids, so the smallest-key vertex is
//! the same vertex in every image and exactly one image has it unshifted.
//! That image has a real vertex, so it is present in the verified
//! triangulation: each periodic triangle and edge is counted exactly once.
//!
//! ## Degenerate input
//!
//! - Non-finite coordinates, or more than `u32::MAX` points: `Error::Geometry`.
//! - Duplicates: spade merges identical positions (the later vertex replaces
//!   the earlier one), which would silently drop a particle. Two particles
//!   at the same (wrapped) position have no defined pair direction either,
//!   so this is reported as `Error::Geometry` naming both particles.
//! - Open box: collinear points give no triangles, the edges join
//!   consecutive points along the line; N = 0, 1, 2 give no triangles and
//!   0, 0, 1 edges. Periodic box: N = 0 gives nothing; any N ≥ 1 tiles the
//!   torus (N = 1: one particle and its images, a square lattice, hence
//!   cocircular; its edges are all self-edges, so `edges` is empty).
//! - Cocircular points (exact lattices): the Delaunay triangulation is not
//!   unique and spade breaks the tie by insertion order. In a periodic box
//!   the ghost coordinates `x ± s` are rounded, so different images of a
//!   cocircular quadrilateral may be split by different diagonals: the
//!   canonical rule then keeps a consistent set of edges around every real
//!   vertex but the tiling counts may differ from 2N / 3N. Positions from a
//!   simulation are in general position with probability one.
//!
//! Coordinates are scaled by a power of two (exact) so the side lies in
//! [1, 2), and values below 2⁻¹⁰⁰ are flushed to zero (spade rejects
//! non-zero magnitudes below ~1.8e-43).

use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation as _};

use super::Triangulation;
use crate::error::{Error, Result};
use crate::system::SimBox;

/// Diagnostics of one periodic (or open) triangulation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DelaunayInfo {
    /// Number of ghost (shifted) copies inserted.
    pub ghosts: usize,
    /// Ghost margin m used, in metres (0 when open).
    pub margin: f64,
    /// Number of triangulations built (1 + number of margin increases).
    pub attempts: u32,
    /// Edges of the tiling, each once, self-edges and repeated pairs
    /// included (= 3N on the torus in general position).
    pub tiling_edges: usize,
    /// Edges from a particle to one of its own images (dropped from `edges`).
    pub self_edges: usize,
    /// Extra edges joining another image of an already listed pair
    /// (merged in `edges`).
    pub repeated_pairs: usize,
    /// Edges whose Delaunay image is not the minimum image of the pair.
    pub non_minimum_image_edges: usize,
}

impl DelaunayInfo {
    /// True when the tiling is a simplicial complex whose edges are all
    /// minimum images: then `edges` is exactly the periodic edge set and
    /// `SimBox::delta` gives each edge's vector. Holds except for boxes of
    /// only a few mean spacings.
    pub fn is_simplicial(&self) -> bool {
        self.self_edges == 0 && self.repeated_pairs == 0 && self.non_minimum_image_edges == 0
    }
}

/// A vertex of the extended point set: position (scaled), particle id and
/// image shift in box sides.
#[derive(Clone, Copy, Debug)]
struct Vtx {
    pos: Point2<f64>,
    id: u32,
    shift: [i8; 2],
}

impl HasPosition for Vtx {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.pos
    }
}

impl Vtx {
    fn key(&self) -> (u32, i8, i8) {
        (self.id, self.shift[0], self.shift[1])
    }
    fn is_real(&self) -> bool {
        self.shift == [0, 0]
    }
}

type Dt = DelaunayTriangulation<Vtx>;

/// Delaunay triangulation of `points` (metres) in `bbox`, each periodic
/// edge and triangle once; see the module documentation for the ghost
/// margin rule, the counting rule and degenerate input.
pub fn delaunay(points: &[[f64; 2]], bbox: &SimBox) -> Result<Triangulation> {
    delaunay_with_info(points, bbox).map(|(t, _)| t)
}

/// As [`delaunay`], also returning the [`DelaunayInfo`] diagnostics (tiling
/// counts, margin, ghosts).
pub fn delaunay_with_info(
    points: &[[f64; 2]],
    bbox: &SimBox,
) -> Result<(Triangulation, DelaunayInfo)> {
    delaunay_with_shifts(points, bbox).map(|(t, info, _)| (t, info))
}

/// The image shift (in box sides, of the wrapped positions) of each vertex
/// of each triangle of a [`Triangulation`], in its order: the ghost copy it
/// was triangulated as (all zero in an open box).
pub type TriangleShifts = Vec<[[i8; 2]; 3]>;

/// As [`delaunay_with_info`], also returning each triangle's vertex shifts
/// ([`TriangleShifts`]): what a flip mesh needs where an edge is not the
/// minimum image of its pair (`FlipMesh::new`).
pub fn delaunay_with_shifts(
    points: &[[f64; 2]],
    bbox: &SimBox,
) -> Result<(Triangulation, DelaunayInfo, TriangleShifts)> {
    let n = points.len();
    if u32::try_from(n).is_err() {
        return Err(Error::Geometry(format!(
            "cannot triangulate {n} particles: at most {} are supported",
            u32::MAX
        )));
    }
    if let Some((i, p)) = points
        .iter()
        .enumerate()
        .find(|(_, p)| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(Error::Geometry(format!(
            "particle {i} has a non-finite position ({:e}, {:e}) m; the triangulation needs finite centres",
            p[0], p[1]
        )));
    }
    let periodic = bbox.is_periodic();
    if periodic && !(bbox.side.is_finite() && bbox.side > 0.0) {
        return Err(Error::Geometry(format!(
            "box side {:e} m must be finite and positive for a periodic triangulation",
            bbox.side
        )));
    }
    let scale = power_of_two_scale(if periodic {
        bbox.side
    } else {
        points
            .iter()
            .map(|p| p[0].abs().max(p[1].abs()))
            .fold(0.0, f64::max)
    });
    let flush = |c: f64| if c.abs() < 2f64.powi(-100) { 0.0 } else { c };
    let scaled: Vec<[f64; 2]> = points
        .iter()
        .map(|&p| {
            let w = bbox.wrap(p);
            [flush(w[0] * scale), flush(w[1] * scale)]
        })
        .collect();
    check_duplicates(&scaled, scale)?;
    if !periodic || n == 0 {
        let verts: Vec<Vtx> = scaled
            .iter()
            .enumerate()
            .map(|(i, p)| real_vtx(i, *p))
            .collect();
        let dt = build(verts)?;
        let (tri, mut info, shifts) = extract(&dt, &scaled, None);
        info.attempts = 1;
        return Ok((tri, info, shifts));
    }
    let s = bbox.side * scale;
    let spacing = s / (n as f64).sqrt();
    let mut margin = (3.0 * spacing).min(s);
    let mut attempts = 0;
    loop {
        attempts += 1;
        let verts = extended_set(&scaled, s, margin);
        let ghosts = verts.len() - n;
        let dt = build(verts)?;
        if covers(&dt, s, margin) {
            let (tri, mut info, shifts) = extract(&dt, &scaled, Some(s));
            info.ghosts = ghosts;
            info.margin = margin / scale;
            info.attempts = attempts;
            return Ok((tri, info, shifts));
        }
        if margin >= 2.0 * s {
            return Err(Error::Geometry(format!(
                "periodic triangulation of {n} particles failed its coverage check even with the \
                 5x5 tiling of the box (side {} m); the positions are numerically degenerate",
                bbox.side
            )));
        }
        margin = if margin >= s {
            2.0 * s
        } else {
            (2.0 * margin).min(s)
        };
    }
}

/// 2^k such that `x · 2^k` lies in [1, 2) (1 for zero or non-finite x):
/// multiplying by it is exact and leaves every predicate unchanged.
fn power_of_two_scale(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let e = x.log2().floor().clamp(-1000.0, 1000.0) as i32;
    2f64.powi(-e)
}

fn real_vtx(i: usize, p: [f64; 2]) -> Vtx {
    Vtx {
        pos: Point2::new(p[0], p[1]),
        id: i as u32,
        shift: [0, 0],
    }
}

/// Error naming two particles with identical (wrapped) positions.
fn check_duplicates(scaled: &[[f64; 2]], scale: f64) -> Result<()> {
    let mut order: Vec<u32> = (0..scaled.len() as u32).collect();
    let at = |k: u32| scaled[k as usize];
    order.sort_unstable_by(|&a, &b| {
        let (pa, pb) = (at(a), at(b));
        pa[0].total_cmp(&pb[0]).then(pa[1].total_cmp(&pb[1]))
    });
    for w in order.windows(2) {
        let (pa, pb) = (at(w[0]), at(w[1]));
        if pa[0] == pb[0] && pa[1] == pb[1] {
            let (i, j) = (w[0].min(w[1]), w[0].max(w[1]));
            return Err(Error::Geometry(format!(
                "particles {i} and {j} have the same position ({:e}, {:e}) m (after wrapping into the \
                 box); the triangulation needs distinct centres",
                pa[0] / scale,
                pa[1] / scale
            )));
        }
    }
    Ok(())
}

/// The wrapped points and every image in `[−m, s + m)²`.
fn extended_set(scaled: &[[f64; 2]], s: f64, m: f64) -> Vec<Vtx> {
    let k = if m > s { 2i8 } else { 1i8 };
    let mut out: Vec<Vtx> = scaled
        .iter()
        .enumerate()
        .map(|(i, p)| real_vtx(i, *p))
        .collect();
    let inside = |c: f64| c >= -m && c < s + m;
    for (i, p) in scaled.iter().enumerate() {
        for sx in -k..=k {
            let x = p[0] + f64::from(sx) * s;
            if !inside(x) {
                continue;
            }
            for sy in -k..=k {
                let y = p[1] + f64::from(sy) * s;
                if (sx, sy) == (0, 0) || !inside(y) {
                    continue;
                }
                out.push(Vtx {
                    pos: Point2::new(x, y),
                    id: i as u32,
                    shift: [sx, sy],
                });
            }
        }
    }
    out
}

/// Bulk-load the vertices; an error if spade rejects one or merges any.
fn build(verts: Vec<Vtx>) -> Result<Dt> {
    let count = verts.len();
    let n_ids = verts.iter().map(|v| v.id as usize + 1).max().unwrap_or(0);
    let mut expected = vec![0u32; n_ids];
    for v in &verts {
        expected[v.id as usize] += 1;
    }
    let dt = Dt::bulk_load(verts)
        .map_err(|e| Error::Geometry(format!("spade rejected a particle position: {e}")))?;
    if dt.num_vertices() != count {
        // Two periodic images rounded onto the same point: only possible for
        // particles closer than ~1e-16 of the box side.
        let mut found = vec![0u32; n_ids];
        for v in dt.vertices() {
            found[v.data().id as usize] += 1;
        }
        let lost = (0..n_ids).find(|&i| found[i] != expected[i]).unwrap_or(0);
        return Err(Error::Geometry(format!(
            "{} image(s) of particle {lost} coincide with another particle's after rounding; \
             particles closer than ~1e-16 of the box side cannot be triangulated",
            count - dt.num_vertices()
        )));
    }
    Ok(dt)
}

/// The verification of the module documentation: no real vertex on the
/// convex hull, every circumdisk of a triangle with a real vertex inside
/// `[−m, s + m]²`.
fn covers(dt: &Dt, s: f64, m: f64) -> bool {
    if dt.convex_hull().any(|e| {
        let [a, b] = e.vertices();
        a.data().is_real() || b.data().is_real()
    }) {
        return false;
    }
    let lo = -m + 1e-9 * s;
    let hi = s + m - 1e-9 * s;
    dt.inner_faces().all(|f| {
        let vs = f.vertices();
        if !vs.iter().any(|v| v.data().is_real()) {
            return true;
        }
        let (c, r2) = f.circumcircle();
        let r = r2.sqrt();
        c.x - r >= lo && c.x + r <= hi && c.y - r >= lo && c.y + r <= hi
    })
}

/// Canonical edges and triangles (smallest-key vertex real), with counts
/// and the triangles' vertex shifts. `side` is the scaled box side when
/// periodic.
fn extract(
    dt: &Dt,
    scaled: &[[f64; 2]],
    side: Option<f64>,
) -> (Triangulation, DelaunayInfo, TriangleShifts) {
    let mut info = DelaunayInfo::default();
    let mut with_shifts = Vec::with_capacity(2 * scaled.len());
    for f in dt.inner_faces() {
        let vs = f.vertices();
        let d = [vs[0].data(), vs[1].data(), vs[2].data()];
        let k = (0..3).min_by_key(|&k| d[k].key()).unwrap_or(0);
        if d[k].is_real() {
            let (a, b, c) = (d[k], d[(k + 1) % 3], d[(k + 2) % 3]);
            with_shifts.push(([a.id, b.id, c.id], [a.shift, b.shift, c.shift]));
        }
    }
    with_shifts.sort_unstable();
    let (triangles, shifts): (Vec<[u32; 3]>, TriangleShifts) = with_shifts.into_iter().unzip();
    let mut keys: Vec<u64> = Vec::with_capacity(3 * scaled.len());
    for e in dt.undirected_edges() {
        let [a, b] = e.vertices();
        let (a, b) = (a.data(), b.data());
        let (lo, hi) = if a.key() <= b.key() { (a, b) } else { (b, a) };
        if !lo.is_real() {
            continue;
        }
        info.tiling_edges += 1;
        if lo.id == hi.id {
            info.self_edges += 1;
            continue;
        }
        if let Some(s) = side {
            if !is_minimum_image(lo, hi, scaled, s) {
                info.non_minimum_image_edges += 1;
            }
        }
        let (i, j) = (lo.id.min(hi.id), lo.id.max(hi.id));
        keys.push((u64::from(i) << 32) | u64::from(j));
    }
    keys.sort_unstable();
    let before = keys.len();
    keys.dedup();
    info.repeated_pairs = before - keys.len();
    let edges = keys
        .iter()
        .map(|&k| [(k >> 32) as u32, (k & 0xffff_ffff) as u32])
        .collect();
    (Triangulation { edges, triangles }, info, shifts)
}

/// Whether the edge lo→hi of the extended set is the minimum image of the
/// pair (up to a relative 1e-9 in squared length).
fn is_minimum_image(lo: &Vtx, hi: &Vtx, scaled: &[[f64; 2]], s: f64) -> bool {
    let dx = hi.pos.x - lo.pos.x;
    let dy = hi.pos.y - lo.pos.y;
    let (p, q) = (scaled[lo.id as usize], scaled[hi.id as usize]);
    let mut mx = q[0] - p[0];
    let mut my = q[1] - p[1];
    mx -= s * (mx / s).round();
    my -= s * (my / s).round();
    let l2 = dx * dx + dy * dy;
    l2 <= (mx * mx + my * my) * (1.0 + 1e-9) + 1e-300
}
