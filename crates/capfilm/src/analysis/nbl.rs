//! Number of bonds lacking, NBL (paper Eq. 10, docs/DESIGN.md §5).

/// N(k): how many particles have exactly k bonds, for k = 0..=max k.
pub fn coordination_histogram(k: &[u32]) -> Vec<usize> {
    let len = k.iter().map(|&x| x as usize + 1).max().unwrap_or(0);
    let mut h = vec![0usize; len];
    for &x in k {
        h[x as usize] += 1;
    }
    h
}

/// NBL (paper Eq. 10): (1/6n) Σ_{k=0..6} (6 − k) N(k), with N(k) the number
/// of particles with k bonds and n the number of particles. 1 with no
/// contacts, 0 for an infinite hexagonal crystal; particles with k > 6
/// (possible in binary systems) add nothing, as the sum's range says.
/// NaN for an empty set (undefined).
pub fn nbl(k: &[u32]) -> f64 {
    if k.is_empty() {
        return f64::NAN;
    }
    let lacking: u64 = k.iter().map(|&x| u64::from(6u32.saturating_sub(x))).sum();
    lacking as f64 / (6.0 * k.len() as f64)
}
