//! `capillary.neighbors = "cutoff" | "all"` in the force field (issue 12
//! parts 2–3; docs/DESIGN.md §15): the forces against hand-written direct
//! sums, Newton's third law, the exact near/far split of "all", and the
//! W-method Jacobian that leaves far pairs out.

use capfilm::forces::capillary::taper::{Taper, NEAR_REACH_DIAMETERS, TAPER_FRACTION};
use capfilm::scene::Scene;
use capfilm::simulation::Simulation;
use rand::{RngExt, SeedableRng};

const R: f64 = 100e-9;
/// 2πγ Q² for Q = R sin 30°, γ = 0.072 N/m.
fn c2() -> f64 {
    2.0 * std::f64::consts::PI * 0.072 * (0.5 * R) * (0.5 * R)
}

/// A scene of 100 nm particles at `pos` (capillary 1/L only unless
/// `contact`), overdamped, no Brownian motion, with `extra` TOML lines in
/// `[capillary]`.
fn sim(pos: &[[f64; 2]], side: f64, boundary: &str, extra: &str, contact: bool) -> Simulation {
    let text = format!(
        "name = \"cand\"\nseed = 1\n[particles]\nradii_m = [100e-9]\npositions_m = [{}]\n\
         [box]\nboundary = \"{boundary}\"\nside_m = {side:e}\n[capillary]\nmodel = \"asymptotic\"\n{extra}\n\
         [contact]\nenabled = {contact}\n[vdw]\nenabled = false\n\
         [lubrication]\nenabled = false\n[brownian]\nenabled = false\n[dynamics]\n\
         model = \"overdamped\"\n[solver]\nmethod = \"rosenbrock\"\nrtol = 1e-6\n\
         [output]\nt_end_s = 1.0e-6\ninterval_s = 1.0e-7\n",
        pos.iter()
            .map(|p| format!("[{:e}, {:e}]", p[0], p[1]))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let r = Scene::from_toml(&text, "candidates test")
        .unwrap()
        .resolve()
        .unwrap();
    let mut s = Simulation::new(&r).unwrap();
    s.rebuild().unwrap();
    s
}

fn random(n: usize, side: f64, seed: u64) -> Vec<[f64; 2]> {
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut p: Vec<[f64; 2]> = Vec::new();
    while p.len() < n {
        let q = [side * rng.random::<f64>(), side * rng.random::<f64>()];
        if p.iter().all(|o| (o[0] - q[0]).hypot(o[1] - q[1]) > 2.2 * R) {
            p.push(q);
        }
    }
    p
}

fn min_image(d: f64, side: f64) -> f64 {
    d - side * (d / side).round()
}

#[test]
fn cutoff_forces_are_the_tapered_direct_sum_and_conserve_momentum() {
    let side = 8e-6;
    let rc = 2e-6;
    let p = random(300, side, 11);
    let mut s = sim(
        &p,
        side,
        "periodic",
        &format!("screening = \"none\"\nneighbors = \"cutoff\"\ncutoff_m = {rc:e}"),
        false,
    );
    let y = s.y().to_vec();
    let f = s.system_mut().total_force(&y).to_vec();
    let t = Taper::at(rc, TAPER_FRACTION);
    let mut worst = 0.0f64;
    let scale = f.iter().map(|v| v[0].hypot(v[1])).fold(0.0, f64::max);
    for i in 0..p.len() {
        let mut e = [0.0; 2];
        for j in 0..p.len() {
            if i == j {
                continue;
            }
            let dx = min_image(p[j][0] - p[i][0], side);
            let dy = min_image(p[j][1] - p[i][1], side);
            let l = dx.hypot(dy);
            let s = c2() / l * t.value(l);
            e[0] += s * dx / l;
            e[1] += s * dy / l;
        }
        worst = worst.max((e[0] - f[i][0]).hypot(e[1] - f[i][1]));
    }
    assert!(worst <= 1e-12 * scale, "worst {worst:e} of {scale:e}");
    let (sx, sy) = f.iter().fold((0.0, 0.0), |a, v| (a.0 + v[0], a.1 + v[1]));
    assert!(
        sx.abs() <= 1e-13 * scale && sy.abs() <= 1e-13 * scale,
        "{sx:e} {sy:e}"
    );
}

#[test]
fn all_pairs_split_near_and_far_exactly() {
    // Two particles in an open box: at every distance the near (pair list,
    // S_near) and far (tree leaf, 1 − S_near) parts add up to 2πγQ²/L —
    // inside, across and beyond the near hand-over.
    let reach = NEAR_REACH_DIAMETERS * 2.0 * R;
    for l in [
        2.5 * R,
        0.6 * reach,
        0.8 * reach,
        0.99 * reach,
        1.5 * reach,
        30.0 * R,
    ] {
        let p = [[1e-6, 1e-6], [1e-6 + l, 1e-6]];
        let mut s = sim(
            &p,
            2e-5,
            "open",
            "screening = \"none\"\nneighbors = \"all\"",
            false,
        );
        let y = s.y().to_vec();
        let f = s.system_mut().total_force(&y).to_vec();
        let want = c2() / l;
        assert!(
            (f[0][0] - want).abs() <= 1e-12 * want,
            "L = {l:e}: {} vs {want:e}",
            f[0][0]
        );
        assert!(f[0][1].abs() <= 1e-12 * want);
        // Newton's third law for a pair (direct in both parts)
        assert!((f[0][0] + f[1][0]).abs() <= 1e-12 * want);
    }
}

#[test]
fn all_pairs_in_a_periodic_box_follow_the_half_box_taper() {
    // Two particles: beyond half the box side no force; at a quarter of it
    // (the inner end of the taper) the full force
    let side = 2e-5;
    for (l, w) in [(0.25 * side, 1.0), (0.375 * side, 0.5), (0.5 * side, 0.0)] {
        let p = [[1e-6, 1e-6], [1e-6 + l, 1e-6]];
        let mut s = sim(
            &p,
            side,
            "periodic",
            "screening = \"none\"\nneighbors = \"all\"",
            false,
        );
        let y = s.y().to_vec();
        let f = s.system_mut().total_force(&y).to_vec();
        let want = w * c2() / l;
        assert!(
            (f[0][0] - want).abs() <= 1e-12 * c2() / l,
            "L = {l:e}: {} vs {want:e}",
            f[0][0]
        );
    }
}

#[test]
fn rosenbrock_converges_with_far_pairs_left_out_of_the_jacobian() {
    // 60 particles, a 1.9 µm cut-off with contact: most candidate pairs are
    // beyond the Jacobian reach (flagged JACOBIAN_SKIP). The W-method still
    // converges: against rtol 1e-10, the error at rtol 1e-5 is at least 10×
    // below the error at rtol 1e-3 (tolerance proportionality of an order-3
    // pair predicts (1e-2)^(3/4) ≈ 1/32)
    let side = 4e-6;
    let p = random(60, side, 5);
    let run = |rtol: f64| {
        let s = sim(
            &p,
            side,
            "periodic",
            "screening = \"line-of-sight\"\nneighbors = \"cutoff\"\ncutoff_m = 1.9e-6",
            true,
        );
        assert!(s.system().pairs.has_jacobian_skips(), "no pair left out");
        let mut r = s.resolved().clone();
        r.scene.solver.rtol = rtol;
        let mut s = Simulation::new(&r).unwrap();
        s.advance_to(2e-7).unwrap();
        s.positions().to_vec()
    };
    let reference = run(1e-10);
    let err = |x: &[[f64; 2]]| {
        x.iter()
            .zip(&reference)
            .map(|(u, v)| (u[0] - v[0]).hypot(u[1] - v[1]))
            .fold(0.0, f64::max)
    };
    let (loose, tight) = (err(&run(1e-3)), err(&run(1e-5)));
    eprintln!(
        "max position error / R: rtol 1e-3 {:e}, 1e-5 {:e}",
        loose / R,
        tight / R
    );
    assert!(tight * 10.0 < loose, "{tight:e} vs {loose:e}");
}
