//! Axis scales: the log/linear transform, automatic ranges with margins,
//! tick positions, tick labels and segment clipping.
//!
//! Charts are drawn in *plot units*: the value itself on a linear axis,
//! log10 of it on a log axis (where values ≤ 0 are skipped). Ticks are
//! computed here, so both kinds of axis share one coordinate type.

use super::Axis;
use crate::error::{Error, Result};

/// A resolved axis: transform and visible range in plot units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Scale {
    pub log: bool,
    pub lo: f64,
    pub hi: f64,
}

/// `v` in plot units, or `None` if it cannot be shown (non-finite, or ≤ 0
/// on a log axis).
pub(crate) fn to_plot(log: bool, v: f64) -> Option<f64> {
    if !v.is_finite() || (log && v <= 0.0) {
        None
    } else if log {
        Some(v.log10())
    } else {
        Some(v)
    }
}

impl Scale {
    /// Resolve `axis` (called `name` in messages): its explicit range, or the
    /// extent of `values` with a 5 % margin on each side (half a decade on
    /// each side of a single value on a log axis).
    pub fn resolve(axis: &Axis, name: &str, values: impl Iterator<Item = f64>) -> Result<Scale> {
        let log = axis.log;
        if let Some((a, b)) = axis.range {
            return match (to_plot(log, a), to_plot(log, b)) {
                (Some(lo), Some(hi)) if lo < hi => Ok(Scale { log, lo, hi }),
                _ => Err(Error::Input(format!(
                    "{name} axis '{}': range ({a:e}, {b:e}) must be finite and increasing{}",
                    axis.label,
                    if log {
                        ", with both ends > 0 on a log axis"
                    } else {
                        ""
                    }
                ))),
            };
        }
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for t in values.filter_map(|v| to_plot(log, v)) {
            lo = lo.min(t);
            hi = hi.max(t);
        }
        if lo > hi {
            return Ok(Scale {
                log,
                lo: 0.0,
                hi: 1.0,
            });
        }
        let span = hi - lo;
        let pad = if span > 1e-12 * lo.abs().max(hi.abs()) && span > 0.0 {
            0.05 * span
        } else if log {
            0.5
        } else if lo == 0.0 {
            1.0
        } else {
            0.1 * lo.abs()
        };
        Ok(Scale {
            log,
            lo: lo - pad,
            hi: hi + pad,
        })
    }

    /// Whether `t` (plot units) lies in the visible range.
    pub fn contains(&self, t: f64) -> bool {
        t >= self.lo && t <= self.hi
    }

    /// Clamp `t` (plot units) into the visible range.
    pub fn clamp(&self, t: f64) -> f64 {
        t.clamp(self.lo, self.hi)
    }

    /// Labelled (bold) and light tick positions, in plot units.
    pub fn ticks(&self) -> (Vec<f64>, Vec<f64>) {
        if !self.log {
            let step = nice_step((self.hi - self.lo) / 6.0);
            return (
                multiples(self.lo, self.hi, step),
                multiples(self.lo, self.hi, step / 5.0),
            );
        }
        let decades = self.hi - self.lo;
        let first = self.lo.ceil();
        let light = |mantissas: &[f64]| -> Vec<f64> {
            let mut out = Vec::new();
            let mut e = self.lo.floor();
            while e <= self.hi && out.len() < 10_000 {
                for m in mantissas {
                    let t = e + m.log10();
                    if self.contains(t) {
                        out.push(t);
                    }
                }
                e += 1.0;
            }
            out
        };
        if decades >= 1.0 {
            let every = (decades / 8.0).ceil().max(1.0);
            let mut bold = Vec::new();
            let mut e = first;
            while e <= self.hi && bold.len() < 10_000 {
                bold.push(e);
                e += every;
            }
            let minor = if every > 1.0 {
                multiples(self.lo, self.hi, 1.0)
            } else {
                light(&[2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
            };
            if bold.len() >= 2 {
                return (bold, minor);
            }
        }
        for set in [
            &[1.0, 2.0, 5.0][..],
            &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
        ] {
            let bold = light(set);
            if bold.len() >= 2 {
                return (bold, Vec::new());
            }
        }
        // Less than a factor ~1.1: linear ticks of the values themselves.
        let (a, b) = (10f64.powf(self.lo), 10f64.powf(self.hi));
        let bold = multiples(a, b, nice_step((b - a) / 5.0))
            .into_iter()
            .filter_map(|v| to_plot(true, v))
            .filter(|t| self.contains(*t))
            .collect();
        (bold, Vec::new())
    }

    /// The tick label of `t` (plot units).
    pub fn label(&self, t: f64) -> String {
        fmt_tick(if self.log { 10f64.powf(t) } else { t })
    }
}

/// A "nice" step (1, 2 or 5 times a power of ten) close to `raw`.
fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = if norm < 1.5 {
        1.0
    } else if norm < 3.0 {
        2.0
    } else if norm < 7.0 {
        5.0
    } else {
        10.0
    };
    m * mag
}

/// The multiples of `step` in `[lo, hi]` (at most 10 000 of them).
fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let (k0, k1) = ((lo / step).ceil(), (hi / step).floor());
    if !(k0.is_finite() && k1.is_finite()) || k1 - k0 > 10_000.0 {
        return Vec::new();
    }
    let mut out = Vec::new();
    let mut k = k0;
    while k <= k1 {
        out.push(k * step);
        k += 1.0;
    }
    out
}

/// A compact tick label: at most six significant digits, trailing zeros
/// dropped, plain decimals for 1e-3 ≤ |x| < 1e5, else `1.5e-7` style.
pub(crate) fn fmt_tick(x: f64) -> String {
    if x == 0.0 {
        return "0".to_string();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let s = format!("{x:.5e}");
    let (mant, exp) = s.split_once('e').unwrap_or((s.as_str(), "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let neg = mant.starts_with('-');
    let digits: String = mant.chars().filter(char::is_ascii_digit).collect();
    let digits = digits.trim_end_matches('0');
    let digits = if digits.is_empty() { "0" } else { digits };
    let mut out = String::new();
    if neg {
        out.push('-');
    }
    if (-3..=4).contains(&exp) {
        if exp >= 0 {
            let int_len = exp as usize + 1;
            if digits.len() <= int_len {
                out.push_str(digits);
                out.extend(std::iter::repeat_n('0', int_len - digits.len()));
            } else {
                out.push_str(&digits[..int_len]);
                out.push('.');
                out.push_str(&digits[int_len..]);
            }
        } else {
            out.push_str("0.");
            out.extend(std::iter::repeat_n('0', (-exp - 1) as usize));
            out.push_str(digits);
        }
    } else {
        out.push_str(&digits[..1]);
        if digits.len() > 1 {
            out.push('.');
            out.push_str(&digits[1..]);
        }
        out.push('e');
        out.push_str(&exp.to_string());
    }
    out
}

/// A segment clipped to the visible rectangle.
struct Clipped {
    start: (f64, f64),
    end: (f64, f64),
    moved_start: bool,
    moved_end: bool,
}

/// Clip the segment `a`–`b` (plot units) to the visible rectangle
/// (Liang–Barsky). Returns the clipped ends and whether each end was moved.
fn clip_segment(a: (f64, f64), b: (f64, f64), x: &Scale, y: &Scale) -> Option<Clipped> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - x.lo),
        (dx, x.hi - a.0),
        (-dy, a.1 - y.lo),
        (dy, y.hi - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                if r > t1 {
                    return None;
                }
                t0 = t0.max(r);
            } else {
                if r < t0 {
                    return None;
                }
                t1 = t1.min(r);
            }
        }
    }
    let at = |t: f64| (a.0 + t * dx, a.1 + t * dy);
    Some(Clipped {
        start: at(t0),
        end: at(t1),
        moved_start: t0 > 0.0,
        moved_end: t1 < 1.0,
    })
}

/// Split a sequence of points (plot units; `None` = not drawable) into
/// polylines clipped to the visible rectangle. Gaps break the line.
pub(crate) fn polylines(
    points: &[Option<(f64, f64)>],
    x: &Scale,
    y: &Scale,
) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let flush = |cur: &mut Vec<(f64, f64)>, out: &mut Vec<Vec<(f64, f64)>>| {
        if cur.len() >= 2 {
            out.push(std::mem::take(cur));
        } else {
            cur.clear();
        }
    };
    for w in points.windows(2) {
        match (w[0], w[1]) {
            (Some(a), Some(b)) => match clip_segment(a, b, x, y) {
                Some(c) => {
                    if c.moved_start || cur.is_empty() {
                        flush(&mut cur, &mut out);
                        cur.push(c.start);
                    }
                    cur.push(c.end);
                    if c.moved_end {
                        flush(&mut cur, &mut out);
                    }
                }
                None => flush(&mut cur, &mut out),
            },
            _ => flush(&mut cur, &mut out),
        }
    }
    flush(&mut cur, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_compact() {
        assert_eq!(fmt_tick(0.30000000000000004), "0.3");
        assert_eq!(fmt_tick(1.0000000000000001e-7), "1e-7");
        assert_eq!(fmt_tick(-2.5e-10), "-2.5e-10");
        assert_eq!(fmt_tick(12000.0), "12000");
        assert_eq!(fmt_tick(0.001), "0.001");
        assert_eq!(fmt_tick(1e5), "1e5");
        assert_eq!(fmt_tick(0.0), "0");
    }

    #[test]
    fn auto_range_has_margins_and_log_skips_non_positive() {
        let ax = Axis::linear("x");
        let s = Scale::resolve(&ax, "x", [0.0, 10.0].into_iter()).unwrap();
        assert_eq!((s.lo, s.hi), (-0.5, 10.5));
        let lg = Axis::log("y");
        let s = Scale::resolve(&lg, "y", [0.0, -1.0, 1e-8, 1e-6].into_iter()).unwrap();
        assert!(
            (s.lo + 8.1).abs() < 1e-12 && (s.hi + 5.9).abs() < 1e-12,
            "{s:?}"
        );
        let s = Scale::resolve(&lg, "y", [0.0].into_iter()).unwrap();
        assert_eq!((s.lo, s.hi), (0.0, 1.0));
        let s = Scale::resolve(&ax, "x", [3.0, 3.0].into_iter()).unwrap();
        assert!((s.lo - 2.7).abs() < 1e-12 && (s.hi - 3.3).abs() < 1e-12);
        let bad = Axis::log("t").with_range(0.0, 1.0);
        let e = Scale::resolve(&bad, "x", std::iter::empty())
            .unwrap_err()
            .to_string();
        assert!(e.contains("'t'") && e.contains("> 0"), "{e}");
    }

    #[test]
    fn ticks_cover_the_range() {
        let lin = Scale {
            log: false,
            lo: -0.5,
            hi: 10.5,
        };
        let (bold, _) = lin.ticks();
        assert_eq!(bold, vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let lg = Scale {
            log: true,
            lo: -8.1,
            hi: -5.9,
        };
        let (bold, light) = lg.ticks();
        assert_eq!(bold, vec![-8.0, -7.0, -6.0]);
        assert!(light.len() > 10);
        let narrow = Scale {
            log: true,
            lo: 0.0,
            hi: 0.5,
        };
        assert!(narrow.ticks().0.len() >= 2);
        let tiny = Scale {
            log: true,
            lo: 0.0,
            hi: 0.01,
        };
        assert!(tiny.ticks().0.len() >= 2);
        let wide = Scale {
            log: true,
            lo: -30.0,
            hi: 5.0,
        };
        assert!(wide.ticks().0.len() <= 9);
    }

    #[test]
    fn clipping_breaks_lines_at_the_edges() {
        let s = Scale {
            log: false,
            lo: 0.0,
            hi: 1.0,
        };
        let pts = [
            Some((0.5, 0.5)),
            Some((1.5, 0.5)),
            Some((0.5, 0.25)),
            None,
            Some((0.1, 0.1)),
            Some((0.2, 0.2)),
        ];
        let lines = polylines(&pts, &s, &s);
        assert_eq!(lines.len(), 3);
        assert_eq!(lines[0], vec![(0.5, 0.5), (1.0, 0.5)]);
        assert_eq!(lines[1][0].0, 1.0);
        assert_eq!(lines[2], vec![(0.1, 0.1), (0.2, 0.2)]);
        assert!(polylines(&[Some((2.0, 2.0)), Some((3.0, 3.0))], &s, &s).is_empty());
    }
}
