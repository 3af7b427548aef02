//! Which pairs interact (docs/DESIGN.md §3): the Delaunay triangulation of the
//! particle centres (capillary neighbours, with optional screening) and a
//! cell list (short-range pairs: contact, van der Waals, lubrication).
//!
//! This module answers "which pairs" only; `forces/` answers "what force".
//!
//! - [`delaunay`]: spade's Delaunay triangulation, periodic by ghost copies,
//!   every edge and triangle of the periodic tiling counted once.
//! - [`capillary_edges`]: the Delaunay edges that carry a capillary force,
//!   after [`Screening`].
//! - [`pairs_within`] / [`CellList`]: all pairs closer than a cut-off, O(N).
//!
//! ## Screening rule (docs/DESIGN.md §3, §14, §15)
//!
//! The paper screens the lateral capillary interaction of two neighbours
//! "by a ratio, which is dependent on the fraction of neighbouring particles
//! that are within direct line of sight" (after Uzi, Ostrovski & Levy, whose
//! exact criterion cannot be recovered). [`Screening::LineOfSight`] (the
//! default, chosen by `capfilm study screening`) weights every candidate
//! pair by the unobstructed fraction of the band between the two contact
//! lines ([`line_of_sight`]). [`Screening::Gabriel`] (the earlier stand-in)
//! keeps a Delaunay edge (i, j) only if no third particle lies in the closed
//! disk whose diameter is the segment ij (the Gabriel graph).
//! [`Screening::None`] keeps every candidate pair. The candidate pairs are
//! the Delaunay edges, or with `capillary.neighbors = "cutoff" | "all"`
//! every pair within a cut-off ([`rebuild::Candidates`]).

mod cells;
mod delaunay;
mod flips;
pub mod line_of_sight;
pub mod pairlist;
pub mod rebuild;
mod screening;
#[cfg(test)]
mod tests_line_of_sight;

#[cfg(test)]
mod tests_cells;
#[cfg(test)]
mod tests_delaunay;

pub use cells::{pairs_within, CellList};
pub use delaunay::{
    delaunay, delaunay_with_info, delaunay_with_shifts, DelaunayInfo, TriangleShifts,
};
pub use flips::FlipMesh;
pub use screening::{capillary_edges, Screening};

/// A Delaunay triangulation of particle centres, as flat sorted index lists
/// (docs/DESIGN.md §3).
///
/// - `edges`: every Delaunay neighbour pair once, `[i, j]` with `i < j`,
///   sorted lexicographically (flat and sorted for locality in force loops).
/// - `triangles`: every triangle of the (periodic) tiling once, counter-
///   clockwise, rotated so that the smallest particle index comes first;
///   sorted lexicographically.
///
/// With a periodic box the tiling lives on the torus: for N points in
/// general position there are exactly 2N triangles and 3N edges (Euler
/// characteristic 0: V − E + F = 0 with 3F = 2E). For very small N (box
/// side of only a few spacings) the tiling may contain an edge from a
/// particle to its own image, or two edges joining different images of the
/// same pair; `edges` keeps each pair once and drops self-edges, `triangles`
/// keeps them all (a triple may then repeat or repeat an index), and
/// [`DelaunayInfo`] reports the exact tiling counts. Pair vectors are meant
/// to be taken by the minimum image (`SimBox::delta`);
/// [`DelaunayInfo::is_simplicial`] says whether that is exact.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Triangulation {
    /// Neighbour pairs `[i, j]`, `i < j`, sorted, each once.
    pub edges: Vec<[u32; 2]>,
    /// Triangles `[a, b, c]`, counter-clockwise, `a` the smallest index.
    pub triangles: Vec<[u32; 3]>,
}

impl Triangulation {
    /// Index of edge `[i, j]` (either order) in `edges`, by binary search.
    pub fn edge_index(&self, i: u32, j: u32) -> Option<usize> {
        let key = if i < j { [i, j] } else { [j, i] };
        self.edges.binary_search(&key).ok()
    }
}
