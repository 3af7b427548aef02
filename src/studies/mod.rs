//! Studies: data producers that write CSV + SVG + Markdown reports.
pub mod analyze;
