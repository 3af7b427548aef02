//! Number and field formatting shared by every text output.
//!
//! # Float format
//!
//! Every `f64` is written with Rust's `{:e}` (`LowerExp` without a
//! precision): the *shortest* decimal in scientific notation that parses
//! back to the very same bits, e.g. `1e-7`, `1.2345678901234567e-5`, `0e0`,
//! `-0e0`. SI magnitudes (1e-7 m, 1e-10 s) stay short, and
//! `str::parse::<f64>` (or Python's `float`) recovers the value exactly, so
//! a resumed run that re-formats the same numbers writes the same bytes.
//! Non-finite values are written as `NaN`, `inf` and `-inf`, which both
//! parsers accept. Integers (counters, ids) are written as plain integers.

use std::fmt::Write as _;

/// `x` in the exact round-trip format of every capfilm output (`{:e}`).
pub fn fmt_f64(x: f64) -> String {
    let mut s = String::new();
    push_f64(&mut s, x);
    s
}

/// Append `x` in the round-trip format (`{:e}`) to `buf`.
pub fn push_f64(buf: &mut String, x: f64) {
    // Writing to a String cannot fail.
    let _ = write!(buf, "{x:e}");
}

/// Append `field` to `buf` as one CSV field, quoted (RFC 4180) only when it
/// holds a comma, a quote, a carriage return or a newline.
pub fn push_csv_field(buf: &mut String, field: &str) {
    if field.contains([',', '"', '\n', '\r']) {
        buf.push('"');
        for c in field.chars() {
            if c == '"' {
                buf.push('"');
            }
            buf.push(c);
        }
        buf.push('"');
    } else {
        buf.push_str(field);
    }
}

/// The CSV header line (with its newline) for `columns`.
pub fn csv_header_line(columns: &[&str]) -> String {
    let mut line = String::new();
    for (k, c) in columns.iter().enumerate() {
        if k > 0 {
            line.push(',');
        }
        push_csv_field(&mut line, c);
    }
    line.push('\n');
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_round_trip_bit_exactly() {
        // A deterministic spread of bit patterns (xorshift), plus edge cases.
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut values = vec![
            0.0,
            -0.0,
            1e-7,
            1e-300,
            5e-324,
            f64::MAX,
            f64::MIN_POSITIVE,
            0.1 + 0.2,
            1.0 / 3.0,
        ];
        for _ in 0..20_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let v = f64::from_bits(s);
            if v.is_finite() {
                values.push(v);
            }
        }
        for v in values {
            let text = fmt_f64(v);
            let back: f64 = text.parse().map_err(|e| format!("{text}: {e}")).unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{text}");
        }
        assert_eq!(fmt_f64(1e-7), "1e-7");
        assert_eq!(fmt_f64(0.0), "0e0");
        assert_eq!(fmt_f64(2.5e-10), "2.5e-10");
    }

    #[test]
    fn non_finite_values_parse_back() {
        for v in [f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(fmt_f64(v).parse::<f64>().ok(), Some(v));
        }
        assert!(fmt_f64(f64::NAN).parse::<f64>().is_ok_and(f64::is_nan));
    }

    #[test]
    fn fields_are_quoted_only_when_needed() {
        let mut b = String::new();
        push_csv_field(&mut b, "plain");
        b.push(',');
        push_csv_field(&mut b, "a,\"b\"");
        assert_eq!(b, "plain,\"a,\"\"b\"\"\"");
        assert_eq!(csv_header_line(&["t_s", "iof"]), "t_s,iof\n");
    }
}
