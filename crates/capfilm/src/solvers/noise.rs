//! Brownian increments for the Euler–Maruyama splitting (docs/DESIGN.md §4).
//!
//! The deterministic step of size h is attempted and accepted or rejected on
//! its own error estimate; only after acceptance the increment
//! ΔW = W(t+h) − W(t) is drawn and added (`amplitude · ΔW` per component), so
//! a rejected step never redraws noise and the scheme stays adapted.
//!
//! Two sources:
//! - [`NoiseSource::Stream`]: one `Pcg64` stream per run, 2N normal variates
//!   per accepted step in particle order (cost ≈ 6 ns per variate). Its
//!   state is saved in checkpoints, so restarts continue the same stream.
//! - [`NoiseSource::Path`]: a replayable Brownian path ([`BrownianPath`]): W(t)
//!   is a deterministic function of (seed, t), so any sequence of steps sees
//!   the same path, which makes pathwise (strong) errors measurable across
//!   step sizes and tolerances.

use crate::helper::{Helper, Lane, Task};
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};

/// Finest level of the Brownian tree: W is linear on intervals of
/// horizon/2^MAX_LEVEL (1e-5 s / 2^44 ≈ 6e-19 s, far below any step).
pub const MAX_LEVEL: u32 = 44;

/// SplitMix64 finaliser (Steele, Lea & Flood 2014) to derive node seeds.
#[inline]
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[derive(Clone, Debug)]
struct Node {
    level: u32,
    index: u64,
    wa: Vec<f64>,
    wb: Vec<f64>,
}

/// A replayable Brownian path on [0, horizon] with `dim` independent
/// components: a binary Brownian tree (Lévy's construction; the "virtual
/// Brownian tree" of Li et al. 2020). W(horizon) ~ N(0, horizon); the
/// midpoint of a dyadic interval [a, b] is (W(a)+W(b))/2 + sqrt((b−a)/4)·Z,
/// with Z drawn from a stream seeded by (seed, level, index) alone. Below the
/// finest level W is linear. The last descent is cached, so a query next to
/// the previous one costs about log2(h·2^MAX_LEVEL/horizon) levels of `dim`
/// normal variates.
#[derive(Clone, Debug)]
pub struct BrownianPath {
    seed: u64,
    horizon: f64,
    dim: usize,
    stack: Vec<Node>,
    w_prev: Option<(f64, Vec<f64>)>,
}

impl BrownianPath {
    pub fn new(seed: u64, horizon: f64, dim: usize) -> Self {
        let mut root = Node {
            level: 0,
            index: 0,
            wa: vec![0.0; dim],
            wb: vec![0.0; dim],
        };
        let s = horizon.sqrt();
        let mut rng = Self::node_rng(seed, 0, 0);
        for w in root.wb.iter_mut() {
            let z: f64 = StandardNormal.sample(&mut rng);
            *w = s * z;
        }
        BrownianPath {
            seed,
            horizon,
            dim,
            stack: vec![root],
            w_prev: None,
        }
    }

    fn node_rng(seed: u64, level: u32, index: u64) -> Pcg64 {
        let a = mix(seed ^ mix(level as u64 + 1));
        let b = mix(a ^ index.wrapping_mul(0xD6E8_FEB8_6659_FD93));
        Pcg64::new(
            ((a as u128) << 64) | b as u128,
            0x0a02_bdbf_7bb3_c0a7_ac28_fa16_a64a_bf96,
        )
    }

    pub fn horizon(&self) -> f64 {
        self.horizon
    }

    /// W(t) into `out`; t is clamped to [0, horizon].
    pub fn w(&mut self, t: f64, out: &mut [f64]) {
        let t = t.clamp(0.0, self.horizon);
        let u = t / self.horizon; // in [0, 1]
        let scale = (1u64 << MAX_LEVEL) as f64;
        // deepest cached node containing t
        let contains = |n: &Node| {
            let w = 1.0 / (1u64 << n.level) as f64;
            let a = n.index as f64 * w;
            u >= a && (u < a + w || (n.index + 1 == (1u64 << n.level) && u <= 1.0))
        };
        while self.stack.len() > 1 && !contains(&self.stack[self.stack.len() - 1]) {
            self.stack.pop();
        }
        loop {
            let top = &self.stack[self.stack.len() - 1];
            if top.level == MAX_LEVEL {
                break;
            }
            let level = top.level + 1;
            let width = self.horizon / (1u64 << top.level) as f64;
            let sd = (width / 4.0).sqrt();
            let mut rng = Self::node_rng(self.seed, level, 2 * top.index + 1);
            let mut mid = vec![0.0; self.dim];
            for (q, m) in mid.iter_mut().enumerate() {
                let z: f64 = StandardNormal.sample(&mut rng);
                *m = 0.5 * (top.wa[q] + top.wb[q]) + sd * z;
            }
            let mid_u = (2 * top.index + 1) as f64 / (1u64 << level) as f64;
            let child = if u < mid_u {
                Node {
                    level,
                    index: 2 * top.index,
                    wa: top.wa.clone(),
                    wb: mid,
                }
            } else {
                Node {
                    level,
                    index: 2 * top.index + 1,
                    wa: mid,
                    wb: top.wb.clone(),
                }
            };
            self.stack.push(child);
        }
        let leaf = &self.stack[self.stack.len() - 1];
        let a = leaf.index as f64 / scale;
        let frac = ((u - a) * scale).clamp(0.0, 1.0);
        for q in 0..self.dim {
            out[q] = leaf.wa[q] + frac * (leaf.wb[q] - leaf.wa[q]);
        }
    }

    /// W(t1) − W(t0) into `out` (W(t0) is reused from the previous call
    /// when it ended at t0).
    pub fn increment(&mut self, t0: f64, t1: f64, out: &mut [f64]) {
        let w0 = match self.w_prev.take() {
            Some((t, w)) if t == t0 => w,
            _ => {
                let mut w = vec![0.0; self.dim];
                self.w(t0, &mut w);
                w
            }
        };
        let mut w1 = vec![0.0; self.dim];
        self.w(t1, &mut w1);
        for q in 0..self.dim {
            out[q] = w1[q] - w0[q];
        }
        self.w_prev = Some((t1, w1));
    }
}

/// Where the increments come from.
#[derive(Clone, Debug)]
pub enum NoiseSource {
    Stream(Pcg64),
    Path(BrownianPath),
}

/// Standard normal variates of a copy of a stream, drawn on the helper
/// thread ([`NoiseSource::draw_ahead`]).
pub struct Variates {
    rng: Pcg64,
    z: Vec<f64>,
}

impl Default for Variates {
    fn default() -> Self {
        Variates {
            rng: Pcg64::seed_from_u64(0),
            z: Vec::new(),
        }
    }
}

impl Task for Variates {
    fn run(&mut self) {
        for o in self.z.iter_mut() {
            *o = StandardNormal.sample(&mut self.rng);
        }
    }
}

/// Saved state of a noise source (checkpoints).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub enum NoiseState {
    Stream(Pcg64),
    /// The path is a function of its parameters: nothing else to save.
    Path {
        seed: u64,
        horizon: f64,
        dim: usize,
    },
}

impl PartialEq for NoiseSource {
    fn eq(&self, o: &Self) -> bool {
        self.state() == o.state()
    }
}

impl NoiseSource {
    /// The plain stream of a run seeded by `seed`.
    pub fn stream(seed: u64) -> Self {
        NoiseSource::Stream(Pcg64::seed_from_u64(seed))
    }

    /// The replayable path of a run.
    pub fn path(seed: u64, horizon: f64, dim: usize) -> Self {
        NoiseSource::Path(BrownianPath::new(seed, horizon, dim))
    }

    /// ΔW over [t0, t0 + h] for every component, each ~ N(0, h).
    pub fn increments(&mut self, t0: f64, h: f64, out: &mut [f64]) {
        match self {
            NoiseSource::Stream(rng) => {
                let s = h.sqrt();
                for o in out.iter_mut() {
                    let z: f64 = StandardNormal.sample(rng);
                    *o = s * z;
                }
            }
            NoiseSource::Path(p) => p.increment(t0, t0 + h, out),
        }
    }

    /// Start drawing the standard normal variates of the next
    /// [`increments`](Self::increments) (`len` of them) on the helper thread
    /// (`crate::helper`), from a copy of the stream: a stream source only
    /// (false for a path, or when the helper has gone). The source itself is
    /// not advanced until [`increments_ahead`](Self::increments_ahead) takes
    /// the variates, so a step that fails leaves it as it was.
    pub fn draw_ahead(&self, lane: &mut Lane<Variates>, helper: &Helper, len: usize) -> bool {
        let NoiseSource::Stream(rng) = self else {
            return false;
        };
        // a draw left out by a failed step is dropped
        let Some(t) = lane.wait(Variates::default) else {
            return false;
        };
        t.rng.clone_from(rng);
        t.z.resize(len, 0.0);
        lane.send(helper)
    }

    /// [`increments`](Self::increments) from the variates of
    /// [`draw_ahead`](Self::draw_ahead): the same values (s·z with the same z
    /// in the same order) and the stream advanced alike. False when the
    /// helper did not deliver them and they were drawn here.
    pub fn increments_ahead(
        &mut self,
        lane: &mut Lane<Variates>,
        t0: f64,
        h: f64,
        out: &mut [f64],
    ) -> bool {
        match (lane.wait(Variates::default), &mut *self) {
            (Some(t), NoiseSource::Stream(own)) if t.z.len() == out.len() => {
                own.clone_from(&t.rng);
                let s = h.sqrt();
                for (o, z) in out.iter_mut().zip(&t.z) {
                    *o = s * z;
                }
                true
            }
            _ => {
                self.increments(t0, h, out);
                false
            }
        }
    }

    pub fn state(&self) -> NoiseState {
        match self {
            NoiseSource::Stream(r) => NoiseState::Stream(r.clone()),
            NoiseSource::Path(p) => NoiseState::Path {
                seed: p.seed,
                horizon: p.horizon,
                dim: p.dim,
            },
        }
    }

    pub fn from_state(s: &NoiseState) -> Self {
        match s {
            NoiseState::Stream(r) => NoiseSource::Stream(r.clone()),
            NoiseState::Path { seed, horizon, dim } => NoiseSource::path(*seed, *horizon, *dim),
        }
    }
}

/// A uniform variate helper used by placement and tests (keeps the rand
/// trait imports in one place).
pub fn uniform(rng: &mut Pcg64) -> f64 {
    rng.random::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn path_endpoint_is_independent_of_the_step_sequence() {
        let t_end = 1e-6;
        let mut reference = None;
        for steps in [1usize, 7, 1000] {
            let mut p = BrownianPath::new(42, t_end, 3);
            let mut total = [0.0; 3];
            let mut d = [0.0; 3];
            let h = t_end / steps as f64;
            let mut t = 0.0;
            for k in 0..steps {
                let t1 = if k + 1 == steps { t_end } else { t + h };
                p.increment(t, t1, &mut d);
                for q in 0..3 {
                    total[q] += d[q];
                }
                t = t1;
            }
            match reference {
                None => reference = Some(total),
                Some(r) => {
                    for q in 0..3 {
                        // sums of increments telescope: equal to round-off
                        assert!(
                            (total[q] - r[q]).abs() <= 1e-12 * t_end.sqrt(),
                            "{steps}: {total:?} vs {r:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn disjoint_increments_have_variance_h() {
        // 4000 increments of h = T/4000 over 4 components: the sample variance
        // of ΔW/sqrt(h) has standard error sqrt(2/n) ≈ 0.011 (n = 16000);
        // assert within 5 standard errors, and the lag-1 correlation within
        // 5/sqrt(n).
        let t_end = 1.0;
        let m = 4000;
        let dim = 4;
        let mut p = BrownianPath::new(7, t_end, dim);
        let h = t_end / m as f64;
        let mut z = Vec::with_capacity(m * dim);
        let mut d = vec![0.0; dim];
        for k in 0..m {
            p.increment(k as f64 * h, (k + 1) as f64 * h, &mut d);
            z.extend(d.iter().map(|x| x / h.sqrt()));
        }
        let n = z.len() as f64;
        let mean = z.iter().sum::<f64>() / n;
        let var = z.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0);
        assert!((var - 1.0).abs() < 5.0 * (2.0 / n).sqrt(), "variance {var}");
        assert!(mean.abs() < 5.0 / n.sqrt(), "mean {mean}");
        let corr = z.windows(dim + 1).map(|w| w[0] * w[dim]).sum::<f64>() / (n - dim as f64);
        assert!(corr.abs() < 5.0 / n.sqrt(), "lag correlation {corr}");
    }

    #[test]
    fn stream_state_round_trips() {
        let mut a = NoiseSource::stream(3);
        let mut buf = [0.0; 5];
        a.increments(0.0, 1.0, &mut buf);
        let mut b = NoiseSource::from_state(&a.state());
        let (mut x, mut y) = ([0.0; 5], [0.0; 5]);
        a.increments(1.0, 1.0, &mut x);
        b.increments(1.0, 1.0, &mut y);
        assert_eq!(x, y);
    }
}
