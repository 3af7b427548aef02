//! The machine load that every part of the performance study states beside
//! its wall times (the machine is shared: docs/DESIGN.md §17).

/// The 1-, 5- and 15-minute load averages as `/proc/loadavg` gives them
/// ("unknown" where it cannot be read): every part of the study states the
/// load its wall times were measured under.
pub(crate) fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "unknown".into())
}

/// The 1-minute load average (NaN where it cannot be read).
pub(crate) fn load1() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(f64::NAN)
}
