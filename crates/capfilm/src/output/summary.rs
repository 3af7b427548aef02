//! `summary.json`: model choices, solver statistics, wall time.

use std::path::Path;

use serde::Serialize;

use super::atomic::write_atomic;
use crate::error::{Error, Result};

/// Write `value` (a `serde_json::Value` or any serialisable type) as pretty
/// JSON with a trailing newline, atomically.
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value).map_err(|e| {
        Error::Input(format!(
            "cannot write '{}': the value is not representable as JSON ({e})",
            path.display()
        ))
    })?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pretty_json_round_trips() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("summary.json");
        let v = serde_json::json!({"solver": "rosenbrock", "f_evals": 12, "wall_s": 0.25});
        write_json(&p, &v).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.contains("\n  \"f_evals\": 12") && text.ends_with("}\n"));
        let back: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back, v);
    }
}
