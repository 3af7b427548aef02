//! Particle counts, radii, species, box side and explicit positions of a
//! scene (the part of validation that derives values).

use super::validate::{bad, in_range, num, positive};
use super::{Resolved, Scene, MAX_RANDOM_COVERAGE};
use crate::error::{Error, Result};
use crate::system::Boundary;

impl Scene {
    pub(super) fn resolve_particles(&self) -> Result<Resolved> {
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
