//! Vertical capillary force on a particle at the film surface:
//!
//! F_z = −2π γ R sin φ sin(θ + φ)   (paper Eq. 2, corrected: the paper writes
//! sin θ sin(θ + φ); the first factor is the contact-line radius R sin φ over
//! R, docs/DESIGN.md §9). Out of plane: reported in the summary, not integrated by
//! the 2D model.

/// F_z in N (negative: pulls the particle into the film).
pub fn force(surface_tension: f64, radius: f64, filling_deg: f64, contact_deg: f64) -> f64 {
    let phi = filling_deg.to_radians();
    let theta = contact_deg.to_radians();
    -2.0 * std::f64::consts::PI * surface_tension * radius * phi.sin() * (theta + phi).sin()
}

#[cfg(test)]
mod tests {
    #[test]
    fn value() {
        // φ = θ = 30°: sin 30° sin 60° = 0.4330127; 2π·0.072·1e-7·0.4330127 = 1.95887e-8 N
        let f = super::force(0.072, 1e-7, 30.0, 30.0);
        assert!((f + 2.0 * std::f64::consts::PI * 0.072e-7 * 0.5 * 0.75f64.sqrt()).abs() < 1e-22);
        assert!(f < 0.0);
    }
}
