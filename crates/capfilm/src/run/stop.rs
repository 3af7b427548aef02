//! Stopping a run on SIGTERM (preemption, `scancel --signal=TERM`, a batch
//! system's time limit): [`install`] registers the handler with
//! `signal-hook`; the run loop checks [`requested`] before every step and
//! stops at that step boundary without writing anything, so the run
//! directory holds exactly what the last *scheduled* checkpoint left (an
//! unscheduled checkpoint would not resume bit-identically: neighbour lists
//! are rebuilt and steps clipped only at scheduled ones). `run --resume`
//! then continues from that checkpoint, bit-identically. A second SIGTERM
//! ends the process at once.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

/// Exit status of a run stopped by SIGTERM (128 + 15, the shell's convention).
pub const STOPPED_EXIT_CODE: i32 = 143;

static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Register the SIGTERM handler (idempotent).
pub fn install() -> std::io::Result<()> {
    if FLAG.get().is_some() {
        return Ok(());
    }
    let flag = Arc::new(AtomicBool::new(false));
    // a second SIGTERM (flag already set) terminates at once
    signal_hook::flag::register_conditional_shutdown(
        signal_hook::consts::SIGTERM,
        STOPPED_EXIT_CODE,
        Arc::clone(&flag),
    )?;
    signal_hook::flag::register(signal_hook::consts::SIGTERM, Arc::clone(&flag))?;
    let _ = FLAG.set(flag);
    Ok(())
}

/// Whether a SIGTERM has arrived since [`install`].
pub fn requested() -> bool {
    FLAG.get().is_some_and(|f| f.load(Ordering::Relaxed))
}
