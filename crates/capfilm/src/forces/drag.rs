//! Stokes drag on each particle: F = −6π μ R v = −ζ v (docs/DESIGN.md §2).
//! In the inertial model it enters m v' = ΣF; in the overdamped model ζ is
//! the mobility's inverse, ζ r' = ΣF.

/// ζ = 6π μ R.
#[inline]
pub fn zeta(viscosity: f64, radius: f64) -> f64 {
    6.0 * std::f64::consts::PI * viscosity * radius
}

/// Drag force −ζ v.
#[inline]
pub fn force(zeta: f64, v: [f64; 2]) -> [f64; 2] {
    [-zeta * v[0], -zeta * v[1]]
}

#[cfg(test)]
mod tests {
    #[test]
    fn stokes_value() {
        // ζ = 6π·1e-3·1e-7 = 1.884955592153876e-9 kg/s (reference case A)
        assert!((super::zeta(1e-3, 1e-7) - 1.884955592153876e-9).abs() < 1e-24);
        assert_eq!(super::force(2.0, [1.0, -0.5]), [-2.0, 1.0]);
    }
}
