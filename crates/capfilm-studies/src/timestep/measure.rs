//! What `capfilm study timestep` measures: the observables of each run
//! (IOF and NBL at t_end/10 and t_end, the final g(r) contact peak and
//! second-shell maximum), their collection per setting with cost counters,
//! and the comparison of two settings (difference, difference over the seed
//! s.d., Welch's z and the paired z).

use crate::reproduce::interp;
use crate::reproduce::rdf;
use crate::timestep::settings::Variant;
use capfilm::ensemble::{mean_sd, z_score, SeedRun, Stat};
use capfilm::error::Result;
use capfilm::scene::Resolved;

/// Observables of one run.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Obs {
    pub(super) iof_mid: f64,
    pub(super) nbl_mid: f64,
    pub(super) iof_end: f64,
    pub(super) nbl_end: f64,
    pub(super) g_contact: f64,
    pub(super) g_shell2: f64,
}

pub(super) const OBS_NAMES: [&str; 6] = [
    "IOF(t_end/10)",
    "NBL(t_end/10)",
    "IOF(t_end)",
    "NBL(t_end)",
    "g contact peak",
    "g 2nd-shell max",
];

impl Obs {
    pub(super) fn get(&self, k: usize) -> f64 {
        [
            self.iof_mid,
            self.nbl_mid,
            self.iof_end,
            self.nbl_end,
            self.g_contact,
            self.g_shell2,
        ][k]
    }
}

/// Everything the study measured for one variant.
pub(super) struct Measured {
    pub(super) variant: Variant,
    pub(super) runs: Vec<SeedRun>,
    pub(super) obs: Vec<Obs>,
    pub(super) rdf: rdf::RdfMetrics,
    pub(super) wall: Stat,
    pub(super) f_evals: Stat,
    pub(super) steps: Stat,
}

pub(super) fn measure(
    variant: &Variant,
    runs: Vec<SeedRun>,
    r: &Resolved,
    t_end: f64,
) -> Result<Measured> {
    let finals: Vec<Vec<[f64; 2]>> = runs.iter().map(|x| x.positions.clone()).collect();
    let rdf = rdf::metrics(r, &finals, false)?;
    let mut obs = Vec::new();
    for (k, run) in runs.iter().enumerate() {
        let t = run.column("t_s")?;
        let i = run.column("iof")?;
        let n = run.column("nbl")?;
        let gs = rdf::smooth(&rdf.ensemble.per_seed[k]);
        let x = &rdf.ensemble.r_over_d;
        obs.push(Obs {
            iof_mid: interp(&t, &i, t_end / 10.0),
            nbl_mid: interp(&t, &n, t_end / 10.0),
            iof_end: i.last().copied().unwrap_or(f64::NAN),
            nbl_end: n.last().copied().unwrap_or(f64::NAN),
            g_contact: rdf::peak(x, &gs, rdf::FIRST).map_or(f64::NAN, |p| p.height),
            g_shell2: rdf::peak(x, &gs, rdf::SECOND_SHELL).map_or(f64::NAN, |p| p.height),
        });
    }
    let num = |key: &[&str]| -> Stat {
        Stat::of(
            &runs
                .iter()
                .map(|r| {
                    let mut v = &r.summary;
                    for k in key {
                        v = &v[*k];
                    }
                    v.as_f64().unwrap_or(f64::NAN)
                })
                .collect::<Vec<_>>(),
        )
    };
    Ok(Measured {
        variant: variant.clone(),
        wall: num(&["wall_time_s"]),
        f_evals: num(&["solver", "f_evals"]),
        steps: num(&["steps"]),
        runs,
        obs,
        rdf,
    })
}

pub(super) fn stat(m: &Measured, k: usize) -> Stat {
    Stat::of(&m.obs.iter().map(|o| o.get(k)).collect::<Vec<_>>())
}

/// Comparison of one observable between a variant and a reference.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct Cmp {
    /// Difference of the ensemble means.
    pub diff: f64,
    /// |diff| over the pooled seed-to-seed s.d.
    pub in_sd: f64,
    /// Welch's z and the z of the differences paired by seed.
    pub z: f64,
    pub z_paired: f64,
}

pub(super) fn compare(a: &Measured, b: &Measured, k: usize) -> Cmp {
    let (sa, sb) = (stat(a, k), stat(b, k));
    let pooled = ((sa.sd * sa.sd + sb.sd * sb.sd) / 2.0).sqrt();
    let diffs: Vec<f64> = a
        .obs
        .iter()
        .zip(&b.obs)
        .map(|(x, y)| x.get(k) - y.get(k))
        .collect();
    let (md, sd) = mean_sd(&diffs);
    let se = sd / (diffs.len() as f64).sqrt();
    Cmp {
        diff: sa.mean - sb.mean,
        in_sd: if pooled > 0.0 {
            (sa.mean - sb.mean).abs() / pooled
        } else {
            f64::INFINITY
        },
        z: z_score(&sa, &sb),
        z_paired: if se > 0.0 {
            md.abs() / se
        } else if md == 0.0 {
            0.0
        } else {
            f64::INFINITY
        },
    }
}

/// Statistics over seeds of the first value of a time-series column.
pub(super) fn first_value(runs: &[SeedRun], col: &str) -> Stat {
    Stat::of(
        &runs
            .iter()
            .map(|r| {
                r.column(col)
                    .ok()
                    .and_then(|c| c.first().copied())
                    .unwrap_or(f64::NAN)
            })
            .collect::<Vec<_>>(),
    )
}
