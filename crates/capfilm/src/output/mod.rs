//! Run outputs: crash-safe files (atomic replacement, append-only series),
//! CSV tables and positions, the extended XYZ trajectory, the JSON summary
//! and SVG figures.
//!
//! Floats in every text output use Rust's shortest round-trip `{:e}` format
//! (see [`format`]), so that values read back are bit-identical and a
//! resumed run writes the same bytes as an uninterrupted one.

pub mod atomic;
pub mod checkpoint;
pub mod csv_out;
pub mod format;
pub mod plots;
pub mod summary;
pub mod xyz;
pub mod xyz_species;

pub use atomic::{write_atomic, AppendCsv, Cell};
pub use csv_out::{read_positions, read_table, write_positions, write_table, POSITIONS_HEADER};
pub use format::fmt_f64;
pub use plots::{line_chart, panels, snapshot, Axis, Panel, Series};
pub use summary::write_json;
pub use xyz::{format_frame, species_symbol, XyzWriter, XYZ_PROPERTIES};
