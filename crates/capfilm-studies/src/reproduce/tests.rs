//! Unit tests of `capfilm reproduce`: interpolation and crossings, the
//! options check and system selection, and the protocol scenes.

use super::*;

#[test]
fn interpolation_and_crossings() {
    let t = [0.0, 1.0, 2.0, 4.0];
    let y = [0.0, 0.5, 0.6, 1.0];
    assert_eq!(interp(&t, &y, 1.0), 0.5);
    assert!((interp(&t, &y, 3.0) - 0.8).abs() < 1e-15);
    assert!(interp(&t, &y, 5.0).is_nan());
    assert!((first_crossing(&t, &y, 0.25, true) - 0.5).abs() < 1e-15);
    assert!((first_crossing(&t, &y, 0.9, true) - 3.5).abs() < 1e-12);
    assert!(first_crossing(&t, &y, 2.0, true).is_nan());
    let down = [1.0, 0.8, 0.7, 0.2];
    assert!((first_crossing(&t, &down, 0.9, false) - 0.5).abs() < 1e-12);
}

#[test]
fn options_are_checked_and_select_the_systems_a_figure_needs() {
    let o = ReproduceOptions {
        figures: vec![3],
        ..ReproduceOptions::default()
    };
    assert_eq!(
        o.selected().iter().map(|s| s.name).collect::<Vec<_>>(),
        ["mono-100nm"]
    );
    let o = ReproduceOptions {
        figures: vec![2],
        ..ReproduceOptions::default()
    };
    assert!(o.selected().iter().all(|s| s.binary) && o.selected().len() == 3);
    assert_eq!(ReproduceOptions::default().selected().len(), 6);
    let bad = ReproduceOptions {
        figures: vec![7],
        ..ReproduceOptions::default()
    };
    assert!(bad.check().unwrap_err().to_string().contains("--figure 7"));
}

#[test]
fn every_system_scene_resolves_with_the_protocol() {
    for s in SYSTEMS {
        let r = scene_for(&s, 3, &ReproduceOptions::default()).unwrap();
        assert_eq!(r.n, 2000);
        assert_eq!(r.scene.seed, 3);
        assert_eq!(r.scene.name, s.name);
        assert_eq!(r.species_radii.len(), if s.binary { 2 } else { 1 });
        // coverage 0.05: Σπ R² = 0.05 · side²
        let cov: f64 = r
            .radii
            .iter()
            .map(|x| std::f64::consts::PI * x * x)
            .sum::<f64>()
            / (r.side * r.side);
        assert!((cov - 0.05).abs() < 1e-9, "{}: coverage {cov}", s.name);
        assert_eq!(r.scene.output.t_end_s, 1e-4);
    }
}

/// With no systems every claim is "not run", and CLAIMS.md shows the
/// plateau tolerance as the filters format it.
#[test]
fn claims_without_systems_are_not_run_and_render() {
    use crate::reproduce::claim::NOT_RUN;
    use crate::reproduce::claims::{render, report};
    let r = report(&[], &ReproduceOptions::default(), 1.0);
    assert!(!r.claims.is_empty());
    assert!(
        r.claims.iter().all(|c| c.verdict == NOT_RUN),
        "{:?}",
        r.claims
    );
    assert_eq!(r.limits.plateau_tolerance, limits::PLATEAU_TOLERANCE);
    let md = render(&r).unwrap();
    let tol = format!("below {:.0} %", 100.0 * limits::PLATEAU_TOLERANCE);
    assert!(md.contains(&tol), "{md}");
    for c in &r.claims {
        assert!(md.contains(&format!("**{}**", c.id)));
    }
}

/// SENSITIVITY.md shows a saved result's numbers as the filters format
/// them; a variant beyond the seed spread has z > `Z_BEYOND`.
#[test]
fn sensitivity_report_renders_a_saved_result() {
    use crate::reproduce::sensitivity::{
        render, BondToleranceRow, ScaledTime, SensitivityResult, VariantRow,
    };
    use capfilm::ensemble::Stat;
    let st = |mean: f64, sd: f64| Stat { mean, sd, n: 4 };
    let row = |name: &str, d_iof: f64, z_iof: f64, scaled: Option<ScaledTime>| VariantRow {
        family: "filling angle".into(),
        name: name.into(),
        label: format!("label {name}"),
        iof: st(0.7234, 0.0031),
        nbl: st(0.1512, 0.0042),
        psi6: st(0.3, 0.01),
        d_iof,
        z_iof,
        d_nbl: -0.002,
        z_nbl: 0.4,
        wall_per_run_s: 12.34,
        beyond: z_iof > limits::Z_BEYOND,
        scaled,
    };
    let scaled = ScaledTime {
        tau_us: 13.44,
        iof: st(0.5, 0.01),
        iof_baseline: st(0.51, 0.01),
        z_iof: 1.24,
        nbl: st(0.2, 0.01),
        nbl_baseline: st(0.21, 0.01),
        z_nbl: 0.75,
    };
    let res = SensitivityResult {
        particles: 500,
        seeds: 4,
        t_end_s: 3e-5,
        t_end_us: 30.0,
        runs: 32,
        wall_s: 181.6,
        variants: vec![
            row("baseline", 0.0, 0.0, None),
            row("phi20", 0.0123, 4.56, Some(scaled)),
        ],
        bond_tolerance: limits::EPS_SENSITIVITY
            .iter()
            .map(|&eps| BondToleranceRow {
                eps,
                iof: st(0.7, 0.01),
                nbl: st(0.15, 0.01),
                d_iof: 0.0,
                z_iof: 0.0,
                d_nbl: 0.0,
                z_nbl: 0.0,
            })
            .collect(),
        flagged: vec!["φ = 20°: flagged".into()],
        command: "cargo run --release -- reproduce --sensitivity".into(),
        limits: limits::Limits::new(),
    };
    assert!(res.variants[1].beyond && !res.variants[0].beyond);
    let md = render(&res).unwrap();
    for want in [
        "**500 particles**".to_string(),
        "**4 seeds**".into(),
        "t_end = 30 µs".into(),
        "32 runs in 182 s wall".into(),
        format!("z > {}", limits::Z_BEYOND),
        "0.723 ± 0.003".into(),
        "+0.012 (z 4.6)".into(),
        "at τ = 13.4 µs: IOF 0.500 ± 0.010 vs 0.510 ± 0.010 (z 1.2)".into(),
        format!("| {:.2} |", limits::EPS_SENSITIVITY[0]),
        format!("ΔIOF vs ε = {}", limits::EPS_SENSITIVITY[1]),
        "- φ = 20°: flagged".into(),
        "| — |".into(),
    ] {
        assert!(md.contains(&want), "{want:?} not in\n{md}");
    }
    let none = SensitivityResult {
        flagged: Vec::new(),
        ..res
    };
    assert!(render(&none)
        .unwrap()
        .contains(&format!("(all z ≤ {})", limits::Z_BEYOND)));
}
