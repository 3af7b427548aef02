//! `capfilm study two-particle`: the two-particle verification study.
//! Writes `REPORT.md`, `two-particle.json`, CSV tables and SVG figures to
//! the output folder:
//!
//! - (a) reference cases A–E (`data/reference/two_particle`, mpmath) with
//!   the default stiff solver and with dopri5 at rtol 1e-10: contact time,
//!   trajectory L(t), and for case E the gap = d_min time and the settled
//!   overlap;
//! - (b) the K1 − 1/L contact-time gap against qL0;
//! - (c) the inertial − overdamped gap in units of m/ζ for 80/100/120 nm;
//! - (d) `verify two-particle` across scene overrides.
//!
//! The computations are in `measure.rs`; the typed result in `result.rs`,
//! assembled and rendered (template `REPORT.md.j2`) by `report.rs`; the
//! thresholds in `limits.rs` (docs/DESIGN.md §13).

pub mod limits;
pub mod measure;
pub mod outputs;
pub mod overrides;
pub mod report;
pub mod result;

pub use result::TwoParticleResult;

use crate::two_particle::limits::{CASE_D_RADIUS, K1_L0, K1_LEVEL};
use crate::two_particle::measure::{
    inertial_gap, k1_gap, k1_sweep, k1_threshold, run_case, CASE_METHODS,
};
use crate::two_particle::outputs::{write_figures, write_tables};
use crate::two_particle::overrides::{override_list, run_override};
use crate::two_particle::report::Inputs;
use crate::StudyOptions;
use capfilm::error::Result;
use capfilm::verify::cases::{reference_case, REFERENCE_CASES};
use std::path::Path;
use std::time::Instant;

/// Run the study into `out`.
pub fn run(out: &Path, opts: &StudyOptions) -> Result<TwoParticleResult> {
    let start = Instant::now();
    let sets = &opts.sets;
    // (a)
    let cases: Vec<char> = if opts.quick {
        vec!['A', 'C', 'D']
    } else {
        REFERENCE_CASES.to_vec()
    };
    let mut runs = Vec::new();
    for &c in &cases {
        for m in CASE_METHODS {
            runs.push(run_case(c, m, sets)?);
        }
    }
    let t_a = start.elapsed().as_secs_f64();
    // (b)
    let q_l0s: Vec<f64> = if opts.quick {
        vec![1e-4, 1e-3, 1e-2, 1e-1, 1.0, 3.0]
    } else {
        let mut v: Vec<f64> = (0..=16)
            .map(|k| 10f64.powf(-4.0 + 0.25 * k as f64))
            .collect();
        v.extend([2.0, 3.0]);
        v
    };
    let sweep = k1_sweep(&q_l0s, K1_L0, !opts.quick, sets)?;
    let threshold = k1_threshold(&sweep, K1_LEVEL, K1_L0, sets)?;
    let (q_water, ta_w, tk_w) = k1_gap(None, K1_L0, sets)?;
    let ref_a = reference_case('A')?;
    let tk_w_ref = ref_a.number("t_contact_K1_water")?;
    let gap_w_ref = ref_a.number("K1_vs_1overL_contact_rel_gap")?;
    let gap_w = tk_w / ta_w - 1.0;
    let t_b = start.elapsed().as_secs_f64() - t_a;
    // (c)
    let radii: Vec<f64> = vec![80e-9, CASE_D_RADIUS, 120e-9];
    let gaps = radii
        .iter()
        .map(|&r| inertial_gap(r, sets))
        .collect::<Result<Vec<_>>>()?;
    let gap_d_ref =
        reference_case('D')?.number("inertial_minus_overdamped_in_units_of_m_over_zeta")?;
    let t_c = start.elapsed().as_secs_f64() - t_a - t_b;
    // (d)
    let list = override_list();
    let list: Vec<_> = if opts.quick {
        list.into_iter().take(3).collect()
    } else {
        list
    };
    let overrides = list
        .iter()
        .map(|(label, s, l0)| run_override(label, s, *l0, sets))
        .collect::<Result<Vec<_>>>()?;
    let t_d = start.elapsed().as_secs_f64() - t_a - t_b - t_c;

    write_tables(out, &runs, &sweep, &gaps, &overrides)?;
    write_figures(
        out,
        &runs,
        &sweep,
        threshold,
        (q_water * K1_L0, gap_w),
        &gaps,
    )?;

    let wall = start.elapsed().as_secs_f64();
    let res = report::result(
        opts,
        &Inputs {
            cases: &cases,
            runs: &runs,
            sweep: &sweep,
            threshold,
            water: (q_water, ta_w, tk_w),
            water_reference: (tk_w_ref, gap_w_ref),
            gaps: &gaps,
            gap_d_reference: gap_d_ref,
            overrides: &overrides,
            wall_parts_s: [t_a, t_b, t_c, t_d],
            wall_s: wall,
        },
    )?;
    report::write(out, &res)?;
    Ok(res)
}
