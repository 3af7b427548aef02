//! When and how the frozen pair list is rebuilt (docs/DESIGN.md §3).
//!
//! Two lists with two triggers, both checked between steps only:
//! - the capillary pairs (periodic Delaunay of the centres, screened) are
//!   rebuilt when some particle has moved more than `threshold`
//!   (`neighbors.displacement_fraction` × the smallest radius) since the last
//!   triangulation. The Delaunay edge set can change with any motion, so
//!   this is an approximation whose effect `capfilm study timestep`
//!   measures (against `every-step`);
//! - the short-range pairs (contact, vdW, lubrication; cell list) are all
//!   pairs within their range plus a skin s (`neighbors.skin_fraction` × the
//!   smallest radius), rebuilt when the two largest displacements since
//!   their last build sum to more than s. Two particles approach by at most
//!   |Δx_i| + |Δx_j| ≤ s between builds, so no pair within range is ever
//!   missing: the list is exact (the Verlet-list argument, with the sharper
//!   two-largest-displacements trigger instead of 2 max |Δx|). Checked at
//!   every step of a run against a fresh `pairs_within` by the performance
//!   study (`capfilm study performance`, part (e)).
//! - a re-triangulation first tries to repair the previous triangulation by
//!   edge flips (`flips.rs`, exact Delaunay again, ~5× cheaper than spade at
//!   N = 2000) and triangulates afresh with spade when that fails (a
//!   triangle inverted) or after `reset`.
//!
//! A fresh triangulation costs ~39 M instructions at N = 2000 (spade), a
//! flip repair ~8 M, the cell list ~3 M, so the two lists are not tied
//! together. Policy `every-step` rebuilds both
//! before each step.

use super::line_of_sight::occluder_reach;
use super::line_of_sight::Occluders;
use super::pairlist::{sort_pairs, PairList, CAPILLARY};
use super::{
    capillary_edges, delaunay_with_shifts, pairs_within, CellList, FlipMesh, Screening,
    Triangulation,
};
use crate::error::Result;
use crate::scene::RebuildPolicy;
use crate::system::{Particles, SimBox};

/// What the rebuilder needs to know of the force field: which lists exist
/// and how far the short-range forces reach (filled by
/// `ForceField::pair_ranges`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairRanges {
    /// The capillary force is on (a triangulation is needed).
    pub capillary: bool,
    /// Some short-range force (contact, vdW, lubrication) is on.
    pub short_range: bool,
    /// Reach of the short-range forces in surface gap, for the largest
    /// reduced radius of the scene, m (`ForceField::short_range_gap`).
    pub short_gap: f64,
    /// The capillary candidate pairs.
    pub candidates: Candidates,
    /// The largest line-of-sight occluder radius, max_k Q_k (the capillary
    /// charge R_k sin φ_k), m; 0 without a capillary force.
    pub occluder_radius: f64,
}

/// The capillary candidate pairs (`capillary.neighbors`, docs/DESIGN.md §15).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Candidates {
    /// The Delaunay edges (screened by the rule).
    #[default]
    Delaunay,
    /// Every pair with centre distance below `reach` (m) by a cell list;
    /// pairs farther than `jacobian_reach` at the build (and not
    /// short-range) are flagged [`JACOBIAN_SKIP`](super::pairlist::JACOBIAN_SKIP).
    Cutoff { reach: f64, jacobian_reach: f64 },
}

/// Rebuild policy and bookkeeping.
#[derive(Clone, Debug)]
pub struct Rebuilder {
    pub policy: RebuildPolicy,
    /// Which lists to build and the short-range reach (fixed for a run).
    pub ranges: PairRanges,
    /// Displacement that triggers a new triangulation, m.
    pub threshold: f64,
    /// Skin of the short-range list, m (rebuilt at half of it).
    pub skin: f64,
    /// The short-range list is rebuilt when the two largest displacements
    /// since its build exceed this fraction of the skin: 1 (the skin
    /// argument's limit) by default; a solver whose one step moves particles
    /// far takes a smaller one, so that each step starts with room for its
    /// motion (`solvers::multirate::SHORT_TRIGGER`; docs/DESIGN.md §17, "Stop 27").
    pub short_trigger: f64,
    pub screening: Screening,
    ref_tri: Vec<[f64; 2]>,
    ref_short: Vec<[f64; 2]>,
    cap: Vec<[u32; 2]>,
    /// Cut-off candidates beyond the Jacobian reach at the build.
    cap_far: Vec<[u32; 2]>,
    /// Line-of-sight: candidate occluders of each pair of `cap`.
    cap_occ: Option<Occluders>,
    short: Vec<[u32; 2]>,
    /// Triangulations so far.
    pub builds: u64,
    /// Of those, how many were repairs of the previous one by edge flips
    /// (the rest are fresh spade triangulations).
    pub flip_builds: u64,
    /// The previous triangulation as a flip mesh (periodic, simplicial).
    mesh: Option<FlipMesh>,
    /// Short-range list builds so far.
    pub short_builds: u64,
}

/// Whether the two largest displacements since `reference` sum to more than
/// `skin`: any pair has then possibly approached by more than the skin. (Two
/// particles approach by at most |Δx_i| + |Δx_j| ≤ the sum of the two
/// largest displacements, so below it the list stays exact; with one fast
/// particle it waits up to twice as long as the max-displacement test.)
fn two_largest_exceed(x: &[[f64; 2]], reference: &[[f64; 2]], skin: f64) -> bool {
    if reference.len() != x.len() {
        return true;
    }
    let mut m = [0.0f64; 2];
    for (a, b) in x.iter().zip(reference) {
        let dx = a[0] - b[0];
        let dy = a[1] - b[1];
        let d2 = dx * dx + dy * dy;
        // NaN positions count as moved
        if d2.is_nan() {
            return true;
        }
        keep_two_largest(&mut m, d2);
    }
    m[0].sqrt() + m[1].sqrt() > skin
}

/// The validity condition of a short-range list with a skin, checked pair
/// by pair where the skin argument no longer decides: the positions the list
/// was built at, its skin, the forces' reach and the list itself. It holds at
/// `x` while no pair outside the list has come within the reach on the
/// straight path from the build positions to `x` (docs/DESIGN.md §17, "Stop
/// 28").
#[derive(Clone, Debug, PartialEq)]
pub struct ListGuard {
    pub reference: Vec<[f64; 2]>,
    pub skin: f64,
    /// Reach of the short-range forces in surface gap, m
    /// (`PairRanges::short_gap`).
    pub gap: f64,
    pub radius: Vec<f64>,
    /// The list's pairs i < j, sorted (`pairs_within` at the build).
    pub pairs: Vec<[u32; 2]>,
    pub bbox: SimBox,
}

impl ListGuard {
    /// Whether the list is still exact at positions `x`, and on the straight
    /// path to them. While the two largest displacements since the build sum
    /// to at most the skin, no pair can have approached by more than it (the
    /// rebuild trigger's test, [`two_largest_exceed`]). Past that, a pair
    /// missing from the list was at least the skin farther than the reach
    /// at the build, so one of its two particles moved more than half the
    /// skin: each such particle is tested against every particle j with
    /// d_i + d_j above the skin, by the closest approach of their relative
    /// motion from the build to `x` (minimum image at the build).
    pub fn holds(&self, x: &[[f64; 2]]) -> bool {
        let n = x.len();
        if !two_largest_exceed(x, &self.reference, self.skin) {
            return true;
        }
        if self.reference.len() != n || self.radius.len() != n {
            return false;
        }
        let moved = |i: usize| {
            [
                x[i][0] - self.reference[i][0],
                x[i][1] - self.reference[i][1],
            ]
        };
        let dist = |i: usize| {
            let d = moved(i);
            (d[0] * d[0] + d[1] * d[1]).sqrt()
        };
        let d: Vec<f64> = (0..n).map(dist).collect();
        if d.iter().any(|v| !v.is_finite()) {
            return false;
        }
        let half = 0.5 * self.skin;
        for i in (0..n).filter(|&i| d[i] > half) {
            let mi = moved(i);
            for j in 0..n {
                // a pair of two fast particles is tested once, from the lower
                if j == i || (d[j] > half && j < i) || d[i] + d[j] <= self.skin {
                    continue;
                }
                let reach = self.radius[i] + self.radius[j] + self.gap;
                let a = self.bbox.delta(self.reference[i], self.reference[j]);
                let a_len = (a[0] * a[0] + a[1] * a[1]).sqrt();
                if a_len - d[i] - d[j] >= reach {
                    continue;
                }
                let key = if i < j {
                    [i as u32, j as u32]
                } else {
                    [j as u32, i as u32]
                };
                if self.pairs.binary_search(&key).is_ok() {
                    continue;
                }
                // closest approach of a + t b, t in [0, 1]
                let mj = moved(j);
                let b = [mj[0] - mi[0], mj[1] - mi[1]];
                let bb = b[0] * b[0] + b[1] * b[1];
                let t = if bb > 0.0 {
                    (-(a[0] * b[0] + a[1] * b[1]) / bb).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let c = [a[0] + t * b[0], a[1] + t * b[1]];
                if c[0] * c[0] + c[1] * c[1] < reach * reach {
                    return false;
                }
            }
        }
        true
    }
}

/// `m` = the two largest of `m[0] ≥ m[1]` and `d2` (in that order).
#[inline(always)]
fn keep_two_largest(m: &mut [f64; 2], d2: f64) {
    if d2 > m[1] {
        if d2 > m[0] {
            m[1] = m[0];
            m[0] = d2;
        } else {
            m[1] = d2;
        }
    }
}

/// Every pair i < j with centre distance < `reach` (cell list, minimum
/// image), sorted; and, sorted, those of them farther than `far`.
fn pairs_closer_than(
    x: &[[f64; 2]],
    bbox: &SimBox,
    reach: f64,
    far: f64,
) -> (Vec<[u32; 2]>, Vec<[u32; 2]>) {
    let cl = CellList::new(x, bbox, reach);
    let (mut all, mut beyond) = (Vec::new(), Vec::new());
    let far2 = far * far;
    cl.for_each_pair(|i, j, _, r2| {
        all.push([i, j]);
        if r2 > far2 {
            beyond.push([i, j]);
        }
    });
    (sort_pairs(&all), sort_pairs(&beyond))
}

fn moved_more_than(x: &[[f64; 2]], reference: &[[f64; 2]], d: f64) -> bool {
    if reference.len() != x.len() {
        return true;
    }
    let d2 = d * d;
    x.iter().zip(reference).any(|(a, b)| {
        let dx = a[0] - b[0];
        let dy = a[1] - b[1];
        dx * dx + dy * dy > d2
    })
}

impl Rebuilder {
    pub fn new(
        policy: RebuildPolicy,
        threshold: f64,
        skin: f64,
        screening: Screening,
        ranges: PairRanges,
    ) -> Self {
        Rebuilder {
            policy,
            ranges,
            threshold,
            skin,
            short_trigger: 1.0,
            screening,
            ref_tri: Vec::new(),
            ref_short: Vec::new(),
            cap: Vec::new(),
            cap_far: Vec::new(),
            cap_occ: None,
            short: Vec::new(),
            builds: 0,
            flip_builds: 0,
            mesh: None,
            short_builds: 0,
        }
    }

    fn tri_stale(&self, x: &[[f64; 2]]) -> bool {
        self.policy == RebuildPolicy::EveryStep || moved_more_than(x, &self.ref_tri, self.threshold)
    }

    fn short_stale(&self, x: &[[f64; 2]]) -> bool {
        self.policy == RebuildPolicy::EveryStep
            || two_largest_exceed(x, &self.ref_short, self.short_trigger * self.skin)
    }

    /// Set `guard` to the short-range list's validity condition
    /// ([`ListGuard`]), reusing its buffer (a multirate run rebuilds the
    /// list before every macro step); `None` when there is no short-range
    /// list or the policy rebuilds it every step (no skin).
    pub fn update_guard(&self, guard: &mut Option<ListGuard>, p: &Particles, bbox: &SimBox) {
        if !self.ranges.short_range
            || self.policy == RebuildPolicy::EveryStep
            || self.ref_short.is_empty()
        {
            *guard = None;
            return;
        }
        let g = guard.get_or_insert_with(|| ListGuard {
            reference: Vec::new(),
            skin: self.skin,
            gap: self.ranges.short_gap,
            radius: Vec::new(),
            pairs: Vec::new(),
            bbox: *bbox,
        });
        g.reference.clone_from(&self.ref_short);
        g.skin = self.skin;
        g.gap = self.ranges.short_gap;
        g.radius.clone_from(&p.radius);
        g.pairs.clone_from(&self.short);
        g.bbox = *bbox;
    }

    /// Whether the pair list must be rebuilt before the next step:
    /// `tri_stale(x) || short_stale(x)`, in one pass over the positions.
    pub fn needs_rebuild(&self, x: &[[f64; 2]]) -> bool {
        if self.policy == RebuildPolicy::EveryStep
            || self.ref_tri.len() != x.len()
            || self.ref_short.len() != x.len()
        {
            return self.tri_stale(x) || self.short_stale(x);
        }
        let d2 = self.threshold * self.threshold;
        let mut m = [0.0f64; 2];
        for ((a, t), s) in x.iter().zip(&self.ref_tri).zip(&self.ref_short) {
            let (tx, ty) = (a[0] - t[0], a[1] - t[1]);
            let (sx, sy) = (a[0] - s[0], a[1] - s[1]);
            let (dt2, ds2) = (tx * tx + ty * ty, sx * sx + sy * sy);
            // moved_more_than's test, and two_largest_exceed's NaN rule
            if dt2 > d2 || ds2.is_nan() {
                return true;
            }
            keep_two_largest(&mut m, ds2);
        }
        m[0].sqrt() + m[1].sqrt() > self.short_trigger * self.skin
    }

    /// Rebuild the stale parts (both after `reset`) at positions `x` (state
    /// positions, unwrapped) and return the merged pair list.
    pub fn build(&mut self, x: &[[f64; 2]], p: &Particles, bbox: &SimBox) -> Result<PairList> {
        let ranges = self.ranges;
        let n = x.len();
        if self.tri_stale(x) {
            self.cap_far.clear();
            self.cap = if !ranges.capillary {
                Vec::new()
            } else if let Candidates::Cutoff {
                reach,
                jacobian_reach,
            } = ranges.candidates
            {
                // every pair that can come within `reach` before the next
                // build: each particle moves less than the threshold d
                let (cap, far) =
                    pairs_closer_than(x, bbox, reach + 2.0 * self.threshold, jacobian_reach);
                self.cap_far = far;
                cap
            } else {
                // the repaired mesh's triangles are sorted out only for the
                // screening that reads them (Gabriel); the other rules take
                // the edges as they are
                let screening = self.screening;
                let from = &self.ref_tri;
                let repaired = self.mesh.as_mut().and_then(|m| {
                    m.repair_along(from, x, bbox).map(|_| match screening {
                        Screening::Gabriel => {
                            capillary_edges(&m.triangulation(), x, bbox, screening)
                        }
                        Screening::None | Screening::LineOfSight => m.edges(),
                    })
                });
                match repaired {
                    Some(edges) => {
                        self.flip_builds += 1;
                        edges
                    }
                    None => {
                        // the mesh with each vertex's image shift, so that
                        // it also holds where an edge is not the minimum
                        // image (voids of half a box, docs/DESIGN.md §17,
                        // "Stop 29")
                        let (t, _, shifts) = delaunay_with_shifts(x, bbox)?;
                        self.mesh = FlipMesh::new(&t, &shifts, x, bbox);
                        capillary_edges(&t, x, bbox, screening)
                    }
                }
            };
            // Line-of-sight: occluders within 2 Q_max + 2 d of each segment
            // (complete until the next triangulation, line_of_sight.rs).
            self.cap_occ = (self.screening == Screening::LineOfSight).then(|| {
                let reach = occluder_reach(ranges.occluder_radius, self.threshold);
                Occluders::build_all(x, bbox, &self.cap, reach)
            });
            self.ref_tri.clear();
            self.ref_tri.extend_from_slice(x);
            self.builds += 1;
        }
        if self.short_stale(x) {
            self.short = if ranges.short_range {
                let skin = if self.policy == RebuildPolicy::EveryStep {
                    0.0
                } else {
                    self.skin
                };
                pairs_within(x, &p.radius, bbox, ranges.short_gap + skin)
            } else {
                Vec::new()
            };
            self.ref_short.clear();
            self.ref_short.extend_from_slice(x);
            self.short_builds += 1;
        }
        let mut pl = PairList::from_sets(n, &self.cap, &self.short);
        pl.skip_in_jacobian(&self.cap_far);
        if let Some(o) = &self.cap_occ {
            pl.occluders = Some(o.remap(&pl.flags, CAPILLARY));
        }
        Ok(pl)
    }

    /// The Delaunay triangulation of `x` by flips from a copy of the last
    /// triangulation's mesh (the lists and the mesh are untouched), or
    /// `None` without a mesh (open box, before the first build) or when the
    /// repair gives up. It equals `delaunay(x, bbox)` except where four
    /// centres are cocircular within a relative 1e-10 (flips.rs), at a
    /// fraction of spade's cost: the structure measures at each output use
    /// it (`run::observe`; test `observed_triangulation_equals_spades`).
    pub fn triangulation_at(&self, x: &[[f64; 2]], bbox: &SimBox) -> Option<Triangulation> {
        self.mesh_snapshot()?.triangulation_at(x, bbox)
    }

    /// A copy of the last triangulation's mesh and its positions, for
    /// [`MeshSnapshot::triangulation_at`] elsewhere (an output's analysis on
    /// the helper thread, `run::record`); `None` without a mesh.
    pub fn mesh_snapshot(&self) -> Option<MeshSnapshot> {
        Some(MeshSnapshot {
            mesh: self.mesh.clone()?,
            from: self.ref_tri.clone(),
        })
    }

    /// Forget the reference positions and the flip mesh: the next build
    /// redoes both lists from scratch (a fresh triangulation), so that a
    /// resumed run and the uninterrupted one continue from the same lists.
    pub fn reset(&mut self) {
        self.ref_tri.clear();
        self.ref_short.clear();
        self.mesh = None;
    }
}

/// The last triangulation's flip mesh and the positions it was made at
/// ([`Rebuilder::mesh_snapshot`]).
#[derive(Clone, Debug)]
pub struct MeshSnapshot {
    mesh: FlipMesh,
    from: Vec<[f64; 2]>,
}

impl MeshSnapshot {
    /// [`Rebuilder::triangulation_at`] from this copy (consumed: the repair
    /// works on it).
    pub fn triangulation_at(mut self, x: &[[f64; 2]], bbox: &SimBox) -> Option<Triangulation> {
        self.mesh.repair_along(&self.from, x, bbox)?;
        Some(self.mesh.triangulation())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64;

    /// A guard for particles of radius 1 at `reference`, reach 0.5 in gap,
    /// skin 1 (the list as `Rebuilder::build` makes it).
    fn guard_at(reference: Vec<[f64; 2]>) -> ListGuard {
        let bbox = SimBox::new(100.0, crate::system::Boundary::Periodic);
        let radius = vec![1.0; reference.len()];
        let pairs = pairs_within(&reference, &radius, &bbox, 0.5 + 1.0);
        ListGuard {
            reference,
            skin: 1.0,
            gap: 0.5,
            radius,
            pairs,
            bbox,
        }
    }

    /// Within the skin argument the guard holds; past it, it holds exactly
    /// while no pair outside the list came within the reach: not for two
    /// particles that closed a gap of 1.6 (outside the list: > 0.5 + 1) to
    /// 0.4, nor for one that passed through another's reach on its way,
    /// but for one fast particle that met nobody and for a listed pair
    /// that closed in; and not at NaN.
    #[test]
    fn the_guard_holds_while_no_pair_outside_the_list_came_in_range() {
        let g = guard_at(vec![
            [0.0, 0.0],
            [3.6, 0.0],
            [50.0, 50.0],
            [10.0, 0.0],
            [12.5, 0.0],
            [20.0, -3.0],
            [20.0, 3.0],
        ]);
        assert_eq!(g.pairs, vec![[3, 4]]);
        let at = |moves: &[(usize, [f64; 2])]| {
            let mut x = g.reference.clone();
            for &(i, d) in moves {
                x[i] = [x[i][0] + d[0], x[i][1] + d[1]];
            }
            g.holds(&x)
        };
        assert!(at(&[(0, [0.5, 0.0]), (1, [-0.5, 0.0])]));
        // gap 1.6 → 0.4: in range, not listed
        assert!(!at(&[(0, [0.6, 0.0]), (1, [-0.6, 0.0])]));
        // gap 1.6 → 0.8 (0.5 + 0.3): past the skin argument, out of range
        assert!(at(&[(0, [0.6, 0.0]), (1, [-0.2, 0.0])]));
        // one particle moves three skins and meets nobody
        assert!(at(&[(2, [3.0, 0.0]), (0, [0.0, -0.9])]));
        // the listed pair closes in
        assert!(at(&[(3, [0.9, 0.0]), (4, [-0.9, 0.0])]));
        // particle 5 passes through particle 6 and ends out of its range
        assert!(!at(&[(5, [0.0, 12.0])]));
        assert!(at(&[(5, [0.0, -12.0])]));
        assert!(!at(&[(0, [f64::NAN, 0.0])]));
    }

    /// Against brute force on random motions: wherever a pair in range is
    /// missing from the list, the guard fails; and it holds in cases the
    /// skin argument alone would reject.
    #[test]
    fn the_guard_fails_wherever_a_pair_in_range_is_missing() {
        let mut rng = Pcg64::seed_from_u64(11);
        let (mut missing, mut past_skin_held) = (0, 0);
        for round in 0..300 {
            let reference: Vec<[f64; 2]> = (0..60)
                .map(|_| [rng.random::<f64>() * 30.0, rng.random::<f64>() * 30.0])
                .collect();
            let g = guard_at(reference);
            let s = 0.4 + 0.2 * (round % 8) as f64;
            let x: Vec<[f64; 2]> = g
                .reference
                .iter()
                .map(|p| {
                    let e = [rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5];
                    [p[0] + s * e[0], p[1] + s * e[1]]
                })
                .collect();
            let now = pairs_within(&x, &g.radius, &g.bbox, g.gap);
            let any_missing = now.iter().any(|q| g.pairs.binary_search(q).is_err());
            let holds = g.holds(&x);
            if any_missing {
                missing += 1;
                assert!(!holds, "round {round}");
            } else if holds && two_largest_exceed(&x, &g.reference, g.skin) {
                past_skin_held += 1;
            }
        }
        assert!(
            missing > 10 && past_skin_held > 10,
            "{missing} {past_skin_held}"
        );
    }

    #[test]
    fn one_pass_trigger_equals_the_two_tests() {
        let mut rng = Pcg64::seed_from_u64(7);
        let mut rb = Rebuilder::new(
            RebuildPolicy::Displacement,
            1.0e-9,
            2.0e-9,
            Screening::None,
            PairRanges::default(),
        );
        let n = 200;
        let mut decided = [0usize; 2];
        for round in 0..400 {
            let base: Vec<[f64; 2]> = (0..n)
                .map(|_| [rng.random::<f64>() * 1e-6, rng.random::<f64>() * 1e-6])
                .collect();
            let shift = |rng: &mut Pcg64, s: f64| -> Vec<[f64; 2]> {
                base.iter()
                    .map(|p| {
                        let e = [rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5];
                        [p[0] + s * e[0], p[1] + s * e[1]]
                    })
                    .collect()
            };
            rb.ref_tri = shift(&mut rng, 0.4e-9);
            rb.ref_short = shift(&mut rng, 0.4e-9);
            let mut x = shift(&mut rng, 0.5e-9 * (round % 5) as f64);
            match round % 7 {
                0 => x[round % n][0] += 3.0e-9,
                1 => x[round % n][1] = f64::NAN,
                2 => rb.ref_tri[round % n][0] = f64::NAN,
                _ => {}
            }
            let two = rb.tri_stale(&x) || rb.short_stale(&x);
            assert_eq!(rb.needs_rebuild(&x), two, "round {round}");
            decided[usize::from(two)] += 1;
        }
        // both answers occur
        assert!(decided[0] > 20 && decided[1] > 20, "{decided:?}");
    }
}
