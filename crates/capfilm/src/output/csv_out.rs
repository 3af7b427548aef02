//! Whole-file CSV outputs and the positions reader.
//!
//! * `final.csv`: `id,x_m,y_m,radius_m`, positions wrapped into the box when
//!   periodic ([`write_positions`]).
//! * generic tables such as `rdf.csv` (`r_over_d,g`) and study outputs
//!   ([`write_table`], read back by [`read_table`]).
//! * [`read_positions`]: a configuration for `capfilm analyze`.
//!
//! Every file is written atomically ([`write_atomic`]); floats use the
//! round-trip `{:e}` format of [`super::format`].

use std::path::Path;

use super::atomic::write_atomic;
use super::format::{csv_header_line, push_f64};
use crate::error::{Error, Result};
use crate::system::SimBox;

/// The header of `final.csv`.
pub const POSITIONS_HEADER: [&str; 4] = ["id", "x_m", "y_m", "radius_m"];

/// Write `final.csv` (columns `id,x_m,y_m,radius_m`, id = 0-based index),
/// positions wrapped into the box when it is periodic.
pub fn write_positions(
    path: &Path,
    points: &[[f64; 2]],
    radii: &[f64],
    bbox: &SimBox,
) -> Result<()> {
    if points.len() != radii.len() {
        return Err(Error::Input(format!(
            "cannot write '{}': {} positions but {} radii",
            path.display(),
            points.len(),
            radii.len()
        )));
    }
    let mut out = csv_header_line(&POSITIONS_HEADER);
    for (i, (p, &r)) in points.iter().zip(radii).enumerate() {
        let w = bbox.wrap(*p);
        out.push_str(&i.to_string());
        for v in [w[0], w[1], r] {
            out.push(',');
            push_f64(&mut out, v);
        }
        out.push('\n');
    }
    write_atomic(path, out.as_bytes())
}

/// Write a table of floats with the given header, atomically. Every row
/// must have as many values as the header has columns.
pub fn write_table(path: &Path, header: &[&str], rows: &[Vec<f64>]) -> Result<()> {
    let mut out = csv_header_line(header);
    for (k, row) in rows.iter().enumerate() {
        if row.len() != header.len() {
            return Err(Error::Input(format!(
                "cannot write '{}': row {} has {} values but the header has {} columns",
                path.display(),
                k + 1,
                row.len(),
                header.len()
            )));
        }
        for (j, &v) in row.iter().enumerate() {
            if j > 0 {
                out.push(',');
            }
            push_f64(&mut out, v);
        }
        out.push('\n');
    }
    write_atomic(path, out.as_bytes())
}

/// Parsed CSV: the header and the records with their 1-based line numbers.
struct Parsed {
    header: Vec<String>,
    records: Vec<(u64, csv::StringRecord)>,
}

/// Read `path` as CSV with a header (`kind` names the file in messages).
fn parse_csv(path: &Path, kind: &str) -> Result<Parsed> {
    let bytes = std::fs::read(path).map_err(|e| Error::io("read", path, e))?;
    let bad = |line: u64, what: String| {
        Error::Input(format!("{kind} '{}' line {line}: {what}", path.display()))
    };
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(bytes.as_slice());
    let csv_err = |e: csv::Error| {
        let line = e.position().map_or(1, |p| p.line());
        let what = match e.kind() {
            csv::ErrorKind::Utf8 { .. } => "is not valid UTF-8 text".to_string(),
            _ => format!("is not valid CSV ({e})"),
        };
        bad(line, what)
    };
    let header: Vec<String> = rdr
        .headers()
        .map_err(csv_err)?
        .iter()
        .map(str::to_string)
        .collect();
    if header.iter().all(String::is_empty) {
        return Err(Error::Input(format!(
            "{kind} '{}' is empty: a header line naming the columns is required",
            path.display()
        )));
    }
    let mut records = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(csv_err)?;
        let line = rec.position().map_or(0, |p| p.line());
        if rec.len() != header.len() {
            return Err(bad(
                line,
                format!(
                    "has {} fields but the header has {} columns",
                    rec.len(),
                    header.len()
                ),
            ));
        }
        records.push((line, rec));
    }
    Ok(Parsed { header, records })
}

/// Index of each wanted column in `header`, or an error naming the first
/// one missing (or duplicated).
fn column_indices(
    path: &Path,
    kind: &str,
    header: &[String],
    wanted: &[&str],
) -> Result<Vec<usize>> {
    wanted
        .iter()
        .map(|w| {
            let mut hits = header.iter().enumerate().filter(|(_, h)| h == w);
            match (hits.next(), hits.next()) {
                (Some((i, _)), None) => Ok(i),
                (None, _) => Err(Error::Input(format!(
                    "{kind} '{}' line 1: missing column '{w}' (the header has {}; required: {})",
                    path.display(),
                    header.join(", "),
                    wanted.join(", ")
                ))),
                (Some(_), Some(_)) => Err(Error::Input(format!(
                    "{kind} '{}' line 1: column '{w}' appears more than once",
                    path.display()
                ))),
            }
        })
        .collect()
}

/// Parse one field as a finite float.
fn finite_field(path: &Path, kind: &str, line: u64, column: &str, text: &str) -> Result<f64> {
    let v: f64 = text.parse().map_err(|_| {
        Error::Input(format!(
            "{kind} '{}' line {line}: column {column} value '{text}' is not a number",
            path.display()
        ))
    })?;
    if !v.is_finite() {
        return Err(Error::Input(format!(
            "{kind} '{}' line {line}: column {column} value '{text}' is not finite",
            path.display()
        )));
    }
    Ok(v)
}

/// Read a configuration: a CSV with a header holding the columns `x_m`,
/// `y_m` and `radius_m` in any order (other columns, such as `id`, are
/// ignored; lines starting with `#` are comments). Returns the positions and
/// the radii. Errors name the file, the line and the problem: empty file,
/// missing column, wrong field count, a value that is not a number or not
/// finite, a radius ≤ 0, no data rows.
pub fn read_positions(path: &Path) -> Result<(Vec<[f64; 2]>, Vec<f64>)> {
    const KIND: &str = "positions file";
    let parsed = parse_csv(path, KIND)?;
    let cols = column_indices(path, KIND, &parsed.header, &["x_m", "y_m", "radius_m"])?;
    if parsed.records.is_empty() {
        return Err(Error::Input(format!(
            "{KIND} '{}' has a header but no particle rows",
            path.display()
        )));
    }
    let mut points = Vec::with_capacity(parsed.records.len());
    let mut radii = Vec::with_capacity(parsed.records.len());
    for (line, rec) in &parsed.records {
        let field = |k: usize, name: &str| {
            finite_field(path, KIND, *line, name, rec.get(cols[k]).unwrap_or(""))
        };
        let x = field(0, "x_m")?;
        let y = field(1, "y_m")?;
        let r = field(2, "radius_m")?;
        if r <= 0.0 {
            return Err(Error::Input(format!(
                "{KIND} '{}' line {line}: radius_m = {r:e} must be > 0",
                path.display()
            )));
        }
        points.push([x, y]);
        radii.push(r);
    }
    Ok((points, radii))
}

/// Read a table of floats written by [`write_table`] (or any CSV with a
/// header and numeric fields; `NaN`/`inf` are accepted). Returns the header
/// and the rows.
pub fn read_table(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>)> {
    const KIND: &str = "table";
    let parsed = parse_csv(path, KIND)?;
    let mut rows = Vec::with_capacity(parsed.records.len());
    for (line, rec) in &parsed.records {
        let row = rec
            .iter()
            .zip(&parsed.header)
            .map(|(text, column)| {
                text.parse::<f64>().map_err(|_| {
                    Error::Input(format!(
                        "{KIND} '{}' line {line}: column {column} value '{text}' is not a number",
                        path.display()
                    ))
                })
            })
            .collect::<Result<Vec<f64>>>()?;
        rows.push(row);
    }
    Ok((parsed.header, rows))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::Boundary;

    fn write(dir: &tempfile::TempDir, name: &str, text: &str) -> std::path::PathBuf {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn positions_round_trip_wrapped() {
        let d = tempfile::tempdir().unwrap();
        let b = SimBox::new(1e-6, Boundary::Periodic);
        let pts = vec![[1.0 / 3.0 * 1e-6, 2e-7], [-1e-7, 1.05e-6]];
        let radii = vec![1e-7, 8.000000000000001e-8];
        let p = d.path().join("final.csv");
        write_positions(&p, &pts, &radii, &b).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.starts_with("id,x_m,y_m,radius_m\n0,"));
        let (back, r) = read_positions(&p).unwrap();
        assert_eq!(r, radii);
        assert_eq!(back[0], pts[0]);
        assert_eq!(back[1], b.wrap(pts[1]));
        assert!(back[1][0] > 0.0 && back[1][1] < 1e-6);
        assert!(write_positions(&p, &pts, &radii[..1], &b).is_err());
    }

    #[test]
    fn any_column_order_and_extra_columns() {
        let d = tempfile::tempdir().unwrap();
        let p = write(
            &d,
            "p.csv",
            "# a comment\nradius_m, note ,y_m,x_m\n1e-7,a,2e-6,3e-6\n\n8e-8,b,0,1e-6\n",
        );
        let (pts, r) = read_positions(&p).unwrap();
        assert_eq!(pts, vec![[3e-6, 2e-6], [1e-6, 0.0]]);
        assert_eq!(r, vec![1e-7, 8e-8]);
    }

    fn err(text: &str) -> String {
        let d = tempfile::tempdir().unwrap();
        let p = write(&d, "bad.csv", text);
        read_positions(&p).unwrap_err().to_string()
    }

    #[test]
    fn bad_input_is_one_clear_sentence() {
        let e = err("");
        assert!(e.contains("bad.csv") && e.contains("is empty"), "{e}");
        let e = err("x_m,y_m\n1,2\n");
        assert!(
            e.contains("line 1") && e.contains("missing column 'radius_m'"),
            "{e}"
        );
        let e = err("x_m,y_m,radius_m\n1,2,1e-7\n1,abc,1e-7\n");
        assert!(
            e.contains("line 3") && e.contains("y_m value 'abc' is not a number"),
            "{e}"
        );
        let e = err("x_m,y_m,radius_m\n1,2,1e-7\n1,2,inf\n");
        assert!(e.contains("line 3") && e.contains("not finite"), "{e}");
        let e = err("x_m,y_m,radius_m\n1,2,0\n");
        assert!(e.contains("line 2") && e.contains("must be > 0"), "{e}");
        let e = err("x_m,y_m,radius_m\n1,2\n");
        assert!(e.contains("line 2") && e.contains("2 fields"), "{e}");
        let e = err("x_m,y_m,radius_m\n");
        assert!(e.contains("no particle rows"), "{e}");
        let e = err("x_m,x_m,y_m,radius_m\n1,1,2,3\n");
        assert!(e.contains("more than once"), "{e}");
        assert!(!e.contains('\n'));
        let d = tempfile::tempdir().unwrap();
        let e = read_positions(&d.path().join("none.csv"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot read") && e.contains("none.csv"), "{e}");
    }

    #[test]
    fn tables_round_trip() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("rdf.csv");
        let rows = vec![vec![0.05, 0.0], vec![0.15, 1.0 / 7.0]];
        write_table(&p, &["r_over_d", "g"], &rows).unwrap();
        let (h, back) = read_table(&p).unwrap();
        assert_eq!(h, vec!["r_over_d", "g"]);
        assert_eq!(back, rows);
        assert!(write_table(&p, &["a"], &rows).is_err());
    }
}
