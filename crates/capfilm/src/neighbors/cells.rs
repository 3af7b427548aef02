//! Cell list for short-range pairs (docs/DESIGN.md §3: contact, van der Waals and
//! lubrication act between all pairs within their short range).
//!
//! Square cells of side ≥ the cut-off r_c: any pair closer than r_c lies in
//! the same or in adjacent cells, so a query visits 3×3 cells per cell and
//! costs O(N) at fixed density. Particles are stored in cell order (counting
//! sort) with their (wrapped) positions, for locality.
//!
//! Periodic boxes use the minimum image. With fewer than 3 cells per side
//! the 3×3 stencil wraps onto itself; the stencil is then deduplicated and a
//! pair is visited only from the lower of its two storage slots, so every
//! pair is reported exactly once whatever the number of cells. Open boxes
//! grid the bounding box of the points (which may lie anywhere). The number
//! of cells is capped at ~N (cells then exceed r_c, which stays correct).

use crate::system::{floor_exact, SimBox};

/// A reusable cell list of a point set for pairs closer than a cut-off.
#[derive(Clone, Debug)]
pub struct CellList {
    bbox: SimBox,
    cutoff: f64,
    cell: f64,
    origin: [f64; 2],
    dims: [usize; 2],
    /// `start[c]..start[c + 1]` are the slots of cell c.
    start: Vec<u32>,
    /// Particle id of each slot.
    ids: Vec<u32>,
    /// (Wrapped) position of each slot.
    pos: Vec<[f64; 2]>,
    /// Cell of each particle (scratch, reused).
    cell_of: Vec<u32>,
}

impl CellList {
    /// Build a cell list of `points` for pairs with centre distance
    /// < `cutoff` (metres, by the minimum image when `bbox` is periodic).
    /// A non-positive or NaN cut-off gives a list that reports no pairs.
    pub fn new(points: &[[f64; 2]], bbox: &SimBox, cutoff: f64) -> Self {
        let mut cl = CellList {
            bbox: *bbox,
            cutoff,
            cell: 0.0,
            origin: [0.0; 2],
            dims: [1, 1],
            start: Vec::new(),
            ids: Vec::new(),
            pos: Vec::new(),
            cell_of: Vec::new(),
        };
        cl.rebuild(points);
        cl
    }

    /// The cut-off this list was built for (metres).
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }

    /// Number of cells along x and y.
    pub fn dims(&self) -> [usize; 2] {
        self.dims
    }

    /// Re-bin new positions (same box and cut-off), reusing the buffers.
    /// O(N); call at every neighbour-list rebuild.
    pub fn rebuild(&mut self, points: &[[f64; 2]]) {
        let n = points.len();
        // At most ~N cells: finer grids only add empty cells to visit.
        let max_per_side = (n.max(1) as f64).sqrt().ceil().max(1.0);
        let per_side = |extent: f64| -> usize {
            // The factor keeps cells strictly wider than the cut-off under rounding.
            let k = (extent / (self.cutoff * (1.0 + 1e-12))).floor();
            // NaN, infinite or < 1 → one cell.
            if k.is_finite() && k >= 1.0 {
                k.min(max_per_side) as usize
            } else {
                1
            }
        };
        self.pos.clear();
        if self.bbox.is_periodic() {
            // SimBox::wrap by floor instead of rem_euclid (a libm fmod call);
            // any representative in [0, s) serves: pairs use minimum images
            let (s, inv) = (self.bbox.side, 1.0 / self.bbox.side);
            let w = |x: f64| {
                let y = x - s * floor_exact(x * inv);
                if y >= s {
                    y - s
                } else if y < 0.0 {
                    y + s
                } else {
                    y
                }
            };
            self.pos.extend(points.iter().map(|&p| {
                let q = [w(p[0]), w(p[1])];
                // keep SimBox::wrap's guarantee (and NaN handling) exactly
                if q[0] >= 0.0 && q[0] < s && q[1] >= 0.0 && q[1] < s {
                    q
                } else {
                    self.bbox.wrap(p)
                }
            }));
        } else {
            self.pos.extend(points.iter().map(|&p| self.bbox.wrap(p)));
        }
        if self.bbox.is_periodic() {
            let s = self.bbox.side;
            let k = per_side(s);
            self.dims = [k, k];
            self.cell = s / k as f64;
            self.origin = [0.0, 0.0];
        } else {
            let (lo, hi) = crate::system::finite_bounds(&self.pos);
            let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
            let k = per_side(extent);
            self.cell = if k > 1 {
                extent / k as f64
            } else {
                f64::INFINITY
            };
            // Cells of side `cell` ≥ cutoff; dims cover the bounding box.
            let dim = |a: usize| {
                let d = ((hi[a] - lo[a]) / self.cell).floor();
                if d.is_finite() && d >= 0.0 {
                    (d as usize + 1).min(k)
                } else {
                    1
                }
            };
            self.dims = [dim(0), dim(1)];
            self.origin = lo;
        }
        let ncell = self.dims[0] * self.dims[1];
        self.cell_of.clear();
        let (origin, cell, dims) = (self.origin, self.cell, self.dims);
        self.cell_of.extend(self.pos.iter().map(|p| {
            let c = |a: usize| {
                let f = floor_exact((p[a] - origin[a]) / cell);
                // NaN → 0 (such a point never pairs); clamp rounding at the top.
                if f >= 0.0 {
                    (f as usize).min(dims[a] - 1)
                } else {
                    0
                }
            };
            (c(1) * dims[0] + c(0)) as u32
        }));
        self.start.clear();
        self.start.resize(ncell + 1, 0);
        for &c in &self.cell_of {
            self.start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            self.start[c + 1] += self.start[c];
        }
        let mut fill: Vec<u32> = self.start[..ncell].to_vec();
        let wrapped = std::mem::take(&mut self.pos);
        self.ids.clear();
        self.ids.resize(n, 0);
        self.pos.resize(n, [0.0; 2]);
        for (i, &c) in self.cell_of.iter().enumerate() {
            let slot = fill[c as usize] as usize;
            fill[c as usize] += 1;
            self.ids[slot] = i as u32;
            self.pos[slot] = wrapped[i];
        }
    }

    /// The distinct cells of the 3×3 stencil around cell (cx, cy).
    #[inline]
    fn stencil(&self, cx: usize, cy: usize) -> ([usize; 9], usize) {
        let mut out = [0usize; 9];
        let mut len = 0;
        let periodic = self.bbox.is_periodic();
        let [nx, ny] = self.dims;
        if periodic && nx >= 3 && ny >= 3 {
            // the nine cells are distinct: wrap without deduplication
            let xs = [
                if cx == 0 { nx - 1 } else { cx - 1 },
                cx,
                if cx + 1 == nx { 0 } else { cx + 1 },
            ];
            let ys = [
                if cy == 0 { ny - 1 } else { cy - 1 },
                cy,
                if cy + 1 == ny { 0 } else { cy + 1 },
            ];
            for y in ys {
                for x in xs {
                    out[len] = y * nx + x;
                    len += 1;
                }
            }
            return (out, len);
        }
        for dy in -1i64..=1 {
            for dx in -1i64..=1 {
                let (x, y) = (cx as i64 + dx, cy as i64 + dy);
                let (x, y) = if periodic {
                    (x.rem_euclid(nx as i64), y.rem_euclid(ny as i64))
                } else if x < 0 || y < 0 || x >= nx as i64 || y >= ny as i64 {
                    continue;
                } else {
                    (x, y)
                };
                let c = y as usize * nx + x as usize;
                if !out[..len].contains(&c) {
                    out[len] = c;
                    len += 1;
                }
            }
        }
        (out, len)
    }

    /// Call `f(i, j, d, r²)` once for every pair i < j with centre distance
    /// r < cutoff, where d is the vector from i to j (minimum image when
    /// periodic). Order: by cell, not sorted.
    pub fn for_each_pair(&self, mut f: impl FnMut(u32, u32, [f64; 2], f64)) {
        if self.cutoff.is_nan() || self.cutoff <= 0.0 {
            return;
        }
        let rc2 = self.cutoff * self.cutoff;
        let [nx, ny] = self.dims;
        for cy in 0..ny {
            for cx in 0..nx {
                let c = cy * nx + cx;
                if self.start[c] == self.start[c + 1] {
                    continue;
                }
                let (stencil, len) = self.stencil(cx, cy);
                for a in self.start[c] as usize..self.start[c + 1] as usize {
                    let pa = self.pos[a];
                    for &c2 in &stencil[..len] {
                        let end = self.start[c2 + 1] as usize;
                        // Visit each pair from its lower slot only.
                        let begin = (self.start[c2] as usize).max(a + 1);
                        for b in begin..end {
                            let d = self.bbox.delta(pa, self.pos[b]);
                            let r2 = d[0] * d[0] + d[1] * d[1];
                            if r2 < rc2 {
                                let (i, j) = (self.ids[a], self.ids[b]);
                                if i < j {
                                    f(i, j, d, r2);
                                } else {
                                    f(j, i, [-d[0], -d[1]], r2);
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    /// Every pair i < j with centre distance < R_i + R_j + `extra_gap`,
    /// appended to `out` sorted and each once. Requires 2 max R + extra_gap
    /// ≤ the list's cut-off (pairs beyond the cut-off are not seen).
    /// Only the first `min(points, radii)` particles are meaningful.
    pub fn pairs_within(&self, radii: &[f64], extra_gap: f64, out: &mut Vec<[u32; 2]>) {
        let mut found: Vec<[u32; 2]> = Vec::new();
        self.for_each_pair(|i, j, _, r2| {
            let (Some(&ri), Some(&rj)) = (radii.get(i as usize), radii.get(j as usize)) else {
                return;
            };
            let c = ri + rj + extra_gap;
            if c > 0.0 && r2 < c * c {
                found.push([i, j]);
            }
        });
        out.extend(super::pairlist::sort_pairs(&found));
    }
}

/// Every pair i < j whose centre distance (minimum image when periodic) is
/// < R_i + R_j + `extra_gap`, sorted lexicographically, each once. O(N) by a
/// [`CellList`] with cut-off 2 max R + `extra_gap`.
///
/// `radii` should have one entry per point; if the lengths differ only the
/// first min(len) particles are used. Non-finite positions never pair.
pub fn pairs_within(
    points: &[[f64; 2]],
    radii: &[f64],
    bbox: &SimBox,
    extra_gap: f64,
) -> Vec<[u32; 2]> {
    let n = points.len().min(radii.len());
    let r_max = radii[..n].iter().copied().fold(0.0, f64::max);
    let cutoff = 2.0 * r_max + extra_gap;
    let mut out = Vec::new();
    if cutoff.is_nan() || cutoff <= 0.0 {
        return out;
    }
    let cl = CellList::new(&points[..n], bbox, cutoff);
    cl.pairs_within(&radii[..n], extra_gap, &mut out);
    out
}
