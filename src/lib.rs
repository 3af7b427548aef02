//! capfilm: nanoparticles partially immersed in a thin liquid film,
//! self-assembling under the lateral capillary force (DEM after Doran,
//! Dastoor, Sciffer & Moreno-Atanasio), with the verification that proves
//! its numbers.
//!
//! Data flows scene → system → solver → observers → outputs.

pub mod analysis;
pub mod error;
pub mod neighbors;
pub mod system;

pub use error::{Error, Result};
