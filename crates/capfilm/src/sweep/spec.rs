//! The sweep file (TOML): a scene, seeds, overrides for every run and a grid
//! of values whose every combination is one run per seed.
//!
//! ```toml
//! scene = "mono-100nm"        # a built-in system name or a scene file path
//! seeds = [1, 2, 3, 4]
//! checkpoint_interval_s = 1e-6 # optional; default t_end_s / 10
//! [set]                       # overrides for every run (keys as for --set)
//! "particles.count" = 2000
//! [grid]                      # every combination of these values
//! "capillary.filling_angle_deg" = [20.0, 30.0]
//! [slurm]                     # only for --engine slurm
//! partition = "short"
//! ```

use crate::error::{Error, Result};
use crate::scene::toml_error;
use serde::Deserialize;
use std::path::Path;

/// The `[slurm]` table: what a site sets for the job array (each value can
/// also be given as a flag of `capfilm sweep`, which wins).
#[derive(Clone, Debug, Default, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SlurmSpec {
    pub partition: Option<String>,
    pub account: Option<String>,
    /// Time limit per task (`--time`, e.g. "01:00:00").
    pub time: Option<String>,
    /// Memory per task (`--mem`, e.g. "2G").
    pub mem: Option<String>,
    /// CPUs per task (threads of one run).
    pub cpus_per_task: Option<u32>,
    /// At most this many tasks at once (the `%` of `--array`).
    pub throttle: Option<u32>,
    /// Seconds before the time limit at which SIGTERM is sent.
    pub signal_s: Option<u32>,
    /// Shell lines run before each task (`module load ...`).
    #[serde(default)]
    pub setup: Vec<String>,
    /// Extra `#SBATCH` options, one per entry (e.g. "--qos=low").
    #[serde(default)]
    pub sbatch: Vec<String>,
    /// The `capfilm` binary the tasks run (default: this one).
    pub capfilm: Option<String>,
}

/// A parsed sweep file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    pub scene: String,
    pub seeds: Vec<u64>,
    pub checkpoint_interval_s: Option<f64>,
    #[serde(default)]
    pub set: toml::Table,
    pub grid: Option<toml::Table>,
    #[serde(default)]
    pub slurm: SlurmSpec,
}

/// One sentence for a TOML error of the sweep file: a syntax error through
/// the shared formatter (`scene::toml_error::describe`: line, column and the
/// line itself); a key or value the sweep schema refuses with its place too.
pub fn toml_error(origin: &str, text: &str, e: &toml::de::Error) -> String {
    let label = format!("sweep file '{origin}'");
    if let Err(syntax) = text.parse::<toml::Table>() {
        return toml_error::describe(&label, text, &syntax);
    }
    let msg = e.message().split_whitespace().collect::<Vec<_>>().join(" ");
    match e.span() {
        Some(span) => {
            let (l, c, line) = toml_error::locate(text, span.start);
            format!("{label}: {msg}; at line {l}, column {c}: `{}`", line.trim())
        }
        None => format!("{label}: {msg}"),
    }
}

impl SweepSpec {
    /// Parse sweep TOML text; `origin` names the file in error messages.
    pub fn parse(text: &str, origin: &str) -> Result<SweepSpec> {
        toml::from_str::<SweepSpec>(text).map_err(|e| Error::Input(toml_error(origin, text, &e)))
    }

    /// Read and parse a sweep file.
    pub fn read(path: &Path) -> Result<(SweepSpec, String)> {
        let text =
            std::fs::read_to_string(path).map_err(|e| Error::io("read the sweep file", path, e))?;
        let spec = SweepSpec::parse(&text, &path.display().to_string())?;
        Ok((spec, text))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_errors_name_line_and_column() {
        let e = SweepSpec::parse("scene = \"x\"\nseeds = [1, 2\n", "s.toml").unwrap_err();
        let m = e.to_string();
        assert!(
            m.starts_with("sweep file 's.toml' is not valid TOML at line 2"),
            "{m}"
        );
        let e = SweepSpec::parse("scene = \"x\"\nseeds = [1]\nsedes = 3\n", "s.toml").unwrap_err();
        let m = e.to_string();
        assert!(m.contains("line 3, column 1") && m.contains("sedes"), "{m}");
    }

    #[test]
    fn parses_the_contract_example() {
        let s = SweepSpec::parse(
            "scene = \"mono-100nm\"\nseeds = [1, 2, 3, 4]\n[set]\n\"particles.count\" = 2000\n\"output.t_end_s\" = 1.0e-5\n[grid]\n\"capillary.filling_angle_deg\" = [20.0, 30.0]\n",
            "x",
        )
        .unwrap();
        assert_eq!(s.seeds, vec![1, 2, 3, 4]);
        assert_eq!(s.set.len(), 2);
        assert_eq!(s.grid.unwrap().len(), 1);
    }
}
