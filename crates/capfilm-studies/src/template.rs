//! Study reports rendered from templates (docs/DESIGN.md §13): a study
//! returns a typed, serialisable result; its REPORT.md is a MiniJinja
//! template (the prose) filled with that result (the numbers).
//!
//! Every template gets the same number filters, so a number is formatted
//! the same way in every report and the templates do no arithmetic:
//!
//! | filter | output | Rust equivalent |
//! | --- | --- | --- |
//! | `x \| sci(d)` | `1.23e-10` (d significant digits; 0 as `0`) | [`crate::report::sci`] |
//! | `x \| fixed(d)` | `12.35` (d decimals) | `format!("{:.d$}", x)` |
//! | `x \| percent(d)` | `1.25` for 0.0125 (100 x, d decimals) | `format!("{:.d$}", 100.0 * x)` |
//! | `x \| pct` | `+1.25 %` (signed, 2 decimals) | `format!("{:+.2} %", 100.0 * x)` |
//! | `x \| exp(d)` | `1.23e-10` (d decimals; 0 as `0.00e0`) | `format!("{:.d$e}", x)` |
//! | `x \| signed(d)` | `+1.25`, `-0.50` (sign always, d decimals) | `format!("{:+.d$}", x)` |
//! | `x \| duration` | `12 µs`, `3.4 ms`, `1.25 s` (a wall time, unit by size) | [`duration`] |
//! | `x \| num` | `0.4`, `1`, `1e-10` (shortest round-trip) | `format!("{x}")` / `{x:e}` for sci=true |
//!
//! Blocks (`{% ... %}`) on a line of their own leave no blank line
//! (trim_blocks, lstrip_blocks); nothing is HTML-escaped.

use capfilm::error::{Error, Result};
use minijinja::syntax::SyntaxConfig;
use minijinja::value::Serde;
use minijinja::{AutoEscape, Environment, Value};
use serde::Serialize;

/// The environment every study report is rendered in: the number filters,
/// no auto-escaping, block tags trimmed, the trailing newline kept.
pub fn environment() -> Result<Environment<'static>> {
    let mut env = Environment::new();
    env.set_auto_escape_callback(|_| AutoEscape::None);
    let syntax = SyntaxConfig::builder()
        .trim_blocks(true)
        .lstrip_blocks(true)
        .keep_trailing_newline(true)
        .build()
        .map_err(|e| Error::Input(format!("report template syntax: {e:#}")))?;
    env.set_syntax(syntax);
    env.add_filter("sci", |x: f64, digits: usize| crate::report::sci(x, digits));
    env.add_filter("fixed", |x: f64, digits: usize| format!("{x:.digits$}"));
    env.add_filter("percent", |x: f64, digits: usize| {
        format!("{:.*}", digits, 100.0 * x)
    });
    env.add_filter("exp", |x: f64, digits: usize| format!("{x:.digits$e}"));
    env.add_filter("signed", |x: f64, digits: usize| format!("{x:+.digits$}"));
    env.add_filter("duration", duration);
    env.add_filter("pct", |x: f64| format!("{:+.2} %", 100.0 * x));
    env.add_filter("num", |x: f64, exp: Option<bool>| {
        if exp.unwrap_or(false) {
            format!("{x:e}")
        } else {
            format!("{x}")
        }
    });
    Ok(env)
}

/// A wall time in µs, ms or s (`12 µs`, `3.4 ms`, `1.25 s`).
pub fn duration(t: f64) -> String {
    if t < 1e-3 {
        format!("{:.0} µs", t * 1e6)
    } else if t < 1.0 {
        format!("{:.1} ms", t * 1e3)
    } else {
        format!("{t:.2} s")
    }
}

/// Render the template `source` (named `name` in error messages) with `ctx`.
pub fn render<T: Serialize>(name: &str, source: &str, ctx: &T) -> Result<String> {
    let err = |e: minijinja::Error| Error::Input(format!("report template {name}: {e:#}"));
    let mut env = environment()?;
    env.add_template(name, source).map_err(err)?;
    let tmpl = env.get_template(name).map_err(err)?;
    tmpl.render(Value::from(Serde(ctx))).map_err(err)
}

#[cfg(test)]
mod tests {
    use super::render;

    /// The filters print exactly what the Rust format strings print.
    #[test]
    fn filters_match_rust_formatting() {
        let x = 4.3812345e-11_f64;
        let ctx = serde_json::json!({ "x": x, "r": 0.012345, "k": 0.3, "z": 0.0, "one": 1.0 });
        let out = render(
            "t",
            "{{ x|sci(3) }} {{ r|fixed(2) }} {{ r|percent(1) }} {{ r|pct }} {{ k|num }} {{ z|sci(3) }} {{ one|num }} {{ x|num(true) }} {{ x|exp(4) }} {{ z|exp(2) }} {{ k|signed(2) }}",
            &ctx,
        )
        .unwrap();
        let want = format!(
            "{} {:.2} {:.1} {:+.2} % {} 0 {} {:e} {:.4e} {:.2e} {:+.2}",
            crate::report::sci(x, 3),
            0.012345,
            100.0 * 0.012345,
            100.0 * 0.012345,
            0.3,
            1.0,
            x,
            x,
            0.0,
            0.3
        );
        assert_eq!(out, want);
        assert_eq!(out.split(' ').next(), Some("4.38e-11"));
        let t = render(
            "t",
            "{{ a|duration }}, {{ b|duration }}, {{ c|duration }}",
            &serde_json::json!({ "a": 1.2e-5, "b": 3.4e-3, "c": 1.25 }),
        )
        .unwrap();
        assert_eq!(t, "12 µs, 3.4 ms, 1.25 s");
    }
}
