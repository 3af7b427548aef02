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

/// A Brownian motion drawn forward from a stream and queried over attempted
/// intervals [now, t1] that a rejection may shorten: the values W(t) − W(now)
/// already drawn at times after `now` are kept, and a query between two of
/// them is the Brownian bridge between them (a fresh normal variate scaled by
/// the bridge's standard deviation), a query past the last one a fresh
/// increment from it. So no drawn value is ever redrawn or forgotten, and the
/// increments of the accepted steps are those of one Brownian path, whatever
/// the step sequence (rejection sampling with memory; the "Brownian tree" of
/// Gaines & Lyons, SIAM J. Appl. Math. 57 (1997) 1455). Cost: dim normal
/// variates per query (≈ 6 ns each), where a replayable path descends its
/// tree (≈ 30 levels of dim variates per query at a µs step).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct BridgedStream {
    rng: Pcg64,
    dim: usize,
    now: f64,
    /// W(now) − W(0), per component.
    w_now: Vec<f64>,
    /// The values drawn after `now`: (t, W(t) − W(now)), ascending in t.
    known: Vec<(f64, Vec<f64>)>,
}

impl BridgedStream {
    /// W(0) = 0 at t = 0, the stream seeded by `seed`.
    pub fn new(seed: u64, dim: usize) -> Self {
        BridgedStream {
            rng: Pcg64::seed_from_u64(seed),
            dim,
            now: 0.0,
            w_now: vec![0.0; dim],
            known: Vec::new(),
        }
    }

    /// The time the increments start from.
    pub fn now(&self) -> f64 {
        self.now
    }

    /// W(now) − W(0).
    pub fn w_now(&self) -> &[f64] {
        &self.w_now
    }

    /// The index of the known value at `t1 > now`, drawn if it is new.
    fn point(&mut self, t1: f64) -> usize {
        let k = self.known.partition_point(|(t, _)| *t < t1);
        if k < self.known.len() && self.known[k].0 == t1 {
            return k;
        }
        let ta = if k == 0 {
            self.now
        } else {
            self.known[k - 1].0
        };
        let prev = k.checked_sub(1).map(|j| &self.known[j].1);
        // the bridge between the known values at ta and tb, or past every
        // known value a fresh increment from the last
        let (next, sd) = match self.known.get(k) {
            Some((tb, wb)) => {
                let (a, b) = ((t1 - ta) / (tb - ta), (tb - t1) / (tb - ta));
                (Some((a, wb)), ((t1 - ta) * b).sqrt())
            }
            None => (None, (t1 - ta).sqrt()),
        };
        let mut w = Vec::with_capacity(self.dim);
        for q in 0..self.dim {
            let wa = prev.map_or(0.0, |v| v[q]);
            let z: f64 = StandardNormal.sample(&mut self.rng);
            w.push(match next {
                Some((a, wb)) => wa + a * (wb[q] - wa) + sd * z,
                None => wa + sd * z,
            });
        }
        self.known.insert(k, (t1, w));
        k
    }

    /// Move `now` to `t > now`: W(t) is drawn (or bridged) if it is new, the
    /// values up to t are dropped and the later ones re-referenced to W(t).
    pub fn advance(&mut self, t: f64) {
        if t <= self.now {
            return;
        }
        let k = self.point(t);
        let (_, w) = self.known.remove(k);
        self.known.drain(..k);
        for (_, v) in &mut self.known {
            for (v, w) in v.iter_mut().zip(&w) {
                *v -= w;
            }
        }
        for (a, w) in self.w_now.iter_mut().zip(&w) {
            *a += w;
        }
        self.now = t;
    }

    /// W(t1) − W(t0) into `out`, for t0 ≥ now (a later t0 first advances to
    /// it: time moves forward only through accepted steps) and t1 > t0.
    pub fn increment(&mut self, t0: f64, t1: f64, out: &mut [f64]) {
        self.advance(t0);
        let k = self.point(t1);
        out.copy_from_slice(&self.known[k].1);
    }
}

/// Drift-coupled Brownian forcing (`brownian.coupling = "drift"`,
/// docs/DESIGN.md §4): over an attempted step [t0, t1] the increment
/// ΔW = W(t1) − W(t0) of a [`BridgedStream`] enters the overdamped drift as
/// the constant forcing amplitude · ΔW / (t1 − t0), so that the step's
/// implicit stages relax against it. For the backward Euler drift this is
/// drift-implicit Euler–Maruyama, y1 = y0 + h f(y1) + amplitude · ΔW, where
/// the splitting adds the kick after the deterministic step. A shorter
/// retry after a rejection reads the bridge of the values already drawn, so
/// no attempt's noise is redrawn. With `brownian.replayable = true` the
/// increments are those of the replayable [`BrownianPath`] instead (slower:
/// a tree descent per attempt).
#[derive(Clone, Debug)]
pub struct DriftForcing {
    w: DriftSource,
    /// Amplitude per particle (position kick of the overdamped model).
    amplitude: Vec<f64>,
    dw: Vec<f64>,
    forcing: Vec<f64>,
    /// The interval (t0, t1) the forcing belongs to.
    interval: Option<(f64, f64)>,
}

/// Where the drift forcing's increments come from.
#[derive(Clone, Debug)]
pub enum DriftSource {
    Bridged(BridgedStream),
    Path(BrownianPath),
}

impl DriftForcing {
    /// The forcing of the stream seeded by `seed` with per-particle
    /// `amplitude` (2 components a particle); `replayable`: of the
    /// replayable path on [0, horizon] instead.
    pub fn new(seed: u64, amplitude: Vec<f64>, replayable: Option<f64>) -> Self {
        let dim = 2 * amplitude.len();
        DriftForcing {
            w: match replayable {
                Some(horizon) => DriftSource::Path(BrownianPath::new(seed, horizon, dim)),
                None => DriftSource::Bridged(BridgedStream::new(seed, dim)),
            },
            amplitude,
            dw: vec![0.0; dim],
            forcing: vec![0.0; dim],
            interval: None,
        }
    }

    /// Set the forcing to that of [t0, t1]; true when it changed. A t0
    /// later than the last interval's start means the steps up to t0 were
    /// accepted.
    pub fn set_interval(&mut self, t0: f64, t1: f64) -> bool {
        if self.interval == Some((t0, t1)) {
            return false;
        }
        self.interval = Some((t0, t1));
        match &mut self.w {
            DriftSource::Bridged(w) => {
                debug_assert!(t0 >= w.now(), "drift forcing: time went back");
                w.increment(t0, t1, &mut self.dw);
            }
            DriftSource::Path(p) => p.increment(t0, t1, &mut self.dw),
        }
        let h = t1 - t0;
        for (q, (b, dw)) in self.forcing.iter_mut().zip(&self.dw).enumerate() {
            *b = self.amplitude[q / 2] * dw / h;
        }
        true
    }

    /// The constant forcing of the current interval (zero before the first).
    pub fn forcing(&self) -> &[f64] {
        &self.forcing
    }

    /// Component `q`'s Brownian displacement amplitude · ΔW over the current
    /// interval (what the forcing adds over it).
    pub fn kick(&self, q: usize) -> f64 {
        match self.interval {
            Some(_) => self.amplitude[q / 2] * self.dw[q],
            None => 0.0,
        }
    }

    /// The Brownian motion behind it.
    pub fn source(&self) -> &DriftSource {
        &self.w
    }

    /// The checkpointed state (the forcing of the next attempt is a
    /// function of it).
    pub fn state(&self) -> NoiseState {
        match &self.w {
            DriftSource::Bridged(w) => NoiseState::Bridged(Box::new(w.clone())),
            DriftSource::Path(p) => NoiseState::Path {
                seed: p.seed,
                horizon: p.horizon,
                dim: p.dim,
            },
        }
    }

    /// Continue from a checkpoint's state; false when it is not a state of
    /// this forcing's kind and size.
    pub fn restore(&mut self, s: &NoiseState) -> bool {
        let ok = match (&mut self.w, s) {
            (DriftSource::Bridged(w), NoiseState::Bridged(saved)) if saved.dim == w.dim => {
                *w = (**saved).clone();
                true
            }
            // the path is a function of its parameters
            (DriftSource::Path(_), saved @ NoiseState::Path { .. }) => *saved == self.state(),
            _ => false,
        };
        self.interval = None;
        ok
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
    /// The drift-coupled forcing's stream and the values it drew ahead.
    Bridged(Box<BridgedStream>),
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

    /// The source of a saved state (None for the drift-coupled forcing's
    /// state, which is no source of kicks: [`DriftForcing::restore`]).
    pub fn from_state(s: &NoiseState) -> Option<Self> {
        match s {
            NoiseState::Stream(r) => Some(NoiseSource::Stream(r.clone())),
            NoiseState::Path { seed, horizon, dim } => {
                Some(NoiseSource::path(*seed, *horizon, *dim))
            }
            NoiseState::Bridged(_) => None,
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

    /// Components of the bridged-stream tests: their sample moments have
    /// relative standard errors ~ sqrt(2/DIM) ≈ 0.01.
    const DIM: usize = 20_000;

    /// `a` and `b` (components of two increments) have the variances `va`
    /// and `vb` and no covariance, within 5 standard errors: the sd of a
    /// sample variance v·sqrt(2/n), of a sample covariance sqrt(va·vb/n).
    fn independent(a: &[f64], b: &[f64], va: f64, vb: f64) {
        let n = a.len() as f64;
        let sa = a.iter().map(|x| x * x).sum::<f64>() / n;
        let sb = b.iter().map(|x| x * x).sum::<f64>() / n;
        let c = a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>() / n;
        assert!(
            (sa - va).abs() < 5.0 * va * (2.0 / n).sqrt(),
            "var {sa}, not {va}"
        );
        assert!(
            (sb - vb).abs() < 5.0 * vb * (2.0 / n).sqrt(),
            "var {sb}, not {vb}"
        );
        assert!(c.abs() < 5.0 * (va * vb / n).sqrt(), "cov {c}");
    }

    /// An attempt over [0, 1] rejected, a retry over [0, 0.25] accepted,
    /// then [0.25, 1]: the two accepted increments add up to the first
    /// draw, and they have the variances 0.25 and 0.75 and no covariance of
    /// independent Brownian increments ([`independent`]).
    #[test]
    fn a_shortened_attempt_is_bridged_not_redrawn() {
        let mut w = BridgedStream::new(7, DIM);
        let (mut whole, mut first, mut rest) = (vec![0.0; DIM], vec![0.0; DIM], vec![0.0; DIM]);
        w.increment(0.0, 1.0, &mut whole);
        w.increment(0.0, 0.25, &mut first);
        w.increment(0.25, 1.0, &mut rest);
        for q in 0..DIM {
            assert!((first[q] + rest[q] - whole[q]).abs() <= 1e-12 * (1.0 + whole[q].abs()));
        }
        independent(&first, &rest, 0.25, 0.75);
    }

    /// A step past a value drawn ahead: [0, 0.5] rejected, [0, 0.2]
    /// accepted, then [0.2, 0.8] = the bridge to 0.5 plus a fresh 0.3.
    #[test]
    fn a_step_past_a_drawn_value_extends_it() {
        let mut w = BridgedStream::new(11, DIM);
        let (mut half, mut a, mut b) = (vec![0.0; DIM], vec![0.0; DIM], vec![0.0; DIM]);
        w.increment(0.0, 0.5, &mut half);
        w.increment(0.0, 0.2, &mut a);
        w.increment(0.2, 0.8, &mut b);
        independent(&a, &b, 0.2, 0.6);
        // W(0.8) − W(0.5) is independent of what was drawn to 0.5
        let mut w2 = w.clone();
        let mut tail = vec![0.0; DIM];
        w2.increment(0.5, 0.8, &mut tail);
        independent(&half, &tail, 0.5, 0.3);
        // the running value: W(0.8) − W(0) = a + b
        w.advance(0.8);
        for q in 0..DIM {
            assert!((w.w_now()[q] - a[q] - b[q]).abs() <= 1e-12 * (1.0 + b[q].abs()));
        }
    }

    /// The same queries from a saved copy give the same values (the
    /// checkpoint's state is the whole state).
    #[test]
    fn a_bridged_stream_state_round_trips() {
        let mut w = BridgedStream::new(3, 8);
        let mut out = vec![0.0; 8];
        w.increment(0.0, 1.0, &mut out);
        w.increment(0.0, 0.3, &mut out);
        let json = serde_json::to_string(&w).unwrap();
        let mut v: BridgedStream = serde_json::from_str(&json).unwrap();
        assert_eq!(v, w);
        let (mut a, mut b) = (vec![0.0; 8], vec![0.0; 8]);
        w.increment(0.3, 0.7, &mut a);
        v.increment(0.3, 0.7, &mut b);
        assert_eq!(a, b);
    }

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
        let mut b = NoiseSource::from_state(&a.state()).unwrap();
        let (mut x, mut y) = ([0.0; 5], [0.0; 5]);
        a.increments(1.0, 1.0, &mut x);
        b.increments(1.0, 1.0, &mut y);
        assert_eq!(x, y);
    }
}
