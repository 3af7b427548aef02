use capfilm::scene::Scene;
use capfilm::simulation::Simulation;
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let text = std::fs::read_to_string(&args[0]).unwrap();
    let sets: Vec<String> = args[1..].to_vec();
    let r = Scene::from_toml_with_sets(&text, "x", &sets).unwrap().resolve().unwrap();
    let mut sim = Simulation::new(&r).unwrap();
    sim.rebuild().unwrap();
    let n = r.n;
    for k in 0..60 {
        let x0 = sim.y[..2 * n].to_vec();
        let info = sim.step(1e-6).unwrap();
        let mut best = (0.0, 0);
        for i in 0..n {
            let d = ((sim.y[2 * i] - x0[2 * i]).powi(2) + (sim.y[2 * i + 1] - x0[2 * i + 1]).powi(2)).sqrt();
            if d > best.0 {
                best = (d, i);
            }
        }
        let b = sim.sys.force_breakdown(&sim.y, best.1);
        if k % 5 == 0 {
            println!("step {k} h {:.3e} max disp {:.3e} (particle {}) builds {} forces {:?}", info.h, best.0, best.1, sim.rebuilder.builds, b);
        }
    }
}
