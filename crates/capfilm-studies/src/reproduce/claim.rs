//! One claim of the paper checked ([`Claim`]) and the verdict words, shared
//! by the claims on the time series (`claims`) and on the final structures
//! (`structure_claims`).

use serde::Serialize;

/// One claim and its verdict.
#[derive(Clone, Debug, Serialize)]
pub struct Claim {
    pub id: String,
    pub paper: String,
    pub ours: String,
    pub criterion: String,
    pub verdict: String,
}

/// Verdict words.
pub const REPRODUCED: &str = "reproduced";
pub const PARTLY: &str = "partly";
pub const NOT: &str = "not reproduced";
pub const NOT_RUN: &str = "not run";

pub(super) fn verdict(all: bool, some: bool) -> String {
    if all {
        REPRODUCED
    } else if some {
        PARTLY
    } else {
        NOT
    }
    .into()
}
