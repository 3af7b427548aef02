//! Checkpoints: everything a run needs to resume bit-identically, in one
//! versioned file written atomically (temporary name + rename).
//!
//! Layout (format version 1):
//! `CAPFILM-CHECKPOINT 1\n`, then a little-endian u64 byte count and that
//! many bytes of JSON metadata ([`CheckpointMeta`]: the resolved scene,
//! time, solver and controller state, noise-stream state, counters; floats
//! in JSON round-trip exactly with serde_json's `float_roundtrip`), then a
//! u64 count and that many little-endian f64 of the state vector y.

use super::atomic::write_atomic;
use crate::error::{Error, Result};
use crate::solvers::noise::NoiseState;
use crate::solvers::SolverState;
use serde::{Deserialize, Serialize};
use std::path::Path;

const MAGIC: &[u8] = b"CAPFILM-CHECKPOINT 1\n";

/// Current checkpoint format version. 2: the line-of-sight weight takes L
/// and the unit vector from the force kernel (sqrt and 1/L instead of hypot
/// and a division), so a version-1 run resumed by this build would not
/// continue bit for bit.
pub const VERSION: u32 = 2;

/// Step-size statistics kept over a run (log-spaced histogram for the median).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct StepSizeStats {
    pub min: f64,
    pub max: f64,
    pub count: u64,
    /// Counts in bins of 1/100 decade from 1e-22 s.
    pub hist: Vec<u64>,
}

impl Default for StepSizeStats {
    fn default() -> Self {
        StepSizeStats {
            // f64::MAX, not ∞: JSON has no infinity
            min: f64::MAX,
            max: 0.0,
            count: 0,
            hist: vec![0; 2400],
        }
    }
}

impl StepSizeStats {
    pub fn push(&mut self, h: f64) {
        self.min = self.min.min(h);
        self.max = self.max.max(h);
        self.count += 1;
        let b = ((h.log10() + 22.0) * 100.0).floor();
        let b = if b.is_finite() {
            b.clamp(0.0, (self.hist.len() - 1) as f64) as usize
        } else {
            0
        };
        self.hist[b] += 1;
    }

    /// Median step (to 1/100 decade: 2.3 %).
    pub fn median(&self) -> f64 {
        if self.count == 0 {
            return 0.0;
        }
        let half = self.count.div_ceil(2);
        let mut acc = 0;
        for (b, &c) in self.hist.iter().enumerate() {
            acc += c;
            if acc >= half {
                return 10f64
                    .powf((b as f64 + 0.5) / 100.0 - 22.0)
                    .clamp(self.min, self.max);
            }
        }
        self.max
    }
}

/// Everything but the state vector.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct CheckpointMeta {
    pub version: u32,
    /// The resolved scene (TOML), so a resume needs nothing else.
    pub scene_toml: String,
    pub t: f64,
    pub steps: u64,
    pub solver: SolverState,
    pub noise: Option<NoiseState>,
    pub rebuilds: u64,
    /// Output rows of timeseries.csv written up to this checkpoint.
    pub rows_written: u64,
    /// Frames of trajectory.xyz written up to this checkpoint.
    pub frames_written: u64,
    /// Index of the next output time.
    pub next_output: u64,
    /// Index of the next checkpoint time.
    pub next_checkpoint: u64,
    pub step_sizes: StepSizeStats,
    /// Wall time spent before this checkpoint, s.
    pub wall_s: f64,
}

/// Write a checkpoint atomically.
pub fn write(path: &Path, meta: &CheckpointMeta, y: &[f64]) -> Result<()> {
    let json = serde_json::to_vec(meta).map_err(|e| {
        Error::Input(format!(
            "cannot encode checkpoint '{}': {e}",
            path.display()
        ))
    })?;
    let mut bytes = Vec::with_capacity(MAGIC.len() + 16 + json.len() + 8 * y.len());
    bytes.extend_from_slice(MAGIC);
    bytes.extend_from_slice(&(json.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&json);
    bytes.extend_from_slice(&(y.len() as u64).to_le_bytes());
    for v in y {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    write_atomic(path, &bytes)
}

/// Read a checkpoint; errors name the file and what is wrong.
pub fn read(path: &Path) -> Result<(CheckpointMeta, Vec<f64>)> {
    let bytes = std::fs::read(path).map_err(|e| Error::io("read", path, e))?;
    let bad = |what: &str| {
        Error::Input(format!(
            "checkpoint '{}' is not a valid capfilm checkpoint: {what}",
            path.display()
        ))
    };
    if !bytes.starts_with(MAGIC) {
        return Err(bad("wrong header (expected format version 1)"));
    }
    let mut at = MAGIC.len();
    let take_u64 = |at: &mut usize| -> Result<u64> {
        let s = bytes.get(*at..*at + 8).ok_or_else(|| bad("truncated"))?;
        *at += 8;
        let mut b = [0u8; 8];
        b.copy_from_slice(s);
        Ok(u64::from_le_bytes(b))
    };
    let jl = take_u64(&mut at)? as usize;
    let json = bytes
        .get(at..at.saturating_add(jl))
        .ok_or_else(|| bad("truncated metadata"))?;
    at += jl;
    let meta: CheckpointMeta =
        serde_json::from_slice(json).map_err(|e| bad(&format!("metadata: {e}")))?;
    if meta.version != VERSION {
        return Err(bad(&format!(
            "version {} (this build reads {VERSION})",
            meta.version
        )));
    }
    let n = take_u64(&mut at)? as usize;
    let data = bytes
        .get(at..at.saturating_add(n.saturating_mul(8)))
        .ok_or_else(|| bad("truncated state"))?;
    if at + 8 * n != bytes.len() {
        return Err(bad("trailing bytes"));
    }
    let y = data
        .chunks_exact(8)
        .map(|c| {
            let mut b = [0u8; 8];
            b.copy_from_slice(c);
            f64::from_le_bytes(b)
        })
        .collect();
    Ok((meta, y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("checkpoint.bin");
        let meta = CheckpointMeta {
            version: VERSION,
            scene_toml: "name = \"x\"\n".into(),
            t: 1.234_567_890_123_456_7e-7,
            steps: 17,
            solver: SolverState {
                h: 3.3e-10 / 7.0,
                err_prev: 0.1 / 3.0,
                aux: vec![1.0 / 3.0, -2e-300],
                ..Default::default()
            },
            noise: Some(crate::solvers::noise::NoiseSource::stream(9).state()),
            rebuilds: 2,
            rows_written: 3,
            frames_written: 1,
            next_output: 4,
            next_checkpoint: 1,
            step_sizes: StepSizeStats::default(),
            wall_s: 0.5,
        };
        let y = vec![0.1, -1.0 / 3.0, f64::MIN_POSITIVE, 1e300];
        write(&p, &meta, &y).unwrap();
        let (m2, y2) = read(&p).unwrap();
        assert_eq!(m2, meta);
        assert_eq!(
            y2.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            y.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
        );
        std::fs::write(&p, b"garbage").unwrap();
        assert!(read(&p)
            .unwrap_err()
            .to_string()
            .contains("not a valid capfilm checkpoint"));
    }

    #[test]
    fn median_of_step_sizes() {
        let mut s = StepSizeStats::default();
        for h in [1e-10, 2e-10, 3e-10] {
            s.push(h);
        }
        assert!((s.median() / 2e-10 - 1.0).abs() < 0.03);
    }
}
