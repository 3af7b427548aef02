//! Verification against analytic and independent references
//! (`capfilm verify two-particle`, docs/docs/DESIGN.md §4 and §10): the
//! two-particle approach against the closed-form 1/L contact time, the K1
//! quadrature and a stiff reference cross-checked with `ode_solvers`, and
//! the reference trajectories of `data/reference/two_particle` (cases A–E).
//!
//! The studies build on these; the core does not depend on the studies.

pub mod cases;
pub mod quadrature;
pub mod two_particle;
