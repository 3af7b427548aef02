//! Test of the force kernel: the serial fused and the parallel two-pass
//! paths give bit-identical forces.

use crate::init::clustered::clustered_state;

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
        let bits =
            |f: &[[f64; 2]]| -> Vec<u64> { f.iter().flatten().map(|v| v.to_bits()).collect() };
        assert_eq!(bits(&a), bits(&b));
        assert_eq!(bits(&a), bits(&c));
        assert!(a.iter().any(|f| f[0] != 0.0));
    }
}
