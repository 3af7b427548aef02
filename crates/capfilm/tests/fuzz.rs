//! Fuzzing (proptest): the scene parser and resolver on random TOML-ish text
//! and random `--set` strings, the set-up of whatever resolves, and
//! `analyze` on degenerate point sets never panic (errors are fine).
//! Case counts are modest for CI; raise `PROPTEST_CASES` to search longer.

use capfilm::scene::Scene;
use capfilm::simulation::Simulation;
use proptest::prelude::*;
use proptest::test_runner::Config;

/// Every key path of the schema (`particles.count`, ...), from the default
/// scene with its optional keys filled in.
fn schema_paths() -> Vec<String> {
    let mut s = Scene::default();
    s.particles.count = Some(2);
    s.particles.positions_m = Some(vec![[0.0, 0.0]]);
    s.particles.velocities_m_s = Some(vec![[0.0, 0.0]]);
    s.bbox.side_m = Some(1.0);
    s.capillary.inverse_capillary_length_per_m = Some(1.0);
    s.solver.h_max_s = Some(1.0);
    s.solver.h_init_s = Some(1.0);
    s.output.trajectory_interval_s = Some(1.0);
    s.output.checkpoint_interval_s = Some(1.0);
    let t: toml::Table = toml::from_str(&s.to_toml()).unwrap();
    let mut out = Vec::new();
    fn walk(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
        for (k, v) in t {
            let p = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(sub) => {
                    out.push(p.clone());
                    walk(sub, &p, out);
                }
                _ => out.push(p),
            }
        }
    }
    walk(&t, "", &mut out);
    out.extend(["nosuch".into(), "particles.nosuch".into(), "a.b.c.d".into()]);
    out
}

/// A TOML value text, biased to the awkward: non-finite, extreme, negative,
/// wrong types, names of methods and models, arrays of pairs.
fn value() -> impl Strategy<Value = String> {
    let plausible = prop::sample::select(vec![
        "1e-7", "8e-8", "1.2e-7", "0.05", "0.3", "0.5", "1e-9", "1e-10", "2e-9", "1e-8", "1e-6",
        "0.072", "1000.0", "1250.0", "298.15", "1.0e-3", "30.0", "1e-20", "0.4e-9", "12", "1e-12",
    ])
    .prop_map(str::to_string);
    let num = prop_oneof![
        8 => plausible,
        1 => Just("nan".to_string()),
        1 => Just("inf".to_string()),
        1 => Just("-inf".to_string()),
        1 => Just("0".to_string()),
        1 => Just("-0.0".to_string()),
        1 => Just("1e308".to_string()),
        1 => Just("4.9e-324".to_string()),
        1 => Just("9223372036854775807".to_string()),
        1 => Just("-9223372036854775808".to_string()),
        1 => Just("0.5".to_string()),
        1 => Just("1".to_string()),
        1 => Just("2".to_string()),
        1 => Just("3".to_string()),
        1 => Just("40".to_string()),
        1 => (-1e3f64..1e3).prop_map(|v| format!("{v:e}")),
        1 => (-300i32..300, -9.0f64..9.0).prop_map(|(e, m)| format!("{m}e{e}")),
        1 => (-5i64..5000).prop_map(|v| v.to_string()),
    ];
    let word = prop_oneof![
        Just("\"verlet\"".to_string()),
        Just("\"dopri5\"".to_string()),
        Just("\"rosenbrock\"".to_string()),
        Just("\"euler\"".to_string()),
        Just("\"overdamped\"".to_string()),
        Just("\"bessel\"".to_string()),
        Just("\"open\"".to_string()),
        Just("\"log\"".to_string()),
        Just("\"every-step\"".to_string()),
        Just("\"none\"".to_string()),
        Just("true".to_string()),
        Just("false".to_string()),
        Just("1979-05-27T07:32:00Z".to_string()),
        "\"[a-z\\-]{0,8}\"".prop_map(|s| s),
        "[a-z]{1,6}".prop_map(|s| s),
    ];
    let scalar = prop_oneof![3 => num.clone(), 1 => word];
    prop_oneof![
        4 => scalar.clone(),
        1 => prop::collection::vec(num.clone(), 0..4).prop_map(|v| format!("[{}]", v.join(", "))),
        1 => prop::collection::vec((num.clone(), num.clone()), 0..5).prop_map(|v| {
            let p: Vec<String> = v.iter().map(|(a, b)| format!("[{a}, {b}]")).collect();
            format!("[{}]", p.join(", "))
        }),
        1 => (scalar.clone(), scalar).prop_map(|(a, b)| format!("{{ x = {a}, y = {b} }}")),
        1 => "[ -~]{0,12}".prop_map(|s| s),
    ]
}

/// A TOML-ish scene: mostly well-formed documents (each section once, keys
/// from the schema with awkward values), sometimes a soup of `[section]`
/// lines (some malformed) and `key = value` lines.
fn tomlish(paths: Vec<String>) -> impl Strategy<Value = String> {
    let structured = prop::collection::vec((prop::sample::select(paths.clone()), value()), 0..8)
        .prop_map(|kv| {
            let mut sections: std::collections::BTreeMap<String, Vec<String>> = Default::default();
            for (p, v) in kv {
                let (sec, key) = p.rsplit_once('.').unwrap_or(("", &p));
                sections
                    .entry(sec.to_string())
                    .or_default()
                    .push(format!("{key} = {v}"));
            }
            let mut doc = sections.remove("").unwrap_or_default().join("\n");
            for (sec, lines) in sections {
                doc.push_str(&format!("\n[{sec}]\n{}", lines.join("\n")));
            }
            doc
        });
    let paths2 = paths.clone();
    let line = prop_oneof![
        1 => prop::sample::select(paths).prop_map(|p| {
            let section = p.rsplit_once('.').map_or(p.clone(), |(s, _)| s.to_string());
            format!("[{section}]")
        }),
        1 => prop::sample::select(vec!["[particles", "[[solver]]", "[]", "[box]\n[box]", "= 1", "# c", ""])
            .prop_map(str::to_string),
        6 => (prop::sample::select(paths2), value(), any::<bool>()).prop_map(|(p, v, dotted)| {
            let key = if dotted { p } else { p.rsplit('.').next().unwrap_or("").to_string() };
            format!("{key} = {v}")
        }),
    ];
    let soup = prop::collection::vec(line, 0..10).prop_map(|l| l.join("\n"));
    prop_oneof![3 => structured, 1 => soup]
}

/// `--set` strings: schema paths (and bad ones), with or without `=`.
fn set_string(paths: Vec<String>) -> impl Strategy<Value = String> {
    prop_oneof![
        6 => (prop::sample::select(paths), value()).prop_map(|(p, v)| format!("{p}={v}")),
        1 => "[ -~]{0,20}".prop_map(|s| s),
        1 => prop::sample::select(vec!["=", "==", "a=", "=1", ".=1", "a..b=1", "particles.=1", " = "])
            .prop_map(str::to_string),
    ]
}

/// Parse, resolve and, for small scenes, build the simulation and take a few
/// steps: any error is fine, a panic fails the test.
fn exercise(text: &str, sets: &[String]) {
    let Ok(scene) = Scene::from_toml_with_sets(text, "fuzz", sets) else {
        return;
    };
    let _ = scene.to_toml();
    let Ok(r) = scene.resolve() else {
        return;
    };
    // the resolved scene round-trips through its TOML
    let back = Scene::from_toml(&r.scene.to_toml(), "resolved").expect("resolved scene re-parses");
    back.resolve().expect("resolved scene re-resolves");
    // run what resolved on a few particles (random placement) so that the
    // set-up and the first steps see the fuzzed values too
    let r = if r.n > 64 && scene.particles.positions_m.is_none() {
        let mut small = scene.clone();
        small.particles.count = Some(12);
        match small.resolve() {
            Ok(r) => r,
            Err(_) => return,
        }
    } else if r.n > 64 {
        return;
    } else {
        r
    };
    let _ = capfilm::setup::build_system(&r);
    if let Ok(mut sim) = Simulation::new(&r) {
        if sim.rebuild().is_ok() {
            for _ in 0..3 {
                if sim.step(r.scene.output.t_end_s).is_err() || sim.t() >= r.scene.output.t_end_s {
                    break;
                }
            }
            let _ = capfilm::run::observe(&sim);
        }
    }
}

proptest! {
    #![proptest_config(Config { cases: 400, failure_persistence: None, ..Config::default() })]

    #[test]
    fn scene_parser_never_panics(text in tomlish(schema_paths())) {
        exercise(&text, &[]);
    }

    #[test]
    fn set_overrides_never_panic(sets in prop::collection::vec(set_string(schema_paths()), 0..5)) {
        // small scene so that whatever resolves also runs a few steps
        let base = "[particles]\ncount = 12\ncoverage = 0.2\n[output]\nt_end_s = 1e-9\ninterval_s = 1e-10\n";
        exercise(base, &sets);
    }

    #[test]
    fn arbitrary_text_never_panics(text in "[ -~\n\t]{0,80}") {
        exercise(&text, &[]);
    }
}

/// One coordinate of a degenerate point set (box side 1e-6 m mostly):
/// inside, on the edges, tiny, or just outside.
fn coord() -> impl Strategy<Value = String> {
    prop_oneof![
        12 => (0.0f64..1e-6).prop_map(|v| format!("{v:e}")),
        1 => Just("0".to_string()),
        1 => Just("1e-6".to_string()),
        1 => Just("9.999999999999999e-7".to_string()),
        1 => Just("-1e-300".to_string()),
        1 => Just("1e-300".to_string()),
        1 => Just("-5e-7".to_string()),
        1 => Just("5e-7".to_string()),
        1 => Just("1.5e-6".to_string()),
    ]
}

fn radius() -> impl Strategy<Value = String> {
    prop_oneof![
        6 => Just("5e-8".to_string()),
        1 => Just("1e-300".to_string()),
        1 => Just("1e-6".to_string()),
        1 => Just("1e300".to_string()),
        2 => (1e-9f64..2e-7).prop_map(|v| format!("{v:e}")),
    ]
}

/// A field that does not parse or is out of every range.
fn poison() -> impl Strategy<Value = String> {
    prop::sample::select(vec![
        "nan", "inf", "-inf", "", "1e300", "-1e300", "0", "abc", "1e-6 ",
    ])
    .prop_map(str::to_string)
}

/// Point sets: degenerate coordinates, all duplicates, or collinear; in a
/// fifth of the cases one field is poisoned.
fn point_set() -> impl Strategy<Value = Vec<[String; 3]>> {
    let free = prop::collection::vec(
        (coord(), coord(), radius()).prop_map(|(x, y, r)| [x, y, r]),
        2..12,
    );
    let dup = (coord(), coord(), radius(), 2usize..6).prop_map(|(x, y, r, n)| vec![[x, y, r]; n]);
    let line = (2usize..10, 0.0f64..1e-6, any::<bool>()).prop_map(|(n, c, diag)| {
        (0..n)
            .map(|k| {
                let t = k as f64 * 1e-7;
                let (x, y) = if diag { (t, t) } else { (c, t) };
                [format!("{x:e}"), format!("{y:e}"), "4e-8".to_string()]
            })
            .collect()
    });
    let base = prop_oneof![4 => free, 1 => dup, 1 => line];
    (
        base,
        prop::option::weighted(0.2, (poison(), any::<prop::sample::Index>(), 0usize..3)),
    )
        .prop_map(|(mut pts, bad)| {
            if let Some((text, at, field)) = bad {
                let k = at.index(pts.len());
                pts[k][field] = text;
            }
            pts
        })
}

proptest! {
    #![proptest_config(Config { cases: 300, failure_persistence: None, ..Config::default() })]

    #[test]
    fn analyze_never_panics_on_degenerate_sets(
        pts in point_set(),
        side in prop::sample::select(vec![1e-6, 1e-6, 1e-6, 1e-6, 2e-7, 3.3e-6, 1e-300, 1e300]),
        periodic in any::<bool>(),
        tol in prop::sample::select(vec![0.0, 0.05, 1.0]),
    ) {
        let d = tempfile::tempdir().unwrap();
        let csv = d.path().join("p.csv");
        let mut text = String::from("x_m,y_m,radius_m\n");
        for [x, y, r] in &pts {
            text.push_str(&format!("{x},{y},{r}\n"));
        }
        std::fs::write(&csv, text).unwrap();
        let out = d.path().join("out");
        if let Ok(v) = capfilm::analysis::analyze::analyze(&csv, side, tol, periodic, &out) {
            let iof = v["iof"].as_f64().unwrap_or(f64::NAN);
            let nbl = v["nbl"].as_f64().unwrap_or(f64::NAN);
            prop_assert!((0.0..=1.0).contains(&iof), "iof {iof}");
            prop_assert!((0.0..=1.0).contains(&nbl), "nbl {nbl}");
        }
    }
}
