//! The per-step floor of the paper's scheme: three plain loops over
//! prepared arrays on the paper scene's own pairs, the least work one
//! velocity-Verlet step with the pairwise damping split and Brownian kicks
//! has to do (issue 16, part 3). `benches/floor.rs` is the named criterion
//! benchmark; `capfilm study performance` (and `--lammps`) times the same
//! loops in the same run as the scheme's step and prints "paper step /
//! floor".
//!
//! The configuration is the one the scaling part and the benches use: the
//! paper scene at N particles in a partially aggregated configuration
//! (`performance_config::clustered_state`, seed 1), with the pair list the
//! code builds for it (screened Delaunay edges for the capillary force plus
//! the short-range pairs within the skin). The arrays are copied out once
//! (structure of arrays, per-pair constants precomputed); the loops are:
//!
//! 1. **forces**: the conservative pair forces over every pair of the list
//!    — capillary 1/L on the Delaunay edges, the contact spring and vdW on
//!    the short-range pairs — scattered into accelerations (F/m);
//! 2. **damping split**: the geometry of the damped pairs (normal,
//!    exp(−c τ/m_ij) − 1, one exponential per damped pair unless the rate
//!    repeats the previous pair's, τ = Δt/2),
//!    then the two half sweeps the symmetric split needs (reverse, forward)
//!    with the Stokes drag factor exp(−ζτ/m) applied before/after each;
//! 3. **noise and update**: 2N standard normal variates (rand_distr's
//!    ziggurat on a `Pcg64`, as `solvers::noise` draws them) as velocity
//!    kicks, with the kick–drift update v += a Δt, x += v Δt.
//!
//! The scheme draws 2N variates per step (one per velocity component), so
//! the floor draws 2N; the "4N" would be the count of a scheme with
//! separate position and velocity increments, which this one is not.

use super::performance_config::clustered_state;
use crate::error::{Error, Result};
use crate::forces::brownian::{Brownian, K_B};
use crate::neighbors::pairlist::{CAPILLARY, SHORT};
use crate::simulation::Simulation;
use crate::system::round_even;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use serde::Serialize;
use std::time::Instant;

/// N of the named floor (the paper scene's N).
pub const FLOOR_N: usize = 2000;

/// Prepared arrays of the floor loops.
pub struct Floor {
    pub n: usize,
    /// Pairs of the list, capillary edges, short-range pairs, damped-pair
    /// candidates (the short-range pairs).
    pub pairs: usize,
    pub capillary_pairs: usize,
    pub short_pairs: usize,
    side: f64,
    inv_side: f64,
    periodic: bool,
    dt: f64,
    x: Vec<f64>,
    y: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    ax: Vec<f64>,
    ay: Vec<f64>,
    inv_m: Vec<f64>,
    kick: Vec<f64>,
    drag: Vec<f64>,
    // pairs (structure of arrays)
    pi: Vec<u32>,
    pj: Vec<u32>,
    cap: Vec<f64>,
    short: Vec<bool>,
    rsum: Vec<f64>,
    vdw: Vec<f64>,
    spring: f64,
    vdw_min: f64,
    vdw_cut: f64,
    // damped-pair candidates and the damped pairs of the current positions
    di: Vec<u32>,
    dj: Vec<u32>,
    drsum: Vec<f64>,
    dreach2: Vec<f64>,
    ddash: Vec<f64>,
    dlub: Vec<f64>,
    drange: Vec<f64>,
    dai: Vec<f64>,
    daj: Vec<f64>,
    lub_min: f64,
    lub_on: bool,
    lub_through: bool,
    damped: Vec<(u32, u32, [f64; 2], f64, f64, f64)>,
    rng: Pcg64,
    x0: (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>),
}

/// Median wall time of each loop and of the three together, µs.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FloorTiming {
    pub n: usize,
    pub pairs: usize,
    pub capillary_pairs: usize,
    pub short_pairs: usize,
    pub damped_pairs: usize,
    pub iterations: usize,
    pub forces_us: f64,
    pub damping_us: f64,
    pub noise_us: f64,
    pub total_us: f64,
}

impl Floor {
    /// The floor arrays of the paper scene at `n` particles (clustered,
    /// seed 1) with the scene overrides `sets`.
    pub fn paper(n: usize, sets: &[String]) -> Result<Self> {
        let (r, y) = clustered_state(n, 1, sets)?;
        let mut sim = Simulation::with_state(&r, 0.0, y)?;
        sim.rebuild()?;
        Self::from_sim(&sim)
    }

    /// The floor arrays of a simulation's current state and pair list
    /// (inertial model).
    pub fn from_sim(sim: &Simulation) -> Result<Self> {
        let sys = &sim.sys;
        let n = sim.n();
        if sim.y.len() != 4 * n {
            return Err(Error::Input(
                "the floor needs the inertial model (dynamics.model = \"inertial\")".into(),
            ));
        }
        let p = &sys.particles;
        let ff = &sys.forces;
        let dt = sim.resolved.scene.solver.dt_s;
        let tau = 0.5 * dt;
        let pos = &sim.y[..2 * n];
        let vel = &sim.y[2 * n..];
        let x: Vec<f64> = (0..n).map(|i| pos[2 * i]).collect();
        let yy: Vec<f64> = (0..n).map(|i| pos[2 * i + 1]).collect();
        let vx: Vec<f64> = (0..n).map(|i| vel[2 * i]).collect();
        let vy: Vec<f64> = (0..n).map(|i| vel[2 * i + 1]).collect();
        let kt = K_B * sim.resolved.scene.liquid.temperature_k;
        let amp = Brownian::inertial(kt, &p.zeta, &p.mass).amplitude;
        let sqrt_dt = dt.sqrt();
        let pl = &sys.pairs;
        let mut f = Floor {
            n,
            pairs: pl.len(),
            capillary_pairs: pl.count(CAPILLARY),
            short_pairs: pl.count(SHORT),
            side: sys.bbox.side,
            inv_side: 1.0 / sys.bbox.side,
            periodic: sys.bbox.is_periodic(),
            dt,
            inv_m: p.mass.iter().map(|m| 1.0 / m).collect(),
            kick: amp.iter().map(|a| a * sqrt_dt).collect(),
            drag: (0..n)
                .map(|i| {
                    if ff.drag {
                        (-p.zeta[i] * tau / p.mass[i]).exp()
                    } else {
                        1.0
                    }
                })
                .collect(),
            ax: vec![0.0; n],
            ay: vec![0.0; n],
            pi: Vec::with_capacity(pl.len()),
            pj: Vec::with_capacity(pl.len()),
            cap: Vec::with_capacity(pl.len()),
            short: Vec::with_capacity(pl.len()),
            rsum: Vec::with_capacity(pl.len()),
            vdw: Vec::with_capacity(pl.len()),
            spring: ff.contact.map_or(0.0, |c| c.spring),
            vdw_min: ff.vdw.map_or(0.0, |v| v.min_gap),
            vdw_cut: ff.vdw.map_or(f64::NEG_INFINITY, |v| v.cutoff_gap),
            di: Vec::new(),
            dj: Vec::new(),
            drsum: Vec::new(),
            dreach2: Vec::new(),
            ddash: Vec::new(),
            dlub: Vec::new(),
            drange: Vec::new(),
            dai: Vec::new(),
            daj: Vec::new(),
            lub_min: ff.lubrication.map_or(0.0, |l| l.min_gap),
            lub_on: ff.lubrication.is_some(),
            lub_through: ff.lubrication.is_some_and(|l| l.through_contact),
            damped: Vec::with_capacity(pl.short.len()),
            rng: Pcg64::seed_from_u64(sim.resolved.scene.seed),
            x0: (x.clone(), yy.clone(), vx.clone(), vy.clone()),
            x,
            y: yy,
            vx,
            vy,
        };
        for (k, &[i, j]) in pl.pairs.iter().enumerate() {
            let flags = pl.flags[k];
            let (iu, ju) = (i as usize, j as usize);
            let (ri, rj) = (p.radius[iu], p.radius[ju]);
            let r_red = ri * rj / (ri + rj);
            f.pi.push(i);
            f.pj.push(j);
            f.cap.push(match &ff.capillary {
                Some(c) if flags & CAPILLARY != 0 => c.prefactor(iu, ju),
                _ => 0.0,
            });
            f.short.push(flags & SHORT != 0);
            f.rsum.push(ri + rj);
            f.vdw.push(ff.vdw.map_or(0.0, |v| v.prefactor(r_red)));
        }
        for d in ff.damping_consts(p, pl) {
            f.di.push(d.i);
            f.dj.push(d.j);
            f.drsum.push(d.rsum);
            f.dreach2.push(d.reach2);
            f.ddash.push(d.dash_rate);
            f.dlub.push(d.lub_rate);
            f.drange.push(d.range);
            f.dai.push(d.ai);
            f.daj.push(d.aj);
        }
        Ok(f)
    }

    #[inline(always)]
    fn delta(&self, i: usize, j: usize) -> (f64, f64) {
        let mut dx = self.x[j] - self.x[i];
        let mut dy = self.y[j] - self.y[i];
        if self.periodic {
            dx -= self.side * round_even(dx * self.inv_side);
            dy -= self.side * round_even(dy * self.inv_side);
        }
        (dx, dy)
    }

    /// Loop 1: conservative pair forces into accelerations.
    pub fn forces(&mut self) {
        self.ax.iter_mut().for_each(|a| *a = 0.0);
        self.ay.iter_mut().for_each(|a| *a = 0.0);
        for k in 0..self.pi.len() {
            let (i, j) = (self.pi[k] as usize, self.pj[k] as usize);
            let (dx, dy) = self.delta(i, j);
            let l2 = dx * dx + dy * dy;
            let inv_l = 1.0 / l2.sqrt();
            let l = l2 * inv_l;
            let mut s = self.cap[k] * inv_l;
            if self.short[k] {
                let gap = l - self.rsum[k];
                if gap < 0.0 {
                    s += self.spring * gap;
                }
                if gap < self.vdw_cut {
                    let d = gap.max(self.vdw_min);
                    s += self.vdw[k] / (d * d);
                }
            }
            let (fx, fy) = (s * dx * inv_l, s * dy * inv_l);
            self.ax[i] += fx;
            self.ay[i] += fy;
            self.ax[j] -= fx;
            self.ay[j] -= fy;
        }
        for i in 0..self.n {
            self.ax[i] *= self.inv_m[i];
            self.ay[i] *= self.inv_m[i];
        }
    }

    /// Loop 2: the damping split of one step (geometry once, two half sweeps).
    pub fn damping(&mut self) {
        let tau = 0.5 * self.dt;
        self.damped.clear();
        // one exponential per distinct rate in a row (mono-disperse contacts
        // share one), as the scheme does
        let mut memo = (f64::NAN, 0.0);
        for k in 0..self.di.len() {
            let (i, j) = (self.di[k] as usize, self.dj[k] as usize);
            let (dx, dy) = self.delta(i, j);
            let l2 = dx * dx + dy * dy;
            if l2 >= self.dreach2[k] || l2 == 0.0 {
                continue;
            }
            let l = l2.sqrt();
            let gap = l - self.drsum[k];
            let mut rate = if gap < 0.0 { self.ddash[k] } else { 0.0 };
            if self.lub_on && gap < self.drange[k] && (gap > 0.0 || self.lub_through) {
                rate += self.dlub[k] / gap.max(self.lub_min);
            }
            if rate == 0.0 {
                continue;
            }
            if memo.0 != rate {
                memo = (rate, (-rate * tau).exp() - 1.0);
            }
            let g = memo.1;
            let inv_l = 1.0 / l;
            self.damped.push((
                self.di[k],
                self.dj[k],
                [dx * inv_l, dy * inv_l],
                g,
                self.dai[k],
                self.daj[k],
            ));
        }
        // reverse half sweep ending the step, then drag
        for k in (0..self.damped.len()).rev() {
            self.apply(k);
        }
        self.apply_drag();
        // drag, then the forward half sweep starting the next step
        self.apply_drag();
        for k in 0..self.damped.len() {
            self.apply(k);
        }
    }

    #[inline(always)]
    fn apply(&mut self, k: usize) {
        let (i, j, n, g, ai, aj) = self.damped[k];
        let (i, j) = (i as usize, j as usize);
        let w = (self.vx[j] - self.vx[i]) * n[0] + (self.vy[j] - self.vy[i]) * n[1];
        let dw = w * g;
        self.vx[i] -= dw * ai * n[0];
        self.vy[i] -= dw * ai * n[1];
        self.vx[j] += dw * aj * n[0];
        self.vy[j] += dw * aj * n[1];
    }

    fn apply_drag(&mut self) {
        for i in 0..self.n {
            self.vx[i] *= self.drag[i];
            self.vy[i] *= self.drag[i];
        }
    }

    /// Loop 3: 2N normal variates as velocity kicks, with the kick–drift update.
    pub fn noise(&mut self) {
        let h = self.dt;
        for i in 0..self.n {
            let zx: f64 = StandardNormal.sample(&mut self.rng);
            let zy: f64 = StandardNormal.sample(&mut self.rng);
            self.vx[i] += self.ax[i] * h + self.kick[i] * zx;
            self.vy[i] += self.ay[i] * h + self.kick[i] * zy;
            self.x[i] += self.vx[i] * h;
            self.y[i] += self.vy[i] * h;
        }
    }

    /// One floor step: the three loops.
    pub fn step(&mut self) {
        self.forces();
        self.damping();
        self.noise();
    }

    /// Back to the prepared state (positions and velocities of set-up).
    pub fn reset(&mut self) {
        self.x.clone_from(&self.x0.0);
        self.y.clone_from(&self.x0.1);
        self.vx.clone_from(&self.x0.2);
        self.vy.clone_from(&self.x0.3);
    }

    /// Damped pairs at the current positions (after a `damping` call).
    pub fn damped_pairs(&self) -> usize {
        self.damped.len()
    }

    /// A checksum of the state (keeps the loops from being optimised away
    /// and lets tests compare runs).
    pub fn checksum(&self) -> f64 {
        self.x.iter().chain(&self.y).sum::<f64>() + self.vx.iter().chain(&self.vy).sum::<f64>()
    }

    /// Time the three loops: `repeats` × `iters` floor steps (each repeat
    /// from the prepared state), medians of the per-step times.
    pub fn time(&mut self, iters: usize, repeats: usize) -> FloorTiming {
        let iters = iters.max(1);
        let (mut tf, mut td, mut tn) = (Vec::new(), Vec::new(), Vec::new());
        for _ in 0..repeats.max(1) {
            self.reset();
            let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
            for _ in 0..iters {
                let t0 = Instant::now();
                self.forces();
                let t1 = Instant::now();
                self.damping();
                let t2 = Instant::now();
                self.noise();
                let t3 = Instant::now();
                a += (t1 - t0).as_secs_f64();
                b += (t2 - t1).as_secs_f64();
                c += (t3 - t2).as_secs_f64();
            }
            let k = 1e6 / iters as f64;
            tf.push(a * k);
            td.push(b * k);
            tn.push(c * k);
        }
        std::hint::black_box(self.checksum());
        let (f, d, n) = (
            super::ensemble::median(&mut tf),
            super::ensemble::median(&mut td),
            super::ensemble::median(&mut tn),
        );
        FloorTiming {
            n: self.n,
            pairs: self.pairs,
            capillary_pairs: self.capillary_pairs,
            short_pairs: self.short_pairs,
            damped_pairs: self.damped.len(),
            iterations: iters,
            forces_us: f,
            damping_us: d,
            noise_us: n,
            total_us: f + d + n,
        }
    }
}
