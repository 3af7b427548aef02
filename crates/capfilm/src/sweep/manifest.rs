//! `DIR/manifest.csv`: one row per run (id, seed, one column per grid key,
//! status), in the order of the job array's task indices.

use crate::error::{Error, Result};
use crate::output::atomic::write_atomic;
use crate::output::format::push_csv_field;
use std::path::Path;

#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub id: String,
    pub seed: u64,
    /// Grid values (canonical TOML text), in grid-key order.
    pub values: Vec<String>,
    pub status: String,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Manifest {
    pub grid_keys: Vec<String>,
    pub rows: Vec<Row>,
}

impl Manifest {
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        let mut line = |fields: Vec<&str>| {
            for (k, f) in fields.iter().enumerate() {
                if k > 0 {
                    s.push(',');
                }
                push_csv_field(&mut s, f);
            }
            s.push('\n');
        };
        let mut h = vec!["id", "seed"];
        h.extend(self.grid_keys.iter().map(String::as_str));
        h.push("status");
        line(h);
        for r in &self.rows {
            let seed = r.seed.to_string();
            let mut f = vec![r.id.as_str(), seed.as_str()];
            f.extend(r.values.iter().map(String::as_str));
            f.push(r.status.as_str());
            line(f);
        }
        s
    }

    pub fn write(&self, path: &Path) -> Result<()> {
        write_atomic(path, self.to_csv().as_bytes())
    }

    pub fn read(path: &Path) -> Result<Manifest> {
        let bad = |m: String| Error::Input(format!("manifest '{}': {m}", path.display()));
        let mut rd =
            csv::Reader::from_path(path).map_err(|e| bad(format!("cannot be read ({e})")))?;
        let header: Vec<String> = rd
            .headers()
            .map_err(|e| bad(e.to_string()))?
            .iter()
            .map(str::to_string)
            .collect();
        if header.len() < 3
            || header[0] != "id"
            || header[1] != "seed"
            || header[header.len() - 1] != "status"
        {
            return Err(bad(
                "the header must be id, seed, <grid keys...>, status".into()
            ));
        }
        let grid_keys = header[2..header.len() - 1].to_vec();
        let mut rows = Vec::new();
        for (k, rec) in rd.records().enumerate() {
            let rec = rec.map_err(|e| bad(format!("row {}: {e}", k + 2)))?;
            if rec.len() != header.len() {
                return Err(bad(format!(
                    "row {} has {} fields, the header {}",
                    k + 2,
                    rec.len(),
                    header.len()
                )));
            }
            let seed = rec[1].parse::<u64>().map_err(|_| {
                bad(format!(
                    "row {}: seed '{}' is not an integer",
                    k + 2,
                    &rec[1]
                ))
            })?;
            rows.push(Row {
                id: rec[0].to_string(),
                seed,
                values: (2..rec.len() - 1).map(|i| rec[i].to_string()).collect(),
                status: rec[rec.len() - 1].to_string(),
            });
        }
        Ok(Manifest { grid_keys, rows })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_with_quoted_values() {
        let m = Manifest {
            grid_keys: vec!["particles.radii_m".into()],
            rows: vec![Row {
                id: "a-s1-0123456789".into(),
                seed: 1,
                values: vec!["[1e-7, 2e-7]".into()],
                status: "pending".into(),
            }],
        };
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("manifest.csv");
        m.write(&p).unwrap();
        assert_eq!(Manifest::read(&p).unwrap(), m);
        assert!(m.to_csv().contains("\"[1e-7, 2e-7]\""));
    }
}
