//! Realistic, partially aggregated configurations for the benchmarks and the
//! scaling part of the performance study, at any particle count, without
//! running a simulation first.
//!
//! The paper scene after a few microseconds is a mix of free particles and
//! compact hexagonal clusters of a few to a few tens of particles (IOF ≈ 0.2,
//! mean coordination ≈ 2.8 at 10 µs). [`clustered_positions`] imitates that:
//! it places hexagonal patches (sizes drawn from {1, 1, 2, 3, 7, 7, 12, 19,
//! 37}, random orientation) at random, non-overlapping positions, with
//! centre distances `2R − δ` inside a patch (δ ∈ [1, 5] nm: contact overlaps
//! of the size the capillary + vdW load gives, δ ≈ F/k_p) and a small jitter,
//! so that contact, the vdW floor, lubrication and the capillary force over
//! Delaunay edges of every length are all exercised. Patches keep a gap of at
//! least 5 nm to each other (some fall inside the lubrication range).

use crate::error::{Error, Result};
use crate::scene::{Resolved, Scene, DEFAULT_SCENE};
use crate::system::SimBox;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

/// Patch sizes, drawn uniformly from this list (mean ≈ 10 particles).
const SIZES: [usize; 9] = [1, 1, 2, 3, 7, 7, 12, 19, 37];

/// Lattice points of a hexagonal patch of `k` sites around the origin, unit
/// spacing, nearest to the centre first.
fn hex_patch(k: usize) -> Vec<[f64; 2]> {
    let r = ((k as f64).sqrt() as i64) + 2;
    let mut pts = Vec::new();
    for a in -r..=r {
        for b in -r..=r {
            let x = a as f64 + 0.5 * b as f64;
            let y = b as f64 * 0.75f64.sqrt();
            pts.push([x, y]);
        }
    }
    pts.sort_by(|p, q| {
        let dp = p[0] * p[0] + p[1] * p[1];
        let dq = q[0] * q[0] + q[1] * q[1];
        dp.total_cmp(&dq)
            .then(p[1].total_cmp(&q[1]))
            .then(p[0].total_cmp(&q[0]))
    });
    pts.truncate(k);
    pts
}

/// `n` positions of discs of radius `radius` in the periodic box `bbox`,
/// partially aggregated (see the module doc). Deterministic in `seed`.
pub fn clustered_positions(
    n: usize,
    radius: f64,
    bbox: &SimBox,
    seed: u64,
) -> Result<Vec<[f64; 2]>> {
    let side = bbox.side;
    let mut rng = Pcg64::seed_from_u64(seed ^ 0xC1A5_7E5E_ED00_0001);
    // grid of cells ≥ the largest exclusion distance between two particles
    let excl = 2.0 * radius + 5e-9;
    let ncell = ((side / (2.0 * excl)).floor() as usize).clamp(1, 4096);
    let cell = side / ncell as f64;
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); ncell * ncell];
    let cell_of = |x: f64| ((x / cell).floor() as isize).clamp(0, ncell as isize - 1);
    let mut pos: Vec<[f64; 2]> = Vec::with_capacity(n);
    let patches: Vec<Vec<[f64; 2]>> = SIZES.iter().map(|&k| hex_patch(k)).collect();
    let max_trials = 1000 * n as u64 + 10_000;
    let mut trials = 0u64;
    while pos.len() < n {
        trials += 1;
        if trials > max_trials {
            return Err(Error::Scene(format!(
                "clustered placement of {n} particles gave up after {max_trials} trials"
            )));
        }
        let which = rng.random_range(0..SIZES.len());
        let k = SIZES[which].min(n - pos.len());
        let delta = 1e-9 + 4e-9 * rng.random::<f64>();
        let spacing = 2.0 * radius - delta;
        let angle = std::f64::consts::TAU * rng.random::<f64>();
        let (s, c) = angle.sin_cos();
        let centre = [side * rng.random::<f64>(), side * rng.random::<f64>()];
        let cand: Vec<[f64; 2]> = patches[which][..k]
            .iter()
            .map(|p| {
                let jitter = [
                    0.2e-9 * (rng.random::<f64>() - 0.5),
                    0.2e-9 * (rng.random::<f64>() - 0.5),
                ];
                bbox.wrap([
                    centre[0] + spacing * (c * p[0] - s * p[1]) + jitter[0],
                    centre[1] + spacing * (s * p[0] + c * p[1]) + jitter[1],
                ])
            })
            .collect();
        let clear = cand.iter().all(|p| {
            let (cx, cy) = (cell_of(p[0]), cell_of(p[1]));
            for dx in -1..=1 {
                for dy in -1..=1 {
                    let gx = (cx + dx).rem_euclid(ncell as isize) as usize;
                    let gy = (cy + dy).rem_euclid(ncell as isize) as usize;
                    for &j in &grid[gx * ncell + gy] {
                        let d = bbox.delta(*p, pos[j as usize]);
                        if d[0] * d[0] + d[1] * d[1] < excl * excl {
                            return false;
                        }
                    }
                }
            }
            true
        });
        if clear {
            for p in cand {
                let (cx, cy) = (cell_of(p[0]) as usize, cell_of(p[1]) as usize);
                grid[cx * ncell + cy].push(pos.len() as u32);
                pos.push(p);
            }
        }
    }
    Ok(pos)
}

/// The paper scene (embedded default, mono 100 nm, coverage 0.05) under the
/// paper's scheme (`scene::PAPER_SCHEME`) with `n` particles and the
/// `--set` overrides `sets`, resolved.
pub fn paper_scene(n: usize, sets: &[String]) -> Result<Resolved> {
    let mut all = crate::scene::paper_scheme_with(&[format!("particles.count={n}")]);
    all.extend(sets.iter().cloned());
    Scene::from_toml_with_sets(DEFAULT_SCENE, "the embedded default scene", &all)?.resolve()
}

/// The paper scene with `n` particles in a clustered configuration (state y
/// with zero velocities for the inertial model).
pub fn clustered_state(n: usize, seed: u64, sets: &[String]) -> Result<(Resolved, Vec<f64>)> {
    let r = paper_scene(n, sets)?;
    let radius = r.radii.iter().cloned().fold(0.0, f64::max);
    let bbox = SimBox::new(r.side, r.scene.bbox.boundary);
    let pos = clustered_positions(n, radius, &bbox, seed)?;
    let y = state_at(&r, &pos);
    Ok((r, y))
}

/// The state y of scene `r` at positions `pos`: zero velocities appended
/// for the inertial model.
fn state_at(r: &Resolved, pos: &[[f64; 2]]) -> Vec<f64> {
    let mut y: Vec<f64> = pos.iter().flatten().copied().collect();
    if r.scene.dynamics.model == crate::scene::DynamicsModel::Inertial {
        y.extend(std::iter::repeat_n(0.0, 2 * pos.len()));
    }
    y
}

/// A simulation of scene `r` at state `y` with its pair lists built.
fn simulation_with_lists(r: &Resolved, y: Vec<f64>) -> Result<crate::simulation::Simulation> {
    let mut sim = crate::simulation::Simulation::with_state(r, 0.0, y)?;
    sim.rebuild()?;
    Ok(sim)
}

/// A simulation at the clustered state of [`clustered_state`] with its pair
/// lists built: the configuration the benchmarks and the probes measure.
pub fn clustered_simulation(
    n: usize,
    seed: u64,
    sets: &[String],
) -> Result<crate::simulation::Simulation> {
    let (r, y) = clustered_state(n, seed, sets)?;
    simulation_with_lists(&r, y)
}

/// A simulation of the paper scene at the given positions (N = their
/// number; zero velocities for the inertial model) with its pair lists
/// built: the probes' and benchmarks' aggregated film, from a run's
/// `final.csv`.
pub fn paper_simulation_at(
    points: &[[f64; 2]],
    sets: &[String],
) -> Result<crate::simulation::Simulation> {
    let r = paper_scene(points.len(), sets)?;
    simulation_with_lists(&r, state_at(&r, points))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patches_are_hexagonal_and_clusters_touch() {
        let p = hex_patch(7);
        assert_eq!(p[0], [0.0, 0.0]);
        for q in &p[1..] {
            assert!(((q[0] * q[0] + q[1] * q[1]).sqrt() - 1.0).abs() < 1e-12);
        }
        let (r, y) = clustered_state(500, 3, &[]).unwrap();
        assert_eq!(y.len(), 4 * 500);
        let bbox = SimBox::new(r.side, r.scene.bbox.boundary);
        let x = crate::system::as_points(&y[..1000]);
        let mut contacts = 0;
        for i in 0..500 {
            for j in 0..i {
                let d = bbox.delta(x[i], x[j]);
                let l = d[0].hypot(d[1]);
                assert!(l > 2e-7 - 5.2e-9, "{i} {j} {l}");
                if l < 2e-7 {
                    contacts += 1;
                }
            }
        }
        // mean coordination between 2 and 5
        assert!(contacts > 500 && contacts < 1250, "{contacts}");
    }
}
