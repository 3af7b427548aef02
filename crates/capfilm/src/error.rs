//! Typed errors of the library. Every message is one sentence that names the
//! field or file at fault and, where it applies, the allowed range.

use std::path::PathBuf;

/// Any error the library reports.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene value is out of range, of the wrong type, or unknown.
    #[error("{0}")]
    Scene(String),
    /// A file could not be read or written.
    #[error("cannot {action} '{}': {source}", path.display())]
    Io {
        action: &'static str,
        path: PathBuf,
        source: std::io::Error,
    },
    /// An input file (positions CSV, checkpoint) has bad content.
    #[error("{0}")]
    Input(String),
    /// Geometry failed (triangulation of a degenerate point set, ...).
    #[error("{0}")]
    Geometry(String),
    /// The integration failed (step-size collapse, singular matrix, ...).
    #[error("{0}")]
    Solver(String),
    /// A particle moved faster than `solver.max_speed_m_s` in a step: the
    /// integration diverged (e.g. a fixed step beyond the stability limit).
    #[error("{method}: particle {particle} moved {distance:e} m in the step from t = {t:e} s with h = {h:e} s ({speed:e} m/s, above solver.max_speed_m_s = {max_speed:e} m/s): the integration diverged")]
    Diverged {
        method: &'static str,
        t: f64,
        h: f64,
        particle: usize,
        distance: f64,
        speed: f64,
        max_speed: f64,
    },
    /// A component of the state became non-finite in a step.
    #[error("{method}: the state became non-finite in the step from t = {t:e} s with h = {h:e} s (component {component} of the state)")]
    NonFinite {
        method: &'static str,
        t: f64,
        h: f64,
        component: usize,
    },
}

/// Shorthand for `Result<T, capfilm::Error>`.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An I/O error on `path` while doing `action` ("read", "write", "create").
    pub fn io(action: &'static str, path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            action,
            path: path.into(),
            source,
        }
    }
}
