//! The claims of `capfilm reproduce` on the final structures' g(r) and
//! order (C8–C11): the mono 100 nm peaks, the binary peaks against the mono
//! system, and the order of the three binary systems. Part of `CLAIMS.md`
//! (assembled in `claims`), with the same verdict words
//! ([`crate::reproduce::claim`]) and criteria style.

use crate::reproduce::claim::{verdict, Claim, NOT, NOT_RUN, PARTLY, REPRODUCED};
use crate::reproduce::limits::{
    CONTACT_HEIGHT_MIN, CONTACT_POS_TOL, PARTIAL_HEIGHT_MIN, PARTIAL_POS_TOL, SHELL_HEIGHT_MIN,
    Z_ORDER,
};
use crate::reproduce::rdf::SECOND_SHELL;
use crate::reproduce::results::SystemResult;
use capfilm::ensemble::{z_score, Stat};

pub(super) fn rdf_mono(s: Option<&SystemResult>) -> Claim {
    let paper = "Mono 100 nm g(r): a sharp peak at r/d ≈ 1, a split second peak between 1.5 and 2 (√3 and 2), peaks between 2.5 and 3.";
    let Some(s) = s else {
        return Claim {
            id: "C8".into(),
            paper: paper.into(),
            ours: "(mono-100nm not run)".into(),
            criterion: String::new(),
            verdict: NOT_RUN.into(),
        };
    };
    let m = &s.rdf;
    let sharp = m.first.height.mean > CONTACT_HEIGHT_MIN
        && (m.first.pos.mean - 1.0).abs() < CONTACT_POS_TOL;
    let split = 2 * m.split_resolved_seeds > s.seeds
        && m.sqrt3.height.mean > SHELL_HEIGHT_MIN
        && m.two.height.mean > SHELL_HEIGHT_MIN;
    let third = m.third.height.mean > SHELL_HEIGHT_MIN;
    let n = [sharp, split, third].iter().filter(|&&b| b).count();
    Claim {
        id: "C8".into(),
        paper: paper.into(),
        ours: format!(
            "first peak at r/d = {} (height {}, FWHM {}); √3 peak at {} (height {}, FWHM {}), 2 peak at {} (height {}, FWHM {}), dip between {} — split resolved in {} of {} seeds; third shell maximum {} at {} (seed-mean maxima at {:?})",
            m.first.pos.pm(3), m.first.height.pm(2), m.first.fwhm.pm(3),
            m.sqrt3.pos.pm(3), m.sqrt3.height.pm(2), m.sqrt3.fwhm.pm(3),
            m.two.pos.pm(3), m.two.height.pm(2), m.two.fwhm.pm(3),
            m.split_dip.pm(2), m.split_resolved_seeds, s.seeds,
            m.third.height.pm(2), m.third.pos.pm(2),
            m.maxima_third_shell.iter().map(|x| (x * 100.0).round() / 100.0).collect::<Vec<_>>()
        ),
        criterion: format!("contact peak within {CONTACT_POS_TOL} of 1 and higher than {CONTACT_HEIGHT_MIN}; √3 and 2 maxima both above {SHELL_HEIGHT_MIN} with a dip below both in most seeds; third-shell maximum above {SHELL_HEIGHT_MIN}"),
        verdict: verdict(n == 3, n > 0),
    }
}

pub(super) fn rdf_binary(binary: &[&SystemResult], mono: Option<&SystemResult>) -> Vec<Claim> {
    let paper = "Binary g(r): three peaks near r/d̄ = 1 (small–small, small–large, large–large) and weaker later peaks than in the mono system.";
    if binary.is_empty() {
        return vec![Claim {
            id: "C9".into(),
            paper: paper.into(),
            ours: "(binary systems not run)".into(),
            criterion: String::new(),
            verdict: NOT_RUN.into(),
        }];
    }
    let mut parts = Vec::new();
    let mut three_partial = 0;
    let mut three_total = 0;
    let mut weaker = 0;
    for s in binary {
        let m = &s.rdf;
        let at_expected = m
            .partials
            .iter()
            .filter(|p| {
                (p.peak.pos.mean - p.expected_pos).abs() < PARTIAL_POS_TOL
                    && p.peak.height.mean > PARTIAL_HEIGHT_MIN
            })
            .count();
        if at_expected == 3 {
            three_partial += 1;
        }
        if m.maxima_near_contact.len() >= 3 {
            three_total += 1;
        }
        let weaker_here = mono.is_some_and(|mo| {
            m.second_shell_max.mean < mo.rdf.second_shell_max.mean
                && z_score(&m.second_shell_max, &mo.rdf.second_shell_max) > Z_ORDER
        });
        if weaker_here {
            weaker += 1;
        }
        parts.push(format!(
            "{}: partial contact peaks {}; maxima of the total g near contact at {:?}; second-shell maximum {}",
            s.name,
            m.partials
                .iter()
                .map(|p| format!(
                    "{} at {} (expected {:.3}, height {})",
                    p.name,
                    p.peak.pos.pm(3),
                    p.expected_pos,
                    p.peak.height.pm(1)
                ))
                .collect::<Vec<_>>()
                .join(", "),
            m.maxima_near_contact
                .iter()
                .map(|x| (x * 1000.0).round() / 1000.0)
                .collect::<Vec<_>>(),
            m.second_shell_max.pm(2)
        ));
    }
    if let Some(mo) = mono {
        parts.push(format!(
            "mono-100nm second-shell maximum {}",
            mo.rdf.second_shell_max.pm(2)
        ));
    }
    let nb = binary.len();
    vec![
        Claim {
            id: "C9a".into(),
            paper: "Binary g(r): three peaks near r/d̄ = 1 (small–small, small–large, large–large).".into(),
            ours: parts.join("; "),
            criterion: format!("each partial's contact peak within {PARTIAL_POS_TOL} of 2R_a/d̄, (R_a+R_b)/d̄, 2R_b/d̄ and higher than {PARTIAL_HEIGHT_MIN} (separation of the three peaks: reproduced for {three_partial} of {nb} systems); the total g shows three resolved maxima in [0.75, 1.3] for {three_total} of {nb} systems"),
            verdict: if three_partial == nb && three_total == nb {
                REPRODUCED.into()
            } else if three_partial > 0 {
                format!("{PARTLY} (the partials separate the three contact distances; the total g resolves them in {three_total} of {nb} systems)")
            } else {
                NOT.into()
            },
        },
        Claim {
            id: "C9b".into(),
            paper: "Binary g(r): weaker later peaks than in the mono system.".into(),
            ours: parts.last().cloned().unwrap_or_default(),
            criterion: format!("second-shell maximum of g (r/d̄ in [{}, {}]) below mono-100nm's with z > {Z_ORDER}", SECOND_SHELL.0, SECOND_SHELL.1),
            verdict: if mono.is_none() { NOT_RUN.into() } else { verdict(weaker == nb, weaker > 0) },
        },
    ]
}

fn order_line(s: &SystemResult) -> String {
    format!(
        "{}: IOF {}, NBL {}, local |ψ6| {}, global |ψ6| {}, second-shell max {}",
        s.name,
        s.fin.iof.pm(3),
        s.fin.nbl.pm(3),
        s.fin.psi6_local.pm(3),
        s.fin.psi6.pm(3),
        s.rdf.second_shell_max.pm(2)
    )
}

/// A named order measure: how to read it and whether higher means more order.
type Measure = (&'static str, fn(&SystemResult) -> Stat, bool);

pub(super) fn binary_order(binary: &[&SystemResult]) -> Vec<Claim> {
    let (Some(a), Some(b), Some(c)) = (
        binary.iter().find(|s| s.name == "binary-80-100nm"),
        binary.iter().find(|s| s.name == "binary-100-120nm"),
        binary.iter().find(|s| s.name == "binary-80-120nm"),
    ) else {
        return vec![Claim {
            id: "C10".into(),
            paper: "80–120 less ordered than 80–100 and 100–120; 80–100 and 100–120 similar."
                .into(),
            ours: "(not all three binary systems run)".into(),
            criterion: String::new(),
            verdict: NOT_RUN.into(),
        }];
    };
    let measures: [Measure; 4] = [
        ("IOF", |s| s.fin.iof, true),
        ("NBL", |s| s.fin.nbl, false),
        ("local |ψ6|", |s| s.fin.psi6_local, true),
        ("second-shell max of g", |s| s.rdf.second_shell_max, true),
    ];
    let mut less = 0;
    let mut similar = 0;
    let mut lines = Vec::new();
    for (name, get, higher_is_order) in measures {
        let (sa, sb, sc) = (get(a), get(b), get(c));
        let lower_than = |x: &Stat, y: &Stat| {
            let worse = if higher_is_order {
                x.mean < y.mean
            } else {
                x.mean > y.mean
            };
            worse && z_score(x, y) > Z_ORDER
        };
        if lower_than(&sc, &sa) && lower_than(&sc, &sb) {
            less += 1;
        }
        if z_score(&sa, &sb) < Z_ORDER {
            similar += 1;
        }
        lines.push(format!(
            "{name}: 80–120 vs 80–100 z = {:.1}, vs 100–120 z = {:.1}; 80–100 vs 100–120 z = {:.1}",
            z_score(&sc, &sa),
            z_score(&sc, &sb),
            z_score(&sa, &sb)
        ));
    }
    let detail = format!(
        "{}; {}; {}. {}",
        order_line(a),
        order_line(b),
        order_line(c),
        lines.join("; ")
    );
    vec![
        Claim {
            id: "C10".into(),
            paper: "The 80–120 nm system is less ordered than 80–100 and 100–120.".into(),
            ours: detail.clone(),
            criterion: format!("80–120 less ordered than both others with z > {Z_ORDER}, counted over 4 measures (IOF, NBL, local |ψ6|, second-shell maximum of g)"),
            verdict: format!("{} ({less} of 4 measures)", verdict(less >= 3, less >= 1)),
        },
        Claim {
            id: "C11".into(),
            paper: "80–100 and 100–120 are similar.".into(),
            ours: "see C10".into(),
            criterion: format!("80–100 vs 100–120 within z < {Z_ORDER} on the same 4 measures"),
            verdict: format!("{} ({similar} of 4 measures)", verdict(similar == 4, similar >= 2)),
        },
    ]
}
