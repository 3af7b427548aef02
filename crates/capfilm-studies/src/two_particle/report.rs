//! The report of `capfilm study two-particle`: the typed result assembled
//! from the measurements, written as `two-particle.json` and rendered into
//! REPORT.md from the template `REPORT.md.j2` (the prose lives there).

use crate::two_particle::limits::{CASE_D_RADIUS, K1_L0, VERIFY_CRITERION};
use crate::two_particle::measure::{CaseRun, InertialGap, K1Point};
use crate::two_particle::overrides::OverrideRow;
use crate::two_particle::result as res;
use crate::two_particle::result::{Limits, Summary, TwoParticleResult};
use crate::StudyOptions;
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use std::path::Path;

/// The report's template (Markdown with MiniJinja tags).
pub const TEMPLATE: &str = include_str!("REPORT.md.j2");
/// The one-line headline (`capfilm study two-particle` prints it).
pub const HEADLINE: &str = include_str!("headline.txt.j2");

/// Everything the report shows.
pub struct Inputs<'a> {
    pub cases: &'a [char],
    pub runs: &'a [CaseRun],
    pub sweep: &'a [K1Point],
    pub threshold: f64,
    /// Water's q and the 1/L and K1 contact times there.
    pub water: (f64, f64, f64),
    /// The reference t_K1 and gap at water's q (case A's parameters).
    pub water_reference: (f64, f64),
    pub gaps: &'a [InertialGap],
    /// Case D's lag in units of m/ζ.
    pub gap_d_reference: f64,
    pub overrides: &'a [OverrideRow],
    /// Wall time of parts (a)–(d) and in total, s.
    pub wall_parts_s: [f64; 4],
    pub wall_s: f64,
}

fn some(x: f64) -> Option<f64> {
    (!x.is_nan()).then_some(x)
}

fn rel(x: f64, reference: f64) -> f64 {
    (x - reference).abs() / reference
}

/// The typed result (headline rendered from [`HEADLINE`]).
pub fn result(opts: &StudyOptions, i: &Inputs) -> Result<TwoParticleResult> {
    let (q_water, ta_w, tk_w) = i.water;
    let (tk_w_ref, gap_w_ref) = i.water_reference;
    let gap_w = tk_w / ta_w - 1.0;
    let worst_override = i
        .overrides
        .iter()
        .flat_map(|o| [o.stiff.0, o.dopri5.0])
        .filter(|x| !x.is_nan())
        .fold(0.0, f64::max);
    let worst = i.runs.iter().fold((0.0, String::new()), |acc, r| {
        if r.rel_error > acc.0 {
            (r.rel_error, format!("case {} with {}", r.case, r.method))
        } else {
            acc
        }
    });
    let case_e = i.runs.iter().find(|r| r.case == 'E').map(|e| res::CaseE {
        t_dmin_reference_s: e.t_dmin_ref,
        overlap_reference_m: e.overlap_ref,
        overlap_balance_m: e.overlap_balance,
        rows: i
            .runs
            .iter()
            .filter(|r| r.case == 'E')
            .map(|r| res::CaseERow {
                method: r.method.clone(),
                t_dmin_s: r.t_dmin,
                t_dmin_rel_error: rel(r.t_dmin, r.t_dmin_ref),
                overlap_m: r.overlap,
                overlap_rel_error: rel(r.overlap, r.overlap_ref),
                balance_rel_error: rel(r.overlap_balance, r.overlap_ref),
                trajectory_max_abs_m: r.traj_max_abs,
            })
            .collect(),
    });
    let g100 = i
        .gaps
        .iter()
        .find(|g| (g.radius - CASE_D_RADIUS).abs() < 1e-12);
    let pass = |x: f64| x <= VERIFY_CRITERION;
    let mut r = TwoParticleResult {
        summary: Summary {
            headline: String::new(),
            wall_s: i.wall_s,
            cases: i
                .runs
                .iter()
                .map(|r| res::CaseRow {
                    case: r.case.to_string(),
                    method: r.method.clone(),
                    available: true,
                    contact_time_s: r.t_contact,
                    reference_s: r.t_contact_ref,
                    rel_error: r.rel_error,
                    f_evals: r.f_evals,
                    trajectory_max_abs_m: r.traj_max_abs,
                    t_dmin_s: r.t_dmin,
                    overlap_m: r.overlap,
                    accepted: r.accepted,
                    rejected: r.rejected,
                    trajectory_max_rel: r.traj_max_abs / r.l0,
                })
                .collect(),
            k1_water_gap: gap_w,
            k1_water_gap_reference: gap_w_ref,
            k1_water_t_contact_s: tk_w,
            k1_one_percent_q_l0: i.threshold,
            inertial_gap_over_tau: i
                .gaps
                .iter()
                .map(|g| res::GapSummary {
                    radius_m: g.radius,
                    gap_over_tau: g.gap_over_tau,
                    series: g.series,
                })
                .collect(),
            inertial_gap_reference_100nm: i.gap_d_reference,
            overrides: i
                .overrides
                .iter()
                .map(|o| res::OverrideSummary {
                    label: o.label.clone(),
                    rel_error_stiff: o.stiff.0,
                    rel_error_dopri5: o.dopri5.0,
                })
                .collect(),
            worst_override_rel_error: worst_override,
            unavailable_methods: Vec::new(),
        },
        quick: opts.quick,
        command: format!(
            "cargo run --release -- study two-particle{}",
            if opts.quick { " --quick" } else { "" }
        ),
        limits: Limits::new(),
        wall_parts_s: i.wall_parts_s,
        case_letters: i.cases.iter().collect(),
        worst_case_rel_error: worst.0,
        worst_case: worst.1,
        case_e,
        k1: res::K1 {
            sweep: i
                .sweep
                .iter()
                .map(|p| res::K1Row {
                    q_l0: p.q_l0,
                    q_per_m: p.q,
                    t_k1_s: p.t_k1,
                    gap: p.gap,
                    stiff_rel_error: some(p.num_stiff),
                    dopri5_rel_error: some(p.num_dopri5),
                })
                .collect(),
            threshold_q_l0: i.threshold,
            threshold_q_lc: i.threshold / 5.0,
            water_q_per_m: q_water,
            water_q_l0: q_water * K1_L0,
            water_t_1overl_s: ta_w,
            water_t_k1_s: tk_w,
            water_t_k1_reference_s: tk_w_ref,
            water_t_k1_rel_error: rel(tk_w, tk_w_ref),
            water_gap_rel_error: rel(gap_w, gap_w_ref),
        },
        inertial: i
            .gaps
            .iter()
            .map(|g| res::GapRow {
                radius_nm: g.radius * 1e9,
                tau_s: g.tau,
                t_overdamped_s: g.t_overdamped,
                t_inertial_s: g.t_inertial,
                reference: g.reference.clone(),
                reference_spread: some(g.reference_spread),
                cross_check: g.cross_check,
                gap_over_tau: g.gap_over_tau,
                eps: g.eps,
                series: g.series,
            })
            .collect(),
        inertial_100nm: g100.map(|g| res::Gap100 {
            gap_over_tau: g.gap_over_tau,
            reference: i.gap_d_reference,
            rel_error: rel(g.gap_over_tau, i.gap_d_reference),
        }),
        verify: i
            .overrides
            .iter()
            .map(|o| {
                let mut s = o.sets.join(" ");
                if let Some(l) = o.l0 {
                    s = format!("{s} --l0 {l:e}");
                }
                let s = s.trim();
                res::OverrideRow {
                    label: o.label.clone(),
                    sets: if s.is_empty() { "—" } else { s }.to_string(),
                    q_l0: o.q_l0,
                    reference: o.reference.clone(),
                    stiff_rel_error: some(o.stiff.0),
                    stiff_pass: pass(o.stiff.0),
                    dopri5_rel_error: some(o.dopri5.0),
                    dopri5_pass: pass(o.dopri5.0),
                    cross_check: some(o.cross_check),
                }
            })
            .collect(),
        verify_failures: i
            .overrides
            .iter()
            .filter(|o| o.stiff.0 > VERIFY_CRITERION || o.dopri5.0 > VERIFY_CRITERION)
            .map(|o| o.label.clone())
            .collect(),
    };
    r.summary.headline = crate::template::render("headline.txt.j2", HEADLINE, &r)?
        .trim_end()
        .to_string();
    Ok(r)
}

/// Write `two-particle.json` and REPORT.md (rendered from [`TEMPLATE`]) into `out`.
pub fn write(out: &Path, r: &TwoParticleResult) -> Result<()> {
    let text = serde_json::to_string_pretty(r)
        .map_err(|e| Error::Input(format!("two-particle result as JSON: {e}")))?;
    write_atomic(
        &out.join("two-particle.json"),
        format!("{text}\n").as_bytes(),
    )?;
    let md = crate::template::render("REPORT.md.j2", TEMPLATE, r)?;
    write_atomic(&out.join("REPORT.md"), md.as_bytes())
}
