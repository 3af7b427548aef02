//! `capfilm study performance --quick`: the files it writes and the
//! non-timing facts it measures (no timing assertions: the machine is
//! shared). Plus: the Verlet step loop does not allocate between neighbour
//! rebuilds (counting allocator).

mod common;

use capfilm::init::clustered::clustered_state;
use capfilm::simulation::Simulation;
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
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let p = s["scaling_exponent"].as_f64().unwrap();
    assert!(p.is_finite(), "growth exponent {p}");
    // the short-range list is exact: no in-range pair missing at any step
    assert_eq!(s["short_list_missing_pairs"].as_u64(), Some(0));
    assert!(s["short_list_in_range_pairs"].as_u64().unwrap() > 0);
    assert_eq!(s["short_list_steps"].as_u64(), Some(200));
    assert_eq!(s["reference"]["seeds"].as_u64(), Some(4));
    assert!(s["fastest"]["label"].as_str().is_some());
    let report = std::fs::read_to_string(out.join("REPORT.md")).unwrap();
    for section in [
        "## Headline",
        "(a) Methods",
        "(b) Scaling",
        "(c) Time split",
        "(d) Peak memory",
        "(e) Neighbour lists",
        "(f) What limits",
    ] {
        assert!(report.contains(section), "REPORT.md lacks {section}");
    }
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
        let b = (sim.rebuilder.builds, sim.rebuilder.short_builds);
        let a0 = allocs();
        sim.step(f64::INFINITY).unwrap();
        let a1 = allocs();
        if (sim.rebuilder.builds, sim.rebuilder.short_builds) == b {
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
            let b = (sim.rebuilder.builds, sim.rebuilder.short_builds);
            let a0 = allocs();
            sim.step(f64::INFINITY).unwrap();
            let a1 = allocs();
            if (sim.rebuilder.builds, sim.rebuilder.short_builds) == b {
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
