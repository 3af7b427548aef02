//! Study placeholder: not built yet.
use super::StudyOptions;
use crate::error::{Error, Result};
use std::path::Path;

/// Run the study (not built yet: returns an error).
pub fn run(_out: &Path, _opts: &StudyOptions) -> Result<serde_json::Value> {
    Err(Error::Input("this study is not built yet".into()))
}
