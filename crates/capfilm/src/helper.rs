//! The second core on the serial path (docs/DESIGN.md §16): one helper
//! thread that runs independent pieces of a step while the caller goes on.
//!
//! Below [`PAR_MIN_PAIRS`] pairs the force pass is serial: at the paper's
//! N = 2000 a rayon fork–join per step costs more than it saves, because the
//! pool's worker falls asleep between steps and each join wakes it (measured
//! in `validation/performance/PROFILE.md`, stop 18). The helper instead stays
//! awake between steps: after a job it polls for the next one [`SPINS`]
//! times (≈ 0.6 ms on the 2-core test machine, longer than a step at
//! N = 2000) and only then blocks, so a paused run does not hold a core.
//!
//! A task owns its inputs and outputs; it travels to the helper in a box
//! and comes back in the same box through its caller's [`Lane`], so nothing
//! is shared, nothing is `unsafe`, and a step allocates nothing (the tests
//! that steps between rebuilds do not allocate hold with the helper on). A
//! task computes exactly what the caller would have computed, the same
//! operations in the same order: results are bit-identical whatever the
//! thread count. The tasks: the tail of each conservative force pass and of
//! each partial pass of the multirate inner steps, the damped pairs of the
//! Verlet step's closing half sweep beside its force pass (`dynamics/`), a
//! step's Brownian
//! variates beside the step (`solvers/noise.rs`, `simulation.rs`), half
//! of the occluder lists of a re-triangulation
//! (`neighbors/line_of_sight.rs`), and, as a background task that the run
//! collects at its next output ([`Lane::send_background`]; meanwhile the
//! steps do their own tasks), an output's structure analysis and
//! trajectory frame (`run/record.rs`).
//!
//! The helper is used only when more than one thread is available
//! (`rayon::current_num_threads()`, i.e. `RAYON_NUM_THREADS` or the pool a
//! run is installed in), the force pass is serial, and the caller is not one
//! of several runs going on in parallel ([`without`]: ensembles and sweeps
//! run their jobs inside it, and each of their runs has a core already).

use crate::forces::PAR_MIN_PAIRS;
use std::any::Any;
use std::cell::Cell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TryRecvError, TrySendError};
use std::sync::{Mutex, OnceLock};

/// Polls of a channel before a wait blocks (0.55–0.61 ms on the 2-core
/// test machine, measured).
pub const SPINS: u32 = 20_000;

/// Work the helper can do: inputs and outputs in the value itself.
pub trait Task: Send + 'static {
    fn run(&mut self);
}

/// A task with the way back to its lane; `background`: sent by
/// [`Lane::send_background`].
struct Carried<T> {
    task: T,
    reply: SyncSender<Box<Carried<T>>>,
    background: bool,
}

/// A background task is out on the helper ([`Lane::send_background`]):
/// meanwhile [`available`] says no, so that the step's own tasks are done
/// by their callers instead of queueing behind it.
static BACKGROUND: AtomicBool = AtomicBool::new(false);

/// Tests that count the tasks their steps gave the helper run inside
/// [`foreground_only`]: meanwhile no background task is accepted.
#[cfg(test)]
static FOREGROUND: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Run `f` (a test counting its helper tasks) with no background task out
/// on the helper: waits for one that is out, refuses new ones meanwhile.
#[cfg(test)]
pub fn foreground_only<R>(f: impl FnOnce() -> R) -> R {
    FOREGROUND.fetch_add(1, Ordering::AcqRel);
    while BACKGROUND.load(Ordering::Acquire) {
        std::thread::yield_now();
    }
    let r = f();
    FOREGROUND.fetch_sub(1, Ordering::AcqRel);
    r
}

#[cfg(test)]
fn foreground() -> bool {
    FOREGROUND.load(Ordering::Acquire) > 0
}

#[cfg(not(test))]
fn foreground() -> bool {
    false
}

/// What the helper's inbox holds: any carried task.
trait Job: Send {
    fn run_and_return(self: Box<Self>);
    fn into_any(self: Box<Self>) -> Box<dyn Any>;
}

impl<T: Task> Job for Carried<T> {
    fn run_and_return(mut self: Box<Self>) {
        self.task.run();
        if std::mem::take(&mut self.background) {
            // before the reply: its caller may send the next one at once
            BACKGROUND.store(false, Ordering::Release);
        }
        let reply = self.reply.clone();
        // the lane may have gone (its owner dropped mid-step): then the
        // task goes with it
        let _ = reply.send(self);
    }

    fn into_any(self: Box<Self>) -> Box<dyn Any> {
        self
    }
}

/// The process's helper thread.
pub struct Helper {
    jobs: SyncSender<Box<dyn Job>>,
}

/// The next message of `rx`, polled [`SPINS`] times, then polled between
/// yields of the thread (`block`: then blocking instead); `None` when the
/// other side has gone. A caller waiting for its task does not block: a
/// blocking receive allocates its waker on first use, and a step must not
/// allocate.
fn spin_recv<T>(rx: &Receiver<T>, block: bool) -> Option<T> {
    let mut polls = 0u32;
    loop {
        match rx.try_recv() {
            Ok(m) => return Some(m),
            Err(TryRecvError::Disconnected) => return None,
            Err(TryRecvError::Empty) if polls < SPINS => {
                polls += 1;
                std::hint::spin_loop();
            }
            Err(TryRecvError::Empty) if block => return rx.recv().ok(),
            Err(TryRecvError::Empty) => std::thread::yield_now(),
        }
    }
}

impl Helper {
    fn spawn() -> Option<Self> {
        // room for the tasks of one step (noise, damped pairs) and of other
        // callers without blocking
        let (jobs, inbox) = mpsc::sync_channel::<Box<dyn Job>>(8);
        std::thread::Builder::new()
            .name("capfilm-helper".into())
            .spawn(move || {
                while let Some(job) = spin_recv(&inbox, true) {
                    job.run_and_return();
                }
            })
            .ok()?;
        Some(Helper { jobs })
    }
}

/// One caller's task and its way to the helper and back: the task is either
/// here (to fill and read) or out on the helper.
pub struct Lane<T: Task> {
    here: Option<Box<Carried<T>>>,
    out: bool,
    // in a mutex so that an owner holding a lane stays `Sync`; the only
    // sender is the one the task carries, so a task lost on the helper
    // disconnects the channel instead of leaving its caller waiting
    back: Mutex<Receiver<Box<Carried<T>>>>,
}

impl<T: Task> Lane<T> {
    pub fn new(task: T) -> Self {
        let (reply, back) = mpsc::sync_channel(1);
        Lane {
            here: Some(Box::new(Carried {
                task,
                reply,
                background: false,
            })),
            out: false,
            back: Mutex::new(back),
        }
    }

    /// The task, when it is here (not out on the helper).
    pub fn task(&mut self) -> Option<&mut T> {
        self.here.as_mut().map(|c| &mut c.task)
    }

    /// Whether the task is out on the helper.
    pub fn is_out(&self) -> bool {
        self.out
    }

    /// Whether the task is back from the helper (or was never out),
    /// without waiting.
    pub fn is_back(&mut self) -> bool {
        if !self.out {
            return true;
        }
        match self.back.get_mut().map(|rx| rx.try_recv()) {
            Ok(Ok(c)) => {
                self.here = Some(c);
                self.out = false;
                true
            }
            _ => false,
        }
    }

    /// Hand the task to `helper`; false (the task stays here) when it is
    /// out already, the helper's inbox is full or the helper has gone.
    pub fn send(&mut self, helper: &Helper) -> bool {
        let Some(c) = self.here.take() else {
            return false;
        };
        // a full inbox (other callers' tasks queued) or a helper gone: the
        // caller does it itself rather than wait
        match helper.jobs.try_send(c) {
            Ok(()) => {
                self.out = true;
                true
            }
            Err(TrySendError::Full(c) | TrySendError::Disconnected(c)) => {
                self.here = c.into_any().downcast().ok();
                false
            }
        }
    }

    /// Hand the task to `helper` as a background task: one that takes long
    /// (milliseconds: an output's structure analysis) and that the caller
    /// collects later. Until it is done [`available`] is `None`, so the
    /// short tasks of the steps in between are done by their callers (the
    /// same results: every task computes what its caller would). False
    /// (the task stays here) when another background task is out or the
    /// task cannot be sent.
    pub fn send_background(&mut self, helper: &Helper) -> bool {
        if self.here.is_none() || foreground() || BACKGROUND.swap(true, Ordering::AcqRel) {
            return false;
        }
        if foreground() {
            // a `foreground_only` began between the check and the swap
            BACKGROUND.store(false, Ordering::Release);
            return false;
        }
        if let Some(c) = self.here.as_mut() {
            c.background = true;
        }
        if self.send(helper) {
            return true;
        }
        if let Some(c) = self.here.as_mut() {
            c.background = false;
        }
        BACKGROUND.store(false, Ordering::Release);
        false
    }

    /// Wait for the task to come back (when it is out) and give it; `None`
    /// when it never came back (the helper has gone), and the lane takes a
    /// task from `fresh` for the next time.
    pub fn wait(&mut self, fresh: impl FnOnce() -> T) -> Option<&mut T> {
        if std::mem::take(&mut self.out) {
            self.here = self.back.get_mut().ok().and_then(|rx| spin_recv(rx, false));
        }
        if self.here.is_none() {
            *self = Lane::new(fresh());
            return None;
        }
        self.task()
    }
}

thread_local! {
    static DISABLED: Cell<bool> = const { Cell::new(false) };
}

/// Run `f` with the helper off on this thread: for each of several runs
/// going on in parallel (ensembles, sweeps), which have a core each already.
pub fn without<R>(f: impl FnOnce() -> R) -> R {
    let before = DISABLED.with(|d| d.replace(true));
    let r = f();
    DISABLED.with(|d| d.set(before));
    r
}

/// The helper, when it pays for a step over `pairs` pairs: more than one
/// thread is available, the force pass is serial (from [`PAR_MIN_PAIRS`]
/// pairs on, the pool has both cores), the caller is not inside
/// [`without`], and no background task is out.
pub fn available(pairs: usize) -> Option<&'static Helper> {
    static HELPER: OnceLock<Option<Helper>> = OnceLock::new();
    if pairs >= PAR_MIN_PAIRS
        || rayon::current_num_threads() < 2
        || DISABLED.with(|d| d.get())
        || BACKGROUND.load(Ordering::Acquire)
    {
        return None;
    }
    HELPER.get_or_init(Helper::spawn).as_ref()
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Sum {
        upto: u64,
        total: u64,
    }

    impl Task for Sum {
        fn run(&mut self) {
            self.total = (0..=self.upto).sum();
        }
    }

    #[test]
    fn tasks_come_back_with_their_results_through_their_own_lanes() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        // no other test's background task on the helper meanwhile
        pool.install(|| {
            foreground_only(|| {
                let h = available(10).expect("a helper with two threads");
                let fresh = || Sum { upto: 0, total: 0 };
                let (mut a, mut b) = (Lane::new(fresh()), Lane::new(fresh()));
                for round in 1..4u64 {
                    a.task().unwrap().upto = 1000 * round;
                    b.task().unwrap().upto = 10 * round;
                    assert!(a.send(h) && b.send(h));
                    assert!(a.is_out() && a.task().is_none() && !a.send(h));
                    let tb = b.wait(fresh).unwrap().total;
                    let ta = a.wait(fresh).unwrap().total;
                    let n = |k: u64| k * (k + 1) / 2;
                    assert_eq!((ta, tb), (n(1000 * round), n(10 * round)));
                }
            })
        });
    }

    #[test]
    fn no_helper_with_one_thread_inside_without_or_on_the_parallel_path() {
        let one = rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .build()
            .unwrap();
        assert!(one.install(|| available(10)).is_none());
        let two = rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap();
        two.install(|| {
            assert!(available(PAR_MIN_PAIRS).is_none());
            assert!(without(|| available(10)).is_none());
            assert!(available(10).is_some());
        });
    }
}
