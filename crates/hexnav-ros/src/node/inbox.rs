//! The inbox between the DDS intake and the Navigator's thread: inputs
//! in order, the newest cloud winning over older ones not yet planned on.

use super::*;

/// One input for the Navigator thread, stamped on arrival.
pub(super) enum Queued {
    Odometry(Box<Odometry>),
    Goal(PoseStamped),
    Transforms(TFMessage, bool),
}

#[derive(Default)]
pub(super) struct InboxState {
    pub(super) queue: Vec<(u64, Queued)>,
    pub(super) cloud: Option<(u64, Instant, PointCloud2)>,
    pub(super) tick: Option<u64>,
    pub(super) params: Option<Params>,
    pub(super) superseded: u64,
    pub(super) stop: Option<u64>,
}

impl InboxState {
    pub(super) fn is_empty(&self) -> bool {
        self.queue.is_empty()
            && self.cloud.is_none()
            && self.tick.is_none()
            && self.params.is_none()
            && self.stop.is_none()
    }
}

/// The mailbox between the intake loop and the Navigator thread.
#[derive(Default)]
pub(super) struct Inbox {
    pub(super) state: Mutex<InboxState>,
    pub(super) ready: Condvar,
    /// Raised when an input makes the plan in flight moot (a new goal,
    /// shutdown): the Navigator gives that plan up at its next check.
    pub(super) cancel: Arc<AtomicBool>,
    /// The Navigator's thread ended on a fault: the intake stops too.
    pub(super) failed: AtomicBool,
    /// The node's ROS time at the latest intake event [ns], for the stamp
    /// of a stop the Navigator did not make.
    pub(super) ros_now: Arc<AtomicU64>,
}

impl Inbox {
    pub(super) fn with(&self, f: impl FnOnce(&mut InboxState)) {
        if let Ok(mut s) = self.state.lock() {
            f(&mut s);
        }
        self.ready.notify_one();
    }

    pub(super) fn push(&self, now: u64, q: Queued) {
        if matches!(q, Queued::Goal(_)) {
            self.cancel.store(true, Ordering::Relaxed);
        }
        self.with(|s| s.queue.push((now, q)));
    }

    /// The Navigator's thread has failed (it published a stop).
    pub(super) fn fail(&self) {
        self.failed.store(true, Ordering::Release);
    }

    pub(super) fn has_failed(&self) -> bool {
        self.failed.load(Ordering::Acquire)
    }

    pub(super) fn stop(&self, now: u64) {
        self.cancel.store(true, Ordering::Relaxed);
        self.with(|s| s.stop = Some(now.max(1)));
    }

    pub(super) fn cloud(&self, now: u64, cloud: PointCloud2) {
        self.with(|s| {
            if s.cloud.replace((now, Instant::now(), cloud)).is_some() {
                s.superseded += 1;
            }
        });
    }

    /// Waits for work; `None` once stopped and drained.
    pub(super) fn take(&self) -> Option<InboxState> {
        let mut s = self.state.lock().ok()?;
        while s.is_empty() {
            s = self.ready.wait(s).ok()?;
        }
        let superseded = s.superseded;
        let taken = std::mem::take(&mut *s);
        s.superseded = superseded;
        // What raised the flag is in this batch now.
        if taken.stop.is_none() {
            self.cancel.store(false, Ordering::Relaxed);
        }
        Some(taken)
    }
}
