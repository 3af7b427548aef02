//! The first-order ODE right-hand side y' = f(t, y) of the particle system
//! (docs/DESIGN.md §2, §4), for the two dynamics models:
//!
//! - inertial (the paper): y = (x, v), 4N unknowns, x' = v, m v' = ΣF(x, v)
//!   including Stokes drag −ζv;
//! - overdamped: y = x, 2N unknowns, ζ x' = ΣF(x). The velocity-dependent
//!   pair forces (contact dashpot, lubrication) have no place in ζ r' = ΣF
//!   without a resistance-matrix solve per evaluation: the dashpot is
//!   dropped, lubrication too unless `lubrication.overdamped =
//!   "resistance"` solves Z(x) x' = ΣF (`dynamics/resistance.rs`); each
//!   choice is logged in the summary. It is valid when m/ζ ≈ 3 ns is far
//!   below the time scale of interest.
//!
//! The pair list is frozen while a step runs and replaced between steps only.
//!
//! The Jacobian and its sparsity pattern are assembled in
//! `dynamics/jacobian.rs`.

mod jacobian;
mod resistance;

pub use resistance::{MassPlace, Resistance, ResistanceStats};

pub use jacobian::{LUMPED_PAIR_FRACTION, LUMPED_PAIR_H_LAMBDA, STIFF_PAIR_FRACTION};

use crate::forces::{
    damped_pairs, damped_pairs_with, sweep, Contact, DampConst, DampedPair, ForceField,
    Lubrication, PairBlocks, PairConst,
};
use crate::helper::{Lane, Task};
use crate::neighbors::pairlist::PairList;
use crate::scene::DynamicsModel;
use crate::solvers::noise::DriftForcing;
use crate::solvers::{Jacobian, JacobianKind, OdeSystem};
use crate::system::{as_points, as_points_mut, Particles, SimBox};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Wall time spent evaluating forces and Jacobians.
#[derive(Clone, Copy, Debug, Default)]
pub struct SysTiming {
    pub rhs: Duration,
    pub jacobian: Duration,
    /// Damping-split preparations done on the helper thread.
    pub damp_helped: u64,
    /// Conservative force passes whose tail ran on the helper thread.
    pub force_helped: u64,
    /// Partial passes (`OdeSystem::rhs_subset`) whose tail ran there.
    pub subset_helped: u64,
    /// Jacobian evaluations with half of their blocks evaluated there.
    pub blocks_helped: u64,
}

/// The damped pairs of the last positions and τ the damping split saw. The
/// reverse sweep ending a Verlet step and the forward sweep starting the next
/// one see the same positions (noise changes velocities only), so the
/// geometry and the exponentials are computed once per step.
#[derive(Clone, Debug, Default)]
struct DampCache {
    pattern: u64,
    tau: f64,
    x: Vec<f64>,
    pairs: Vec<DampedPair>,
}

/// A prepared partial evaluation (`OdeSystem::prepare_subset`): the
/// particles of the unknowns (ascending), whether the unknowns are both
/// coordinates of each, the pairs incident to them (ascending), and the
/// pair pattern they belong to.
#[derive(Clone, Debug)]
struct Subset {
    pattern: u64,
    whole: bool,
    parts: Vec<u32>,
    pairs: Vec<u32>,
    /// The pairs of its W-matrix when `jacobian_stiff_min` sorts them out:
    /// the stiff ones at its first Jacobian, kept for the later ones (the
    /// caller's pattern id stays the same).
    w_pairs: Option<Vec<u32>>,
    /// The particles whose positions the pairs' forces read (ends and
    /// occluder candidates: `ForceField::subset_reads`), made at the first
    /// split partial pass.
    reads: Option<Vec<u32>>,
}

pub use crate::neighbors::rebuild::ListGuard;

/// Particle `i`'s overdamped velocity without lubrication: F_i/ζ_i plus
/// the drift-coupled noise's ΔW/h forcing (the same operations as the full
/// evaluation's loop, so the same bits).
#[inline]
fn overdamped_velocity(
    force: &[[f64; 2]],
    inv_zeta: &[f64],
    drift: &Option<DriftForcing>,
    i: usize,
) -> [f64; 2] {
    let (f, inv) = (force[i], inv_zeta[i]);
    let mut v = [f[0] * inv, f[1] * inv];
    if let Some(drift) = drift {
        let b = drift.forcing();
        v[0] += b[2 * i];
        v[1] += b[2 * i + 1];
    }
    v
}

/// The particle system as an ODE.
pub struct ParticleSystem {
    pub particles: Particles,
    pub bbox: SimBox,
    /// The force law, shared with the helper thread's copy of the force
    /// pass (change it through `Arc::make_mut`: the helper then sees the new
    /// one).
    pub forces: Arc<ForceField>,
    pub model: DynamicsModel,
    /// Drift-coupled Brownian forcing (`brownian.coupling = "drift"`; the
    /// overdamped model): added to f, its interval set by the solver
    /// through `OdeSystem::begin_interval`.
    pub drift: Option<DriftForcing>,
    /// Lubrication as a pair resistance in the overdamped model
    /// (`lubrication.overdamped = "resistance"`): x' = Z(x)⁻¹ (ΣF + the
    /// noise force).
    pub resistance: Option<Resistance>,
    /// A mark per particle for `Resistance::apply_to` (all false between
    /// uses).
    res_mark: Vec<bool>,
    /// The short-range list's validity condition: its build positions, skin,
    /// the forces' reach, the radii and the list itself, checked pair by
    /// pair past the skin argument (`ListGuard::holds`; set with each
    /// rebuild by `Rebuilder::update_guard`); `None` without a skin argument
    /// (no short-range list, or rebuilt every step).
    pub list_guard: Option<ListGuard>,
    pub pairs: PairList,
    /// Incremented whenever `pairs` is replaced.
    pub pattern: u64,
    /// Id of the Jacobian's sparsity pattern: changes only when `jac_pairs`
    /// changes (see [`ParticleSystem::update_pairs`]).
    pub jac_pattern: u64,
    /// Pairs of the Jacobian pattern (sorted): a superset of `pairs`.
    jac_pairs: Vec<[u32; 2]>,
    /// Pattern slot of each pair of `pairs`.
    jac_slot: Vec<u32>,
    /// Pattern slots no pair of `pairs` fills (their blocks are zero).
    jac_absent: Vec<u32>,
    /// `Some(keep)` when the pairs changed since the pattern was settled.
    jac_pending: Option<bool>,
    /// Indices of the pairs in the Jacobian when some are flagged
    /// `JACOBIAN_SKIP` (`None`: every pair).
    jac_kept: Option<Vec<u32>>,
    /// The prepared partial evaluation (`OdeSystem::prepare_subset`).
    subset: Option<Subset>,
    /// Position of each particle in the prepared subset (u32::MAX: not in
    /// it), while the subset Jacobian is assembled.
    sub_index: Vec<u32>,
    /// Leave the pairs that are not short-range pairs out of the Jacobian
    /// (`solver.jacobian = "short-range"`, docs/DESIGN.md §17).
    pub jacobian_short_range_only: bool,
    /// With `jacobian_short_range_only`: leave out of the W-matrix the
    /// short-range pairs whose stiffness block has no entry above this
    /// (N/m), judged at the first Jacobian after each list build for the
    /// full Jacobian and at each subset Jacobian (`solver.jacobian =
    /// "stiff-short-range"`, [`STIFF_PAIR_FRACTION`]; docs/DESIGN.md §17,
    /// "Stop 29"). `None`: every short-range pair.
    pub jacobian_stiff_min: Option<f64>,
    /// With `jacobian_stiff_min`: a stiff pair that the W-matrix's pattern
    /// lacks is lumped onto its particles' diagonal blocks, and the pattern
    /// kept, while every entry of its stiffness block is at most this
    /// (N/m; [`LUMPED_PAIR_FRACTION`] of the contact spring) and the step
    /// the solver announced holds h·k·(1/ζ_i + 1/ζ_j) ≤
    /// [`LUMPED_PAIR_H_LAMBDA`] (docs/DESIGN.md §17, "Stop 33"). `None`, or
    /// no step announced: such a pair changes the pattern.
    pub jacobian_lump_max: Option<f64>,
    /// The length of the last interval a solver announced
    /// (`OdeSystem::begin_interval`: each multirate macro attempt, before
    /// its Jacobian).
    interval: Option<f64>,
    /// The damping-split constants lag behind `pairs`.
    damp_stale: bool,
    pub timing: SysTiming,
    /// Constants of each pair of `pairs`.
    consts: Vec<PairConst>,
    /// Damping-split constants of the short-range pairs, in sweep order.
    damp_consts: Arc<Vec<DampConst>>,
    /// 1/m and 1/ζ per particle.
    inv_mass: Vec<f64>,
    inv_zeta: Vec<f64>,
    pair_buf: Vec<[f64; 2]>,
    force: Vec<[f64; 2]>,
    /// exp(−ζ τ / m) per particle for the last τ of `damp`.
    drag_factor: (f64, Vec<f64>),
    damp_cache: DampCache,
    /// The damped pairs prepared on the helper thread beside the force pass
    /// (`crate::helper`), once the helper is used, and the pair pattern of
    /// the preparation out.
    damp_lane: Option<Lane<DampTask>>,
    damp_lane_pattern: u64,
    /// The tail of the force pass computed on the helper thread, once the
    /// helper is used, and the share of the pairs it takes.
    force_lane: Option<Lane<ForceTask>>,
    force_share: f64,
    /// The helper's share of a split partial pass (`split_subset_pass`),
    /// and the rest it takes after late helpers.
    subset_share: f64,
    subset_gate: LateGate,
    blocks: Vec<PairBlocks>,
}

impl ParticleSystem {
    pub fn new(
        particles: Particles,
        bbox: SimBox,
        forces: ForceField,
        model: DynamicsModel,
    ) -> Self {
        let n = particles.len();
        let inv_mass = particles.mass.iter().map(|m| 1.0 / m).collect();
        let inv_zeta = particles.zeta.iter().map(|z| 1.0 / z).collect();
        ParticleSystem {
            particles,
            bbox,
            forces: Arc::new(forces),
            model,
            drift: None,
            resistance: None,
            res_mark: Vec::new(),
            list_guard: None,
            pairs: PairList::from_sets(n, &[], &[]),
            pattern: 0,
            jac_pattern: 0,
            jac_pairs: Vec::new(),
            jac_slot: Vec::new(),
            jac_absent: Vec::new(),
            jac_pending: None,
            jac_kept: None,
            jacobian_short_range_only: false,
            jacobian_stiff_min: None,
            jacobian_lump_max: None,
            interval: None,
            subset: None,
            sub_index: Vec::new(),
            damp_stale: false,
            timing: SysTiming::default(),
            consts: Vec::new(),
            damp_consts: Arc::new(Vec::new()),
            inv_mass,
            inv_zeta,
            pair_buf: Vec::new(),
            force: vec![[0.0; 2]; n],
            drag_factor: (f64::NAN, Vec::new()),
            damp_cache: DampCache::default(),
            damp_lane: None,
            damp_lane_pattern: 0,
            force_lane: None,
            force_share: FORCE_SHARE_START,
            subset_share: FORCE_SHARE_START,
            subset_gate: LateGate::default(),
            blocks: Vec::new(),
        }
    }

    pub fn n(&self) -> usize {
        self.particles.len()
    }

    /// Number of unknowns per model.
    pub fn dim_for(model: DynamicsModel, n: usize) -> usize {
        match model {
            DynamicsModel::Inertial => 4 * n,
            DynamicsModel::Overdamped => 2 * n,
        }
    }

    /// Replace the frozen pair list (between steps only), with a fresh
    /// Jacobian pattern.
    pub fn set_pairs(&mut self, pairs: PairList) {
        self.update_pairs(pairs, false);
    }

    /// Replace the frozen pair list (between steps only). With `keep`, the
    /// Jacobian pattern is kept when it still contains every new pair (the
    /// absent pairs' blocks are then zeros), so that implicit solvers reuse
    /// their symbolic factorisation; when it does not, the new pattern is the
    /// union of the old pattern and the new pairs (pairs that left often come
    /// back: Delaunay flips, screening and the short-range skin toggle), or
    /// just the new pairs when the union would exceed 1.25× their number.
    /// Without `keep` the pattern is exactly the new pairs (a resumed run and
    /// the uninterrupted one then agree bit for bit: the factorisation's
    /// round-off depends on the pattern). The pattern is settled, and the
    /// damping-split constants computed, only when a Jacobian or a damping
    /// sweep next needs them (explicit methods never pay for either).
    pub fn update_pairs(&mut self, pairs: PairList, keep: bool) {
        self.consts = self.forces.pair_consts(&self.particles, &pairs);
        self.damp_stale = true;
        self.pattern += 1;
        // a pending fresh start stays fresh
        self.jac_pending = Some(keep && self.jac_pending != Some(false));
        self.pairs = pairs;
    }

    /// Positions of a state.
    pub fn positions<'a>(&self, y: &'a [f64]) -> &'a [[f64; 2]] {
        as_points(&y[..2 * self.n()])
    }

    /// Velocities of a state (inertial model).
    pub fn velocities<'a>(&self, y: &'a [f64]) -> Option<&'a [[f64; 2]]> {
        match self.model {
            DynamicsModel::Inertial => Some(as_points(&y[2 * self.n()..])),
            DynamicsModel::Overdamped => None,
        }
    }

    /// dy of particle `i` from its force: F/ζ plus the drift-coupled
    /// noise ([`overdamped_velocity`]).
    #[inline]
    fn velocity_into(&self, i: usize, dy: &mut [f64]) {
        let v = overdamped_velocity(&self.force, &self.inv_zeta, &self.drift, i);
        dy[2 * i] = v[0];
        dy[2 * i + 1] = v[1];
    }

    /// The partial evaluation's velocities of `sub.parts` (in `dy`)
    /// through the lubrication resistance (`Resistance::apply_to`): the
    /// particles that lubricated pairs join to them get their forces too
    /// (every pair incident to them), and the groups are solved as in the
    /// full evaluation.
    fn resist_subset(&mut self, x: &[[f64; 2]], sub: &Subset, dy: &mut [f64]) {
        let n = self.n();
        self.res_mark.resize(n, false);
        let Some(res) = self.resistance.as_mut() else {
            return;
        };
        let (forces, bbox, pairs, consts) = (&self.forces, &self.bbox, &self.pairs, &self.consts);
        let (force, inv_zeta, drift) = (&mut self.force, &self.inv_zeta, &self.drift);
        res.apply_to(
            bbox,
            pairs,
            consts,
            x,
            &self.particles.zeta,
            &sub.parts,
            &mut self.res_mark,
            as_points_mut(&mut dy[..2 * n]),
            |extra, u| {
                let mut ep: Vec<u32> = extra
                    .iter()
                    .flat_map(|&i| pairs.incident(i as usize).iter().map(|&e| e >> 1))
                    .collect();
                ep.sort_unstable();
                ep.dedup();
                // (zeroes and refills every end of these pairs: the parts'
                // velocities are already in u)
                forces.eval_subset(bbox, pairs, consts, x, force, &ep);
                for &i in extra {
                    u[i as usize] = overdamped_velocity(force, inv_zeta, drift, i as usize);
                }
            },
        );
    }

    /// Displacements `u` made without lubrication (the split Brownian kick)
    /// through the lubrication resistance at positions `x`: u ← Z(x)⁻¹ D u
    /// (`dynamics/resistance.rs`); unchanged without it.
    pub fn resist(&mut self, x: &[f64], u: &mut [f64]) {
        let n = self.n();
        if let Some(res) = &mut self.resistance {
            res.apply(
                &self.bbox,
                &self.pairs,
                &self.consts,
                as_points(&x[..2 * n]),
                &self.particles.zeta,
                as_points_mut(&mut u[..2 * n]),
            );
        }
    }

    /// Total force on every particle at state y (drag included in the
    /// inertial model).
    pub fn total_force(&mut self, y: &[f64]) -> &[[f64; 2]] {
        let x = as_points(&y[..2 * self.n()]);
        self.force_pass(x, self.velocities(y));
        &self.force
    }

    /// The force pass at `x` (and `v`) into `self.force`. Without velocities
    /// the force is the conservative one, whose pass the helper thread can
    /// share ([`Self::split_force_pass`], the same bits).
    fn force_pass(&mut self, x: &[[f64; 2]], v: Option<&[[f64; 2]]>) {
        if v.is_some() || !self.split_force_pass(x) {
            self.forces.eval(
                &self.particles,
                &self.bbox,
                &self.pairs,
                &self.consts,
                x,
                v,
                &mut self.force,
                &mut self.pair_buf,
            );
        }
    }

    /// Per-force magnitudes on particle `i` at state y (fault messages).
    pub fn force_breakdown(&self, y: &[f64], i: usize) -> Vec<(&'static str, f64)> {
        let n = self.n();
        let x = as_points(&y[..2 * n]);
        let v = self.velocities(y);
        self.forces
            .breakdown(&self.particles, &self.bbox, &self.pairs, x, v, i)
    }

    /// Potential energy of the conservative forces at y.
    pub fn potential(&self, y: &[f64]) -> f64 {
        self.forces.potential(
            &self.particles,
            &self.bbox,
            &self.pairs,
            as_points(&y[..2 * self.n()]),
        )
    }

    /// Drag time m/ζ of the smallest particle and the velocity scale
    /// V0 = R_min/(m/ζ) of the error norm.
    pub fn velocity_scale(&self) -> f64 {
        let p = &self.particles;
        let (mut best_r, mut v0) = (f64::INFINITY, 1.0);
        for i in 0..p.len() {
            if p.radius[i] < best_r {
                best_r = p.radius[i];
                v0 = p.radius[i] * p.zeta[i] / p.mass[i];
            }
        }
        v0
    }
}

impl ParticleSystem {
    /// The damping-split constants of the current pairs.
    fn refresh_damp_consts(&mut self) {
        if self.damp_stale {
            self.damp_consts = Arc::new(self.forces.damping_consts(&self.particles, &self.pairs));
            self.damp_stale = false;
        }
    }

    /// The conservative forces at `x` into `self.force` with the tail of
    /// the pairs on the helper thread (`crate::helper`): the same bits as
    /// the serial pass (`ForceField::eval_head`, `finish_split`). False
    /// when there is no helper or too few pairs; the caller then evaluates
    /// alone.
    fn split_force_pass(&mut self, x: &[[f64; 2]]) -> bool {
        let m = self.pairs.len();
        if m < FORCE_SPLIT_MIN_PAIRS {
            return false;
        }
        // (the damped pairs of the step, sent before, are computed first on
        // the helper: the balance below counts them in)
        let bbox = self.bbox;
        let Some((helper, lane)) = ready_lane(
            &mut self.force_lane,
            &self.forces,
            &self.pairs,
            &self.consts,
            bbox,
            self.pattern,
        ) else {
            return false;
        };
        let Some(t) = lane.task() else {
            return false;
        };
        let split = m - ((m as f64 * self.force_share) as usize).min(m);
        t.from = split;
        t.work = ForceWork::Tail;
        t.x.clear();
        t.x.extend_from_slice(x);
        if !lane.send(helper) {
            return false;
        }
        // the head here, over the same pairs (the pattern cannot change
        // while the tail is out: both are this call's)
        let ff = &self.forces;
        ff.eval_head(
            &self.particles,
            &self.bbox,
            &self.pairs,
            &self.consts,
            x,
            split,
            &mut self.force,
        );
        let early = lane.is_back();
        let Some(t) = lane.wait(|| ForceTask::new(bbox)) else {
            // the helper has gone: the whole pass here
            return false;
        };
        ff.finish_split(&self.bbox, &self.pairs, x, split, &t.buf, &mut self.force);
        self.timing.force_helped += 1;
        // balance: the helper's share grows while its tail is back before
        // the head is done, and shrinks while the caller waits for it
        let step = if early {
            FORCE_SHARE_STEP
        } else {
            -FORCE_SHARE_STEP
        };
        self.force_share = (self.force_share + step).clamp(0.05, 0.95);
        true
    }

    /// The prepared subset's pass at `x` (`rhs_subset`) with the tail of its
    /// pairs on the helper thread, like [`Self::split_force_pass`]: every
    /// end zeroed and the head added here, the tail's pair vectors added
    /// after it in order (`ForceField::eval_subset_head`,
    /// `finish_subset`): the same bits as the serial partial pass. The
    /// helper gets only the positions the tail reads. False when there is
    /// no helper or too few pairs (the caller then evaluates alone).
    fn split_subset_pass(&mut self, x: &[[f64; 2]], sub: &mut Subset) -> bool {
        let m = sub.pairs.len();
        if m < SUBSET_SPLIT_MIN_PAIRS {
            return false;
        }
        // after late helpers, a rest ([`SUBSET_LATE_WAIT`]): only the time
        // changes, never the bits
        self.subset_gate.calls += 1;
        if self.subset_gate.calls < self.subset_gate.off_until {
            return false;
        }
        let bbox = self.bbox;
        let Some((helper, lane)) = ready_lane(
            &mut self.force_lane,
            &self.forces,
            &self.pairs,
            &self.consts,
            bbox,
            self.pattern,
        ) else {
            return false;
        };
        let Some(t) = lane.task() else {
            return false;
        };
        let head = m - ((m as f64 * self.subset_share) as usize).min(m - 1);
        t.work = ForceWork::Subset;
        t.sub.clear();
        t.sub.extend_from_slice(&sub.pairs[head..]);
        let (ff, pl) = (&self.forces, &self.pairs);
        let reads = sub
            .reads
            .get_or_insert_with(|| ff.subset_reads(pl, &sub.pairs));
        t.reads.clone_from(reads);
        t.xs.clear();
        t.xs.extend(reads.iter().map(|&i| x[i as usize]));
        t.x.resize(x.len(), [0.0; 2]);
        if !lane.send(helper) {
            return false;
        }
        ff.eval_subset_head(
            &self.bbox,
            pl,
            &self.consts,
            x,
            &mut self.force,
            &sub.pairs,
            head,
        );
        let early = lane.is_back();
        let waited = Instant::now();
        let back = lane.wait(|| ForceTask::new(bbox));
        self.subset_gate.after_wait(waited.elapsed());
        let Some(t) = back else {
            // the helper has gone: the tail here
            self.forces.eval_subset_head(
                &self.bbox,
                &self.pairs,
                &self.consts,
                x,
                &mut self.force,
                &sub.pairs,
                m,
            );
            return true;
        };
        let tail = &sub.pairs[head..];
        self.forces
            .finish_subset(&self.pairs, tail, &t.buf, &mut self.force);
        self.timing.subset_helped += 1;
        let step = if early {
            FORCE_SHARE_STEP
        } else {
            -FORCE_SHARE_STEP
        };
        self.subset_share = (self.subset_share + step).clamp(0.05, 0.95);
        true
    }

    /// The Jacobian blocks of the pairs `only` at `x` (overdamped: no
    /// velocities) into `self.blocks`, the second half evaluated on the
    /// helper thread: each block is the same function of the same positions
    /// wherever it is evaluated, so the same bits. `only` is `self.jac_kept`
    /// (`from_kept`) or the pair list's short-range pairs. False when there
    /// is no helper or too few pairs (the caller then evaluates alone).
    fn split_blocks(&mut self, x: &[[f64; 2]], psd: bool, from_kept: bool) -> bool {
        let only: &[u32] = match (from_kept, &self.jac_kept) {
            (true, Some(k)) => k,
            (true, None) => return false,
            (false, _) => &self.pairs.short,
        };
        let m = only.len();
        if m < BLOCKS_SPLIT_MIN_PAIRS {
            return false;
        }
        let bbox = self.bbox;
        let Some((helper, lane)) = ready_lane(
            &mut self.force_lane,
            &self.forces,
            &self.pairs,
            &self.consts,
            bbox,
            self.pattern,
        ) else {
            return false;
        };
        let Some(t) = lane.task() else {
            return false;
        };
        if t.particles.is_none() {
            t.particles = Some(self.particles.clone());
        }
        t.work = ForceWork::Blocks { psd };
        let head = m / 2;
        t.sub.clear();
        t.sub.extend_from_slice(&only[head..]);
        t.x.clear();
        t.x.extend_from_slice(x);
        if !lane.send(helper) {
            return false;
        }
        let (ff, p, pl) = (&self.forces, &self.particles, &self.pairs);
        self.blocks.resize(pl.pairs.len(), PairBlocks::default());
        for &k in &only[..head] {
            let k = k as usize;
            self.blocks[k] = ff.pair_block(p, &bbox, pl, x, None, psd, k);
        }
        match lane.wait(|| ForceTask::new(bbox)) {
            Some(t) => {
                for (&k, b) in only[head..].iter().zip(&t.blocks) {
                    self.blocks[k as usize] = *b;
                }
                self.timing.blocks_helped += 1;
            }
            // the helper has gone: the rest here
            None => {
                for &k in &only[head..] {
                    let k = k as usize;
                    self.blocks[k] = ff.pair_block(p, &bbox, pl, x, None, psd, k);
                }
            }
        }
        true
    }

    /// The damped pairs prepared on the helper, if they are out, waited for
    /// and moved into the damping cache (whose check then decides whether
    /// they are used).
    fn collect_damp_job(&mut self) {
        let Some(lane) = &mut self.damp_lane else {
            return;
        };
        if !lane.is_out() {
            return;
        }
        let bbox = self.bbox;
        if let Some(t) = lane.wait(|| DampTask::new(bbox)) {
            let c = &mut self.damp_cache;
            std::mem::swap(&mut c.x, &mut t.x);
            std::mem::swap(&mut c.pairs, &mut t.pairs);
            c.pattern = self.damp_lane_pattern;
            c.tau = t.tau;
            self.timing.damp_helped += 1;
        }
    }
}

/// The helper thread, if there is one for the pair list `pl`
/// (`helper::available`), and the system's force lane with its task at home
/// and brought up to date for the pairs of `pattern` (their list and
/// constants copied when the pattern changed), the force field and the box;
/// `None` without a helper or while the task is out.
fn ready_lane<'a>(
    lane: &'a mut Option<Lane<ForceTask>>,
    ff: &Arc<ForceField>,
    pl: &PairList,
    consts: &[PairConst],
    bbox: SimBox,
    pattern: u64,
) -> Option<(&'static crate::helper::Helper, &'a mut Lane<ForceTask>)> {
    let helper = crate::helper::available(pl.len())?;
    let lane = lane.get_or_insert_with(|| Lane::new(ForceTask::new(bbox)));
    let t = lane.task()?;
    if t.pattern != pattern {
        t.pl.clone_from(pl);
        t.consts.clear();
        t.consts.extend_from_slice(consts);
        t.pattern = pattern;
    }
    if !Arc::ptr_eq(&t.ff, ff) {
        t.ff = Arc::clone(ff);
    }
    t.bbox = bbox;
    Some((helper, lane))
}

/// The damped pairs at positions `x` ([`damped_pairs_with`]), prepared on
/// the helper thread.
struct DampTask {
    consts: Arc<Vec<DampConst>>,
    bbox: SimBox,
    laws: (Option<Contact>, Option<Lubrication>),
    tau: f64,
    x: Vec<f64>,
    pairs: Vec<DampedPair>,
}

impl DampTask {
    fn new(bbox: SimBox) -> Self {
        DampTask {
            consts: Arc::new(Vec::new()),
            bbox,
            laws: (None, None),
            tau: f64::NAN,
            x: Vec::new(),
            pairs: Vec::new(),
        }
    }
}

impl Task for DampTask {
    fn run(&mut self) {
        damped_pairs_with(
            &self.consts,
            &self.bbox,
            as_points(&self.x),
            self.tau,
            self.laws,
            &mut self.pairs,
        );
    }
}

/// Pairs from which the conservative force pass is split with the helper
/// thread (below, the hand-over costs more than half a pass).
pub const FORCE_SPLIT_MIN_PAIRS: usize = 1024;

/// Pairs from which a partial pass (`rhs_subset`) is split with the helper
/// thread.
pub const SUBSET_SPLIT_MIN_PAIRS: usize = 256;

/// A wait for the helper's tail of a partial pass longer than this is late:
/// the tail itself takes microseconds, so the helper was not running (a busy
/// host). After [`SUBSET_LATE_STRIKES`] late waits in a row the partial
/// passes are done alone for the next [`SUBSET_REST_CALLS`] calls. Measured
/// (docs/DESIGN.md §17, "Stop 31"): with two CPU hogs on the two cores, one
/// run to 10 µs took 19.8 s with every partial pass split against 4.3 s for
/// the build before the split.
pub const SUBSET_LATE_WAIT: Duration = Duration::from_micros(200);
pub const SUBSET_LATE_STRIKES: u32 = 2;
pub const SUBSET_REST_CALLS: u64 = 2000;

/// The count of late waits and the rest they call for (`split_subset_pass`).
#[derive(Clone, Copy, Debug, Default)]
struct LateGate {
    calls: u64,
    late: u32,
    off_until: u64,
}

impl LateGate {
    fn after_wait(&mut self, waited: Duration) {
        if waited <= SUBSET_LATE_WAIT {
            self.late = 0;
            return;
        }
        self.late += 1;
        if self.late >= SUBSET_LATE_STRIKES {
            self.late = 0;
            self.off_until = self.calls + SUBSET_REST_CALLS;
        }
    }
}

/// Pairs from which a Jacobian evaluation is split with the helper thread.
pub const BLOCKS_SPLIT_MIN_PAIRS: usize = 512;

/// The helper's first share of the pairs of a split force pass, and the
/// step by which it follows the balance (`split_force_pass`). The share only
/// moves work between the threads: the forces are the same bits at any.
pub const FORCE_SHARE_START: f64 = 0.3;
pub const FORCE_SHARE_STEP: f64 = 0.01;

/// What a [`ForceTask`] computes.
#[derive(Clone, Copy, Debug, PartialEq)]
enum ForceWork {
    /// The pair vectors of the pairs from `from` on.
    Tail,
    /// The pair vectors of the pairs `sub` (the tail of a split partial
    /// pass), from positions of which only those at `reads` (`xs`, in that
    /// order) are sent each pass.
    Subset,
    /// The Jacobian blocks of the pairs `sub` at `x` (the tail of a split
    /// Jacobian evaluation), the positive semi-definite part when `psd`.
    Blocks { psd: bool },
}

/// The tail of a split conservative force pass, partial pass or Jacobian
/// evaluation ([`ForceWork`]), on the helper thread: its own copies of the
/// pair list and constants (refreshed when the pattern changes) and of the
/// positions (every pass).
struct ForceTask {
    ff: Arc<ForceField>,
    bbox: SimBox,
    pl: PairList,
    consts: Vec<PairConst>,
    pattern: u64,
    work: ForceWork,
    from: usize,
    x: Vec<[f64; 2]>,
    buf: Vec<[f64; 2]>,
    sub: Vec<u32>,
    reads: Vec<u32>,
    xs: Vec<[f64; 2]>,
    /// The system's particles (for the Jacobian blocks), copied once.
    particles: Option<Particles>,
    blocks: Vec<PairBlocks>,
}

impl ForceTask {
    fn new(bbox: SimBox) -> Self {
        ForceTask {
            ff: Arc::new(ForceField::default()),
            bbox,
            pl: PairList::default(),
            consts: Vec::new(),
            pattern: u64::MAX,
            work: ForceWork::Tail,
            from: 0,
            x: Vec::new(),
            buf: Vec::new(),
            sub: Vec::new(),
            reads: Vec::new(),
            xs: Vec::new(),
            particles: None,
            blocks: Vec::new(),
        }
    }
}

impl Task for ForceTask {
    fn run(&mut self) {
        match self.work {
            ForceWork::Tail => {}
            ForceWork::Subset => {
                for (&i, p) in self.reads.iter().zip(&self.xs) {
                    self.x[i as usize] = *p;
                }
                self.ff.subset_values(
                    &self.bbox,
                    &self.pl,
                    &self.consts,
                    &self.x,
                    &self.sub,
                    &mut self.buf,
                );
                return;
            }
            ForceWork::Blocks { psd } => {
                let Some(p) = &self.particles else {
                    return;
                };
                self.blocks.clear();
                self.blocks.extend(self.sub.iter().map(|&k| {
                    self.ff
                        .pair_block(p, &self.bbox, &self.pl, &self.x, None, psd, k as usize)
                }));
                return;
            }
        }
        self.ff.tail_values(
            &self.bbox,
            &self.pl,
            &self.consts,
            &self.x,
            self.from,
            &mut self.buf,
        );
    }
}

impl OdeSystem for ParticleSystem {
    fn dim(&self) -> usize {
        Self::dim_for(self.model, self.n())
    }

    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let start = Instant::now();
        let n = self.n();
        self.total_force(y);
        match self.model {
            DynamicsModel::Inertial => {
                dy[..2 * n].copy_from_slice(&y[2 * n..]);
                let a = &mut dy[2 * n..];
                for ((a, f), inv) in as_points_mut(a)
                    .iter_mut()
                    .zip(&self.force)
                    .zip(&self.inv_mass)
                {
                    *a = [f[0] * inv, f[1] * inv];
                }
            }
            DynamicsModel::Overdamped => {
                for ((d, f), inv) in as_points_mut(&mut dy[..2 * n])
                    .iter_mut()
                    .zip(&self.force)
                    .zip(&self.inv_zeta)
                {
                    *d = [f[0] * inv, f[1] * inv];
                }
                if let Some(drift) = &self.drift {
                    for (d, b) in dy[..2 * n].iter_mut().zip(drift.forcing()) {
                        *d += b;
                    }
                }
                if let Some(res) = &mut self.resistance {
                    res.apply(
                        &self.bbox,
                        &self.pairs,
                        &self.consts,
                        as_points(&y[..2 * n]),
                        &self.particles.zeta,
                        as_points_mut(&mut dy[..2 * n]),
                    );
                }
            }
        }
        self.timing.rhs += start.elapsed();
    }

    fn begin_interval(&mut self, t0: f64, t1: f64) -> bool {
        self.interval = Some(t1 - t0);
        self.drift.as_mut().is_some_and(|d| d.set_interval(t0, t1))
    }

    fn lists_hold(&self, y: &[f64]) -> bool {
        self.list_guard
            .as_ref()
            .is_none_or(|g| g.holds(as_points(&y[..2 * self.n()])))
    }

    /// The overdamped model only, without a far field: the particles of
    /// `comps` and every pair incident to one of them.
    fn prepare_subset(&mut self, comps: &[usize]) -> bool {
        if self.model != DynamicsModel::Overdamped || self.forces.has_far_field() {
            self.subset = None;
            return false;
        }
        let mut parts: Vec<u32> = comps.iter().map(|&q| (q / 2) as u32).collect();
        parts.dedup();
        let mut pairs: Vec<u32> = parts
            .iter()
            .flat_map(|&i| self.pairs.incident(i as usize).iter().map(|&e| e >> 1))
            .collect();
        pairs.sort_unstable();
        pairs.dedup();
        self.subset = Some(Subset {
            pattern: self.pattern,
            whole: comps.len() == 2 * parts.len(),
            parts,
            pairs,
            w_pairs: None,
            reads: None,
        });
        true
    }

    fn rhs_subset(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        let Some(sub) = self.subset.take() else {
            return self.rhs(t, y, dy);
        };
        if sub.pattern != self.pattern {
            return self.rhs(t, y, dy);
        }
        let start = Instant::now();
        let x = as_points(&y[..2 * self.n()]);
        for &i in &sub.parts {
            self.force[i as usize] = [0.0; 2];
        }
        let mut sub = sub;
        if !self.split_subset_pass(x, &mut sub) {
            self.forces.eval_subset(
                &self.bbox,
                &self.pairs,
                &self.consts,
                x,
                &mut self.force,
                &sub.pairs,
            );
        }
        let parts = &sub.parts;
        for &i in parts {
            self.velocity_into(i as usize, dy);
        }
        if self.resistance.is_some() {
            self.resist_subset(x, &sub, dy);
        }
        self.subset = Some(sub);
        self.timing.rhs += start.elapsed();
    }

    fn second_order(&self) -> Option<usize> {
        match self.model {
            DynamicsModel::Inertial => Some(2 * self.n()),
            DynamicsModel::Overdamped => None,
        }
    }

    fn conservative_accel(&mut self, x: &[f64], a: &mut [f64]) -> bool {
        let start = Instant::now();
        let n = self.n();
        self.force_pass(as_points(x), None);
        for ((a, f), inv) in as_points_mut(&mut a[..2 * n])
            .iter_mut()
            .zip(&self.force)
            .zip(&self.inv_mass)
        {
            *a = [f[0] * inv, f[1] * inv];
        }
        self.timing.rhs += start.elapsed();
        true
    }

    fn prepare_damp(&mut self, x: &[f64], tau: f64) {
        let laws = self.forces.damping_laws();
        if laws.0.is_none() && laws.1.is_none() {
            return;
        }
        let Some(helper) = crate::helper::available(self.pairs.len()) else {
            return;
        };
        self.collect_damp_job();
        self.refresh_damp_consts();
        let bbox = self.bbox;
        let lane = self
            .damp_lane
            .get_or_insert_with(|| Lane::new(DampTask::new(bbox)));
        let Some(t) = lane.task() else {
            return;
        };
        t.consts = Arc::clone(&self.damp_consts);
        t.bbox = bbox;
        t.laws = laws;
        t.tau = tau;
        t.x.clear();
        t.x.extend_from_slice(x);
        self.damp_lane_pattern = self.pattern;
        lane.send(helper);
    }

    fn damp(&mut self, x: &[f64], v: &mut [f64], tau: f64, reverse: bool) -> bool {
        let n = self.n();
        if self.drag_factor.0 != tau {
            let p = &self.particles;
            self.drag_factor.0 = tau;
            self.drag_factor.1.clear();
            self.drag_factor
                .1
                .extend((0..n).map(|i| (-p.zeta[i] * tau / p.mass[i]).exp()));
        }
        self.collect_damp_job();
        self.refresh_damp_consts();
        let c = &mut self.damp_cache;
        if c.pattern != self.pattern || c.tau != tau || c.x.as_slice() != x {
            c.pattern = self.pattern;
            c.tau = tau;
            c.x.clear();
            c.x.extend_from_slice(x);
            damped_pairs(
                &self.damp_consts,
                &self.bbox,
                as_points(x),
                tau,
                &self.forces,
                &mut c.pairs,
            );
        }
        let v = as_points_mut(v);
        let drag = |v: &mut [[f64; 2]]| {
            if self.forces.drag {
                for (vi, f) in v.iter_mut().zip(&self.drag_factor.1) {
                    vi[0] *= f;
                    vi[1] *= f;
                }
            }
        };
        if reverse {
            sweep(&self.damp_cache.pairs, v, true);
            drag(v);
        } else {
            drag(v);
            sweep(&self.damp_cache.pairs, v, false);
        }
        true
    }

    fn jacobian(&mut self, _t: f64, y: &[f64], kind: JacobianKind, jac: &mut Jacobian) -> bool {
        self.assemble_jacobian(y, kind, jac)
    }

    /// The prepared subset's particles when it holds both coordinates of
    /// each (`ParticleSystem::assemble_jacobian_subset`).
    fn jacobian_subset(
        &mut self,
        _t: f64,
        y: &[f64],
        kind: JacobianKind,
        jac: &mut Jacobian,
    ) -> bool {
        self.assemble_jacobian_subset(y, kind, jac)
    }

    fn error_scale(&self, scale: &mut [f64], relative: &mut [f64]) {
        let n = self.n();
        let r = self.particles.min_radius();
        for q in 0..2 * n {
            scale[q] = r;
            relative[q] = 0.0;
        }
        if self.model == DynamicsModel::Inertial {
            let v0 = self.velocity_scale();
            for q in 2 * n..4 * n {
                scale[q] = v0;
                relative[q] = 1.0;
            }
        }
    }
}
