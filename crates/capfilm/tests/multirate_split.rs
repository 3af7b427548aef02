//! Forces split across the multirate levels (docs/DESIGN.md §17, issue 11's
//! known risks): a hexagonal cluster of seven 100 nm particles, held by the
//! capillary pull against the contact push, met by an eighth particle whose
//! fast approach the macro step cannot follow, so that it and its contact
//! partners are refined while the rest of the cluster stays on the macro
//! step. The pairs between refined and slow particles then have their action
//! and reaction integrated at different levels.

use capfilm::scene::{Scene, DEFAULT_SCENE};
use capfilm::simulation::Simulation;

const R: f64 = 100e-9;
const GAP: f64 = 2e-9;
const INCOMING_GAP: f64 = 30e-9;
const SIDE: f64 = 8e-6;
/// Isolated particles on a coarse grid around the cluster (slow: they keep
/// the refined share below REFINE_MAX).
const GRID: usize = 8;

fn cluster_scene(method: &str, rtol: f64) -> capfilm::scene::Resolved {
    let sets: Vec<String> = [
        "brownian.enabled=false".to_string(),
        "box.boundary=\"open\"".to_string(),
        format!("box.side_m={SIDE:e}"),
        format!("solver.method=\"{method}\""),
        format!("solver.rtol={rtol:e}"),
    ]
    .to_vec();
    let mut scene = Scene::from_toml_with_sets(DEFAULT_SCENE, "the embedded scene", &sets).unwrap();
    let c = 0.5 * SIDE;
    let d = 2.0 * R + GAP;
    let mut pos = vec![[c, c]];
    for k in 0..6 {
        let a = std::f64::consts::PI / 3.0 * k as f64;
        pos.push([c + d * a.cos(), c + d * a.sin()]);
    }
    pos.push([c + 2.0 * d + 2.0 * R + INCOMING_GAP, c]);
    let a = SIDE / GRID as f64;
    for i in 0..GRID {
        for j in 0..GRID {
            let p = [(i as f64 + 0.5) * a, (j as f64 + 0.5) * a];
            if (p[0] - c).hypot(p[1] - c) > 1.5e-6 {
                pos.push(p);
            }
        }
    }
    scene.particles.count = Some(pos.len());
    scene.particles.positions_m = Some(pos);
    scene.resolve().unwrap()
}

fn centroid(y: &[f64], n: usize) -> [f64; 2] {
    let mut s = [0.0; 2];
    for i in 0..n {
        s[0] += y[2 * i] / n as f64;
        s[1] += y[2 * i + 1] / n as f64;
    }
    s
}

/// The centroid's displacement at `t_end`, the refined unknowns summed
/// over the macro steps, and the accepted steps.
fn centroid_drift(method: &str, rtol: f64, t_end: f64) -> (f64, f64, u64) {
    let r = cluster_scene(method, rtol);
    let mut sim = Simulation::new(&r).unwrap();
    let n = sim.n();
    let c0 = centroid(sim.y(), n);
    while sim.t() < t_end {
        sim.step(t_end).unwrap();
    }
    let c1 = centroid(sim.y(), n);
    let refined = (sim.solver().details().iter())
        .find(|(k, _)| *k == "refined_unknowns")
        .map_or(0.0, |(_, v)| *v);
    let steps = sim.solver().stats().accepted;
    ((c1[0] - c0[0]).hypot(c1[1] - c0[1]), refined, steps)
}

/// Round-off of the centroid over `steps` steps: each step rounds every
/// coordinate (≤ SIDE) to within an ulp, ε·SIDE, and the centroid averages
/// them, so it moves by at most steps · ε · SIDE.
fn round_off(steps: u64) -> f64 {
    steps as f64 * f64::EPSILON * SIDE
}

/// Every pair force is antisymmetric and every drag the same (one radius,
/// no Brownian motion), so the model keeps the centroid where it is; so
/// does every single-rate W-method step (1ᵀ(M − hγK) = 1ᵀM, since every
/// pair block of K has the form [[B, −B], [−B, B]]: a pair force depends on
/// the difference of the two positions only). The multirate step does
/// not: a pair of a refined and a slow particle pushes the refined one along
/// its sub-steps and the slow one along the macro step. The drift this
/// leaves is a sum of local errors of the split, one per macro step, each
/// within the position tolerance tol = rtol · R. A split that pushed
/// persistently one way would add them coherently, M · tol after M macro
/// steps; errors of varying sign add to about √M · tol. The test requires
/// the incoherent bound, √M · tol, which a persistent opposition fails
/// (M = 151 macro steps at rtol 1e-3: 12 tol against 151 tol), and that the
/// drift shrinks in proportion to rtol (least-squares slope over rtol ≥
/// 0.75; the split's error is O(rtol)). The slope is fitted over the three
/// tightest tolerances, where the error sets the macro steps: the list guard
/// and the displacement bound set part of the macro steps at rtol 1e-2
/// (docs/DESIGN.md §17). Measured (stop 28, the bound one skin): drift / tol
/// = 0.30, 1.05, 0.36, 0.35 at rtol 1e-2 … 1e-5 over 103, 151, 318, 683
/// macro steps; with half a skin (stops 16–27's bound) 1.05 was 0.49.
#[test]
fn a_pair_split_across_levels_moves_the_centroid_by_less_than_the_tolerance() {
    let t_end = 2e-6;
    let rtols = [1e-2, 1e-3, 1e-4, 1e-5];
    let mut logs = Vec::new();
    for rtol in rtols {
        let tol = rtol * R;
        let (single, _, steps) = centroid_drift("rosenbrock", rtol, t_end);
        assert!(
            single < round_off(steps),
            "rosenbrock at rtol {rtol:e}: the centroid moved {single:e} m in {steps} steps"
        );
        let (drift, refined, macro_steps) = centroid_drift("multirate", rtol, t_end);
        assert!(refined > 0.0, "multirate at rtol {rtol:e} refined nothing");
        let bound = (macro_steps as f64).sqrt() * tol;
        assert!(
            drift < bound,
            "multirate at rtol {rtol:e}: the centroid moved {drift:e} m over {macro_steps} macro steps, above √M · tol = {bound:e} m"
        );
        if rtol < 1e-2 {
            logs.push((rtol.ln(), drift.ln()));
        }
    }
    let n = logs.len() as f64;
    let (mx, my) = logs
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let (sxy, sxx) = (logs.iter()).fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx) * (x - mx))
    });
    let slope = sxy / sxx;
    assert!(slope >= 0.75, "centroid drift ∝ rtol^{slope}: {logs:?}");
}
