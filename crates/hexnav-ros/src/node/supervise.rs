//! Supervision of the Navigator's thread: what a fault publishes, the
//! watchdog of each batch, and the panic hook.
//!
//! Each batch of inputs runs under `catch_unwind` (`worker.rs`). A panic in
//! the Navigator publishes a stop (an empty GaitPlan and Path, a zero
//! Twist when `cmd_vel` is on) and a FAULT status naming it, from the
//! panic hook (before the default hook prints anything), and ends the
//! thread; the node then exits non-zero, so that a launch file's `respawn`
//! restarts it. The watchdog gives each batch `timeouts.plan_s`: past it,
//! the cancel flag is raised (the plan is given up), the same stop goes
//! out, and that batch publishes no plan after it, so the robot never
//! walks a plan its planner has stopped answering for.

use std::cell::RefCell;
use std::sync::PoisonError;

use super::*;
use hexnav_msgs::builtin_interfaces::Time;
use hexnav_msgs::std_msgs::Header;

/// A fault injected into the Navigator's thread, for the tests of its
/// supervision (`hexnav run` takes one from `HEXNAV_FAULT`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Fault {
    /// Panic in the first batch after the first plan.
    PanicAfterFirstPlan,
    /// Block for this long in the first batch after the first plan.
    StallAfterFirstPlan(Duration),
}

impl std::str::FromStr for Fault {
    type Err = String;

    /// `panic-after-first-plan` or `stall-after-first-plan:SECONDS`.
    fn from_str(s: &str) -> Result<Self, String> {
        match s.split_once(':') {
            None if s == "panic-after-first-plan" => Ok(Fault::PanicAfterFirstPlan),
            Some(("stall-after-first-plan", secs)) => secs
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && (0.0..=3600.0).contains(v))
                .map(|v| Fault::StallAfterFirstPlan(Duration::from_secs_f64(v)))
                .ok_or_else(|| format!("{secs:?} is not a number of seconds in [0, 3600]")),
            _ => Err(format!(
                "{s:?}: expected panic-after-first-plan or stall-after-first-plan:SECONDS"
            )),
        }
    }
}

/// Wall-clock time [ns since the Unix epoch], for the fault logs the tests
/// time the stop against.
pub(super) fn unix_ns() -> u128 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |t| t.as_nanos())
}

/// The output side and the summary, shared by the Navigator's thread, the
/// watchdog and the panic hook.
pub(super) struct Sink {
    pub(super) out: Outputs,
    pub(super) summary: NodeSummary,
    /// Outputs on (the lifecycle state is active): off, the Navigator's
    /// outputs are dropped (a fault's stop still goes out).
    pub(super) active: bool,
}

/// Locks `m` even if a panic poisoned it (the outputs stay usable for a
/// stop).
pub(super) fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl Sink {
    /// Publishes a stop and a FAULT status saying `reason`, stamped `now`.
    pub(super) fn fault_stop(&mut self, now: u64, frame: &str, reason: &str) {
        self.stop(now, frame, NavigatorStatus::FAULT, reason);
        self.summary.faults.push(reason.to_string());
    }

    /// Publishes a stop (empty GaitPlan and Path, a zero Twist when
    /// `cmd_vel` is on) and a status in `state` saying `reason`.
    pub(super) fn stop(&mut self, now: u64, frame: &str, state: u8, reason: &str) {
        let header = Header {
            stamp: Time::from_nanos(now),
            frame_id: frame.to_string(),
        };
        let s = &mut self.summary;
        let o = &mut self.out;
        let stop = GaitPlan {
            header: header.clone(),
            commands: Vec::new(),
            poses: Vec::new(),
        };
        if let Some(p) = &mut o.cmd_vel {
            p.send(s, twist_of(&stop, o.cycle_s));
        }
        o.gait.send(s, stop);
        o.path.send(
            s,
            Path {
                header: header.clone(),
                poses: Vec::new(),
            },
        );
        o.status.send(
            s,
            NavigatorStatus {
                header,
                state,
                reason: reason.to_string(),
                distance_to_goal_m: f32::NAN,
                ..NavigatorStatus::default()
            },
        );
        s.final_state = NavigatorStatus::state_name(state).to_string();
    }
}

/// What the watchdog sees of the batch in hand.
#[derive(Default)]
pub(super) struct Watch {
    /// Batches begun so far: the number of the one in hand.
    batch: AtomicU64,
    /// When the batch in hand began (the node's clock, ns; 0 = idle).
    started_ns: AtomicU64,
    /// The batch the watchdog stopped the robot for (0 = none).
    tripped: AtomicU64,
    /// `timeouts.plan_s` [ns], kept current as parameters change.
    limit_ns: AtomicU64,
    /// The Navigator's thread has ended.
    pub(super) done: AtomicBool,
}

/// Nanoseconds since `clock`, at least 1.
fn since(clock: Instant) -> u64 {
    (clock.elapsed().as_nanos() as u64).max(1)
}

impl Watch {
    pub(super) fn begin(&self, clock: Instant) {
        self.batch.fetch_add(1, Ordering::AcqRel);
        self.started_ns.store(since(clock), Ordering::Release);
    }

    pub(super) fn end(&self) {
        self.started_ns.store(0, Ordering::Release);
    }

    /// True if the watchdog stopped the robot during the batch in hand.
    pub(super) fn tripped(&self) -> bool {
        self.tripped.load(Ordering::Acquire) == self.batch.load(Ordering::Acquire)
    }

    /// Sets the limit a batch may run [s].
    pub(super) fn set_limit(&self, limit_s: f64) {
        self.limit_ns
            .store((limit_s * 1e9) as u64, Ordering::Relaxed);
    }

    /// Checks every 10 ms until the Navigator's thread ends: a batch past
    /// the limit gives its plan up and stops the robot, once.
    pub(super) fn run(&self, clock: Instant, ctx: WatchContext) {
        while !self.done.load(Ordering::Acquire) {
            std::thread::sleep(Duration::from_millis(10));
            let batch = self.batch.load(Ordering::Acquire);
            let started = self.started_ns.load(Ordering::Acquire);
            if started == 0 || self.tripped.load(Ordering::Acquire) == batch {
                continue;
            }
            let busy = since(clock).saturating_sub(started);
            let limit = self.limit_ns.load(Ordering::Relaxed);
            if busy <= limit {
                continue;
            }
            // The worker publishes under this lock too: once it is held,
            // the batch seen above is either still running (then it is
            // stopped, and publishes no plan after this) or over.
            let mut sink = lock(&ctx.sink);
            if self.batch.load(Ordering::Acquire) != batch
                || self.started_ns.load(Ordering::Acquire) != started
            {
                continue;
            }
            self.tripped.store(batch, Ordering::Release);
            ctx.cancel.store(true, Ordering::Relaxed);
            let reason = format!(
                "a batch of the Navigator has run {:.2} s, past timeouts.plan_s ({:.2} s): \
                 stopped, the plan given up",
                busy as f64 / 1e9,
                limit as f64 / 1e9
            );
            tracing::error!("{reason}");
            sink.fault_stop(ctx.clock.load(Ordering::Relaxed), &ctx.frame, &reason);
        }
    }
}

/// What the watchdog needs besides the watch.
pub(super) struct WatchContext {
    pub(super) sink: Arc<Mutex<Sink>>,
    pub(super) cancel: Arc<AtomicBool>,
    pub(super) frame: String,
    /// The node's ROS time, kept by the intake [ns].
    pub(super) clock: Arc<AtomicU64>,
}

/// What the panic hook needs to stop the robot from a Navigator's thread.
pub(super) struct PanicStop {
    pub(super) sink: Arc<Mutex<Sink>>,
    pub(super) frame: String,
    pub(super) clock: Arc<AtomicU64>,
    /// Set once the hook has published the stop.
    pub(super) stopped: Arc<AtomicBool>,
}

thread_local! {
    /// On a Navigator's thread: where the panic hook publishes its stop.
    pub(super) static PANIC_STOP: RefCell<Option<PanicStop>> = const { RefCell::new(None) };
}

/// A panic's message.
pub(super) fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

/// Installs (once per process) a panic hook that, on a Navigator's thread,
/// publishes the stop before the previous hook runs: printing a backtrace
/// can take a second.
pub(super) fn install_panic_hook() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let previous = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            let _ = PANIC_STOP.try_with(|cell| {
                let Ok(slot) = cell.try_borrow() else { return };
                let Some(p) = slot.as_ref() else { return };
                // try_lock: a panic while this thread holds the sink leaves
                // the stop to the catch handler, once unwinding released it.
                let Ok(mut sink) = p.sink.try_lock() else {
                    return;
                };
                let reason = format!("the Navigator panicked: {}", panic_message(info.payload()));
                sink.fault_stop(p.clock.load(Ordering::Relaxed), &p.frame, &reason);
                drop(sink);
                p.stopped.store(true, Ordering::Release);
            });
            previous(info);
        }));
    });
}
