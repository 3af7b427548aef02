use capfilm::scene::Scene;
use capfilm::simulation::Simulation;
use std::time::Instant;
fn main() {
    let r = Scene::default().resolve().unwrap();
    let mut sim = Simulation::new(&r).unwrap();
    if let Ok((pts, _)) =
        capfilm::output::csv_out::read_positions(std::path::Path::new("/tmp/r2/final.csv"))
    {
        for (i, p) in pts.iter().enumerate() {
            sim.y[2 * i] = p[0];
            sim.y[2 * i + 1] = p[1];
        }
    }
    sim.rebuild().unwrap();
    let pl = &sim.sys.pairs;
    println!(
        "pairs {} cap {} short {}",
        pl.len(),
        pl.count(1),
        pl.count(2)
    );
    let x = sim.positions().to_vec();
    let mut damped = 0;
    let mut contact = 0;
    for &k in &pl.short {
        let [i, j] = pl.pairs[k as usize];
        let d = sim.sys.bbox.delta(x[i as usize], x[j as usize]);
        let l = (d[0] * d[0] + d[1] * d[1]).sqrt();
        if sim.sys.forces.pair_damping(
            &sim.sys.particles,
            pl.flags[k as usize],
            i as usize,
            j as usize,
            l,
        ) > 0.0
        {
            damped += 1;
        }
        if l < 2e-7 {
            contact += 1;
        }
    }
    println!("damped {damped} in contact {contact}");
    let y = sim.y.clone();
    let t = Instant::now();
    for _ in 0..100 {
        sim.sys.total_force(&y);
    }
    println!("force eval {:?}", t.elapsed() / 100);
}
