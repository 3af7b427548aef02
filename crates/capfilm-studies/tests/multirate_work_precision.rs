//! The multirate rows of `capfilm study work-precision --quick`: the
//! overdamped problems run it over the same tolerances as the other
//! adaptive methods, the inertial ones do not (it refuses second-order
//! systems), and its runs on `many-overdamped` succeed with an error that
//! falls with the tolerance.

use capfilm::scene::Method;
use capfilm_studies::work_precision::problems::{case_a, case_c, case_e, many, many_overdamped};
use capfilm_studies::work_precision::runner::{Algo, Timing};
use capfilm_studies::work_precision::summary::ok;
use capfilm_studies::work_precision::sweep_algo;
use capfilm_studies::StudyOptions;

fn quick() -> StudyOptions {
    StudyOptions {
        quick: true,
        ..Default::default()
    }
}

#[test]
fn multirate_rows_on_the_overdamped_problems_only() {
    let o = quick();
    for p in [case_a(&o).unwrap(), case_c(&o).unwrap()] {
        assert!(p.adaptive.contains(&Method::Multirate), "{}", p.key);
    }
    for p in [case_e(&o).unwrap(), many(40, 1e-7, &o).unwrap()] {
        assert!(!p.adaptive.contains(&Method::Multirate), "{}", p.key);
    }
}

#[test]
fn multirate_on_many_overdamped() {
    let p = many_overdamped(40, 1e-7, &quick()).unwrap();
    assert_eq!(p.key, "many-overdamped");
    assert!(p.adaptive.contains(&Method::Multirate));
    let pts = sweep_algo(&p, Algo::Native(Method::Multirate), Timing { max_reps: 1 });
    assert_eq!(pts.len(), p.rtols.len());
    assert!(pts.iter().all(ok), "{pts:?}");
    for w in pts.windows(2) {
        assert!(w[1].error < w[0].error, "{pts:?}");
    }
}
