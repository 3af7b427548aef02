use capfilm::studies::two_particle::{contact_then, load_scene};
fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut sets: Vec<String> = [
        "dynamics.model=inertial",
        "contact.enabled=true",
        "vdw.enabled=true",
        "vdw.min_gap_m=1e-9",
        "vdw.cutoff_gap_m=1e-3",
        "lubrication.enabled=true",
        "lubrication.min_gap_m=1e-9",
        "lubrication.range_over_reduced_radius=100",
        "output.t_end_s=2e-6",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.extend(args.iter().skip(1).cloned());
    let r = load_scene(None, &sets, None).unwrap();
    let te: f64 = args[0].parse().unwrap();
    let (c, ov) = contact_then(&r, Some(te)).unwrap();
    println!(
        "tc {:e} overlap {:e} rel {:e} fevals {}",
        c.contact_time_s,
        ov.unwrap(),
        (ov.unwrap() - 5.910401682680330077676872765812172e-9)
            / 5.910401682680330077676872765812172e-9,
        c.f_evals
    );
}
