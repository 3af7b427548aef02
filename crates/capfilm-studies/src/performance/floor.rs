//! The per-step floor of the paper's scheme: plain loops over prepared
//! arrays on the paper scene's own pairs, the least work one velocity-Verlet
//! step with the pairwise damping split, Brownian kicks and the default
//! line-of-sight screening has to do (issue 16, part 3; docs/DESIGN.md §16).
//! `benches/floor.rs` is the named criterion benchmark; `capfilm study
//! performance` (and `--lammps`) times the same loops in the same run as the
//! scheme's step and prints "paper step / floor".
//!
//! The configuration is the one the scaling part and the benches use: the
//! paper scene at N particles in a partially aggregated configuration
//! (`performance_config::clustered_state`, seed 1), with the pair list the
//! code builds for it (Delaunay edges for the capillary force, screened by
//! the scene's `capillary.screening` — by default `"line-of-sight"`, with
//! each edge's candidate occluders — plus the short-range pairs within the
//! skin). The arrays are copied out once (per-pair constants precomputed,
//! the occluder lists concatenated); the loops are:
//!
//! 1. **forces**: the conservative pair forces over every pair of the list
//!    — capillary 1/L on the Delaunay edges times the line-of-sight weight
//!    w_ij = Π_k (1 − b_k) over the pair's candidate occluders (one plain
//!    inner loop per capillary pair, no early exit; w = 1 without
//!    candidates or under another screening), the contact spring and vdW
//!    on the short-range pairs — scattered into accelerations (F/m);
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
//!
//! What the floor leaves out is bookkeeping the physics does not need at
//! every step: building the occluder lists (once per triangulation, like
//! the pair list itself), the neighbour-rebuild check and the rebuilds,
//! state copies.

use capfilm::error::{Error, Result};
use capfilm::forces::brownian::{Brownian, K_B};
use capfilm::forces::{Pair, PairLaw};
use capfilm::init::clustered::clustered_state;
use capfilm::neighbors::line_of_sight::blocked;
use capfilm::neighbors::pairlist::{CAPILLARY, SHORT};
use capfilm::simulation::Simulation;
use capfilm::system::round_even;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use serde::Serialize;
use std::time::Instant;

/// N of the named floor (the paper scene's N).
pub const FLOOR_N: usize = 2000;

/// One pair of the list: indices and per-pair constants.
#[derive(Clone, Copy, Debug)]
struct FPair {
    i: u32,
    j: u32,
    /// 2πγ Q_i Q_j on capillary edges, else 0.
    cap: f64,
    /// R_i + R_j; −∞ for a pair that is not short-range (gap +∞: no spring, no vdW).
    rsum: f64,
    /// A R_ij / 6.
    vdw: f64,
    /// The pair's candidate occluders `occ[o0..o1]` (line-of-sight screening;
    /// empty otherwise).
    o0: u32,
    o1: u32,
}

/// One damped-pair candidate (a short-range pair): constants of the split.
#[derive(Clone, Copy, Debug)]
struct FDamp {
    i: u32,
    j: u32,
    rsum: f64,
    reach2: f64,
    dash: f64,
    lub: f64,
    range: f64,
    ai: f64,
    aj: f64,
}

/// One damped pair at the current positions.
#[derive(Clone, Copy, Debug)]
struct FDamped {
    i: u32,
    j: u32,
    n: [f64; 2],
    g: f64,
    ai: f64,
    aj: f64,
}

/// Prepared arrays of the floor loops.
pub struct Floor {
    pub n: usize,
    /// Pairs of the list, capillary edges, short-range pairs.
    pub pairs: usize,
    pub capillary_pairs: usize,
    pub short_pairs: usize,
    side: f64,
    inv_side: f64,
    periodic: bool,
    dt: f64,
    x: Vec<[f64; 2]>,
    v: Vec<[f64; 2]>,
    a: Vec<[f64; 2]>,
    inv_m: Vec<f64>,
    kick: Vec<f64>,
    drag: Vec<f64>,
    pl: Vec<FPair>,
    /// Candidate occluders of the capillary pairs, concatenated (`FPair::o0..o1`).
    occ: Vec<u32>,
    /// Contact-line radii Q_k (the occluder radii and band half-widths).
    q: Vec<f64>,
    /// Capillary pairs with at least one candidate occluder, and candidates in all.
    pub los_pairs: usize,
    pub occluders: usize,
    spring: f64,
    vdw_min: f64,
    vdw_cut: f64,
    dc: Vec<FDamp>,
    lub_min: f64,
    lub_on: bool,
    lub_through: bool,
    damped: Vec<FDamped>,
    rng: Pcg64,
    x0: (Vec<[f64; 2]>, Vec<[f64; 2]>),
}

/// Median wall time of each loop and of the three together, µs.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FloorTiming {
    pub n: usize,
    pub pairs: usize,
    pub capillary_pairs: usize,
    pub short_pairs: usize,
    pub damped_pairs: usize,
    /// Capillary pairs with candidate occluders, and the candidates in all.
    pub los_pairs: usize,
    pub occluders: usize,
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
        let sys = sim.system();
        let n = sim.n();
        if sim.y().len() != 4 * n {
            return Err(Error::Input(
                "the floor needs the inertial model (dynamics.model = \"inertial\")".into(),
            ));
        }
        let p = &sys.particles;
        let ff = &sys.forces;
        let dt = sim.resolved().scene.solver.dt_s;
        let tau = 0.5 * dt;
        let x: Vec<[f64; 2]> = capfilm::system::as_points(&sim.y()[..2 * n]).to_vec();
        let v: Vec<[f64; 2]> = capfilm::system::as_points(&sim.y()[2 * n..]).to_vec();
        let kt = K_B * sim.resolved().scene.liquid.temperature_k;
        let amp = Brownian::inertial(kt, &p.zeta, &p.mass).amplitude;
        let sqrt_dt = dt.sqrt();
        let pl = &sys.pairs;
        // line-of-sight screening: each capillary pair's occluder list, as
        // the scheme's force loop reads it (`ForceField::los`)
        let los = match (&pl.occluders, &ff.capillary) {
            (Some(o), Some(c)) => Some((o, c.charge.clone())),
            _ => None,
        };
        let mut occ = Vec::new();
        let pairs: Vec<FPair> = pl
            .pairs
            .iter()
            .zip(&pl.flags)
            .enumerate()
            .map(|(k, (&[i, j], &flags))| {
                let (iu, ju) = (i as usize, j as usize);
                let (ri, rj) = (p.radius[iu], p.radius[ju]);
                let o0 = occ.len() as u32;
                if let (Some((o, _)), true) = (&los, flags & CAPILLARY != 0) {
                    occ.extend_from_slice(o.of(k));
                }
                FPair {
                    o0,
                    o1: occ.len() as u32,
                    i,
                    j,
                    cap: match &ff.capillary {
                        Some(c) if flags & CAPILLARY != 0 => c.prefactor(iu, ju),
                        _ => 0.0,
                    },
                    rsum: if flags & SHORT != 0 {
                        ri + rj
                    } else {
                        f64::NEG_INFINITY
                    },
                    vdw: ff.vdw.map_or(0.0, |w| w.consts(&Pair::of(p, iu, ju))),
                }
            })
            .collect();
        let dc = ff
            .damping_consts(p, pl)
            .into_iter()
            .map(|d| FDamp {
                i: d.i,
                j: d.j,
                rsum: d.rsum,
                reach2: d.reach2,
                dash: d.dash,
                lub: d.lub.prefactor,
                range: d.lub.range,
                ai: d.ai,
                aj: d.aj,
            })
            .collect::<Vec<_>>();
        Ok(Floor {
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
            a: vec![[0.0; 2]; n],
            los_pairs: pairs.iter().filter(|f| f.o1 > f.o0).count(),
            occluders: occ.len(),
            occ,
            q: los.map(|(_, q)| q).unwrap_or_default(),
            pl: pairs,
            spring: ff.contact.map_or(0.0, |c| c.spring),
            vdw_min: ff.vdw.map_or(0.0, |w| w.min_gap),
            vdw_cut: ff.vdw.map_or(f64::NEG_INFINITY, |w| w.cutoff_gap),
            damped: Vec::with_capacity(dc.len()),
            dc,
            lub_min: ff.lubrication.map_or(0.0, |l| l.min_gap),
            lub_on: ff.lubrication.is_some(),
            lub_through: ff.lubrication.is_some_and(|l| l.through_contact),
            rng: Pcg64::seed_from_u64(sim.resolved().scene.seed),
            x0: (x.clone(), v.clone()),
            x,
            v,
        })
    }

    /// Loop 1: conservative pair forces into accelerations, the capillary
    /// term times the line-of-sight weight of the pair's occluder list.
    pub fn forces(&mut self) {
        let (side, inv, per) = (self.side, self.inv_side, self.periodic);
        let (spring, vdw_min, vdw_cut) = (self.spring, self.vdw_min, self.vdw_cut);
        let (x, a, q, occ) = (&self.x, &mut self.a, &self.q, &self.occ);
        a.iter_mut().for_each(|f| *f = [0.0; 2]);
        for p in &self.pl {
            let (i, j) = (p.i as usize, p.j as usize);
            let r = delta(side, inv, per, x[i], x[j]);
            let l2 = r[0] * r[0] + r[1] * r[1];
            let inv_l = 1.0 / l2.sqrt();
            let l = l2 * inv_l;
            let mut w = 1.0;
            if p.o1 > p.o0 {
                // the weight w_ij = Π_k (1 − b_k) over the candidates
                // (docs/DESIGN.md §14), the pair's unit vector t = r/L
                let t = [r[0] * inv_l, r[1] * inv_l];
                let (qi, qj) = (q[i], q[j]);
                let h = qi.min(qj);
                for &o in &occ[p.o0 as usize..p.o1 as usize] {
                    let o = o as usize;
                    let d = delta(side, inv, per, x[i], x[o]);
                    let al = d[0] * t[0] + d[1] * t[1];
                    let c = d[0] * t[1] - d[1] * t[0];
                    w *= 1.0 - blocked(al, c, q[o], h, qi, qj, l);
                }
            }
            let mut s = w * p.cap * inv_l;
            let gap = l - p.rsum;
            if gap < 0.0 {
                s += spring * gap;
            }
            if gap < vdw_cut {
                let d = gap.max(vdw_min);
                s += p.vdw / (d * d);
            }
            let f = [s * r[0] * inv_l, s * r[1] * inv_l];
            a[i] = [a[i][0] + f[0], a[i][1] + f[1]];
            a[j] = [a[j][0] - f[0], a[j][1] - f[1]];
        }
        for (f, im) in a.iter_mut().zip(&self.inv_m) {
            *f = [f[0] * im, f[1] * im];
        }
    }

    /// Loop 2: the damping split of one step (geometry once, two half sweeps).
    pub fn damping(&mut self) {
        let tau = 0.5 * self.dt;
        let (side, inv, per) = (self.side, self.inv_side, self.periodic);
        let (lub_on, lub_min, through) = (self.lub_on, self.lub_min, self.lub_through);
        let x = &self.x;
        self.damped.clear();
        // one exponential per distinct rate in a row (mono-disperse contacts
        // share one), as the scheme does
        let mut memo = (f64::NAN, 0.0);
        for d in &self.dc {
            let r = delta(side, inv, per, x[d.i as usize], x[d.j as usize]);
            let l2 = r[0] * r[0] + r[1] * r[1];
            if l2 >= d.reach2 || l2 == 0.0 {
                continue;
            }
            let l = l2.sqrt();
            let gap = l - d.rsum;
            let mut rate = if gap < 0.0 { d.dash } else { 0.0 };
            if lub_on && gap < d.range && (gap > 0.0 || through) {
                rate += d.lub / gap.max(lub_min);
            }
            if rate == 0.0 {
                continue;
            }
            if memo.0 != rate {
                memo = (rate, (-rate * tau).exp() - 1.0);
            }
            let inv_l = 1.0 / l;
            self.damped.push(FDamped {
                i: d.i,
                j: d.j,
                n: [r[0] * inv_l, r[1] * inv_l],
                g: memo.1,
                ai: d.ai,
                aj: d.aj,
            });
        }
        let v = &mut self.v;
        // reverse half sweep ending the step, drag; drag, forward half sweep
        // starting the next step
        self.damped.iter().rev().for_each(|d| apply(v, d));
        drag(v, &self.drag);
        drag(v, &self.drag);
        self.damped.iter().for_each(|d| apply(v, d));
    }

    /// Loop 3: 2N normal variates as velocity kicks, with the kick–drift update.
    pub fn noise(&mut self) {
        let h = self.dt;
        let rng = &mut self.rng;
        for (((x, v), a), k) in self
            .x
            .iter_mut()
            .zip(&mut self.v)
            .zip(&self.a)
            .zip(&self.kick)
        {
            let zx: f64 = StandardNormal.sample(rng);
            let zy: f64 = StandardNormal.sample(rng);
            *v = [v[0] + a[0] * h + k * zx, v[1] + a[1] * h + k * zy];
            *x = [x[0] + v[0] * h, x[1] + v[1] * h];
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
        self.v.clone_from(&self.x0.1);
    }

    /// Accelerations of the last `forces` call (particle order).
    pub fn accelerations(&self) -> &[[f64; 2]] {
        &self.a
    }

    /// Damped pairs at the current positions (after a `damping` call).
    pub fn damped_pairs(&self) -> usize {
        self.damped.len()
    }

    /// A checksum of the state (keeps the loops from being optimised away
    /// and lets tests compare runs).
    pub fn checksum(&self) -> f64 {
        self.x
            .iter()
            .chain(&self.v)
            .map(|p| p[0] + p[1])
            .sum::<f64>()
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
            capfilm::ensemble::median(&mut tf),
            capfilm::ensemble::median(&mut td),
            capfilm::ensemble::median(&mut tn),
        );
        FloorTiming {
            n: self.n,
            pairs: self.pairs,
            capillary_pairs: self.capillary_pairs,
            short_pairs: self.short_pairs,
            damped_pairs: self.damped.len(),
            los_pairs: self.los_pairs,
            occluders: self.occluders,
            iterations: iters,
            forces_us: f,
            damping_us: d,
            noise_us: n,
            total_us: f + d + n,
        }
    }
}

/// Minimum-image vector from `a` to `b`, as the force kernel computes it.
#[inline(always)]
fn delta(side: f64, inv: f64, periodic: bool, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let mut dx = b[0] - a[0];
    let mut dy = b[1] - a[1];
    if periodic {
        dx -= side * round_even(dx * inv);
        dy -= side * round_even(dy * inv);
    }
    [dx, dy]
}

/// The exact flow of one damped pair's normal relative velocity over τ.
#[inline(always)]
fn apply(v: &mut [[f64; 2]], d: &FDamped) {
    let (i, j) = (d.i as usize, d.j as usize);
    let (vi, vj) = (v[i], v[j]);
    let w = (vj[0] - vi[0]) * d.n[0] + (vj[1] - vi[1]) * d.n[1];
    let dw = w * d.g;
    v[i] = [vi[0] - dw * d.ai * d.n[0], vi[1] - dw * d.ai * d.n[1]];
    v[j] = [vj[0] + dw * d.aj * d.n[0], vj[1] + dw * d.aj * d.n[1]];
}

fn drag(v: &mut [[f64; 2]], f: &[f64]) {
    for (vi, f) in v.iter_mut().zip(f) {
        *vi = [vi[0] * f, vi[1] * f];
    }
}
