//! capfilm: nanoparticles partially immersed in a thin liquid film,
//! self-assembling under the lateral capillary force (DEM after Doran,
//! Dastoor, Sciffer & Moreno-Atanasio), with the verification that proves
//! its numbers.
//!
//! Data flows scene → system → solver → observers → outputs.

// Numerical kernels index several arrays with one loop variable on purpose.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod dynamics;
pub mod ensemble;
pub mod error;
pub mod forces;
pub mod helper;
pub mod init;
pub mod neighbors;
pub mod output;
pub mod run;
pub mod scene;
pub mod setup;
pub mod simulation;
pub mod solvers;
pub mod sweep;
pub mod system;
pub mod verify;

pub use error::{Error, Result};
