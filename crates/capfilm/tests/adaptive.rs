//! Adaptive solvers against the two-particle references (issue: adaptive
//! solvers): analytic contact time over rtol 1e-4 … 1e-10, the contact case
//! E of `data/reference/two_particle`, and the stiff variant where the
//! explicit method is held at its stability limit.

use capfilm::verify::two_particle::{contact_then, load_scene, numeric_contact};

fn scene(sets: &[&str]) -> capfilm::scene::Resolved {
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    load_scene(None, &sets, None).unwrap()
}

/// Case A: overdamped 1/L, t_c = 4.0e-7 s exactly. Every adaptive method
/// lands within 10·rtol of it at every tolerance.
#[test]
fn adaptive_methods_reach_the_analytic_contact_time() {
    for method in [
        "dopri5",
        "dop853",
        "rosenbrock",
        "ros3p",
        "rodas4",
        "multirate",
    ] {
        for rtol in [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10] {
            let r = scene(&[
                &format!("solver.method={method}"),
                &format!("solver.rtol={rtol:e}"),
            ]);
            let c = numeric_contact(&r).unwrap();
            let err = (c.contact_time_s - 4.0e-7).abs() / 4.0e-7;
            assert!(
                err <= 10.0 * rtol,
                "{method} at rtol {rtol:e}: relative error {err:e}"
            );
        }
    }
}

/// Case A again with the options of the Rosenbrock engine that the step
/// diagnosis measures (docs/DESIGN.md §17): the short-range W-matrix (here
/// the pair is a capillary pair until it is close, so W is the mass matrix
/// alone: the W-method keeps its order with any matrix) and the filtered
/// error estimate. Both land within 10·rtol of the contact time.
#[test]
fn rosenbrock_options_reach_the_analytic_contact_time() {
    for option in [
        "solver.jacobian=short-range",
        "solver.error_estimate=filtered",
    ] {
        for rtol in [1e-4, 1e-6, 1e-8, 1e-10] {
            let r = scene(&[
                "solver.method=rosenbrock",
                option,
                &format!("solver.rtol={rtol:e}"),
            ]);
            let c = numeric_contact(&r).unwrap();
            let err = (c.contact_time_s - 4.0e-7).abs() / 4.0e-7;
            assert!(
                err <= 10.0 * rtol,
                "{option} at rtol {rtol:e}: relative error {err:e}"
            );
        }
    }
}

fn case_e(sets: &[&str]) -> capfilm::scene::Resolved {
    let mut all = vec![
        "dynamics.model=inertial",
        "contact.enabled=true",
        "vdw.enabled=true",
        "vdw.min_gap_m=1e-9",
        "vdw.cutoff_gap_m=1e-3",
        "lubrication.enabled=true",
        "lubrication.min_gap_m=1e-9",
        "lubrication.range_over_reduced_radius=100",
        "output.t_end_s=2e-6",
    ];
    all.extend_from_slice(sets);
    scene(&all)
}

const CASE_E_CONTACT: f64 = 5.005437533038135179863668131765901e-7;
const CASE_E_OVERLAP: f64 = 5.910401682680330077676872765812172e-9;

/// Case E: contact spring + dashpot + lubrication + vdW, settling into
/// contact; its right-hand side jumps at contact. The settled overlap
/// δ ≈ 5.9 nm is resolved to the position tolerance rtol·R_min (1e-13 m at
/// rtol 1e-6, i.e. 1.7e-5 of δ, where an explicit method at its stability
/// limit keeps an oscillation of that size), so the 1e-6 relative check
/// applies from rtol 1e-8 on (position tolerance 1.7e-7 of δ).
#[test]
fn contact_case_e_is_reproduced() {
    for method in ["rosenbrock", "dopri5"] {
        for rtol in [1e-6, 1e-8, 1e-10] {
            let r = case_e(&[
                &format!("solver.method={method}"),
                &format!("solver.rtol={rtol:e}"),
            ]);
            let (c, overlap) = contact_then(&r, Some(2e-6)).unwrap();
            let err = (c.contact_time_s - CASE_E_CONTACT).abs() / CASE_E_CONTACT;
            assert!(
                err <= 10.0 * rtol,
                "{method} rtol {rtol:e}: contact time error {err:e}"
            );
            let ov = overlap.unwrap();
            let oerr = (ov - CASE_E_OVERLAP).abs() / CASE_E_OVERLAP;
            let bound = if rtol <= 1e-8 {
                1e-6
            } else {
                10.0 * rtol * 1e-7 / CASE_E_OVERLAP
            };
            assert!(
                oerr <= bound,
                "{method} rtol {rtol:e}: settled overlap {ov:e}, error {oerr:e} > {bound:e}"
            );
        }
    }
}

/// The stiffer variant: lubrication keeps acting through contact with its gap
/// floored at 0.4 nm (damping rate c/m_ij ≈ 4.5e10 1/s). DOPRI5 is held at its
/// stability limit (|λ| h ≤ ~3.3), the Rosenbrock W-method is not.
#[test]
fn stiff_contact_needs_the_stiff_solver() {
    let sets = [
        "lubrication.through_contact=true",
        "lubrication.min_gap_m=0.4e-9",
        "solver.rtol=1e-6",
    ];
    let mut counts = Vec::new();
    for method in ["dopri5", "rosenbrock"] {
        let mut s: Vec<&str> = sets.to_vec();
        let m = format!("solver.method={method}");
        s.push(&m);
        let r = case_e(&s);
        let (c, overlap) = contact_then(&r, Some(2e-6)).unwrap();
        assert!(overlap.unwrap() > 0.0);
        // total work to 2 µs
        counts.push((method, c.f_evals));
    }
    let r = case_e(&[sets[0], sets[1], sets[2], "solver.method=dopri5"]);
    let mut sim = capfilm::simulation::Simulation::new(&r).unwrap();
    sim.disable_noise();
    sim.advance_to(2e-6).unwrap();
    let dopri = sim.stats().f_evals;
    let r = case_e(&[sets[0], sets[1], sets[2], "solver.method=rosenbrock"]);
    let mut sim = capfilm::simulation::Simulation::new(&r).unwrap();
    sim.disable_noise();
    sim.advance_to(2e-6).unwrap();
    let ros = sim.stats().f_evals;
    // the damping rate at the floor: c/m_ij with c = 6πμ R_ij²/d_min
    let c = 6.0 * std::f64::consts::PI * 1e-3 * 2.5e-15 / 0.4e-9;
    let m_red = 0.5 * 1250.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-21;
    let rate = c / m_red;
    let limit = 3.3 / rate;
    // most of [0, 2 µs] is resting contact: dopri5 needs about (2 µs − t_c)/limit steps of 6 evals
    let expected = (2e-6 - CASE_E_CONTACT) / limit * 6.0;
    eprintln!("f-evals to 2 µs: dopri5 {dopri}, rosenbrock {ros}; dopri5 stability-limited estimate {expected:.0}; with events {counts:?}");
    assert!(
        dopri as f64 > 0.5 * expected,
        "dopri5 should sit at its stability limit: {dopri} f-evals vs ~{expected:.0}"
    );
    assert!(
        dopri >= 10 * ros,
        "rosenbrock needs ≥ 10× fewer f-evals: dopri5 {dopri}, rosenbrock {ros}"
    );
}
