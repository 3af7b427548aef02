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
