//! The paper's claims, checked one by one against the ensembles of
//! `capfilm reproduce`, written as `CLAIMS.md`: for each claim our numbers
//! (mean ± s.d. over seeds), the criterion applied and a verdict
//! (reproduced / partly / not reproduced / not run). The criteria are fixed
//! here, before the numbers are seen, and stated beside each verdict.
//! The claims on the final structures' g(r) and order (C8–C11) are in
//! [`crate::reproduce::structure_claims`].

use crate::reproduce::claim::{verdict, Claim, NOT, NOT_RUN, PARTLY, REPRODUCED};
use crate::reproduce::limits::{
    Limits, EARLY_RATE_RATIO, EARLY_WINDOW_S, IOF0_MAX, IOF_CLOSE_TO_ONE, LATE_WINDOW_S, LITTLE,
    NBL0_MIN, NBL_LOW, Z_LITTLE,
};
use crate::reproduce::options::ReproduceOptions;
use crate::reproduce::protocol::PROTOCOL;
use crate::reproduce::results::{interp, SystemResult};
use crate::reproduce::structure_claims::{binary_order, rdf_binary, rdf_mono};
use capfilm::ensemble::{z_score, Stat};
use capfilm::error::Result;
use serde::Serialize;

/// The template of CLAIMS.md (rendered from a [`ClaimsReport`]).
pub const TEMPLATE: &str = include_str!("CLAIMS.md.j2");

fn find<'a>(s: &'a [SystemResult], name: &str) -> Option<&'a SystemResult> {
    s.iter().find(|x| x.name == name)
}

fn us(t: f64) -> String {
    format!("{:.3} µs", 1e6 * t)
}

fn tstat(s: &Stat) -> String {
    format!("{:.3} ± {:.3} µs", 1e6 * s.mean, 1e6 * s.sd)
}

/// Start values, direction and early speed of IOF and NBL for `systems`.
fn trends(id: &str, label: &str, systems: &[&SystemResult]) -> Vec<Claim> {
    let mut out = Vec::new();
    if systems.is_empty() {
        for (k, what) in ["start values", "directions", "fast then slow"]
            .iter()
            .enumerate()
        {
            out.push(Claim {
                id: format!("{id}{}", k + 1),
                paper: format!("{label}: {what}"),
                ours: "(systems not run)".into(),
                criterion: String::new(),
                verdict: NOT_RUN.into(),
            });
        }
        return out;
    }
    // start values
    let ok: Vec<bool> = systems
        .iter()
        .map(|s| s.initial.iof.mean < IOF0_MAX && s.initial.nbl.mean > NBL0_MIN)
        .collect();
    out.push(Claim {
        id: format!("{id}1"),
        paper: format!("{label}: IOF starts at 0 and NBL at 1 (dispersed particles)."),
        ours: systems
            .iter()
            .map(|s| {
                format!(
                    "{}: IOF(0) = {}, NBL(0) = {}",
                    s.name,
                    s.initial.iof.pm(4),
                    s.initial.nbl.pm(4)
                )
            })
            .collect::<Vec<_>>()
            .join("; "),
        criterion: format!("IOF(0) < {IOF0_MAX} and NBL(0) > {NBL0_MIN} (random placement at coverage 0.05 leaves a few particles within the bond tolerance)"),
        verdict: verdict(ok.iter().all(|&b| b), ok.iter().any(|&b| b)),
    });
    // directions (erratum 4)
    let dir: Vec<bool> = systems
        .iter()
        .map(|s| s.fin.iof.mean > s.initial.iof.mean && s.fin.nbl.mean < s.initial.nbl.mean)
        .collect();
    out.push(Claim {
        id: format!("{id}2"),
        paper: format!("{label}: in the first microsecond IOF decreased and NBL increased (paper's text; docs/DESIGN.md §9 erratum 4: with IOF starting at 0 and NBL at 1 they can only increase and decrease)."),
        ours: systems
            .iter()
            .map(|s| {
                format!(
                    "{}: IOF 0 → {:.3} at 1 µs → {:.3} at the end; NBL 1 → {:.3} at 1 µs → {:.3}",
                    s.name, s.plateau.iof_1us, s.fin.iof.mean, s.plateau.nbl_1us, s.fin.nbl.mean
                )
            })
            .collect::<Vec<_>>()
            .join("; "),
        criterion: "the text as printed is not reproduced (it cannot be); the corrected statement (IOF increases, NBL decreases) is checked: final mean above / below the initial one".into(),
        verdict: if dir.iter().all(|&b| b) {
            format!("{NOT} as printed; corrected form {REPRODUCED}")
        } else {
            NOT.into()
        },
    });
    // fast, then slow: mean rate over [0, t1] against the mean rate over
    // [t1, t2], t1 = 1 µs and t2 = 10 µs (or t_end/10 and t_end for runs
    // shorter than 10 µs)
    let window = |s: &SystemResult| {
        let t_end = s.plateau.t_end_s;
        (EARLY_WINDOW_S.min(t_end / 10.0), LATE_WINDOW_S.min(t_end))
    };
    let fast: Vec<(f64, f64, bool)> = systems
        .iter()
        .map(|s| {
            let (t1, t2) = window(s);
            let c = &s.curves;
            let at = |y: &[(f64, f64)], t: f64| {
                let m: Vec<f64> = y.iter().map(|p| p.0).collect();
                interp(&c.t_s, &m, t)
            };
            let early = (at(&c.iof, t1) - s.initial.iof.mean) / t1;
            let late = (at(&c.iof, t2) - at(&c.iof, t1)) / (t2 - t1);
            let early_n = (s.initial.nbl.mean - at(&c.nbl, t1)) / t1;
            let late_n = (at(&c.nbl, t1) - at(&c.nbl, t2)) / (t2 - t1);
            let (ri, rn) = (early / late, early_n / late_n);
            (ri, rn, ri > EARLY_RATE_RATIO && rn > EARLY_RATE_RATIO)
        })
        .collect();
    let (t1, t2) = systems
        .first()
        .map_or((EARLY_WINDOW_S, LATE_WINDOW_S), |s| window(s));
    out.push(Claim {
        id: format!("{id}3"),
        paper: format!("{label}: IOF and NBL change fast in the first microsecond and then slowly."),
        ours: systems
            .iter()
            .zip(&fast)
            .map(|(s, f)| {
                format!(
                    "{}: mean rate in [0, {}] over mean rate in [{}, {}] = {:.1} (IOF), {:.1} (NBL)",
                    s.name, us(t1), us(t1), us(t2), f.0, f.1
                )
            })
            .collect::<Vec<_>>()
            .join("; "),
        criterion: format!("mean rate of change over [0, {}] at least {EARLY_RATE_RATIO}× that over [{}, {}], for IOF and NBL", us(t1), us(t1), us(t2)),
        verdict: verdict(fast.iter().all(|f| f.2), fast.iter().any(|f| f.2)),
    });
    out
}

fn final_close(id: &str, label: &str, systems: &[&SystemResult]) -> Claim {
    if systems.is_empty() {
        return Claim {
            id: id.into(),
            paper: label.into(),
            ours: "(systems not run)".into(),
            criterion: String::new(),
            verdict: NOT_RUN.into(),
        };
    }
    let ok: Vec<bool> = systems
        .iter()
        .map(|s| s.fin.iof.mean > IOF_CLOSE_TO_ONE && s.fin.nbl.mean < NBL_LOW)
        .collect();
    Claim {
        id: id.into(),
        paper: label.into(),
        ours: systems
            .iter()
            .map(|s| {
                format!(
                    "{} at {}: IOF = {}, NBL = {}, |ψ6| local = {}, {} clusters (largest {:.0}); plateau {} (IOF changed {:.1} %, NBL {:.1} % over the last decade)",
                    s.name,
                    us(s.plateau.t_end_s),
                    s.fin.iof.pm(3),
                    s.fin.nbl.pm(3),
                    s.fin.psi6_local.pm(3),
                    s.fin.clusters.pm(1),
                    s.fin.largest_cluster.mean,
                    if s.plateau.met { "reached" } else { "not reached" },
                    100.0 * s.plateau.iof_rel_change_last_decade,
                    100.0 * s.plateau.nbl_rel_change_last_decade
                )
            })
            .collect::<Vec<_>>()
            .join("; "),
        criterion: format!(
            "final IOF > {IOF_CLOSE_TO_ONE} and NBL < {NBL_LOW} (ensemble mean) at our end time"
        ),
        verdict: verdict(ok.iter().all(|&b| b), ok.iter().any(|&b| b)),
    }
}

/// Largest pairwise difference of a statistic among systems, with its z.
fn spread(systems: &[&SystemResult], get: &dyn Fn(&SystemResult) -> Stat) -> (f64, f64, String) {
    let mut worst = (0.0, 0.0, String::new());
    for a in 0..systems.len() {
        for b in a + 1..systems.len() {
            let (sa, sb) = (get(systems[a]), get(systems[b]));
            let d = (sa.mean - sb.mean).abs();
            if d >= worst.0 {
                worst = (
                    d,
                    z_score(&sa, &sb),
                    format!("{} vs {}", systems[a].name, systems[b].name),
                );
            }
        }
    }
    worst
}

fn little_difference(id: &str, label: &str, systems: &[&SystemResult]) -> Claim {
    if systems.len() < 2 {
        return Claim {
            id: id.into(),
            paper: label.into(),
            ours: "(fewer than two systems run)".into(),
            criterion: String::new(),
            verdict: NOT_RUN.into(),
        };
    }
    let (di, zi, wi) = spread(systems, &|s| s.fin.iof);
    let (dn, zn, wn) = spread(systems, &|s| s.fin.nbl);
    let small = |d: f64, z: f64| d < LITTLE && z < Z_LITTLE;
    let practical = |d: f64| d < LITTLE;
    let v = if small(di, zi) && small(dn, zn) {
        REPRODUCED.to_string()
    } else if practical(di) && practical(dn) {
        format!("{PARTLY} (differences below {LITTLE} but beyond {Z_LITTLE} standard errors)")
    } else if practical(di) || practical(dn) {
        PARTLY.into()
    } else {
        NOT.into()
    };
    Claim {
        id: id.into(),
        paper: label.into(),
        ours: format!(
            "largest difference of final means: IOF {di:.3} ({wi}, z = {zi:.1}), NBL {dn:.3} ({wn}, z = {zn:.1}); finals: {}",
            systems
                .iter()
                .map(|s| format!("{} IOF {} NBL {}", s.name, s.fin.iof.pm(3), s.fin.nbl.pm(3)))
                .collect::<Vec<_>>()
                .join(", ")
        ),
        criterion: format!(
            "every pairwise difference of final means below {LITTLE} and within {Z_LITTLE} standard errors (z < {Z_LITTLE})"
        ),
        verdict: v,
    }
}

fn size_claims(mono: &[&SystemResult]) -> Vec<Claim> {
    let mut out = vec![little_difference(
        "C5",
        "Particle size has little effect on the final structure (mono 80, 100, 120 nm).",
        mono,
    )];
    let paper = "Larger particles reach equilibrium sooner.";
    if mono.len() < 2 {
        out.push(Claim {
            id: "C6".into(),
            paper: paper.into(),
            ours: "(fewer than two mono systems run)".into(),
            criterion: String::new(),
            verdict: NOT_RUN.into(),
        });
        return out;
    }
    let mut sorted: Vec<&&SystemResult> = mono.iter().collect();
    sorted.sort_by(|a, b| a.mean_diameter_m.total_cmp(&b.mean_diameter_m));
    let decreasing =
        |get: &dyn Fn(&SystemResult) -> f64| sorted.windows(2).all(|w| get(w[1]) < get(w[0]));
    let sooner_iof = decreasing(&|s| s.plateau.t90_iof_s.mean);
    let sooner_nbl = decreasing(&|s| s.plateau.t90_nbl_s.mean);
    let sooner_50 = decreasing(&|s| s.plateau.t50_iof_s.mean);
    let n = [sooner_iof, sooner_nbl, sooner_50]
        .iter()
        .filter(|&&b| b)
        .count();
    out.push(Claim {
        id: "C6".into(),
        paper: paper.into(),
        ours: sorted
            .iter()
            .map(|s| {
                format!(
                    "{}: t50(IOF) = {}, t90(IOF) = {}, t90(NBL) = {}",
                    s.name,
                    tstat(&s.plateau.t50_iof_s),
                    tstat(&s.plateau.t90_iof_s),
                    tstat(&s.plateau.t90_nbl_s)
                )
            })
            .collect::<Vec<_>>()
            .join("; "),
        criterion: "times for each seed's IOF (NBL) to cover 50 % / 90 % of its change up to our end time must decrease with particle size (3 orderings checked); note these are relative to the end state, which is not a plateau where C4 says so".into(),
        verdict: verdict(n == 3, n > 0),
    });
    out
}

/// One system's row of the CLAIMS.md table.
#[derive(Clone, Debug, Serialize)]
pub struct SystemRow {
    pub name: String,
    /// End time, µs.
    pub t_end_us: f64,
    pub iof: Stat,
    pub nbl: Stat,
    pub iof_rel_change_last_decade: f64,
    pub nbl_rel_change_last_decade: f64,
    pub plateau_met: bool,
}

/// Everything CLAIMS.md shows (rendered from [`TEMPLATE`]).
#[derive(Clone, Debug, Serialize)]
pub struct ClaimsReport {
    pub systems: Vec<SystemRow>,
    pub seeds: usize,
    /// Particles per system (of the first system; 0 when none ran).
    pub particles: usize,
    /// End time of the first system, µs (`None` when none ran).
    pub t_end_us: Option<f64>,
    pub wall_s: f64,
    pub threads: usize,
    /// The protocol overrides, space-separated, and the user's `--set`s.
    pub protocol: String,
    pub sets: String,
    pub limits: Limits,
    pub claims: Vec<Claim>,
}

/// Check every claim against `systems`.
pub fn check(systems: &[SystemResult]) -> Vec<Claim> {
    let mono: Vec<&SystemResult> = systems.iter().filter(|s| !s.binary).collect();
    let binary: Vec<&SystemResult> = systems.iter().filter(|s| s.binary).collect();
    let mut claims = Vec::new();
    claims.extend(trends("C1.", "Mono", &mono));
    claims.push(final_close(
        "C4",
        "Final IOF close to 1 and final NBL low for all three mono sizes.",
        &mono,
    ));
    claims.extend(size_claims(&mono));
    let mut bin = trends("C7.", "Binary", &binary);
    bin.push(final_close(
        "C7.4",
        "Binary systems follow the same trends: final IOF close to 1, NBL low.",
        &binary,
    ));
    bin.push(little_difference(
        "C7.5",
        "Little difference among the three binary systems.",
        &binary,
    ));
    claims.extend(bin);
    claims.push(rdf_mono(find(systems, "mono-100nm")));
    claims.extend(rdf_binary(&binary, find(systems, "mono-100nm")));
    claims.extend(binary_order(&binary));
    claims
}

/// The CLAIMS.md result: the claims of `systems` and the table beside them.
pub fn report(systems: &[SystemResult], opts: &ReproduceOptions, wall_s: f64) -> ClaimsReport {
    ClaimsReport {
        systems: systems
            .iter()
            .map(|s| SystemRow {
                name: s.name.clone(),
                t_end_us: 1e6 * s.plateau.t_end_s,
                iof: s.fin.iof,
                nbl: s.fin.nbl,
                iof_rel_change_last_decade: s.plateau.iof_rel_change_last_decade,
                nbl_rel_change_last_decade: s.plateau.nbl_rel_change_last_decade,
                plateau_met: s.plateau.met,
            })
            .collect(),
        seeds: opts.seeds,
        particles: systems.first().map_or(0, |s| s.n),
        t_end_us: systems.first().map(|s| 1e6 * s.plateau.t_end_s),
        wall_s,
        threads: rayon::current_num_threads(),
        protocol: PROTOCOL.join(" "),
        sets: opts.sets.join(" "),
        limits: Limits::new(),
        claims: check(systems),
    }
}

/// Render CLAIMS.md from `report`.
pub fn render(report: &ClaimsReport) -> Result<String> {
    crate::template::render("CLAIMS.md.j2", TEMPLATE, report)
}
