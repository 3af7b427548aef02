//! `capfilm study performance --lammps`: LAMMPS and capfilm's fixed-step
//! path (the paper's scheme: velocity Verlet with the damping split,
//! Δt = 1e-10 s) side by side in the same run, on the same scene, N and
//! number of steps (issue 16, part 1), plus the named per-step floor
//! (`performance::floor`, part 3) against the scheme's step.
//!
//! Runs are interleaved round by round (every configuration once per
//! round, `REPEATS` rounds; medians), so a change of the machine's load
//! falls on all of them alike. Configurations: 1 rank / 1 thread each, and
//! each code's best here: LAMMPS on 2 MPI ranks or 2 OpenMP threads, capfilm
//! with a 2-thread rayon pool. Wall times are of the whole command: LAMMPS
//! from process start to exit (reading the table and data included),
//! capfilm's `run` code path (set-up, steps, the scene's 20 outputs with
//! structure analysis, final files) in this process.
//!
//! Writes `LAMMPS.md`, `lammps.csv`, `lammps.json` and the generated LAMMPS
//! input, data file and table (`lammps/in.capfilm`, `capfilm.data`,
//! `capfilm.table`) into the study directory. Without LAMMPS the
//! report says so and how to install it, and the capfilm and floor parts
//! still run.

use crate::performance::floor::{Floor, FloorTiming, FLOOR_N};
use crate::performance::lammps::{AnchorScene, Lammps, CUTOFF_M, INSTALL_HINT, LAMMPS_WHEEL};
use crate::performance::scaling::scaling_point;
use crate::StudyOptions;
use capfilm::ensemble::median;
use capfilm::error::{Error, Result};
use capfilm::init::clustered::paper_scene;
use capfilm::run;
use serde::Serialize;
use serde_json::json;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Rounds of the interleaved runs (full study).
const REPEATS: usize = 3;

/// One timed run.
#[derive(Clone, Debug, Serialize)]
pub struct Timed {
    pub code: String,
    pub config: String,
    pub round: usize,
    pub ranks: usize,
    pub threads: usize,
    pub wall_s: Option<f64>,
    /// LAMMPS's own "Loop time" (the steps alone).
    pub loop_s: Option<f64>,
    pub steps: u64,
    pub load1: f64,
    pub error: Option<String>,
}

/// Medians of one configuration.
#[derive(Clone, Debug, Serialize)]
pub struct Config {
    pub code: String,
    pub config: String,
    pub ranks: usize,
    pub threads: usize,
    pub runs: usize,
    pub wall_s: Option<f64>,
    pub loop_s: Option<f64>,
    pub particle_steps_per_s: Option<f64>,
    pub us_per_step: Option<f64>,
}

fn load1() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(f64::NAN)
}

fn load3() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

fn progress(msg: &str) {
    eprintln!("study performance --lammps: {msg}");
}

/// "Loop time of 7.9 on 1 procs for 20000 steps with 2000 atoms".
fn loop_time(text: &str) -> Option<f64> {
    text.lines()
        .find_map(|l| l.trim().strip_prefix("Loop time of "))
        .and_then(|r| r.split_whitespace().next()?.parse().ok())
}

fn run_lammps(
    l: &Lammps,
    dir: &Path,
    ranks: usize,
    threads: usize,
    steps: u64,
    round: usize,
) -> Timed {
    let config = lammps_label(ranks, threads);
    let mut t = Timed {
        code: "LAMMPS".into(),
        config,
        round,
        ranks,
        threads,
        wall_s: None,
        loop_s: None,
        steps,
        load1: load1(),
        error: None,
    };
    let start = Instant::now();
    let out = l
        .command(
            ranks,
            threads,
            &["-in", "in.capfilm", "-log", "none", "-nocite"],
        )
        .current_dir(dir)
        .output();
    let wall = start.elapsed().as_secs_f64();
    match out {
        Ok(o) if o.status.success() => {
            let text = String::from_utf8_lossy(&o.stdout);
            t.wall_s = Some(wall);
            t.loop_s = loop_time(&text);
        }
        Ok(o) => {
            let text = String::from_utf8_lossy(&o.stdout);
            let err = text
                .lines()
                .chain(String::from_utf8_lossy(&o.stderr).lines())
                .find(|s| s.contains("ERROR"))
                .map(str::to_string)
                .unwrap_or_else(|| format!("exit status {}", o.status));
            t.error = Some(err);
        }
        Err(e) => t.error = Some(format!("could not start: {e}")),
    }
    t
}

fn lammps_label(ranks: usize, threads: usize) -> String {
    match (ranks, threads) {
        (1, 1) => "1 rank".into(),
        (r, 1) => format!("{r} MPI ranks"),
        (1, t) => format!("{t} OpenMP threads"),
        (r, t) => format!("{r} ranks × {t} threads"),
    }
}

fn run_capfilm(
    r: &capfilm::scene::Resolved,
    dir: &Path,
    threads: usize,
    round: usize,
) -> Result<(Timed, Vec<u8>)> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::Solver(format!("rayon pool of {threads} threads: {e}")))?;
    let mut t = Timed {
        code: "capfilm".into(),
        config: format!("{threads} thread{}", if threads == 1 { "" } else { "s" }),
        round,
        ranks: 1,
        threads,
        wall_s: None,
        loop_s: None,
        steps: 0,
        load1: load1(),
        error: None,
    };
    let start = Instant::now();
    let rep = pool.install(|| run::run(r, dir, &mut |_| {}));
    let wall = start.elapsed().as_secs_f64();
    let mut fin = Vec::new();
    match rep {
        Ok(rep) => {
            t.wall_s = Some(wall);
            t.steps = rep.summary["steps"].as_u64().unwrap_or(0);
            fin = std::fs::read(dir.join("final.csv")).unwrap_or_default();
        }
        Err(e) => t.error = Some(e.to_string()),
    }
    Ok((t, fin))
}

fn summarise(runs: &[Timed], n: usize) -> Vec<Config> {
    let mut keys: Vec<(String, String, usize, usize)> = Vec::new();
    for r in runs {
        let k = (r.code.clone(), r.config.clone(), r.ranks, r.threads);
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .map(|(code, config, ranks, threads)| {
            let mine: Vec<&Timed> = runs
                .iter()
                .filter(|r| r.code == code && r.config == config)
                .collect();
            let mut w: Vec<f64> = mine.iter().filter_map(|r| r.wall_s).collect();
            let mut lt: Vec<f64> = mine.iter().filter_map(|r| r.loop_s).collect();
            let steps = mine.iter().map(|r| r.steps).max().unwrap_or(0);
            let wall = (!w.is_empty()).then(|| median(&mut w));
            Config {
                code,
                config,
                ranks,
                threads,
                runs: w.len(),
                wall_s: wall,
                loop_s: (!lt.is_empty()).then(|| median(&mut lt)),
                particle_steps_per_s: wall.map(|w| n as f64 * steps as f64 / w),
                us_per_step: wall.map(|w| 1e6 * w / steps.max(1) as f64),
            }
        })
        .collect()
}

fn best<'a>(cs: &'a [Config], code: &str) -> Option<&'a Config> {
    cs.iter()
        .filter(|c| c.code == code && c.wall_s.is_some())
        .min_by(|a, b| {
            a.wall_s
                .unwrap_or(f64::MAX)
                .total_cmp(&b.wall_s.unwrap_or(f64::MAX))
        })
}

fn single<'a>(cs: &'a [Config], code: &str) -> Option<&'a Config> {
    cs.iter()
        .find(|c| c.code == code && c.ranks == 1 && c.threads == 1)
}

/// The paper step (the scaling part's N = 2000 point: 300 Verlet steps on
/// the clustered configuration, rebuilds included) against the floor on
/// the same configuration, interleaved, medians.
#[derive(Clone, Debug, Serialize)]
pub struct FloorCompare {
    pub floor: FloorTiming,
    pub floor_total_us: Vec<f64>,
    pub paper_us_per_step: Vec<f64>,
    pub paper_us_median: f64,
    pub floor_us_median: f64,
    pub ratio: f64,
}

/// Measure the floor against the paper step, `rounds` interleaved rounds.
pub fn floor_compare(sets: &[String], quick: bool) -> Result<FloorCompare> {
    let (n, steps, iters, rounds) = if quick {
        (200, 50, 200, 1)
    } else {
        (FLOOR_N, 300, 2000, REPEATS)
    };
    let mut floor = Floor::paper(n, sets)?;
    let mut ft = Vec::new();
    let mut pt = Vec::new();
    let mut last = None;
    for _ in 0..rounds {
        let f = floor.time(iters, 3);
        ft.push(f.total_us);
        last = Some(f);
        let p = scaling_point(n, steps, sets)?;
        pt.push(p.us_per_step);
    }
    let floor_t = last.unwrap_or_default();
    let (mut a, mut b) = (ft.clone(), pt.clone());
    let (fm, pm) = (median(&mut a), median(&mut b));
    Ok(FloorCompare {
        floor: floor_t,
        floor_total_us: ft,
        paper_us_per_step: pt,
        paper_us_median: pm,
        floor_us_median: fm,
        ratio: pm / fm,
    })
}

/// Run the side-by-side part into `out`; returns its headline figures.
pub fn run(out: &Path, opts: &StudyOptions) -> Result<serde_json::Value> {
    let quick = opts.quick;
    let load_before = load3();
    let (n, t_end, rounds) = if quick {
        (200usize, 2e-7, 1usize)
    } else {
        (2000usize, 2e-6, REPEATS)
    };
    let mut sets = vec![
        "solver.method=verlet".to_string(),
        "solver.dt_s=1e-10".to_string(),
        format!("output.t_end_s={t_end:e}"),
    ];
    sets.extend(opts.sets.iter().cloned());
    let r = paper_scene(n, &sets)?;
    let steps = (r.scene.output.t_end_s / r.scene.solver.dt_s).round() as u64;
    let anchor = AnchorScene::from_resolved(&r)?;
    std::fs::create_dir_all(out).map_err(|e| Error::io("create the output directory", out, e))?;
    let scratch = out.join(".lammps-runs");
    // input, data and table beside the report: LAMMPS runs there (the
    // 1.6 MB table is not committed, every run writes it again)
    let lmp_dir = out.join("lammps");
    anchor.export(&lmp_dir, steps)?;

    let lammps = Lammps::find();
    match &lammps {
        Ok(l) => progress(&format!("{} at {}", l.version, l.lmp.display())),
        Err(e) => progress(&format!("{e}; {INSTALL_HINT}")),
    }
    let mut runs: Vec<Timed> = Vec::new();
    let mut finals: Vec<(usize, Vec<u8>)> = Vec::new();
    let lammps_configs: Vec<(usize, usize)> = match &lammps {
        Ok(l) if l.mpiexec.is_some() => vec![(1, 1), (2, 1), (1, 2)],
        Ok(_) => vec![(1, 1), (1, 2)],
        Err(_) => Vec::new(),
    };
    for round in 0..rounds {
        for (k, &threads) in [1usize, 2].iter().enumerate() {
            if let (Ok(l), Some(&(ranks, th))) = (&lammps, lammps_configs.get(k)) {
                let t = run_lammps(l, &lmp_dir, ranks, th, steps, round);
                log(&t);
                runs.push(t);
            }
            let (t, fin) = run_capfilm(
                &r,
                &scratch.join(format!("capfilm-{threads}")),
                threads,
                round,
            )?;
            log(&t);
            runs.push(t);
            finals.push((threads, fin));
        }
        for &(ranks, th) in lammps_configs.iter().skip(2) {
            if let Ok(l) = &lammps {
                let t = run_lammps(l, &lmp_dir, ranks, th, steps, round);
                log(&t);
                runs.push(t);
            }
        }
    }
    // bit-identical final positions for 1 and 2 threads, every round
    let identical = {
        let a: Vec<&Vec<u8>> = finals.iter().filter(|f| f.0 == 1).map(|f| &f.1).collect();
        let b: Vec<&Vec<u8>> = finals.iter().filter(|f| f.0 == 2).map(|f| &f.1).collect();
        !a.is_empty() && a.iter().chain(&b).all(|x| !x.is_empty() && *x == a[0])
    };
    progress("floor against the paper step");
    let floor = floor_compare(&opts.sets, quick)?;
    progress(&format!(
        "paper step {:.1} µs, floor {:.1} µs: {:.2}×",
        floor.paper_us_median, floor.floor_us_median, floor.ratio
    ));
    let _ = std::fs::remove_dir_all(&scratch);

    let configs = summarise(&runs, n);
    let ratio = |a: Option<&Config>, b: Option<&Config>| -> Option<f64> {
        Some(a?.particle_steps_per_s? / b?.particle_steps_per_s?)
    };
    let x_single = ratio(single(&configs, "capfilm"), single(&configs, "LAMMPS"));
    let x_best = ratio(best(&configs, "capfilm"), best(&configs, "LAMMPS"));
    let lammps_version = lammps.as_ref().map(|l| l.version.clone()).ok();
    let capfilm_version = format!("capfilm {}", env!("CARGO_PKG_VERSION"));
    let load_after = load3();
    let h = json!({
        "n": n,
        "steps": steps,
        "dt_s": r.scene.solver.dt_s,
        "rounds": rounds,
        "lammps": lammps_version,
        "lammps_missing": lammps.as_ref().err(),
        "lammps_wheel": LAMMPS_WHEEL,
        "capfilm": capfilm_version,
        "load_average_before": load_before,
        "load_average_after": load_after,
        "configs": configs,
        "capfilm_vs_lammps_1_1": x_single,
        "capfilm_vs_lammps_best": x_best,
        "capfilm_1_2_threads_bit_identical": identical,
        "table_points": anchor.table_points,
        "cutoff_m": CUTOFF_M,
        "floor": floor,
    });
    capfilm::output::summary::write_json(&out.join("lammps.json"), &h)?;
    write_csv(&out.join("lammps.csv"), &runs)?;
    write_report(
        &out.join("LAMMPS.md"),
        &h,
        &runs,
        &configs,
        &anchor,
        &floor,
        quick,
    )?;
    Ok(json!({
        "headline": headline(&h),
        "lammps": h,
    }))
}

fn log(t: &Timed) {
    progress(&format!(
        "round {} {} {}: {}{}",
        t.round + 1,
        t.code,
        t.config,
        t.wall_s.map_or("failed".into(), |w| format!("{w:.2} s")),
        t.error
            .as_deref()
            .map_or(String::new(), |e| format!(" ({e})"))
    ));
}

/// One line: the ratios of the side-by-side.
pub fn headline(h: &serde_json::Value) -> String {
    match (
        h["capfilm_vs_lammps_1_1"].as_f64(),
        h["capfilm_vs_lammps_best"].as_f64(),
    ) {
        (Some(a), Some(b)) => format!(
            "capfilm / LAMMPS particle-steps/s: {a:.2}× at 1 thread / 1 rank, {b:.2}× at each one's best; paper step / floor {:.2}×",
            h["floor"]["ratio"].as_f64().unwrap_or(f64::NAN)
        ),
        _ => format!(
            "LAMMPS not measured ({}); paper step / floor {:.2}×",
            h["lammps_missing"].as_str().unwrap_or("failed"),
            h["floor"]["ratio"].as_f64().unwrap_or(f64::NAN)
        ),
    }
}

fn write_csv(path: &Path, runs: &[Timed]) -> Result<()> {
    let mut t = String::from("code,config,round,ranks,threads,wall_s,loop_s,steps,load1,error\n");
    for r in runs {
        let _ = writeln!(
            t,
            "{},{},{},{},{},{},{},{},{},{}",
            r.code,
            r.config,
            r.round + 1,
            r.ranks,
            r.threads,
            r.wall_s.map_or(String::new(), |w| format!("{w:.4}")),
            r.loop_s.map_or(String::new(), |w| format!("{w:.4}")),
            r.steps,
            r.load1,
            r.error.as_deref().unwrap_or("").replace([',', '\n'], ";")
        );
    }
    std::fs::write(path, t).map_err(|e| Error::io("write", path, e))
}

fn f2(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| format!("{v:.2}"))
}

fn sci(x: Option<f64>) -> String {
    x.map_or("-".into(), |v| crate::report::sci(v, 2))
}

#[allow(clippy::too_many_arguments)]
fn write_report(
    path: &Path,
    h: &serde_json::Value,
    runs: &[Timed],
    configs: &[Config],
    a: &AnchorScene,
    floor: &FloorCompare,
    quick: bool,
) -> Result<()> {
    let mut t = String::new();
    let n = h["n"].as_u64().unwrap_or(0);
    let steps = h["steps"].as_u64().unwrap_or(0);
    let _ = writeln!(
        t,
        "# Performance: LAMMPS side by side, and the per-step floor\n"
    );
    let _ = writeln!(
        t,
        "Measured in one run of `capfilm study performance --lammps`{} on this machine (2 cores, shared): load average before/after {} / {}. Versions: {} ({}), {}. Scene: the paper's mono 100 nm system, N = {n} at coverage 0.05 (box side {:.4e} m), capfilm's own random initial positions (seed {}), Δt = {:e} s, {steps} steps (t_end = {} s). Each configuration ran {} time(s), interleaved round by round; the tables give medians.\n",
        if quick { " --quick" } else { "" },
        h["load_average_before"].as_str().unwrap_or("?"),
        h["load_average_after"].as_str().unwrap_or("?"),
        h["lammps"].as_str().unwrap_or("LAMMPS not installed"),
        LAMMPS_WHEEL,
        h["capfilm"].as_str().unwrap_or("capfilm"),
        a.side,
        a.seed,
        a.dt,
        crate::report::sci(a.dt * steps as f64, 1),
        h["rounds"].as_u64().unwrap_or(0),
    );
    let _ = writeln!(t, "## Side by side\n");
    if let Some(e) = h["lammps_missing"].as_str() {
        let _ = writeln!(
            t,
            "**LAMMPS is not installed here** ({e}), so this section has no LAMMPS numbers. To install it: {INSTALL_HINT}; then rerun `capfilm study performance --lammps`.\n"
        );
    }
    let _ = writeln!(
        t,
        "| code | configuration | runs | wall (s), median | LAMMPS loop time (s) | µs/step | particle-steps/s |\n| --- | --- | --- | --- | --- | --- | --- |"
    );
    for c in configs {
        let _ = writeln!(
            t,
            "| {} | {} | {} | {} | {} | {} | {} |",
            c.code,
            c.config,
            c.runs,
            f2(c.wall_s),
            f2(c.loop_s),
            c.us_per_step.map_or("-".into(), |v| format!("{v:.1}")),
            sci(c.particle_steps_per_s)
        );
    }
    let _ = writeln!(t);
    let x1 = h["capfilm_vs_lammps_1_1"].as_f64();
    let xb = h["capfilm_vs_lammps_best"].as_f64();
    if let (Some(x1), Some(xb)) = (x1, xb) {
        let bl = best(configs, "LAMMPS").map_or("?".into(), |c| c.config.clone());
        let bc = best(configs, "capfilm").map_or("?".into(), |c| c.config.clone());
        let _ = writeln!(
            t,
            "**capfilm / LAMMPS, particle-steps/s: {x1:.2}× at 1 thread / 1 rank each** (target ≥ 5×: {}); **{xb:.2}× at each one's best here** (capfilm {bc}, LAMMPS {bl}; target: ahead, {}).\n",
            if x1 >= 5.0 { "met" } else { "**not met**" },
            if xb > 1.0 { "met" } else { "**not met**" },
        );
    }
    let cores = std::thread::available_parallelism().map_or(2, |c| c.get());
    let max_load = runs.iter().map(|r| r.load1).fold(0.0, f64::max);
    if max_load > cores as f64 {
        let _ = writeln!(
            t,
            "**The 1-minute load reached {max_load:.1} on {cores} cores during these runs** (other work on the shared machine): the 2-rank and 2-thread configurations then compete for cores with other processes (MPI ranks and OpenMP threads wait for their slowest partner), so their times measure the machine's load more than the codes; the 1-rank / 1-thread ratio is the robust one.\n"
        );
    }
    let _ = writeln!(
        t,
        "capfilm's final positions with 1 and 2 threads: {}.\n",
        if h["capfilm_1_2_threads_bit_identical"].as_bool() == Some(true) {
            "bit-identical in every round"
        } else {
            "**not bit-identical**"
        }
    );
    let _ = writeln!(
        t,
        "Wall times are of the whole command: LAMMPS from process start to exit (reading the {}-point table and the data file included; its own loop time beside it), capfilm's `run` code path in this process (set-up, initial neighbour lists, the steps, the scene's {} outputs with structure analysis, the final files). capfilm's 2 threads are a rayon pool of 2; at N = {n} the force loop stays serial (its parallel path starts at 131072 pairs), so the two capfilm rows differ by noise only. LAMMPS's 2 OpenMP threads use the OPENMP package (`-sf omp`: `pair_style table/omp`; `fix brownian` has no OpenMP variant).\n",
        a.table_points,
        (a.dt * steps as f64 / 1e-7).round()
    );
    let _ = writeln!(t, "### What each code computes\n");
    let _ = writeln!(
        t,
        "- **LAMMPS** (`lammps/in.capfilm`, generated from the scene by `performance::lammps`): 2D, `units si`, `fix brownian` (overdamped: dr = F/ζ dt + sqrt(2 k_B T/ζ) dW with Gaussian variates, ζ = 6πμR = {:.4e} kg/s, T = {} K), `pair_style table linear {}` holding F = −C/r (C = 2πγQ² = {:.4e} N·m, cut at {} µm) plus the spring k (2R − r) in overlap (k = {} N/m, R = {:e} m), 0.1 µm neighbour skin.",
        a.zeta, a.temperature_k, a.table_points, a.c, CUTOFF_M * 1e6, a.spring, a.radius
    );
    let _ = writeln!(
        t,
        "- **capfilm** (the paper's scheme): inertial velocity Verlet at Δt = {:e} s with the pairwise damping split; 1/L capillary over the **Delaunay-screened** neighbours (not every pair within 2 µm), contact spring **and dashpot**, **lubrication**, **van der Waals**, Stokes drag, Brownian kicks; neighbour rebuilds by displacement.",
        a.dt
    );
    let _ = writeln!(
        t,
        "- So `fix brownian` leaves out what capfilm computes beyond 1/L + spring: inertia, lubrication, the contact dashpot, vdW and the Delaunay screening. In return LAMMPS sums 1/L over every pair within 2 µm (≈ 20 neighbours per particle at coverage 0.05 against ≈ 3 screened edges): the comparison is of the cost of one step of each code's way to run this scene, not of identical arithmetic.\n"
    );
    let _ = writeln!(t, "### Forces: LAMMPS's table against capfilm's laws\n");
    let _ = writeln!(
        t,
        "The table has N = {} nodes in r² from r_lo = {:.2} R to 2 µm (`RSQ` form, so LAMMPS uses the nodes as written), with the spring onset r = 2R on a node; r_lo lies well below R because LAMMPS's pairs do get closer than R (the unscreened 1/L sum over every pair within 2 µm squeezes clusters against the 1 N/m spring; with r_lo = R its runs stopped with \"Pair distance < table inner cutoff\" after ≈ 1650 steps). LAMMPS interpolates F/r linearly in r² between nodes; capfilm's `AnchorScene::table_force_interpolated` does the same arithmetic. The ignored test `tests/lammps.rs` (run by `.ci/run` after `scripts/lammps/install.sh`) places pairs at a few distances in LAMMPS and checks its forces against capfilm's 1/L + spring within the interpolation bound h²/8 · max|d²(F/r)/d(r²)²| · r of the bin (h the bin width in r²) plus 1e-12 relative rounding; at this N the bound is below 1e-4 of |1/L| + |spring| at every tested distance (120 nm to 1.9 µm; largest at 120 nm, 80 nm deep in overlap), and LAMMPS agrees with capfilm's arithmetic of the same interpolation to 1e-9.\n",
        a.table_points,
        a.r_lo / a.radius
    );
    let _ = writeln!(
        t,
        "## The per-step floor (named benchmark `benches/floor.rs`)\n"
    );
    let ft = &floor.floor;
    let _ = writeln!(
        t,
        "Three plain loops over prepared arrays (`performance::floor`) on the paper scene's own pairs at N = {} (the clustered configuration of the scaling part: {} pairs, {} capillary edges, {} short-range, {} damped): the conservative force pass (1/L on the edges, spring and vdW on the short-range pairs), the pairwise damping split (geometry and the exponential of each damped pair, reused while consecutive pairs share a rate, the reverse and forward half sweeps, the drag factor), and 2N normal variates (the ziggurat on `Pcg64`, as the scheme draws them) with the kick–drift update. The paper step is the scaling part's N = {} point (300 Verlet steps on the same configuration, rebuilds included), measured interleaved with the floor.\n",
        ft.n, ft.pairs, ft.capillary_pairs, ft.short_pairs, ft.damped_pairs, ft.n
    );
    let _ = writeln!(
        t,
        "| part | µs/step |\n| --- | --- |\n| floor: forces | {:.1} |\n| floor: damping split | {:.1} |\n| floor: noise + update | {:.1} |\n| **floor, total** (median of rounds) | **{:.1}** |\n| **paper step** (median of rounds) | **{:.1}** |\n| **paper step / floor** | **{:.2}×** (target ≤ 1.3×: {}) |\n",
        ft.forces_us,
        ft.damping_us,
        ft.noise_us,
        floor.floor_us_median,
        floor.paper_us_median,
        floor.ratio,
        if floor.ratio <= 1.3 {
            "met in this run's wall times, which vary up to 1.6× between repeats on this shared machine; the probe's instruction counts (`PROFILE.md`) decide"
        } else {
            "**not met**"
        }
    );
    if let Some(c) = single(configs, "capfilm").and_then(|c| c.us_per_step) {
        let _ = writeln!(
            t,
            "For scale: the side-by-side run costs {c:.1} µs per step with 1 thread, outputs included, but from the random start, where far fewer pairs are in contact or in lubrication range than in the clustered configuration of the floor (whose damping split covers {} damped pairs), so it is not a ratio to the floor.\n",
            ft.damped_pairs
        );
    }
    let _ = writeln!(
        t,
        "The floor draws 2N variates because the scheme does (one per velocity component; the issue's \"4N\" would be a scheme with separate position and velocity increments). It follows the scheme's own algorithms (exact pairwise split with the exponential reused while consecutive pairs share a rate, two half sweeps), so what it leaves out is the scheme's bookkeeping: the neighbour-rebuild check and the rebuilds, the state copies and update loops of the Verlet step, the damping cache, the noise buffer. A cheaper algorithm (fewer exponentials, skipping pairs whose rate is unchanged) could go below it.\n"
    );
    let _ = writeln!(t, "Every timed run is in `lammps.csv` (with the 1-minute load at its start); `lammps.json` has the medians.");
    std::fs::write(path, t).map_err(|e| Error::io("write", path, e))
}
