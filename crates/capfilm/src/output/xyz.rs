//! Extended XYZ trajectory (`trajectory.xyz`), readable by OVITO and ASE.
//!
//! Each frame is
//!
//! ```text
//! N
//! Lattice="L 0 0 0 L 0 0 0 L" Properties=species:S:1:pos:R:3:radius:R:1:id:I:1 Time=<t_s> pbc="T T F" species_map="0:Au 1:W" length_unit=m time_unit=s
//! Au x y 0 radius id        (N lines)
//! ```
//!
//! * Units are SI: metres and seconds, said on every comment line
//!   (`length_unit=m time_unit=s`: OVITO and ASE assume Å otherwise).
//! * The cell is the square box side L in x and y; the third cell vector has
//!   a nominal length equal to the box side as well (the film has no
//!   modelled thickness; all particles sit at z = 0), and is not periodic.
//!   An open box writes `pbc="F F F"` and unwrapped positions; a periodic
//!   box writes `pbc="T T F"` and positions wrapped into `[0, L)²`.
//! * `species` is an element symbol per species index (0 → `Au`, 1 → `W`,
//!   …, see [`super::xyz_species`]: ASE reads the column as chemical
//!   symbols, OVITO makes one coloured type per symbol); `species_map` on
//!   the comment line lists index:symbol for the species present. `id` is
//!   the 0-based particle index, as in `final.csv`.
//! * Floats use the round-trip `{:e}` format of [`super::format`].
//!
//! A frame is formatted into one buffer and written with one `write_all`
//! call; [`XyzWriter::open_truncated`] cuts the file back to its first K
//! frames (dropping a torn last frame, if any) when a run resumes.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use super::atomic::{reopen_truncated, write_atomic, LineScanner};
use super::format::push_f64;
use super::xyz_species::{species_map, xyz_symbol};
use crate::error::{Error, Result};
use crate::system::SimBox;

/// The `Properties` declaration of every frame.
pub const XYZ_PROPERTIES: &str = "species:S:1:pos:R:3:radius:R:1:id:I:1";

/// The species name of species index `s` in rdf.csv and the figures:
/// `A`…`Z`, then `S26`, `S27`, … (trajectory.xyz writes
/// [`xyz_symbol`] instead).
pub fn species_symbol(s: u8) -> String {
    if s < 26 {
        char::from(b'A' + s).to_string()
    } else {
        format!("S{s}")
    }
}

/// Append one extended-XYZ frame (count line, comment line, one line per
/// particle) to `buf`. Fails if the slices differ in length.
pub fn format_frame(
    buf: &mut String,
    time_s: f64,
    points: &[[f64; 2]],
    radii: &[f64],
    species: &[u8],
    bbox: &SimBox,
) -> Result<()> {
    let n = points.len();
    if radii.len() != n || species.len() != n {
        return Err(Error::Input(format!(
            "cannot write an XYZ frame: {} positions, {} radii and {} species must be equally many",
            n,
            radii.len(),
            species.len()
        )));
    }
    buf.push_str(&n.to_string());
    buf.push_str("\nLattice=\"");
    let l = bbox.side;
    for (k, v) in [l, 0.0, 0.0, 0.0, l, 0.0, 0.0, 0.0, l].iter().enumerate() {
        if k > 0 {
            buf.push(' ');
        }
        if *v == 0.0 {
            buf.push('0');
        } else {
            push_f64(buf, *v);
        }
    }
    buf.push_str("\" Properties=");
    buf.push_str(XYZ_PROPERTIES);
    buf.push_str(" Time=");
    push_f64(buf, time_s);
    buf.push_str(if bbox.is_periodic() {
        " pbc=\"T T F\""
    } else {
        " pbc=\"F F F\""
    });
    buf.push_str(" species_map=\"");
    buf.push_str(&species_map(species));
    buf.push_str("\" length_unit=m time_unit=s\n");
    for (i, ((p, &r), &s)) in points.iter().zip(radii).zip(species).enumerate() {
        let w = bbox.wrap(*p);
        buf.push_str(xyz_symbol(s));
        buf.push(' ');
        push_f64(buf, w[0]);
        buf.push(' ');
        push_f64(buf, w[1]);
        buf.push_str(" 0 ");
        push_f64(buf, r);
        buf.push(' ');
        buf.push_str(&i.to_string());
        buf.push('\n');
    }
    Ok(())
}

/// Appends frames to an extended XYZ trajectory.
#[derive(Debug)]
pub struct XyzWriter {
    file: File,
    path: PathBuf,
    frames: u64,
    buf: String,
}

impl XyzWriter {
    /// Create (or atomically replace with an empty file) the trajectory `path`.
    pub fn create(path: &Path) -> Result<Self> {
        write_atomic(path, b"")?;
        let file = OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| Error::io("open", path, e))?;
        Ok(XyzWriter {
            file,
            path: path.to_path_buf(),
            frames: 0,
            buf: String::new(),
        })
    }

    /// Reopen an existing trajectory for a resumed run, keeping its first
    /// `keep_frames` complete frames and cutting off the rest. Fails if the
    /// file holds fewer complete frames or is not extended XYZ.
    pub fn open_truncated(path: &Path, keep_frames: u64) -> Result<Self> {
        let mut scan = LineScanner::open(path)?;
        let mut kept = 0;
        while kept < keep_frames {
            let too_few = |kept: u64| {
                Error::Input(format!(
                    "cannot resume '{}': it holds {} complete frames but the checkpoint was taken after {}",
                    path.display(),
                    kept,
                    keep_frames
                ))
            };
            let line_no = scan.line_no + 1;
            let n: u64 = match scan.next_line()? {
                None => return Err(too_few(kept)),
                Some(line) => {
                    let text = String::from_utf8_lossy(line);
                    text.trim().parse().map_err(|_| {
                        Error::Input(format!(
                            "cannot resume '{}': line {} should hold the particle count of frame {} but reads '{}'",
                            path.display(),
                            line_no,
                            kept + 1,
                            text.trim()
                        ))
                    })?
                }
            };
            for _ in 0..=n {
                if scan.next_line()?.is_none() {
                    return Err(too_few(kept));
                }
            }
            kept += 1;
        }
        let offset = scan.offset;
        drop(scan);
        let file = reopen_truncated(path, offset)?;
        Ok(XyzWriter {
            file,
            path: path.to_path_buf(),
            frames: keep_frames,
            buf: String::new(),
        })
    }

    /// Append one frame at time `time_s` with one `write_all` call, then flush.
    pub fn write_frame(
        &mut self,
        time_s: f64,
        points: &[[f64; 2]],
        radii: &[f64],
        species: &[u8],
        bbox: &SimBox,
    ) -> Result<()> {
        let mut buf = std::mem::take(&mut self.buf);
        buf.clear();
        let written = format_frame(&mut buf, time_s, points, radii, species, bbox)
            .and_then(|()| self.write_formatted(&buf));
        self.buf = buf;
        written
    }

    /// Append one frame formatted by [`format_frame`] (elsewhere: an
    /// output's analysis on the helper thread) with one `write_all` call,
    /// then flush.
    pub fn write_formatted(&mut self, frame: &str) -> Result<()> {
        self.file
            .write_all(frame.as_bytes())
            .map_err(|e| Error::io("append to", &self.path, e))?;
        self.file
            .flush()
            .map_err(|e| Error::io("flush", &self.path, e))?;
        self.frames += 1;
        Ok(())
    }

    /// Force the frames written so far to disk (call before a checkpoint).
    pub fn sync(&self) -> Result<()> {
        self.file
            .sync_data()
            .map_err(|e| Error::io("sync", &self.path, e))
    }

    /// Number of complete frames in the file.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Path of the file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::system::Boundary;
    use std::collections::HashMap;

    /// Parse an extended-XYZ comment line into key → value, honouring
    /// double-quoted values.
    fn parse_header(line: &str) -> HashMap<String, String> {
        let mut out = HashMap::new();
        let mut chars = line.chars().peekable();
        loop {
            while chars.peek() == Some(&' ') {
                chars.next();
            }
            if chars.peek().is_none() {
                break;
            }
            let key: String = chars.by_ref().take_while(|&c| c != '=').collect();
            let value: String = if chars.peek() == Some(&'"') {
                chars.next();
                chars.by_ref().take_while(|&c| c != '"').collect()
            } else {
                chars.by_ref().take_while(|&c| c != ' ').collect()
            };
            assert!(!key.is_empty() && !key.contains(' '), "bad key in {line}");
            out.insert(key, value);
        }
        out
    }

    fn sample() -> (Vec<[f64; 2]>, Vec<f64>, Vec<u8>, SimBox) {
        let b = SimBox::new(2e-6, Boundary::Periodic);
        let pts = vec![[1e-7, 2e-7], [-1e-7, 2.5e-6], [1.999_999e-6, 1e-6]];
        (pts, vec![1e-7, 8e-8, 1.2e-7], vec![0, 1, 0], b)
    }

    #[test]
    fn header_and_atom_lines_follow_extended_xyz() {
        let (pts, radii, species, b) = sample();
        let mut s = String::new();
        format_frame(&mut s, 3.5e-8, &pts, &radii, &species, &b).unwrap();
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(lines.len(), 2 + pts.len());
        assert_eq!(lines[0].parse::<usize>().unwrap(), pts.len());
        let h = parse_header(lines[1]);
        let lattice: Vec<f64> = h["Lattice"]
            .split_whitespace()
            .map(|v| v.parse().unwrap())
            .collect();
        assert_eq!(lattice.len(), 9);
        assert_eq!((lattice[0], lattice[4], lattice[8]), (2e-6, 2e-6, 2e-6));
        assert_eq!(h["pbc"], "T T F");
        assert_eq!(h["Time"].parse::<f64>().unwrap(), 3.5e-8);
        assert_eq!(h["species_map"], "0:Au 1:W");
        assert_eq!(
            (h["length_unit"].as_str(), h["time_unit"].as_str()),
            ("m", "s")
        );
        assert_eq!(h.len(), 7, "{h:?}");
        // Properties: name:type:count triples, in this order.
        let props: Vec<&str> = h["Properties"].split(':').collect();
        let triples: Vec<(&str, &str, usize)> = props
            .chunks(3)
            .map(|c| (c[0], c[1], c[2].parse().unwrap()))
            .collect();
        assert_eq!(
            triples,
            vec![
                ("species", "S", 1),
                ("pos", "R", 3),
                ("radius", "R", 1),
                ("id", "I", 1)
            ]
        );
        let ncol: usize = triples.iter().map(|t| t.2).sum();
        for (i, line) in lines[2..].iter().enumerate() {
            let f: Vec<&str> = line.split_whitespace().collect();
            assert_eq!(f.len(), ncol);
            let mut k = 0;
            for &(_, ty, count) in &triples {
                for v in &f[k..k + count] {
                    match ty {
                        "S" => assert!(v.chars().all(|c| c.is_ascii_alphanumeric())),
                        "R" => assert!(v.parse::<f64>().unwrap().is_finite()),
                        "I" => assert!(v.parse::<i64>().is_ok()),
                        _ => unreachable!(),
                    }
                }
                k += count;
            }
            let x: f64 = f[1].parse().unwrap();
            let y: f64 = f[2].parse().unwrap();
            assert!(
                (0.0..2e-6).contains(&x) && (0.0..2e-6).contains(&y),
                "{line}"
            );
            assert_eq!(f[3], "0");
            assert_eq!(f[4].parse::<f64>().unwrap(), radii[i]);
            assert_eq!(f[5].parse::<usize>().unwrap(), i);
            assert_eq!(f[0], ["Au", "W"][usize::from(species[i])]);
        }
        // Wrapped: -1e-7 → 1.9e-6 (periodic).
        let x1: f64 = lines[3].split_whitespace().nth(1).unwrap().parse().unwrap();
        assert!((x1 - 1.9e-6).abs() < 1e-20);
    }

    #[test]
    fn open_box_is_not_periodic_and_not_wrapped() {
        let (pts, radii, species, _) = sample();
        let b = SimBox::new(2e-6, Boundary::Open);
        let mut s = String::new();
        format_frame(&mut s, 0.0, &pts, &radii, &species, &b).unwrap();
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(parse_header(lines[1])["pbc"], "F F F");
        assert!(
            lines[3].starts_with("W -1e-7 2.5e-6 0 8e-8 1"),
            "{}",
            lines[3]
        );
        assert!(format_frame(&mut s, 0.0, &pts, &radii[..1], &species, &b).is_err());
    }

    #[test]
    fn truncated_resume_is_byte_identical() {
        let d = tempfile::tempdir().unwrap();
        let (pts, radii, species, b) = sample();
        let write = |w: &mut XyzWriter, frames: std::ops::Range<u32>| {
            for k in frames {
                let t = f64::from(k) * 1e-7;
                let moved: Vec<[f64; 2]> = pts.iter().map(|p| [p[0] + t, p[1]]).collect();
                w.write_frame(t, &moved, &radii, &species, &b).unwrap();
            }
        };
        let full = d.path().join("full.xyz");
        let mut a = XyzWriter::create(&full).unwrap();
        write(&mut a, 0..6);
        assert_eq!(a.frames(), 6);
        let killed = d.path().join("killed.xyz");
        let mut k = XyzWriter::create(&killed).unwrap();
        write(&mut k, 0..5);
        drop(k);
        let mut f = OpenOptions::new().append(true).open(&killed).unwrap();
        f.write_all(b"3\nLattice=\"2e-6").unwrap();
        drop(f);
        let mut r = XyzWriter::open_truncated(&killed, 2).unwrap();
        write(&mut r, 2..6);
        assert_eq!(
            std::fs::read(&killed).unwrap(),
            std::fs::read(&full).unwrap()
        );
        let e = XyzWriter::open_truncated(&killed, 7)
            .unwrap_err()
            .to_string();
        assert!(e.contains("6 complete frames"), "{e}");
    }

    #[test]
    fn species_symbols() {
        assert_eq!(species_symbol(0), "A");
        assert_eq!(species_symbol(1), "B");
        assert_eq!(species_symbol(30), "S30");
    }
}
