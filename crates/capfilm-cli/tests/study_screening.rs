//! `capfilm study screening` (issue 12 part 4): the quick variant of three
//! rules, checked for the numbers the decision rests on — the threshold
//! time read from its own curves, the collapse of "all", the choice by the
//! two criteria of docs/DESIGN.md §15 — not for prose.

use capfilm_studies::screening::limits::{
    COLLAPSE_OVERLAP, IOF_THRESHOLD, NBL_THRESHOLD, QUICK_PARTICLES, QUICK_SEEDS, QUICK_T_END_S,
};
use capfilm_studies::screening::{run_rules, RULES};
use capfilm_studies::StudyOptions;

#[test]
fn quick_screening_decides_from_its_own_numbers() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("screening");
    let rules: Vec<_> = RULES
        .iter()
        .copied()
        .filter(|r| ["gabriel", "line-of-sight", "all"].contains(&r.name))
        .collect();
    let opts = StudyOptions {
        quick: true,
        ..StudyOptions::default()
    };
    let r = run_rules(&out, &opts, &rules).unwrap();
    assert_eq!(r.particles, QUICK_PARTICLES);
    assert_eq!(r.rules.len(), 3);
    for rule in &r.rules {
        assert_eq!(rule.seeds.len(), QUICK_SEEDS);
        // "all" ends each seed at its collapse (output.stop_at_overlap)
        assert_eq!(rule.completed, rule.name != "all", "{}", rule.name);
        // supported ⇒ completed and not collapsed
        if rule.supported {
            assert!(rule.completed && !rule.collapsed, "{}", rule.name);
        }
        assert_eq!(rule.collapsed, rule.max_overlap.unwrap() > COLLAPSE_OVERLAP);
    }
    // pairwise superposition piles the 200 particles into each other: each
    // seed ends at the first output past the collapse overlap, before the
    // end time, with its final state there
    let all = r.rules.iter().find(|x| x.name == "all").unwrap();
    assert!(
        all.collapsed && !all.supported,
        "overlap {:?}",
        all.max_overlap
    );
    for s in &all.seeds {
        assert!(!s.completed && !s.not_run, "seed {}", s.seed);
        assert!(
            s.t_reached_s < QUICK_T_END_S,
            "seed {}: {}",
            s.seed,
            s.t_reached_s
        );
        assert!(s.max_overlap.unwrap() > COLLAPSE_OVERLAP, "seed {}", s.seed);
        assert!(
            s.error.as_deref().unwrap().contains("collapsed"),
            "{:?}",
            s.error
        );
    }
    // the screened rules keep their contacts near the spring's compression
    for name in ["gabriel", "line-of-sight"] {
        let x = r.rules.iter().find(|x| x.name == name).unwrap();
        assert!(x.max_overlap.unwrap() < COLLAPSE_OVERLAP, "{name}");
    }
    // the threshold time is the first row of curves.csv where both hold
    let mut rd = csv::Reader::from_path(out.join("curves.csv")).unwrap();
    let header: Vec<String> = rd.headers().unwrap().iter().map(String::from).collect();
    let rows: Vec<Vec<f64>> = rd
        .records()
        .map(|x| x.unwrap().iter().map(|v| v.parse().unwrap()).collect())
        .collect();
    for rule in &r.rules {
        let ki = header
            .iter()
            .position(|h| *h == format!("{}_iof", rule.name))
            .unwrap();
        let kn = header
            .iter()
            .position(|h| *h == format!("{}_nbl", rule.name))
            .unwrap();
        let first = rows
            .iter()
            .find(|row| row[ki] >= IOF_THRESHOLD && row[kn] <= NBL_THRESHOLD)
            .map(|row| row[0]);
        assert_eq!(first, rule.t_thresholds_s, "{}", rule.name);
    }
    // the choice: the supported rule closest to the paper's words
    let want = r
        .rules
        .iter()
        .filter(|x| x.supported)
        .min_by_key(|x| x.words_rank)
        .map(|x| x.name.clone());
    assert_eq!(r.choice, want);
    // screening.json is the result; REPORT.md shows its numbers
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("screening.json")).unwrap())
            .unwrap();
    assert_eq!(v["choice"], serde_json::json!(r.choice));
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    // (over the seeds that reached the end time: none of "all")
    for rule in r.rules.iter().filter(|x| x.iof.n > 0) {
        assert_eq!(
            v["rules"]
                .as_array()
                .unwrap()
                .iter()
                .find(|x| x["name"] == rule.name.as_str())
                .unwrap()["iof"]["mean"]
                .as_f64(),
            Some(rule.iof.mean)
        );
        let shown = format!("{:.3} ± {:.3}", rule.iof.mean, rule.iof.sd);
        assert!(report.contains(&shown), "{shown} not in REPORT.md");
    }
}
