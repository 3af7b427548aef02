//! The end of a run (child module of `run`): the final
//! structure and positions (`final.csv`), g(r) and its partials
//! (`rdf.csv`), the figures (`iof_nbl.svg`, `rdf.svg`, `snapshot.svg`) and
//! `summary.json` with the solver counters and the time split.

use super::{observe, RunReport, Writers};
use crate::analysis;
use crate::error::Result;
use crate::output::csv_out::{write_positions, write_table};
use crate::output::plots::{line_chart, snapshot, Axis, Series};
use crate::output::summary::write_json;
use crate::output::xyz::species_symbol;
use crate::simulation::Simulation;
use serde_json::json;
use std::path::Path;
use std::time::{Duration, Instant};

/// Write the final outputs of a run that reached `t_end` (`wall`: its wall
/// time so far; `out_time`: the part spent on outputs) and report it.
pub(super) fn finish(
    sim: &mut Simulation,
    out: &Path,
    w: &Writers,
    wall: Duration,
    out_time: Duration,
    stopped_early: Option<super::EarlyStop>,
) -> Result<RunReport> {
    let t_fin = Instant::now();
    let p = sim.system().particles.clone();
    let bbox = sim.system().bbox;
    let x = sim.positions().to_vec();
    write_positions(&out.join("final.csv"), &x, &p.radius, &bbox)?;
    let structure = observe(sim)?;
    let a = &sim.resolved().scene.analysis;
    let d_mean = 2.0 * p.mean_radius();
    let mut r_max = a.rdf_max_over_d * d_mean;
    if bbox.is_periodic() {
        r_max = r_max.min(0.5 * bbox.side * (1.0 - 1e-12));
    }
    let rdf = analysis::rdf(&x, &p.radius, &p.species, &bbox, r_max, a.rdf_bins)?;
    let mut header = vec!["r_over_d".to_string(), "g".to_string()];
    for ((sa, sb), _) in &rdf.partial {
        header.push(format!("g_{}{}", species_symbol(*sa), species_symbol(*sb)));
    }
    let rows: Vec<Vec<f64>> = (0..rdf.r_over_d.len())
        .map(|k| {
            let mut r = vec![rdf.r_over_d[k], rdf.g[k]];
            r.extend(rdf.partial.iter().map(|(_, g)| g[k]));
            r
        })
        .collect();
    let hdr: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
    write_table(&out.join("rdf.csv"), &hdr, &rows)?;
    // figures
    let name = &sim.resolved().scene.name;
    let tpts =
        |col: usize| -> Vec<(f64, f64)> { w.rows.iter().map(|r| (r[0] * 1e6, r[col])).collect() };
    line_chart(
        &out.join("iof_nbl.svg"),
        &format!("{name}: IOF and NBL"),
        &Axis::linear("t (µs)"),
        &Axis::linear("IOF, NBL").with_range(0.0, 1.05),
        &[
            Series::new("IOF", tpts(1)),
            Series::new("NBL", tpts(2)).dashed(),
        ],
    )?;
    let mut series = vec![Series::new(
        "g(r)",
        rdf.r_over_d
            .iter()
            .cloned()
            .zip(rdf.g.iter().cloned())
            .collect(),
    )];
    for ((sa, sb), g) in &rdf.partial {
        series.push(
            Series::new(
                format!("g_{}{}", species_symbol(*sa), species_symbol(*sb)),
                rdf.r_over_d
                    .iter()
                    .cloned()
                    .zip(g.iter().cloned())
                    .collect(),
            )
            .dashed(),
        );
    }
    line_chart(
        &out.join("rdf.svg"),
        &format!("{name}: g(r) at t = {:.3e} s", sim.t()),
        &Axis::linear("r / mean diameter"),
        &Axis::linear("g(r)"),
        &series,
    )?;
    snapshot(
        &out.join("snapshot.svg"),
        &x,
        &p.radius,
        &p.species,
        &bbox,
        &format!("{name} at t = {:.3e} s", sim.t()),
    )?;
    let out_time = out_time + t_fin.elapsed();
    let st = sim.stats();
    let tm = sim.timers();
    let sys_t = sim.system().timing;
    let step_s = tm.step.as_secs_f64();
    let forces_s = sys_t.rhs.as_secs_f64();
    let jac_s = sys_t.jacobian.as_secs_f64();
    let s = &sim.resolved().scene;
    let summary = json!({
        "capfilm_version": env!("CARGO_PKG_VERSION"),
        "scene": s.name,
        "seed": s.seed,
        "n": sim.n(),
        "box_side_m": bbox.side,
        "boundary": format!("{:?}", bbox.boundary).to_lowercase(),
        "model": sim.choices(),
        "solver": {
            "method": sim.solver().name(),
            "dt_s": s.solver.dt_s,
            "rtol": s.solver.rtol,
            "h_max_s": s.solver.h_max_s,
            "f_evals": st.f_evals,
            "jac_evals": st.jac_evals,
            "factorizations": st.factorizations,
            "solves": st.solves,
            "accepted_steps": st.accepted,
            "rejected_steps": st.rejected,
            "h_min_s": sim.step_sizes().min,
            "h_median_s": sim.step_sizes().median(),
            "h_max_used_s": sim.step_sizes().max,
        },
        "steps": sim.steps(),
        "rebuilds": sim.rebuilder().builds,
        // outputs whose structure analysis ran on the helper thread
        // (`run/record.rs`; this process's share, after a resume)
        "outputs_on_helper": w.background.on_helper,
        "t_end_s": sim.t(),
        "final": structure,
        "wall_time_s": wall.as_secs_f64() + t_fin.elapsed().as_secs_f64(),
        "time_split_s": {
            "forces": forces_s,
            "jacobian": jac_s,
            "linear_algebra_and_solver_overhead": (step_s - forces_s - jac_s).max(0.0),
            "triangulation_and_pair_lists": tm.rebuild.as_secs_f64(),
            "noise": tm.noise.as_secs_f64(),
            "output_and_analysis": out_time.as_secs_f64(),
        },
        "per_step_us": if sim.steps() > 0 { 1e6 * wall.as_secs_f64() / sim.steps() as f64 } else { 0.0 },
        "particle_steps_per_s": if wall.as_secs_f64() > 0.0 { sim.n() as f64 * sim.steps() as f64 / wall.as_secs_f64() } else { 0.0 },
    });
    let mut summary = summary;
    if let Some(stop) = &stopped_early {
        let mut v = serde_json::to_value(stop).unwrap_or_default();
        v["reason"] = json!(stop.reason());
        summary["stopped_early"] = v;
    }
    if let Some(res) = &sim.system().resistance {
        // the overdamped lubrication resistance (docs/DESIGN.md §2); this
        // process's counts, after a resume
        summary["lubrication_resistance"] = json!({
            "coupled_evaluations": res.stats.coupled_solves,
            "lubricated_pairs_max": res.stats.pairs_max,
            "group_particles_max": res.stats.group_max,
        });
    }
    let details = sim.solver().details();
    if !details.is_empty() {
        summary["solver"]["details"] = details
            .into_iter()
            .map(|(k, v)| (k.to_string(), json!(v)))
            .collect::<serde_json::Map<_, _>>()
            .into();
    }
    write_json(&out.join("summary.json"), &summary)?;
    Ok(RunReport {
        out_dir: out.to_path_buf(),
        summary,
        final_structure: structure,
        stopped_early,
    })
}
