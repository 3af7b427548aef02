//! The multirate scheme in `capfilm study convergence --quick`: its
//! measured order against the named limits.

use capfilm::scene::Method;
use capfilm_studies::convergence::multirate::measure;

#[test]
fn probe() {
    let res = measure(true, &[]).unwrap();
    println!("{}", res.problem.reference);
    for s in &res.sweeps {
        println!("{} slope rtol {:.3} work {:.3} fit {}..{}", s.method.name(), s.fit.slope, -s.fit_work.slope, s.fit_work.first, s.fit_work.last);
        for p in &s.points {
            println!("  rtol {:.0e} err {:.3e} f {} acc {} rej {} refined_steps {} inner {} refined {} partial {}", p.rtol, p.err, p.run.f_evals, p.run.accepted, p.run.rejected, p.run.refined_steps, p.run.inner_steps, p.run.refined_unknowns, p.run.partial_f_evals);
        }
    }
    let _ = Method::Multirate;
}
