//! Particle snapshot as SVG: every particle a circle drawn to scale.
//!
//! Written by hand rather than with plotters because plotters rounds circle
//! radii to whole pixels, which at 2–3 px per radius (2000 particles in a
//! 640 px box) would not be to scale; here centres and radii are exact
//! floating-point pixel values. The view is square (equal scale in x and y,
//! y pointing up), the box is outlined, positions are wrapped into the box
//! when it is periodic, colours follow the species.

use std::fmt::Write as _;
use std::path::Path;

use super::scale::{fmt_tick, Scale};
use super::PALETTE;
use crate::error::{Error, Result};
use crate::output::atomic::write_atomic;
use crate::output::xyz::species_symbol;
use crate::system::SimBox;

/// Side of the square plot area in pixels.
const PLOT: f64 = 640.0;
const LEFT: f64 = 80.0;
const RIGHT: f64 = 30.0;
const TOP: f64 = 76.0;
const BOTTOM: f64 = 60.0;

/// Escape text for SVG content and attribute values.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

/// A length unit suited to a view of `span` metres: (metres per unit, name).
fn unit_for(span: f64) -> (f64, &'static str) {
    if span < 2e-6 {
        (1e-9, "nm")
    } else if span < 2e-3 {
        (1e-6, "µm")
    } else if span < 2.0 {
        (1e-3, "mm")
    } else {
        (1.0, "m")
    }
}

/// `#rrggbb` of a palette entry.
fn hex(i: usize) -> String {
    let c = PALETTE[i % PALETTE.len()];
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// Write a snapshot of the particles to `path` (SVG, atomically): one
/// `<circle>` per particle with a finite position and a finite radius ≥ 0, to scale,
/// coloured by species, inside the outlined box, with axes in a length unit
/// fitted to the box and a legend of the species.
pub fn snapshot(
    path: &Path,
    points: &[[f64; 2]],
    radii: &[f64],
    species: &[u8],
    bbox: &SimBox,
    title: &str,
) -> Result<()> {
    let n = points.len();
    if radii.len() != n || species.len() != n {
        return Err(Error::Input(format!(
            "cannot draw '{}': {} positions, {} radii and {} species must be equally many",
            path.display(),
            n,
            radii.len(),
            species.len()
        )));
    }
    let drawable: Vec<([f64; 2], f64, u8)> = points
        .iter()
        .zip(radii)
        .zip(species)
        .filter(|((p, r), _)| p[0].is_finite() && p[1].is_finite() && r.is_finite() && **r >= 0.0)
        .map(|((p, &r), &s)| (bbox.wrap(*p), r, s))
        .collect();
    let skipped = n - drawable.len();

    // Square view: the box, grown to hold every particle of an open box.
    let side = if bbox.side.is_finite() && bbox.side > 0.0 {
        bbox.side
    } else {
        1.0
    };
    let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, side, 0.0f64, side);
    if !bbox.is_periodic() {
        for &(p, r, _) in &drawable {
            x0 = x0.min(p[0] - r);
            x1 = x1.max(p[0] + r);
            y0 = y0.min(p[1] - r);
            y1 = y1.max(p[1] + r);
        }
    }
    let span = (x1 - x0).max(y1 - y0) * 1.04;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (vx, vy) = (cx - 0.5 * span, cy - 0.5 * span);
    let k = PLOT / span;
    let px = |x: f64| LEFT + (x - vx) * k;
    let py = |y: f64| TOP + PLOT - (y - vy) * k;

    let (width, height) = (LEFT + PLOT + RIGHT, TOP + PLOT + BOTTOM);
    let mut s = String::with_capacity(600 + 110 * drawable.len());
    let _ = writeln!(
        s,
        "<svg width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" xmlns=\"http://www.w3.org/2000/svg\" font-family=\"sans-serif\">"
    );
    let _ = writeln!(s, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"28\" text-anchor=\"middle\" font-size=\"20\">{}</text>",
        width / 2.0,
        escape(title)
    );

    // Legend: one entry per species present, with its count and mean radius.
    let n_species = drawable.iter().map(|d| d.2 as usize + 1).max().unwrap_or(0);
    let mut lx = LEFT;
    for sp in 0..n_species {
        let rs: Vec<f64> = drawable
            .iter()
            .filter(|d| d.2 as usize == sp)
            .map(|d| d.1)
            .collect();
        if rs.is_empty() {
            continue;
        }
        let mean_r = rs.iter().sum::<f64>() / rs.len() as f64;
        let (unit_r, unit_r_name) = unit_for(mean_r);
        let _ = writeln!(
            s,
            "<rect x=\"{lx}\" y=\"44\" width=\"12\" height=\"12\" fill=\"{}\"/>",
            hex(sp)
        );
        let label = format!(
            "{}: {} particles, mean R = {} {}",
            species_symbol(sp as u8),
            rs.len(),
            fmt_tick(mean_r / unit_r),
            unit_r_name
        );
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"55\" font-size=\"13\">{label}</text>",
            lx + 18.0
        );
        // ~7.5 px per character at 13 px sans-serif, plus a gap.
        lx += 18.0 + 7.5 * label.chars().count() as f64 + 24.0;
    }
    if skipped > 0 {
        let _ = writeln!(
            s,
            "<text x=\"{lx}\" y=\"55\" font-size=\"13\" fill=\"#b00\">{skipped} with a non-finite position or an invalid radius not drawn</text>"
        );
    }

    // Axes: frame, ticks and labels in a unit fitted to the view.
    let (unit, unit_name) = unit_for(span);
    let _ = writeln!(
        s,
        "<rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{PLOT}\" height=\"{PLOT}\" fill=\"none\" stroke=\"#999\" stroke-width=\"1\"/>"
    );
    let ticks = Scale {
        log: false,
        lo: vx / unit,
        hi: (vx + span) / unit,
    }
    .ticks()
    .0;
    for t in ticks {
        let x = px(t * unit);
        let _ = writeln!(
            s,
            "<line x1=\"{x:.3}\" y1=\"{b}\" x2=\"{x:.3}\" y2=\"{b2}\" stroke=\"black\"/><text x=\"{x:.3}\" y=\"{ty}\" text-anchor=\"middle\" font-size=\"13\">{}</text>",
            fmt_tick(t),
            b = TOP + PLOT,
            b2 = TOP + PLOT + 5.0,
            ty = TOP + PLOT + 20.0
        );
    }
    let ticks = Scale {
        log: false,
        lo: vy / unit,
        hi: (vy + span) / unit,
    }
    .ticks()
    .0;
    for t in ticks {
        let y = py(t * unit);
        let _ = writeln!(
            s,
            "<line x1=\"{a}\" y1=\"{y:.3}\" x2=\"{LEFT}\" y2=\"{y:.3}\" stroke=\"black\"/><text x=\"{tx}\" y=\"{y:.3}\" dy=\"0.35em\" text-anchor=\"end\" font-size=\"13\">{}</text>",
            fmt_tick(t),
            a = LEFT - 5.0,
            tx = LEFT - 8.0
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"15\">x ({unit_name})</text>",
        LEFT + PLOT / 2.0,
        TOP + PLOT + 45.0
    );
    let _ = writeln!(
        s,
        "<text x=\"22\" y=\"{yc}\" text-anchor=\"middle\" font-size=\"15\" transform=\"rotate(-90, 22, {yc})\">y ({unit_name})</text>",
        yc = TOP + PLOT / 2.0
    );

    // The box (dashed when open: it is then only the initial region).
    let dash = if bbox.is_periodic() {
        ""
    } else {
        " stroke-dasharray=\"6 4\""
    };
    let _ = writeln!(
        s,
        "<rect x=\"{:.3}\" y=\"{:.3}\" width=\"{:.3}\" height=\"{:.3}\" fill=\"none\" stroke=\"black\" stroke-width=\"1.5\"{dash}/>",
        px(0.0),
        py(side),
        side * k,
        side * k
    );

    // The particles, to scale.
    for &(p, r, sp) in &drawable {
        let _ = writeln!(
            s,
            "<circle cx=\"{:.3}\" cy=\"{:.3}\" r=\"{:.4}\" fill=\"{}\" fill-opacity=\"0.85\" stroke=\"#222\" stroke-width=\"0.3\"/>",
            px(p[0]),
            py(p[1]),
            r * k,
            hex(sp as usize)
        );
    }
    s.push_str("</svg>\n");
    write_atomic(path, s.as_bytes())
}
