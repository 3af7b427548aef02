//! Part (d) of `capfilm study two-particle`: `verify two-particle` with the
//! default stiff solver and with dopri5 at rtol 1e-10 across scene
//! overrides (radii, filling angle, L0, capillary model, dynamics model,
//! inverse capillary length).

use crate::two_particle::limits::RTOL;
use crate::two_particle::measure::{with_method, CASE_METHODS};
use capfilm::error::Result;
use capfilm::scene::Method;
use capfilm::verify::two_particle::{load_scene, verify};

/// One override of part (d).
#[derive(Clone, Debug)]
pub struct OverrideRow {
    pub label: String,
    pub sets: Vec<String>,
    pub l0: Option<f64>,
    pub reference: String,
    pub q_l0: f64,
    /// (rel_error, f_evals) with the default stiff solver and with dopri5.
    pub stiff: (f64, u64),
    pub dopri5: (f64, u64),
    pub cross_check: f64,
}

/// The overrides of part (d): (label, sets, L0).
pub fn override_list() -> Vec<(String, Vec<String>, Option<f64>)> {
    let v = |s: &[&str]| s.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    vec![
        ("default (case A)".into(), vec![], None),
        (
            "radii 80 + 120 nm".into(),
            v(&["particles.radii_m=[8e-8, 1.2e-7]"]),
            None,
        ),
        (
            "radii 50 + 200 nm".into(),
            v(&["particles.radii_m=[5e-8, 2e-7]"]),
            None,
        ),
        (
            "filling angle 10°".into(),
            v(&["capillary.filling_angle_deg=10"]),
            None,
        ),
        (
            "filling angle 60°".into(),
            v(&["capillary.filling_angle_deg=60"]),
            None,
        ),
        ("L0 = 0.4 µm".into(), vec![], Some(4e-7)),
        ("L0 = 5 µm".into(), v(&["output.t_end_s=2e-5"]), Some(5e-6)),
        (
            "bessel, water q".into(),
            v(&["capillary.model=\"bessel\""]),
            None,
        ),
        (
            "bessel, q = 1e6 /m (qL0 = 1)".into(),
            v(&[
                "capillary.model=\"bessel\"",
                "capillary.inverse_capillary_length_per_m=1e6",
                "output.t_end_s=1e-5",
            ]),
            None,
        ),
        (
            "bessel, q = 1.5e6 /m, L0 = 2 µm (case C)".into(),
            v(&[
                "capillary.model=\"bessel\"",
                "capillary.inverse_capillary_length_per_m=1.5e6",
                "output.t_end_s=1e-5",
            ]),
            Some(2e-6),
        ),
        (
            "auto capillary model".into(),
            v(&["capillary.model=\"auto\""]),
            None,
        ),
        (
            "inertial (case D)".into(),
            v(&["dynamics.model=\"inertial\""]),
            None,
        ),
        (
            "inertial, radii 80 + 120 nm".into(),
            v(&[
                "dynamics.model=\"inertial\"",
                "particles.radii_m=[8e-8, 1.2e-7]",
            ]),
            None,
        ),
        (
            "inertial, bessel, q = 1e6 /m".into(),
            v(&[
                "dynamics.model=\"inertial\"",
                "capillary.model=\"bessel\"",
                "capillary.inverse_capillary_length_per_m=1e6",
                "output.t_end_s=1e-5",
            ]),
            None,
        ),
        (
            "inertial, filling angle 60°, L0 = 0.4 µm".into(),
            v(&[
                "dynamics.model=\"inertial\"",
                "capillary.filling_angle_deg=60",
            ]),
            Some(4e-7),
        ),
    ]
}

/// Part (d): `verify` with both solvers at rtol 1e-10 for one override.
pub fn run_override(
    label: &str,
    sets: &[String],
    l0: Option<f64>,
    user: &[String],
) -> Result<OverrideRow> {
    // a generous end time: the slowest override (filling angle 10°) makes
    // contact at ~3e-6 s
    let mut all = vec!["output.t_end_s=1e-4".to_string()];
    all.extend(sets.iter().cloned());
    all.push(format!("solver.rtol={RTOL:e}"));
    all.extend(user.iter().cloned());
    let base = load_scene(None, &all, l0)?;
    let mut row = OverrideRow {
        label: label.to_string(),
        sets: sets.to_vec(),
        l0,
        reference: String::new(),
        q_l0: f64::NAN,
        stiff: (f64::NAN, 0),
        dopri5: (f64::NAN, 0),
        cross_check: f64::NAN,
    };
    for m in CASE_METHODS {
        let v = verify(&with_method(&base, m, RTOL))?;
        row.reference = v.reference.clone();
        row.q_l0 = v.q_l0;
        row.cross_check = v.cross_check_rel.unwrap_or(f64::NAN);
        let cell = (v.rel_error, v.f_evals);
        if m == Method::Dopri5 {
            row.dopri5 = cell;
        } else {
            row.stiff = cell;
        }
    }
    Ok(row)
}
