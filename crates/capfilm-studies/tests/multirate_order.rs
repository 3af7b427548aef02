//! The multirate scheme in `capfilm study convergence --quick`: its
//! measured order against the named limits (`convergence::limits`), on the
//! many-particle problem where it refines and on the overdamped
//! two-particle problems (where it does not: four unknowns).

use capfilm::scene::Method;
use capfilm_studies::convergence::deterministic::{
    adaptive_sweep, k1_problem, overdamped_problem, rtol_grid,
};
use capfilm_studies::convergence::limits::{
    MR_ERROR_FLOOR, MULTIRATE_ORDER, N_FIT_ADAPTIVE, ORDER_BAND, WORK_MARGIN,
};
use capfilm_studies::convergence::multirate::measure;
use capfilm_studies::convergence::report::multirate;
use capfilm_studies::convergence::result::Verdict;

/// The quick variant's multirate section: the scheme refines, its work
/// exponent meets p − `WORK_MARGIN` (the adaptive criterion), its ±`ORDER_BAND`
/// verdict is the one its number gives, and ROS34PW2 on the same problem is
/// within the band (so the problem and its reference are fit to show order 3).
#[test]
fn multirate_order_on_the_quick_many_particle_problem() {
    let m = multirate(&measure(true, &[]).unwrap());
    assert!(
        m.reference_check < MR_ERROR_FLOOR,
        "reference cross-check {:.2e}",
        m.reference_check
    );
    let sweep = |name: &str| m.sweeps.iter().find(|s| s.method == name).unwrap();
    let mr = sweep(Method::Multirate.name());
    let ros = sweep(Method::Ros34pw2.name());
    assert!(
        mr.refined_fraction > 0.0 && mr.points.iter().all(|p| p.inner_steps > 0),
        "the multirate scheme must refine on this problem: {:.3}",
        mr.refined_fraction
    );
    assert_eq!(ros.refined_fraction, 0.0);
    let w = mr.order_from_work;
    assert!(
        w >= MULTIRATE_ORDER - WORK_MARGIN,
        "multirate work exponent {w:.3} against {MULTIRATE_ORDER} - {WORK_MARGIN}"
    );
    assert_eq!(mr.verdict_work, Verdict::Pass);
    assert_eq!(
        mr.verdict_band == Verdict::Pass,
        (w - MULTIRATE_ORDER).abs() <= ORDER_BAND,
        "band verdict of {w:.3}"
    );
    assert!(
        (ros.order_from_work - MULTIRATE_ORDER).abs() <= ORDER_BAND,
        "ros34pw2 work exponent {:.3}",
        ros.order_from_work
    );
    assert!((m.order_departure - (w - MULTIRATE_ORDER)).abs() < 1e-12);
}

/// On the overdamped two-particle problems the multirate rows of the
/// adaptive sweep meet the adaptive criterion too.
#[test]
fn multirate_order_on_the_two_particle_problems() {
    for p in [overdamped_problem(&[]).unwrap(), k1_problem(&[]).unwrap()] {
        let s = adaptive_sweep(
            &p,
            Method::Multirate,
            MULTIRATE_ORDER,
            &rtol_grid(true),
            N_FIT_ADAPTIVE,
        )
        .unwrap();
        let w = -s.fit_work.slope;
        assert!(
            w >= MULTIRATE_ORDER - WORK_MARGIN,
            "multirate on {}: work exponent {w:.3}",
            p.name
        );
    }
}
