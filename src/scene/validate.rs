//! Validation of a parsed scene and derivation of the values it implies
//! (box side, per-particle radii and species). Every error is one sentence
//! naming the key and the allowed range.

use super::{Method, Scene, MAX_RANDOM_COVERAGE};
use crate::error::{Error, Result};
use crate::scene::{CapillaryModel, DynamicsModel, TimeGrid};

/// Most output rows (linear time grid) or checkpoints a run may ask for.
pub const MAX_OUTPUT_ROWS: f64 = 1e7;
use crate::system::Boundary;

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

fn bad(key: &str, value: impl std::fmt::Display, allowed: &str) -> Error {
    Error::Scene(format!("{key} = {value} is out of range: {allowed}"))
}

/// A float as a user would write it: plain for moderate magnitudes,
/// exponent form otherwise (`1e-7`, not `0.0000001`).
fn num(v: f64) -> String {
    let a = v.abs();
    if !v.is_finite() || a == 0.0 || (1e-3..1e6).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn positive(key: &str, v: f64, unit: &str) -> Result<()> {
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

fn in_range(key: &str, v: f64, lo: f64, hi: f64, what: &str) -> Result<()> {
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
        let s = &self.solver;
        positive("solver.dt_s", s.dt_s, "s")?;
        in_range("solver.rtol", s.rtol, 1e-14, 0.1, "1e-14 ≤ rtol ≤ 0.1")?;
        if let Some(h) = s.h_max_s {
            positive("solver.h_max_s", h, "s")?;
        }
        if let Some(h) = s.h_init_s {
            positive("solver.h_init_s", h, "s")?;
        }
        positive("solver.h_min_s", s.h_min_s, "s")?;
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
        if s.jacobian == crate::scene::JacobianChoice::SpdApprox
            && matches!(s.method, Method::Ros3p | Method::Rodas4)
        {
            return Err(Error::Scene(format!(
                "solver.jacobian = \"spd-approx\" needs a W-method (solver.method = \"rosenbrock\" or \"ros34pw2\"); {} needs the exact Jacobian",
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

    fn resolve_particles(&self) -> Result<Resolved> {
        let p = &self.particles;
        if p.radii_m.is_empty() {
            return Err(Error::Scene("particles.radii_m is empty: give one radius (mono), two (binary) or, with positions_m, one per particle".into()));
        }
        for (i, &r) in p.radii_m.iter().enumerate() {
            positive(&format!("particles.radii_m[{i}]"), r, "m")?;
            if r > 1e-3 {
                return Err(bad(
                    &format!("particles.radii_m[{i}]"),
                    r,
                    "must be ≤ 1e-3 m (the model is for nano- to micro-particles)",
                ));
            }
        }
        let mut scene = self.clone();
        let (n, radii, species, species_radii) = if let Some(pos) = &p.positions_m {
            let n = pos.len();
            if let Some(c) = p.count {
                if c != n {
                    return Err(bad(
                        "particles.count",
                        c,
                        &format!("must equal the number of particles.positions_m ({n})"),
                    ));
                }
            }
            if n < 2 {
                return Err(bad(
                    "particles.positions_m",
                    format!("{n} positions"),
                    "need at least 2 particles",
                ));
            }
            for (i, q) in pos.iter().enumerate() {
                if !(q[0].is_finite() && q[1].is_finite()) {
                    return Err(bad(
                        &format!("particles.positions_m[{i}]"),
                        format!("[{}, {}]", q[0], q[1]),
                        "coordinates must be finite (m)",
                    ));
                }
            }
            let radii: Vec<f64> = match p.radii_m.len() {
                1 => vec![p.radii_m[0]; n],
                m if m == n => p.radii_m.clone(),
                m => {
                    return Err(bad(
                        "particles.radii_m",
                        format!("{m} radii"),
                        &format!("with positions_m give 1 radius or one per particle ({n})"),
                    ));
                }
            };
            let mut distinct = radii.clone();
            distinct.sort_by(|a, b| a.total_cmp(b));
            distinct.dedup();
            if distinct.len() > 255 {
                return Err(bad(
                    "particles.radii_m",
                    format!("{} distinct radii", distinct.len()),
                    "at most 255 distinct radii (species)",
                ));
            }
            let species = radii
                .iter()
                .map(|r| distinct.iter().position(|d| d == r).unwrap_or(0) as u8)
                .collect();
            (n, radii, species, distinct)
        } else {
            let n = p.count.unwrap_or(2000);
            if n < 2 {
                return Err(bad("particles.count", n, "need at least 2 particles"));
            }
            if n > 10_000_000 {
                return Err(bad("particles.count", n, "at most 10000000 particles"));
            }
            if p.radii_m.len() > 2 {
                return Err(bad("particles.radii_m", format!("{} radii", p.radii_m.len()), "random placement takes 1 radius (mono) or 2 (binary); give positions_m for more"));
            }
            if p.fractions.len() != p.radii_m.len() {
                return Err(bad(
                    "particles.fractions",
                    format!("{} fractions", p.fractions.len()),
                    &format!(
                        "must have the same length as particles.radii_m ({})",
                        p.radii_m.len()
                    ),
                ));
            }
            for (i, &f) in p.fractions.iter().enumerate() {
                in_range(
                    &format!("particles.fractions[{i}]"),
                    f,
                    0.0,
                    1.0,
                    "0 ≤ fraction ≤ 1",
                )?;
            }
            let sum: f64 = p.fractions.iter().sum();
            if (sum - 1.0).abs() > 1e-9 {
                return Err(bad(
                    "particles.fractions",
                    format!("{:?} (sum {sum})", p.fractions),
                    "fractions must sum to 1",
                ));
            }
            let counts = largest_remainder(n, &p.fractions);
            let mut radii = Vec::with_capacity(n);
            let mut species = Vec::with_capacity(n);
            for (s, &c) in counts.iter().enumerate() {
                radii.extend(std::iter::repeat_n(p.radii_m[s], c));
                species.extend(std::iter::repeat_n(s as u8, c));
            }
            (n, radii, species, p.radii_m.clone())
        };
        let disc_area: f64 = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
        let r_max = radii.iter().cloned().fold(0.0, f64::max);
        let side = match self.bbox.side_m {
            Some(side) => {
                positive("box.side_m", side, "m")?;
                side
            }
            None => {
                in_range("particles.coverage", p.coverage, 1e-12, MAX_RANDOM_COVERAGE, &format!("0 < coverage ≤ {MAX_RANDOM_COVERAGE} (random sequential placement of discs jams at 0.547)"))?;
                let mut side = (disc_area / p.coverage).sqrt();
                if let (Some(pos), Boundary::Open) = (&p.positions_m, self.bbox.boundary) {
                    let extent = pos.iter().map(|q| q[0].max(q[1])).fold(0.0, f64::max) + r_max;
                    side = side.max(extent * (1.0 + 1e-9));
                }
                side
            }
        };
        if 2.0 * r_max >= side {
            return Err(bad(
                "box.side_m",
                num(side),
                &format!(
                    "the box must be wider than the largest particle diameter {:e} m",
                    2.0 * r_max
                ),
            ));
        }
        if let Some(pos) = &p.positions_m {
            for (i, q) in pos.iter().enumerate() {
                if q[0] < 0.0 || q[1] < 0.0 || q[0] >= side || q[1] >= side {
                    return Err(bad(&format!("particles.positions_m[{i}]"), format!("[{:e}, {:e}]", q[0], q[1]), &format!("positions must lie in the box [0, {side:e}) m in x and y (set box.side_m for a larger box)")));
                }
            }
            in_range(
                "particles.allowed_overlap_fraction",
                p.allowed_overlap_fraction,
                0.0,
                0.5,
                "0 ≤ fraction ≤ 0.5 of the smaller radius",
            )?;
            check_overlaps(
                pos,
                &radii,
                side,
                self.bbox.boundary,
                p.allowed_overlap_fraction,
            )?;
        } else {
            let cov = disc_area / (side * side);
            in_range(
                "particles.coverage (implied by box.side_m)",
                cov,
                0.0,
                MAX_RANDOM_COVERAGE,
                &format!("random placement needs coverage ≤ {MAX_RANDOM_COVERAGE}"),
            )?;
        }
        if let Some(v) = &p.velocities_m_s {
            if v.len() != n {
                return Err(bad(
                    "particles.velocities_m_s",
                    format!("{} velocities", v.len()),
                    &format!("must have one velocity per particle ({n})"),
                ));
            }
            if v.iter().any(|q| !(q[0].is_finite() && q[1].is_finite())) {
                return Err(Error::Scene("particles.velocities_m_s has a non-finite entry: velocities must be finite (m/s)".into()));
            }
        }
        scene.particles.count = Some(n);
        scene.bbox.side_m = Some(side);
        Ok(Resolved {
            scene,
            n,
            side,
            radii,
            species,
            species_radii,
        })
    }
}

/// Split `n` by fractions with the largest-remainder rule (deterministic).
pub fn largest_remainder(n: usize, fractions: &[f64]) -> Vec<usize> {
    let exact: Vec<f64> = fractions.iter().map(|f| f * n as f64).collect();
    let mut counts: Vec<usize> = exact.iter().map(|e| e.floor() as usize).collect();
    let mut left = n.saturating_sub(counts.iter().sum());
    let mut order: Vec<usize> = (0..fractions.len()).collect();
    order.sort_by(|&a, &b| {
        (exact[b] - exact[b].floor())
            .total_cmp(&(exact[a] - exact[a].floor()))
            .then(a.cmp(&b))
    });
    for &i in order.iter().cycle().take(fractions.len() * 2) {
        if left == 0 {
            break;
        }
        counts[i] += 1;
        left -= 1;
    }
    counts
}

/// Explicit positions must not overlap (O(N log N) by sorting on x).
fn check_overlaps(
    pos: &[[f64; 2]],
    radii: &[f64],
    side: f64,
    boundary: Boundary,
    allowed: f64,
) -> Result<()> {
    let bbox = crate::system::SimBox::new(side, boundary);
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let mut order: Vec<usize> = (0..pos.len()).collect();
    order.sort_by(|&a, &b| pos[a][0].total_cmp(&pos[b][0]));
    let reach = 2.0 * r_max;
    let n = order.len();
    for a in 0..n {
        let i = order[a];
        // neighbours in sorted x order, including the periodic wrap-around
        for b in 1..n {
            let j = order[(a + b) % n];
            let mut dx = pos[j][0] - pos[i][0];
            if a + b >= n {
                if boundary == Boundary::Periodic {
                    dx += side;
                } else {
                    break;
                }
            }
            if dx > reach {
                break;
            }
            let d = bbox.delta(pos[i], pos[j]);
            let l = d[0].hypot(d[1]);
            let min_l = radii[i] + radii[j] - allowed * radii[i].min(radii[j]);
            if l < min_l * (1.0 - 1e-9) {
                return Err(Error::Scene(format!(
                    "particles.positions_m[{i}] and [{j}] overlap: centre distance {l:e} m is less than {min_l:e} m (the radius sum less particles.allowed_overlap_fraction = {allowed} of the smaller radius)"
                )));
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
