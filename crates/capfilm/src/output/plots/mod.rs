//! SVG figures: line charts (with bands, log axes, markers), multi-panel
//! figures and particle snapshots.
//!
//! Charts are drawn with plotters' SVG backend into a `String` (text is
//! emitted as SVG `<text>` elements, so no font library is needed) and
//! written with [`write_atomic`]. Snapshots are written as hand-made SVG so
//! that circle radii stay exact floating-point pixel values (plotters rounds
//! radii to whole pixels, which is not to scale for 2–3 px particles).

mod chart;
mod scale;
mod snapshot;

use std::path::Path;

use plotters::prelude::*;

use super::atomic::write_atomic;
use crate::error::{Error, Result};

pub use snapshot::snapshot;

/// Okabe–Ito colour-blind-safe cycle (yellow left out: unreadable on white),
/// then grey.
pub(crate) const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(128, 128, 128),
];

/// One data series of a line chart.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Legend entry; an empty name gives no legend entry.
    pub name: String,
    /// The points (x, y), joined in this order. Non-finite points (and
    /// non-positive values on a log axis) are skipped and break the line.
    pub points: Vec<(f64, f64)>,
    /// Optional band (x, lo, hi) drawn as a translucent filled area under
    /// the lines, in the series colour (e.g. a spread over seeds).
    pub band: Option<Vec<(f64, f64, f64)>>,
    /// Draw the line dashed.
    pub dashed: bool,
    /// Draw a marker at every point (shape and colour cycle per series).
    pub markers: bool,
    /// Draw markers only, no connecting line (scattered points).
    pub scatter: bool,
}

impl Series {
    /// A solid line through `points`.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points,
            ..Series::default()
        }
    }

    /// Add a band (x, lo, hi).
    pub fn with_band(mut self, band: Vec<(f64, f64, f64)>) -> Self {
        self.band = Some(band);
        self
    }

    /// Dash the line.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }

    /// Add markers at the points (lines + markers, as in work–precision charts).
    pub fn with_markers(mut self) -> Self {
        self.markers = true;
        self
    }

    /// Markers only, no line.
    pub fn scatter(mut self) -> Self {
        self.markers = true;
        self.scatter = true;
        self
    }
}

/// An axis of a chart.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Axis {
    /// Axis label (quantity and unit, e.g. `t (s)`).
    pub label: String,
    /// Logarithmic (base 10) axis; non-positive values are skipped.
    pub log: bool,
    /// Explicit range (lo, hi) in data units; `None` = data extent + 5 %.
    pub range: Option<(f64, f64)>,
}

impl Axis {
    /// A linear axis with an automatic range.
    pub fn linear(label: impl Into<String>) -> Self {
        Axis {
            label: label.into(),
            log: false,
            range: None,
        }
    }

    /// A log10 axis with an automatic range.
    pub fn log(label: impl Into<String>) -> Self {
        Axis {
            label: label.into(),
            log: true,
            range: None,
        }
    }

    /// Fix the range to `[lo, hi]` (data units).
    pub fn with_range(mut self, lo: f64, hi: f64) -> Self {
        self.range = Some((lo, hi));
        self
    }
}

/// One panel of a multi-panel figure: title, x axis, y axis, series.
pub type Panel = (String, Axis, Axis, Vec<Series>);

/// Size of a single chart in pixels.
const CHART_SIZE: (u32, u32) = (800, 560);
/// Size of one panel of a multi-panel figure in pixels.
const PANEL_SIZE: (u32, u32) = (560, 420);
/// Height of a multi-panel figure's title band in pixels.
const TITLE_BAND: u32 = 40;

/// Turn a plotters error into the library's error for `path`.
fn render_error(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::io("render", path, std::io::Error::other(e.to_string()))
}

/// Write a line chart to `path` (SVG, atomically): a title, axes (linear or
/// log, automatic range with margins unless given), a legend of the named
/// series, bands under the lines, a colour cycle, optional markers.
pub fn line_chart(path: &Path, title: &str, x: &Axis, y: &Axis, series: &[Series]) -> Result<()> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, CHART_SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| render_error(path, e))?;
        chart::draw_chart(&root, title, 20, x, y, series, path)?;
        root.present().map_err(|e| render_error(path, e))?;
    }
    write_atomic(path, svg.as_bytes())
}

/// Write a figure of several charts (`panels`, laid out row by row in
/// `columns` columns) under a common `title` to `path` (SVG, atomically).
pub fn panels(path: &Path, title: &str, panels: &[Panel], columns: usize) -> Result<()> {
    let columns = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(columns).max(1);
    let size = (
        PANEL_SIZE.0 * columns as u32,
        PANEL_SIZE.1 * rows as u32 + TITLE_BAND,
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| render_error(path, e))?;
        let body = root
            .titled(title, ("sans-serif", 24))
            .map_err(|e| render_error(path, e))?;
        let areas = body.split_evenly((rows, columns));
        for (area, (name, x, y, series)) in areas.iter().zip(panels) {
            chart::draw_chart(area, name, 17, x, y, series, path)?;
        }
        root.present().map_err(|e| render_error(path, e))?;
    }
    write_atomic(path, svg.as_bytes())
}

#[cfg(test)]
mod tests;
