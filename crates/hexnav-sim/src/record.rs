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

/// The topics of a run in one bag.
pub struct Recorder {
    points: TopicId,
    odom: TopicId,
    tf: TopicId,
    tf_static: TopicId,
    goal: TopicId,
    truth: TopicId,
    path: TopicId,
    gait: TopicId,
    map: TopicId,
    status: TopicId,
    joints: Option<(TopicId, TopicId)>,
}

/// The joint states' topic.
pub const JOINT_STATES_TOPIC: &str = "/joint_states";

/// The feet's contacts' topic.
pub const FOOT_CONTACTS_TOPIC: &str = "/sim/foot_contacts";

impl Recorder {
    /// Registers the run's topics (names from `topics`) on `writer`, with
    /// `/joint_states` and `/sim/foot_contacts` too (the physics world's
    /// robot has joints and feet).
    pub fn with_joints(writer: &mut BagWriter, topics: &Topics) -> Result<Self, BagError> {
        let mut r = Self::new(writer, topics)?;
        let qos = OfferedQos::reliable(10);
        let joints = writer.add_topic(
            JOINT_STATES_TOPIC,
            JointState::TYPE_NAME,
            &JointState::schema_text(),
            &qos,
        )?;
        let feet = writer.add_topic(
            FOOT_CONTACTS_TOPIC,
            Float32MultiArray::TYPE_NAME,
            &Float32MultiArray::schema_text(),
            &qos,
        )?;
        r.joints = Some((joints, feet));
        Ok(r)
    }

    /// Registers the run's topics (names from `topics`) on `writer`.
    pub fn new(writer: &mut BagWriter, topics: &Topics) -> Result<Self, BagError> {
        fn add<M: RosMessage>(
            w: &mut BagWriter,
            name: &str,
            qos: OfferedQos,
        ) -> Result<TopicId, BagError> {
            w.add_topic(name, M::TYPE_NAME, &M::schema_text(), &qos)
        }
        let w = writer;
        Ok(Self {
            points: add::<PointCloud2>(w, &topics.points, OfferedQos::sensor_data())?,
            odom: add::<Odometry>(w, &topics.odom, OfferedQos::reliable(10))?,
            tf: add::<TFMessage>(w, &topics.tf, OfferedQos::reliable(100))?,
            tf_static: add::<TFMessage>(w, &topics.tf_static, OfferedQos::latched())?,
            goal: add::<PoseStamped>(w, &topics.goal, OfferedQos::reliable(1))?,
            truth: add::<Odometry>(w, GROUND_TRUTH_TOPIC, OfferedQos::reliable(10))?,
            path: add::<Path>(w, &topics.path, OfferedQos::reliable(10))?,
            gait: add::<GaitPlan>(w, &topics.gait_plan, OfferedQos::latched())?,
            map: add::<GridMap>(w, &topics.height_map, OfferedQos::latched())?,
            status: add::<NavigatorStatus>(w, &topics.status, OfferedQos::reliable(10))?,
            joints: None,
        })
    }

    /// Writes one message (skipped-input reports are not messages: none).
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
            SimMessage::JointState(j) => match self.joints {
                Some((topic, _)) => (topic, encode(j.as_ref())),
                None => return Ok(()),
            },
            SimMessage::FootContacts(c) => match self.joints {
                Some((_, topic)) => (topic, encode(c)),
                None => return Ok(()),
            },
            SimMessage::Nav(Output::Skipped { .. }) => return Ok(()),
        };
        writer.write(topic, t, t, &data)
    }
}
