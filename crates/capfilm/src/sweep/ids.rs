//! Run ids: deterministic and stable. An id is derived from the run's seed
//! and its grid overrides only (never from its position in the grid), so
//! the same sweep gives the same ids on every engine and adding a value to
//! the grid does not rename the runs that were already there:
//!
//! `<values>-s<seed>-<hash>` where `<values>` is the run's grid values made
//! file-name safe (a readable prefix, cut to 48 characters) and `<hash>` the
//! first 10 hex digits of the 64-bit FNV-1a hash of the canonical override
//! list `key=value;...` (keys sorted) followed by `seed=<seed>`, passed
//! through the splitmix64 finaliser (FNV alone changes only a few digits
//! when the last byte changes, so seeds 1 and 2 would look alike).

use crate::scene::toml_float;
use std::hash::Hasher;

/// A TOML value in one canonical text form (floats as the scene file writes
/// them: shortest round-trip form, `1e-7`, `20.0`).
pub fn canonical(v: &toml::Value) -> String {
    match v {
        toml::Value::Float(x) => toml_float(*x),
        toml::Value::Array(a) => format!(
            "[{}]",
            a.iter().map(canonical).collect::<Vec<_>>().join(", ")
        ),
        toml::Value::Table(t) => format!(
            "{{{}}}",
            t.iter()
                .map(|(k, v)| format!("{k} = {}", canonical(v)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        other => other.to_string(),
    }
}

/// The canonical override text of a run: `key=value` sorted by key, `;`
/// separated, then `seed=N`.
pub fn canonical_overrides(overrides: &[(String, toml::Value)], seed: u64) -> String {
    let mut kv: Vec<String> = overrides
        .iter()
        .map(|(k, v)| format!("{k}={}", canonical(v)))
        .collect();
    kv.sort();
    kv.push(format!("seed={seed}"));
    kv.join(";")
}

/// The splitmix64 finaliser (Steele, Lea & Flood 2014): every input bit
/// moves about half the output bits.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58476d1ce4e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d049bb133111eb);
    z ^ (z >> 31)
}

fn safe(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '+' | '-') {
                c
            } else {
                '_'
            }
        })
        .collect::<String>()
        .trim_matches('_')
        .to_string()
}

/// The id of the run with these grid overrides (in grid-key order) and seed.
pub fn run_id(overrides: &[(String, toml::Value)], seed: u64) -> String {
    let mut h = fnv::FnvHasher::default();
    h.write(canonical_overrides(overrides, seed).as_bytes());
    let hash = format!("{:016x}", mix(h.finish()));
    let values: Vec<String> = overrides
        .iter()
        .map(|(_, v)| match v {
            toml::Value::String(s) => safe(s),
            other => safe(&canonical(other)),
        })
        .collect();
    let mut prefix = values.join("_");
    if prefix.len() > 48 {
        prefix.truncate(48);
    }
    if prefix.is_empty() {
        format!("s{seed}-{}", &hash[..10])
    } else {
        format!("{prefix}-s{seed}-{}", &hash[..10])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ov(k: &str, v: toml::Value) -> (String, toml::Value) {
        (k.to_string(), v)
    }

    #[test]
    fn ids_depend_on_seed_and_overrides_not_order() {
        let a = vec![
            ov("capillary.filling_angle_deg", toml::Value::Float(20.0)),
            ov("solver.rtol", toml::Value::Float(1e-6)),
        ];
        let b = vec![a[1].clone(), a[0].clone()];
        // the hash is of the sorted list: same hash whatever the key order
        assert_eq!(
            run_id(&a, 1)[run_id(&a, 1).len() - 10..],
            run_id(&b, 1)[run_id(&b, 1).len() - 10..]
        );
        assert_ne!(run_id(&a, 1), run_id(&a, 2));
        assert_eq!(
            run_id(&a, 3),
            "20.0_1e-6-s3-".to_string() + &run_id(&a, 3)[13..]
        );
        assert_eq!(run_id(&[], 7).len(), "s7-".len() + 10);
        // FNV-1a 64 of the canonical text: fixed forever (stable ids)
        let mut h = fnv::FnvHasher::default();
        h.write(b"a");
        assert_eq!(h.finish(), 0xaf63dc4c8601ec8c);
    }

    #[test]
    fn canonical_floats_match_the_scene_file() {
        assert_eq!(canonical(&toml::Value::Float(1e-7)), "1e-7");
        assert_eq!(canonical(&toml::Value::Float(30.0)), "30.0");
        assert_eq!(
            canonical(&toml::Value::String("bessel".into())),
            "\"bessel\""
        );
    }
}
