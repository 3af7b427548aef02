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
//! Writes `LAMMPS.md` (rendered from `LAMMPS.md.j2` with the typed
//! [`LammpsResult`], docs/DESIGN.md §13), `lammps.csv`, `lammps.json` (the
//! result) and the generated LAMMPS input, data file and table
//! (`lammps/in.capfilm`, `capfilm.data`, `capfilm.table`) into the study
//! directory. Without LAMMPS the report says so and how to install it, and
//! the capfilm and floor parts still run.

use crate::performance::floor::{Floor, FLOOR_N};
use crate::performance::lammps::anchor::{AnchorScene, CUTOFF_M};
use crate::performance::lammps::installation::{Lammps, INSTALL_HINT, LAMMPS_WHEEL};
use crate::performance::lammps::result::{Anchor, Config, FloorCompare, LammpsResult};
use crate::performance::limits::{Limits, FLOOR_TARGET, LAMMPS_BEST_TARGET, LAMMPS_TARGET};
use crate::performance::load::{load1, load_average as load3};
use crate::performance::scaling::scaling_point;
use crate::StudyOptions;
use capfilm::ensemble::median;
use capfilm::error::{Error, Result};
use capfilm::init::clustered::paper_scene;
use capfilm::output::atomic::write_atomic;
use capfilm::run;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// LAMMPS.md's template (Markdown with MiniJinja tags).
pub const TEMPLATE: &str = include_str!("LAMMPS.md.j2");
/// The one-line headline (`capfilm study performance --lammps` prints it).
pub const HEADLINE: &str = include_str!("headline.txt.j2");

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

/// Measure the floor against the paper step, `rounds` interleaved rounds.
pub fn floor_compare(sets: &[String], quick: bool) -> Result<FloorCompare> {
    let (n, steps, iters, rounds) = if quick {
        (200, 50, 200, 1)
    } else {
        (FLOOR_N, 300, 2000, REPEATS)
    };
    let pool = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| Error::Solver(format!("rayon pool of {threads} threads: {e}")))
    };
    let (one, two) = (pool(1)?, pool(2)?);
    let mut floor = Floor::paper(n, sets)?;
    let mut ft = Vec::new();
    let mut pt = Vec::new();
    let mut pt2 = Vec::new();
    let mut last = None;
    for _ in 0..rounds {
        let f = floor.time(iters, 3);
        ft.push(f.total_us);
        last = Some(f);
        pt.push(one.install(|| scaling_point(n, steps, sets))?.us_per_step);
        pt2.push(two.install(|| scaling_point(n, steps, sets))?.us_per_step);
    }
    let floor_t = last.unwrap_or_default();
    let (mut a, mut b, mut c) = (ft.clone(), pt.clone(), pt2.clone());
    let (fm, pm, pm2) = (median(&mut a), median(&mut b), median(&mut c));
    Ok(FloorCompare {
        floor: floor_t,
        floor_total_us: ft,
        paper_us_per_step: pt,
        paper_us_median: pm,
        floor_us_median: fm,
        ratio: pm / fm,
        paper_2_threads_us_per_step: pt2,
        paper_2_threads_us_median: pm2,
        ratio_2_threads: pm2 / fm,
    })
}

/// Run the side-by-side part into `out` (what `capfilm study performance
/// --lammps` does); returns its headline and the whole result as JSON.
pub fn run(out: &Path, opts: &StudyOptions) -> Result<serde_json::Value> {
    measure(out, opts)?.summary_json()
}

/// Run the side-by-side part into `out`; returns its typed result.
pub fn measure(out: &Path, opts: &StudyOptions) -> Result<LammpsResult> {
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
    let cores = std::thread::available_parallelism().map_or(2, |c| c.get());
    let max_load = runs.iter().map(|r| r.load1).fold(0.0, f64::max);
    let mut res = LammpsResult {
        n,
        steps,
        dt_s: r.scene.solver.dt_s,
        rounds,
        lammps: lammps_version,
        lammps_missing: lammps.as_ref().err().cloned(),
        lammps_wheel: LAMMPS_WHEEL.into(),
        capfilm: capfilm_version,
        load_average_before: load_before,
        load_average_after: load_after,
        capfilm_vs_lammps_1_1: x_single,
        capfilm_vs_lammps_best: x_best,
        capfilm_1_2_threads_bit_identical: identical,
        table_points: anchor.table_points,
        cutoff_m: CUTOFF_M,
        headline: String::new(),
        quick,
        limits: Limits::new(),
        install_hint: INSTALL_HINT.into(),
        best_lammps_config: best(&configs, "LAMMPS").map(|c| c.config.clone()),
        best_capfilm_config: best(&configs, "capfilm").map(|c| c.config.clone()),
        lammps_single_particle_steps_per_s: single(&configs, "LAMMPS")
            .and_then(|c| c.particle_steps_per_s),
        capfilm_single_us_per_step: single(&configs, "capfilm").and_then(|c| c.us_per_step),
        single_met: x_single.is_some_and(|x| x >= LAMMPS_TARGET),
        best_met: x_best.is_some_and(|x| x > LAMMPS_BEST_TARGET),
        floor_met: floor.ratio <= FLOOR_TARGET,
        cores,
        max_load1: max_load,
        overloaded: max_load > cores as f64,
        anchor: Anchor {
            side_m: anchor.side,
            seed: anchor.seed,
            dt_s: anchor.dt,
            t_end_s: anchor.dt * steps as f64,
            zeta: anchor.zeta,
            temperature_k: anchor.temperature_k,
            c: anchor.c,
            spring: anchor.spring,
            radius_m: anchor.radius,
            cutoff_um: CUTOFF_M * 1e6,
            r_lo_over_r: anchor.r_lo / anchor.radius,
            outputs: (anchor.dt * steps as f64 / 1e-7).round(),
        },
        configs,
        floor,
    };
    res.headline = crate::template::render("headline.txt.j2", HEADLINE, &res)?
        .trim_end()
        .to_string();
    // lammps.json through a JSON value: its keys sorted, as they always were
    let h = serde_json::to_value(&res)
        .map_err(|e| Error::Input(format!("LAMMPS side by side as JSON: {e}")))?;
    capfilm::output::summary::write_json(&out.join("lammps.json"), &h)?;
    write_csv(&out.join("lammps.csv"), &runs)?;
    let md = crate::template::render("LAMMPS.md.j2", TEMPLATE, &res)?;
    write_atomic(&out.join("LAMMPS.md"), md.as_bytes())?;
    Ok(res)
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
