//! Writing a run into a rosbag2 bag: the sensor inputs, the goal, what
//! hexnav published, and the true pose, each on its usual topic with its
//! usual QoS.

use super::closed_loop::{SimMessage, Stamped, GROUND_TRUTH_TOPIC};
use hexnav_bag::{BagError, BagWriter, OfferedQos, TopicId};
use hexnav_msgs::geometry_msgs::PoseStamped;
use hexnav_msgs::grid_map_msgs::GridMap;
use hexnav_msgs::hexnav_msgs::{GaitPlan, NavigatorStatus};
use hexnav_msgs::nav_msgs::{Odometry, Path};
use hexnav_msgs::sensor_msgs::{JointState, PointCloud2};
use hexnav_msgs::std_msgs::Float32MultiArray;
use hexnav_msgs::tf2_msgs::TFMessage;
use hexnav_msgs::{encode, RosMessage};
use hexnav_nav::navigator::Output;
use hexnav_nav::params::Topics;

/// The topics of a run in one bag; `None` for a topic left out.
pub struct Recorder {
    points: Option<TopicId>,
    odom: Option<TopicId>,
    tf: Option<TopicId>,
    tf_static: Option<TopicId>,
    goal: Option<TopicId>,
    truth: Option<TopicId>,
    path: Option<TopicId>,
    gait: Option<TopicId>,
    map: Option<TopicId>,
    status: Option<TopicId>,
    joints: Option<TopicId>,
    feet: Option<TopicId>,
}

/// The joint states' topic.
pub const JOINT_STATES_TOPIC: &str = "/joint_states";

/// The feet's contacts' topic.
pub const FOOT_CONTACTS_TOPIC: &str = "/sim/foot_contacts";

/// What a [`Recorder`] records.
#[derive(Debug, Clone, Default)]
pub struct RecordOptions {
    /// `/joint_states` and `/sim/foot_contacts` too (the physics world's
    /// robot has joints and feet).
    pub joints: bool,
    /// Topics left out of the bag (not registered, as `ros2 bag record
    /// --exclude-topics` leaves them).
    pub exclude: Vec<String>,
}

impl Recorder {
    /// Registers the run's topics (names from `topics`) on `writer`, but
    /// those `options` leave out.
    pub fn new(
        writer: &mut BagWriter,
        topics: &Topics,
        options: &RecordOptions,
    ) -> Result<Self, BagError> {
        fn add<M: RosMessage>(
            w: &mut BagWriter,
            exclude: &[String],
            name: &str,
            qos: OfferedQos,
        ) -> Result<Option<TopicId>, BagError> {
            if exclude.iter().any(|e| e == name) {
                return Ok(None);
            }
            w.add_topic(name, M::TYPE_NAME, &M::schema_text(), &qos)
                .map(Some)
        }
        let (w, ex) = (writer, &options.exclude[..]);
        let reliable = OfferedQos::reliable;
        let mut r = Self {
            points: add::<PointCloud2>(w, ex, &topics.points, OfferedQos::sensor_data())?,
            odom: add::<Odometry>(w, ex, &topics.odom, reliable(10))?,
            tf: add::<TFMessage>(w, ex, &topics.tf, reliable(100))?,
            tf_static: add::<TFMessage>(w, ex, &topics.tf_static, OfferedQos::latched())?,
            goal: add::<PoseStamped>(w, ex, &topics.goal, reliable(1))?,
            truth: add::<Odometry>(w, ex, GROUND_TRUTH_TOPIC, reliable(10))?,
            path: add::<Path>(w, ex, &topics.path, reliable(10))?,
            gait: add::<GaitPlan>(w, ex, &topics.gait_plan, OfferedQos::latched())?,
            map: add::<GridMap>(w, ex, &topics.height_map, OfferedQos::latched())?,
            status: add::<NavigatorStatus>(w, ex, &topics.status, reliable(10))?,
            joints: None,
            feet: None,
        };
        if options.joints {
            r.joints = add::<JointState>(w, ex, JOINT_STATES_TOPIC, reliable(10))?;
            r.feet = add::<Float32MultiArray>(w, ex, FOOT_CONTACTS_TOPIC, reliable(10))?;
        }
        Ok(r)
    }

    /// Writes one message (skipped-input reports are not messages, and
    /// topics left out are not written: none).
    pub fn write(&self, writer: &mut BagWriter, m: &Stamped) -> Result<(), BagError> {
        let t = m.log_time_ns;
        let (topic, data) = match &m.message {
            SimMessage::Cloud(c) => (self.points, encode(c)),
            SimMessage::Odometry(o) => (self.odom, encode(o.as_ref())),
            SimMessage::Tf(tf) => (self.tf, encode(tf)),
            SimMessage::TfStatic(tf) => (self.tf_static, encode(tf)),
            SimMessage::Goal(g) => (self.goal, encode(g)),
            SimMessage::GroundTruth(o) => (self.truth, encode(o.as_ref())),
            SimMessage::Nav(Output::Path(p)) => (self.path, encode(p)),
            SimMessage::Nav(Output::GaitPlan(p)) => (self.gait, encode(p)),
            SimMessage::Nav(Output::HeightMap(p)) => (self.map, encode(p)),
            SimMessage::Nav(Output::Status(p)) => (self.status, encode(p)),
            SimMessage::JointState(j) => (self.joints, encode(j.as_ref())),
            SimMessage::FootContacts(c) => (self.feet, encode(c)),
            SimMessage::Nav(Output::Skipped { .. }) => return Ok(()),
        };
        match topic {
            Some(topic) => writer.write(topic, t, t, &data),
            None => Ok(()),
        }
    }
}
