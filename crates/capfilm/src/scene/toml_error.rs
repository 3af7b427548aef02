//! TOML syntax errors that say where: every entry point that parses TOML
//! (scene files, `--set` values, the scene stored in a checkpoint, sweep
//! files) reports a syntax error through [`describe`], as one line that
//! names the line and column (1-based, columns in characters) and shows the
//! offending line:
//!
//! ```text
//! scene file 'x.toml' is not valid TOML at line 2, column 11: unclosed table, expected `]`; line 2 reads `[particles`
//! ```

use super::Scene;
use crate::error::{Error, Result};

/// Longest stretch of the offending line shown, in characters.
const SHOWN_CHARS: usize = 72;

/// One-line description of the TOML error `err` found while parsing `text`;
/// `label` names what was parsed (e.g. `scene file 'x.toml'`, `sweep file
/// 's.toml'`) and starts the sentence.
pub fn describe(label: &str, text: &str, err: &toml::de::Error) -> String {
    describe_span(label, text, err.span(), err.message())
}

/// [`describe`] for an error at byte range `span` of `text` (None: the error
/// has no place, as for errors of a value built in memory).
pub fn describe_span(
    label: &str,
    text: &str,
    span: Option<std::ops::Range<usize>>,
    message: &str,
) -> String {
    let msg = message.split_whitespace().collect::<Vec<_>>().join(" ");
    let Some(span) = span else {
        return format!("{label} is not valid TOML: {msg}");
    };
    let (line, column, line_text) = locate(text, span.start);
    let shown = if line_text.is_empty() {
        "(it is empty: the text ended early)".to_string()
    } else {
        format!("reads `{}`", window(&line_text, column))
    };
    format!("{label} is not valid TOML at line {line}, column {column}: {msg}; line {line} {shown}")
}

/// Parse `text` as a TOML table, describing a syntax error with [`describe`].
pub fn parse_table(label: &str, text: &str) -> Result<toml::Table> {
    text.parse::<toml::Table>()
        .map_err(|e| Error::Scene(describe(label, text, &e)))
}

/// A scene from TOML text that is not a file the user wrote, e.g. the scene
/// stored in a checkpoint: syntax errors start with `label`, errors of keys
/// and values name `origin` as scene errors do.
pub fn scene_from_labelled_toml(text: &str, label: &str, origin: &str) -> Result<Scene> {
    Scene::from_table(parse_table(label, text)?, origin)
        .map_err(|e| with_key_place(e, origin, text, &[]))
}

/// The value of a `--set key.path=VALUE` flag (`set` is the whole flag
/// argument, `raw` its trimmed VALUE): VALUE parsed as TOML; a bare word
/// that is not valid TOML is the string itself, unless VALUE opens or closes
/// like TOML (`[`, `{`, `"`, `'`) and so was meant as TOML: then its syntax
/// error is reported with its column in VALUE.
pub fn parse_set_value(set: &str, raw: &str) -> Result<toml::Value> {
    const PREFIX: &str = "v = ";
    let doc = format!("{PREFIX}{raw}");
    match doc.parse::<toml::Table>() {
        Ok(mut t) => Ok(t.remove("v").unwrap_or(toml::Value::String(raw.into()))),
        Err(e) if looks_like_toml(raw) => {
            let span = e
                .span()
                .map(|s| s.start.saturating_sub(PREFIX.len())..s.end.saturating_sub(PREFIX.len()));
            Err(Error::Scene(describe_span(
                &format!("--set '{set}': the value"),
                raw,
                span,
                e.message(),
            )))
        }
        Err(_) => Ok(toml::Value::String(raw.to_string())),
    }
}

/// Whether a `--set` value was meant as TOML rather than as a bare word.
fn looks_like_toml(raw: &str) -> bool {
    const OPEN: [char; 4] = ['[', '{', '"', '\''];
    const CLOSE: [char; 4] = [']', '}', '"', '\''];
    raw.starts_with(OPEN) || raw.ends_with(CLOSE)
}

/// Where the key `path` (dotted, e.g. `particles.count`) sits in the TOML
/// `text`: line, column and that line (see [`locate`]); None when the text
/// does not parse or does not hold the key.
pub fn key_place(text: &str, path: &str) -> Option<(usize, usize, String)> {
    let root = toml::de::DeTable::parse(text).ok()?;
    let mut table = root.get_ref();
    let parts: Vec<&str> = path.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let (key, value) = table.iter().find(|(k, _)| k.get_ref() == part)?;
        if i + 1 == parts.len() {
            return Some(locate(text, key.span().start));
        }
        match value.get_ref() {
            toml::de::DeValue::Table(t) => table = t,
            _ => return None,
        }
    }
    None
}

/// A scene error about a key of the scene file `text` (unknown key, not a
/// table, a value of the wrong type) with the key's line and column added;
/// `overridden` are the `--set` key paths (a key they set or replace is not
/// where the file has it, so gets no place). Other errors are returned
/// unchanged.
pub fn with_key_place(err: Error, origin: &str, text: &str, overridden: &[&str]) -> Error {
    let Error::Scene(msg) = &err else {
        return err;
    };
    let Some(path) = named_key(msg, origin) else {
        return err;
    };
    let touches = |p: &&str| {
        *p == path || path.starts_with(&format!("{p}.")) || p.starts_with(&format!("{path}."))
    };
    if overridden.iter().any(touches) {
        return err;
    }
    match key_place(text, path) {
        Some((line, column, line_text)) => Error::Scene(format!(
            "{msg}; the key is at line {line}, column {column}: `{}`",
            window(&line_text, column)
        )),
        None => err,
    }
}

/// The key path a scene-file error of `Scene::from_table` names.
fn named_key<'m>(msg: &'m str, origin: &str) -> Option<&'m str> {
    let rest = msg.strip_prefix(&format!("scene file '{origin}': "))?;
    let quoted = |after: &str| {
        let r = rest.strip_prefix(after)?;
        r.split_once('\'').map(|(p, _)| p)
    };
    let path = quoted("unknown key '")
        .or_else(|| quoted("key '"))
        .or_else(|| rest.split_once(" = ").map(|(p, _)| p))?;
    let bare = |c: char| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.';
    (!path.is_empty() && path.chars().all(bare)).then_some(path)
}

/// 1-based line and column (in characters) of byte `at` of `text`, and that
/// line without its line ending, control characters shown as spaces.
pub fn locate(text: &str, at: usize) -> (usize, usize, String) {
    let mut at = at.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    let before = &text[..at];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let column = text[start..at].chars().count() + 1;
    let rest = &text[start..];
    let end = rest.find('\n').unwrap_or(rest.len());
    let line_text = rest[..end]
        .trim_end_matches('\r')
        .chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect();
    (line, column, line_text)
}

/// At most [`SHOWN_CHARS`] characters of `line` around `column`, with `…`
/// where it was cut.
fn window(line: &str, column: usize) -> String {
    let chars: Vec<char> = line.chars().collect();
    if chars.len() <= SHOWN_CHARS {
        return line.to_string();
    }
    let from = column
        .saturating_sub(SHOWN_CHARS / 2)
        .min(chars.len() - SHOWN_CHARS);
    let to = from + SHOWN_CHARS;
    let mut s = String::new();
    if from > 0 {
        s.push('…');
    }
    s.extend(&chars[from..to]);
    if to < chars.len() {
        s.push('…');
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err_of(text: &str) -> String {
        let e = text.parse::<toml::Table>().unwrap_err();
        describe("sweep file 's.toml'", text, &e)
    }

    #[test]
    fn names_line_and_column_and_shows_the_line() {
        let m = err_of("name = \"x\"\n[particles\ncount = 3\n");
        assert!(
            m.starts_with("sweep file 's.toml' is not valid TOML at line 2, column 11: "),
            "{m}"
        );
        assert!(m.ends_with("; line 2 reads `[particles`"), "{m}");
        assert!(!m.contains('\n'), "{m}");
        let m = err_of("[a]\nx = 1\ny = = 3\n");
        assert!(m.contains("at line 3, column 5"), "{m}");
        assert!(m.ends_with("line 3 reads `y = = 3`"), "{m}");
    }

    #[test]
    fn columns_count_characters_and_crlf_is_not_shown() {
        let m = err_of("name = \"µµ\"\r\nseed = = 2\r\n");
        assert!(m.contains("at line 2, column 8"), "{m}");
        assert!(m.ends_with("reads `seed = = 2`"), "{m}");
        let m = err_of("name = \"µµ\" x\n");
        assert!(m.contains("at line 1, column 13"), "{m}");
    }

    #[test]
    fn error_at_the_end_and_long_lines() {
        let m = err_of("a = [1,\n");
        assert!(m.contains("at line 1, column 8"), "{m}");
        assert!(m.ends_with("line 1 reads `a = [1,`"), "{m}");
        let m = describe_span("x", "a = 1\n", Some(6..6), "ended");
        assert!(
            m.contains("at line 2, column 1: ended; line 2 (it is empty"),
            "{m}"
        );
        let ones = vec!["1"; 100].join(", ");
        let long = format!("a = [{ones}, x, {ones}]\n");
        let m = err_of(&long);
        let col = long.find('x').unwrap() + 1;
        assert!(m.contains(&format!("at line 1, column {col}")), "{m}");
        let shown = m.split('`').nth(1).unwrap();
        assert_eq!(shown.chars().count(), SHOWN_CHARS + 2, "{m}");
        assert!(shown.starts_with('…') && shown.ends_with('…'), "{m}");
        assert!(shown.contains("1, x, 1"), "{m}");
        // the column is in the middle of what is shown
        let x_at = shown.chars().position(|c| c == 'x').unwrap();
        assert!(x_at.abs_diff(SHOWN_CHARS / 2) <= 2, "{m}");
    }

    #[test]
    fn set_values_meant_as_toml_are_errors_with_a_column() {
        let e = parse_set_value("particles.count=[1", "[1").unwrap_err();
        let m = e.to_string();
        assert!(
            m.starts_with(
                "--set 'particles.count=[1': the value is not valid TOML at line 1, column 3: "
            ),
            "{m}"
        );
        assert!(m.ends_with("line 1 reads `[1`"), "{m}");
        let m = parse_set_value("s.r=[1e-7, 2e-7", "[1e-7, 2e-7")
            .unwrap_err()
            .to_string();
        assert!(m.contains("line 1, column 12"), "{m}");
        let m = parse_set_value("name=\"abc", "\"abc")
            .unwrap_err()
            .to_string();
        assert!(m.contains("line 1, column"), "{m}");
        let m = parse_set_value("x=1, 2]", "1, 2]").unwrap_err().to_string();
        assert!(m.contains("line 1, column 2"), "{m}");
        // bare words and valid TOML are unchanged
        let v = |raw: &str| parse_set_value("k=v", raw).unwrap();
        assert_eq!(v("bessel"), toml::Value::String("bessel".into()));
        assert_eq!(
            v("verlet-explicit"),
            toml::Value::String("verlet-explicit".into())
        );
        assert_eq!(v("my run"), toml::Value::String("my run".into()));
        assert_eq!(v("1e-7"), toml::Value::Float(1e-7));
        assert_eq!(v("\"rk4\""), toml::Value::String("rk4".into()));
        assert_eq!(
            v("[1, 2]"),
            toml::Value::Array(vec![toml::Value::Integer(1), toml::Value::Integer(2)])
        );
    }

    #[test]
    fn keys_are_found_with_their_line() {
        let t = "name = \"x\"\n\n[particles]\n  count = \"many\"\n[solverr]\nm = 1\n";
        assert_eq!(
            key_place(t, "particles.count"),
            Some((4, 3, "  count = \"many\"".into()))
        );
        assert_eq!(key_place(t, "solverr"), Some((5, 2, "[solverr]".into())));
        assert_eq!(key_place(t, "name"), Some((1, 1, "name = \"x\"".into())));
        assert_eq!(key_place(t, "particles.nope"), None);
        assert_eq!(key_place(t, "name.x"), None);
        assert_eq!(key_place("[a", "a"), None);
        let e = Error::Scene("scene file 'f': particles.count = \"many\" is not allowed: x".into());
        let m = with_key_place(e, "f", t, &[]).to_string();
        assert!(
            m.ends_with("is not allowed: x; the key is at line 4, column 3: `  count = \"many\"`"),
            "{m}"
        );
        let e = Error::Scene("scene file 'f': unknown key 'solverr' (allowed here: a, b)".into());
        let m = with_key_place(e, "f", t, &[]).to_string();
        assert!(
            m.ends_with("the key is at line 5, column 2: `[solverr]`"),
            "{m}"
        );
        // a key a --set replaced is not where the file has it
        let e = Error::Scene("scene file 'f': particles.count = 3 is not allowed: x".into());
        let m = with_key_place(e, "f", t, &["particles.count"]).to_string();
        assert!(!m.contains("line"), "{m}");
        let e = Error::Scene("scene file 'f': particles.coverage = 0.9 is out of range".into());
        assert!(!with_key_place(e, "f", t, &[]).to_string().contains("line"));
    }

    #[test]
    fn locate_is_safe_anywhere() {
        let t = "ab\nµc";
        for at in 0..=t.len() + 3 {
            let (l, c, s) = locate(t, at);
            assert!(l >= 1 && c >= 1 && !s.contains('\n'));
        }
        assert_eq!(locate(t, 5), (2, 2, "µc".to_string()));
        assert_eq!(
            describe_span("x", t, None, "bad"),
            "x is not valid TOML: bad"
        );
    }
}
