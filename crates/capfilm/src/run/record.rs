//! One output of a run (child module `record` of `run`): the structure
//! measures and the solver's counters as a `timeseries.csv` row, and the
//! trajectory frame.
//!
//! With a helper thread (`crate::helper`) and no early stop that reads the
//! structure (`output.stop_at_largest_cluster = 0`), an output's structure
//! analysis and frame text are computed there as a background task while
//! the run steps on; the row and frame are written when the next output,
//! a checkpoint or the end collects them ([`settle`]), in output order.
//! The task computes what the run would have computed (the same positions,
//! mesh and functions), so the files are the same byte for byte; a failure
//! of the analysis is reported when it is collected (docs/DESIGN.md §6).

use super::{measure_with, observe, Writers};
use crate::analysis::Structure;
use crate::error::Result;
use crate::helper::{self, Lane, Task};
use crate::neighbors::rebuild::MeshSnapshot;
use crate::output::xyz::format_frame;
use crate::simulation::Simulation;
use crate::system::SimBox;

/// A row of `timeseries.csv` (`TIMESERIES_HEADER`) at the current state,
/// with the structure `s` (NaN in its columns without one: [`fill`]).
fn row(sim: &Simulation, s: Option<&Structure>) -> Vec<f64> {
    let st = sim.stats();
    let mut r = vec![sim.t()];
    r.extend(s.map_or([f64::NAN; 6], structure_values));
    r.extend([
        st.accepted as f64,
        st.rejected as f64,
        sim.solver().save().h,
        st.f_evals as f64,
        st.jac_evals as f64,
        st.factorizations as f64,
        sim.rebuilder().builds as f64,
        sim.system().potential(sim.y()),
    ]);
    r
}

/// The structure columns of a row (1..=6).
fn structure_values(s: &Structure) -> [f64; 6] {
    [
        s.iof,
        s.nbl,
        s.mean_coordination,
        s.n_clusters as f64,
        s.largest_cluster as f64,
        s.psi6,
    ]
}

/// Fill the structure columns of a row made without one.
fn fill(r: &mut [f64], s: &Structure) {
    r[1..7].copy_from_slice(&structure_values(s));
}

/// An output's analysis on the helper: inputs, then its results.
#[derive(Default)]
pub(super) struct RecordTask {
    t: f64,
    x: Vec<[f64; 2]>,
    radius: Vec<f64>,
    species: Vec<u8>,
    bbox: Option<SimBox>,
    bond_tolerance: f64,
    mesh: Option<MeshSnapshot>,
    /// Whether the output writes a trajectory frame.
    frame: bool,
    structure: Option<Result<Structure>>,
    text: String,
}

impl Task for RecordTask {
    fn run(&mut self) {
        let Some(bbox) = self.bbox else {
            return;
        };
        let x = &self.x;
        let tri = self.mesh.take().and_then(|m| m.triangulation_at(x, &bbox));
        self.structure = Some(measure_with(
            tri,
            x,
            &self.radius,
            &self.species,
            &bbox,
            self.bond_tolerance,
        ));
        self.text.clear();
        if self.frame {
            if let Err(e) = format_frame(
                &mut self.text,
                self.t,
                x,
                &self.radius,
                &self.species,
                &bbox,
            ) {
                self.structure = Some(Err(e));
            }
        }
    }
}

/// The outputs analysed on the helper thread: the one out there (its row,
/// the structure columns NaN), the lane it travels in, and how many so far
/// (by this process).
#[derive(Default)]
pub(super) struct Background {
    pending: Option<Vec<f64>>,
    lane: Option<Lane<RecordTask>>,
    pub(super) on_helper: u64,
}

/// Record output `index` at the current state: the structure when it was
/// computed here (`None` when it went to the helper; see the module doc).
pub(super) fn record(
    sim: &Simulation,
    w: &mut Writers,
    index: u64,
    stride: Option<u64>,
) -> Result<Option<Structure>> {
    settle(w)?;
    let frame = w.xyz.is_some() && stride.is_some_and(|k| index.is_multiple_of(k));
    let o = &sim.resolved().scene.output;
    let background = o.stop_at_largest_cluster <= 0.0;
    if background {
        if let Some(h) = helper::available(sim.system().pairs.len()) {
            let bg = &mut w.background;
            let lane = bg
                .lane
                .get_or_insert_with(|| Lane::new(RecordTask::default()));
            if let Some(task) = lane.task() {
                let p = &sim.system().particles;
                task.t = sim.t();
                task.x.clear();
                task.x.extend_from_slice(sim.positions());
                task.radius.clone_from(&p.radius);
                task.species.clone_from(&p.species);
                task.bbox = Some(sim.system().bbox);
                task.bond_tolerance = sim.resolved().scene.analysis.bond_tolerance;
                task.mesh = sim.rebuilder().mesh_snapshot();
                task.frame = frame;
                task.structure = None;
                if lane.send_background(h) {
                    bg.on_helper += 1;
                    bg.pending = Some(row(sim, None));
                    return Ok(None);
                }
            }
        }
    }
    let s = observe(sim)?;
    let r = row(sim, Some(&s));
    w.ts.push_values(&r)?;
    w.rows.push(r);
    if let (Some(xyz), true) = (&mut w.xyz, frame) {
        let p = &sim.system().particles;
        xyz.write_frame(
            sim.t(),
            sim.positions(),
            &p.radius,
            &p.species,
            &sim.system().bbox,
        )?;
    }
    Ok(Some(s))
}

/// Collect the output out on the helper, if any, and write its row and
/// frame.
pub(super) fn settle(w: &mut Writers) -> Result<()> {
    let bg = &mut w.background;
    let Some(mut row) = bg.pending.take() else {
        return Ok(());
    };
    let task = bg.lane.as_mut().and_then(|l| l.wait(RecordTask::default));
    let Some(task) = task else {
        return Err(crate::error::Error::Solver(
            "the helper thread went away with an output's analysis".into(),
        ));
    };
    match task.structure.take() {
        Some(Ok(s)) => fill(&mut row, &s),
        Some(Err(e)) => return Err(e),
        None => {
            return Err(crate::error::Error::Solver(
                "an output's analysis came back from the helper thread without a result".into(),
            ))
        }
    }
    w.ts.push_values(&row)?;
    w.rows.push(row);
    if let (Some(xyz), true) = (&mut w.xyz, task.frame) {
        xyz.write_formatted(&task.text)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::scene::Scene;

    /// A run whose outputs are analysed on the helper thread writes the
    /// same files byte for byte as one that analyses them itself (one
    /// thread: no helper), and the 2-thread run did use the helper.
    #[test]
    fn outputs_analysed_on_the_helper_are_the_same_files() {
        let sets: Vec<String> = [
            "particles.count=300",
            "output.t_end_s=1e-6",
            "output.interval_s=5e-8",
            "seed=7",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let r = Scene::from_toml_with_sets(crate::scene::DEFAULT_SCENE, "the default scene", &sets)
            .unwrap()
            .resolve()
            .unwrap();
        let d = tempfile::tempdir().unwrap();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let out = d.path().join(format!("t{threads}"));
            let _ = std::fs::remove_dir_all(&out);
            let rep = pool
                .install(|| super::super::run(&r, &out, &mut |_| {}))
                .unwrap();
            rep.summary["outputs_on_helper"].as_u64().unwrap()
        };
        assert_eq!(run(1), 0);
        // 21 outputs; tests that count their own helper tasks refuse
        // background tasks while they run (`helper::foreground_only`), so
        // try again until most outputs went to the helper
        let on_helper = (0..10).map(|_| run(2)).find(|&k| k >= 10);
        assert!(on_helper.is_some(), "the outputs did not go to the helper");
        for f in ["timeseries.csv", "trajectory.xyz", "final.csv", "rdf.csv"] {
            let a = std::fs::read(d.path().join("t1").join(f)).unwrap();
            let b = std::fs::read(d.path().join("t2").join(f)).unwrap();
            assert!(a == b, "{f} differs between 1 and 2 threads");
        }
    }
}
