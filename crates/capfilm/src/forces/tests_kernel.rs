//! Test of the force kernel: the serial fused and the parallel two-pass
//! paths give bit-identical forces.

use crate::init::clustered::clustered_state;

/// The bits of a force field, to compare two evaluations exactly.
fn bits(f: &[[f64; 2]]) -> Vec<u64> {
    f.iter().flatten().map(|v| v.to_bits()).collect()
}

/// The pair constants of `sim`'s list and the serial fused pass's
/// conservative forces at its positions: the reference of the tests below.
fn fused_reference(sim: &crate::simulation::Simulation) -> (Vec<super::PairConst>, Vec<[f64; 2]>) {
    let (n, sys) = (sim.n(), sim.system());
    let x = crate::system::as_points(&sim.y()[..2 * n]);
    let consts = sys.forces.pair_consts(&sys.particles, &sys.pairs);
    let mut out = vec![[0.0; 2]; n];
    sys.forces.eval_fused(
        &sys.particles,
        &sys.bbox,
        &sys.pairs,
        &consts,
        x,
        None,
        &mut out,
    );
    (consts, out)
}

#[test]
fn serial_and_parallel_paths_are_bit_identical() {
    // above the parallel two-pass's own chunk sizes (4096 pairs, 2048
    // particles), so that it really splits the work
    let (r, y) = clustered_state(6000, 2, &[]).unwrap();
    let mut sim = crate::simulation::Simulation::with_state(&r, 0.0, y).unwrap();
    sim.rebuild().unwrap();
    let n = r.n;
    // some velocity so that drag, dashpot and lubrication act
    for (q, v) in sim.y_mut()[2 * n..].iter_mut().enumerate() {
        *v = 0.01 * ((q * 7919 % 101) as f64 / 50.0 - 1.0);
    }
    let sys = sim.system();
    let x = crate::system::as_points(&sim.y()[..2 * n]);
    let v = crate::system::as_points(&sim.y()[2 * n..]);
    let consts = sys.forces.pair_consts(&sys.particles, &sys.pairs);
    for vel in [None, Some(v)] {
        let mut a = vec![[0.0; 2]; n];
        let mut b = vec![[1.0; 2]; n];
        let mut c = vec![[2.0; 2]; n];
        let mut buf = Vec::new();
        let f = &sys.forces;
        f.eval_fused(
            &sys.particles,
            &sys.bbox,
            &sys.pairs,
            &consts,
            x,
            vel,
            &mut a,
        );
        f.eval_two_pass(
            &sys.particles,
            &sys.bbox,
            &sys.pairs,
            &consts,
            x,
            vel,
            &mut b,
            &mut buf,
            true,
        );
        f.eval_two_pass(
            &sys.particles,
            &sys.bbox,
            &sys.pairs,
            &consts,
            x,
            vel,
            &mut c,
            &mut buf,
            false,
        );
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(bits(&a), bits(&c));
        assert!(a.iter().any(|f| f[0] != 0.0));
    }
}

/// `eval` with the line-of-sight weights from the parallel weight pass (two
/// threads, above `LOS_PAR_MIN_OCCLUDERS`) gives the serial fused pass's
/// forces bit for bit, and so does one thread.
#[test]
fn parallel_weight_pass_is_bit_identical() {
    // line-of-sight on a 2 µm cut-off from the paper scene's random start:
    // long segments, many candidate occluders (Delaunay edges have few
    // within the reach 2 Q_max + 2 d: 430 in the clustered film)
    let sets = [
        "capillary.neighbors=\"cutoff\"".to_string(),
        "capillary.cutoff_m=2e-6".to_string(),
    ];
    let r = crate::init::clustered::paper_scene(2000, &sets).unwrap();
    let mut sim = crate::simulation::Simulation::new(&r).unwrap();
    sim.rebuild().unwrap();
    let n = r.n;
    let sys = sim.system();
    let total = sys.pairs.occluders.as_ref().map_or(0, |o| o.total());
    assert!(total >= super::kernel::LOS_PAR_MIN_OCCLUDERS, "{total}");
    let x = crate::system::as_points(&sim.y()[..2 * n]);
    let (consts, serial) = fused_reference(&sim);
    let f = &sys.forces;
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut out = vec![[1.0; 2]; n];
        let mut buf = Vec::new();
        pool.install(|| {
            f.eval(
                &sys.particles,
                &sys.bbox,
                &sys.pairs,
                &consts,
                x,
                None,
                &mut out,
                &mut buf,
            )
        });
        assert_eq!(bits(&serial), bits(&out), "{threads} threads");
        // with two threads the weights came from the parallel pass
        assert_eq!(buf.len() == sys.pairs.len(), threads > 1);
    }
}

/// The fused pass split at any pair, its tail computed apart
/// (`ForceField::tail_values`, what the helper thread does), gives the
/// whole pass's conservative forces bit for bit, in the clustered film and
/// at the random start (line-of-sight occluders on).
#[test]
fn split_pass_is_bit_identical() {
    let (r, y) = clustered_state(1000, 3, &[]).unwrap();
    let mut clustered = crate::simulation::Simulation::with_state(&r, 0.0, y).unwrap();
    let scene = crate::init::clustered::paper_scene(1000, &[]).unwrap();
    let mut random = crate::simulation::Simulation::new(&scene).unwrap();
    for sim in [&mut clustered, &mut random] {
        sim.rebuild().unwrap();
        let n = sim.n();
        let sys = sim.system();
        assert!(sys.pairs.occluders.as_ref().is_some_and(|o| o.total() > 0));
        let x = crate::system::as_points(&sim.y()[..2 * n]);
        let (consts, whole) = fused_reference(sim);
        let f = &sys.forces;
        let m = sys.pairs.len();
        for split in [0, 1, m / 3, m / 2 + 7, m - 1, m, m + 5] {
            let mut tail = Vec::new();
            f.tail_values(&sys.bbox, &sys.pairs, &consts, x, split, &mut tail);
            assert_eq!(tail.len(), m - split.min(m));
            let mut out = vec![[3.0; 2]; n];
            f.eval_head(
                &sys.particles,
                &sys.bbox,
                &sys.pairs,
                &consts,
                x,
                split,
                &mut out,
            );
            f.finish_split(&sys.bbox, &sys.pairs, x, split, &tail, &mut out);
            assert_eq!(bits(&whole), bits(&out), "split at {split} of {m}");
        }
    }
}
