//! Bag replay: feed a recording's input topics to the [`Navigator`] in
//! log-time order and write what it publishes (and, optionally, the inputs)
//! into an output bag. The `hexnav replay` command is a thin shell around
//! [`replay`]; benchmarks and tests call it directly.

use std::collections::BTreeMap;

use serde::Serialize;

mod queue;

use hexnav_bag::{BagError, BagMessage, BagReader, BagWriter, OfferedQos, TopicId};
use hexnav_msgs::builtin_interfaces::Time;
use hexnav_msgs::geometry_msgs::PoseStamped;
use hexnav_msgs::grid_map_msgs::GridMap;
use hexnav_msgs::hexnav_msgs::{GaitPlan, NavigatorStatus};
use hexnav_msgs::nav_msgs::{Odometry, Path as PathMsg};
use hexnav_msgs::sensor_msgs::PointCloud2;
use hexnav_msgs::std_msgs::Header;
use hexnav_msgs::tf2_msgs::TFMessage;
use hexnav_msgs::{decode, encode, RosMessage, WireError};
use hexnav_nav::navigator::{Input, Navigator, Output};
use hexnav_nav::params::Topics;
use hexnav_nav::report::{note_skip, percentile, SkipEntry};

/// Why a replay stopped (skipped input is not an error: see [`Summary::skipped`]).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The input bag could not be read at all.
    #[error(transparent)]
    Read(BagError),
    /// The output bag could not be written.
    #[error(transparent)]
    Write(BagError),
}

/// What one replay did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Summary {
    /// The input bag.
    pub bag: String,
    /// The output bag.
    pub out: String,
    /// Messages read from the input.
    pub messages_read: u64,
    /// Clouds fused into the height grid.
    pub clouds: usize,
    /// Plans computed.
    pub plans: usize,
    /// Path updates from an existing policy as the robot moved.
    pub follows: usize,
    /// Median planning time [ms].
    pub planning_ms_p50: Option<f64>,
    /// 99th percentile planning time [ms].
    pub planning_ms_p99: Option<f64>,
    /// Longest planning time [ms].
    pub planning_ms_max: Option<f64>,
    /// Bag time covered [s].
    pub bag_seconds: f64,
    /// Wall time taken [s] (filled in by the caller).
    pub wall_seconds: f64,
    /// The Navigator's final state.
    pub final_state: String,
    /// Its final status reason.
    pub final_reason: String,
    /// True if the final state is "reached".
    pub goal_reached: bool,
    /// Distance to the goal at the end [m].
    pub distance_to_goal_m: Option<f64>,
    /// Skipped inputs by kind.
    pub skipped: BTreeMap<String, SkipEntry>,
    /// What to try when the bag's topics are not the ones configured
    /// (`-p topics.points:=/velodyne_points`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub hints: Vec<String>,
}

impl Summary {
    /// Total skipped inputs.
    pub fn skipped_total(&self) -> usize {
        self.skipped.values().map(|e| e.count).sum()
    }

    fn skip(&mut self, kind: &str, reason: String) {
        if note_skip(&mut self.skipped, kind, || reason.clone()) {
            tracing::warn!("skipping input ({kind}): {reason}");
        }
    }
}

/// An input message, decoded on the reader thread.
enum Decoded {
    Cloud(PointCloud2),
    Odometry(Box<Odometry>),
    Goal(PoseStamped),
    Transforms(TFMessage, bool),
    Skip(&'static str, String),
    NotInput,
}

fn decode_input(
    msg: &BagMessage,
    expected: &[(&str, &str)],
    (points, odom, goal, tf_static): &(String, String, String, String),
) -> Decoded {
    let name = msg.topic.name.as_str();
    let Some(&(_, want)) = expected.iter().find(|(n, _)| *n == name) else {
        return Decoded::NotInput;
    };
    if msg.topic.type_name != want {
        return Decoded::Skip(
            "input topic of another type",
            format!("{name} has type {:?}, expected {want}", msg.topic.type_name),
        );
    }
    if !msg.topic.message_encoding.is_cdr() {
        return Decoded::Skip(
            "input not CDR",
            format!("{name} is encoded as {}", msg.topic.message_encoding.name()),
        );
    }
    let decoded: Result<Decoded, WireError> = if name == points {
        decode::<PointCloud2>(&msg.data).map(Decoded::Cloud)
    } else if name == odom {
        decode::<Odometry>(&msg.data).map(|m| Decoded::Odometry(Box::new(m)))
    } else if name == goal {
        decode::<PoseStamped>(&msg.data).map(Decoded::Goal)
    } else {
        let is_static = name == tf_static;
        decode::<TFMessage>(&msg.data).map(|m| Decoded::Transforms(m, is_static))
    };
    decoded.unwrap_or_else(|e| Decoded::Skip("undecodable message", format!("{name}: {e}")))
}

/// Bytes each queue between the replay's stages may hold.
const QUEUE_BYTES: usize = 64 << 20;

/// Work for the writing stage.
enum WriteJob {
    /// Copy an input message through.
    Copy(BagMessage),
    /// Write one of hexnav's outputs, stamped `now`.
    Write {
        topic: TopicId,
        now: u64,
        data: Vec<u8>,
    },
}

struct OutTopics {
    path: TopicId,
    gait: TopicId,
    map: TopicId,
    status: TopicId,
    /// Only when a goal is given on the command line.
    goal: Option<TopicId>,
}

/// What to replay and how.
#[derive(Debug, Clone, Default)]
pub struct ReplayOptions {
    /// A goal `(x, y)` in the odom frame, given at the bag's first message.
    pub goal: Option<(f64, f64)>,
    /// Copy the input messages into the output.
    pub copy_inputs: bool,
}

impl OutTopics {
    /// Adds hexnav's output topics (and the goal's, when one is given) to
    /// `writer`.
    fn add(writer: &mut BagWriter, t: &Topics, with_goal: bool) -> Result<Self, BagError> {
        Ok(Self {
            path: writer.add_topic(
                &t.path,
                PathMsg::TYPE_NAME,
                &PathMsg::schema_text(),
                &OfferedQos::reliable(10),
            )?,
            gait: writer.add_topic(
                &t.gait_plan,
                GaitPlan::TYPE_NAME,
                &GaitPlan::schema_text(),
                &OfferedQos::latched(),
            )?,
            map: writer.add_topic(
                &t.height_map,
                GridMap::TYPE_NAME,
                &GridMap::schema_text(),
                &OfferedQos::latched(),
            )?,
            status: writer.add_topic(
                &t.status,
                NavigatorStatus::TYPE_NAME,
                &NavigatorStatus::schema_text(),
                &OfferedQos::reliable(10),
            )?,
            goal: with_goal
                .then(|| {
                    writer.add_topic(
                        &t.goal,
                        PoseStamped::TYPE_NAME,
                        &PoseStamped::schema_text(),
                        &OfferedQos::reliable(1),
                    )
                })
                .transpose()?,
        })
    }
}

/// Replays `reader` through `nav`, writing outputs to `writer` (not
/// finished: the caller finishes it). `progress` is called once per message.
///
/// Three stages, each on its own thread: reading, decompressing and
/// decoding; the Navigator; and writing (copying and compressing). The
/// queues between them hold up to [`QUEUE_BYTES`] each, enough to ride out
/// a replan without stalling the reader.
pub fn replay(
    reader: &BagReader,
    writer: &mut BagWriter,
    nav: &mut Navigator,
    options: &ReplayOptions,
    mut progress: impl FnMut(),
) -> Result<Summary, ReplayError> {
    let params = nav.params().clone();
    let t = &params.topics.in_root_namespace();
    let topics = OutTopics::add(writer, t, options.goal.is_some()).map_err(ReplayError::Write)?;
    let expected = [
        (t.points.as_str(), PointCloud2::TYPE_NAME),
        (t.odom.as_str(), Odometry::TYPE_NAME),
        (t.goal.as_str(), PoseStamped::TYPE_NAME),
        (t.tf.as_str(), TFMessage::TYPE_NAME),
        (t.tf_static.as_str(), TFMessage::TYPE_NAME),
    ];
    let names = (
        t.points.clone(),
        t.odom.clone(),
        t.goal.clone(),
        t.tf_static.clone(),
    );
    let messages = reader.messages().map_err(ReplayError::Read)?;
    let copy_inputs = options.copy_inputs;
    let mut stage = NavStage {
        nav,
        topics,
        odom_frame: params.frames.odom.clone(),
        goal_pending: options.goal,
        copy_inputs,
        summary: Summary::default(),
        planning_ms: Vec::new(),
        first_ns: None,
        last_ns: 0,
        last_status: None,
    };
    std::thread::scope(|scope| -> Result<(), BagError> {
        let (decoded_tx, decoded_rx) = queue::bounded::<(BagMessage, Decoded)>(QUEUE_BYTES);
        let decoder =
            scope.spawn(move || decode_stage(messages, &expected, &names, copy_inputs, decoded_tx));
        let (write_tx, write_rx) = queue::bounded::<WriteJob>(QUEUE_BYTES);
        let writing = scope.spawn(move || write_stage(writer, write_rx));
        let mut send = |job: WriteJob| -> bool {
            let bytes = match &job {
                WriteJob::Copy(msg) => msg.data.len(),
                WriteJob::Write { data, .. } => data.len(),
            } + 64;
            write_tx.send(job, bytes).is_ok()
        };
        for (msg, decoded) in decoded_rx {
            progress();
            // A failed send means the writer stopped on an error, returned below.
            if !stage.message(msg, decoded, &mut send) {
                break;
            }
        }
        drop(write_tx);
        let written = writing
            .join()
            .unwrap_or_else(|e| std::panic::resume_unwind(e));
        let damage = decoder
            .join()
            .unwrap_or_else(|e| std::panic::resume_unwind(e));
        for d in damage {
            stage.summary.skip("damaged bag", d.to_string());
        }
        written
    })
    .map_err(ReplayError::Write)?;
    let mut summary = stage.finish();
    summary.hints = topic_hints(reader.topics(), t);
    Ok(summary)
}

/// For each input the Navigator needs (clouds, odometry) that the bag does
/// not have under the configured name: the bag's topics of that type and
/// the `-p` that would read one.
pub fn topic_hints(topics: &[std::sync::Arc<hexnav_bag::TopicInfo>], t: &Topics) -> Vec<String> {
    let mut hints = Vec::new();
    for (param, name, type_name) in [
        ("topics.points", &t.points, PointCloud2::TYPE_NAME),
        ("topics.odom", &t.odom, Odometry::TYPE_NAME),
    ] {
        if topics
            .iter()
            .any(|tp| tp.name == *name && tp.type_name == type_name)
        {
            continue;
        }
        let others: Vec<&str> = topics
            .iter()
            .filter(|tp| tp.type_name == type_name)
            .map(|tp| tp.name.as_str())
            .collect();
        hints.push(match others.as_slice() {
            [] => format!("the bag has no {name} and no other {type_name} topic"),
            [one] => {
                format!("the bag has no {name} but has {one} ({type_name}): try -p {param}:={one}")
            }
            many => format!(
                "the bag has no {name} but has {} ({type_name}): pick one with -p {param}:=...",
                many.join(", ")
            ),
        });
    }
    hints
}

/// The reading stage: every message decoded (and emptied unless the inputs
/// are copied), queued for the Navigator; the file's damage at the end.
fn decode_stage(
    mut messages: hexnav_bag::Messages,
    expected: &[(&str, &str)],
    names: &(String, String, String, String),
    copy_inputs: bool,
    decoded_tx: queue::Sender<(BagMessage, Decoded)>,
) -> Vec<hexnav_bag::Damage> {
    for msg in messages.by_ref() {
        let decoded = decode_input(&msg, expected, names);
        // A decoded cloud holds a second copy of the payload.
        let mut bytes = msg.data.len() + 64;
        if matches!(decoded, Decoded::Cloud(_)) {
            bytes += msg.data.len();
        }
        let msg = if copy_inputs {
            msg
        } else {
            BagMessage {
                data: Vec::new(),
                ..msg
            }
        };
        if decoded_tx.send((msg, decoded), bytes).is_err() {
            break;
        }
    }
    messages.damage().to_vec()
}

/// The writing stage.
fn write_stage(writer: &mut BagWriter, jobs: queue::Receiver<WriteJob>) -> Result<(), BagError> {
    for job in jobs {
        match job {
            WriteJob::Copy(msg) => writer.copy_message(&msg)?,
            WriteJob::Write { topic, now, data } => writer.write(topic, now, now, &data)?,
        }
    }
    Ok(())
}

/// The Navigator's stage: inputs in, outputs encoded for the writer, and
/// what the summary needs.
struct NavStage<'a> {
    nav: &'a mut Navigator,
    topics: OutTopics,
    odom_frame: String,
    /// The command line's goal, until the first message.
    goal_pending: Option<(f64, f64)>,
    copy_inputs: bool,
    summary: Summary,
    planning_ms: Vec<f64>,
    first_ns: Option<u64>,
    last_ns: u64,
    last_status: Option<NavigatorStatus>,
}

impl NavStage<'_> {
    /// One input message; false once the writer has stopped.
    fn message(
        &mut self,
        msg: BagMessage,
        decoded: Decoded,
        send: &mut dyn FnMut(WriteJob) -> bool,
    ) -> bool {
        self.summary.messages_read += 1;
        let now = msg.log_time_ns;
        self.first_ns.get_or_insert(now);
        self.last_ns = self.last_ns.max(now);
        if self.copy_inputs && !send(WriteJob::Copy(msg)) {
            return false;
        }
        if let Some((x, y)) = self.goal_pending.take() {
            if !self.command_line_goal(now, x, y, send) {
                return false;
            }
        }
        let input = match &decoded {
            Decoded::Cloud(m) => Input::Cloud(m),
            Decoded::Odometry(m) => Input::Odometry(m),
            Decoded::Goal(m) => Input::Goal(m),
            Decoded::Transforms(m, is_static) => Input::Transforms {
                msg: m,
                is_static: *is_static,
            },
            Decoded::Skip(kind, reason) => {
                self.summary.skip(kind, reason.clone());
                return true;
            }
            Decoded::NotInput => return true,
        };
        self.handle(send, now, input)
    }

    /// The goal given on the command line, at the first message's time.
    fn command_line_goal(
        &mut self,
        now: u64,
        x: f64,
        y: f64,
        send: &mut dyn FnMut(WriteJob) -> bool,
    ) -> bool {
        let mut goal = PoseStamped {
            header: Header::new(Time::from_nanos(now), self.odom_frame.clone()),
            ..PoseStamped::default()
        };
        goal.pose.position.x = x;
        goal.pose.position.y = y;
        let data = encode(&goal);
        let goal_sent = self
            .topics
            .goal
            .is_none_or(|topic| send(WriteJob::Write { topic, now, data }));
        goal_sent && self.handle(send, now, Input::Goal(&goal))
    }

    /// One input through the Navigator, its outputs to the writer; false
    /// once the writer has stopped.
    fn handle(
        &mut self,
        send: &mut dyn FnMut(WriteJob) -> bool,
        now: u64,
        input: Input<'_>,
    ) -> bool {
        let before = self.nav.counters().plans;
        let outputs = self.nav.handle(now, input);
        let planned = self.nav.counters().plans > before;
        self.emit(send, now, outputs, planned)
    }

    /// The Navigator's outputs, encoded for the writer; false once the
    /// writer has stopped.
    fn emit(
        &mut self,
        send: &mut dyn FnMut(WriteJob) -> bool,
        now: u64,
        outputs: Vec<Output>,
        planned: bool,
    ) -> bool {
        for o in outputs {
            let (topic, data) = match o {
                Output::Path(m) => (self.topics.path, encode(&m)),
                Output::GaitPlan(m) => (self.topics.gait, encode(&m)),
                Output::HeightMap(m) => (self.topics.map, encode(&m)),
                Output::Status(m) => {
                    let data = encode(&m);
                    if planned {
                        self.planning_ms.push(m.planning_time_ms as f64);
                    }
                    self.last_status = Some(m);
                    (self.topics.status, data)
                }
                Output::Skipped { kind, reason } => {
                    self.summary.skip(kind.name(), reason);
                    continue;
                }
            };
            if !send(WriteJob::Write { topic, now, data }) {
                return false;
            }
        }
        true
    }

    /// The summary, with the Navigator's counters and final state.
    fn finish(mut self) -> Summary {
        let counters = self.nav.counters();
        let summary = &mut self.summary;
        summary.clouds = counters.clouds;
        summary.plans = counters.plans;
        summary.follows = counters.follows;
        self.planning_ms.sort_by(f64::total_cmp);
        summary.planning_ms_p50 = percentile(&self.planning_ms, 0.5);
        summary.planning_ms_p99 = percentile(&self.planning_ms, 0.99);
        summary.planning_ms_max = self.planning_ms.last().copied();
        summary.bag_seconds = self
            .first_ns
            .map_or(0.0, |f| (self.last_ns - f) as f64 / 1e9);
        summary.final_state = NavigatorStatus::state_name(self.nav.state()).into();
        if let Some(s) = &self.last_status {
            summary.final_reason = s.reason.clone();
            summary.distance_to_goal_m = s
                .distance_to_goal_m
                .is_finite()
                .then_some(s.distance_to_goal_m as f64);
        }
        summary.goal_reached = self.nav.state() == NavigatorStatus::REACHED;
        self.summary
    }
}
