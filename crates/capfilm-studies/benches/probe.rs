//! Not a criterion benchmark: a fixed-work driver for instruction counts
//! under `valgrind --tool=callgrind` (repeatable where wall times on a shared
//! machine are not). `cargo bench --bench probe` runs a tiny default; set
//! `PROBE_SETS` (scene overrides, ';'-separated), `PROBE=forces|accel|damp|damp_build|verlet|rebuild|retri|cells|jacobian|floor|floor_forces|floor_damp|floor_noise|scaling|film|lists`, `PROBE_N`
//! (`PROBE_START=random`: the random start instead of the clustered state,
//! `PROBE_START=FILE.csv`: the positions of a positions file;
//! `scaling`: `PROBE_NS`, comma-separated, and `PROBE_ORDER=morton` for Morton-sorted ids)
//! and `PROBE_ITERS`, and run the built binary under callgrind, e.g.
//!
//! ```sh
//! PROBE=verlet PROBE_N=2000 PROBE_ITERS=200 valgrind --tool=callgrind \
//!     target/release/deps/probe-<hash>
//! ```

use capfilm::solvers::{Jacobian, JacobianKind, OdeSystem};
use std::hint::black_box;

fn main() {
    let what = std::env::var("PROBE").unwrap_or_else(|_| "forces".into());
    let n: usize = std::env::var("PROBE_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000);
    let iters: usize = std::env::var("PROBE_ITERS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    // PROBE_SETS: scene overrides for the clustered state, ';'-separated
    // (e.g. "capillary.neighbors=cutoff;capillary.cutoff_m=5e-6")
    let sets: Vec<String> = std::env::var("PROBE_SETS")
        .map(|s| {
            s.split(';')
                .filter(|t| !t.is_empty())
                .map(String::from)
                .collect()
        })
        .unwrap_or_default();
    if what == "scaling" {
        // the performance study's scaling part (`scaling_point`: the
        // clustered paper scene, PROBE_ITERS Verlet steps after the first,
        // rebuilds included) at each N of PROBE_NS (comma-separated), and
        // the log-log exponent of µs/step against N
        let ns: Vec<usize> = std::env::var("PROBE_NS")
            .unwrap_or_else(|_| "2000,8000,32000,128000".into())
            .split(',')
            .map(|s| s.trim().parse().expect("PROBE_NS: comma-separated counts"))
            .collect();
        // PROBE_ORDER=morton: the ids renumbered along a Morton curve first
        let morton = std::env::var("PROBE_ORDER").is_ok_and(|o| o == "morton");
        let mut pts = Vec::new();
        for &m in &ns {
            let p = capfilm_studies::performance::scaling::scaling_point_ordered(
                m,
                iters as u64,
                &sets,
                morton,
            )
            .unwrap();
            eprintln!(
                "scaling N = {m}: {:.1} µs/step, {:.1} ns/particle-step ({} steps, {} pairs, {} triangulations)",
                p.us_per_step, p.ns_per_particle_step, p.steps, p.pairs, p.triangulations
            );
            pts.push((m as f64, p.us_per_step));
        }
        let (e, _, _) = capfilm_studies::report::loglog_fit(&pts);
        eprintln!("scaling exponent (µs/step ∝ N^e): {e:.3}");
        return;
    }
    if what == "ros" {
        // adaptive ROS34PW2 on the paper scene from t = 0: rebuilds against
        // Jacobian pattern changes
        let model = std::env::var("PROBE_MODEL").unwrap_or_else(|_| "overdamped".into());
        let sets = vec![
            "solver.method=rosenbrock".to_string(),
            format!("dynamics.model={model}"),
            "solver.rtol=1e-2".to_string(),
        ];
        let r = capfilm::init::clustered::paper_scene(n, &sets).unwrap();
        let mut sim = capfilm::simulation::Simulation::new(&r).unwrap();
        sim.rebuild().unwrap();
        let start = std::time::Instant::now();
        for _ in 0..iters {
            sim.step(1.0).unwrap();
        }
        let st = sim.stats();
        eprintln!(
            "ros {model} N = {n}: {iters} steps to t = {:.3e} s in {:.2} s: {} rejected, {} factorizations, {} rebuild events ({} triangulations), {} Jacobian patterns",
            sim.t(),
            start.elapsed().as_secs_f64(),
            st.rejected,
            st.factorizations,
            sim.rebuilder().builds + sim.rebuilder().short_builds,
            sim.rebuilder().builds,
            sim.system().jac_pattern
        );
        return;
    }
    if what == "lists" {
        // the embedded default scene (its method; PROBE_SETS on top) from its
        // random start to PROBE_T s: the short-range list checked at every
        // accepted step's end (performance::neighbors::short_list_at_step_ends)
        let t_end: f64 = std::env::var("PROBE_T")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(1e-5);
        let mut all = sets.clone();
        all.push(format!("output.t_end_s={t_end:e}"));
        let r = capfilm::scene::Scene::from_toml_with_sets(
            capfilm::scene::DEFAULT_SCENE,
            "the embedded default scene",
            &all,
        )
        .and_then(|s| s.resolve())
        .expect("PROBE_SETS: a valid scene");
        let e =
            capfilm_studies::performance::neighbors::short_list_at_step_ends(&r).expect("the run");
        eprintln!(
            "lists to {t_end:e} s: {} steps, {} ended with an in-range short-range pair missing from their list ({} pairs), smallest gap of a missing pair {:e} m",
            e.steps, e.steps_with_missing, e.missing, e.smallest_missing_gap_m
        );
        return;
    }
    // PROBE_START=random: the paper scene's random start (seed 1) instead
    // of the clustered state; PROBE_START=FILE.csv: the paper scene at the
    // positions of a positions file (a run's `final.csv`, e.g. the
    // aggregated film of `validation/performance/long-runs/multirate-1ms/
    // seed-1/final.csv`; N from the file)
    let start_file = std::env::var("PROBE_START")
        .ok()
        .filter(|s| s.ends_with(".csv"));
    let mut sim = if let Some(path) = start_file {
        let (pts, _) = capfilm::output::read_positions(std::path::Path::new(&path))
            .expect("PROBE_START: a positions file");
        capfilm::init::clustered::paper_simulation_at(&pts, &sets).expect("the file's state")
    } else if std::env::var("PROBE_START").is_ok_and(|s| s == "random") {
        let r = capfilm::init::clustered::paper_scene(n, &sets).expect("paper scene");
        let mut sim = capfilm::simulation::Simulation::new(&r).expect("random start");
        sim.rebuild().expect("pair list");
        sim
    } else {
        capfilm::init::clustered::clustered_simulation(n, 1, &sets).expect("clustered state")
    };
    let n = sim.n();
    if what == "film" {
        // the paper scene's state (PROBE_START) stepped to PROBE_T s by the
        // method of PROBE_SETS (e.g. the multirate default: "dynamics.model=
        // \"overdamped\";solver.method=\"multirate\";neighbors.skin_fraction=
        // 0.8;solver.rtol=1e-2;solver.jacobian=\"auto-short-range\"", plus
        // "brownian.coupling=\"split\"" or "brownian.enabled=false"):
        // macro steps and wall time (docs/DESIGN.md §4)
        let t_end: f64 = std::env::var("PROBE_T")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(5e-5);
        let start = std::time::Instant::now();
        let mut steps = 0u64;
        while sim.t() < t_end {
            sim.step(t_end).expect("film step");
            steps += 1;
        }
        let st = sim.stats();
        eprintln!(
            "film to {:.3e} s: {steps} accepted steps ({} rejected, inner included) in {:.2} s",
            sim.t(),
            st.rejected,
            start.elapsed().as_secs_f64()
        );
        eprintln!(
            "factorizations {} solves {} details {:?}",
            st.factorizations,
            st.solves,
            sim.solver().details()
        );
        return;
    }
    if let Some(o) = sim.system().pairs.occluders.as_ref() {
        eprintln!(
            "{} pairs, {} occluder candidates",
            sim.system().pairs.pairs.len(),
            o.total()
        );
    }
    let y = sim.y().to_vec();
    let p = 2 * n;
    let mut dy = vec![0.0; y.len()];
    let mut a = vec![0.0; p];
    let mut v = y[p..].to_vec();
    let mut x = y[..p].to_vec();
    let mut jac = Jacobian::default();
    let mut rb = sim.rebuilder().clone();
    rb.policy = capfilm::scene::RebuildPolicy::EveryStep;
    let xp: Vec<[f64; 2]> = capfilm::system::as_points(&y[..p]).to_vec();
    let mut xm = xp.clone();
    rb.build(&xm, &sim.system().particles, &sim.system().bbox)
        .unwrap();
    let mut floor = capfilm_studies::performance::floor::Floor::from_sim(&sim).unwrap();
    let start = std::time::Instant::now();
    for k in 0..iters {
        match what.as_str() {
            "forces" => sim.system_mut().rhs(0.0, &y, &mut dy),
            "accel" => {
                sim.system_mut().conservative_accel(&y[..p], &mut a);
            }
            "damp" => {
                sim.system_mut().damp(&y[..p], &mut v, 0.5e-10, k % 2 == 1);
            }
            "damp_build" => {
                // new positions every call: the cache is rebuilt each time
                x[0] += if k % 2 == 0 { 1e-15 } else { -1e-15 };
                sim.system_mut().damp(&x, &mut v, 0.5e-10, false);
            }
            "verlet" => {
                sim.step(f64::INFINITY).unwrap();
            }
            "rebuild" => sim.rebuild().unwrap(),
            "retri" => {
                // both lists rebuilt after a small move: flip repair + cell list
                for (q, (a, b)) in xm.iter_mut().zip(&xp).enumerate() {
                    let s = 1e-9 * (((q * 7 + k * 13) % 11) as f64 / 5.0 - 1.0);
                    *a = [b[0] + s, b[1] - s];
                }
                black_box(
                    rb.build(&xm, &sim.system().particles, &sim.system().bbox)
                        .unwrap(),
                );
            }
            "cells" => {
                let gap = sim
                    .system()
                    .forces
                    .short_range_gap(0.5 * sim.system().particles.max_radius())
                    + sim.rebuilder().skin;
                black_box(capfilm::neighbors::pairs_within(
                    &xp,
                    &sim.system().particles.radius,
                    &sim.system().bbox,
                    gap,
                ));
            }
            "jacobian" => {
                sim.system_mut()
                    .jacobian(0.0, &y, JacobianKind::SpdApprox, &mut jac);
            }
            // the named floor's loops (studies::floor, benches/floor.rs)
            "floor" => floor.step(),
            "floor_forces" => floor.forces(),
            "floor_damp" => floor.damping(),
            "floor_noise" => floor.noise(),
            other => panic!("unknown PROBE {other}"),
        }
    }
    black_box((&dy, &a, &v, &jac.kx));
    eprintln!(
        "{what} N = {n}: {iters} iterations, {:.1} µs each",
        start.elapsed().as_secs_f64() * 1e6 / iters as f64
    );
}
