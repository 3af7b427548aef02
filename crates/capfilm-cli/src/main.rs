//! The `capfilm` command line: parse arguments, call the library, print.

mod sweep_args;

use anyhow::Result;
use capfilm::scene;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::PathBuf;

/// Print a line to stdout; a closed pipe (`capfilm scene show | head`)
/// ends the output quietly instead of panicking.
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut so = std::io::stdout().lock();
        if writeln!(so, $($arg)*).is_err() {
            std::process::exit(0);
        }
    }};
}

#[derive(Parser)]
#[command(
    name = "capfilm",
    version,
    about = "Nanoparticles in a thin liquid film self-assembling under lateral capillary forces (DEM), with the verification that proves its numbers"
)]
struct Cli {
    /// Override a scene key: --set key.path=VALUE (VALUE parsed as TOML; a bare word is a string). Repeatable.
    #[arg(long = "set", global = true, value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// Print one JSON object with the command's figures on stdout.
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scene (default: the embedded mono 100 nm paper scene).
    Run {
        /// Scene file (TOML).
        scene: Option<PathBuf>,
        /// Output directory (default: out/<scene name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Continue the run in DIR from its last checkpoint, bit-identically.
        #[arg(long, value_name = "DIR", conflicts_with_all = ["scene", "out"])]
        resume: Option<PathBuf>,
    },
    /// Show or check a scene.
    Scene {
        #[command(subcommand)]
        cmd: SceneCmd,
    },
    /// Verification against analytic references.
    Verify {
        #[command(subcommand)]
        cmd: VerifyCmd,
    },
    /// Run a study: two-particle, convergence, work-precision, stability, timestep, performance.
    Study {
        /// Study name.
        name: String,
        /// Output directory (default: validation/<name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Cheap variant (what CI runs).
        #[arg(long)]
        quick: bool,
        /// Ensemble studies (timestep): read back finished runs of identical scenes in DIR/runs instead of running them again.
        #[arg(long)]
        reuse: bool,
        /// Run only this variant of the study (screening: a rule name, e.g. line-of-sight); the others are read back where finished. Repeatable
        #[arg(long = "variant", value_name = "NAME")]
        variants: Vec<String>,
        /// Ensemble studies (timestep): run on this machine, or hand the runs to SLURM as a job array (then 'capfilm sweep collect DIR').
        #[arg(long, default_value = "local", value_parser = sweep_args::parse_engine)]
        engine: capfilm::sweep::commands::Engine,
        #[command(flatten)]
        slurm: sweep_args::SlurmFlags,
        /// performance only: run just the LAMMPS side-by-side and the per-step floor (writes LAMMPS.md).
        #[arg(long)]
        lammps: bool,
        /// performance only: run just the diagnosis of what limits the adaptive step in each phase (writes STEP_LIMITS.md).
        #[arg(long = "step-limits")]
        step_limits: bool,
        /// performance only: run just issue 11's speed targets side by side (writes TARGETS.md).
        #[arg(long)]
        targets: bool,
        /// performance only: every adaptive method at its default settings against the paper's scheme (writes DEFAULTS.md).
        #[arg(long)]
        defaults: bool,
    },
    /// The paper's figures from ensembles of seeds run in parallel (writes CSV + SVG, CLAIMS.md).
    Reproduce {
        /// Make only this figure (1: IOF/NBL mono, 2: IOF/NBL binary, 3: g(r) mono 100 nm, 4: g(r) binary); repeatable. Default: all.
        #[arg(long = "figure", value_name = "1|2|3|4")]
        figures: Vec<u8>,
        /// Seeds per system (default 8; --quick: 2).
        #[arg(long)]
        seeds: Option<usize>,
        /// Output directory (default: paper).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only these systems (e.g. mono-100nm); repeatable. Default: those the figures need.
        #[arg(long = "system", value_name = "NAME")]
        systems: Vec<String>,
        /// Particles per system instead of the paper's 2000 (--quick: 200).
        #[arg(long)]
        particles: Option<usize>,
        /// End time in s instead of the protocol's 1e-4 (--quick: 2e-6).
        #[arg(long = "t-end", value_name = "S", allow_negative_numbers = true)]
        t_end: Option<f64>,
        /// Cheap variant: 200 particles, 2 seeds, 2 µs (each overridable).
        #[arg(long)]
        quick: bool,
        /// Read back finished runs of identical scenes in DIR/runs instead of running them again.
        #[arg(long)]
        reuse: bool,
        /// Instead of the figures: the sensitivity runs of the assumed values (mono 100 nm, 500 particles, 4 seeds, 30 µs) into DIR/sensitivity.
        #[arg(long, conflicts_with_all = ["figures", "systems", "quick"])]
        sensitivity: bool,
        /// Run on this machine, or hand the runs to SLURM as a job array (then 'capfilm sweep collect DIR').
        #[arg(long, default_value = "local", value_parser = sweep_args::parse_engine)]
        engine: capfilm::sweep::commands::Engine,
        #[command(flatten)]
        slurm: sweep_args::SlurmFlags,
    },
    /// Parameter sweeps and ensembles on a local pool or as a SLURM job array; status, collect, submit --missing.
    Sweep(sweep_args::SweepArgs),
    /// Structure measures (IOF, NBL, coordination, g(r)) of a configuration.
    Analyze {
        /// CSV with columns x_m, y_m, radius_m.
        positions: PathBuf,
        /// Box side in m.
        #[arg(long = "box", value_name = "SIDE_M", allow_negative_numbers = true)]
        side: f64,
        /// Bond tolerance ε: bond when L ≤ (1+ε)(R_i+R_j).
        #[arg(long, default_value_t = 0.05, allow_negative_numbers = true)]
        bond_tolerance: f64,
        /// Open boundary instead of periodic.
        #[arg(long)]
        open: bool,
        /// Output directory for rdf.csv (default: out/analyze).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

#[derive(Subcommand)]
enum VerifyCmd {
    /// Two particles approaching under the lateral capillary force: numeric
    /// contact time against the analytic 1/L, K1 quadrature or stiff reference.
    TwoParticle {
        /// Scene with exactly two particles (default: two 100 nm particles 1 µm apart, open boundary).
        scene: Option<PathBuf>,
        /// Centre distance L0 in m (places the particles on a line).
        #[arg(long)]
        l0: Option<f64>,
    },
}

#[derive(Subcommand)]
enum SceneCmd {
    /// Print the resolved scene with every default.
    Show { scene: Option<PathBuf> },
    /// Validate a scene file only.
    Check { scene: PathBuf },
}

fn progress_bar(t_end: f64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(1000);
    pb.set_style(
        ProgressStyle::with_template("{bar:40} {percent:>3}% {msg} ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    pb.set_message(format!("t = 0 / {t_end:.2e} s"));
    pb
}

fn ensemble_bar() -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(1000);
    pb.set_style(
        ProgressStyle::with_template("{bar:40} {percent:>3}% {msg} elapsed {elapsed} ETA {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    pb
}

/// Parse the command line; usage errors are reported like every other error,
/// as one line on stderr (clap's multi-line report is folded into one).
fn parse_cli() -> Cli {
    use clap::error::ErrorKind;
    match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => match e.kind() {
            ErrorKind::DisplayHelp
            | ErrorKind::DisplayVersion
            | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => e.exit(),
            _ => {
                let text = e.to_string();
                let first: Vec<&str> = text
                    .lines()
                    .take_while(|l| !l.trim().is_empty())
                    .map(str::trim)
                    .collect();
                let msg = first.join(" ");
                let msg = msg.strip_prefix("error: ").unwrap_or(&msg);
                eprintln!("error: {msg} (see 'capfilm --help')");
                std::process::exit(2);
            }
        },
    }
}

fn main() {
    let cli = parse_cli();
    if let Err(e) = dispatch(cli) {
        eprintln!("error: {e}");
        // a run stopped by SIGTERM exits 143, so a batch system sees the signal
        let stopped = capfilm::run::stop::requested();
        std::process::exit(if stopped {
            capfilm::run::stop::STOPPED_EXIT_CODE
        } else {
            1
        });
    }
}

fn dispatch(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Run { scene, out, resume } => {
            capfilm::run::stop::install()?;
            let mut pb: Option<ProgressBar> = None;
            let mut cb = |p: capfilm::run::Progress| {
                let bar = pb.get_or_insert_with(|| progress_bar(p.t_end));
                bar.set_position((1000.0 * p.t / p.t_end) as u64);
                bar.set_message(format!(
                    "t = {:.3e} / {:.2e} s, {:.0} steps/s",
                    p.t,
                    p.t_end,
                    p.steps as f64 / p.wall_s.max(1e-9)
                ));
            };
            let report = match resume {
                Some(dir) => {
                    if let Some(s) = cli.sets.first() {
                        anyhow::bail!("--set '{s}' cannot be combined with run --resume: the checkpoint holds the scene, and a resumed run continues it unchanged");
                    }
                    capfilm::run::resume(&dir, &mut cb)?
                }
                None => {
                    let sc = scene::load(scene.as_deref(), &cli.sets)?;
                    let r = sc.resolve()?;
                    for a in capfilm::setup::advisories(&r) {
                        eprintln!("{a}");
                    }
                    let out = out.unwrap_or_else(|| PathBuf::from("out").join(&r.scene.name));
                    capfilm::run::run(&r, &out, &mut cb)?
                }
            };
            if let Some(bar) = pb {
                bar.finish_and_clear();
            }
            if cli.json {
                out!("{}", report.summary);
            } else {
                let s = &report.summary;
                out!("wrote {}", report.out_dir.display());
                out!(
                    "{} particles to t = {:e} s with {} ({} steps, {} f-evals) in {:.2} s wall",
                    s["n"],
                    s["t_end_s"].as_f64().unwrap_or(0.0),
                    s["solver"]["method"],
                    s["steps"],
                    s["solver"]["f_evals"],
                    s["wall_time_s"].as_f64().unwrap_or(0.0)
                );
                if let Some(reason) = s["stopped_early"]["reason"].as_str() {
                    out!(
                        "stopped early at t = {:e} s (before output.t_end_s): {reason}",
                        s["t_end_s"].as_f64().unwrap_or(0.0)
                    );
                }
                out!(
                    "final IOF = {:.4}, NBL = {:.4}, mean coordination = {:.3}, clusters = {}",
                    report.final_structure.iof,
                    report.final_structure.nbl,
                    report.final_structure.mean_coordination,
                    report.final_structure.n_clusters
                );
            }
        }
        Cmd::Scene { cmd } => match cmd {
            SceneCmd::Show { scene } => {
                let sc = scene::load(scene.as_deref(), &cli.sets)?;
                let r = sc.resolve()?;
                let (_, choices) = capfilm::setup::build_system(&r)?;
                if cli.json {
                    out!(
                        "{}",
                        serde_json::json!({"scene": r.scene, "model": choices})
                    );
                } else {
                    print!("{}", r.scene.to_toml());
                    out!("\n# model choices");
                    out!(
                        "# dynamics = {:?}, capillary = {}, method = {}",
                        choices.dynamics,
                        choices.capillary,
                        choices.method
                    );
                    for n in &choices.notes {
                        out!("# {n}");
                    }
                }
            }
            SceneCmd::Check { scene } => {
                let sc = scene::load(Some(&scene), &cli.sets)?;
                let r = sc.resolve()?;
                if cli.json {
                    out!(
                        "{}",
                        serde_json::json!({"valid": true, "n": r.n, "box_side_m": r.side})
                    );
                } else {
                    out!(
                        "{}: valid ({} particles, box side {:e} m)",
                        scene.display(),
                        r.n,
                        r.side
                    );
                }
            }
        },
        Cmd::Verify {
            cmd: VerifyCmd::TwoParticle { scene, l0 },
        } => {
            let r = capfilm::verify::two_particle::load_scene(scene.as_deref(), &cli.sets, l0)?;
            let v = capfilm::verify::two_particle::verify(&r)?;
            if cli.json {
                out!("{}", serde_json::to_string(&v)?);
            } else {
                out!("two particles, radii {:e} + {:e} m, L0 = {:e} m, {:?}, capillary {}, qL0 = {:.3e}", v.radii_m[0], v.radii_m[1], v.l0_m, v.dynamics, v.capillary, v.q_l0);
                out!(
                    "contact time {:.15e} s with {} (rtol {:e}, {} f-evals)",
                    v.contact_time_s,
                    v.method,
                    v.rtol,
                    v.f_evals
                );
                out!(
                    "reference    {:.15e} s ({})",
                    v.reference_contact_time_s,
                    v.reference
                );
                out!("relative error {:.3e}", v.rel_error);
                if let Some(c) = v.cross_check_rel {
                    out!("ode_solvers Dop853 cross-check of the reference: {c:.2e} relative");
                }
            }
        }
        Cmd::Study {
            name,
            out,
            quick,
            reuse,
            variants,
            engine,
            slurm,
            lammps,
            step_limits,
            targets,
            defaults,
        } => {
            let slurm_engine = engine == capfilm::sweep::commands::Engine::Slurm;
            if slurm_engine && name != "timestep" {
                anyhow::bail!("--engine slurm: study '{name}' runs no ensemble of scenes; of the studies only 'timestep' can go to SLURM");
            }
            let out = out.unwrap_or_else(|| capfilm_studies::default_out(&name));
            let opts = capfilm_studies::StudyOptions {
                quick,
                sets: cli.sets.clone(),
                reuse,
                variants,
            };
            if defaults {
                if name != "performance" {
                    anyhow::bail!("--defaults applies to the performance study only, not '{name}'");
                }
                let v = capfilm_studies::performance::defaults::run(&out, &opts)?;
                if cli.json {
                    out!("{v}");
                } else {
                    out!("wrote {}", out.join("DEFAULTS.md").display());
                }
                return Ok(());
            }
            if targets {
                if name != "performance" {
                    anyhow::bail!("--targets applies to the performance study only, not '{name}'");
                }
                let v = capfilm_studies::performance::targets::run(&out, &opts)?;
                if cli.json {
                    out!("{v}");
                } else {
                    out!("wrote {}", out.join("TARGETS.md").display());
                }
                return Ok(());
            }
            if step_limits {
                if name != "performance" {
                    anyhow::bail!(
                        "--step-limits applies to the performance study only, not '{name}'"
                    );
                }
                let v = capfilm_studies::performance::step_limits::run(&out, &opts)?;
                if cli.json {
                    out!("{v}");
                } else {
                    out!("wrote {}", out.join("STEP_LIMITS.md").display());
                    if let Some(h) = v.get("headline").and_then(|h| h.as_str()) {
                        out!("{h}");
                    }
                }
                return Ok(());
            }
            if lammps {
                if name != "performance" {
                    anyhow::bail!("--lammps applies to the performance study only, not '{name}'");
                }
                let v = capfilm_studies::performance::lammps::side_by_side::run(&out, &opts)?;
                if cli.json {
                    out!("{v}");
                } else {
                    out!("wrote {}", out.join("LAMMPS.md").display());
                    if let Some(h) = v.get("headline").and_then(|h| h.as_str()) {
                        out!("{h}");
                    }
                }
                return Ok(());
            }
            let study = || capfilm_studies::run_study(&name, &out, &opts);
            let v = if slurm_engine {
                capfilm::sweep::jobs::with_slurm(sweep_args::handoff(slurm), study)?
            } else {
                study()?
            };
            if v.get("job_id").is_some() {
                if cli.json {
                    out!("{v}");
                } else if let Some(h) = v.get("headline").and_then(|h| h.as_str()) {
                    out!("{h}");
                }
                return Ok(());
            }
            if cli.json {
                out!("{v}");
            } else {
                out!("wrote {}", out.join("REPORT.md").display());
                if let Some(h) = v.get("headline").and_then(|h| h.as_str()) {
                    out!("{h}");
                }
            }
        }
        Cmd::Reproduce {
            figures,
            seeds,
            out,
            systems,
            particles,
            t_end,
            quick,
            reuse,
            sensitivity,
            engine,
            slurm,
        } => {
            use capfilm_studies::reproduce::sensitivity as sens;
            let default_seeds = if sensitivity {
                sens::SEEDS
            } else if quick {
                2
            } else {
                8
            };
            let opts = capfilm_studies::reproduce::ReproduceOptions {
                figures,
                systems,
                seeds: seeds.unwrap_or(default_seeds),
                out: out.unwrap_or_else(|| PathBuf::from("paper")),
                sets: cli.sets.clone(),
                particles: particles.or(quick.then_some(200)),
                t_end_s: t_end.or(quick.then_some(2e-6)),
                reuse,
            };
            let pb = ensemble_bar();
            let cb = |p: capfilm::ensemble::EnsembleProgress| {
                pb.set_position((1000.0 * p.fraction) as u64);
                pb.set_message(format!("{}/{} runs done", p.jobs_done, p.jobs));
            };
            let run = || {
                if sensitivity {
                    sens::run(&opts, &cb)
                } else {
                    capfilm_studies::reproduce::reproduce(&opts, &cb)
                }
            };
            let v = if engine == capfilm::sweep::commands::Engine::Slurm {
                capfilm::sweep::jobs::with_slurm(sweep_args::handoff(slurm), run)
            } else {
                run()
            };
            pb.finish_and_clear();
            let v = v?;
            if v.get("job_id").is_some() {
                if cli.json {
                    println!("{v}");
                } else if let Some(h) = v.get("headline").and_then(|h| h.as_str()) {
                    println!("{h}");
                }
                return Ok(());
            }
            if cli.json {
                println!("{v}");
            } else {
                println!("wrote {}", opts.out.display());
                if let Some(h) = v.get("headline").and_then(|h| h.as_str()) {
                    println!("{h}");
                }
            }
        }
        Cmd::Sweep(args) => {
            capfilm::run::stop::install()?;
            let pb = ensemble_bar();
            let cb = |done: usize, total: usize| {
                pb.set_position((1000 * done / total.max(1)) as u64);
                pb.set_message(format!("{done}/{total} runs done"));
            };
            let v = sweep_args::dispatch(args, &cli.sets, &cb);
            pb.finish_and_clear();
            let v = v?;
            if cli.json {
                out!("{v}");
            } else if let Some(h) = v.get("headline").and_then(|h| h.as_str()) {
                out!("{h}");
            }
        }
        Cmd::Analyze {
            positions,
            side,
            bond_tolerance,
            open,
            out,
        } => {
            let out = out.unwrap_or_else(|| PathBuf::from("out").join("analyze"));
            let a =
                capfilm::analysis::analyze::analyze(&positions, side, bond_tolerance, !open, &out)?;
            if cli.json {
                out!("{}", a);
            } else {
                out!(
                    "n = {}, IOF = {:.4}, NBL = {:.4}, mean coordination = {:.3}; wrote {}",
                    a["n"],
                    a["iof"].as_f64().unwrap_or(0.0),
                    a["nbl"].as_f64().unwrap_or(0.0),
                    a["mean_coordination"].as_f64().unwrap_or(0.0),
                    out.join("rdf.csv").display()
                );
            }
        }
    }
    Ok(())
}
