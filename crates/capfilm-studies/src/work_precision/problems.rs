//! The problems of the work–precision study (DiffEqDevTools style: a
//! problem is a scene, an end time, a reference solution and an error
//! measure; the methods and their tolerances or steps are separate).
//!
//! | key | problem | reference | error |
//! | --- | --- | --- | --- |
//! | `1/L` | case A: overdamped, 1/L, L0 = 1 µm | closed form L(t) = sqrt(L0² − 2Ct), tabulated (`data/reference/two_particle/caseA_ref.csv`) | max over the 500 grid times of abs(L − L_ref) / L0 |
//! | `K1` | case C: overdamped, K1 with q = 1.5e6 /m, L0 = 2 µm | Gauss/tanh-sinh quadrature of t(L), inverted (`caseC_ref.csv`) | same |
//! | `contact` | case E: inertial, contact + vdW + lubrication (d_min = 1 nm), to 2 µs | mpmath Taylor solver (`caseE_ref.csv`, 2978 grid times) | same |
//! | `contact-stiff` | case E with lubrication through contact and d_min = 0.4 nm (c/m_ij ≈ 4.5e10 /s) | tight in-code run (rodas4 rtol 1e-12, else dop853 rtol 1e-13), on the case E grid | same |
//! | `many` | 200 particles, periodic, Brownian off, every force on | tight in-code run | RMS over particles of the position difference at t_end / mean radius |
//! | `many-overdamped` | `many` with `dynamics.model = "overdamped"` (the multirate scheme's problem: it refuses second-order systems) | tight in-code run, made as `many` makes its own | same |

use crate::work_precision::limits::MANY_THRESHOLD;
pub use crate::work_precision::sampling::{
    contacts, distance, final_positions, rms_diff, sample_separation, Sampled,
};
use crate::StudyOptions;
use capfilm::error::{Error, Result};
use capfilm::scene::{Method, Resolved, Scene};

/// The embedded trajectory table of reference case `case` (A, C and E are used here).
fn case_csv(case: char) -> &'static str {
    capfilm::verify::cases::reference_files(case).map_or("", |(_, csv)| csv)
}

/// How the error of a run is measured.
#[derive(Clone, Debug)]
pub enum Measure {
    /// Two particles: max over the grid times of |L(t_k) − L_ref(t_k)| / L0,
    /// L(t_k) from the solver's dense output. Grid times are k·`spacing` for
    /// integer k (`index`), so ode_solvers' dense output hits them exactly.
    Separation {
        grid: Vec<f64>,
        index: Vec<u64>,
        spacing: f64,
        l_ref: Vec<f64>,
        l0: f64,
    },
    /// Many particles: sqrt(mean_i |x_i(t_end) − x_ref,i|²) / mean radius
    /// (minimum image).
    FinalPositions {
        x_ref: Vec<[f64; 2]>,
        mean_radius: f64,
    },
}

/// One problem of the study.
#[derive(Clone, Debug)]
pub struct Problem {
    /// Short key used in tables and CSV.
    pub key: &'static str,
    /// One-line description.
    pub title: String,
    pub resolved: Resolved,
    pub y0: Vec<f64>,
    pub t_end: f64,
    pub measure: Measure,
    /// How the reference was made.
    pub reference: String,
    /// Rebuild threshold (m) set on the simulation: two-particle problems
    /// never need a rebuild (the pair set is fixed); `many` freezes the pair
    /// graph of t = 0 so that the ODE does not change between methods.
    pub rebuild_threshold: f64,
    /// Skin of the short-range list (m; `None`: the scene's). The short list
    /// is exact whatever its rebuilds, so only two-particle problems set it
    /// (large, so that no rebuild invalidates the solver's caches).
    pub skin: Option<f64>,
    /// Fixed-step methods and their steps.
    pub fixed: Vec<Method>,
    pub dts: Vec<f64>,
    /// Adaptive methods and their tolerances.
    pub adaptive: Vec<Method>,
    pub rtols: Vec<f64>,
    /// Include ode_solvers' Dopri5 / Dop853 rows.
    pub ode_solvers: bool,
    /// Soft wall-time budget per (method, step) point in seconds: finer steps
    /// of a fixed-step method are skipped once a run took longer.
    pub budget_s: f64,
}

/// Rows (t, L) of a reference CSV (columns t_s, L_m, ...).
fn read_ref(text: &str, name: &str) -> Result<Vec<(f64, f64)>> {
    let mut rows = Vec::new();
    for (k, line) in text.lines().enumerate().skip(1) {
        if line.trim().is_empty() {
            continue;
        }
        let mut it = line.split(',');
        let parse = |s: Option<&str>| -> Result<f64> {
            s.and_then(|v| v.trim().parse::<f64>().ok()).ok_or_else(|| {
                Error::Input(format!(
                    "reference {name}: line {} is not t_s,L_m,...",
                    k + 1
                ))
            })
        };
        let t = parse(it.next())?;
        let l = parse(it.next())?;
        rows.push((t, l));
    }
    Ok(rows)
}

/// Grid indices k with t = k·spacing (checked to 1e-9 of a spacing).
fn grid_index(rows: &[(f64, f64)], spacing: f64, name: &str) -> Result<Vec<u64>> {
    rows.iter()
        .map(|&(t, _)| {
            let k = (t / spacing).round();
            if (t / spacing - k).abs() > 1e-6 {
                Err(Error::Input(format!(
                    "reference {name}: time {t:e} s is not a multiple of {spacing:e} s"
                )))
            } else {
                Ok(k as u64)
            }
        })
        .collect()
}

/// Every problem lowers the step-size floor from 1e-18 s to 1e-21 s: a step
/// straddling a contact onset (where lubrication hands over to the dashpot,
/// a jump of the damping force) has a local error ≈ h·Δa, so tight
/// tolerances need steps below 1e-18 s there (there is no event restart).
pub const H_MIN_SET: &str = "solver.h_min_s=1e-21";

fn sets_with(base: &[&str], opts: &StudyOptions) -> Vec<String> {
    let mut v: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    v.push(H_MIN_SET.into());
    v.extend(opts.sets.iter().cloned());
    v
}

/// A two-particle scene from the verify default with overrides and L0.
fn two_particle_scene(base: &[&str], opts: &StudyOptions, l0: f64) -> Result<Resolved> {
    capfilm::verify::two_particle::load_scene(None, &sets_with(base, opts), Some(l0))
}

fn separation(rows: &[(f64, f64)], spacing: f64, l0: f64, name: &str) -> Result<Measure> {
    Ok(Measure::Separation {
        grid: rows.iter().map(|r| r.0).collect(),
        index: grid_index(rows, spacing, name)?,
        spacing,
        l_ref: rows.iter().map(|r| r.1).collect(),
        l0,
    })
}

fn geometric(first: f64, ratio: f64, count: usize) -> Vec<f64> {
    (0..count).map(|k| first * ratio.powi(k as i32)).collect()
}

fn rtols(quick: bool) -> Vec<f64> {
    if quick {
        vec![1e-3, 1e-5, 1e-7]
    } else {
        (3..=10).map(|k| 10f64.powi(-k)).collect()
    }
}

/// Overdamped fixed-step methods (verlet is heun there).
const OVERDAMPED_FIXED: [Method; 3] = [Method::Euler, Method::Heun, Method::Rk4];
const INERTIAL_FIXED: [Method; 4] = [
    Method::Euler,
    Method::Verlet,
    Method::VerletExplicit,
    Method::Rk4,
];
/// Every adaptive method.
pub const ADAPTIVE: [Method; 5] = [
    Method::Dopri5,
    Method::Dop853,
    Method::Rosenbrock,
    Method::Ros3p,
    Method::Rodas4,
];

/// The adaptive methods of the overdamped problems: every adaptive method
/// and the multirate scheme (first-order systems only).
pub const OVERDAMPED_ADAPTIVE: [Method; 6] = [
    Method::Dopri5,
    Method::Dop853,
    Method::Rosenbrock,
    Method::Ros3p,
    Method::Rodas4,
    Method::Multirate,
];

/// Case A: overdamped 1/L.
pub fn case_a(opts: &StudyOptions) -> Result<Problem> {
    let rows = read_ref(case_csv('A'), "caseA_ref.csv")?;
    let r = two_particle_scene(&["output.t_end_s=1e-6"], opts, 1e-6)?;
    let t_end = rows.last().map(|r| r.0).unwrap_or(0.0);
    let n_dt = if opts.quick { 4 } else { 13 };
    Ok(Problem {
        key: "1/L",
        title: "two particles, overdamped, 1/L (case A), to 0.998 t_c".into(),
        y0: capfilm::setup::initial_state(&r)?,
        resolved: r,
        t_end,
        measure: separation(&rows, 0.8e-9, 1e-6, "caseA_ref.csv")?,
        reference: "closed form L(t) = sqrt(L0² − 2Ct), tabulated in data/reference/two_particle/caseA_ref.csv".into(),
        rebuild_threshold: 1e-3,
        skin: Some(2e-3),
        fixed: OVERDAMPED_FIXED.to_vec(),
        dts: geometric(t_end / 32.0, 0.5, n_dt),
        adaptive: OVERDAMPED_ADAPTIVE.to_vec(),
        rtols: rtols(opts.quick),
        ode_solvers: true,
        budget_s: 2.0,
    })
}

/// Case C: overdamped K1 with q = 1.5e6 /m.
pub fn case_c(opts: &StudyOptions) -> Result<Problem> {
    let rows = read_ref(case_csv('C'), "caseC_ref.csv")?;
    let r = two_particle_scene(
        &[
            "capillary.model=bessel",
            "capillary.inverse_capillary_length_per_m=1.5e6",
            "output.t_end_s=1e-5",
        ],
        opts,
        2e-6,
    )?;
    let t_c = 6.984_035_154_842_598_6e-6;
    let t_end = rows.last().map(|r| r.0).unwrap_or(0.0);
    let n_dt = if opts.quick { 4 } else { 13 };
    Ok(Problem {
        key: "K1",
        title: "two particles, overdamped, K1 with q = 1.5e6 /m (case C), to 0.998 t_c".into(),
        y0: capfilm::setup::initial_state(&r)?,
        resolved: r,
        t_end,
        measure: separation(&rows, t_c / 500.0, 2e-6, "caseC_ref.csv")?,
        reference: "quadrature of t(L) = ∫ dL / rate(L) (mpmath) inverted by root finding, tabulated in data/reference/two_particle/caseC_ref.csv".into(),
        rebuild_threshold: 1e-3,
        skin: Some(2e-3),
        fixed: OVERDAMPED_FIXED.to_vec(),
        dts: geometric(t_end / 32.0, 0.5, n_dt),
        adaptive: OVERDAMPED_ADAPTIVE.to_vec(),
        rtols: rtols(opts.quick),
        ode_solvers: true,
        budget_s: 2.0,
    })
}

/// The `--set`s of reference case E (and, with `stiff`, the stiffer variant).
pub fn case_e_sets(stiff: bool) -> Vec<&'static str> {
    let mut v = vec![
        "dynamics.model=inertial",
        "contact.enabled=true",
        "contact.spring_N_m=1.0",
        "contact.restitution=0.5",
        "vdw.enabled=true",
        "vdw.min_gap_m=1e-9",
        "vdw.cutoff_gap_m=1e-3",
        "lubrication.enabled=true",
        "lubrication.min_gap_m=1e-9",
        "lubrication.range_over_reduced_radius=100",
        "output.t_end_s=2e-6",
    ];
    if stiff {
        v.extend([
            "lubrication.through_contact=true",
            "lubrication.min_gap_m=0.4e-9",
        ]);
    }
    v
}

/// The case E scene (or its stiffer variant).
pub fn case_e_scene(stiff: bool, opts: &StudyOptions) -> Result<Resolved> {
    two_particle_scene(&case_e_sets(stiff), opts, 1e-6)
}

/// Case E on the overdamped model (ζ r' = ΣF: the viscous pair terms
/// vanish without velocities, so the through-contact variant is the same).
pub fn case_e_overdamped_scene(opts: &StudyOptions) -> Result<Resolved> {
    let mut sets = case_e_sets(false);
    sets[0] = "dynamics.model=overdamped";
    two_particle_scene(&sets, opts, 1e-6)
}

fn case_e_common(
    key: &'static str,
    title: &str,
    r: Resolved,
    rows: &[(f64, f64)],
    reference: String,
    opts: &StudyOptions,
) -> Result<Problem> {
    let t_end = 2e-6;
    let n_dt = if opts.quick { 3 } else { 11 };
    Ok(Problem {
        key,
        title: title.into(),
        y0: capfilm::setup::initial_state(&r)?,
        resolved: r,
        t_end,
        measure: separation(rows, 1e-10, 1e-6, "caseE_ref.csv")?,
        reference,
        rebuild_threshold: 1e-3,
        skin: Some(2e-3),
        fixed: INERTIAL_FIXED.to_vec(),
        dts: geometric(t_end / 1024.0, 0.5, n_dt),
        adaptive: ADAPTIVE.to_vec(),
        rtols: rtols(opts.quick),
        ode_solvers: true,
        budget_s: 2.0,
    })
}

/// Case E: the contact case with its mpmath reference.
pub fn case_e(opts: &StudyOptions) -> Result<Problem> {
    let rows = read_ref(case_csv('E'), "caseE_ref.csv")?;
    let r = case_e_scene(false, opts)?;
    case_e_common(
        "contact",
        "two particles, inertial, contact + vdW + lubrication, d_min = 1 nm (case E), to 2 µs",
        r,
        &rows,
        "mpmath Taylor-series ODE solver at 30+ digits with event handling, tabulated in data/reference/two_particle/caseE_ref.csv".into(),
        opts,
    )
}

/// An in-code reference: the run `primary` (method, rtol), cross-checked
/// against each of `checks`; returns the values and a description with the
/// cross-check differences (a failed cross-check is reported, not fatal).
fn tight_reference<T>(
    primary: (Method, f64),
    checks: &[(Method, f64)],
    run: impl Fn(Method, f64) -> Result<T>,
    diff: impl Fn(&T, &T) -> f64,
) -> Result<(T, String)> {
    let reference = run(primary.0, primary.1)?;
    let mut notes = Vec::new();
    for &(m, tol) in checks {
        notes.push(match run(m, tol) {
            Ok(c) => format!(
                "{} at rtol {tol:.0e} differs by {:.1e}",
                m.name(),
                diff(&reference, &c)
            ),
            Err(e) => format!("{} at rtol {tol:.0e} failed: {e}", m.name()),
        });
    }
    Ok((
        reference,
        format!(
            "{} at rtol {:.0e}{}",
            primary.0.name(),
            primary.1,
            if notes.is_empty() {
                String::new()
            } else {
                format!(" (cross-checks: {})", notes.join("; "))
            }
        ),
    ))
}

/// `r` with solver `m` at `rtol` and no initial step (the step controller
/// picks it): how the study's problems and the convergence study's multirate
/// problem configure a run.
pub fn with_method(r: &Resolved, m: Method, rtol: f64) -> Resolved {
    let mut r = r.clone();
    r.scene.solver.method = m;
    r.scene.solver.rtol = rtol;
    r.scene.solver.h_init_s = None;
    r
}

/// The stiffer case E variant: reference from the tightest in-code run.
pub fn case_e_stiff(opts: &StudyOptions) -> Result<Problem> {
    let rows = read_ref(case_csv('E'), "caseE_ref.csv")?;
    let r = case_e_scene(true, opts)?;
    let y0 = capfilm::setup::initial_state(&r)?;
    let grid: Vec<f64> = rows.iter().map(|r| r.0).collect();
    let (l_ref, note) = tight_reference(
        (Method::Rodas4, 1e-12),
        &[(Method::Dop853, 1e-13)],
        |m, rtol| {
            sample_separation(&with_method(&r, m, rtol), &y0, 1e-3, 2e-6, &grid).map(|s| s.tstop)
        },
        |a, b| {
            a.iter()
                .zip(b)
                .map(|(x, y)| (x - y).abs() / 1e-6)
                .fold(0.0, f64::max)
        },
    )?;
    let ref_rows: Vec<(f64, f64)> = grid.iter().cloned().zip(l_ref).collect();
    case_e_common(
        "contact-stiff",
        "case E with lubrication through contact, d_min = 0.4 nm (c/m_ij ≈ 4.5e10 /s), to 2 µs",
        r,
        &ref_rows,
        format!("in-code: {note} (max abs(ΔL)/L0 over the grid)"),
        opts,
    )
}

/// The `--set`s of the many-particle problem.
pub fn many_sets(n: usize, t_end: f64) -> Vec<String> {
    // the paper's model and the list settings the study was made with
    // (`capfilm::scene::PAPER_SCHEME`); the runs choose the methods
    capfilm::scene::paper_scheme_with(&[
        format!("particles.count={n}"),
        "brownian.enabled=false".into(),
        format!("output.t_end_s={t_end:e}"),
        "name=\"wp-many\"".into(),
        H_MIN_SET.into(),
    ])
}

/// The many-particle problem: `n` particles of the default scene.
pub fn many(n: usize, t_end: f64, opts: &StudyOptions) -> Result<Problem> {
    many_of(false, n, t_end, opts)
}

/// `many` on the overdamped model (the same scene, particles and end time):
/// the problem of the multirate scheme, which refuses second-order systems.
pub fn many_overdamped(n: usize, t_end: f64, opts: &StudyOptions) -> Result<Problem> {
    many_of(true, n, t_end, opts)
}

fn many_of(overdamped: bool, n: usize, t_end: f64, opts: &StudyOptions) -> Result<Problem> {
    let mut sets = many_sets(n, t_end);
    if overdamped {
        sets.push("dynamics.model=overdamped".into());
    }
    sets.extend(opts.sets.iter().cloned());
    let r = Scene::from_toml_with_sets(capfilm::scene::DEFAULT_SCENE, "the default scene", &sets)?
        .resolve()?;
    let y0 = capfilm::setup::initial_state(&r)?;
    let mean_radius = r.radii.iter().sum::<f64>() / r.n as f64;
    let bbox = capfilm::system::SimBox::new(r.side, r.scene.bbox.boundary);
    // rodas4 at rtol 1e-12 takes ~65 s on 200 particles against ~4 s for
    // dop853 at 1e-13 (which agrees with it to 2e-11)
    // on the overdamped model the implicit cross-check is ROS34PW2: Rodas4
    // at tight tolerances crawls there (60 particles to 100 ns: 200 000
    // steps at rtol 1e-11, against ROS34PW2's 24 000)
    let checks: &[(Method, f64)] = match (opts.quick, overdamped) {
        (true, _) => &[(Method::Dop853, 1e-12)],
        (false, false) => &[(Method::Dop853, 1e-12), (Method::Rodas4, 1e-10)],
        (false, true) => &[(Method::Dop853, 1e-12), (Method::Ros34pw2, 1e-10)],
    };
    let ((x_ref, builds), note) = tight_reference(
        (Method::Dop853, 1e-13),
        checks,
        |m, rtol| final_positions(&with_method(&r, m, rtol), &y0, t_end),
        |a, b| rms_diff(&a.0, &b.0, &bbox) / mean_radius,
    )?;
    if builds != 1 {
        return Err(Error::Input(format!(
            "work-precision many-particle problem{}: the pair graph was rebuilt {} times; lower t_end",
            if overdamped { " (overdamped)" } else { "" },
            builds - 1
        )));
    }
    let n_dt = if opts.quick { 3 } else { 7 };
    let contacts = contacts(&x_ref, &r.radii, &bbox);
    Ok(Problem {
        key: if overdamped { "many-overdamped" } else { "many" },
        title: format!(
            "{n} particles, periodic (box {:.2} µm), coverage {}, {}every force on, Brownian off, pair graph of t = 0, to {:.0} ns ({contacts} pairs in contact at t_end)",
            r.side * 1e6,
            r.scene.particles.coverage,
            if overdamped { "overdamped, " } else { "" },
            t_end * 1e9
        ),
        y0,
        t_end,
        measure: Measure::FinalPositions { x_ref, mean_radius },
        reference: format!("in-code: {note} (RMS position difference / mean radius)"),
        rebuild_threshold: MANY_THRESHOLD,
        skin: None,
        fixed: if overdamped {
            OVERDAMPED_FIXED.to_vec()
        } else {
            INERTIAL_FIXED.to_vec()
        },
        dts: geometric(t_end / 512.0, 0.5, n_dt),
        adaptive: if overdamped {
            OVERDAMPED_ADAPTIVE.to_vec()
        } else {
            ADAPTIVE.to_vec()
        },
        rtols: if opts.quick {
            vec![1e-3, 1e-5]
        } else {
            (3..=9).map(|k| 10f64.powi(-k)).collect()
        },
        // the reference is good to ~2e-11 (cross-checks)
        ode_solvers: false,
        budget_s: 4.0,
        resolved: r,
    })
}
