//! Number helpers shared by the studies (the reports themselves are
//! templates, rendered by the `template` module, which uses [`sci`]).

/// A number in compact scientific notation with `digits` significant digits.
pub fn sci(x: f64, digits: usize) -> String {
    if x == 0.0 {
        return "0".into();
    }
    format!("{:.*e}", digits.saturating_sub(1), x)
}

/// Least-squares slope and intercept of log10(y) against log10(x) (points
/// with non-positive values are skipped). Returns (slope, intercept, points used).
pub fn loglog_fit(points: &[(f64, f64)]) -> (f64, f64, usize) {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.log10(), y.log10()))
        .collect();
    let n = pts.len();
    if n < 2 {
        return (f64::NAN, f64::NAN, n);
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n as f64;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n as f64;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx) * (p.0 - mx)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let slope = sxy / sxx;
    (slope, my - slope * mx, n)
}

#[cfg(test)]
mod tests {
    #[test]
    fn fit_recovers_a_power_law() {
        let pts: Vec<(f64, f64)> = (1..8)
            .map(|k| (10f64.powi(-k), 3.0 * 10f64.powi(-2 * k)))
            .collect();
        let (s, b, n) = super::loglog_fit(&pts);
        assert!((s - 2.0).abs() < 1e-12 && (b - 3f64.log10()).abs() < 1e-12 && n == 7);
    }
}
