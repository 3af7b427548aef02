//! What `capfilm reproduce` measures per system from its seed runs: the
//! time-resolved ensemble curves, the initial and final structure
//! statistics (re-analysed at the bond tolerances of [`EPS_SENSITIVITY`]),
//! the plateau and equilibration times, and the interpolation and crossing
//! helpers they use. Collected in [`SystemResult`].

use crate::reproduce::limits::{EPS_SENSITIVITY, PLATEAU_TOLERANCE};
use crate::reproduce::rdf::RdfMetrics;
use capfilm::ensemble::{self, band, SeedRun, Stat};
use capfilm::error::Result;
use capfilm::scene::Resolved;
use serde::Serialize;

/// Time-resolved ensemble statistics of one system.
#[derive(Clone, Debug, Serialize)]
pub struct Curves {
    pub t_s: Vec<f64>,
    pub iof: Vec<(f64, f64)>,
    pub nbl: Vec<(f64, f64)>,
    pub psi6: Vec<(f64, f64)>,
    pub clusters: Vec<(f64, f64)>,
    pub mean_coordination: Vec<(f64, f64)>,
}

/// Final-structure statistics over seeds.
#[derive(Clone, Debug, Serialize)]
pub struct FinalStats {
    pub iof: Stat,
    pub nbl: Stat,
    pub psi6: Stat,
    pub psi6_local: Stat,
    pub mean_coordination: Stat,
    pub clusters: Stat,
    pub largest_cluster: Stat,
    /// (ε, IOF, NBL) re-analysed at the bond tolerances of [`EPS_SENSITIVITY`].
    pub by_bond_tolerance: Vec<(f64, Stat, Stat)>,
}

/// Plateau and equilibration-time figures of one system.
#[derive(Clone, Debug, Serialize)]
pub struct Plateau {
    pub t_end_s: f64,
    /// |m(t_end) − m(t_end/10)| / m(t_end) of the ensemble-mean IOF.
    pub iof_rel_change_last_decade: f64,
    pub nbl_rel_change_last_decade: f64,
    /// Both below [`PLATEAU_TOLERANCE`].
    pub met: bool,
    /// Ensemble-mean IOF and NBL at 1 µs and 10 µs (NaN past t_end).
    pub iof_1us: f64,
    pub iof_10us: f64,
    pub nbl_1us: f64,
    pub nbl_10us: f64,
    /// Time for each seed's IOF to reach 50 % / 90 % of its final value.
    pub t50_iof_s: Stat,
    pub t90_iof_s: Stat,
    /// Time for each seed's NBL to cover 50 % / 90 % of its total drop.
    pub t50_nbl_s: Stat,
    pub t90_nbl_s: Stat,
}

/// Everything computed for one system.
#[derive(Clone, Debug, Serialize)]
pub struct SystemResult {
    pub name: String,
    pub binary: bool,
    pub radii_m: Vec<f64>,
    pub mean_diameter_m: f64,
    pub n: usize,
    pub seeds: usize,
    pub curves: Curves,
    pub initial: FinalStats,
    #[serde(rename = "final")]
    pub fin: FinalStats,
    pub plateau: Plateau,
    pub rdf: RdfMetrics,
    /// Sum over seeds of the runs' wall times, s.
    pub run_wall_s: f64,
    #[serde(skip)]
    pub resolved: Option<Resolved>,
}

/// Linear interpolation of (t, y) at `at` (NaN outside the range).
pub fn interp(t: &[f64], y: &[f64], at: f64) -> f64 {
    if t.is_empty() || at < t[0] || at > t[t.len() - 1] {
        return f64::NAN;
    }
    let k = t.partition_point(|&x| x < at);
    if k == 0 {
        return y[0];
    }
    if t[k] == at {
        return y[k];
    }
    let (t0, t1, y0, y1) = (t[k - 1], t[k], y[k - 1], y[k]);
    y0 + (y1 - y0) * (at - t0) / (t1 - t0)
}

/// First time (linearly interpolated) at which y crosses `level` going in
/// the direction `up`; NaN if it never does.
pub fn first_crossing(t: &[f64], y: &[f64], level: f64, up: bool) -> f64 {
    let reached = |v: f64| if up { v >= level } else { v <= level };
    for k in 0..y.len() {
        if reached(y[k]) {
            if k == 0 {
                return t[0];
            }
            let (y0, y1) = (y[k - 1], y[k]);
            return t[k - 1] + (t[k] - t[k - 1]) * (level - y0) / (y1 - y0);
        }
    }
    f64::NAN
}

pub(super) fn structure_stats(r: &Resolved, finals: &[Vec<[f64; 2]>]) -> Result<FinalStats> {
    let eps0 = r.scene.analysis.bond_tolerance;
    let main: Vec<_> = finals
        .iter()
        .map(|x| ensemble::structure_of(r, x, eps0))
        .collect::<Result<_>>()?;
    let col = |f: &dyn Fn(&capfilm::analysis::Structure) -> f64| {
        Stat::of(&main.iter().map(f).collect::<Vec<_>>())
    };
    let mut by = Vec::new();
    for &eps in &EPS_SENSITIVITY {
        let s: Vec<_> = finals
            .iter()
            .map(|x| ensemble::structure_of(r, x, eps))
            .collect::<Result<_>>()?;
        by.push((
            eps,
            Stat::of(&s.iter().map(|s| s.iof).collect::<Vec<_>>()),
            Stat::of(&s.iter().map(|s| s.nbl).collect::<Vec<_>>()),
        ));
    }
    Ok(FinalStats {
        iof: col(&|s| s.iof),
        nbl: col(&|s| s.nbl),
        psi6: col(&|s| s.psi6),
        psi6_local: col(&|s| s.psi6_local),
        mean_coordination: col(&|s| s.mean_coordination),
        clusters: col(&|s| s.n_clusters as f64),
        largest_cluster: col(&|s| s.largest_cluster as f64),
        by_bond_tolerance: by,
    })
}

pub(super) fn plateau(runs: &[&SeedRun], c: &Curves) -> Result<Plateau> {
    let t = &c.t_s;
    let t_end = t.last().copied().unwrap_or(0.0);
    let im: Vec<f64> = c.iof.iter().map(|p| p.0).collect();
    let nm: Vec<f64> = c.nbl.iter().map(|p| p.0).collect();
    let rel = |y: &[f64]| {
        let a = y.last().copied().unwrap_or(f64::NAN);
        let b = interp(t, y, t_end / 10.0);
        ((a - b) / a).abs()
    };
    let (ri, rn) = (rel(&im), rel(&nm));
    let mut t50i = Vec::new();
    let mut t90i = Vec::new();
    let mut t50n = Vec::new();
    let mut t90n = Vec::new();
    for r in runs {
        let ts = r.column("t_s")?;
        let i = r.column("iof")?;
        let n = r.column("nbl")?;
        let (i0, i1) = (i[0], i[i.len() - 1]);
        let (n0, n1) = (n[0], n[n.len() - 1]);
        t50i.push(first_crossing(&ts, &i, i0 + 0.5 * (i1 - i0), true));
        t90i.push(first_crossing(&ts, &i, i0 + 0.9 * (i1 - i0), true));
        t50n.push(first_crossing(&ts, &n, n0 - 0.5 * (n0 - n1), false));
        t90n.push(first_crossing(&ts, &n, n0 - 0.9 * (n0 - n1), false));
    }
    Ok(Plateau {
        t_end_s: t_end,
        iof_rel_change_last_decade: ri,
        nbl_rel_change_last_decade: rn,
        met: ri < PLATEAU_TOLERANCE && rn < PLATEAU_TOLERANCE,
        iof_1us: interp(t, &im, 1e-6),
        iof_10us: interp(t, &im, 1e-5),
        nbl_1us: interp(t, &nm, 1e-6),
        nbl_10us: interp(t, &nm, 1e-5),
        t50_iof_s: Stat::of(&t50i),
        t90_iof_s: Stat::of(&t90i),
        t50_nbl_s: Stat::of(&t50n),
        t90_nbl_s: Stat::of(&t90n),
    })
}

pub(super) fn curves(runs: &[&SeedRun]) -> Result<Curves> {
    let b = |c: &str| -> Result<Vec<(f64, f64)>> {
        Ok(band(runs, c)?.into_iter().map(|(_, m, s)| (m, s)).collect())
    };
    Ok(Curves {
        t_s: band(runs, "t_s")?.into_iter().map(|p| p.0).collect(),
        iof: b("iof")?,
        nbl: b("nbl")?,
        psi6: b("psi6")?,
        clusters: b("clusters")?,
        mean_coordination: b("mean_coordination")?,
    })
}

/// Initial positions of every seed of a system (the t = 0 structure).
pub(super) fn initial_positions(r: &Resolved, seeds: usize) -> Result<Vec<Vec<[f64; 2]>>> {
    (1..=seeds as u64)
        .map(|k| {
            let mut s = r.scene.clone();
            s.seed = k;
            capfilm::init::initial_positions(&s.resolve()?)
        })
        .collect()
}
