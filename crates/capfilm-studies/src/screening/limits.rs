//! The screening study's thresholds and protocol, fixed before the runs
//! (issue 12; docs/DESIGN.md §15). Used by the study, passed to its report
//! and imported by the tests.

use serde::Serialize;

/// "IOF close to 1": the ensemble-mean IOF at least this.
pub const IOF_THRESHOLD: f64 = 0.8;
/// ... and the ensemble-mean NBL at most this.
pub const NBL_THRESHOLD: f64 = 0.2;
/// "Within the paper's time": the thresholds met by this time, s.
pub const PAPER_TIME_S: f64 = 1e-5;
/// Seeds per rule.
pub const SEEDS: usize = 4;
/// End time of the decision runs, s.
pub const T_END_S: f64 = 1e-4;
/// Chains: particles with exactly this many bonds ...
pub const CHAIN_BONDS: u32 = 2;
/// ... in clusters of at least this many particles.
pub const CHAIN_MIN_CLUSTER: usize = 3;
/// Bond tolerance ε of the chain measure (the analysis default, docs/DESIGN.md §5).
pub const BOND_TOLERANCE: f64 = 0.05;
/// Data support (criterion 1 of the default): when no rule meets the
/// thresholds, a rule is supported if its final mean IOF is within this
/// many standard errors of the best completed rule's.
pub const SUPPORT_SE: f64 = 2.0;
/// A film has collapsed when some contact overlaps by more than this
/// fraction of the smaller radius (the paper's k = 1 N/m spring compresses
/// contacts by ≈ 6 nm = 0.06 R in the screened rules): the particles pile
/// into each other and the structure measures lose their meaning. A
/// collapsed rule is not supported (docs/DESIGN.md §15, criterion 1).
pub const COLLAPSE_OVERLAP: f64 = 0.5;
/// `--quick`: particles, seeds and end time.
pub const QUICK_PARTICLES: usize = 200;
pub const QUICK_SEEDS: usize = 2;
pub const QUICK_T_END_S: f64 = 2e-6;

/// The limits as the report shows them.
#[derive(Clone, Debug, Serialize)]
pub struct Limits {
    pub iof_threshold: f64,
    pub nbl_threshold: f64,
    pub paper_time_s: f64,
    pub chain_bonds: u32,
    pub chain_min_cluster: usize,
    pub bond_tolerance: f64,
    pub support_se: f64,
    pub collapse_overlap: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            iof_threshold: IOF_THRESHOLD,
            nbl_threshold: NBL_THRESHOLD,
            paper_time_s: PAPER_TIME_S,
            chain_bonds: CHAIN_BONDS,
            chain_min_cluster: CHAIN_MIN_CLUSTER,
            bond_tolerance: BOND_TOLERANCE,
            support_se: SUPPORT_SE,
            collapse_overlap: COLLAPSE_OVERLAP,
        }
    }
}
