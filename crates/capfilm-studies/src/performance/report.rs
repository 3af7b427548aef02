//! `REPORT.md` of `capfilm study performance`: the headline table and the
//! text and tables of parts (a)–(f), written from the headline JSON and the
//! measured runs. The CSVs and figures are in `outputs`.

use crate::performance::methods::{AdaptiveDiagnostics, Reference, RunResult, STABILITY_MARGIN};
use crate::performance::neighbors::{DelaunayStaleness, ShortExactness};
use crate::performance::scaling::ScalingPoint;
use crate::performance::{lammps_ps, opt};
use crate::report::{sci, Report};
use capfilm::error::Result;
use std::fmt::Write as _;
use std::path::Path;

/// (mean, sd) of IOF, NBL and wall time of the fastest method over seeds,
/// and whether its seed means agree with the reference's.
pub(super) type SeedCheck = ((f64, f64), (f64, f64), (f64, f64), bool);

#[allow(clippy::too_many_arguments)]
pub(super) fn write_report(
    out: &Path,
    h: &serde_json::Value,
    reference: &Reference,
    reference_runs: &[RunResult],
    ladder: &[RunResult],
    fastest: &RunResult,
    fastest_seeds: &[RunResult],
    fs: SeedCheck,
    scaling: &[ScalingPoint],
    exponent: f64,
    exact: &ShortExactness,
    stale: &[DelaunayStaleness],
    diags: &[AdaptiveDiagnostics],
    quick: bool,
) -> Result<()> {
    let mut rep =
        Report::new("Performance: cost of the paper scene, methods, scaling, neighbour lists");
    let n = h["n"].as_u64().unwrap_or(0);
    let ref_wall = h["reference"]["wall_s"].as_f64().unwrap_or(f64::NAN);
    let ref_ps = h["reference"]["particle_steps_per_s"]
        .as_f64()
        .unwrap_or(f64::NAN);
    let mut intro = String::new();
    let _ = write!(
        intro,
        "{}Measured in one run of `capfilm study performance` on {} rayon thread(s); load average \
         before/after: {} / {} (the machine is shared: wall times carry that load). The scene is \
         the paper's mono 100 nm system ({n} particles, coverage {}, Brownian on) to t = {} s.",
        if quick {
            "**Quick variant (CI): small N and short t; the numbers only show that the study runs.**\n\n"
        } else {
            ""
        },
        h["threads"],
        h["load_average_before"].as_str().unwrap_or("?"),
        h["load_average_after"].as_str().unwrap_or("?"),
        if quick { "0.2" } else { "0.05" },
        sci(h["t_end_s"].as_f64().unwrap_or(0.0), 2),
    );
    rep.para(&intro);
    rep.section("Headline");
    let best_ad = &h["best_adaptive"];
    let rows = vec![
        vec![
            "reference (verlet, inertial, Δt = 1e-10 s): wall, median over its seeds".into(),
            format!(
                "{} s ({} steps, {} µs/step)",
                sci(ref_wall, 3),
                h["reference"]["steps"],
                sci(
                    1e6 * ref_wall / h["reference"]["steps"].as_f64().unwrap_or(1.0),
                    3
                )
            ),
        ],
        vec!["reference particle-steps/s".into(), sci(ref_ps, 3)],
        vec![
            "side by side with LAMMPS in this run (LAMMPS.md)".into(),
            crate::performance::lammps::side_by_side::headline(&h["lammps"]),
        ],
        vec![
            "fastest at matching observables".into(),
            format!(
                "{} {} = {:e}: {} s, {:.1}× faster than the reference",
                fastest.label,
                fastest.knob,
                fastest.value,
                opt(fastest.wall_s, 3),
                ref_wall / fastest.wall_s.unwrap_or(f64::NAN)
            ),
        ],
        vec![
            "best adaptive at matching observables".into(),
            if best_ad.is_null() {
                "none matched".into()
            } else {
                format!(
                    "{} rtol = {:e}: {} s, {:.2}× the reference speed",
                    best_ad["label"].as_str().unwrap_or(""),
                    best_ad["rtol"].as_f64().unwrap_or(f64::NAN),
                    sci(best_ad["wall_s"].as_f64().unwrap_or(f64::NAN), 3),
                    best_ad["ratio_vs_reference"].as_f64().unwrap_or(f64::NAN)
                )
            },
        ],
        vec![
            "growth exponent of the Verlet step cost (µs/step ∝ N^p)".into(),
            format!(
                "p = {exponent:.3} over N = {}",
                scaling
                    .iter()
                    .map(|p| p.n.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ],
        vec![
            format!("peak memory (VmHWM) after the N = {n} runs / after the largest scaling N"),
            format!(
                "{} kB / {} kB",
                h["peak_memory_kb_after_methods"],
                scaling
                    .last()
                    .and_then(|p| p.vm_hwm_kb)
                    .map_or("-".into(), |v| v.to_string())
            ),
        ],
        vec![
            "short-range list: pairs missing against a fresh search, every step".into(),
            format!(
                "{} of {} over {} steps",
                exact.missing, exact.in_range_pairs, exact.steps
            ),
        ],
    ];
    rep.table(&["quantity", "value"], &rows);
    crate::performance::targets::targets(&mut rep, h, reference_runs, ladder, fastest, diags);

    rep.section("(a) Methods at matching observables");
    rep.para(&format!(
        "Reference: velocity Verlet with the exact pairwise damping split, inertial, Δt = 1e-10 s, \
         seeds 1–{}: final IOF = {:.4} ± {:.4}, NBL = {:.4} ± {:.4} (mean ± sample sd over seeds). \
         A candidate **matches** when its final IOF and NBL (seed 1) both lie within mean ± 2 sd \
         (sd floored at 1e-3). Each candidate walks its ladder (step size or tolerance) from the \
         loosest and stops at the first match, or when a rung took more than 3× the reference \
         wall time (tighter rungs only cost more). Wall time is the whole `capfilm run` code path \
         (set-up, initial neighbour lists, steps, 100 outputs with structure analysis, final files). \
         A fixed step only counts as a result (a default candidate) with a margin below its \
         stability limit on the stiffest pair law k = max(k_p, vdW stiffness at the gap floor \
         A R_ij/(3 d_min³)) = {:.2} N/m: ωh ≤ {STABILITY_MARGIN} for Verlet (ω² = k/m_ij, limit 2), \
         λh ≤ {STABILITY_MARGIN} for Heun overdamped (λ = 2k/ζ, limit 2); rungs beyond it are run \
         and shown but the ladder goes on.",
        reference.seeds, reference.iof.0, reference.iof.1, reference.nbl.0, reference.nbl.1,
        h["stiffest_pair_law_n_m"].as_f64().unwrap_or(f64::NAN)
    ));
    let mut rows: Vec<Vec<String>> = Vec::new();
    for r in reference_runs.iter().chain(ladder) {
        rows.push(vec![
            r.label.clone(),
            format!("{} = {:e}", r.knob, r.value),
            r.seed.to_string(),
            opt(r.wall_s, 3),
            r.wall_s
                .map_or("-".into(), |w| format!("{:.2}", ref_wall / w)),
            r.accepted.to_string(),
            r.rejected.to_string(),
            r.f_evals.to_string(),
            sci(r.h_median_s, 2),
            r.stability.map_or("-".into(), |x| {
                format!("{x:.2}{}", if r.eligible { "" } else { " (no margin)" })
            }),
            format!("{:.4}", r.iof),
            format!("{:.4}", r.nbl),
            match (&r.error, r.matches) {
                (Some(e), _) => format!("failed: {}", e.chars().take(90).collect::<String>()),
                (None, Some(true)) => "yes".into(),
                (None, Some(false)) => "no".into(),
                _ => "-".into(),
            },
        ]);
    }
    rep.table(
        &[
            "method",
            "knob",
            "seed",
            "wall (s)",
            "speed-up",
            "accepted",
            "rejected",
            "f-evals",
            "median h (s)",
            "ωh or λh",
            "IOF",
            "NBL",
            "matches",
        ],
        &rows,
    );
    let (fi, fnb, fw, agree) = fs;
    rep.para(&format!(
        "Fastest matching: **{} with {} = {:e}**. Re-run on seeds 1–{}: IOF = {:.4} ± {:.4}, NBL = \
         {:.4} ± {:.4}, wall {:.2} ± {:.2} s; its seed means {} the reference seed means within 2 \
         standard errors of the difference.",
        fastest.label,
        fastest.knob,
        fastest.value,
        fastest_seeds.len(),
        fi.0, fi.1, fnb.0, fnb.1, fw.0, fw.1,
        if agree { "agree with" } else { "do NOT agree with" }
    ));
    rep.figure(
        "iof_methods.svg",
        "IOF against time: reference seeds (dashed: seeds 2–4) and the matching candidates",
    );
    rep.figure("nbl_methods.svg", "NBL against time");

    rep.section("(f) What limits the adaptive solvers");
    let mut rows = Vec::new();
    for d in diags {
        let rate = d.rejected as f64 / (d.accepted + d.rejected).max(1) as f64;
        rows.push(vec![
            d.label.clone(),
            sci(d.rtol, 2),
            d.accepted.to_string(),
            format!("{} ({:.0} %)", d.rejected, 100.0 * rate),
            sci(d.h_median_s, 2),
            format!("{:.1}", d.regime_changes_per_step),
            format!("{} / {}", d.kink_steps, d.kink_rejections),
            format!("{} / {}", d.rebuild_steps, d.rebuild_rejections),
            format!("{} / {}", d.rebuild_events, d.pattern_changes),
            sci(d.h_median_kink_s, 2),
            sci(d.h_median_smooth_s, 2),
        ]);
    }
    rep.para(&format!(
        "Each adaptive candidate (at the last tolerance its ladder tried) stepped from t = 0 to {} s \
         with a record per accepted step: the rejections before it; whether some short-range pair \
         changed regime during it (contact onset or release, the vdW gap floor, the lubrication \
         range — the kinks and jumps of the short-range laws); whether the neighbour lists were \
         rebuilt just before it.",
        sci(diags.first().map_or(0.0, |d| d.t_end_s), 2)
    ));
    rep.table(
        &[
            "method",
            "rtol",
            "accepted",
            "rejected",
            "median h (s)",
            "regime changes per step",
            "steps with a regime change / their rejections",
            "steps after a rebuild / their rejections",
            "rebuild events / Jacobian pattern changes",
            "median h, regime change (s)",
            "median h, smooth (s)",
        ],
        &rows,
    );
    rep.figure(
        "adaptive_step_histogram.svg",
        "Accepted step sizes of the adaptive solvers",
    );

    rep.section("(b) Scaling in N");
    rep.para(&format!(
        "Velocity Verlet (damping split), Δt = 1e-10 s, the paper scene at coverage 0.05 in a \
         partially aggregated configuration (hexagonal patches of 1–37 particles in contact, \
         `capfilm::init::clustered`); {} steps each after the first, rebuilds included. Fit: \
         µs/step ∝ N^{exponent:.3} (N log N would give ≈ 1.1 over this range).{}",
        scaling.first().map_or(0, |p| p.steps),
        match (scaling.first(), scaling.last()) {
            (Some(a), Some(b)) if exponent > 1.15 => format!(
                " That is steeper than N log N: the cost per particle-step grows {:.1}× from N = {} \
                 to {}. The likely cause (not tested here) is memory locality: particles are stored \
                 in placement order, not sorted in space, so at large N the pair loop's accesses \
                 leave the caches. A spatial (e.g. Morton) ordering at placement would address it \
                 but renumbers the particles and so changes every seeded output; it is left for a \
                 later change.",
                b.ns_per_particle_step / a.ns_per_particle_step,
                a.n,
                b.n
            ),
            _ => String::new(),
        }
    ));
    let rows: Vec<Vec<String>> = scaling
        .iter()
        .map(|p| {
            vec![
                p.n.to_string(),
                p.pairs.to_string(),
                format!("{:.1}", p.us_per_step),
                format!("{:.1}", p.ns_per_particle_step),
                sci(p.particle_steps_per_s, 3),
                lammps_ps(h).map_or("-".into(), |l| format!("{:.1}", p.particle_steps_per_s / l)),
                format!("{} ({} flips)", p.triangulations, p.flip_repairs),
                p.short_builds.to_string(),
                format!(
                    "{:.0} / {:.0} / {:.0}",
                    100.0 * p.forces_s / p.wall_s,
                    100.0 * p.rebuild_s / p.wall_s,
                    100.0 * p.noise_s / p.wall_s
                ),
                format!("{:.2}", p.setup_s),
                p.vm_hwm_kb.map_or("-".into(), |v| v.to_string()),
            ]
        })
        .collect();
    rep.table(
        &[
            "N",
            "pairs",
            "µs/step",
            "ns/particle-step",
            "particle-steps/s",
            "× LAMMPS (1 rank, at the side-by-side N, this run)",
            "triangulations",
            "short-list builds",
            "% forces / rebuild / noise",
            "set-up (s)",
            "VmHWM after (kB)",
        ],
        &rows,
    );
    rep.figure(
        "scaling.svg",
        "Cost per step and per particle-step against N",
    );

    rep.section("(c) Time split of the reference run (seed 1)");
    let split = &h["reference"]["time_split_s"];
    let seed1_wall = reference_runs
        .first()
        .and_then(|r| r.wall_s)
        .unwrap_or(ref_wall);
    let mut rows = Vec::new();
    if let Some(m) = split.as_object() {
        for (k, v) in m {
            let s = v.as_f64().unwrap_or(0.0);
            rows.push(vec![
                k.clone(),
                format!("{s:.3}"),
                format!("{:.1}", 100.0 * s / seed1_wall),
            ]);
        }
    }
    rep.table(&["part", "s", "% of wall"], &rows);
    rep.para(
        "`forces` is the conservative force pass (pair loop + scatter); \
         `linear_algebra_and_solver_overhead` is, for Verlet, the damping split (pair geometry, \
         exponentials, two colour-ordered sweeps) and the update loops; \
         `triangulation_and_pair_lists` the rebuilds (flip repairs, spade fallbacks, cell lists, \
         merged pair list and its constants); `noise` the 2N normal variates and kicks; \
         `output_and_analysis` the 100 structure analyses and the files.",
    );

    rep.section("(d) Peak memory");
    rep.para(&format!(
        "VmHWM of the study process (peak resident set since it started, so each figure bounds the \
         runs before it): {} kB after all N = {n} runs; after each scaling point see the table \
         above (the largest N dominates).",
        h["peak_memory_kb_after_methods"]
    ));

    rep.section("(e) Neighbour lists against a full rebuild");
    rep.para(&format!(
        "**Short-range pairs** (contact, vdW, lubrication): at every one of {} steps of the \
         reference scene from t = 0 (the most mobile phase), a fresh `pairs_within` without skin \
         found {} in-range pairs in total; **{} of them were missing** from the frozen list the \
         step used. The list carries {:.2}× the exact pairs (the skin) and was rebuilt {} times.",
        exact.steps, exact.in_range_pairs, exact.missing, exact.list_over_exact, exact.short_builds
    ));
    let rows: Vec<Vec<String>> = stale
        .iter()
        .map(|s| {
            vec![
                s.displacement_fraction.to_string(),
                format!("{} ({} by flips)", s.triangulations, s.flip_repairs),
                sci(s.mean_differing_fraction, 2),
                sci(s.max_differing_fraction, 2),
                sci(s.mean_force_rel_error, 2),
                sci(s.max_force_rel_error, 2),
            ]
        })
        .collect();
    rep.para(&format!(
        "**Capillary pairs** (screened Delaunay edges), re-triangulated after a move of \
         `displacement_fraction` × R_min: every {} steps of {} from t = 0, the frozen edges were \
         compared with a fresh screened triangulation. Differing fraction = (missing + extra) / \
         fresh edges; force error = RMS over particles of the capillary force difference over the \
         RMS capillary force.",
        stale.first().map_or(0, |s| s.steps / s.samples.max(1)),
        stale.first().map_or(0, |s| s.steps)
    ));
    rep.table(
        &[
            "displacement_fraction",
            "triangulations",
            "mean differing",
            "max differing",
            "mean force error",
            "max force error",
        ],
        &rows,
    );
    if stale.len() > 1 {
        rep.figure(
            "delaunay_staleness.svg",
            "Stale capillary neighbours against the threshold",
        );
    }
    rep.para(
        "A re-triangulation first repairs the previous triangulation by Lawson edge flips \
         (`neighbors/flips.rs`; the result is the Delaunay triangulation again, tested equal to \
         spade's) and falls back to a fresh spade triangulation when a triangle has inverted.",
    );
    rep.command(if quick {
        "capfilm study performance --quick"
    } else {
        "capfilm study performance"
    });
    rep.write(&out.join("REPORT.md"))
}
