use capfilm::scene::Scene;
use capfilm::simulation::Simulation;
use std::time::Instant;
fn main() {
    let r = Scene::default().resolve().unwrap();
    let sim = Simulation::new(&r).unwrap();
    let x = sim.positions().to_vec();
    let b = sim.sys.bbox;
    let p = &sim.sys.particles;
    for _ in 0..3 {
        let t = Instant::now();
        let tri = capfilm::neighbors::delaunay(&x, &b).unwrap();
        let t1 = t.elapsed();
        let e = capfilm::neighbors::capillary_edges(
            &tri,
            &x,
            &b,
            capfilm::neighbors::Screening::Gabriel,
        );
        let t2 = t.elapsed();
        let s = capfilm::neighbors::pairs_within(&x, &p.radius, &b, 120e-9);
        let t3 = t.elapsed();
        let pl = capfilm::neighbors::pairlist::PairList::from_sets(x.len(), &e, &s);
        let t4 = t.elapsed();
        println!(
            "delaunay {:?} screen {:?} cells {:?} merge {:?} edges {} short {} pairs {}",
            t1,
            t2 - t1,
            t3 - t2,
            t4 - t3,
            e.len(),
            s.len(),
            pl.len()
        );
    }
}
