//! Drawing one chart (axes, bands, lines, markers, legend) into a plotters
//! drawing area; shared by single charts and panel figures.

use std::iter::once;
use std::path::Path;

use std::ops::Range;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;

use super::scale::{polylines, to_plot, Scale};
use super::{render_error, Axis, Series, PALETTE};
use crate::error::Result;

/// Number of marker shapes in the cycle (circle, triangle, cross).
const SHAPES: usize = 3;

/// The colour and marker shape of series `i`. Colours cycle first; the
/// shape changes with the series index too, so that neighbouring series
/// differ in both.
fn look(i: usize) -> (RGBColor, usize) {
    (PALETTE[i % PALETTE.len()], i % SHAPES)
}

/// The band as closed polygons (plot units): contiguous runs of drawable
/// entries, upper edge forward and lower edge back. A lower edge ≤ 0 on a
/// log axis is drawn at the bottom of the chart.
fn band_polygons(band: &[(f64, f64, f64)], xs: &Scale, ys: &Scale) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut run: Vec<(f64, f64, f64)> = Vec::new();
    let mut flush = |run: &mut Vec<(f64, f64, f64)>| {
        if run.len() >= 2 {
            let mut poly: Vec<(f64, f64)> = run.iter().map(|&(x, _, hi)| (x, hi)).collect();
            poly.extend(run.iter().rev().map(|&(x, lo, _)| (x, lo)));
            out.push(poly);
        }
        run.clear();
    };
    for &(x, lo, hi) in band {
        let tx = to_plot(xs.log, x);
        let thi = to_plot(ys.log, hi);
        let tlo = match to_plot(ys.log, lo) {
            None if ys.log && lo.is_finite() => Some(ys.lo),
            t => t,
        };
        match (tx, tlo, thi) {
            (Some(tx), Some(tlo), Some(thi)) => {
                run.push((xs.clamp(tx), ys.clamp(tlo), ys.clamp(thi)));
            }
            _ => flush(&mut run),
        }
    }
    flush(&mut run);
    out
}

/// The legend glyph of a series at backend position (x, y): a short line
/// (solid or dashed) and, with markers, the series' marker.
fn legend_glyph<'a, DB: DrawingBackend + 'a>(
    (x, y): (i32, i32),
    colour: RGBColor,
    line: Option<bool>,
    marker: Option<usize>,
) -> impl IntoDynElement<'a, DB, (i32, i32)> {
    let style = colour.stroke_width(2);
    // Parts built from elements that do not name the backend type, so that
    // they can be boxed as `'static` dynamic elements.
    let line_part: DynElement<'static, DB, (i32, i32)> = match line {
        Some(true) => DashedPathElement::new(vec![(0, 0), (20, 0)], 6, 4, style).into_dyn(),
        Some(false) => PathElement::new(vec![(0, 0), (20, 0)], style).into_dyn(),
        None => PathElement::new(Vec::new(), style).into_dyn(),
    };
    let marker_part: DynElement<'static, DB, (i32, i32)> = match marker {
        Some(0) => Circle::new((10, 0), 4, colour.filled()).into_dyn(),
        Some(1) => TriangleMarker::new((10, 0), 5, colour.filled()).into_dyn(),
        Some(_) => Cross::new((10, 0), 4, style).into_dyn(),
        None => PathElement::new(Vec::new(), style).into_dyn(),
    };
    EmptyElement::at((x, y)) + line_part + marker_part
}

/// A linear plot-unit axis with precomputed ticks (the log transform, if
/// any, is already applied to the data). Plotters' own `WithKeyPoints`
/// over an `f64` range has no value formatter, hence this small type.
#[derive(Clone, Debug)]
struct TickedAxis {
    lo: f64,
    hi: f64,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl TickedAxis {
    fn new(s: &Scale) -> Self {
        let (bold, light) = s.ticks();
        TickedAxis {
            lo: s.lo,
            hi: s.hi,
            bold,
            light,
        }
    }
}

impl Ranged for TickedAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let frac = (v - self.lo) / (self.hi - self.lo);
        let pixels = f64::from(limit.1 - limit.0) * frac;
        // `as` saturates, so far-away values cannot wrap around.
        limit.0 + pixels.round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

/// Draw one chart with `title` into `area`. `path` names the output file in
/// error messages.
pub(super) fn draw_chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    title_size: u32,
    x: &Axis,
    y: &Axis,
    series: &[Series],
    path: &Path,
) -> Result<()> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| render_error(path, e);
    let xs = Scale::resolve(
        x,
        "x",
        series.iter().flat_map(|s| {
            let band = s.band.iter().flatten().map(|b| b.0);
            s.points.iter().map(|p| p.0).chain(band)
        }),
    )?;
    let in_x = |v: f64| to_plot(xs.log, v).is_some_and(|t| xs.contains(t));
    let ys = Scale::resolve(
        y,
        "y",
        series.iter().flat_map(|s| {
            let band = s
                .band
                .iter()
                .flatten()
                .filter(move |b| in_x(b.0))
                .flat_map(|b| [b.1, b.2]);
            s.points
                .iter()
                .filter(move |p| in_x(p.0))
                .map(|p| p.1)
                .chain(band)
        }),
    )?;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", title_size))
        .margin(12)
        .x_label_area_size(50)
        .y_label_area_size(78)
        .build_cartesian_2d(TickedAxis::new(&xs), TickedAxis::new(&ys))
        .map_err(err)?;
    let x_fmt = |t: &f64| xs.label(*t);
    let y_fmt = |t: &f64| ys.label(*t);
    chart
        .configure_mesh()
        .x_desc(x.label.as_str())
        .y_desc(y.label.as_str())
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .bold_line_style(BLACK.mix(0.12))
        .light_line_style(BLACK.mix(0.04))
        .draw()
        .map_err(err)?;

    // Bands first, so that every line lies on top of every band.
    for (i, s) in series.iter().enumerate() {
        let Some(band) = &s.band else { continue };
        let (colour, _) = look(i);
        for poly in band_polygons(band, &xs, &ys) {
            chart
                .draw_series(once(Polygon::new(poly, colour.mix(0.18).filled())))
                .map_err(err)?;
        }
    }

    for (i, s) in series.iter().enumerate() {
        let (colour, shape) = look(i);
        let style = colour.stroke_width(2);
        if !s.name.is_empty() {
            let line = (!s.scatter).then_some(s.dashed);
            let marker = s.markers.then_some(shape);
            chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                .map_err(err)?
                .label(s.name.as_str())
                .legend(move |p| legend_glyph::<DB>(p, colour, line, marker));
        }
        let pts: Vec<Option<(f64, f64)>> = s
            .points
            .iter()
            .map(|&(a, b)| Some((to_plot(xs.log, a)?, to_plot(ys.log, b)?)))
            .collect();
        if !s.scatter {
            for line in polylines(&pts, &xs, &ys) {
                if s.dashed {
                    chart
                        .draw_series(once(DashedPathElement::new(line, 8, 5, style)))
                        .map_err(err)?;
                } else {
                    chart
                        .draw_series(once(PathElement::new(line, style)))
                        .map_err(err)?;
                }
            }
        }
        if s.markers {
            let inside = pts
                .iter()
                .flatten()
                .copied()
                .filter(|&(a, b)| xs.contains(a) && ys.contains(b));
            match shape {
                0 => chart.draw_series(inside.map(|p| Circle::new(p, 4, colour.filled()))),
                1 => chart.draw_series(inside.map(|p| TriangleMarker::new(p, 5, colour.filled()))),
                _ => chart.draw_series(inside.map(|p| Cross::new(p, 4, style))),
            }
            .map_err(err)?;
        }
    }

    if series.iter().any(|s| !s.name.is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(err)?;
    }
    Ok(())
}
