//! The other side of the wire: `hexnav play` (a bag's messages over DDS in
//! real time, with the bag's QoS, like `ros2 bag play`), and typed
//! publishers from a bag's topic list for tests and the stand-in robot.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use ros2_client::qos::QosProfile;
use ros2_client::{Node, Publisher};
use serde::Serialize;

use super::dds;
use hexnav_bag::{BagReader, TopicInfo};
use hexnav_msgs::geometry_msgs::{PoseStamped, Twist};
use hexnav_msgs::grid_map_msgs::GridMap;
use hexnav_msgs::hexnav_msgs::{GaitPlan, NavigatorStatus};
use hexnav_msgs::nav_msgs::{Odometry, Path};
use hexnav_msgs::rosgraph_msgs::Clock;
use hexnav_msgs::sensor_msgs::PointCloud2;
use hexnav_msgs::tf2_msgs::TFMessage;
use hexnav_msgs::{decode, RosMessage};
use hexnav_nav::report::{note_skip, SkipEntry};

/// The QoS a topic was recorded with (the first offered profile of its
/// `offered_qos_profiles`), or ROS 2's usual one for its type when the bag
/// does not say: sensor data for clouds, latched for `/tf_static`,
/// reliable keep-last 10 otherwise.
pub fn recorded_qos(topic: &TopicInfo) -> QosProfile {
    let fallback = if topic.type_name == PointCloud2::TYPE_NAME {
        dds::sensor_data()
    } else if topic.name.ends_with("tf_static") {
        dds::latched(100)
    } else {
        dds::reliable(10)
    };
    let Ok(profiles) =
        serde_yaml_ng::from_str::<Vec<serde_yaml_ng::Value>>(&topic.offered_qos_profiles)
    else {
        return fallback;
    };
    let Some(p) = profiles.first() else {
        return fallback;
    };
    let int = |key: &str| p.get(key).and_then(serde_yaml_ng::Value::as_u64);
    // A recorded depth is kept within what a DDS history holds sensibly.
    let depth = int("depth").filter(|&d| d > 0).unwrap_or(10).min(10_000) as usize;
    let mut qos = match int("reliability") {
        Some(2) => dds::best_effort(depth),
        _ => dds::reliable(depth),
    };
    if int("durability") == Some(1) {
        qos = qos.durability(ros2_client::qos::Durability::TransientLocal);
    }
    if int("history") == Some(2) {
        qos = qos.history(ros2_client::qos::History::KeepAll);
    }
    qos
}

macro_rules! any_publisher {
    ($($variant:ident($ty:ty)),* $(,)?) => {
        /// A publisher of one of the wire types hexnav knows.
        pub enum AnyPublisher {
            $(
                #[doc = concat!("`", stringify!($ty), "`.")]
                $variant(Publisher<$ty>),
            )*
        }

        impl AnyPublisher {
            /// A publisher for `type_name` on the resolved `topic`; `None`
            /// for a type hexnav has no wire struct for.
            pub fn new(
                node: &mut Node,
                type_name: &str,
                topic: &str,
                qos: &QosProfile,
            ) -> anyhow::Result<Option<Self>> {
                $(
                    if type_name == <$ty>::TYPE_NAME {
                        let p = dds::publisher::<$ty>(node, topic, qos)?;
                        return Ok(Some(AnyPublisher::$variant(p)));
                    }
                )*
                Ok(None)
            }

            /// Decodes a serialised (CDR) message and publishes it.
            pub fn publish_cdr(&self, data: &[u8]) -> Result<(), String> {
                match self {
                    $(
                        AnyPublisher::$variant(p) => {
                            let m: $ty = decode(data).map_err(|e| e.to_string())?;
                            p.publish(m).map_err(|e| e.to_string())
                        }
                    )*
                }
            }
        }
    };
}

any_publisher!(
    Cloud(PointCloud2),
    Odometry(Odometry),
    Pose(PoseStamped),
    Transforms(TFMessage),
    Path(Path),
    Gait(GaitPlan),
    Map(GridMap),
    Status(NavigatorStatus),
    Twist(Twist),
);

/// How to play a bag.
#[derive(Debug, Clone)]
pub struct PlayOptions {
    /// Speed factor (2 = twice as fast).
    pub rate: f64,
    /// Wait this long after creating the publishers before the first
    /// message (discovery), as `ros2 bag play --delay`.
    pub delay: Duration,
    /// Publish `/clock` with each message's log time (for `use_sim_time`).
    pub clock: bool,
    /// Only these topics (empty = all).
    pub topics: Vec<String>,
}

impl Default for PlayOptions {
    fn default() -> Self {
        Self {
            rate: 1.0,
            delay: Duration::from_millis(500),
            clock: false,
            topics: Vec::new(),
        }
    }
}

/// What a play did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct PlaySummary {
    /// Messages published, per topic.
    pub published: BTreeMap<String, u64>,
    /// Messages not published, by reason (an unknown type, a message that
    /// does not decode, a failed write).
    pub skipped: BTreeMap<String, SkipEntry>,
    /// Bag time covered [s].
    pub bag_seconds: f64,
    /// Wall time taken [s].
    pub wall_seconds: f64,
}

/// A publisher for each of the bag's topics that `only` names (every topic
/// if empty), with the QoS it was recorded with; `None` for a type with no
/// wire type here.
fn open_publishers(
    node: &mut Node,
    reader: &BagReader,
    only: &[String],
) -> anyhow::Result<BTreeMap<String, Option<AnyPublisher>>> {
    let mut publishers = BTreeMap::new();
    for t in reader.topics() {
        if !only.is_empty() && !only.contains(&t.name) {
            continue;
        }
        let publisher = AnyPublisher::new(node, &t.type_name, &t.name, &recorded_qos(t))?;
        if publisher.is_none() {
            tracing::warn!(
                "{}: no wire type for {}; its messages are skipped",
                t.name,
                t.type_name
            );
        }
        publishers.insert(t.name.clone(), publisher);
    }
    Ok(publishers)
}

/// Publishes the messages of the bag at `path` on `node`, in log-time
/// order, paced by their log times (divided by `options.rate`).
pub async fn play(
    node: &mut Node,
    path: &std::path::Path,
    options: &PlayOptions,
) -> Result<PlaySummary, anyhow::Error> {
    if !(options.rate.is_finite() && options.rate > 0.0) {
        anyhow::bail!("--rate must be a positive number, not {}", options.rate);
    }
    let reader = BagReader::open(path)?;
    let publishers = open_publishers(node, &reader, &options.topics)?;
    let mut summary = PlaySummary::default();
    let clock = if options.clock {
        Some(dds::publisher::<Clock>(
            node,
            "/clock",
            &dds::best_effort(1),
        )?)
    } else {
        None
    };
    tokio::time::sleep(options.delay).await;
    let started = Instant::now();
    let mut first: Option<u64> = None;
    let mut last = 0u64;
    let mut messages = reader.messages()?;
    for msg in messages.by_ref() {
        let Some(publisher) = publishers.get(&msg.topic.name) else {
            continue;
        };
        let t0 = *first.get_or_insert(msg.log_time_ns);
        last = msg.log_time_ns;
        let due =
            Duration::from_secs_f64(msg.log_time_ns.saturating_sub(t0) as f64 / 1e9 / options.rate);
        if let Some(wait) = due.checked_sub(started.elapsed()) {
            tokio::time::sleep(wait).await;
        }
        if let Some(c) = &clock {
            let _ = c.publish(Clock {
                clock: hexnav_msgs::builtin_interfaces::Time::from_nanos(msg.log_time_ns),
            });
        }
        let Some(publisher) = publisher else {
            note_skip(
                &mut summary.skipped,
                &format!("{}: no wire type", msg.topic.name),
                || msg.topic.type_name.clone(),
            );
            continue;
        };
        match publisher.publish_cdr(&msg.data) {
            Ok(()) => *summary.published.entry(msg.topic.name.clone()).or_default() += 1,
            Err(e) => {
                note_skip(
                    &mut summary.skipped,
                    &format!("{}: not published", msg.topic.name),
                    || e,
                );
            }
        }
    }
    for d in messages.damage() {
        note_skip(&mut summary.skipped, "damaged bag data", || {
            format!("{d:?}")
        });
    }
    summary.bag_seconds = first.map_or(0.0, |f| (last - f) as f64 / 1e9);
    summary.wall_seconds = started.elapsed().as_secs_f64();
    Ok(summary)
}
