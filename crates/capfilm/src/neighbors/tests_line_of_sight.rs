//! Line-of-sight screening in the dynamics (issue 12, "done when"): a bent
//! 3-particle chain folds under "line-of-sight" and "none" and stays open
//! under "gabriel"; a (nearly) straight chain does not fold under
//! "line-of-sight"; momentum is conserved; the Rosenbrock solver converges.

use crate::scene::Scene;
use crate::simulation::Simulation;

const R: f64 = 100e-9;

/// Three 100 nm particles, open box, overdamped, no Brownian motion,
/// 1/L capillary (φ = 30°: Q = R/2), contact spring on.
fn chain(screening: &str, pos: [[f64; 2]; 3], method: &str) -> Simulation {
    let text = format!(
        "name = \"chain\"\nseed = 1\n[particles]\nradii_m = [100e-9]\npositions_m = [{}]\n\
         [box]\nboundary = \"open\"\nside_m = 4.0e-6\n[capillary]\nmodel = \"asymptotic\"\n\
         screening = \"{screening}\"\n[contact]\nenabled = true\n[vdw]\nenabled = false\n\
         [lubrication]\nenabled = false\n[brownian]\nenabled = false\n[dynamics]\n\
         model = \"overdamped\"\n[solver]\nmethod = \"{method}\"\nrtol = 1e-6\n\
         [output]\nt_end_s = 5.0e-6\ninterval_s = 1.0e-7\n",
        pos.iter()
            .map(|p| format!("[{:e}, {:e}]", p[0], p[1]))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let r = Scene::from_toml(&text, "chain test")
        .unwrap()
        .resolve()
        .unwrap();
    Simulation::new(&r).unwrap()
}

/// A–B–C touching (|AB| = |BC| = 2R) with angle ABC = `angle_deg`, B at the
/// centre of the box.
fn bent(angle_deg: f64) -> [[f64; 2]; 3] {
    let half = 0.5 * angle_deg.to_radians();
    let c = 2.0e-6;
    // 1e-3 R of extra gap so the spring starts unloaded
    let d = 2.0 * R * (1.0 + 1e-3);
    [
        [c - d * half.sin(), c - d * half.cos()],
        [c, c],
        [c + d * half.sin(), c - d * half.cos()],
    ]
}

fn ac(sim: &Simulation) -> f64 {
    let x = sim.positions();
    (x[2][0] - x[0][0]).hypot(x[2][1] - x[0][1])
}

fn run(screening: &str, pos: [[f64; 2]; 3], t: f64) -> f64 {
    let mut sim = chain(screening, pos, "rosenbrock");
    sim.advance_to(t).unwrap();
    ac(&sim)
}

#[test]
fn bent_chain_folds_under_line_of_sight_and_none_not_gabriel() {
    // Angle ABC = 100° (> 90°: B inside the circle on A–C, Gabriel screens
    // A–C). B's offset from line AC is c = 2R cos 50° = 1.286 R > h + ρ =
    // Q + Q = R, so w_AC = 1 at the start (and grows no smaller as it folds).
    let p = bent(100.0);
    let l0 = (p[2][0] - p[0][0]).hypot(p[2][1] - p[0][1]);
    assert!((l0 / R - 4.0 * 1.001 * 50f64.to_radians().sin()).abs() < 1e-12);
    let t = 3e-6;
    let (los, none, gab) = (
        run("line-of-sight", p, t),
        run("none", p, t),
        run("gabriel", p, t),
    );
    eprintln!(
        "A–C after {t:e} s / R: los {} none {} gabriel {}",
        los / R,
        none / R,
        gab / R
    );
    // folded: A and C in contact (2R, less the spring's overlap ≤ 1 %)
    assert!(los < 2.02 * R, "line-of-sight: {}", los / R);
    assert!(none < 2.02 * R, "none: {}", none / R);
    // open: no force between A and C; A–B and B–C act along their lines and
    // only compress the contact springs (overlap ≈ 3 % of 2R under the
    // capillary load, measured 3.016 R against 3.067 R at the start), so
    // A–C shortens by that fraction only (bound 5 %), far from the 2R of a fold.
    assert!(
        gab > 0.95 * l0 && gab <= l0,
        "gabriel: {} vs {}",
        gab / R,
        l0 / R
    );
}

#[test]
fn straight_chain_does_not_fold_under_line_of_sight() {
    // Angle 179.9°: B is 2R cos(89.95°) = 1.7e-3 R off the line A–C, so
    // the shadow of B covers all but 1.7e-3 R of the band of width R:
    // w = 1 − (R − 1.7e-3 R)/R ≈ 1.7e-3 (the line-of-sight weight),
    // against 1 under "none".
    let p = bent(179.9);
    let l0 = (p[2][0] - p[0][0]).hypot(p[2][1] - p[0][1]);
    let t = 3e-6;
    let los = run("line-of-sight", p, t);
    eprintln!(
        "straight chain A–C after {t:e} s / R: los {} (start {})",
        los / R,
        l0 / R
    );
    // measured 3.883 R: the contact springs' compression (≈ 3 %, as in the
    // gabriel case above), not a fold (a fold ends at 2R)
    assert!(los > 0.95 * l0, "line-of-sight folded: {}", los / R);
}

#[test]
fn line_of_sight_conserves_momentum_and_weights_the_force() {
    // Bent chain at 150°: c = 2.002R cos 75° = 0.518 R, ρ = h = Q = R/2:
    // shadow [c − ρ, c + ρ] ∩ [−h, h] = [0.018R, 0.5R] → f = 0.482;
    // g = 1 (B mid-band) → w_AC = 0.518 (to the 1e-3 gap: compared loosely).
    let p = bent(150.0);
    let mut sim = chain("line-of-sight", p, "rosenbrock");
    sim.rebuild().unwrap();
    let y = sim.y().to_vec();
    let f = sim.system_mut().total_force(&y).to_vec();
    let (sx, sy) = f.iter().fold((0.0, 0.0), |a, v| (a.0 + v[0], a.1 + v[1]));
    let scale = f.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max);
    assert!(scale > 0.0);
    // pairwise ± of the same number: the sum vanishes to rounding
    assert!(
        sx.abs() <= 1e-14 * scale && sy.abs() <= 1e-14 * scale,
        "{sx:e} {sy:e} / {scale:e}"
    );
    // A's force: A–B (w = 1, nothing between touching neighbours) and A–C
    // weighted; compare with "none" (w = 1 everywhere): the difference is
    // (1 − w_AC) F_AC along AC.
    let mut none = chain("none", p, "rosenbrock");
    none.rebuild().unwrap();
    let fn_ = none.system_mut().total_force(&y).to_vec();
    let l = (p[2][0] - p[0][0]).hypot(p[2][1] - p[0][1]);
    let q = 0.5 * R; // R sin 30°
    let f_ac = 2.0 * std::f64::consts::PI * 0.072 * q * q / l;
    let c = 2.0 * R * 1.001 * 75f64.to_radians().cos();
    let w = 1.0 - (0.5 * R - (c - 0.5 * R)) / R;
    let diff = (fn_[0][0] - f[0][0]).hypot(fn_[0][1] - f[0][1]);
    let surf = sim.resolved().scene.liquid.surface_tension_n_m;
    let f_ac = f_ac * surf / 0.072;
    assert!(
        (diff - (1.0 - w) * f_ac).abs() < 1e-9 * f_ac,
        "{diff:e} vs {:e}",
        (1.0 - w) * f_ac
    );
}

#[test]
fn rosenbrock_converges_under_line_of_sight() {
    // Two tolerances of the W-method Jacobian (∂w left out) agree to the
    // looser one's position tolerance (rtol·R = 1e-4 R at 1e-4, 10× margin).
    let p = bent(130.0);
    let mut ra = chain("line-of-sight", p, "rosenbrock").resolved().clone();
    ra.scene.solver.rtol = 1e-4;
    let mut a = Simulation::new(&ra).unwrap();
    a.advance_to(1e-6).unwrap();
    let mut rb = chain("line-of-sight", p, "rosenbrock").resolved().clone();
    rb.scene.solver.rtol = 1e-9;
    let mut b = Simulation::new(&rb).unwrap();
    b.advance_to(1e-6).unwrap();
    let err = a
        .positions()
        .iter()
        .zip(b.positions())
        .map(|(u, v)| (u[0] - v[0]).hypot(u[1] - v[1]))
        .fold(0.0, f64::max);
    assert!(
        err < 10.0 * 1e-4 * R,
        "max position difference {:e} R",
        err / R
    );
}
