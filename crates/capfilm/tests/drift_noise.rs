//! The drift-coupled Brownian forcing (`brownian.coupling = "drift"`,
//! docs/DESIGN.md §4): the increment of each attempted step enters the drift
//! as the constant forcing amplitude · ΔW / h. Without forces the motion is
//! free diffusion, which every step then integrates exactly, so each
//! particle ends at its start plus amplitude · W(T) of the forcing's
//! Brownian motion, whatever steps the multirate method took.

use capfilm::forces::brownian::{Brownian, K_B};
use capfilm::scene::{Scene, DEFAULT_SCENE};
use capfilm::simulation::Simulation;
use capfilm::solvers::noise::{BrownianPath, DriftSource};

const N: usize = 50;
const T_END: f64 = 1e-6;

#[test]
fn free_particles_move_by_the_path_exactly() {
    free_particles_move_by(false);
}

/// The same with the replayable path (`brownian.replayable = true`).
#[test]
fn free_particles_move_by_the_replayable_path_exactly() {
    free_particles_move_by(true);
}

fn free_particles_move_by(replayable: bool) {
    let sets: Vec<String> = [
        "capillary.enabled=false",
        "contact.enabled=false",
        "vdw.enabled=false",
        "lubrication.enabled=false",
        "brownian.coupling=\"drift\"",
        "output.t_end_s=1e-6",
        "output.interval_s=1e-7",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain([
        format!("particles.count={N}"),
        format!("brownian.replayable={replayable}"),
    ])
    .collect();
    let scene = Scene::from_toml_with_sets(DEFAULT_SCENE, "the embedded scene", &sets).unwrap();
    let r = scene.resolve().unwrap();
    assert_eq!(r.scene.solver.method.name(), "multirate");
    let mut sim = Simulation::new(&r).unwrap();
    sim.rebuild().unwrap();
    let y0 = sim.y().to_vec();
    let mut steps = 0;
    while sim.t() < T_END {
        sim.step(T_END).unwrap();
        steps += 1;
    }
    assert_eq!(sim.t(), T_END);
    let p = &sim.system().particles;
    let amp = Brownian::overdamped(K_B * r.scene.liquid.temperature_k, &p.zeta).amplitude;
    // W(T) − W(0): the forcing's motion moved on to the last step's end
    let w = match sim.system().drift.as_ref().map(|d| d.source()) {
        Some(DriftSource::Bridged(bm)) if !replayable => {
            let mut bm = bm.clone();
            bm.advance(T_END);
            bm.w_now().to_vec()
        }
        Some(DriftSource::Path(_)) if replayable => {
            let mut w = vec![0.0; 2 * N];
            BrownianPath::new(r.scene.seed, T_END, 2 * N).w(T_END, &mut w);
            w
        }
        _ => panic!("replayable = {replayable}: not the drift source asked for"),
    };
    let rms = (amp[0] * amp[0] * T_END).sqrt();
    let bbox = &sim.system().bbox;
    // tolerance: round-off only. Each step adds its displacement to a
    // position of size ≤ the box side, rounding by ≤ ε·side per coordinate
    // (and the expectation once more); 4 ε·side per step and coordinate
    // pair bounds that (measured: 4.5e-13 of the rms displacement, half
    // an ulp of a coordinate, against a bound of ~(steps + 1)·2.4e-12)
    let tol = 4.0 * (steps + 1) as f64 * f64::EPSILON * bbox.side;
    let mut worst: f64 = 0.0;
    for i in 0..N {
        let expect = [
            y0[2 * i] + amp[i] * w[2 * i],
            y0[2 * i + 1] + amp[i] * w[2 * i + 1],
        ];
        let d = bbox.delta(expect, [sim.y()[2 * i], sim.y()[2 * i + 1]]);
        worst = worst.max(d[0].hypot(d[1]));
    }
    assert!(
        worst <= tol,
        "{steps} steps: worst deviation {worst:e} m from amplitude·W(T), round-off bound {tol:e} m (rms displacement {rms:e} m)"
    );
    // and the forcing did move them: W(T) is not zero
    let moved = (0..N)
        .map(|i| amp[i] * w[2 * i].hypot(w[2 * i + 1]))
        .sum::<f64>()
        / N as f64;
    assert!(moved > 0.3 * rms, "mean displacement {moved:e} m");
}
