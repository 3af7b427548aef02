//! LAMMPS as an anchor (issue 16, part 1): the paper scene written as a
//! LAMMPS run from capfilm's own constants and initial positions, so both
//! codes integrate the same scene (N, radii, box, Δt, temperature, drag).
//!
//! What LAMMPS runs: 2D, `units si`, `atom_style atomic`, one atom type of
//! the scene's mass; `pair_style table linear` with a table that capfilm
//! writes ([`AnchorScene::write_table`]): the capillary 1/L attraction
//! F = −C/r, C = 2πγ Q², cut at 2 µm, plus the contact spring
//! k (2R − r) in overlap; `fix brownian` (overdamped: dr = F/ζ dt +
//! sqrt(2 k_B T/ζ) dW, Gaussian variates) with ζ = 6πμR.
//!
//! What `fix brownian` with that table leaves out, and capfilm computes:
//! inertia (capfilm's paper scheme is inertial velocity Verlet), the
//! lubrication force and the contact dashpot (capfilm's pairwise damping
//! split), van der Waals, and the Delaunay screening of the capillary
//! neighbours (capfilm sums 1/L over the screened Delaunay edges, ~3 per
//! particle, LAMMPS over all pairs within 2 µm, ~20 per particle at
//! coverage 0.05). So LAMMPS does more pair work per step and capfilm more
//! physics; the side-by-side compares the cost of one step of each code's
//! way to run this scene, not the same arithmetic.
//!
//! ## The table and its interpolation error
//!
//! `pair_style table linear N` with a file in `RSQ` form of the same N
//! points between r_lo and the cut-off uses the file's values at its nodes
//! (no spline resampling) and interpolates F/r linearly in r² between them.
//! r_lo and N are chosen so that the spring's onset r = 2R is a node (at the
//! paper's R = 100 nm: r_lo = 0.2 R, N = 19999, a bin width of 2e-16 m² in
//! r², 0.5 nm in r at contact), so F/r is smooth in every bin and the linear
//! interpolation error is at most h²/8 · max|d²(F/r)/d(r²)²| · r over the bin
//! (h the bin width in r²); [`AnchorScene::table_force_interpolated`]
//! evaluates it exactly as LAMMPS does, and the force check compares
//! LAMMPS against that and against capfilm's laws with the stated bound.

pub mod anchor;
pub mod installation;
pub mod result;
pub mod side_by_side;

pub use anchor::{AnchorScene, CUTOFF_M, TABLE_KEYWORD};
pub use installation::{lammps_home, Lammps, INSTALL_HINT, LAMMPS_WHEEL};
