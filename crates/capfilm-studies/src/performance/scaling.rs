//! Part of the performance study: cost per step and per particle-step of
//! the fixed-step Verlet run against the particle count, and peak memory.
//!
//! Each N is the paper scene (mono 100 nm, coverage 0.05, Brownian on) in a
//! partially aggregated configuration (`capfilm::init::clustered`), so that the
//! short-range forces and the damping split do the work they do mid-run; the
//! first step (initial lists) is excluded, the rebuilds the steps trigger
//! are included.

use capfilm::error::Result;
use capfilm::init::clustered::clustered_state;
use capfilm::scene::Resolved;
use capfilm::simulation::Simulation;
use serde::Serialize;
use std::time::Instant;

/// One particle count.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ScalingPoint {
    pub n: usize,
    pub steps: u64,
    pub pairs: usize,
    /// Set-up: scene, placement, initial triangulation and pair list, s.
    pub setup_s: f64,
    pub wall_s: f64,
    pub us_per_step: f64,
    pub ns_per_particle_step: f64,
    pub particle_steps_per_s: f64,
    pub triangulations: u64,
    pub flip_repairs: u64,
    pub short_builds: u64,
    /// Time split of the steps, s.
    pub forces_s: f64,
    pub rebuild_s: f64,
    pub noise_s: f64,
    /// Peak resident memory of this process after this N (VmHWM), kB.
    pub vm_hwm_kb: Option<u64>,
}

/// VmHWM (peak resident set) of this process in kB, from /proc/self/status.
pub fn vm_hwm_kb() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with("VmHWM:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
}

/// The clustered state of the scaling part (seed 1), its particles
/// renumbered along a Morton curve when `morton`: positions, velocities,
/// radii and species alike, `new` taking what was particle `perm[new]`.
pub fn ordered_state(n: usize, sets: &[String], morton: bool) -> Result<(Resolved, Vec<f64>)> {
    let (mut r, mut y) = clustered_state(n, 1, sets)?;
    if morton && n > 0 {
        let perm =
            capfilm::init::morton_permutation(capfilm::system::as_points(&y[..2 * n]), r.side);
        r.radii = perm.iter().map(|&o| r.radii[o]).collect();
        r.species = perm.iter().map(|&o| r.species[o]).collect();
        let old = y.clone();
        // each block of 2n unknowns (positions, then velocities if any)
        for (blk, src) in y.chunks_mut(2 * n).zip(old.chunks(2 * n)) {
            for (new, &o) in perm.iter().enumerate() {
                blk[2 * new] = src[2 * o];
                blk[2 * new + 1] = src[2 * o + 1];
            }
        }
    }
    Ok((r, y))
}

/// Time `steps` Verlet steps of the clustered paper scene with `n` particles.
pub fn scaling_point(n: usize, steps: u64, sets: &[String]) -> Result<ScalingPoint> {
    scaling_point_ordered(n, steps, sets, false)
}

/// [`scaling_point`], with the particle ids of the clustered state first
/// renumbered along a Morton curve when `morton` (positions, velocities,
/// radii and species alike): what a spatial ordering would buy (the probe's
/// `PROBE=scaling PROBE_ORDER=morton`, docs/DESIGN.md §16).
pub fn scaling_point_ordered(
    n: usize,
    steps: u64,
    sets: &[String],
    morton: bool,
) -> Result<ScalingPoint> {
    let t0 = Instant::now();
    let (r, y) = ordered_state(n, sets, morton)?;
    let mut sim = Simulation::with_state(&r, 0.0, y)?;
    sim.rebuild()?;
    // the first step evaluates the initial acceleration
    sim.step(f64::INFINITY)?;
    let setup_s = t0.elapsed().as_secs_f64();
    let (b0, f0, s0) = (
        sim.rebuilder().builds,
        sim.rebuilder().flip_builds,
        sim.rebuilder().short_builds,
    );
    let (tm0, ts0) = (sim.timers(), sim.system().timing);
    let start = Instant::now();
    for _ in 0..steps {
        sim.step(f64::INFINITY)?;
    }
    let wall = start.elapsed().as_secs_f64();
    let ps = n as f64 * steps as f64;
    Ok(ScalingPoint {
        n,
        steps,
        pairs: sim.system().pairs.len(),
        setup_s,
        wall_s: wall,
        us_per_step: 1e6 * wall / steps as f64,
        ns_per_particle_step: 1e9 * wall / ps,
        particle_steps_per_s: ps / wall,
        triangulations: sim.rebuilder().builds - b0,
        flip_repairs: sim.rebuilder().flip_builds - f0,
        short_builds: sim.rebuilder().short_builds - s0,
        forces_s: (sim.system().timing.rhs - ts0.rhs).as_secs_f64(),
        rebuild_s: (sim.timers().rebuild - tm0.rebuild).as_secs_f64(),
        noise_s: (sim.timers().noise - tm0.noise).as_secs_f64(),
        vm_hwm_kb: vm_hwm_kb(),
    })
}

#[cfg(test)]
mod tests {
    /// Renumbering is a relabelling: on a binary clustered state every
    /// particle of the Morton order sits where a particle of the placement
    /// order with the same radius and species sat, and the ids really move.
    #[test]
    fn morton_order_relabels_a_binary_state() {
        let sets = [
            "particles.radii_m=[80e-9, 120e-9]".to_string(),
            "particles.fractions=[0.5, 0.5]".to_string(),
        ];
        let n = 400;
        let (rp, yp) = super::ordered_state(n, &sets, false).unwrap();
        let (rm, ym) = super::ordered_state(n, &sets, true).unwrap();
        assert!(rp.radii.iter().any(|&a| a != rp.radii[0]), "binary");
        let key = |y: &[f64], i: usize| (y[2 * i].to_bits(), y[2 * i + 1].to_bits());
        let at: std::collections::HashMap<_, usize> = (0..n).map(|i| (key(&yp, i), i)).collect();
        let mut moved = 0;
        for k in 0..n {
            let o = at[&key(&ym, k)];
            assert_eq!(rm.radii[k], rp.radii[o], "particle {k}");
            assert_eq!(rm.species[k], rp.species[o], "particle {k}");
            moved += (o != k) as usize;
        }
        assert!(moved > n / 2, "{moved}");
    }
}
