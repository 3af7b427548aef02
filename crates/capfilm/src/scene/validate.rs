//! Validation of a parsed scene and derivation of the values it implies
//! (box side, per-particle radii and species). Every error is one sentence
//! naming the key and the allowed range.

use super::{Method, Scene};
use crate::error::{Error, Result};
use crate::scene::{CapillaryModel, DynamicsModel, NoiseCoupling, TimeGrid, MAX_OVERDAMPED_RAMP_M};

/// Most output rows (linear time grid) or checkpoints a run may ask for.
pub const MAX_OUTPUT_ROWS: f64 = 1e7;

/// Largest `output.stop_at_overlap`: an overlap of 2 min(R_i, R_j) puts the
/// smaller centre past the larger one's.
pub const MAX_STOP_OVERLAP: f64 = 2.0;

/// A checked scene with its derived values.
#[derive(Clone, Debug)]
pub struct Resolved {
    /// The scene with `particles.count` and `box.side_m` filled in.
    pub scene: Scene,
    pub n: usize,
    pub side: f64,
    /// Radius of each particle.
    pub radii: Vec<f64>,
    /// Species of each particle (index into `species_radii`).
    pub species: Vec<u8>,
    /// Radius of each species, ascending for explicit positions, in
    /// `radii_m` order for random placement.
    pub species_radii: Vec<f64>,
}

pub(super) fn bad(key: &str, value: impl std::fmt::Display, allowed: &str) -> Error {
    Error::Scene(format!("{key} = {value} is out of range: {allowed}"))
}

/// A float as a user would write it: plain for moderate magnitudes,
/// exponent form otherwise (`1e-7`, not `0.0000001`).
pub(super) fn num(v: f64) -> String {
    let a = v.abs();
    if !v.is_finite() || a == 0.0 || (1e-3..1e6).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

pub(super) fn positive(key: &str, v: f64, unit: &str) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(bad(
            key,
            num(v),
            &format!("must be finite and > 0 ({unit})"),
        ))
    }
}

pub(super) fn in_range(key: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<()> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else {
        Err(bad(key, num(v), &format!("allowed {what}")))
    }
}

impl Scene {
    /// Check every value and derive the box side and particle radii.
    pub fn resolve(&self) -> Result<Resolved> {
        let p = &self.particles;
        positive("particles.density_kg_m3", p.density_kg_m3, "kg/m³")?;
        let l = &self.liquid;
        positive("liquid.temperature_K", l.temperature_k, "K")?;
        positive("liquid.density_kg_m3", l.density_kg_m3, "kg/m³")?;
        positive("liquid.viscosity_Pa_s", l.viscosity_pa_s, "Pa s")?;
        positive("liquid.surface_tension_N_m", l.surface_tension_n_m, "N/m")?;
        in_range(
            "liquid.gravity_m_s2",
            l.gravity_m_s2,
            0.0,
            1e6,
            "0 ≤ g ≤ 1e6 m/s²",
        )?;
        let c = &self.capillary;
        in_range(
            "capillary.filling_angle_deg",
            c.filling_angle_deg,
            1e-9,
            90.0,
            "0 < φ ≤ 90 degrees",
        )?;
        in_range(
            "capillary.contact_angle_deg",
            c.contact_angle_deg,
            0.0,
            180.0,
            "0 ≤ θ ≤ 180 degrees",
        )?;
        if let Some(q) = c.inverse_capillary_length_per_m {
            positive("capillary.inverse_capillary_length_per_m", q, "1/m")?;
        } else if c.enabled && l.gravity_m_s2 == 0.0 && c.model == CapillaryModel::Bessel {
            return Err(Error::Scene(
                "capillary.model = \"bessel\" needs q = sqrt(ρ g / γ) > 0: liquid.gravity_m_s2 must be > 0 or capillary.inverse_capillary_length_per_m set".into(),
            ));
        }
        in_range(
            "capillary.auto_tolerance",
            c.auto_tolerance,
            1e-16,
            0.5,
            "1e-16 ≤ tolerance ≤ 0.5",
        )?;
        positive("capillary.cutoff_m", c.cutoff_m, "m")?;
        in_range(
            "capillary.tree_theta",
            c.tree_theta,
            0.0,
            1.0,
            "0 ≤ θ ≤ 1 (0: direct sum)",
        )?;
        use crate::scene::{CandidatesSpec, ScreeningSpec};
        if c.screening == ScreeningSpec::Gabriel && c.neighbors != CandidatesSpec::Delaunay {
            return Err(Error::Scene(format!(
                "capillary.screening = \"gabriel\" needs capillary.neighbors = \"delaunay\" (the Gabriel test is defined on Delaunay edges), not \"{}\"; use \"line-of-sight\" or \"none\"",
                c.neighbors.name()
            )));
        }
        if c.neighbors == CandidatesSpec::All && c.screening != ScreeningSpec::None {
            return Err(Error::Scene(
                "capillary.neighbors = \"all\" is pairwise superposition and needs capillary.screening = \"none\"; line-of-sight applies to \"delaunay\" and \"cutoff\"".into(),
            ));
        }
        let ct = &self.contact;
        positive("contact.spring_N_m", ct.spring_n_m, "N/m")?;
        in_range(
            "contact.restitution",
            ct.restitution,
            1e-6,
            1.0,
            "1e-6 ≤ e ≤ 1",
        )?;
        let v = &self.vdw;
        in_range("vdw.hamaker_J", v.hamaker_j, 0.0, 1e-15, "0 ≤ A ≤ 1e-15 J")?;
        positive("vdw.min_gap_m", v.min_gap_m, "m")?;
        in_range(
            "contact.switch_width_m",
            ct.switch_width_m,
            0.0,
            1e-8,
            "0 ≤ w ≤ 1e-8 m (0: the sharp onset)",
        )?;
        in_range(
            "vdw.switch_width_m",
            v.switch_width_m,
            0.0,
            v.min_gap_m,
            "0 ≤ w ≤ vdw.min_gap_m (0: the sharp floor)",
        )?;
        if let Some(cut) = v.cutoff_gap_m {
            if !(cut.is_finite() && cut > v.min_gap_m) {
                return Err(bad(
                    "vdw.cutoff_gap_m",
                    num(cut),
                    "must be finite and larger than vdw.min_gap_m (m)",
                ));
            }
        }
        let lu = &self.lubrication;
        positive("lubrication.min_gap_m", lu.min_gap_m, "m")?;
        in_range(
            "lubrication.range_over_reduced_radius",
            lu.range_over_reduced_radius,
            1e-6,
            100.0,
            "1e-6 ≤ range ≤ 100 reduced radii",
        )?;
        in_range(
            "lubrication.overdamped_ramp_m",
            lu.overdamped_ramp_m,
            0.0,
            MAX_OVERDAMPED_RAMP_M,
            "0 ≤ w ≤ 1e-8 m (0: the resistance ends at contact)",
        )?;
        let s = &self.solver;
        positive("solver.dt_s", s.dt_s, "s")?;
        in_range("solver.rtol", s.rtol, 1e-14, 0.1, "1e-14 ≤ rtol ≤ 0.1")?;
        if !(s.fac_max > 1.0 && s.fac_max <= 100.0) {
            return Err(Error::Scene(format!(
                "solver.fac_max = {} is out of range: must be 1 < fac_max ≤ 100",
                s.fac_max
            )));
        }
        in_range("solver.safety", s.safety, 0.5, 1.0, "0.5 ≤ safety ≤ 1")?;
        let max = crate::solvers::multirate::REFINE_MAX;
        if !(s.refine_fraction > 0.0 && s.refine_fraction < max) {
            return Err(Error::Scene(format!(
                "solver.refine_fraction = {} is out of range: must be 0 < refine_fraction < {max}",
                s.refine_fraction
            )));
        }
        if let Some(h) = s.h_max_s {
            positive("solver.h_max_s", h, "s")?;
        }
        if let Some(h) = s.h_init_s {
            positive("solver.h_init_s", h, "s")?;
        }
        positive("solver.h_min_s", s.h_min_s, "s")?;
        positive("solver.max_speed_m_s", s.max_speed_m_s, "m/s")?;
        in_range(
            "neighbors.displacement_fraction",
            self.neighbors.displacement_fraction,
            1e-6,
            1.0,
            "1e-6 ≤ fraction ≤ 1",
        )?;
        let a = &self.analysis;
        in_range(
            "analysis.bond_tolerance",
            a.bond_tolerance,
            0.0,
            1.0,
            "0 ≤ ε ≤ 1",
        )?;
        if a.rdf_bins == 0 || a.rdf_bins > 100_000 {
            return Err(bad(
                "analysis.rdf_bins",
                a.rdf_bins,
                "allowed 1 ≤ bins ≤ 100000",
            ));
        }
        positive(
            "analysis.rdf_max_over_d",
            a.rdf_max_over_d,
            "mean diameters",
        )?;
        let o = &self.output;
        positive("output.t_end_s", o.t_end_s, "s")?;
        positive("output.interval_s", o.interval_s, "s")?;
        if o.interval_s > o.t_end_s {
            return Err(bad(
                "output.interval_s",
                num(o.interval_s),
                &format!("must not exceed output.t_end_s = {}", num(o.t_end_s)),
            ));
        }
        // Every output time is held in memory and written as a row: bound
        // their number (a tiny interval would otherwise exhaust memory).
        let rows = o.t_end_s / o.interval_s;
        if o.time_grid == TimeGrid::Linear && rows > MAX_OUTPUT_ROWS {
            return Err(bad(
                "output.interval_s",
                num(o.interval_s),
                &format!("output.t_end_s / interval_s = {rows:.1e} output rows is more than {MAX_OUTPUT_ROWS:e}"),
            ));
        }
        if let Some(ti) = o.trajectory_interval_s {
            in_range(
                "output.trajectory_interval_s",
                ti,
                0.0,
                f64::MAX,
                "≥ 0 s (0 writes no trajectory)",
            )?;
        }
        if let Some(ci) = o.checkpoint_interval_s {
            positive("output.checkpoint_interval_s", ci, "s")?;
            let k = o.t_end_s / ci;
            if k > MAX_OUTPUT_ROWS {
                return Err(bad(
                    "output.checkpoint_interval_s",
                    num(ci),
                    &format!("output.t_end_s / checkpoint_interval_s = {k:.1e} checkpoints is more than {MAX_OUTPUT_ROWS:e}"),
                ));
            }
        }
        if !(0.0..=MAX_STOP_OVERLAP).contains(&o.stop_at_overlap) {
            return Err(bad(
                "output.stop_at_overlap",
                num(o.stop_at_overlap),
                &format!(
                    "allowed 0 ≤ fraction ≤ {MAX_STOP_OVERLAP} of the smaller radius (0: off)"
                ),
            ));
        }
        if !(0.0..=1.0).contains(&o.stop_at_largest_cluster) {
            return Err(bad(
                "output.stop_at_largest_cluster",
                num(o.stop_at_largest_cluster),
                "allowed 0 ≤ fraction ≤ 1 of the particles (0: off)",
            ));
        }
        if o.points_per_decade == 0 || o.points_per_decade > 10_000 {
            return Err(bad(
                "output.points_per_decade",
                o.points_per_decade,
                "allowed 1 ≤ points ≤ 10000",
            ));
        }
        let steps = (o.t_end_s
            / if s.method.is_adaptive() {
                s.h_min_s.max(1e-18)
            } else {
                s.dt_s
            })
        .max(0.0);
        if !s.method.is_adaptive() && steps > 1e13 {
            return Err(bad(
                "solver.dt_s",
                num(s.dt_s),
                &format!("output.t_end_s / dt_s = {steps:.1e} steps is more than 1e13"),
            ));
        }
        if matches!(
            s.jacobian,
            crate::scene::JacobianChoice::SpdApprox
                | crate::scene::JacobianChoice::ShortRange
                | crate::scene::JacobianChoice::StiffShortRange
        ) && matches!(s.method, Method::Ros3p | Method::Rodas4)
        {
            return Err(Error::Scene(format!(
                "solver.jacobian = \"{}\" needs a W-method (solver.method = \"rosenbrock\" or \"ros34pw2\"); {} needs the exact Jacobian",
                match s.jacobian {
                    crate::scene::JacobianChoice::ShortRange => "short-range",
                    crate::scene::JacobianChoice::StiffShortRange => "stiff-short-range",
                    _ => "spd-approx",
                },
                s.method.name()
            )));
        }
        if s.error_estimate == crate::scene::ErrorEstimateChoice::Filtered
            && !matches!(
                s.method,
                Method::Rosenbrock
                    | Method::Ros34pw2
                    | Method::Ros3p
                    | Method::Rodas4
                    | Method::Multirate
            )
        {
            return Err(Error::Scene(format!(
                "solver.error_estimate = \"filtered\" needs a Rosenbrock method (its stage matrix filters the estimate); {} has no stage matrix: use \"plain\"",
                s.method.name()
            )));
        }
        if self.dynamics.model == DynamicsModel::Inertial && s.method == Method::Multirate {
            return Err(Error::Scene(
                "solver.method = \"multirate\" needs dynamics.model = \"overdamped\" (a first-order system); for the inertial model use solver.method = \"verlet\" (the paper's scheme) or \"rosenbrock\"".into(),
            ));
        }
        if self.brownian.enabled
            && self.brownian.coupling == NoiseCoupling::Drift
            && s.method != Method::Multirate
        {
            return Err(Error::Scene(format!(
                "brownian.coupling = \"drift\" needs solver.method = \"multirate\" (the method that sets the Brownian forcing for each attempt); with {} use brownian.coupling = \"split\"",
                s.method.name()
            )));
        }
        if self.dynamics.model == DynamicsModel::Overdamped && s.method == Method::VerletExplicit {
            return Err(Error::Scene(
                "solver.method = \"verlet-explicit\" needs dynamics.model = \"inertial\" (it staggers positions and velocities); use euler, heun, rk4 or an adaptive method".into(),
            ));
        }
        self.resolve_particles()
    }
}
#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::largest_remainder;

    #[test]
    fn largest_remainder_splits_exactly() {
        assert_eq!(largest_remainder(2000, &[0.5, 0.5]), vec![1000, 1000]);
        assert_eq!(largest_remainder(7, &[0.5, 0.5]), vec![4, 3]);
        assert_eq!(largest_remainder(3, &[1.0]), vec![3]);
    }

    #[test]
    fn default_side_gives_coverage() {
        let r = Scene::default().resolve().unwrap();
        let cov = 2000.0 * std::f64::consts::PI * 1e-14 / (r.side * r.side);
        assert!((cov - 0.05).abs() < 1e-12);
    }

    #[test]
    fn bad_values_name_their_key() {
        let cases: Vec<(&str, &str)> = vec![
            ("particles.radii_m=[-1e-7]", "particles.radii_m[0]"),
            ("particles.coverage=0.95", "particles.coverage"),
            ("particles.count=1", "particles.count"),
            ("particles.fractions=[0.7]", "particles.fractions"),
            ("solver.dt_s=0.0", "solver.dt_s"),
            ("liquid.viscosity_Pa_s=nan", "liquid.viscosity_Pa_s"),
        ];
        for (set, key) in cases {
            let e = Scene::from_toml_with_sets("", "t", &[set.to_string()])
                .and_then(|s| s.resolve().map(|_| ()))
                .unwrap_err();
            assert!(e.to_string().contains(key), "{set}: {e}");
        }
    }

    #[test]
    fn overlapping_positions_are_rejected_across_the_periodic_seam() {
        let text = "[particles]\npositions_m = [[1e-8, 5e-7], [9.9e-7, 5e-7]]\nradii_m = [1e-7]\n[box]\nside_m = 1e-6\n";
        let e = Scene::from_toml(text, "t").unwrap().resolve().unwrap_err();
        assert!(e.to_string().contains("overlap"), "{e}");
    }
}
