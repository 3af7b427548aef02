//! The one run loop that ties geometry (neighbour rebuilds), dynamics (the
//! ODE), the solver and the noise together (rapier's pipeline idea): each
//! call to [`Simulation::step`] rebuilds the frozen pair list if the policy
//! asks, takes one accepted deterministic step, then adds the Brownian
//! increment of that step (Euler–Maruyama splitting, docs/DESIGN.md §4) —
//! or, with `brownian.coupling = "drift"`, leaves the increment to the
//! system's forcing, which the solver sets for each attempt.
//! Observers and outputs sit outside (`run/`, `output/`; the studies are the
//! `capfilm-studies` crate).

use crate::dynamics::ParticleSystem;
use crate::error::{Error, Result};
use crate::forces::brownian::{Brownian, K_B};
use crate::helper::Lane;
use crate::neighbors::rebuild::Rebuilder;
use crate::output::checkpoint::{CheckpointMeta, StepSizeStats};
use crate::scene::{DynamicsModel, NoiseCoupling, Resolved};
use crate::setup::{build_solver, build_system, initial_state, screening, ModelChoices};
use crate::solvers::noise::{DriftForcing, NoiseSource, NoiseState, Variates};
use crate::solvers::{Solver, StepInfo, StepStats};
use std::time::{Duration, Instant};

/// Wall time spent in each part of the loop.
#[derive(Clone, Copy, Debug, Default)]
pub struct Timers {
    pub rebuild: Duration,
    pub step: Duration,
    pub noise: Duration,
    /// Steps whose Brownian variates were drawn on the helper thread.
    pub noise_helped: u64,
}

/// Brownian forcing: source and per-component amplitudes.
pub struct Noise {
    pub source: NoiseSource,
    /// Amplitude per particle (velocity kick in the inertial model, position
    /// kick in the overdamped one).
    pub brownian: Brownian,
    dw: Vec<f64>,
    /// The variates drawn ahead on the helper thread, once it is used.
    lane: Option<Lane<Variates>>,
}

/// A running simulation: state, system, solver, neighbours and noise.
///
/// The fields are private: read them through the accessors ([`t`](Self::t),
/// [`y`](Self::y), [`system`](Self::system), [`rebuilder`](Self::rebuilder),
/// ...); the few mutators ([`y_mut`](Self::y_mut),
/// [`system_mut`](Self::system_mut), [`rebuilder_mut`](Self::rebuilder_mut),
/// [`disable_noise`](Self::disable_noise), [`set_solver`](Self::set_solver),
/// ...) are for tests and studies that set up a state or a variant by hand.
pub struct Simulation {
    resolved: Resolved,
    sys: ParticleSystem,
    choices: ModelChoices,
    solver: Box<dyn Solver>,
    rebuilder: Rebuilder,
    noise: Option<Noise>,
    t: f64,
    y: Vec<f64>,
    steps: u64,
    step_sizes: StepSizeStats,
    timers: Timers,
    /// State before the current step (restored when a step fails).
    y_prev: Vec<f64>,
}

impl Simulation {
    /// Set up a resolved scene at t = 0.
    pub fn new(r: &Resolved) -> Result<Self> {
        let y = initial_state(r)?;
        Self::with_state(r, 0.0, y)
    }

    /// Set up a resolved scene at a given state (resume, studies).
    pub fn with_state(r: &Resolved, t: f64, y: Vec<f64>) -> Result<Self> {
        let (mut sys, choices) = build_system(r)?;
        let solver = build_solver(r)?;
        let s = &r.scene;
        let r_min = sys.particles.min_radius();
        let mut rebuilder = Rebuilder::new(
            s.neighbors.rebuild,
            s.neighbors.displacement_fraction * r_min,
            s.neighbors.skin_fraction * r_min,
            screening(r),
            sys.forces.pair_ranges(&sys.particles),
        );
        if s.solver.method == crate::scene::Method::Multirate {
            rebuilder.short_trigger = crate::solvers::multirate::SHORT_TRIGGER;
        }
        let noise = if s.brownian.enabled {
            let kt = K_B * s.liquid.temperature_k;
            let p = &sys.particles;
            let brownian = match s.dynamics.model {
                DynamicsModel::Inertial => Brownian::inertial(kt, &p.zeta, &p.mass),
                DynamicsModel::Overdamped => Brownian::overdamped(kt, &p.zeta),
            };
            match s.brownian.coupling.for_method(s.solver.method) {
                NoiseCoupling::Split | NoiseCoupling::Auto => {
                    let source = if s.brownian.replayable {
                        NoiseSource::path(s.seed, s.output.t_end_s, 2 * r.n)
                    } else {
                        NoiseSource::stream(s.seed)
                    };
                    Some(Noise {
                        source,
                        brownian,
                        dw: vec![0.0; 2 * r.n],
                        lane: None,
                    })
                }
                NoiseCoupling::Drift => {
                    let replayable = s.brownian.replayable.then_some(s.output.t_end_s);
                    sys.drift = Some(DriftForcing::new(s.seed, brownian.amplitude, replayable));
                    None
                }
            }
        } else {
            None
        };
        if y.len() != ParticleSystem::dim_for(s.dynamics.model, r.n) {
            return Err(Error::Input(format!(
                "state has {} values but the scene needs {}",
                y.len(),
                ParticleSystem::dim_for(s.dynamics.model, r.n)
            )));
        }
        Ok(Simulation {
            resolved: r.clone(),
            sys,
            choices,
            solver,
            rebuilder,
            noise,
            t,
            y,
            steps: 0,
            step_sizes: StepSizeStats::default(),
            timers: Timers::default(),
            y_prev: Vec::new(),
        })
    }

    pub fn n(&self) -> usize {
        self.resolved.n
    }

    /// The resolved scene the simulation was set up from.
    pub fn resolved(&self) -> &Resolved {
        &self.resolved
    }

    /// The model choices `setup` made for the scene.
    pub fn choices(&self) -> &ModelChoices {
        &self.choices
    }

    /// The particle system (particles, box, force field, pair lists).
    pub fn system(&self) -> &ParticleSystem {
        &self.sys
    }

    /// The particle system, to evaluate forces and Jacobians (which update
    /// its buffers and timings) or to switch a force off in a test.
    pub fn system_mut(&mut self) -> &mut ParticleSystem {
        &mut self.sys
    }

    /// The solver (name, statistics, last step, saved state).
    pub fn solver(&self) -> &dyn Solver {
        self.solver.as_ref()
    }

    /// The solver, e.g. to invalidate its caches after changing the state.
    pub fn solver_mut(&mut self) -> &mut dyn Solver {
        self.solver.as_mut()
    }

    /// The solver and the system together, for solver calls that take the
    /// system (dense output, event location).
    pub fn solver_and_system_mut(&mut self) -> (&mut dyn Solver, &mut ParticleSystem) {
        (self.solver.as_mut(), &mut self.sys)
    }

    /// Replace the solver `setup` built (a variant the scene cannot name).
    pub fn set_solver(&mut self, solver: Box<dyn Solver>) {
        self.solver = solver;
    }

    /// The neighbour-list rebuild policy and its counters.
    pub fn rebuilder(&self) -> &Rebuilder {
        &self.rebuilder
    }

    /// The rebuild policy, to change its thresholds.
    pub fn rebuilder_mut(&mut self) -> &mut Rebuilder {
        &mut self.rebuilder
    }

    /// The Brownian forcing, if the scene has it.
    pub fn noise(&self) -> Option<&Noise> {
        self.noise.as_ref()
    }

    /// Run without the Brownian forcing (deterministic studies and tests).
    pub fn disable_noise(&mut self) {
        self.noise = None;
        self.sys.drift = None;
    }

    /// The checkpointed state of the Brownian forcing, either coupling.
    pub fn noise_state(&self) -> Option<NoiseState> {
        match (&self.noise, &self.sys.drift) {
            (Some(noise), _) => Some(noise.source.state()),
            (None, Some(drift)) => Some(drift.state()),
            (None, None) => None,
        }
    }

    /// Current time (s).
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Current state vector (positions, then velocities in the inertial
    /// model).
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// The state vector, to set up a state by hand (the caller invalidates
    /// the solver's caches if a step was taken already).
    pub fn y_mut(&mut self) -> &mut [f64] {
        &mut self.y
    }

    /// Accepted steps so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Statistics of the accepted step sizes.
    pub fn step_sizes(&self) -> &StepSizeStats {
        &self.step_sizes
    }

    /// Wall time spent in each part of the loop so far.
    pub fn timers(&self) -> Timers {
        self.timers
    }

    /// Continue from a checkpoint: counters, noise state, fresh neighbour
    /// lists, then the solver state (in that order, so that the resumed run
    /// continues exactly as the uninterrupted one).
    pub(crate) fn restore(&mut self, meta: &CheckpointMeta) -> Result<()> {
        self.steps = meta.steps;
        self.step_sizes = meta.step_sizes.clone();
        let mismatch = || {
            Error::Input(
                "checkpoint: its noise state does not belong to the run's brownian.coupling (the scene and the checkpoint disagree)".into(),
            )
        };
        match (&mut self.noise, &mut self.sys.drift, &meta.noise) {
            (Some(noise), _, Some(state)) => {
                noise.source = NoiseSource::from_state(state).ok_or_else(mismatch)?;
            }
            (_, Some(drift), Some(state)) => {
                drift.restore(state).then_some(()).ok_or_else(mismatch)?;
            }
            // no noise saved or none to restore (as before the drift coupling)
            _ => {}
        }
        self.rebuild()?;
        self.solver.restore(&meta.solver);
        self.rebuilder.builds = meta.rebuilds;
        Ok(())
    }

    /// Current positions.
    pub fn positions(&self) -> &[[f64; 2]] {
        self.sys.positions(&self.y)
    }

    /// Rebuild both neighbour lists now (also used before checkpoints, so a
    /// resumed run starts from the same lists as the uninterrupted one).
    pub fn rebuild(&mut self) -> Result<()> {
        self.rebuilder.reset();
        self.rebuild_lists(false)
    }

    /// Rebuild the neighbour lists the policy finds stale (what `step` does
    /// first); studies call it to inspect the lists a step will use.
    pub fn rebuild_if_stale(&mut self) -> Result<()> {
        let x = crate::system::as_points(&self.y[..2 * self.n()]);
        if self.rebuilder.needs_rebuild(x) {
            self.rebuild_lists(true)?;
        }
        Ok(())
    }

    /// Rebuild the stale neighbour lists; `keep`: keep the Jacobian pattern
    /// when it still covers the pairs (a fresh one after `rebuild`, so that
    /// a resumed run continues exactly as the uninterrupted one).
    fn rebuild_lists(&mut self, keep: bool) -> Result<()> {
        let t0 = Instant::now();
        let x = crate::system::as_points(&self.y[..2 * self.n()]);
        let pl = self
            .rebuilder
            .build(x, &self.sys.particles, &self.sys.bbox)?;
        self.sys.update_pairs(pl, keep);
        self.rebuilder.update_guard(
            &mut self.sys.list_guard,
            &self.sys.particles,
            &self.sys.bbox,
        );
        if keep {
            // new pairs: drop f, J and the numeric factorisation; a linear
            // solver sees from `Jacobian::pattern` whether its symbolic
            // analysis still applies (and reuses its ordering if not)
            self.solver.invalidate();
        } else {
            // a fresh start (checkpoints, resume): drop symbolic analyses
            // and orderings too
            self.solver.invalidate_pattern();
        }
        self.timers.rebuild += t0.elapsed();
        Ok(())
    }

    /// One accepted step, never past `t_stop`, with rebuild and noise.
    pub fn step(&mut self, t_stop: f64) -> Result<StepInfo> {
        let x = crate::system::as_points(&self.y[..2 * self.n()]);
        if self.rebuilder.needs_rebuild(x) {
            self.rebuild_lists(true)?;
        }
        let t0 = self.t;
        // the step's Brownian variates are drawn beside it on the helper
        // thread when there is one (crate::helper; the same variates)
        let pairs = self.sys.pairs.len();
        let ahead = self.noise.as_mut().is_some_and(|noise| {
            let (Some(helper), len) = (crate::helper::available(pairs), noise.dw.len()) else {
                return false;
            };
            let lane = noise
                .lane
                .get_or_insert_with(|| Lane::new(Variates::default()));
            noise.source.draw_ahead(lane, helper, len)
        });
        self.y_prev.clear();
        self.y_prev.extend_from_slice(&self.y);
        let start = Instant::now();
        let result = self
            .solver
            .step(&mut self.sys, &mut self.t, &mut self.y, t_stop);
        self.timers.step += start.elapsed();
        let info = match result.and_then(|info| self.check_speed(t0, info)) {
            Ok(info) => info,
            Err(e) => {
                // the last good state stays the state of the run
                self.t = t0;
                self.y.copy_from_slice(&self.y_prev);
                self.solver.invalidate();
                return Err(e);
            }
        };
        if let Some(noise) = &mut self.noise {
            let start = Instant::now();
            let n = self.resolved.n;
            match (ahead, &mut noise.lane) {
                (true, Some(lane)) => {
                    if noise
                        .source
                        .increments_ahead(lane, t0, info.h, &mut noise.dw)
                    {
                        self.timers.noise_helped += 1;
                    }
                }
                _ => noise.source.increments(t0, info.h, &mut noise.dw),
            }
            let (off, velocities) = match self.sys.model {
                DynamicsModel::Inertial => (2 * n, true),
                DynamicsModel::Overdamped => (0, false),
            };
            let amp = &noise.brownian.amplitude;
            if !velocities && self.sys.resistance.is_some() {
                // the kick through the lubrication resistance at the step's
                // start (Itô: Z⁻¹ of x_n)
                for q in 0..2 * n {
                    noise.dw[q] *= amp[q / 2];
                }
                self.sys.resist(&self.y_prev, &mut noise.dw);
                for q in 0..2 * n {
                    self.y[q] += noise.dw[q];
                }
            } else {
                for q in 0..2 * n {
                    self.y[off + q] += amp[q / 2] * noise.dw[q];
                }
            }
            if velocities {
                self.solver.invalidate_velocities();
            } else {
                self.solver.invalidate();
            }
            self.timers.noise += start.elapsed();
        }
        self.steps += 1;
        self.step_sizes.push(info.h);
        Ok(info)
    }

    /// Divergence guard: no particle may move faster than
    /// `solver.max_speed_m_s` over the step just taken.
    /// With the drift-coupled noise the step's Brownian displacement
    /// amplitude · ΔW is left out, as the split kick is added after this
    /// check: over a sliver step before an output time it is ~sqrt(h), a
    /// "speed" without bound.
    fn check_speed(&mut self, t0: f64, info: StepInfo) -> Result<StepInfo> {
        let max_speed = self.resolved.scene.solver.max_speed_m_s;
        let lim = max_speed * info.h;
        let lim2 = lim * lim;
        let n = self.n();
        // the drift-coupled kick, through the lubrication resistance where
        // there is one (its displacement is Z⁻¹ D amplitude · ΔW)
        let resisted = match (&self.sys.drift, self.sys.resistance.is_some()) {
            (Some(d), true) => {
                let mut k: Vec<f64> = (0..2 * n).map(|q| d.kick(q)).collect();
                self.sys.resist(&self.y_prev, &mut k);
                Some(k)
            }
            _ => None,
        };
        let kick = |q: usize| match &resisted {
            Some(k) => k[q],
            None => self.sys.drift.as_ref().map_or(0.0, |d| d.kick(q)),
        };
        for i in 0..n {
            let dx = self.y[2 * i] - self.y_prev[2 * i] - kick(2 * i);
            let dy = self.y[2 * i + 1] - self.y_prev[2 * i + 1] - kick(2 * i + 1);
            let d2 = dx * dx + dy * dy;
            if d2 > lim2 {
                let distance = d2.sqrt();
                return Err(Error::Diverged {
                    method: self.solver.name(),
                    t: t0,
                    h: info.h,
                    particle: i,
                    distance,
                    speed: distance / info.h,
                    max_speed,
                });
            }
        }
        Ok(info)
    }

    /// Step until `t == t_target`.
    pub fn advance_to(&mut self, t_target: f64) -> Result<()> {
        while self.t < t_target {
            self.step(t_target)?;
        }
        Ok(())
    }

    pub fn stats(&self) -> StepStats {
        self.solver.stats()
    }

    /// Describe component `q` of the state (particle and kind) and the
    /// forces acting on that particle at the current state, for fault
    /// messages.
    pub fn describe_component(&mut self, q: usize) -> String {
        let n = self.n();
        let (kind, rest) = if q < 2 * n {
            ("position", q)
        } else {
            ("velocity", q - 2 * n)
        };
        let i = (rest / 2).min(n.saturating_sub(1));
        let breakdown = self.sys.force_breakdown(&self.y, i);
        let parts: Vec<String> = breakdown
            .iter()
            .map(|(name, f)| format!("{name} {f:.3e} N"))
            .collect();
        format!(
            "particle {i} ({kind} {}); forces on it at the last good state: {}",
            if rest % 2 == 0 { "x" } else { "y" },
            parts.join(", ")
        )
    }
}

#[cfg(test)]
mod tests {
    use crate::scene::paper_scheme_with;

    /// `steps` steps of scene `r` in a pool of `threads`: the final state's
    /// bits and what `counts` reads of the simulation at the end.
    fn run_in_pool<const K: usize>(
        r: &crate::scene::Resolved,
        threads: usize,
        steps: usize,
        counts: impl Fn(&super::Simulation) -> [u64; K] + Send + Sync,
    ) -> (Vec<u64>, [u64; K]) {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let mut sim = super::Simulation::new(r).unwrap();
            for _ in 0..steps {
                sim.step(1.0).unwrap();
            }
            let bits = sim.y().iter().map(|v| v.to_bits()).collect();
            (bits, counts(&sim))
        })
    }

    /// The paper's scheme with noise over `steps` steps in a pool of
    /// `threads`: final state bits, and the variates, damping preparations
    /// and force-pass tails done on the helper thread.
    fn verlet_run(threads: usize, steps: usize) -> (Vec<u64>, [u64; 3]) {
        let sets = paper_scheme_with(&["solver.dt_s=1e-10".into()]);
        let r = crate::init::clustered::paper_scene(500, &sets).unwrap();
        run_in_pool(&r, threads, steps, |sim| {
            let t = sim.system().timing;
            [sim.timers().noise_helped, t.damp_helped, t.force_helped]
        })
    }

    /// The default method (multirate) over `steps` macro steps from the
    /// embedded default scene's random start in a pool of `threads`: final
    /// state bits, the partial passes of the inner steps, the full passes
    /// and the Jacobian evaluations whose tails ran on the helper thread,
    /// and the partial f-evaluations.
    fn multirate_run(threads: usize, steps: usize) -> (Vec<u64>, [u64; 4]) {
        let sets = ["particles.count=2000".to_string()];
        let r =
            crate::scene::Scene::from_toml_with_sets(crate::scene::DEFAULT_SCENE, "default", &sets)
                .and_then(|s| s.resolve())
                .unwrap();
        run_in_pool(&r, threads, steps, |sim| {
            let t = sim.system().timing;
            let partial = sim
                .solver()
                .details()
                .iter()
                .find(|(k, _)| *k == "partial_f_evals")
                .map_or(0, |(_, v)| *v as u64);
            [t.subset_helped, t.force_helped, t.blocks_helped, partial]
        })
    }

    #[test]
    fn multirate_partial_passes_on_the_helper_give_the_same_bits() {
        let (one, helped1) = multirate_run(1, 12);
        let (two, helped2) = crate::helper::foreground_only(|| multirate_run(2, 12));
        assert_eq!(helped1[..3], [0, 0, 0]);
        // the inner steps ran (partial f-evaluations), and their passes
        // were split (all of them on a quiet machine; fewer when late
        // helpers make them rest, `dynamics::SUBSET_LATE_WAIT`)
        assert_eq!(helped1[3], helped2[3]);
        assert!(helped2[3] > 0, "no inner steps in 12 macro steps");
        assert!(helped2[0] > 0, "{helped2:?}");
        // the macro steps' Jacobians (at least one a macro step) were split
        assert!(helped2[2] >= 12, "{helped2:?}");
        assert!(one == two, "1 and 2 threads differ");
    }

    #[test]
    fn helper_thread_gives_the_same_bits() {
        let (one, helped1) = verlet_run(1, 300);
        // no other test's background task (an output's analysis) may
        // hold the helper meanwhile
        let (two, helped2) = crate::helper::foreground_only(|| verlet_run(2, 300));
        assert_eq!(helped1, [0, 0, 0]);
        // every step's variates, closing damped pairs and force-pass tail on
        // the helper (the force passes after rebuilds too: at least 300)
        assert_eq!(helped2[..2], [300, 300]);
        assert!(helped2[2] >= 300, "{helped2:?}");
        assert!(one == two, "1 and 2 threads differ");
    }
}
