//! `hexnav run`: the Navigator as a ROS 2 node.
//!
//! ```text
//!  DDS readers ──> one tokio::select! loop ──> Inbox (odometry, goal, tf in
//!  (points, odom,   (intake only: stamps,       order; only the newest
//!   goal, tf,        counts, never plans)       cloud; ticks; new params)
//!   tf_static)                                      │
//!  timer (ticks) ─┘                                 v
//!  Ctrl-C/SIGTERM ┘          navigator thread: Navigator::handle -> publishers
//! ```
//!
//! The loop never waits on planning: a cloud that arrives while the
//! Navigator is busy replaces the one waiting (newest cloud wins, counted as
//! superseded), so there is no backlog. The Navigator thread publishes what
//! the Navigator returns; a stop goes out on shutdown, then the node is
//! dropped before its context, so peers are told it left.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use futures::StreamExt;
use ros2_client::{NodeOptions, ParameterValue, Publisher};
use serde::Serialize;

use super::args::Remap;
use super::dds::{self, Domain};
use super::parameters::{check_set, flatten};
use hexnav_core::capability::CapabilityModel;
use hexnav_msgs::geometry_msgs::{PoseStamped, Twist, Vector3};
use hexnav_msgs::grid_map_msgs::GridMap;
use hexnav_msgs::hexnav_msgs::{GaitPlan, NavigatorStatus};
use hexnav_msgs::nav_msgs::{Odometry, Path};
use hexnav_msgs::sensor_msgs::PointCloud2;
use hexnav_msgs::tf2_msgs::TFMessage;
use hexnav_nav::names::{resolve_and_remap, NameError};
use hexnav_nav::navigator::{Input, Navigator, Output};
use hexnav_nav::params::{Params, Topics};
use hexnav_nav::report::{note_skip, percentile, SkipEntry};

/// How the node is started.
pub struct NodeConfig {
    /// Node name (`-r __node:=`), default `hexnav`.
    pub name: String,
    /// Namespace (`-r __ns:=`), normalised, default `/`.
    pub namespace: String,
    /// `-r from:=to` rules.
    pub remaps: Vec<Remap>,
    /// The parameters (file and `-p` overrides, validated).
    pub params: Params,
    /// The capability weights.
    pub model: CapabilityModel,
    /// DDS domain and loopback-only mode.
    pub domain: Domain,
    /// `use_sim_time`: stamps from `/clock`.
    pub use_sim_time: bool,
    /// Period of the timer that lets the Navigator notice stale inputs.
    pub tick: Duration,
}

/// What a node run did (printed on exit by `hexnav run`).
#[derive(Debug, Clone, Default, Serialize)]
pub struct NodeSummary {
    /// The resolved topic names.
    pub topics: Option<Topics>,
    /// Messages taken, per input topic.
    pub received: BTreeMap<String, u64>,
    /// Messages that did not decode (bad CDR), per topic: counted, skipped.
    pub malformed: BTreeMap<String, SkipEntry>,
    /// Clouds replaced by a newer one before the Navigator took them.
    pub clouds_superseded: u64,
    /// Inputs the Navigator skipped, by kind.
    pub skipped: BTreeMap<String, SkipEntry>,
    /// Messages published, per output topic.
    pub published: BTreeMap<String, u64>,
    /// Messages not sent because no subscriber was discovered (the latest
    /// one goes out when one appears), per output topic.
    pub held_back: BTreeMap<String, u64>,
    /// Publishes that failed, per output topic.
    pub publish_errors: BTreeMap<String, SkipEntry>,
    /// Plans computed.
    pub plans: usize,
    /// Plans given up in flight for a newer goal (or shutdown).
    pub plans_cancelled: usize,
    /// From a cloud's arrival to the publication of the plan it led to [ms]:
    /// median, 99th percentile, max, and how many.
    pub latency_ms_p50: Option<f64>,
    /// 99th percentile [ms].
    pub latency_ms_p99: Option<f64>,
    /// Longest [ms].
    pub latency_ms_max: Option<f64>,
    /// Clouds that led to a plan publication.
    pub latency_samples: usize,
    /// The Navigator's final state.
    pub final_state: String,
}

/// One input for the Navigator thread, stamped on arrival.
enum Queued {
    Odometry(Box<Odometry>),
    Goal(PoseStamped),
    Transforms(TFMessage, bool),
}

#[derive(Default)]
struct InboxState {
    queue: Vec<(u64, Queued)>,
    cloud: Option<(u64, Instant, PointCloud2)>,
    tick: Option<u64>,
    params: Option<Params>,
    superseded: u64,
    stop: Option<u64>,
}

impl InboxState {
    fn is_empty(&self) -> bool {
        self.queue.is_empty()
            && self.cloud.is_none()
            && self.tick.is_none()
            && self.params.is_none()
            && self.stop.is_none()
    }
}

/// The mailbox between the intake loop and the Navigator thread.
#[derive(Default)]
struct Inbox {
    state: Mutex<InboxState>,
    ready: Condvar,
    /// Raised when an input makes the plan in flight moot (a new goal,
    /// shutdown): the Navigator gives that plan up at its next check.
    cancel: Arc<AtomicBool>,
}

impl Inbox {
    fn with(&self, f: impl FnOnce(&mut InboxState)) {
        if let Ok(mut s) = self.state.lock() {
            f(&mut s);
        }
        self.ready.notify_one();
    }

    fn push(&self, now: u64, q: Queued) {
        if matches!(q, Queued::Goal(_)) {
            self.cancel.store(true, Ordering::Relaxed);
        }
        self.with(|s| s.queue.push((now, q)));
    }

    fn stop(&self, now: u64) {
        self.cancel.store(true, Ordering::Relaxed);
        self.with(|s| s.stop = Some(now.max(1)));
    }

    fn cloud(&self, now: u64, cloud: PointCloud2) {
        self.with(|s| {
            if s.cloud.replace((now, Instant::now(), cloud)).is_some() {
                s.superseded += 1;
            }
        });
    }

    /// Waits for work; `None` once stopped and drained.
    fn take(&self) -> Option<InboxState> {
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

/// A publisher that holds its messages back while no subscriber is
/// discovered, and sends the latest one held when one appears. (A RustDDS
/// writer with no matched reader keeps every sample, up to 8,192 of them:
/// half a gigabyte of height maps when no visualiser is running.)
struct Gated<M: serde::Serialize> {
    publisher: Publisher<M>,
    topic: String,
    readers: Arc<AtomicUsize>,
    held: Option<M>,
}

impl<M: serde::Serialize> Gated<M> {
    fn new(publisher: Publisher<M>, topic: &str) -> Self {
        Gated {
            publisher,
            topic: topic.to_string(),
            // Until the first count arrives, assume a reader.
            readers: Arc::new(AtomicUsize::new(1)),
            held: None,
        }
    }

    fn send(&mut self, summary: &mut NodeSummary, msg: M) {
        if self.readers.load(Ordering::Relaxed) == 0 {
            *summary.held_back.entry(self.topic.clone()).or_default() += 1;
            self.held = Some(msg);
        } else {
            self.held = None;
            publish(summary, &self.publisher, &self.topic, msg);
        }
    }

    fn flush(&mut self, summary: &mut NodeSummary) {
        if self.readers.load(Ordering::Relaxed) > 0 {
            if let Some(m) = self.held.take() {
                publish(summary, &self.publisher, &self.topic, m);
            }
        }
    }
}

fn publish<M: serde::Serialize>(
    summary: &mut NodeSummary,
    publisher: &Publisher<M>,
    topic: &str,
    msg: M,
) {
    match publisher.publish(msg) {
        Ok(()) => *summary.published.entry(topic.to_string()).or_default() += 1,
        Err(e) => {
            if note_skip(&mut summary.publish_errors, topic, || e.to_string()) {
                tracing::warn!("publishing on {topic}: {e}");
            }
        }
    }
}

/// The output side, owned by the Navigator thread.
struct Outputs {
    path: Gated<Path>,
    gait: Gated<GaitPlan>,
    map: Gated<GridMap>,
    status: Gated<NavigatorStatus>,
    cmd_vel: Option<Gated<Twist>>,
    cycle_s: f64,
}

impl Outputs {
    /// Each output topic and its reader count, for the intake loop to keep
    /// current.
    fn reader_counts(&self) -> Vec<(String, Arc<AtomicUsize>)> {
        let mut v = vec![
            (self.path.topic.clone(), Arc::clone(&self.path.readers)),
            (self.gait.topic.clone(), Arc::clone(&self.gait.readers)),
            (self.map.topic.clone(), Arc::clone(&self.map.readers)),
            (self.status.topic.clone(), Arc::clone(&self.status.readers)),
        ];
        if let Some(c) = &self.cmd_vel {
            v.push((c.topic.clone(), Arc::clone(&c.readers)));
        }
        v
    }

    fn flush(&mut self, s: &mut NodeSummary) {
        self.path.flush(s);
        self.gait.flush(s);
        self.map.flush(s);
        self.status.flush(s);
        if let Some(c) = &mut self.cmd_vel {
            c.flush(s);
        }
    }
}

/// The Twist a gait plan asks for: its first command's walking velocity in
/// the body frame (zero for a stop).
pub fn twist_of(plan: &GaitPlan, cycle_s: f64) -> Twist {
    let mut t = Twist::default();
    if let Some(c) = plan.commands.first() {
        let speed = c.step_length_m as f64 / cycle_s;
        let a = c.direction_in_body_rad as f64;
        t.linear = Vector3 {
            x: speed * a.cos(),
            y: speed * a.sin(),
            z: 0.0,
        };
    }
    t
}

struct Worker {
    nav: Navigator,
    out: Outputs,
    summary: NodeSummary,
    latencies: Vec<f32>,
    /// Arrival of the newest fused cloud no plan has used yet.
    unplanned_cloud: Option<Instant>,
}

const MAX_LATENCY_SAMPLES: usize = 1 << 20;

impl Worker {
    /// Publishes the Navigator's outputs; true if a plan (path or gait
    /// plan) went out.
    fn emit(&mut self, outputs: Vec<Output>) -> bool {
        let mut planned = false;
        let s = &mut self.summary;
        let o = &mut self.out;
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
    fn emit_timed(&mut self, outputs: Vec<Output>, plans_before: usize) {
        let planned = self.emit(outputs);
        if planned && self.nav.counters().plans > plans_before {
            if let Some(arrived) = self.unplanned_cloud.take() {
                if self.latencies.len() < MAX_LATENCY_SAMPLES {
                    self.latencies.push(arrived.elapsed().as_secs_f32() * 1e3);
                }
            }
        }
    }

    fn run(mut self, inbox: Arc<Inbox>) -> NodeSummary {
        while let Some(work) = inbox.take() {
            if let Some(p) = work.params {
                if let Err(e) = self.nav.set_params(p) {
                    tracing::warn!("parameters not applied: {e}");
                }
            }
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
                break;
            }
        }
        let mut s = self.summary;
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

/// The topics of node `name` in `ns` after resolution and remapping.
pub fn resolve_topics(
    topics: &Topics,
    ns: &str,
    name: &str,
    remaps: &[Remap],
) -> Result<Topics, NameError> {
    topics.map_names(|n| resolve_and_remap(n, ns, name, remaps))
}

fn ros_now(node: &ros2_client::Node) -> u64 {
    node.time_now().to_nanos().max(0) as u64
}

/// Runs the node until `shutdown` completes; then publishes a stop and
/// leaves the graph cleanly.
pub async fn run(
    config: NodeConfig,
    shutdown: impl std::future::Future<Output = ()>,
) -> anyhow::Result<NodeSummary> {
    let NodeConfig {
        name,
        namespace,
        remaps,
        params,
        model,
        domain,
        use_sim_time,
        tick,
    } = config;
    let topics = resolve_topics(&params.topics, &namespace, &name, &remaps)?;
    let clock = Instant::now();
    let inbox = Arc::new(Inbox::default());
    let nav = Navigator::new(params.clone(), model)?
        .with_timer(move || clock.elapsed().as_nanos() as u64)
        .with_cancel(Arc::clone(&inbox.cancel));

    // Every parameter, checked on set by the same rules as a file.
    let current = Arc::new(Mutex::new(params.clone()));
    let mut options = NodeOptions::new().enable_rosout(true);
    for (pname, value) in flatten(&params) {
        options = options.declare_parameter(&pname, value);
    }
    let validate_with = Arc::clone(&current);
    let apply_with = Arc::clone(&current);
    let apply_inbox = Arc::clone(&inbox);
    options = options
        .parameter_validator(Box::new(move |pname, value| {
            let cur = validate_with
                .lock()
                .map_err(|_| "parameters poisoned".to_string())?;
            check_set(&cur, pname, value).map(|_| ())
        }))
        .parameter_set_action(Box::new(move |pname, value| {
            let mut cur = apply_with
                .lock()
                .map_err(|_| "parameters poisoned".to_string())?;
            let next = check_set(&cur, pname, value)?;
            if next == *cur {
                return Ok(());
            }
            *cur = next.clone();
            apply_inbox.with(|s| s.params = Some(next));
            tracing::info!("parameter {pname} set to {value:?}");
            Ok(())
        }));
    let mut node = dds::node(domain, &namespace, &name, options)?;
    if use_sim_time {
        node.set_parameter("use_sim_time", ParameterValue::Boolean(true))
            .map_err(|e| anyhow::anyhow!("use_sim_time: {e}"))?;
    }
    let spinning = dds::Spinning::start(&mut node)?;

    let t = &topics;
    let points_sub = dds::subscription::<PointCloud2>(&mut node, &t.points, &dds::sensor_data())?;
    let odom_sub = dds::subscription::<Odometry>(&mut node, &t.odom, &dds::best_effort(50))?;
    let goal_sub = dds::subscription::<PoseStamped>(&mut node, &t.goal, &dds::reliable(10))?;
    let tf_sub = dds::subscription::<TFMessage>(&mut node, &t.tf, &dds::best_effort(100))?;
    let tf_static_sub =
        dds::subscription::<TFMessage>(&mut node, &t.tf_static, &dds::latched(100))?;
    let outputs = Outputs {
        path: Gated::new(
            dds::publisher(&mut node, &t.path, &dds::latched(1))?,
            &t.path,
        ),
        gait: Gated::new(
            dds::publisher(&mut node, &t.gait_plan, &dds::latched(1))?,
            &t.gait_plan,
        ),
        map: Gated::new(
            dds::publisher(&mut node, &t.height_map, &dds::latched(1))?,
            &t.height_map,
        ),
        status: Gated::new(
            dds::publisher(&mut node, &t.status, &dds::reliable(10))?,
            &t.status,
        ),
        cmd_vel: if t.cmd_vel.is_empty() {
            None
        } else {
            Some(Gated::new(
                dds::publisher(&mut node, &t.cmd_vel, &dds::reliable(10))?,
                &t.cmd_vel,
            ))
        },
        cycle_s: params.gaits.cycle_s,
    };
    let reader_counts = outputs.reader_counts();
    tracing::info!(
        "node {} on domain {}{}: {} -> {}, {}",
        node.fully_qualified_name(),
        domain.id,
        if domain.localhost_only {
            " (127.0.0.1 only)"
        } else {
            ""
        },
        t.points,
        t.path,
        t.gait_plan
    );

    let worker = Worker {
        nav,
        out: outputs,
        summary: NodeSummary {
            topics: Some(topics.clone()),
            final_state: "idle".into(),
            ..NodeSummary::default()
        },
        latencies: Vec::new(),
        unplanned_cloud: None,
    };
    let worker_inbox = Arc::clone(&inbox);
    let worker = std::thread::Builder::new()
        .name("hexnav-navigator".into())
        .spawn(move || worker.run(worker_inbox))?;

    let mut received: BTreeMap<String, u64> = BTreeMap::new();
    let mut malformed: BTreeMap<String, SkipEntry> = BTreeMap::new();
    {
        let points = points_sub.async_stream();
        futures::pin_mut!(points);
        let odom = odom_sub.async_stream();
        futures::pin_mut!(odom);
        let goal = goal_sub.async_stream();
        futures::pin_mut!(goal);
        let tf = tf_sub.async_stream();
        futures::pin_mut!(tf);
        let tf_static = tf_static_sub.async_stream();
        futures::pin_mut!(tf_static);
        let mut ticks = tokio::time::interval(tick);
        ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        tokio::pin!(shutdown);
        loop {
            // One event per turn; the intake never plans.
            let (topic, result) = tokio::select! {
                m = points.next() => (&t.points, m.map(|r| r.map(|(m, _)| Intake::Cloud(m)))),
                m = odom.next() => (&t.odom, m.map(|r| r.map(|(m, _)| Intake::Q(Queued::Odometry(Box::new(m)))))),
                m = goal.next() => (&t.goal, m.map(|r| r.map(|(m, _)| Intake::Q(Queued::Goal(m))))),
                m = tf.next() => (&t.tf, m.map(|r| r.map(|(m, _)| Intake::Q(Queued::Transforms(m, false))))),
                m = tf_static.next() => (&t.tf_static, m.map(|r| r.map(|(m, _)| Intake::Q(Queued::Transforms(m, true))))),
                _ = ticks.tick() => {
                    for (topic, count) in &reader_counts {
                        count.store(node.subscription_count(topic), Ordering::Relaxed);
                    }
                    let now = ros_now(&node);
                    if now > 0 {
                        inbox.with(|s| s.tick = Some(now));
                    }
                    continue;
                }
                _ = &mut shutdown => break,
            };
            let now = ros_now(&node);
            match result {
                None => {
                    tracing::error!("the {topic} subscription ended");
                    break;
                }
                Some(Err(e)) => {
                    if note_skip(&mut malformed, topic, || format!("{e:?}")) {
                        tracing::warn!("{topic}: a message that does not decode, skipped: {e:?}");
                    }
                }
                Some(Ok(msg)) => {
                    *received.entry(topic.clone()).or_default() += 1;
                    match msg {
                        Intake::Cloud(c) => inbox.cloud(now, c),
                        Intake::Q(q) => inbox.push(now, q),
                    }
                }
            }
        }
    }
    // Shutdown: the Navigator thread publishes a stop and ends.
    let now = ros_now(&node);
    inbox.stop(now);
    let mut summary = worker
        .join()
        .map_err(|_| anyhow::anyhow!("the navigator thread panicked"))?;
    summary.received = received;
    summary.malformed = malformed;
    // Let the stop reach reliable readers before the writers go.
    tokio::time::sleep(Duration::from_millis(200)).await;
    spinning.stop(&node).await;
    drop((points_sub, odom_sub, goal_sub, tf_sub, tf_static_sub));
    drop(node);
    Ok(summary)
}

/// An intake event's payload.
enum Intake {
    Cloud(PointCloud2),
    Q(Queued),
}
