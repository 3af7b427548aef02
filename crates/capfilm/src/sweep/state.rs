//! What a run is doing, from its folder and (on SLURM) the queue.
//!
//! A run folder holds `summary.json` once the run finished (it is written
//! last), `exit_code` once a process ended (`0`, a failure, or
//! [`STOPPED_EXIT_CODE`] when SIGTERM stopped it), `stderr.log`, and
//! `checkpoint.bin` after the first scheduled checkpoint.

use crate::run::stop::STOPPED_EXIT_CODE;
use std::path::Path;

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum RunState {
    /// Waiting in the queue.
    Pending,
    /// Running (in the queue as running).
    Running,
    /// Finished: `summary.json` is there.
    Done,
    /// Ended with a non-zero exit status (not by SIGTERM).
    Failed,
    /// Stopped by SIGTERM and not requeued: resumable from its checkpoint.
    Stopped,
    /// Never ran, or its process vanished without an exit status.
    Missing,
}

impl RunState {
    pub fn name(self) -> &'static str {
        match self {
            RunState::Pending => "pending",
            RunState::Running => "running",
            RunState::Done => "done",
            RunState::Failed => "failed",
            RunState::Stopped => "stopped",
            RunState::Missing => "missing",
        }
    }

    /// Whether `submit --missing` resubmits it.
    pub fn needs_submit(self) -> bool {
        matches!(
            self,
            RunState::Failed | RunState::Stopped | RunState::Missing
        )
    }
}

/// The exit status recorded in a run folder.
pub fn exit_code(dir: &Path) -> Option<i32> {
    std::fs::read_to_string(dir.join(super::EXIT_CODE))
        .ok()?
        .trim()
        .parse()
        .ok()
}

/// The state of a run from its folder alone (not in any queue).
pub fn of_folder(dir: &Path) -> RunState {
    if dir.join("summary.json").exists() {
        return RunState::Done;
    }
    match exit_code(dir) {
        Some(STOPPED_EXIT_CODE) => RunState::Stopped,
        Some(0) | None => RunState::Missing,
        Some(_) => RunState::Failed,
    }
}

/// The last `n` lines of a run's `stderr.log` ("" when there is none).
pub fn stderr_tail(dir: &Path, n: usize) -> String {
    let Ok(t) = std::fs::read_to_string(dir.join(super::STDERR)) else {
        return String::new();
    };
    let lines: Vec<&str> = t.lines().filter(|l| !l.trim().is_empty()).collect();
    lines[lines.len().saturating_sub(n)..].join("\n")
}
