//! The report of `capfilm study stability`: the typed result assembled from
//! the measurements, written as `stability.json` and rendered into REPORT.md
//! from the template `REPORT.md.j2` (the prose lives there, not here).

use crate::stability::limits::BRACKET_TOL;
use crate::stability::linear::{self as lin, dopri5_x_real};
use crate::stability::map::{Cell, METHODS};
use crate::stability::measure::{resting_medians, steps_in, RestingPair, StepTrace};
use crate::stability::paper::PAPER_DT;
use crate::stability::result::{
    Adaptive, CellRow, DefaultPoint, Eigen, Limits, Overdamped, PairRow, PaperPoint, SmallGap,
    StabilityResult, Summary, TraceRow, Verdict,
};
use crate::StudyOptions;
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use capfilm::scene::Method;
use std::path::Path;

/// The report's template (Markdown with MiniJinja tags).
pub const TEMPLATE: &str = include_str!("REPORT.md.j2");
/// The one-line headline (`capfilm study stability` prints it).
pub const HEADLINE: &str = include_str!("headline.txt.j2");

/// Everything the report shows.
pub struct Inputs<'a> {
    pub pairs: &'a [RestingPair],
    pub cells: &'a [Cell],
    pub paper: &'a RestingPair,
    /// (method, predicted Δt_max, stable at the paper's Δt as measured).
    pub verdicts: &'a [(Method, f64, bool)],
    /// The same pair with lubrication off in overlap (the scene default).
    pub paper_default: &'a RestingPair,
    pub default_verdicts: &'a [(Method, f64, bool)],
    pub dop: &'a StepTrace,
    pub ros: std::result::Result<&'a StepTrace, String>,
    /// Part 3: the overdamped traces, DOPRI5 first, and their resting phase.
    pub od: &'a [StepTrace],
    pub od_rest: (f64, f64),
    pub rest: (f64, f64),
    pub steps: usize,
    pub rel: f64,
    pub map_s: f64,
    pub total_s: f64,
}

fn eigen(rp: &RestingPair) -> [Eigen; 2] {
    let e = rp.eigenvalues();
    [
        Eigen {
            re: e[0].re,
            im: e[0].im,
        },
        Eigen {
            re: e[1].re,
            im: e[1].im,
        },
    ]
}

/// Accepted steps of `tr` that end in `rest`.
fn rest_steps(tr: &StepTrace, rest: (f64, f64)) -> usize {
    steps_in(tr, rest.0, rest.1).count()
}

fn verdicts(v: &[(Method, f64, bool)]) -> Vec<Verdict> {
    v.iter()
        .map(|&(m, pred, stable)| Verdict {
            method: m.name().into(),
            predicted_s: pred,
            predicted_stable: pred >= PAPER_DT,
            measured_stable: stable,
            dt_over_limit: PAPER_DT / pred,
        })
        .collect()
}

/// The typed result of the study from its measurements (headline included).
pub fn result(opts: &StudyOptions, i: &Inputs) -> Result<StabilityResult> {
    let soft = i
        .pairs
        .iter()
        .min_by(|a, b| a.k_p.total_cmp(&b.k_p))
        .unwrap_or(i.paper);
    let pairs: Vec<PairRow> = i
        .pairs
        .iter()
        .map(|rp| PairRow {
            k_p: rp.k_p,
            d_min_nm: rp.d_min * 1e9,
            overlap_m: rp.overlap,
            stiffness: rp.stiffness,
            damping: rp.damping,
            eigenvalues: eigen(rp),
            cells: METHODS
                .iter()
                .filter_map(|&m| {
                    i.cells
                        .iter()
                        .find(|c| c.k_p == rp.k_p && c.d_min == rp.d_min && c.method == m)
                })
                .map(|c| CellRow {
                    method: c.method.name().into(),
                    predicted_s: c.predicted,
                    measured_s: c.measured,
                    largest_stable_s: c.bracket.stable,
                    smallest_unstable_s: c.bracket.unstable,
                    rel_diff: c.measured / c.predicted - 1.0,
                    runs: c.bracket.runs,
                })
                .collect(),
            dopri5_predicted_s: rp.predicted(Method::Dopri5),
        })
        .collect();
    let worst = i
        .cells
        .iter()
        .map(|c| (c.measured / c.predicted - 1.0).abs())
        .fold(0.0, f64::max);
    let inside = i
        .cells
        .iter()
        .filter(|c| c.bracket.contains(c.predicted, BRACKET_TOL))
        .count();
    let miss = i
        .cells
        .iter()
        .map(|c| {
            if c.predicted < c.bracket.stable {
                c.bracket.stable / c.predicted - 1.0
            } else if c.predicted > c.bracket.unstable {
                1.0 - c.bracket.unstable / c.predicted
            } else {
                0.0
            }
        })
        .fold(0.0, f64::max);

    let p = i.paper;
    let stable: Vec<String> = i
        .verdicts
        .iter()
        .filter(|v| v.2)
        .map(|v| v.0.name().into())
        .collect();
    let unstable: Vec<String> = i
        .verdicts
        .iter()
        .filter(|v| !v.2)
        .map(|v| v.0.name().into())
        .collect();
    let paper = PaperPoint {
        k_p: p.k_p,
        d_min_nm: p.d_min * 1e9,
        m_red_kg: p.m_red,
        damping: p.damping,
        b: p.b,
        omega: p.a.sqrt(),
        eigenvalues: eigen(p),
        verdicts: verdicts(i.verdicts),
        spring_limit_s: 2.0 / p.a.sqrt(),
        spring_margin: 2.0 / p.a.sqrt() / PAPER_DT,
    };
    let d = i.paper_default;
    let paper_default = DefaultPoint {
        b: d.b,
        eigenvalues: eigen(d),
        all_stable: i.default_verdicts.iter().all(|v| v.2),
        verdicts: verdicts(i.default_verdicts),
    };
    // gap below which lubrication alone exceeds Euler's bound 2/Δt
    let r = &p.resolved.radii;
    let r_red = r[0] * r[1] / (r[0] + r[1]);
    let six_pi_mu_r2 =
        6.0 * std::f64::consts::PI * p.resolved.scene.liquid.viscosity_pa_s * r_red * r_red;
    let d_star = six_pi_mu_r2 * PAPER_DT / (2.0 * p.m_red);
    let x_rk4 =
        lin::real_limit(lin::tableau_of(Method::Rk4).unwrap_or(&capfilm::solvers::tableau::RK4));
    let small_gap = SmallGap {
        d_star_nm: d_star * 1e9,
        x_rk4,
        d_star_rk4_nm: d_star * 2.0 / x_rk4 * 1e9,
    };

    let (dh, dl) = resting_medians(i.dop, i.rest).unwrap_or((f64::NAN, f64::NAN));
    let dopri5 = TraceRow {
        method: i.dop.method.clone(),
        f_evals: i.dop.f_evals,
        accepted: i.dop.accepted,
        rejected: i.dop.rejected,
        rest_steps: rest_steps(i.dop, i.rest),
        median_h_s: dh,
        h_over_limit: dh / dl,
    };
    let (rosenbrock, rosenbrock_error, ratio) = match &i.ros {
        Ok(r) => {
            let (rh, _) = resting_medians(r, i.rest).unwrap_or((f64::NAN, f64::NAN));
            let row = TraceRow {
                method: r.method.clone(),
                f_evals: r.f_evals,
                accepted: r.accepted,
                rejected: r.rejected,
                rest_steps: rest_steps(r, i.rest),
                median_h_s: rh,
                h_over_limit: rh / dl,
            };
            let ratio = i.dop.f_evals as f64 / r.f_evals as f64;
            (Some(row), None, ratio)
        }
        Err(e) => (None, Some(e.clone()), f64::NAN),
    };
    // part 3: every overdamped method's resting median against DOPRI5's limit
    let od_limit =
        i.od.first()
            .and_then(|d| resting_medians(d, i.od_rest))
            .map_or(f64::NAN, |m| m.1);
    let od_rows: Vec<TraceRow> =
        i.od.iter()
            .map(|tr| {
                let h = resting_medians(tr, i.od_rest).map_or(f64::NAN, |m| m.0);
                TraceRow {
                    method: tr.method.clone(),
                    f_evals: tr.f_evals,
                    accepted: tr.accepted,
                    rejected: tr.rejected,
                    rest_steps: rest_steps(tr, i.od_rest),
                    median_h_s: h,
                    h_over_limit: h / od_limit,
                }
            })
            .collect();
    let mut res = StabilityResult {
        summary: Summary {
            headline: String::new(),
            worst_rel_diff: worst,
            paper_dt_stable: stable,
            paper_dt_unstable: unstable,
            dopri5_rest_h_over_limit: dh / dl,
            fevals_dopri5: i.dop.f_evals,
            fevals_ratio: ratio.is_finite().then_some(ratio),
        },
        quick: opts.quick,
        command: format!(
            "cargo run --release -- study stability{}",
            if opts.quick { " --quick" } else { "" }
        ),
        limits: Limits::new(),
        steps: i.steps,
        rel_width: i.rel,
        wall_total_s: i.total_s,
        wall_map_s: i.map_s,
        methods: METHODS.iter().map(|m| m.name().to_string()).collect(),
        softest_k_p: soft.k_p,
        softest_softening: 1.0 - soft.stiffness / soft.k_p,
        pairs,
        inside,
        cells: i.cells.len(),
        worst_miss: miss,
        paper,
        paper_default,
        small_gap,
        adaptive: Adaptive {
            x_r: dopri5_x_real(),
            rest: i.rest,
            median_limit_s: dl,
            dopri5,
            rosenbrock,
            rosenbrock_error,
        },
        overdamped: Overdamped {
            rest: i.od_rest,
            median_limit_s: od_limit,
            rows: od_rows,
        },
    };
    res.summary.headline = crate::template::render("headline.txt.j2", HEADLINE, &res)?
        .trim_end()
        .to_string();
    Ok(res)
}

/// Write `stability.json` and REPORT.md (rendered from [`TEMPLATE`]) into `out`.
pub fn write(out: &Path, res: &StabilityResult) -> Result<()> {
    let json = out.join("stability.json");
    let text = serde_json::to_string_pretty(res)
        .map_err(|e| Error::Input(format!("stability result as JSON: {e}")))?;
    write_atomic(&json, format!("{text}\n").as_bytes())?;
    let md = crate::template::render("REPORT.md.j2", TEMPLATE, res)?;
    write_atomic(&out.join("REPORT.md"), md.as_bytes())
}
