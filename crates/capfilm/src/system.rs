//! Particle properties (structure of arrays), the simulation box and the
//! minimum-image convention.
//!
//! Positions live in the solver's flat state vector `y` as
//! `[x0, y0, x1, y1, ...]`; `as_points` views them as `&[[f64; 2]]`.
//! The state is never wrapped into the box during a run (wrapping would make
//! the right-hand side jump); pair vectors use the minimum image and outputs
//! wrap on writing.

use serde::{Deserialize, Serialize};

/// Boundary condition of the square box.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Boundary {
    /// Periodic in x and y with period `side`.
    Periodic,
    /// No images; particles may leave `[0, side)²` freely.
    Open,
}

/// Square box `[0, side)²`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimBox {
    pub side: f64,
    pub boundary: Boundary,
}

impl SimBox {
    pub fn new(side: f64, boundary: Boundary) -> Self {
        SimBox { side, boundary }
    }

    pub fn is_periodic(&self) -> bool {
        self.boundary == Boundary::Periodic
    }

    pub fn area(&self) -> f64 {
        self.side * self.side
    }

    /// Vector from `a` to `b` (b − a), by the minimum image when periodic.
    #[inline]
    pub fn delta(&self, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
        let mut dx = b[0] - a[0];
        let mut dy = b[1] - a[1];
        if self.boundary == Boundary::Periodic {
            let s = self.side;
            let inv = 1.0 / s;
            dx -= s * round_even(dx * inv);
            dy -= s * round_even(dy * inv);
        }
        [dx, dy]
    }

    /// The point folded into `[0, side)²` when periodic; unchanged when open.
    #[inline]
    pub fn wrap(&self, p: [f64; 2]) -> [f64; 2] {
        if self.boundary == Boundary::Periodic {
            let s = self.side;
            let mut x = p[0].rem_euclid(s);
            let mut y = p[1].rem_euclid(s);
            // rem_euclid may return `s` itself for tiny negative inputs.
            if x >= s {
                x = 0.0;
            }
            if y >= s {
                y = 0.0;
            }
            [x, y]
        } else {
            p
        }
    }

    /// The largest centre distance any pair can have under this boundary:
    /// half the diagonal when periodic (minimum image), else `None`.
    pub fn max_pair_distance(&self) -> Option<f64> {
        match self.boundary {
            Boundary::Periodic => Some(self.side * std::f64::consts::FRAC_1_SQRT_2),
            Boundary::Open => None,
        }
    }
}

/// Round to the nearest integer (ties to even) for |x| < 2^51 by the
/// 1.5·2^52 trick: exact, branch-free and inlined (`f64::round` is a libm
/// call on the baseline x86-64 target and cost 6 % of a run).
#[inline(always)]
pub fn round_even(x: f64) -> f64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0;
    if x.abs() < 2.0e15 {
        (x + MAGIC) - MAGIC
    } else {
        x.round()
    }
}

/// `x.floor()`, bit for bit (the sign of a zero included), by [`round_even`]
/// for |x| < 2^51: branch-light and inlined, where `f64::floor` is a libm
/// call on the baseline x86-64 target (1.2 % of a default run's
/// instructions, in the cell and occluder grids).
#[inline(always)]
pub fn floor_exact(x: f64) -> f64 {
    if x.abs() < 2.0e15 {
        let r = round_even(x);
        if r > x {
            r - 1.0
        } else if r == 0.0 {
            // +0.0 for x in [0, 0.5], −0.0 for x = −0.0
            x * 0.0
        } else {
            r
        }
    } else {
        x.floor()
    }
}

/// `floor_exact(x) as i64` for every `x` (NaN → 0, saturating), without a
/// branch on the value: truncate, then step down where that rounded up
/// (negative non-integers). For the cell indices of the grids.
#[inline(always)]
pub fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    t.saturating_sub(i64::from(t as f64 > x))
}

/// Per-particle properties, structure of arrays.
#[derive(Clone, Debug)]
pub struct Particles {
    /// Radius R_k in m.
    pub radius: Vec<f64>,
    /// Mass m_k = ρ_p (4/3) π R_k³ in kg.
    pub mass: Vec<f64>,
    /// Stokes drag coefficient ζ_k = 6 π μ R_k in kg/s.
    pub zeta: Vec<f64>,
    /// Species index (0 = first entry of `radii_m`, ...).
    pub species: Vec<u8>,
}

impl Particles {
    /// Particles of the given radii and species, with masses from the particle
    /// density and drag coefficients from the liquid viscosity (Stokes).
    pub fn new(radius: Vec<f64>, species: Vec<u8>, density: f64, viscosity: f64) -> Self {
        let mass = radius
            .iter()
            .map(|&r| density * 4.0 / 3.0 * std::f64::consts::PI * r * r * r)
            .collect();
        let zeta = radius
            .iter()
            .map(|&r| 6.0 * std::f64::consts::PI * viscosity * r)
            .collect();
        Particles {
            radius,
            mass,
            zeta,
            species,
        }
    }

    pub fn len(&self) -> usize {
        self.radius.len()
    }

    pub fn is_empty(&self) -> bool {
        self.radius.is_empty()
    }

    pub fn min_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(f64::INFINITY, f64::min)
    }

    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }

    pub fn mean_radius(&self) -> f64 {
        self.radius.iter().sum::<f64>() / self.radius.len().max(1) as f64
    }

    /// Number of species (largest species index + 1).
    pub fn n_species(&self) -> usize {
        self.species
            .iter()
            .map(|&s| s as usize + 1)
            .max()
            .unwrap_or(0)
    }
}

/// Lower and upper corners of the bounding box of the finite points
/// (both `[0, 0]` when there are none): open boxes grid this region.
pub fn finite_bounds<'a>(points: impl IntoIterator<Item = &'a [f64; 2]>) -> ([f64; 2], [f64; 2]) {
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points
        .into_iter()
        .filter(|p| p[0].is_finite() && p[1].is_finite())
    {
        for a in 0..2 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    if lo[0] > hi[0] {
        ([0.0; 2], [0.0; 2])
    } else {
        (lo, hi)
    }
}

/// View the first `2n` entries of a flat state as points.
#[inline]
pub fn as_points(y: &[f64]) -> &[[f64; 2]] {
    y.as_chunks::<2>().0
}

/// Mutable view of a flat state as points.
#[inline]
pub fn as_points_mut(y: &mut [f64]) -> &mut [[f64; 2]] {
    y.as_chunks_mut::<2>().0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_image_folds_to_half_box() {
        let b = SimBox::new(10.0, Boundary::Periodic);
        let d = b.delta([0.5, 9.5], [9.5, 0.5]);
        assert!((d[0] + 1.0).abs() < 1e-12 && (d[1] - 1.0).abs() < 1e-12);
        let o = SimBox::new(10.0, Boundary::Open);
        assert_eq!(o.delta([0.5, 9.5], [9.5, 0.5]), [9.0, -9.0]);
    }

    #[test]
    fn round_even_matches_round_off_ties() {
        for x in [-3.7, -2.5, -0.49, 0.0, 0.5, 1.5, 2.4999, 1e10 + 0.7, 7e15] {
            let r = round_even(x);
            assert!((r - x).abs() <= 0.5, "{x} -> {r}");
            assert_eq!(r, r.round_ties_even());
        }
    }

    #[test]
    fn floor_exact_is_floor_bit_for_bit() {
        let mut v = vec![
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.0,
            -1.0,
            1.5,
            -1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            1e-300,
            -1e-300,
            4503599627370495.5,
            2.0e15,
            -2.0e15,
            1.9999e15 + 0.5,
            1e300,
            -1e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        for _ in 0..200_000 {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            let u = (s >> 11) as f64 / (1u64 << 53) as f64;
            let e = ((s & 0xff) as i32 - 128) as f64 / 8.0;
            v.push((u - 0.5) * 2f64.powf(e));
        }
        for &x in &v {
            assert_eq!(floor_exact(x).to_bits(), x.floor().to_bits(), "{x:e}");
        }
        assert!(floor_exact(f64::NAN).is_nan());
        // the integer floor of the grids is the same function
        v.extend([f64::NAN, 9.3e18, -9.3e18, 0.999_999_999_999_999_9, -1e-300]);
        for x in v {
            assert_eq!(floor_i64(x), floor_exact(x) as i64, "{x:e}");
        }
    }

    #[test]
    fn wrap_stays_in_box() {
        let b = SimBox::new(2.0, Boundary::Periodic);
        let w = b.wrap([-1e-300, 4.5]);
        assert!(w[0] >= 0.0 && w[0] < 2.0);
        assert!((w[1] - 0.5).abs() < 1e-15);
    }
}
