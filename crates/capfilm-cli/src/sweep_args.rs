//! The `capfilm sweep` arguments (clap) and their dispatch to
//! `capfilm::sweep`, kept out of `main.rs` so
//! that `main.rs` only hooks the command in.

use capfilm::error::{Error, Result};
use capfilm::sweep::commands::{self, Engine};
use capfilm::sweep::spec::SlurmSpec;
use clap::{Args, Subcommand};
use std::path::PathBuf;

/// `capfilm sweep SWEEP.toml --out DIR [--engine local|slurm]`, or one of
/// `status`, `collect`, `submit` on a sweep directory.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub cmd: Option<SweepCmd>,
    /// The sweep file (TOML: scene, seeds, [set], [grid], [slurm]).
    pub sweep: Option<PathBuf>,
    /// The sweep directory (manifest.csv, runs/<id>/, tables).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Where the runs go: a pool on this machine, or a SLURM job array.
    #[arg(long, default_value = "local", value_parser = parse_engine)]
    pub engine: Engine,
    #[command(flatten)]
    pub slurm: SlurmFlags,
}

/// Job-array settings (over the sweep's `[slurm]` table).
#[derive(Args, Debug, Default)]
pub struct SlurmFlags {
    /// SLURM partition (--engine slurm).
    #[arg(long)]
    pub partition: Option<String>,
    /// SLURM account (--engine slurm).
    #[arg(long)]
    pub account: Option<String>,
    /// Time limit per task, e.g. 02:00:00 (--engine slurm).
    #[arg(long)]
    pub time: Option<String>,
    /// Memory per task, e.g. 2G (--engine slurm).
    #[arg(long)]
    pub mem: Option<String>,
    /// CPUs (threads) per task (--engine slurm; default 1).
    #[arg(long)]
    pub cpus_per_task: Option<u32>,
    /// At most K tasks at once: the %K of --array (--engine slurm; default: all).
    #[arg(long, value_name = "K")]
    pub throttle: Option<u32>,
    /// Send SIGTERM this many seconds before the time limit (--engine slurm; default 120).
    #[arg(long, value_name = "S")]
    pub signal_s: Option<u32>,
    /// The capfilm binary the tasks run (--engine slurm; default: this one).
    #[arg(long, value_name = "PATH")]
    pub capfilm: Option<String>,
}

#[derive(Subcommand, Debug)]
pub enum SweepCmd {
    /// What is pending, running, done, failed (from squeue and the run folders).
    Status { dir: PathBuf },
    /// Write the aggregate tables (every run's final structure; means per grid point).
    Collect {
        dir: PathBuf,
        /// Write the tables over the done runs even when some are not done.
        #[arg(long)]
        partial: bool,
    },
    /// Resubmit runs to SLURM.
    Submit {
        dir: PathBuf,
        /// Only the runs that are failed, stopped or missing (required).
        #[arg(long)]
        missing: bool,
    },
}

/// Run `capfilm sweep ...`; `sets` (the global --set) are refused: the
/// overrides of a sweep live in its [set] table.
pub fn dispatch(
    a: SweepArgs,
    sets: &[String],
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<serde_json::Value> {
    if let Some(s) = sets.first() {
        return Err(Error::Input(format!(
            "--set '{s}' cannot be given to capfilm sweep: put the override into the sweep file's [set] table"
        )));
    }
    match a.cmd {
        Some(SweepCmd::Status { dir }) => commands::status(&dir),
        Some(SweepCmd::Collect { dir, partial }) => commands::collect(&dir, partial),
        Some(SweepCmd::Submit { dir, missing }) => {
            if !missing {
                return Err(Error::Input(
                    "capfilm sweep submit needs --missing (it resubmits only the runs that are not done or queued)".into(),
                ));
            }
            commands::submit_missing(&dir)
        }
        None => {
            let sweep = a.sweep.ok_or_else(|| {
                Error::Input("capfilm sweep needs a sweep file: capfilm sweep SWEEP.toml --out DIR [--engine local|slurm]".into())
            })?;
            let out = a.out.ok_or_else(|| {
                Error::Input(format!(
                    "capfilm sweep {} needs --out DIR (the sweep directory)",
                    sweep.display()
                ))
            })?;
            let f = a.slurm;
            let flags = SlurmSpec {
                partition: f.partition,
                account: f.account,
                time: f.time,
                mem: f.mem,
                cpus_per_task: f.cpus_per_task,
                throttle: f.throttle,
                signal_s: f.signal_s,
                setup: Vec::new(),
                sbatch: Vec::new(),
                capfilm: f.capfilm,
            };
            if a.engine == Engine::Local
                && (flags.partition.is_some()
                    || flags.account.is_some()
                    || flags.time.is_some()
                    || flags.mem.is_some()
                    || flags.throttle.is_some())
            {
                return Err(Error::Input(
                    "--partition, --account, --time, --mem and --throttle are for --engine slurm"
                        .into(),
                ));
            }
            commands::start(&sweep, &out, a.engine, &flags, progress)
        }
    }
}

/// The SLURM hand-off of a study run with `--engine slurm` (the flags, and
/// this process's arguments as the command `sweep collect` runs again).
pub fn handoff(f: SlurmFlags) -> capfilm::sweep::jobs::Handoff {
    let flags = SlurmSpec {
        partition: f.partition,
        account: f.account,
        time: f.time,
        mem: f.mem,
        cpus_per_task: f.cpus_per_task,
        throttle: f.throttle,
        signal_s: f.signal_s,
        setup: Vec::new(),
        sbatch: Vec::new(),
        capfilm: f.capfilm,
    };
    let argv: Vec<String> = std::env::args().skip(1).collect();
    capfilm::sweep::jobs::Handoff {
        opts: capfilm::sweep::slurm::SlurmOptions::merge(&SlurmSpec::default(), &flags),
        command: capfilm::sweep::jobs::collect_command(&argv),
        cwd: std::env::current_dir()
            .map(|d| d.display().to_string())
            .unwrap_or_else(|_| ".".into()),
    }
}

/// Parse `--engine`.
pub fn parse_engine(s: &str) -> std::result::Result<Engine, String> {
    s.parse()
}
