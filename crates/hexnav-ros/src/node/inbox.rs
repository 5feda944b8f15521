//! The inbox between the DDS intake and the Navigator's thread: inputs
//! in order, the newest cloud winning over older ones not yet planned on.

use super::*;

/// Most odometry, goal and transform messages waiting for the Navigator's
/// thread (a minute of 50 Hz odometry and 100 Hz transforms); clouds wait
/// one at a time, the newest.
pub(super) const MAX_QUEUED: usize = 10_000;

/// One input for the Navigator thread, stamped on arrival.
pub(super) enum Queued {
    Odometry(Box<Odometry>),
    Goal(PoseStamped),
    Transforms(TFMessage, bool),
}

/// Work for the Navigator's thread from a lifecycle transition.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Command {
    /// A fresh Navigator from the parameters in use (configure, cleanup).
    Rebuild,
    /// Forget the goal and plan (deactivate, shutdown).
    Forget,
}

#[derive(Default)]
pub(super) struct InboxState {
    pub(super) commands: Vec<Command>,
    pub(super) queue: Vec<(u64, Queued)>,
    pub(super) cloud: Option<(u64, Instant, PointCloud2)>,
    /// How many queued inputs came before the cloud (its place in arrival
    /// order).
    pub(super) cloud_at: usize,
    pub(super) tick: Option<u64>,
    pub(super) params: Option<Params>,
    pub(super) superseded: u64,
    /// Queued inputs dropped, oldest first, past [`MAX_QUEUED`].
    pub(super) overflowed: u64,
    pub(super) stop: Option<u64>,
}

impl InboxState {
    pub(super) fn is_empty(&self) -> bool {
        self.queue.is_empty()
            && self.commands.is_empty()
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
    /// The lifecycle state is active: odometry, clouds and goals are taken.
    pub(super) active: AtomicBool,
    /// Inputs not taken because the node was not active.
    pub(super) ignored: AtomicU64,
}

impl Inbox {
    pub(super) fn with(&self, f: impl FnOnce(&mut InboxState)) {
        if let Ok(mut s) = self.state.lock() {
            f(&mut s);
        }
        self.ready.notify_one();
    }

    /// False (and the input counted) when the node is not active:
    /// odometry, clouds and goals wait for `activate`; transforms do not.
    pub(super) fn takes(&self, q: Option<&Queued>) -> bool {
        if matches!(q, Some(Queued::Transforms(..))) || self.active.load(Ordering::Acquire) {
            return true;
        }
        self.ignored.fetch_add(1, Ordering::Relaxed);
        false
    }

    pub(super) fn push(&self, now: u64, q: Queued) {
        if matches!(q, Queued::Goal(_)) {
            self.cancel.store(true, Ordering::Relaxed);
        }
        self.with(|s| {
            if s.queue.len() >= MAX_QUEUED {
                // A Navigator this far behind (a plan the watchdog is
                // stopping): the oldest input goes, counted.
                s.queue.remove(0);
                s.overflowed += 1;
                s.cloud_at = s.cloud_at.saturating_sub(1);
            }
            s.queue.push((now, q))
        });
    }

    /// Inputs waiting are dropped (transforms kept) and `Forget` queued
    /// after them: nothing taken while active reaches the Navigator after
    /// a deactivate.
    pub(super) fn forget(&self) {
        self.with(|s| {
            s.queue.retain(|q| matches!(q.1, Queued::Transforms(..)));
            s.cloud = None;
            s.cloud_at = 0;
            s.commands.push(Command::Forget);
        });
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
            s.cloud_at = s.queue.len();
        });
    }

    /// Waits for work; `None` once stopped and drained.
    pub(super) fn take(&self) -> Option<InboxState> {
        let mut s = self.state.lock().ok()?;
        while s.is_empty() {
            s = self.ready.wait(s).ok()?;
        }
        let (superseded, overflowed) = (s.superseded, s.overflowed);
        let taken = std::mem::take(&mut *s);
        s.superseded = superseded;
        s.overflowed = overflowed;
        // What raised the flag is in this batch now.
        if taken.stop.is_none() {
            self.cancel.store(false, Ordering::Relaxed);
        }
        Some(taken)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_queue_keeps_the_newest_inputs_within_its_bound() {
        let inbox = Inbox::default();
        for i in 0..MAX_QUEUED as u64 + 5 {
            inbox.push(i + 1, Queued::Odometry(Box::default()));
        }
        let taken = inbox.take().expect("work");
        assert_eq!(taken.queue.len(), MAX_QUEUED);
        assert_eq!(taken.queue.first().map(|q| q.0), Some(6), "the oldest went");
        assert_eq!(inbox.state.lock().unwrap().overflowed, 5);
    }
}
