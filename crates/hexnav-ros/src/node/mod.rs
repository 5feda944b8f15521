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
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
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
use hexnav_msgs::rosgraph_msgs::Clock;
use hexnav_msgs::sensor_msgs::PointCloud2;
use hexnav_msgs::tf2_msgs::TFMessage;
use hexnav_nav::names::resolve_and_remap;
use hexnav_nav::navigator::{Input, Navigator, Output};
use hexnav_nav::params::{Params, Topics};
use hexnav_nav::report::{note_skip, percentile, SkipEntry};
use hexnav_nav::NavError;

mod inbox;
mod intake;
mod lifecycle;
mod outputs;
mod supervise;
mod worker;

use inbox::*;
use intake::Subscriptions;
pub use outputs::*;
pub use supervise::Fault;
use worker::*;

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
    /// A fault to inject into the Navigator's thread (tests of its
    /// supervision); `None` in use.
    pub fault: Option<Fault>,
    /// Configure and activate at start (the managed node's transitions
    /// made by the node itself); off, it waits unconfigured for
    /// `~/change_state`.
    pub autostart: bool,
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
    /// Goals not planned because a newer one came in the same batch.
    pub goals_superseded: u64,
    /// Odometry, goal and transform messages dropped (oldest first) because
    /// 10,000 were waiting for the Navigator's thread.
    pub inputs_overflowed: u64,
    /// Inputs the Navigator skipped, by kind.
    pub skipped: BTreeMap<String, SkipEntry>,
    /// Messages published, per output topic.
    pub published: BTreeMap<String, u64>,
    /// Messages not sent because no subscriber was discovered (the latest
    /// one goes out when one appears), per output topic.
    pub held_back: BTreeMap<String, u64>,
    /// Publishes that failed, per output topic.
    pub publish_errors: BTreeMap<String, SkipEntry>,
    /// Clouds fused into the height map.
    pub clouds_fused: usize,
    /// Times the height map was dropped for a jump of odometry or of the
    /// clock.
    pub resets: usize,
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
    /// Faults that stopped the robot (a panic, a plan past
    /// `timeouts.plan_s`), in order; a panic ends the node.
    pub faults: Vec<String>,
    /// True if the Navigator's thread panicked (the node then exits
    /// non-zero).
    pub panicked: bool,
    /// The process's resident memory at the end and at its peak [MB]
    /// (Linux `VmRSS`, `VmHWM`; absent elsewhere).
    pub rss_mb: Option<f64>,
    /// Peak resident memory [MB].
    pub peak_rss_mb: Option<f64>,
    /// The managed node's state at the end (`unconfigured`, `inactive`,
    /// `active`, `finalized`).
    pub lifecycle_state: String,
    /// Odometry, cloud and goal messages ignored because the node was not
    /// active.
    pub ignored_inactive: u64,
}

/// `VmRSS` and `VmHWM` of this process [MB], where `/proc` has them.
fn memory_mb() -> (Option<f64>, Option<f64>) {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let field = |name: &str| {
        let line = status.lines().find(|l| l.starts_with(name))?;
        let kb: f64 = line[name.len()..]
            .trim()
            .trim_end_matches("kB")
            .trim()
            .parse()
            .ok()?;
        Some(kb / 1024.0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

/// The topics of node `name` in `ns` after resolution and remapping.
pub fn resolve_topics(
    topics: &Topics,
    ns: &str,
    name: &str,
    remaps: &[Remap],
) -> Result<Topics, NavError> {
    topics.map_names(|n| resolve_and_remap(n, ns, name, remaps))
}

/// Runs the node until `shutdown` completes (or a lifecycle `shutdown`);
/// then publishes a stop and leaves the graph cleanly.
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
        fault,
        autostart,
    } = config;
    let topics = resolve_topics(&params.topics, &namespace, &name, &remaps)?;
    let clock = Instant::now();
    let inbox = Arc::new(Inbox::default());
    let rebuild = navigators(model, clock, Arc::clone(&inbox.cancel));
    let nav = rebuild(params.clone())?;

    let options = node_options(&params, &inbox);
    let mut node = dds::node(domain, &namespace, &name, options)?;
    if use_sim_time {
        node.set_parameter("use_sim_time", ParameterValue::Boolean(true))
            .map_err(|e| anyhow::anyhow!("use_sim_time: {e}"))?;
    }
    let spinning = dds::Spinning::start(&mut node)?;

    let t = &topics;
    let subs = Subscriptions::open(&mut node, t, use_sim_time)?;
    let outputs = Outputs::open(&mut node, t, params.gaits.cycle_s)?;
    let services = lifecycle::Services::open(&mut node)?;
    let reader_counts = outputs.reader_counts();
    log_start(&node, domain, t);

    let mut worker = Worker::new(nav, outputs, &topics, &params.frames.odom);
    worker.fault = fault;
    worker.rebuild = Some(rebuild);
    let mut managed = lifecycle::Managed::new(&inbox, &worker.sink, &params.frames.odom);
    let (worker, watchdog) = worker.spawn(&inbox, params.timeouts.plan_s, clock)?;
    if autostart {
        managed.autostart(&services);
    }

    // The intake until shutdown (a signal, or the lifecycle's), the
    // lifecycle services beside it until the intake ends.
    let finalized = tokio::sync::Notify::new();
    let done = tokio::sync::Notify::new();
    let stop = async {
        tokio::select! {
            _ = shutdown => {}
            _ = finalized.notified() => tracing::info!("lifecycle: finalized, the node exits"),
        }
    };
    let intake = async {
        let counts = subs
            .intake(&node, t, &inbox, &reader_counts, tick, stop)
            .await;
        done.notify_one();
        counts
    };
    let ((received, malformed), ()) =
        tokio::join!(intake, managed.serve(&services, &finalized, &done));
    // Shutdown: the Navigator thread publishes a stop and ends.
    inbox.stop(subs.ros_clock.now());
    let summary = summarise(worker, watchdog, &inbox, received, malformed)?;
    // Let the stop reach reliable readers before the writers go.
    tokio::time::sleep(Duration::from_millis(200)).await;
    spinning.stop(&node).await;
    drop((subs, services));
    drop(node);
    Ok(summary)
}

/// The Navigator's thread's summary, once it and the watchdog have ended,
/// with what the intake counted.
fn summarise(
    worker: std::thread::JoinHandle<NodeSummary>,
    watchdog: std::thread::JoinHandle<()>,
    inbox: &Inbox,
    received: BTreeMap<String, u64>,
    malformed: BTreeMap<String, SkipEntry>,
) -> anyhow::Result<NodeSummary> {
    let mut summary = worker
        .join()
        .map_err(|_| anyhow::anyhow!("the navigator thread panicked"))?;
    summary.panicked = inbox.has_failed();
    if watchdog.join().is_err() {
        tracing::error!("the watchdog thread panicked");
    }
    summary.received = received;
    summary.malformed.extend(malformed);
    summary.ignored_inactive = inbox.ignored.load(Ordering::Relaxed);
    (summary.rss_mb, summary.peak_rss_mb) = memory_mb();
    Ok(summary)
}

/// Navigators with `model`, timed from `clock`, cancelled by `cancel`.
fn navigators(model: CapabilityModel, clock: Instant, cancel: Arc<AtomicBool>) -> Rebuild {
    Box::new(move |params| {
        let cancel = Arc::clone(&cancel);
        Ok(Navigator::new(params, model.clone())?
            .with_timer(move || clock.elapsed().as_nanos() as u64)
            .with_cancel(cancel))
    })
}

fn log_start(node: &ros2_client::Node, domain: Domain, t: &Topics) {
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
}

/// The node's options: every parameter declared, and checked on set by the
/// same rules as a file; an accepted change reaches the Navigator through
/// the inbox.
fn node_options(params: &Params, inbox: &Arc<Inbox>) -> NodeOptions {
    let current = Arc::new(Mutex::new(params.clone()));
    let mut options = NodeOptions::new().enable_rosout(true);
    for (pname, value) in flatten(params) {
        options = options.declare_parameter(&pname, value);
    }
    let validate_with = Arc::clone(&current);
    let apply_with = current;
    let apply_inbox = Arc::clone(inbox);
    options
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
        }))
}

/// An intake event's payload.
enum Intake {
    Cloud(PointCloud2),
    Q(Queued),
}
