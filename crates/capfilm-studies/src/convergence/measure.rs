//! What `capfilm study convergence` measures (no files written): the
//! configurations of every sweep and [`measure`], which runs them all.

use crate::convergence::deterministic::{
    adaptive_methods, adaptive_sweep, fixed_levels, fixed_methods, fixed_sweep, inertial_problem,
    k1_problem, overdamped_problem, rtol_grid, run_point, Problem, Sweep,
};
use crate::convergence::limits::{
    MULTIRATE_ORDER, N_FIT_ADAPTIVE, N_FIT_FIXED, N_FIT_STRONG, REFERENCE_RTOL,
};
use crate::convergence::multirate::MrResults;
use crate::convergence::sde::{equipartition, msd_free, strong_sweep, Equipartition, Msd, Strong};
use crate::StudyOptions;
use capfilm::error::Result;
use capfilm::scene::Method;
use std::time::Instant;

/// Everything the study measured.
#[derive(Clone, Debug)]
pub struct Results {
    pub quick: bool,
    pub problems: Vec<Problem>,
    /// |L_ref − our dop853 at rtol 1e-13| / L_ref for each problem.
    pub reference_checks: Vec<f64>,
    pub fixed: Vec<Sweep>,
    /// The adaptive sweeps: every method of `adaptive_methods` on every
    /// problem, then the multirate scheme on the overdamped ones (it refuses
    /// second-order systems), appended so the earlier rows keep their places.
    pub adaptive: Vec<Sweep>,
    /// The multirate scheme and ROS34PW2 on a many-particle problem where it refines.
    pub multirate: MrResults,
    pub strong: Vec<Strong>,
    pub msd: Vec<Msd>,
    pub equipartition: Vec<Equipartition>,
    /// Disjoint windows of each free-diffusion MSD run.
    pub msd_windows: usize,
    pub timings: Vec<(&'static str, f64)>,
}

/// One strong-order configuration.
#[derive(Clone, Debug)]
pub struct StrongConfig {
    pub inertial: bool,
    pub method: Method,
    /// Levels k (h = T/2^k).
    pub levels: Vec<u32>,
    /// Reference level (16× finer than the finest level).
    pub reference: u32,
    pub paths: usize,
}

/// Strong-order configurations of the study.
pub fn strong_configs(quick: bool) -> Vec<StrongConfig> {
    let mut v = Vec::new();
    let od_methods: &[Method] = if quick {
        &[Method::Euler, Method::Heun]
    } else {
        &[Method::Euler, Method::Heun, Method::Rk4, Method::Dopri5]
    };
    for &m in od_methods {
        v.push(StrongConfig {
            inertial: false,
            method: m,
            levels: if quick {
                (4..=7).collect()
            } else {
                (3..=10).collect()
            },
            reference: if quick { 11 } else { 14 },
            paths: if quick { 20 } else { 40 },
        });
    }
    let in_methods: &[Method] = if quick {
        &[Method::Verlet]
    } else {
        &[Method::Verlet, Method::Rk4]
    };
    for &m in in_methods {
        v.push(StrongConfig {
            inertial: true,
            method: m,
            levels: if quick {
                (10..=12).collect()
            } else {
                (8..=13).collect()
            },
            reference: if quick { 16 } else { 17 },
            paths: if quick { 20 } else { 24 },
        });
    }
    v
}

/// Free-diffusion cases: (temperature K, viscosity Pa s, radius m).
pub fn msd_cases(quick: bool) -> Vec<(f64, f64, f64)> {
    let all = vec![
        (298.15, 1e-3, 100e-9),
        (2981.5, 1e-3, 100e-9),
        (298.15, 1e-1, 100e-9),
        (29.815, 1e-5, 80e-9),
        (298.15, 1e-3, 120e-9),
    ];
    if quick {
        all.into_iter().take(2).collect()
    } else {
        all
    }
}

/// Equipartition configurations: methods and h/τ values.
pub fn equipartition_configs(quick: bool) -> (Vec<Method>, Vec<f64>) {
    if quick {
        (vec![Method::Verlet, Method::VerletExplicit], vec![0.1, 0.4])
    } else {
        (
            vec![
                Method::Verlet,
                Method::VerletExplicit,
                Method::Euler,
                Method::Heun,
                Method::Rk4,
                Method::Dopri5,
            ],
            vec![0.05, 0.1, 0.2, 0.4, 0.8],
        )
    }
}

/// Measure everything (no files written).
pub fn measure(opts: &StudyOptions) -> Result<Results> {
    let quick = opts.quick;
    let sets = &opts.sets;
    let mut timings = Vec::new();
    let clock = Instant::now();
    let problems = vec![
        overdamped_problem(sets)?,
        k1_problem(sets)?,
        inertial_problem(sets)?,
    ];
    let mut reference_checks = Vec::new();
    for p in &problems {
        reference_checks.push(run_point(p, Method::Dop853, REFERENCE_RTOL)?.err / p.l_ref);
    }
    let mut fixed = Vec::new();
    for (pi, p) in problems.iter().enumerate() {
        let inertial = pi == 2;
        for (m, order) in fixed_methods(inertial) {
            fixed.push(fixed_sweep(
                p,
                m,
                order,
                &fixed_levels(m, inertial, quick),
                N_FIT_FIXED,
            )?);
        }
    }
    timings.push(("fixed step", clock.elapsed().as_secs_f64()));
    let clock = Instant::now();
    let mut adaptive = Vec::new();
    for p in &problems {
        for (m, order) in adaptive_methods() {
            adaptive.push(adaptive_sweep(
                p,
                m,
                order,
                &rtol_grid(quick),
                N_FIT_ADAPTIVE,
            )?);
        }
    }
    for p in problems.iter().take(2) {
        adaptive.push(adaptive_sweep(
            p,
            Method::Multirate,
            MULTIRATE_ORDER,
            &rtol_grid(quick),
            N_FIT_ADAPTIVE,
        )?);
    }
    timings.push(("adaptive", clock.elapsed().as_secs_f64()));
    let clock = Instant::now();
    let multirate = crate::convergence::multirate::measure(quick, sets)?;
    timings.push(("multirate", clock.elapsed().as_secs_f64()));
    let clock = Instant::now();
    let strong = strong_configs(quick)
        .into_iter()
        .map(|c| {
            strong_sweep(
                c.inertial,
                c.method,
                &c.levels,
                c.reference,
                c.paths,
                N_FIT_STRONG,
                sets,
            )
        })
        .collect::<Result<Vec<_>>>()?;
    timings.push(("strong order", clock.elapsed().as_secs_f64()));
    let clock = Instant::now();
    let (n, windows) = if quick { (1000, 20) } else { (2000, 40) };
    let msd = msd_cases(quick)
        .into_iter()
        .enumerate()
        .map(|(k, (t, mu, r))| msd_free(n, t, mu, r, 1e-9, 10, windows, 7 + k as u64, sets))
        .collect::<Result<Vec<_>>>()?;
    timings.push(("free-diffusion MSD", clock.elapsed().as_secs_f64()));
    let clock = Instant::now();
    let (methods, xs) = equipartition_configs(quick);
    let mut eq = Vec::new();
    let n_eq = if quick { 1000 } else { 2000 };
    for (mi, &m) in methods.iter().enumerate() {
        for (xi, &x) in xs.iter().enumerate() {
            eq.push(equipartition(
                m,
                x,
                n_eq,
                20,
                100 + (10 * mi + xi) as u64,
                sets,
            )?);
        }
    }
    timings.push(("equipartition", clock.elapsed().as_secs_f64()));
    Ok(Results {
        quick,
        problems,
        reference_checks,
        fixed,
        adaptive,
        multirate,
        strong,
        msd,
        equipartition: eq,
        msd_windows: windows,
        timings,
    })
}
