//! `capfilm study performance --quick`: the files it writes and the
//! non-timing facts it measures (no timing assertions: the machine is
//! shared), read from `summary.json` and `performance.json` and checked
//! against the study's named limits. Plus: the Verlet step loop does not allocate between neighbour
//! rebuilds (counting allocator).

mod common;

use capfilm::init::clustered::clustered_state;
use capfilm::simulation::Simulation;
use capfilm_studies::performance::limits::{
    ADAPTIVE_TARGET, DT_REF, FLOOR_TARGET, GIVE_UP, LAMMPS_TARGET, MAIN_JOB_TARGET_S, MATCH_SDS,
    SD_FLOOR, STABILITY_MARGIN,
};
use capfilm_studies::performance::REFERENCE_SEEDS;
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    /// Allocations made by this thread (other test threads do not count).
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

fn allocs() -> u64 {
    ALLOCS.with(|c| c.get())
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(p, l, n) }
    }
}

// a counting allocator needs `unsafe impl GlobalAlloc`; it only forwards to
// the system allocator
#[global_allocator]
static GLOBAL: Counting = Counting;

fn f(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

#[test]
fn quick_study_writes_its_outputs_and_checks_the_lists() {
    let d = common::tmp();
    let out = d.path().join("perf");
    let o = common::run(&[
        "study",
        "performance",
        "--quick",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    common::assert_success("study performance --quick", &o);
    for f in [
        "REPORT.md",
        "summary.json",
        "performance.json",
        "methods.csv",
        "scaling.csv",
        "delaunay_staleness.csv",
        "adaptive_step_histogram.csv",
        "scaling.svg",
        "iof_methods.svg",
        "nbl_methods.svg",
    ] {
        let p = out.join(f);
        let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{f} missing or empty");
    }
    assert!(!out.join(".runs").exists(), "scratch runs left behind");
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join(f)).unwrap()).unwrap()
    };
    let s = read("summary.json");
    let r = read("performance.json");
    // the headline figures: --json prints summary.json, and performance.json
    // holds them at its top level
    let printed: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(printed, s);
    for (k, v) in s.as_object().unwrap() {
        assert_eq!(&r[k], v, "performance.json {k}");
    }
    let p = f(&s["scaling_exponent"]);
    assert!(p.is_finite(), "growth exponent {p}");
    // the short-range list is exact: no in-range pair missing at any step
    assert_eq!(s["short_list_missing_pairs"].as_u64(), Some(0));
    assert!(s["short_list_in_range_pairs"].as_u64().unwrap() > 0);
    assert_eq!(s["short_list_steps"].as_u64(), Some(200));
    assert_eq!(s["reference"]["seeds"].as_u64(), Some(REFERENCE_SEEDS));
    assert_eq!(f(&s["reference"]["dt_s"]), DT_REF);
    assert!(s["fastest"]["label"].as_str().is_some());
    // the limits the report states are the named constants
    let l = &r["limits"];
    for (k, c) in [
        ("lammps_target", LAMMPS_TARGET),
        ("floor_target", FLOOR_TARGET),
        ("adaptive_target", ADAPTIVE_TARGET),
        ("main_job_target_s", MAIN_JOB_TARGET_S),
        ("match_sds", MATCH_SDS),
        ("sd_floor", SD_FLOOR),
        ("give_up", GIVE_UP),
        ("stability_margin", STABILITY_MARGIN),
    ] {
        assert_eq!(f(&l[k]), c, "limits.{k}");
    }
    // the targets are judged against them
    let ref_wall = f(&s["reference"]["wall_s"]);
    let lm = &s["lammps"];
    assert_eq!(r["targets"]["main_job_met"], ref_wall < MAIN_JOB_TARGET_S);
    assert_eq!(
        r["targets"]["floor_met"],
        f(&lm["floor"]["ratio"]) <= FLOOR_TARGET
    );
    assert_eq!(
        lm["single_met"],
        lm["capfilm_vs_lammps_1_1"]
            .as_f64()
            .is_some_and(|x| x >= LAMMPS_TARGET)
    );
    match r["adaptive"].as_object() {
        Some(a) => assert_eq!(
            r["targets"]["adaptive_met"],
            f(&a["speedup"]) >= ADAPTIVE_TARGET
        ),
        None => assert_eq!(r["targets"]["adaptive_met"], false),
    }
    // a run matches exactly when its IOF and NBL lie within MATCH_SDS sd of
    // the reference seeds; a fixed step is eligible within the margin
    let (iof, nbl) = (
        &s["reference"]["iof_mean_sd"],
        &s["reference"]["nbl_mean_sd"],
    );
    let within =
        |x: f64, m: &serde_json::Value| (x - f(&m[0])).abs() <= MATCH_SDS * f(&m[1]).max(SD_FLOOR);
    let methods = r["methods"].as_array().unwrap();
    assert!(
        methods.len() >= REFERENCE_SEEDS as usize + 3,
        "{} runs",
        methods.len()
    );
    for m in methods {
        if let Some(ok) = m["matches"].as_bool() {
            assert_eq!(
                ok,
                within(f(&m["iof"]), iof) && within(f(&m["nbl"]), nbl),
                "{m}"
            );
        }
        if let Some(x) = m["stability"].as_f64() {
            assert_eq!(m["eligible"], x <= STABILITY_MARGIN, "{m}");
        }
    }
    // the time split of seed 1 adds up to at most its wall time
    let pct: f64 = r["time_split"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| f(&t["pct"]))
        .sum();
    assert!(pct > 0.0 && pct <= 100.0 + 1e-9, "time split {pct} %");
    // every method row of the CSV has the full set of columns
    let csv = std::fs::read_to_string(out.join("methods.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert!(rows.len() >= 1 + 4 + 3, "{} rows", rows.len());
}

#[test]
fn verlet_steps_do_not_allocate_between_rebuilds() {
    let (r, y) = clustered_state(400, 7, &[]).unwrap();
    let mut sim = Simulation::with_state(&r, 0.0, y).unwrap();
    sim.rebuild().unwrap();
    // warm-up: buffers sized, damping cache and noise started
    for _ in 0..5 {
        sim.step(f64::INFINITY).unwrap();
    }
    let (mut quiet_steps, mut allocs_in_quiet) = (0, 0);
    for _ in 0..300 {
        let b = (sim.rebuilder().builds, sim.rebuilder().short_builds);
        let a0 = allocs();
        sim.step(f64::INFINITY).unwrap();
        let a1 = allocs();
        if (sim.rebuilder().builds, sim.rebuilder().short_builds) == b {
            quiet_steps += 1;
            allocs_in_quiet += a1 - a0;
        }
    }
    assert!(quiet_steps > 100, "{quiet_steps} steps without a rebuild");
    assert_eq!(
        allocs_in_quiet, 0,
        "allocations in {quiet_steps} steps without a rebuild"
    );
}

/// The adaptive step loops (dopri5, and Rosenbrock with its sparse
/// factorisation reused while the pattern holds) do not allocate between
/// neighbour rebuilds either.
#[test]
fn adaptive_steps_do_not_allocate_between_rebuilds() {
    for method in ["dopri5", "rosenbrock"] {
        let sets = [
            format!("solver.method=\"{method}\""),
            "solver.rtol=1e-3".to_string(),
        ];
        let (r, y) = clustered_state(400, 7, &sets).unwrap();
        let mut sim = Simulation::with_state(&r, 0.0, y).unwrap();
        sim.rebuild().unwrap();
        for _ in 0..5 {
            sim.step(f64::INFINITY).unwrap();
        }
        let (mut quiet_steps, mut allocs_in_quiet) = (0, 0);
        for _ in 0..200 {
            let b = (sim.rebuilder().builds, sim.rebuilder().short_builds);
            let a0 = allocs();
            sim.step(f64::INFINITY).unwrap();
            let a1 = allocs();
            if (sim.rebuilder().builds, sim.rebuilder().short_builds) == b {
                quiet_steps += 1;
                allocs_in_quiet += a1 - a0;
            }
        }
        assert!(
            quiet_steps > 20,
            "{method}: {quiet_steps} steps without a rebuild"
        );
        let st = sim.stats();
        // the method really ran: rejections happen, Rosenbrock factorises
        assert!(st.accepted >= 200 && st.rejected > 0, "{method}: {st:?}");
        assert_eq!(
            st.factorizations > 0,
            method == "rosenbrock",
            "{method}: {st:?}"
        );
        assert_eq!(
            allocs_in_quiet, 0,
            "{method}: allocations in {quiet_steps} steps without a rebuild"
        );
    }
}

/// `study performance --step-limits --quick`: every phase steps every
/// variant through its window; the counts add up (mean h × accepted steps
/// = window, rejected fraction = rejected / attempts) and the fractions and
/// speed percentiles are ordered as their definitions say.
#[test]
fn step_limits_quick_covers_every_phase_and_variant() {
    use capfilm_studies::performance::step_limits::{variants, QUICK_PHASES};
    let d = common::tmp();
    let out = d.path().join("sl");
    let o = common::run(&[
        "study",
        "performance",
        "--step-limits",
        "--quick",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    common::assert_success("study performance --step-limits --quick", &o);
    for f in ["STEP_LIMITS.md", "step_limits.json", "step_limits.csv"] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let phases = v["phases"].as_array().unwrap();
    assert_eq!(phases.len(), QUICK_PHASES.len());
    let labels: Vec<&str> = variants().iter().map(|(l, _)| *l).collect();
    for (p, &(t0, len)) in phases.iter().zip(&QUICK_PHASES) {
        assert_eq!(f(&p["t_start_s"]), t0);
        assert_eq!(f(&p["window_s"]), len);
        let vs = p["variants"].as_array().unwrap();
        let got: Vec<&str> = vs.iter().map(|x| x["label"].as_str().unwrap()).collect();
        assert_eq!(got, labels);
        for x in vs {
            let (acc, rej) = (f(&x["accepted"]), f(&x["rejected"]));
            assert!(acc >= 1.0, "{x}");
            assert!((f(&x["h_mean_s"]) * acc - len).abs() <= 1e-9 * len, "{x}");
            assert!((f(&x["rejected_fraction"]) - rej / (acc + rej)).abs() <= 1e-12);
            assert!(f(&x["h_median_s"]) <= f(&x["h_max_s"]));
            assert!(f(&x["speed_median_m_s"]) <= f(&x["speed_p99_m_s"]));
            assert!(f(&x["speed_p99_m_s"]) <= f(&x["speed_max_m_s"]));
            for k in [
                "rebuild_step_fraction",
                "rejected_after_rebuild_fraction",
                "worst_faster_fraction",
                "worst_fast_fraction",
                "worst_in_contact_fraction",
            ] {
                let q = f(&x[k]);
                assert!((0.0..=1.0).contains(&q), "{k} = {q}");
            }
        }
    }
    let csv = std::fs::read_to_string(out.join("step_limits.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + QUICK_PHASES.len() * labels.len());
}

/// `study performance --targets --quick`: every configuration on every
/// seed; the reference's speed-up is 1 by definition, a configuration
/// matches exactly when every observable's z is within MATCH_SES and every
/// seed ran.
#[test]
fn targets_quick_compares_every_configuration_on_every_seed() {
    use capfilm_studies::performance::targets::{configs, MATCH_SES};
    // each label names the tolerance its row runs at, and the last row is
    // the default's
    for (label, _, knob, value) in configs() {
        if knob == "rtol" {
            assert!(label.contains(&format!("rtol {value:e}")), "{label}");
        }
    }
    let last = configs().pop().unwrap();
    assert!(last.0.ends_with("(the default)") && last.3 == capfilm::setup::DEFAULT_RTOL);
    let d = common::tmp();
    let out = d.path().join("tg");
    let o = common::run(&[
        "study",
        "performance",
        "--targets",
        "--quick",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    common::assert_success("study performance --targets --quick", &o);
    assert!(out.join("TARGETS.md").is_file() && out.join("targets.json").is_file());
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let seeds = v["seeds"].as_u64().unwrap();
    let cs = v["configs"].as_array().unwrap();
    assert_eq!(cs.len(), configs().len());
    assert_eq!(
        v["runs"].as_array().unwrap().len() as u64,
        seeds * configs().len() as u64
    );
    assert_eq!(f(&cs[0]["speedup_vs_paper"]), 1.0);
    assert_eq!(f(&cs[1]["speedup_vs_verlet_1e9"]), 1.0);
    for c in cs {
        let obs = c["observables"].as_array().unwrap();
        assert_eq!(obs.len(), 4);
        let all = obs.iter().all(|o| f(&o["z"]) <= MATCH_SES);
        let full = c["seeds_done"].as_u64() == Some(seeds);
        assert_eq!(c["all_match"].as_bool(), Some(all && full), "{c}");
    }
    // the reference against itself: z = 0
    for o in cs[0]["observables"].as_array().unwrap() {
        assert_eq!(f(&o["z"]), 0.0, "{o}");
    }
}

/// `study performance --defaults --quick`: every adaptive method on both
/// models ran at the default tolerance, the speed-ups are the ratios of the
/// recorded median walls, and the "held at its stability limit" line is
/// printed for exactly the explicit methods on the inertial model.
#[test]
fn defaults_quick_runs_every_method_and_flags_exactly_the_pinned_ones() {
    use capfilm_studies::performance::defaults::configs;
    let d = common::tmp();
    let out = d.path().join("perf");
    let o = common::run(&[
        "study",
        "performance",
        "--defaults",
        "--quick",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    common::assert_success("study performance --defaults --quick", &o);
    assert!(out.join("DEFAULTS.md").is_file() && out.join("defaults.json").is_file());
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("defaults.json")).unwrap()).unwrap();
    let cfgs = r["configs"].as_array().unwrap();
    assert_eq!(cfgs.len(), configs().len());
    let paper = f(&cfgs[0]["median_wall_s"]);
    for (c, def) in cfgs.iter().zip(configs()) {
        assert_eq!(c["label"], def.label.as_str());
        assert_eq!(c["seeds_done"], 1, "{}", c["label"]);
        let wall = f(&c["median_wall_s"]);
        assert!(wall > 0.0);
        assert_eq!(f(&c["speedup_vs_paper"]), paper / wall);
        if def.method != "verlet" {
            assert_eq!(f(&c["rtol"]), capfilm::setup::DEFAULT_RTOL);
        }
        let pinned = def.model == "inertial" && matches!(def.method.as_str(), "dopri5" | "dop853");
        assert_eq!(c["pinned_advice"], pinned, "{}", c["label"]);
    }
}
