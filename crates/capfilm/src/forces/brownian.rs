//! Brownian force from the fluctuation–dissipation theorem for Stokes drag:
//!
//! per component N(0, σ²),  σ = sqrt(12π k_B T μ R / Δt) = sqrt(2 k_B T ζ / Δt)
//!
//! (docs/DESIGN.md §2). As an increment over a step h it is the impulse
//! sqrt(2 k_B T ζ) ΔW with ΔW ~ N(0, h): velocities change by
//! sqrt(2 k_B T ζ)/m · ΔW (inertial), positions by sqrt(2 k_B T / ζ) · ΔW
//! (overdamped, D = k_B T/ζ). The increments are added after each accepted
//! deterministic step (Euler–Maruyama splitting, `solvers::noise`).

/// Boltzmann constant (exact, SI 2019), J/K.
pub const K_B: f64 = 1.380_649e-23;

/// Per-particle noise amplitudes.
#[derive(Clone, Debug)]
pub struct Brownian {
    /// k_B T in J.
    pub kt: f64,
    /// Amplitude multiplying ΔW for each particle: sqrt(2 k_B T ζ)/m for the
    /// inertial model (velocity), sqrt(2 k_B T / ζ) for the overdamped one
    /// (position).
    pub amplitude: Vec<f64>,
}

impl Brownian {
    /// Velocity kicks for the inertial model.
    pub fn inertial(kt: f64, zeta: &[f64], mass: &[f64]) -> Self {
        Brownian {
            kt,
            amplitude: zeta
                .iter()
                .zip(mass)
                .map(|(z, m)| (2.0 * kt * z).sqrt() / m)
                .collect(),
        }
    }

    /// Position kicks for the overdamped model.
    pub fn overdamped(kt: f64, zeta: &[f64]) -> Self {
        Brownian {
            kt,
            amplitude: zeta.iter().map(|z| (2.0 * kt / z).sqrt()).collect(),
        }
    }
}

/// σ of the random force over a step Δt: sqrt(12π k_B T μ R / Δt) (docs/DESIGN.md §2).
pub fn force_sigma(kt: f64, viscosity: f64, radius: f64, dt: f64) -> f64 {
    (12.0 * std::f64::consts::PI * kt * viscosity * radius / dt).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sigma_is_impulse_over_dt() {
        let kt = K_B * 298.15;
        let z = 6.0 * std::f64::consts::PI * 1e-3 * 1e-7;
        let dt = 1e-10;
        // impulse sqrt(2 kT ζ) ΔW with ΔW ~ N(0, dt) equals σ dt with σ = sqrt(2kTζ/dt)
        assert!((force_sigma(kt, 1e-3, 1e-7, dt) - (2.0 * kt * z / dt).sqrt()).abs() < 1e-20);
        let m = 1250.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-21;
        let b = Brownian::inertial(kt, &[z], &[m]);
        assert!((b.amplitude[0] * m - (2.0 * kt * z).sqrt()).abs() < 1e-25);
        let o = Brownian::overdamped(kt, &[z]);
        // D = kT/ζ: amplitude² = 2D
        assert!((o.amplitude[0].powi(2) - 2.0 * kt / z).abs() < 1e-25);
    }
}
