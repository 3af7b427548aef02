//! What `capfilm reproduce` is asked to do ([`ReproduceOptions`]): its
//! check and the systems it selects.

use capfilm::error::{Error, Result};
use capfilm::scene::systems::{SystemDef, SYSTEMS};
use std::path::PathBuf;

/// What `capfilm reproduce` is asked to do.
#[derive(Clone, Debug)]
pub struct ReproduceOptions {
    /// Figures to make (1–4); empty = all.
    pub figures: Vec<u8>,
    /// Systems to run (names of [`SYSTEMS`]); empty = those the figures need.
    pub systems: Vec<String>,
    /// Seeds per system (1..=K).
    pub seeds: usize,
    pub out: PathBuf,
    /// `--set` overrides, applied after the protocol.
    pub sets: Vec<String>,
    /// Particle count instead of the paper's 2000.
    pub particles: Option<usize>,
    /// End time instead of the protocol's.
    pub t_end_s: Option<f64>,
    /// Read back finished runs of identical scenes instead of running them.
    pub reuse: bool,
}

impl Default for ReproduceOptions {
    fn default() -> Self {
        ReproduceOptions {
            figures: Vec::new(),
            systems: Vec::new(),
            seeds: 8,
            out: PathBuf::from("paper"),
            sets: Vec::new(),
            particles: None,
            t_end_s: None,
            reuse: false,
        }
    }
}

/// Largest number of seeds accepted.
pub const MAX_SEEDS: usize = 1000;

impl ReproduceOptions {
    pub fn check(&self) -> Result<()> {
        if let Some(f) = self.figures.iter().find(|f| !(1..=4).contains(*f)) {
            return Err(Error::Input(format!(
                "--figure {f} is not a figure of the paper (allowed: 1, 2, 3, 4)"
            )));
        }
        if self.seeds == 0 || self.seeds > MAX_SEEDS {
            return Err(Error::Input(format!(
                "--seeds {} is out of range (allowed: 1 to {MAX_SEEDS})",
                self.seeds
            )));
        }
        if let Some(s) = self
            .systems
            .iter()
            .find(|s| !SYSTEMS.iter().any(|d| d.name == *s))
        {
            return Err(Error::Input(format!(
                "--system '{s}' is not one of the paper's systems (allowed: {})",
                SYSTEMS.map(|d| d.name).join(", ")
            )));
        }
        if let Some(n) = self.particles {
            if n < 10 {
                return Err(Error::Input(format!(
                    "--particles {n} is too few for the structure measures (allowed: at least 10)"
                )));
            }
        }
        if let Some(t) = self.t_end_s {
            if !(t.is_finite() && t > 0.0) {
                return Err(Error::Input(format!(
                    "--t-end {t} must be a positive time in seconds"
                )));
            }
        }
        Ok(())
    }

    pub(super) fn wants(&self, fig: u8) -> bool {
        self.figures.is_empty() || self.figures.contains(&fig)
    }

    /// The systems to run, in [`SYSTEMS`] order.
    pub fn selected(&self) -> Vec<SystemDef> {
        SYSTEMS
            .iter()
            .copied()
            .filter(|d| {
                if !self.systems.is_empty() {
                    return self.systems.iter().any(|s| s == d.name);
                }
                (d.binary && (self.wants(2) || self.wants(4)))
                    || (!d.binary && self.wants(1))
                    || (d.name == "mono-100nm" && self.wants(3))
            })
            .collect()
    }
}
