//! Initial placement: random non-overlapping placement at the target
//! coverage (random sequential addition, RSA), or the scene's explicit
//! positions.
//!
//! RSA draws uniform centres (in [0, side)² when periodic; with the whole
//! disc inside the box when open) and rejects any that overlap an earlier
//! particle (centre distance < R_i + R_j, minimum image when periodic),
//! with a cell grid so each trial costs O(1). Larger particles are placed
//! first (it lets binary systems reach the same coverage faster); ids stay
//! in the scene's species order. The stream is a `Pcg64` seeded from the
//! scene seed and kept separate from the noise stream.

pub mod clustered;

use crate::error::{Error, Result};
use crate::scene::Resolved;
use crate::system::{Boundary, SimBox};
use rand::SeedableRng;
use rand_pcg::Pcg64;

/// Placement stream of a seed (distinct from the noise stream of the same seed).
pub fn placement_rng(seed: u64) -> Pcg64 {
    Pcg64::seed_from_u64(seed ^ 0x005E_ED0F_91AC_E000)
}

/// Initial positions of a resolved scene.
pub fn initial_positions(r: &Resolved) -> Result<Vec<[f64; 2]>> {
    if let Some(p) = &r.scene.particles.positions_m {
        return Ok(p.clone());
    }
    let bbox = SimBox::new(r.side, r.scene.bbox.boundary);
    random_placement(&r.radii, &bbox, r.scene.seed)
}

/// RSA placement of discs of the given radii.
pub fn random_placement(radii: &[f64], bbox: &SimBox, seed: u64) -> Result<Vec<[f64; 2]>> {
    let n = radii.len();
    let side = bbox.side;
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let ncell = ((side / (2.0 * r_max)).floor() as usize).clamp(1, 4096);
    let cell = side / ncell as f64;
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); ncell * ncell];
    let mut pos = vec![[0.0; 2]; n];
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| radii[b].total_cmp(&radii[a]).then(a.cmp(&b)));
    let mut rng = placement_rng(seed);
    let max_trials = 10_000u64 * n as u64 + 100_000;
    let mut trials = 0u64;
    let cell_of = |x: f64| ((x / cell).floor() as isize).clamp(0, ncell as isize - 1);
    for &i in &order {
        let ri = radii[i];
        loop {
            trials += 1;
            if trials > max_trials {
                return Err(Error::Scene(format!(
                    "particles.coverage: random placement of {n} particles gave up after {max_trials} trials; lower the coverage or enlarge box.side_m"
                )));
            }
            let (lo, span) = match bbox.boundary {
                Boundary::Periodic => (0.0, side),
                Boundary::Open => (ri, side - 2.0 * ri),
            };
            let p = [
                lo + span * crate::solvers::noise::uniform(&mut rng),
                lo + span * crate::solvers::noise::uniform(&mut rng),
            ];
            let (cx, cy) = (cell_of(p[0]), cell_of(p[1]));
            let reach = ((ri + r_max) / cell).ceil() as isize;
            let mut ok = true;
            'scan: for dx in -reach..=reach {
                for dy in -reach..=reach {
                    let (mut gx, mut gy) = (cx + dx, cy + dy);
                    if bbox.is_periodic() {
                        gx = gx.rem_euclid(ncell as isize);
                        gy = gy.rem_euclid(ncell as isize);
                    } else if gx < 0 || gy < 0 || gx >= ncell as isize || gy >= ncell as isize {
                        continue;
                    }
                    for &j in &grid[gx as usize * ncell + gy as usize] {
                        let j = j as usize;
                        let d = bbox.delta(p, pos[j]);
                        if d[0] * d[0] + d[1] * d[1] <= (ri + radii[j]) * (ri + radii[j]) {
                            ok = false;
                            break 'scan;
                        }
                    }
                }
            }
            if ok {
                pos[i] = p;
                grid[cx as usize * ncell + cy as usize].push(i as u32);
                break;
            }
        }
    }
    Ok(pos)
}

/// The particle ids sorted along a Morton (Z-order) curve of their positions
/// in the box of side `side` (16 bits per axis; ties keep id order): the
/// spatial ordering that the performance study measures against placement
/// order at large N (docs/DESIGN.md §16). `perm[new] = old`. Not applied to
/// any run: renumbering changes the summation and noise order, so every
/// seeded output would move.
pub fn morton_permutation(x: &[[f64; 2]], side: f64) -> Vec<usize> {
    let q = |v: f64| -> u64 {
        let t = v.rem_euclid(side) / side * 65535.0;
        if t.is_finite() {
            (t as u64).min(65535)
        } else {
            0
        }
    };
    let key = |p: &[f64; 2]| -> u64 {
        let (mut a, mut b) = (q(p[0]), q(p[1]));
        let mut m = 0u64;
        for bit in 0..16 {
            m |= ((a & 1) << (2 * bit)) | ((b & 1) << (2 * bit + 1));
            a >>= 1;
            b >>= 1;
        }
        m
    };
    let mut perm: Vec<usize> = (0..x.len()).collect();
    perm.sort_by_key(|&i| key(&x[i]));
    perm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_permutation_orders_quadrants_and_cells() {
        // the four quadrants of the box in Z order (x bit below y bit):
        // (0,0), (1,0), (0,1), (1,1); within a quadrant, the same again
        let side = 4.0;
        let x = [
            [3.5, 3.5],
            [0.5, 0.5],
            [2.5, 0.5],
            [0.5, 2.5],
            [1.5, 0.5],
            [0.5, 1.5],
        ];
        let p = morton_permutation(&x, side);
        assert_eq!(p, vec![1, 4, 5, 2, 3, 0]);
        // a permutation of the ids, and ties keep id order
        let same = [[1.0, 1.0]; 5];
        assert_eq!(morton_permutation(&same, side), vec![0, 1, 2, 3, 4]);
    }

    #[test]
    fn placement_has_no_overlap_and_is_seeded() {
        let radii: Vec<f64> = (0..300)
            .map(|i| if i % 2 == 0 { 80e-9 } else { 120e-9 })
            .collect();
        let area: f64 = radii.iter().map(|r| std::f64::consts::PI * r * r).sum();
        let side = (area / 0.3).sqrt();
        for boundary in [Boundary::Periodic, Boundary::Open] {
            let b = SimBox::new(side, boundary);
            let p = random_placement(&radii, &b, 5).unwrap();
            for i in 0..p.len() {
                assert!(p[i][0] >= 0.0 && p[i][0] < side && p[i][1] >= 0.0 && p[i][1] < side);
                for j in 0..i {
                    let d = b.delta(p[i], p[j]);
                    assert!(d[0].hypot(d[1]) > radii[i] + radii[j]);
                }
            }
            assert_eq!(p, random_placement(&radii, &b, 5).unwrap());
            assert_ne!(p, random_placement(&radii, &b, 6).unwrap());
        }
    }
}
