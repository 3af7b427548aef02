//! capfilm: nanoparticles partially immersed in a thin liquid film,
//! self-assembling under the lateral capillary force (DEM after Doran,
//! Dastoor, Sciffer & Moreno-Atanasio), with the verification that proves
//! its numbers.
//!
//! Data flows scene → system → solver → observers → outputs.

pub mod dynamics;
pub mod error;
pub mod forces;
pub mod init;
pub mod neighbors;
pub mod scene;
pub mod setup;
pub mod solvers;
pub mod system;

pub use error::{Error, Result};
