//! The Navigator's thread: it takes what the inbox holds, runs the
//! Navigator and publishes what comes out, timing cloud to plan; each batch
//! under `catch_unwind` and the watchdog (`supervise.rs`).

use std::panic::{catch_unwind, AssertUnwindSafe};

use super::supervise::*;
use super::*;

pub(super) struct Worker {
    pub(super) nav: Navigator,
    pub(super) sink: Arc<Mutex<Sink>>,
    pub(super) latencies: Vec<f32>,
    /// Arrival of the newest fused cloud no plan has used yet.
    pub(super) unplanned_cloud: Option<Instant>,
    /// The odom frame, for a fault's stop.
    pub(super) frame: String,
    pub(super) fault: Option<Fault>,
    pub(super) watch: Arc<Watch>,
    /// The node's ROS time, kept by the intake [ns].
    pub(super) clock: Arc<AtomicU64>,
    /// A fresh Navigator (lifecycle configure and cleanup).
    pub(super) rebuild: Option<Rebuild>,
    /// `/tf_static` as received, the newest per child frame, handed to a
    /// rebuilt Navigator (its publishers send it once).
    pub(super) statics: BTreeMap<String, hexnav_msgs::geometry_msgs::TransformStamped>,
}

/// Makes a Navigator from parameters.
pub(super) type Rebuild = Box<dyn Fn(Params) -> Result<Navigator, hexnav_core::CoreError> + Send>;

/// The most `/tf_static` child frames kept for a rebuilt Navigator.
const MAX_STATICS: usize = 1000;

pub(super) const MAX_LATENCY_SAMPLES: usize = 1 << 20;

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
            sink: Arc::new(Mutex::new(Sink {
                out,
                summary,
                active: false,
            })),
            latencies: Vec::new(),
            unplanned_cloud: None,
            frame: frame.to_string(),
            fault: None,
            watch: Arc::new(Watch::default()),
            clock: Arc::new(AtomicU64::new(0)),
            rebuild: None,
            statics: BTreeMap::new(),
        }
    }

    /// Starts the Navigator's thread on `inbox` and its watchdog (a batch
    /// longer than `limit_s` stops the robot); their handles.
    pub(super) fn spawn(
        mut self,
        inbox: &Arc<Inbox>,
        limit_s: f64,
        clock: Instant,
    ) -> std::io::Result<(
        std::thread::JoinHandle<NodeSummary>,
        std::thread::JoinHandle<()>,
    )> {
        install_panic_hook();
        self.clock = Arc::clone(&inbox.ros_now);
        self.watch.set_limit(limit_s);
        let context = WatchContext {
            sink: Arc::clone(&self.sink),
            cancel: Arc::clone(&inbox.cancel),
            frame: self.frame.clone(),
            clock: Arc::clone(&self.clock),
        };
        let watched = Arc::clone(&self.watch);
        let watchdog = std::thread::Builder::new()
            .name("hexnav-watchdog".into())
            .spawn(move || watched.run(clock, context))?;
        let inbox = Arc::clone(inbox);
        let ended = Arc::clone(&self.watch);
        let worker = std::thread::Builder::new()
            .name("hexnav-navigator".into())
            .spawn(move || self.run(inbox, clock))
            .inspect_err(|_| ended.done.store(true, Ordering::Release))?;
        Ok((worker, watchdog))
    }

    /// Publishes the Navigator's outputs; true if a plan (path or gait
    /// plan) went out.
    pub(super) fn emit(&mut self, outputs: Vec<Output>) -> bool {
        let mut planned = false;
        let mut sink = lock(&self.sink);
        // A batch the watchdog stopped publishes no plan after the stop.
        let tripped = self.watch.tripped();
        let Sink {
            out: o,
            summary: s,
            active,
        } = &mut *sink;
        let active = *active;
        if active {
            o.flush(s);
        }
        for output in outputs {
            match output {
                Output::Path(_) | Output::GaitPlan(_) if tripped => {}
                Output::Path(_)
                | Output::GaitPlan(_)
                | Output::HeightMap(_)
                | Output::Status(_)
                    if !active => {}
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
                tracing::warn!("injected fault: a panic at unix {} ns", unix_ns());
                panic!("injected fault: a panic after the first plan")
            }
            Some(Fault::StallAfterFirstPlan(d)) => {
                tracing::warn!(
                    "injected fault: a stall of {:.2} s from unix {} ns",
                    d.as_secs_f64(),
                    unix_ns()
                );
                std::thread::sleep(d);
            }
            None => {}
        }
    }

    /// Keeps `/tf_static`'s transforms for a rebuilt Navigator (at most
    /// [`MAX_STATICS`] child frames).
    fn keep_static(&mut self, m: &TFMessage) {
        for t in &m.transforms {
            if self.statics.len() < MAX_STATICS || self.statics.contains_key(&t.child_frame_id) {
                self.statics.insert(t.child_frame_id.clone(), t.clone());
            }
        }
    }

    /// A lifecycle transition's work on the Navigator.
    fn command(&mut self, c: Command) {
        let now = self.clock.load(Ordering::Relaxed);
        match c {
            Command::Forget => {
                let outputs = self.nav.shutdown(now, "deactivated");
                self.emit(outputs);
            }
            Command::Rebuild => {
                let Some(rebuild) = &self.rebuild else { return };
                match rebuild(self.nav.params().clone()) {
                    Ok(nav) => {
                        self.nav = nav;
                        self.unplanned_cloud = None;
                        let msg = TFMessage {
                            transforms: self.statics.values().cloned().collect(),
                        };
                        let input = Input::Transforms {
                            msg: &msg,
                            is_static: true,
                        };
                        self.nav.handle(now, input);
                    }
                    Err(e) => tracing::error!("lifecycle: the Navigator not rebuilt: {e}"),
                }
            }
        }
    }

    /// Hands the cloud (if any) to the Navigator.
    fn fuse(&mut self, cloud: Option<(u64, Instant, PointCloud2)>) {
        let Some((now, arrived, cloud)) = cloud else {
            return;
        };
        let before = self.nav.counters().plans;
        let fused = self.nav.counters().clouds;
        let outputs = self.nav.handle(now, Input::Cloud(&cloud));
        if self.nav.counters().clouds > fused {
            self.unplanned_cloud = Some(arrived);
        }
        self.emit_timed(outputs, before);
    }

    /// Runs one batch; true once the node is stopping.
    fn batch(&mut self, work: InboxState) -> bool {
        if let Some(p) = work.params {
            let limit_s = p.timeouts.plan_s;
            match self.nav.set_params(p) {
                Ok(()) => self.watch.set_limit(limit_s),
                Err(e) => tracing::warn!("parameters not applied: {e}"),
            }
        }
        for c in work.commands {
            self.command(c);
        }
        self.inject();
        // In arrival order: the queued inputs, the newest cloud among them
        // where it came, then the tick. Only the batch's last goal is
        // planned: the ones before it are only offered (checked, kept if
        // usable: a rejected last goal leaves the one before), and counted.
        let mut cloud = work.cloud;
        let last_goal = work
            .queue
            .iter()
            .rposition(|q| matches!(q.1, Queued::Goal(_)));
        for (i, (now, q)) in work.queue.into_iter().enumerate() {
            if i == work.cloud_at {
                self.fuse(cloud.take());
            }
            let before = self.nav.counters().plans;
            let outputs = match &q {
                Queued::Goal(m) if last_goal.is_some_and(|last| i < last) => {
                    lock(&self.sink).summary.goals_superseded += 1;
                    self.nav.offer_goal(now, m)
                }
                Queued::Odometry(m) => self.nav.handle(now, Input::Odometry(m)),
                Queued::Goal(m) => self.nav.handle(now, Input::Goal(m)),
                Queued::Transforms(m, is_static) => {
                    if *is_static {
                        self.keep_static(m);
                    }
                    self.nav.handle(
                        now,
                        Input::Transforms {
                            msg: m,
                            is_static: *is_static,
                        },
                    )
                }
            };
            self.emit_timed(outputs, before);
        }
        self.fuse(cloud);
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

    pub(super) fn run(mut self, inbox: Arc<Inbox>, clock: Instant) -> NodeSummary {
        let stopped = Arc::new(AtomicBool::new(false));
        PANIC_STOP.with(|cell| {
            *cell.borrow_mut() = Some(PanicStop {
                sink: Arc::clone(&self.sink),
                frame: self.frame.clone(),
                clock: Arc::clone(&self.clock),
                stopped: Arc::clone(&stopped),
            })
        });
        let watch = Arc::clone(&self.watch);
        while let Some(work) = inbox.take() {
            watch.begin(clock);
            let result = catch_unwind(AssertUnwindSafe(|| self.batch(work)));
            watch.end();
            match result {
                Ok(false) => {}
                Ok(true) => break,
                Err(payload) => {
                    let reason = format!("the Navigator panicked: {}", panic_message(&*payload));
                    if !stopped.load(Ordering::Acquire) {
                        let now = self.clock.load(Ordering::Relaxed);
                        lock(&self.sink).fault_stop(now, &self.frame, &reason);
                    }
                    tracing::error!("{reason}; stop published, the node exits");
                    inbox.fail();
                    break;
                }
            }
        }
        PANIC_STOP.with(|cell| cell.borrow_mut().take());
        watch.done.store(true, Ordering::Release);
        let mut s = std::mem::take(&mut lock(&self.sink).summary);
        s.plans = self.nav.counters().plans;
        s.clouds_fused = self.nav.counters().clouds;
        s.resets = self.nav.counters().resets;
        s.plans_cancelled = self.nav.counters().cancelled;
        (s.clouds_superseded, s.inputs_overflowed) = inbox
            .state
            .lock()
            .map(|st| (st.superseded, st.overflowed))
            .unwrap_or((0, 0));
        let mut l: Vec<f64> = self.latencies.iter().map(|&x| f64::from(x)).collect();
        l.sort_by(f64::total_cmp);
        s.latency_ms_p50 = percentile(&l, 0.5);
        s.latency_ms_p99 = percentile(&l, 0.99);
        s.latency_ms_max = l.last().copied();
        s.latency_samples = l.len();
        s
    }
}
