//! The Navigator's thread: it takes what the inbox holds, runs the
//! Navigator and publishes what comes out, timing cloud to plan.
//!
//! # Supervision
//! Each batch of inputs runs under `catch_unwind`: a panic in the
//! Navigator publishes a stop (an empty GaitPlan and Path, a zero Twist
//! when `cmd_vel` is on) and a FAULT status naming it, at once, and ends
//! the thread; the node then exits non-zero, so that a launch file's
//! `respawn` restarts it. A watchdog thread watches each batch: one
//! running longer than `timeouts.plan_s` raises the cancel flag (the plan
//! is given up) and publishes the same stop, so the robot never walks a
//! plan its planner has stopped answering for.

use std::panic::{catch_unwind, AssertUnwindSafe};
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

/// The output side and the summary, shared by the Navigator's thread and
/// the watchdog.
pub(super) struct Sink {
    pub(super) out: Outputs,
    pub(super) summary: NodeSummary,
}

/// Locks `m` even if a panic poisoned it (the outputs stay usable for a
/// stop).
pub(super) fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl Sink {
    /// Publishes a stop and a FAULT status saying `reason`, stamped `now`.
    pub(super) fn fault_stop(&mut self, now: u64, frame: &str, reason: &str) {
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
                state: NavigatorStatus::FAULT,
                reason: reason.to_string(),
                distance_to_goal_m: f32::NAN,
                ..NavigatorStatus::default()
            },
        );
        s.final_state = NavigatorStatus::state_name(NavigatorStatus::FAULT).to_string();
        s.faults.push(reason.to_string());
    }
}

/// What the watchdog sees of the batch in hand.
#[derive(Default)]
pub(super) struct Watch {
    /// When the batch began (the node's clock, ns; 0 = idle).
    started_ns: AtomicU64,
    /// The batch's ROS time, for the stop's stamp.
    ros_now: AtomicU64,
    /// The watchdog has stopped the robot for this batch.
    tripped: AtomicBool,
    /// The Navigator's thread has ended.
    done: AtomicBool,
}

/// Nanoseconds since `clock`, at least 1.
fn since(clock: Instant) -> u64 {
    (clock.elapsed().as_nanos() as u64).max(1)
}

impl Watch {
    fn begin(&self, clock: Instant, ros_now: u64) {
        self.ros_now.store(ros_now, Ordering::Relaxed);
        self.tripped.store(false, Ordering::Relaxed);
        self.started_ns.store(since(clock), Ordering::Release);
    }

    fn end(&self) {
        self.started_ns.store(0, Ordering::Release);
    }

    /// Checks every 10 ms until the Navigator's thread ends: a batch past
    /// `limit` gives its plan up and stops the robot, once.
    pub(super) fn run(&self, clock: Instant, limit: Duration, ctx: WatchContext) {
        while !self.done.load(Ordering::Acquire) {
            std::thread::sleep(Duration::from_millis(10));
            let started = self.started_ns.load(Ordering::Acquire);
            if started == 0 || self.tripped.load(Ordering::Relaxed) {
                continue;
            }
            let busy = Duration::from_nanos(since(clock).saturating_sub(started));
            if busy <= limit {
                continue;
            }
            self.tripped.store(true, Ordering::Relaxed);
            ctx.cancel.store(true, Ordering::Relaxed);
            let reason = format!(
                "planning has run {:.2} s, past timeouts.plan_s ({:.2} s): stopped, the plan given up",
                busy.as_secs_f64(),
                limit.as_secs_f64()
            );
            tracing::error!("{reason}");
            let now = self.ros_now.load(Ordering::Relaxed) + busy.as_nanos() as u64;
            lock(&ctx.sink).fault_stop(now, &ctx.frame, &reason);
        }
    }
}

/// What the watchdog needs besides the watch.
pub(super) struct WatchContext {
    pub(super) sink: Arc<Mutex<Sink>>,
    pub(super) cancel: Arc<AtomicBool>,
    pub(super) frame: String,
}

pub(super) struct Worker {
    pub(super) nav: Navigator,
    pub(super) sink: Arc<Mutex<Sink>>,
    pub(super) latencies: Vec<f32>,
    /// Arrival of the newest fused cloud no plan has used yet.
    pub(super) unplanned_cloud: Option<Instant>,
    /// The odom frame, for a fault's stop.
    pub(super) frame: String,
    pub(super) fault: Option<Fault>,
}

pub(super) const MAX_LATENCY_SAMPLES: usize = 1 << 20;

/// A panic's message.
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "a panic without a message".into())
}

impl Worker {
    /// A worker for `nav`, publishing on `out`, its summary naming `topics`.
    pub(super) fn new(nav: Navigator, out: Outputs, topics: &Topics, frame: &str) -> Self {
        let summary = NodeSummary {
            topics: Some(topics.clone()),
            final_state: "idle".into(),
            ..NodeSummary::default()
        };
        Self {
            nav,
            sink: Arc::new(Mutex::new(Sink { out, summary })),
            latencies: Vec::new(),
            unplanned_cloud: None,
            frame: frame.to_string(),
            fault: None,
        }
    }

    /// Starts the Navigator's thread on `inbox` and its watchdog (a batch
    /// longer than `limit` stops the robot); their handles.
    pub(super) fn spawn(
        self,
        inbox: &Arc<Inbox>,
        limit: Duration,
        clock: Instant,
    ) -> std::io::Result<(
        std::thread::JoinHandle<NodeSummary>,
        std::thread::JoinHandle<()>,
    )> {
        let watch = Arc::new(Watch::default());
        let context = WatchContext {
            sink: Arc::clone(&self.sink),
            cancel: Arc::clone(&inbox.cancel),
            frame: self.frame.clone(),
        };
        let watched = Arc::clone(&watch);
        let watchdog = std::thread::Builder::new()
            .name("hexnav-watchdog".into())
            .spawn(move || watched.run(clock, limit, context))?;
        let inbox = Arc::clone(inbox);
        let ended = Arc::clone(&watch);
        let worker = std::thread::Builder::new()
            .name("hexnav-navigator".into())
            .spawn(move || self.run(inbox, watch, clock))
            .inspect_err(|_| ended.done.store(true, Ordering::Release))?;
        Ok((worker, watchdog))
    }

    /// Publishes the Navigator's outputs; true if a plan (path or gait
    /// plan) went out.
    pub(super) fn emit(&mut self, outputs: Vec<Output>) -> bool {
        let mut planned = false;
        let mut sink = lock(&self.sink);
        let Sink { out: o, summary: s } = &mut *sink;
        o.flush(s);
        for output in outputs {
            match output {
                Output::Path(m) => {
                    planned = true;
                    o.path.send(s, m);
                }
                Output::GaitPlan(m) => {
                    planned = true;
                    if let Some(p) = &mut o.cmd_vel {
                        p.send(s, twist_of(&m, o.cycle_s));
                    }
                    o.gait.send(s, m);
                }
                Output::HeightMap(m) => o.map.send(s, m),
                Output::Status(m) => {
                    s.final_state =
                        hexnav_msgs::hexnav_msgs::NavigatorStatus::state_name(m.state).to_string();
                    if !m.reason.is_empty() {
                        tracing::info!("status {}: {}", s.final_state, m.reason);
                    }
                    o.status.send(s, m);
                }
                Output::Skipped { kind, reason } => {
                    if note_skip(&mut s.skipped, kind.name(), || reason.clone()) {
                        tracing::warn!("skipped input ({}): {reason}", kind.name());
                    } else {
                        tracing::debug!("skipped input ({}): {reason}", kind.name());
                    }
                }
            }
        }
        planned
    }

    /// Publishes `outputs`; when they hold a new plan, the latency from the
    /// arrival of the newest cloud it was planned on.
    pub(super) fn emit_timed(&mut self, outputs: Vec<Output>, plans_before: usize) {
        let planned = self.emit(outputs);
        if planned && self.nav.counters().plans > plans_before {
            if let Some(arrived) = self.unplanned_cloud.take() {
                if self.latencies.len() < MAX_LATENCY_SAMPLES {
                    self.latencies.push(arrived.elapsed().as_secs_f32() * 1e3);
                }
            }
        }
    }

    /// The fault to inject now, if one is due (once, after the first plan).
    fn inject(&mut self) {
        if self.nav.counters().plans == 0 {
            return;
        }
        match self.fault.take() {
            Some(Fault::PanicAfterFirstPlan) => {
                panic!("injected fault: a panic after the first plan")
            }
            Some(Fault::StallAfterFirstPlan(d)) => {
                tracing::warn!(
                    "injected fault: a stall of {:.2} s from unix {} ns",
                    d.as_secs_f64(),
                    std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map_or(0, |t| t.as_nanos())
                );
                std::thread::sleep(d);
            }
            None => {}
        }
    }

    /// Runs one batch; true once the node is stopping.
    fn batch(&mut self, work: InboxState) -> bool {
        if let Some(p) = work.params {
            if let Err(e) = self.nav.set_params(p) {
                tracing::warn!("parameters not applied: {e}");
            }
        }
        self.inject();
        for (now, q) in work.queue {
            let before = self.nav.counters().plans;
            let outputs = match &q {
                Queued::Odometry(m) => self.nav.handle(now, Input::Odometry(m)),
                Queued::Goal(m) => self.nav.handle(now, Input::Goal(m)),
                Queued::Transforms(m, is_static) => self.nav.handle(
                    now,
                    Input::Transforms {
                        msg: m,
                        is_static: *is_static,
                    },
                ),
            };
            self.emit_timed(outputs, before);
        }
        if let Some((now, arrived, cloud)) = work.cloud {
            let before = self.nav.counters().plans;
            let fused = self.nav.counters().clouds;
            let outputs = self.nav.handle(now, Input::Cloud(&cloud));
            if self.nav.counters().clouds > fused {
                self.unplanned_cloud = Some(arrived);
            }
            self.emit_timed(outputs, before);
        }
        if let Some(now) = work.tick {
            let before = self.nav.counters().plans;
            let outputs = self.nav.handle(now, Input::Tick);
            self.emit_timed(outputs, before);
        }
        if let Some(now) = work.stop {
            let outputs = self.nav.shutdown(now, "hexnav is shutting down");
            self.emit(outputs);
            return true;
        }
        false
    }

    pub(super) fn run(
        mut self,
        inbox: Arc<Inbox>,
        watch: Arc<Watch>,
        clock: Instant,
    ) -> NodeSummary {
        while let Some(work) = inbox.take() {
            let now = work.latest_ns();
            watch.begin(clock, now);
            let result = catch_unwind(AssertUnwindSafe(|| self.batch(work)));
            watch.end();
            match result {
                Ok(false) => {}
                Ok(true) => break,
                Err(payload) => {
                    let caught = std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map_or(0, |d| d.as_nanos());
                    let reason = format!("the Navigator panicked: {}", panic_message(&*payload));
                    lock(&self.sink).fault_stop(now, &self.frame, &reason);
                    tracing::error!(
                        "{reason} (caught at unix {caught} ns); stop published, the node exits"
                    );
                    inbox.fail();
                    break;
                }
            }
        }
        watch.done.store(true, Ordering::Release);
        let mut s = std::mem::take(&mut lock(&self.sink).summary);
        s.plans = self.nav.counters().plans;
        s.plans_cancelled = self.nav.counters().cancelled;
        s.clouds_superseded = inbox.state.lock().map(|st| st.superseded).unwrap_or(0);
        let mut l: Vec<f64> = self.latencies.iter().map(|&x| f64::from(x)).collect();
        l.sort_by(f64::total_cmp);
        s.latency_ms_p50 = percentile(&l, 0.5);
        s.latency_ms_p99 = percentile(&l, 0.99);
        s.latency_ms_max = l.last().copied();
        s.latency_samples = l.len();
        s
    }
}
