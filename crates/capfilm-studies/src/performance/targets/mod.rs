//! `capfilm study performance --targets`: issue 11's speed targets measured
//! as the issue defines them. The paper scene to 10 µs with the candidate
//! adaptive methods against velocity Verlet at Δt = 1e-10 s (the paper's
//! scheme) and at 1e-9 s, on [`SEEDS`] seeds each, interleaved seed by seed
//! (every configuration once per seed, so a change of the machine's load
//! falls on all alike); speed-ups are ratios of median wall times.
//! "Matching observables": the difference of the ensemble means of final
//! IOF, final NBL and the g(r) contact peak's position and height lies
//! within [`MATCH_SES`] standard errors of that difference,
//! √(s₁²/n₁ + s₂²/n₂), against the paper's scheme.
//!
//! Writes `TARGETS.md` (from `TARGETS.md.j2`, docs/DESIGN.md §13) and
//! `targets.json` into the study directory.

use crate::performance::load::{load1, load_average as load3};
use crate::performance::methods::scene_for;
use crate::StudyOptions;
use capfilm::ensemble::{mean_sd, median};
use capfilm::error::{Error, Result};
use capfilm::output::atomic::write_atomic;
use capfilm::output::csv_out::read_table;
use capfilm::run;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// TARGETS.md's template.
pub const TEMPLATE: &str = include_str!("TARGETS.md.j2");
/// Seeds per configuration (full study; `--quick`: 2).
pub const SEEDS: u64 = 4;
/// Standard errors within which two ensemble means match.
pub const MATCH_SES: f64 = 2.0;
/// The targets: the candidate ≥ this × faster than Verlet at 1e-10 s …
pub const TARGET_VS_PAPER: f64 = 10.0;
/// … and ≥ this × faster than Verlet at 1e-9 s.
pub const TARGET_VS_VERLET_1E9: f64 = 2.0;
/// The g(r) contact peak is searched over r/d in this range.
pub const PEAK_RANGE: (f64, f64) = (0.8, 1.2);

/// A configuration: label, overrides, and the solver knob and its value.
pub type ConfigDef = (&'static str, Vec<&'static str>, &'static str, f64);

/// The configurations; the first is the reference, the second Verlet at 1e-9 s,
/// the last the default method with its default settings (multirate with the
/// drift-coupled noise, `brownian.coupling = "auto"`, list skin 1.6 R, 10 %
/// of the unknowns refined; docs/DESIGN.md §4, §17); the rows between are
/// the split coupling (the default until stop 25) at the stop-21…26 skin and
/// share (0.8 R, 2 %) and at the default's, the drift coupling at 0.8 R and
/// 2 % (the default of stops 25–26), the default of stops 27–28 (the whole
/// short-range W-matrix), the default at the rtol of stops 29–31
/// (1e-2) and at the loosest rtol of its timestep-study family (1e-1), and
/// the default with lubrication as a pair resistance (stop 34,
/// `lubrication.overdamped = "resistance"`, docs/DESIGN.md §2). The rows of stops
/// 21–23 that are not repeated here (other skins and shares, rtol 1e-1, the
/// C¹ switch widths) are in docs/DESIGN.md §17.
pub fn configs() -> Vec<ConfigDef> {
    // the default's overrides with a W-matrix
    let with_w = |w: &'static str| {
        vec![
            "dynamics.model=\"overdamped\"",
            "solver.method=\"multirate\"",
            w,
            "neighbors.skin_fraction=1.6",
            "solver.refine_fraction=0.1",
        ]
    };
    // stop 28's default: the whole short-range W-matrix; the default since
    // stop 29: its stiff pairs only
    let short = with_w("solver.jacobian=\"short-range\"");
    let mr = with_w("solver.jacobian=\"stiff-short-range\"");
    // stop 28's default's overrides plus more (a coupling, a skin and
    // refined share)
    let plus = |more: &[&'static str]| {
        let mut m = short.clone();
        m.extend_from_slice(more);
        m
    };
    let split = "brownian.coupling=\"split\"";
    let narrow = ["neighbors.skin_fraction=0.8", "solver.refine_fraction=0.02"];
    vec![
        (
            "verlet, dt = 1e-10 s (the paper's scheme)",
            vec!["solver.method=\"verlet\""],
            "dt_s",
            1e-10,
        ),
        (
            "verlet, dt = 1e-9 s",
            vec!["solver.method=\"verlet\""],
            "dt_s",
            1e-9,
        ),
        (
            "multirate overdamped, split noise, short-range W, skin 0.8 R, 2 % refined, rtol 1e-2 (the default until stop 25)",
            plus(&[split, narrow[0], narrow[1]]),
            "rtol",
            1e-2,
        ),
        (
            "multirate overdamped, split noise, short-range W, skin 1.6 R, 10 % refined, rtol 1e-2",
            plus(&[split]),
            "rtol",
            1e-2,
        ),
        (
            "multirate overdamped, drift-coupled noise, short-range W, skin 0.8 R, 2 % refined, rtol 1e-2 (the default of stops 25-26)",
            plus(&narrow),
            "rtol",
            1e-2,
        ),
        (
            "multirate overdamped, drift-coupled noise, short-range W, skin 1.6 R, 10 % refined, rtol 1e-2 (the default of stops 27-28)",
            short.clone(),
            "rtol",
            1e-2,
        ),
        (
            "multirate overdamped, drift-coupled noise, stiff short-range W, skin 1.6 R, 10 % refined, rtol 1e-2 (the default of stops 29-31)",
            mr.clone(),
            "rtol",
            1e-2,
        ),
        (
            "multirate overdamped, drift-coupled noise, stiff short-range W, skin 1.6 R, 10 % refined, rtol 1e-1 (the loosest of the timestep study)",
            mr.clone(),
            "rtol",
            capfilm::setup::MULTIRATE_LOOSEST_CHECKED_RTOL,
        ),
        (
            "multirate overdamped, lubrication as a pair resistance, drift-coupled noise, stiff short-range W, skin 1.6 R, 10 % refined, rtol 3e-2",
            {
                let mut m = mr.clone();
                m.push("lubrication.overdamped=\"resistance\"");
                m
            },
            "rtol",
            capfilm::setup::DEFAULT_RTOL,
        ),
        (
            "multirate overdamped, drift-coupled noise, stiff short-range W, skin 1.6 R, 10 % refined, rtol 3e-2 (the default)",
            mr.clone(),
            "rtol",
            capfilm::setup::DEFAULT_RTOL,
        ),
    ]
}

/// One run.
#[derive(Clone, Debug, Serialize)]
pub struct Run {
    pub config: String,
    pub seed: u64,
    pub wall_s: Option<f64>,
    pub error: Option<String>,
    pub iof: f64,
    pub nbl: f64,
    pub peak_r_over_d: f64,
    pub peak_g: f64,
    /// Width of the g(r) bins (r/d): the peak position is quantised to it.
    pub bin_r_over_d: f64,
    pub steps: u64,
    pub load1: f64,
}

/// One observable of a configuration against the reference.
#[derive(Clone, Debug, Serialize)]
pub struct Compare {
    pub name: String,
    pub mean: f64,
    pub sd: f64,
    pub ref_mean: f64,
    pub ref_sd: f64,
    /// |difference of the means| / its standard error.
    pub z: f64,
    pub matches: bool,
}

/// A configuration over its seeds.
#[derive(Clone, Debug, Serialize)]
pub struct Config {
    pub label: String,
    pub sets: Vec<String>,
    pub seeds_done: usize,
    pub median_wall_s: f64,
    pub speedup_vs_paper: f64,
    pub speedup_vs_verlet_1e9: f64,
    pub observables: Vec<Compare>,
    pub all_match: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct TargetsResult {
    pub n: usize,
    pub t_end_s: f64,
    pub seeds: u64,
    pub match_ses: f64,
    pub target_vs_paper: f64,
    pub target_vs_verlet_1e9: f64,
    pub peak_range: (f64, f64),
    pub runs: Vec<Run>,
    pub configs: Vec<Config>,
    pub wall_s: f64,
    pub load_average_before: String,
    pub load_average_after: String,
    pub quick: bool,
}

/// The g(r) maximum over [`PEAK_RANGE`] of a run's `rdf.csv`: (r/d, g),
/// and the bin width.
fn contact_peak(dir: &Path) -> Result<(f64, f64, f64)> {
    let (_, rows) = read_table(&dir.join("rdf.csv"))?;
    let bin = if rows.len() > 1 {
        rows[1][0] - rows[0][0]
    } else {
        0.0
    };
    rows.iter()
        .filter(|r| r[0] >= PEAK_RANGE.0 && r[0] <= PEAK_RANGE.1)
        .map(|r| (r[0], r[1]))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(r, g)| (r, g, bin))
        .ok_or_else(|| Error::Input(format!("{}: no g(r) bins in the peak range", dir.display())))
}

fn one(c: &ConfigDef, common: &[String], n: usize, seed: u64, scratch: &Path) -> Run {
    let (label, sets, knob, value) = c;
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let mut out = Run {
        config: label.to_string(),
        seed,
        wall_s: None,
        error: None,
        iof: f64::NAN,
        nbl: f64::NAN,
        peak_r_over_d: f64::NAN,
        peak_g: f64::NAN,
        bin_r_over_d: f64::NAN,
        steps: 0,
        load1: load1(),
    };
    let dir = scratch.join(format!(
        "{}-seed{seed}",
        label.replace([' ', ',', '=', '\''], "_")
    ));
    let res = scene_for(n, common, &sets, knob, *value, seed).and_then(|r| {
        let start = Instant::now();
        let rep = run::run(&r, &dir, &mut |_| {})?;
        let wall = start.elapsed().as_secs_f64();
        let peak = contact_peak(&dir)?;
        Ok((wall, rep, peak))
    });
    match res {
        Ok((wall, rep, peak)) => {
            out.wall_s = Some(wall);
            out.iof = rep.final_structure.iof;
            out.nbl = rep.final_structure.nbl;
            out.peak_r_over_d = peak.0;
            out.peak_g = peak.1;
            out.bin_r_over_d = peak.2;
            out.steps = rep.summary["steps"].as_u64().unwrap_or(0);
        }
        Err(e) => out.error = Some(e.to_string()),
    }
    let _ = std::fs::remove_dir_all(&dir);
    out
}

/// The set-up of a side-by-side part (`--targets`, `--defaults`): the paper
/// scene's N and end time (`--quick`: 60 particles at coverage 0.2 to
/// 1e-7 s), the `--set`s of the end time, the output interval, the quick
/// coverage and the user's, and a scratch directory `out/.runs-NAME` of its
/// own (the other parts of the study clear `.runs`).
pub(crate) fn side_by_side(
    out: &Path,
    opts: &StudyOptions,
    name: &str,
) -> Result<(usize, f64, Vec<String>, std::path::PathBuf)> {
    let (n, t_end, interval) = if opts.quick {
        (60usize, 1e-7, 1e-8)
    } else {
        (2000usize, 1e-5, 1e-7)
    };
    let mut common = vec![
        format!("output.t_end_s={t_end:e}"),
        format!("output.interval_s={interval:e}"),
    ];
    if opts.quick {
        common.push("particles.coverage=0.2".into());
    }
    common.extend(opts.sets.iter().cloned());
    let scratch = out.join(format!(".runs-{name}"));
    std::fs::create_dir_all(&scratch)
        .map_err(|e| Error::io("create the scratch directory", &scratch, e))?;
    Ok((n, t_end, common, scratch))
}

/// Run the comparison into `out`; returns its typed result.
pub fn measure(out: &Path, opts: &StudyOptions) -> Result<TargetsResult> {
    let started = Instant::now();
    let load_before = load3();
    let seeds = if opts.quick { 2 } else { SEEDS };
    let (n, t_end, common, scratch) = side_by_side(out, opts, "targets")?;
    let cfgs = configs();
    let mut runs = Vec::new();
    for seed in 1..=seeds {
        for c in &cfgs {
            let label = c.0;
            let r = one(c, &common, n, seed, &scratch);
            eprintln!(
                "study performance --targets: {label} seed {seed}: {} s, IOF {:.4}, NBL {:.4}{}",
                r.wall_s.map_or("failed".into(), |w| format!("{w:.2}")),
                r.iof,
                r.nbl,
                r.error
                    .as_deref()
                    .map_or(String::new(), |e| format!(" ({e})"))
            );
            runs.push(r);
        }
    }
    let of = |label: &str| -> Vec<&Run> {
        runs.iter()
            .filter(|r| r.config == label && r.wall_s.is_some())
            .collect()
    };
    let med_wall = |label: &str| {
        let mut w: Vec<f64> = of(label).iter().filter_map(|r| r.wall_s).collect();
        if w.is_empty() {
            f64::NAN
        } else {
            median(&mut w)
        }
    };
    let reference = of(cfgs[0].0);
    let (paper_wall, v9_wall) = (med_wall(cfgs[0].0), med_wall(cfgs[1].0));
    let observable = |rs: &[&Run], k: usize| -> Vec<f64> {
        rs.iter()
            .map(|r| match k {
                0 => r.iof,
                1 => r.nbl,
                2 => r.peak_r_over_d,
                _ => r.peak_g,
            })
            .collect()
    };
    let names = [
        "final IOF",
        "final NBL",
        "g(r) peak position (r/d)",
        "g(r) peak height",
    ];
    let mut configs_out = Vec::new();
    for (label, sets, knob, value) in &cfgs {
        let rs = of(label);
        let mut obs = Vec::new();
        for (k, name) in names.iter().enumerate() {
            let (m, s) = mean_sd(&observable(&rs, k));
            let (rm, rsd) = mean_sd(&observable(&reference, k));
            let (n1, n2) = (rs.len().max(1) as f64, reference.len().max(1) as f64);
            let mut se = (s * s / n1 + rsd * rsd / n2).sqrt();
            if k == 2 {
                // the peak position is binned: its quantisation error
                // (uniform over a bin, sd bin/√12) floors the standard error
                let bin = rs.first().map_or(0.0, |r| r.bin_r_over_d);
                se = se.max(bin / 12f64.sqrt() * (1.0 / n1 + 1.0 / n2).sqrt());
            }
            let d = (m - rm).abs();
            let z = if se > 0.0 {
                d / se
            } else if d == 0.0 {
                0.0
            } else {
                f64::INFINITY
            };
            obs.push(Compare {
                name: name.to_string(),
                mean: m,
                sd: s,
                ref_mean: rm,
                ref_sd: rsd,
                z,
                matches: z <= MATCH_SES,
            });
        }
        let wall = med_wall(label);
        configs_out.push(Config {
            label: label.to_string(),
            sets: sets
                .iter()
                .map(|s| s.to_string())
                .chain([format!("solver.{knob}={value:e}")])
                .collect(),
            seeds_done: rs.len(),
            median_wall_s: wall,
            speedup_vs_paper: paper_wall / wall,
            speedup_vs_verlet_1e9: v9_wall / wall,
            all_match: rs.len() as u64 == seeds && obs.iter().all(|o| o.matches),
            observables: obs,
        });
    }
    let res = TargetsResult {
        n,
        t_end_s: t_end,
        seeds,
        match_ses: MATCH_SES,
        target_vs_paper: TARGET_VS_PAPER,
        target_vs_verlet_1e9: TARGET_VS_VERLET_1E9,
        peak_range: PEAK_RANGE,
        runs,
        configs: configs_out,
        wall_s: started.elapsed().as_secs_f64(),
        load_average_before: load_before,
        load_average_after: load3(),
        quick: opts.quick,
    };
    write_side_by_side(out, "targets", TEMPLATE, &res, &scratch)?;
    Ok(res)
}

/// Write a side-by-side part's result as `NAME.json` and, through its
/// template `NAME-in-capitals.md.j2`, `NAME-in-capitals.md`; clear its
/// scratch directory.
pub(crate) fn write_side_by_side<T: Serialize>(
    out: &Path,
    name: &str,
    template: &str,
    res: &T,
    scratch: &Path,
) -> Result<()> {
    let json =
        serde_json::to_string_pretty(res).map_err(|e| Error::Input(format!("{name}.json: {e}")))?;
    write_atomic(&out.join(format!("{name}.json")), json.as_bytes())?;
    let md_name = format!("{}.md", name.to_uppercase());
    let md = crate::template::render(&format!("{md_name}.j2"), template, res)?;
    write_atomic(&out.join(md_name), md.as_bytes())?;
    let _ = std::fs::remove_dir_all(scratch);
    Ok(())
}

/// The study's figures as JSON (the CLI prints them).
pub fn run(out: &Path, opts: &StudyOptions) -> Result<serde_json::Value> {
    let r = measure(out, opts)?;
    serde_json::to_value(&r).map_err(|e| Error::Input(format!("targets: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;
    use capfilm::scene::{JacobianChoice, Scene};

    /// The last configuration is `capfilm run` on the embedded scene: the
    /// same dynamics, solver and neighbour settings as the built-in
    /// defaults, once the paper scheme's keys it starts from are overridden.
    #[test]
    fn the_last_configuration_is_the_default() {
        let cfgs = configs();
        let (label, sets, knob, value) = cfgs.last().unwrap();
        assert!(label.ends_with("(the default)"), "{label}");
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let row = scene_for(2000, &[], &sets, knob, *value, 1).unwrap();
        let default = Scene::from_toml_with_sets(
            capfilm::scene::DEFAULT_SCENE,
            "the embedded default scene",
            &["seed=1".to_string()],
        )
        .unwrap()
        .resolve()
        .unwrap();
        let mut solver = row.scene.solver.clone();
        // "stiff-short-range" is what "auto-short-range" takes for
        // multirate above 50 particles
        assert_eq!(solver.jacobian, JacobianChoice::StiffShortRange);
        assert!(capfilm::setup::short_range_w(&default));
        assert_eq!(
            capfilm::setup::stiff_w(&default),
            capfilm::setup::stiff_w(&row)
        );
        solver.jacobian = default.scene.solver.jacobian;
        assert_eq!(solver, default.scene.solver);
        assert_eq!(row.scene.neighbors, default.scene.neighbors);
        assert_eq!(row.scene.dynamics, default.scene.dynamics);
        assert_eq!(row.scene.particles, default.scene.particles);
    }
}
