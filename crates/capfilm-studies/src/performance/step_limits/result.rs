//! The typed result of `capfilm study performance --step-limits`: written as
//! `step_limits.json` and `step_limits.csv`, rendered into `STEP_LIMITS.md`
//! (docs/DESIGN.md §13).

use serde::Serialize;

/// One variant stepped over one phase window.
#[derive(Clone, Debug, Serialize)]
pub struct VariantResult {
    pub label: String,
    pub wall_s: f64,
    pub accepted: u64,
    pub rejected: u64,
    pub rejected_fraction: f64,
    pub h_median_s: f64,
    /// Window length over accepted steps.
    pub h_mean_s: f64,
    pub h_max_s: f64,
    pub f_evals: u64,
    pub factorizations: u64,
    pub rebuild_events: u64,
    /// Accepted steps right after a neighbour rebuild, over all accepted.
    pub rebuild_step_fraction: f64,
    /// Rejections before steps right after a rebuild, over all rejections.
    pub rejected_after_rebuild_fraction: f64,
    /// Per accepted step, the median, 99th percentile and maximum of the
    /// particles' displacement / h (Brownian increment included), and the
    /// median of those over the steps.
    pub speed_median_m_s: f64,
    pub speed_p99_m_s: f64,
    pub speed_max_m_s: f64,
    /// The worst-error particle of the accepted attempt: its speed, the
    /// fraction of particles faster than it (median over steps), how often
    /// it is among the fastest `fast_fraction`, how often it is in contact.
    pub worst_speed_m_s: f64,
    pub worst_faster_fraction: f64,
    pub worst_fast_fraction: f64,
    pub worst_in_contact_fraction: f64,
    pub us_per_accepted_step: f64,
}

/// All variants from one phase's state.
#[derive(Clone, Debug, Serialize)]
pub struct PhaseResult {
    pub t_start_s: f64,
    pub window_s: f64,
    pub variants: Vec<VariantResult>,
}

/// The whole study.
#[derive(Clone, Debug, Serialize)]
pub struct StepLimitsResult {
    pub system: String,
    pub seed: u64,
    pub n: usize,
    pub protocol: Vec<String>,
    pub screening: String,
    pub fast_fraction: f64,
    pub phases: Vec<PhaseResult>,
    /// Wall time of the protocol run to the last phase start.
    pub approach_wall_s: f64,
    pub wall_s: f64,
    pub load_average_before: String,
    pub load_average_after: String,
    pub quick: bool,
    pub headline: String,
}

impl StepLimitsResult {
    /// One row per (phase, variant).
    pub fn csv(&self) -> String {
        let mut s = String::from("t_start_s,window_s,variant,accepted,rejected,rejected_fraction,h_median_s,h_mean_s,h_max_s,f_evals,factorizations,rebuild_events,rebuild_step_fraction,rejected_after_rebuild_fraction,speed_median_m_s,speed_p99_m_s,speed_max_m_s,worst_speed_m_s,worst_faster_fraction,worst_fast_fraction,worst_in_contact_fraction,wall_s,us_per_accepted_step\n");
        for p in &self.phases {
            for v in &p.variants {
                s.push_str(&format!(
                    "{:e},{:e},{},{},{},{},{:e},{:e},{:e},{},{},{},{},{},{:e},{:e},{:e},{:e},{},{},{},{},{}\n",
                    p.t_start_s,
                    p.window_s,
                    v.label,
                    v.accepted,
                    v.rejected,
                    v.rejected_fraction,
                    v.h_median_s,
                    v.h_mean_s,
                    v.h_max_s,
                    v.f_evals,
                    v.factorizations,
                    v.rebuild_events,
                    v.rebuild_step_fraction,
                    v.rejected_after_rebuild_fraction,
                    v.speed_median_m_s,
                    v.speed_p99_m_s,
                    v.speed_max_m_s,
                    v.worst_speed_m_s,
                    v.worst_faster_fraction,
                    v.worst_fast_fraction,
                    v.worst_in_contact_fraction,
                    v.wall_s,
                    v.us_per_accepted_step
                ));
            }
        }
        s
    }
}
