//! When and how the frozen pair list is rebuilt (DESIGN §3).
//!
//! A build triangulates the centres (periodic Delaunay, screened → capillary
//! pairs) and collects the short-range pairs within their range plus a skin
//! (cell list). Policy `displacement` rebuilds when some particle has moved
//! more than `threshold` since the last build; the skin is 2·threshold, so
//! the short-range list is exact between builds (two particles approach by at
//! most 2·threshold, the classic Verlet-list argument). The Delaunay edge set
//! can change with any motion; how much the delayed rebuild matters is
//! measured by `capfilm study timestep` (rebuild policy row) and
//! `capfilm study performance`. Policy `every-step` rebuilds before each step.

use super::pairlist::PairList;
use super::{capillary_edges, delaunay, pairs_within, Screening};
use crate::error::Result;
use crate::forces::ForceField;
use crate::scene::RebuildPolicy;
use crate::system::{Particles, SimBox};

/// Rebuild policy and bookkeeping.
#[derive(Clone, Debug)]
pub struct Rebuilder {
    pub policy: RebuildPolicy,
    /// Displacement that triggers a rebuild, m.
    pub threshold: f64,
    pub screening: Screening,
    /// Positions at the last build.
    reference: Vec<[f64; 2]>,
    /// Number of builds so far.
    pub builds: u64,
}

impl Rebuilder {
    pub fn new(policy: RebuildPolicy, threshold: f64, screening: Screening) -> Self {
        Rebuilder {
            policy,
            threshold,
            screening,
            reference: Vec::new(),
            builds: 0,
        }
    }

    /// Skin added to the short-range cut-off.
    pub fn skin(&self) -> f64 {
        match self.policy {
            RebuildPolicy::Displacement => 2.0 * self.threshold,
            RebuildPolicy::EveryStep => 0.0,
        }
    }

    /// Whether the pair list must be rebuilt before the next step.
    pub fn needs_rebuild(&self, x: &[[f64; 2]]) -> bool {
        if self.policy == RebuildPolicy::EveryStep || self.reference.len() != x.len() {
            return true;
        }
        let t2 = self.threshold * self.threshold;
        x.iter().zip(&self.reference).any(|(a, b)| {
            let dx = a[0] - b[0];
            let dy = a[1] - b[1];
            dx * dx + dy * dy > t2
        })
    }

    /// Build the pair list at positions `x` (state positions, unwrapped).
    pub fn build(
        &mut self,
        x: &[[f64; 2]],
        p: &Particles,
        bbox: &SimBox,
        ff: &ForceField,
    ) -> Result<PairList> {
        let n = x.len();
        let cap = if ff.capillary.is_some() {
            let tri = delaunay(x, bbox)?;
            capillary_edges(&tri, x, bbox, self.screening)
        } else {
            Vec::new()
        };
        let short = if ff.has_short_range() {
            let r_red_max = 0.5 * p.max_radius();
            pairs_within(
                x,
                &p.radius,
                bbox,
                ff.short_range_gap(r_red_max) + self.skin(),
            )
        } else {
            Vec::new()
        };
        self.reference.clear();
        self.reference.extend_from_slice(x);
        self.builds += 1;
        Ok(PairList::from_sets(n, &cap, &short))
    }

    /// Forget the reference positions (forces a rebuild).
    pub fn reset(&mut self) {
        self.reference.clear();
    }
}
