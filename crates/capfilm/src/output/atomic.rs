//! Crash-safe file writing.
//!
//! * [`write_atomic`] replaces a whole file: the bytes go to a temporary
//!   sibling `.NAME.tmp`, are fsynced, and the temporary is renamed over
//!   `NAME`. A run killed at any instant (SIGKILL included) leaves either the
//!   old or the new file, never a torn one.
//! * [`AppendCsv`] is an append-only time series: each row is formatted into
//!   a buffer and handed to the kernel with one `write` call of the complete
//!   line, so a killed run leaves complete rows. (Linux only checks for a
//!   fatal signal between page-cache pages of one `write`, so a row of a few
//!   hundred bytes cannot in practice be cut; a line without its newline, if
//!   ever found, is not counted as a row and is cut off on resume.)
//!   [`AppendCsv::open_truncated`] reopens the file for a resumed run and
//!   cuts it back to the rows written before the checkpoint, so the resumed
//!   file is byte-identical to that of an uninterrupted run.
//!
//! Numbers are formatted as described in [`super::format`].

use std::ffi::OsString;
use std::fs::{self, File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use super::format::{csv_header_line, push_csv_field, push_f64};
use crate::error::{Error, Result};

/// The temporary sibling `dir/.NAME.tmp` used while writing `path`.
fn temp_path(path: &Path) -> Result<PathBuf> {
    let name = path.file_name().ok_or_else(|| {
        Error::Input(format!(
            "cannot write '{}': the path does not name a file",
            path.display()
        ))
    })?;
    let mut tmp = OsString::from(".");
    tmp.push(name);
    tmp.push(".tmp");
    Ok(path.with_file_name(tmp))
}

/// The directory holding `path` ("." for a bare file name).
fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Flush the directory entry of a rename or create to disk. Best effort:
/// some file systems refuse to fsync a directory, and the data itself is
/// already on disk, so a failure here is not reported.
fn sync_dir(dir: &Path) {
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
}

/// Replace `path` with `bytes` atomically: write `.NAME.tmp` in the same
/// directory, fsync it, rename it over `path`, fsync the directory.
/// On failure the temporary is removed and `path` is left untouched.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temp_path(path)?;
    let result = (|| {
        let mut f = File::create(&tmp).map_err(|e| Error::io("create", &tmp, e))?;
        f.write_all(bytes)
            .map_err(|e| Error::io("write", &tmp, e))?;
        f.sync_all().map_err(|e| Error::io("sync", &tmp, e))?;
        drop(f);
        fs::rename(&tmp, path).map_err(|e| Error::io("replace", path, e))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result?;
    sync_dir(parent_dir(path));
    Ok(())
}

/// Open `path` for appending after cutting it to its first `len` bytes,
/// with the cut on disk before any new byte is appended.
pub(crate) fn reopen_truncated(path: &Path, len: u64) -> Result<File> {
    let f = OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(|e| Error::io("open", path, e))?;
    f.set_len(len).map_err(|e| Error::io("truncate", path, e))?;
    f.sync_all().map_err(|e| Error::io("sync", path, e))?;
    Ok(f)
}

/// Reads a text file line by line, keeping the byte offset of the end of the
/// last complete (newline-terminated) line.
pub(crate) struct LineScanner {
    reader: BufReader<File>,
    path: PathBuf,
    /// Byte offset just past the last complete line read.
    pub offset: u64,
    /// Number of complete lines read (1-based number of the last one).
    pub line_no: u64,
    buf: Vec<u8>,
}

impl LineScanner {
    /// Open `path` for scanning.
    pub fn open(path: &Path) -> Result<Self> {
        let f = File::open(path).map_err(|e| Error::io("open", path, e))?;
        Ok(LineScanner {
            reader: BufReader::new(f),
            path: path.to_path_buf(),
            offset: 0,
            line_no: 0,
            buf: Vec::new(),
        })
    }

    /// The next complete line without its newline, or `None` at the end of
    /// the file or before a torn (unterminated) last line.
    pub fn next_line(&mut self) -> Result<Option<&[u8]>> {
        self.buf.clear();
        let n = self
            .reader
            .read_until(b'\n', &mut self.buf)
            .map_err(|e| Error::io("read", &self.path, e))?;
        if n == 0 || self.buf.last() != Some(&b'\n') {
            return Ok(None);
        }
        self.offset += n as u64;
        self.line_no += 1;
        self.buf.pop();
        if self.buf.last() == Some(&b'\r') {
            self.buf.pop();
        }
        Ok(Some(&self.buf))
    }
}

/// One value of a CSV row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cell<'a> {
    /// A float, written in the round-trip `{:e}` format.
    Float(f64),
    /// A signed integer, written as such.
    Int(i64),
    /// An unsigned integer (counter, id), written as such.
    UInt(u64),
    /// Preformatted text, quoted if it needs to be.
    Text(&'a str),
}

impl From<f64> for Cell<'_> {
    fn from(v: f64) -> Self {
        Cell::Float(v)
    }
}
impl From<i64> for Cell<'_> {
    fn from(v: i64) -> Self {
        Cell::Int(v)
    }
}
impl From<u64> for Cell<'_> {
    fn from(v: u64) -> Self {
        Cell::UInt(v)
    }
}
impl From<i32> for Cell<'_> {
    fn from(v: i32) -> Self {
        Cell::Int(i64::from(v))
    }
}
impl From<u32> for Cell<'_> {
    fn from(v: u32) -> Self {
        Cell::UInt(u64::from(v))
    }
}
impl From<usize> for Cell<'_> {
    fn from(v: usize) -> Self {
        Cell::UInt(v as u64)
    }
}
impl<'a> From<&'a str> for Cell<'a> {
    fn from(v: &'a str) -> Self {
        Cell::Text(v)
    }
}

/// An append-only CSV time series (`timeseries.csv`): a header, then one
/// row per call to [`push_row`](Self::push_row), each written whole.
#[derive(Debug)]
pub struct AppendCsv {
    file: File,
    path: PathBuf,
    columns: usize,
    rows: u64,
    line: String,
}

impl AppendCsv {
    /// Create (or replace) `path` holding only the header line. The header is
    /// written atomically, so an old file is either intact or replaced.
    pub fn create(path: &Path, header: &[&str]) -> Result<Self> {
        write_atomic(path, csv_header_line(header).as_bytes())?;
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| Error::io("open", path, e))?;
        Ok(AppendCsv {
            file,
            path: path.to_path_buf(),
            columns: header.len(),
            rows: 0,
            line: String::new(),
        })
    }

    /// Reopen an existing series for a resumed run: check that its header is
    /// `header`, keep the header and the first `keep_rows` data rows, and cut
    /// off everything after them (rows written after the checkpoint, or a
    /// torn last line). Fails if the file holds fewer than `keep_rows`
    /// complete rows.
    pub fn open_truncated(path: &Path, header: &[&str], keep_rows: u64) -> Result<Self> {
        let expected = csv_header_line(header);
        let expected = expected.trim_end_matches('\n');
        let mut scan = LineScanner::open(path)?;
        match scan.next_line()? {
            Some(line) if line == expected.as_bytes() => {}
            Some(line) => {
                return Err(Error::Input(format!(
                    "cannot resume '{}': its header '{}' differs from the expected '{}'",
                    path.display(),
                    String::from_utf8_lossy(line),
                    expected
                )))
            }
            None => {
                return Err(Error::Input(format!(
                    "cannot resume '{}': it has no complete header line (expected '{}')",
                    path.display(),
                    expected
                )))
            }
        }
        let mut kept = 0;
        while kept < keep_rows {
            if scan.next_line()?.is_none() {
                return Err(Error::Input(format!(
                    "cannot resume '{}': it holds {} complete rows but the checkpoint was taken after {}",
                    path.display(),
                    kept,
                    keep_rows
                )));
            }
            kept += 1;
        }
        let offset = scan.offset;
        drop(scan);
        let file = reopen_truncated(path, offset)?;
        Ok(AppendCsv {
            file,
            path: path.to_path_buf(),
            columns: header.len(),
            rows: keep_rows,
            line: String::new(),
        })
    }

    /// Append one row (exactly as many cells as the header has columns),
    /// formatted into a buffer and written with one `write_all` of the whole
    /// line, then flushed.
    pub fn push_row(&mut self, cells: &[Cell<'_>]) -> Result<()> {
        if cells.len() != self.columns {
            return Err(Error::Input(format!(
                "cannot append to '{}': a row of {} values was given but the file has {} columns",
                self.path.display(),
                cells.len(),
                self.columns
            )));
        }
        self.line.clear();
        for (k, c) in cells.iter().enumerate() {
            if k > 0 {
                self.line.push(',');
            }
            match *c {
                Cell::Float(v) => push_f64(&mut self.line, v),
                Cell::Int(v) => self.line.push_str(&v.to_string()),
                Cell::UInt(v) => self.line.push_str(&v.to_string()),
                Cell::Text(s) => push_csv_field(&mut self.line, s),
            }
        }
        self.line.push('\n');
        self.file
            .write_all(self.line.as_bytes())
            .map_err(|e| Error::io("append to", &self.path, e))?;
        self.file
            .flush()
            .map_err(|e| Error::io("flush", &self.path, e))?;
        self.rows += 1;
        Ok(())
    }

    /// Append one row of floats (see [`push_row`](Self::push_row)).
    pub fn push_values(&mut self, values: &[f64]) -> Result<()> {
        let cells: Vec<Cell<'_>> = values.iter().map(|&v| Cell::Float(v)).collect();
        self.push_row(&cells)
    }

    /// Force the rows written so far to disk. Call before writing a
    /// checkpoint that records [`rows`](Self::rows), so that a resume never
    /// finds fewer rows than the checkpoint says.
    pub fn sync(&self) -> Result<()> {
        self.file
            .sync_data()
            .map_err(|e| Error::io("sync", &self.path, e))
    }

    /// Number of data rows in the file (header excluded).
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Path of the file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir() -> tempfile::TempDir {
        tempfile::tempdir().unwrap()
    }

    #[test]
    fn write_atomic_replaces_and_leaves_no_temporary() {
        let d = dir();
        let p = d.path().join("final.csv");
        write_atomic(&p, b"old").unwrap();
        write_atomic(&p, b"new contents").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"new contents");
        assert!(!d.path().join(".final.csv.tmp").exists());
        let names: Vec<_> = fs::read_dir(d.path()).unwrap().collect();
        assert_eq!(names.len(), 1);
    }

    #[test]
    fn write_atomic_failure_keeps_old_file_and_names_path() {
        let d = dir();
        let p = d.path().join("missing-dir").join("x.csv");
        let err = write_atomic(&p, b"x").unwrap_err().to_string();
        assert!(err.contains(".x.csv.tmp"), "{err}");
        assert!(write_atomic(Path::new("/"), b"x").is_err());
    }

    fn series(rows: std::ops::Range<u64>, csv: &mut AppendCsv) {
        for k in rows {
            let t = k as f64 * 1e-7 / 3.0;
            csv.push_row(&[t.into(), (0.1 * k as f64).into(), k.into(), "a,b".into()])
                .unwrap();
        }
    }

    const HEADER: [&str; 4] = ["t_s", "iof", "accepted_steps", "note"];

    #[test]
    fn resume_after_truncation_is_byte_identical() {
        let d = dir();
        let full = d.path().join("full.csv");
        let mut a = AppendCsv::create(&full, &HEADER).unwrap();
        series(0..10, &mut a);
        assert_eq!(a.rows(), 10);
        let reference = fs::read(&full).unwrap();

        // A run killed after row 7 with a checkpoint taken at row 4, plus a
        // torn partial line at the end.
        let killed = d.path().join("killed.csv");
        let mut b = AppendCsv::create(&killed, &HEADER).unwrap();
        series(0..7, &mut b);
        drop(b);
        let mut f = OpenOptions::new().append(true).open(&killed).unwrap();
        f.write_all(b"7.7e-8,0.").unwrap();
        drop(f);

        let mut c = AppendCsv::open_truncated(&killed, &HEADER, 4).unwrap();
        assert_eq!(c.rows(), 4);
        series(4..10, &mut c);
        assert_eq!(fs::read(&killed).unwrap(), reference);
    }

    #[test]
    fn parsed_rows_round_trip() {
        let d = dir();
        let p = d.path().join("ts.csv");
        let mut a = AppendCsv::create(&p, &["x", "y"]).unwrap();
        let vals = [1.0 / 3.0, -2.718281828459045e-300];
        a.push_values(&vals).unwrap();
        let text = fs::read_to_string(&p).unwrap();
        let row: Vec<f64> = text
            .lines()
            .nth(1)
            .unwrap()
            .split(',')
            .map(|s| s.parse().unwrap())
            .collect();
        assert_eq!(row, vals);
    }

    #[test]
    fn resume_errors_are_clear() {
        let d = dir();
        let p = d.path().join("ts.csv");
        let mut a = AppendCsv::create(&p, &HEADER).unwrap();
        series(0..2, &mut a);
        let e = AppendCsv::open_truncated(&p, &HEADER, 5)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("holds 2 complete rows") && e.contains("after 5"),
            "{e}"
        );
        let e = AppendCsv::open_truncated(&p, &["t_s"], 1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("header"), "{e}");
        let e = a.push_values(&[1.0]).unwrap_err().to_string();
        assert!(e.contains("1 values") && e.contains("4 columns"), "{e}");
        let e = AppendCsv::open_truncated(&d.path().join("nope.csv"), &HEADER, 0).unwrap_err();
        assert!(e.to_string().contains("nope.csv"));
    }
}
