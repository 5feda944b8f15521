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
use hexnav_nav::names::resolve_and_remap;
use hexnav_nav::navigator::{Input, Navigator, Output};
use hexnav_nav::params::{Params, Topics};
use hexnav_nav::report::{note_skip, percentile, SkipEntry};
use hexnav_nav::NavError;

mod inbox;
mod outputs;
mod worker;

use inbox::*;
pub use outputs::*;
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

/// The topics of node `name` in `ns` after resolution and remapping.
pub fn resolve_topics(
    topics: &Topics,
    ns: &str,
    name: &str,
    remaps: &[Remap],
) -> Result<Topics, NavError> {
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
