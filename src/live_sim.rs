//! `hexnav sim --family F --live`: the physics world as a stand-in robot
//! over DDS. It publishes the simulated lidar, odometry, TF (the legs'
//! links too), `/joint_states`, the feet's contacts, the goal, `/clock` and
//! the true pose in real time, and walks the gait plans a `hexnav run` (or
//! any node speaking `hexnav_msgs/GaitPlan`) publishes back.

use std::time::{Duration, Instant};

use ros2_client::{Node, Publisher, Subscription};

use crate::msgs::builtin_interfaces::Time;
use crate::msgs::geometry_msgs::PoseStamped;
use crate::msgs::hexnav_msgs::{GaitPlan, NavigatorStatus};
use crate::msgs::nav_msgs::{Odometry, Path};
use crate::msgs::rosgraph_msgs::Clock;
use crate::msgs::sensor_msgs::{JointState, PointCloud2};
use crate::msgs::std_msgs::Float32MultiArray;
use crate::msgs::tf2_msgs::TFMessage;
use crate::nav::navigator::Output;
use crate::nav::params::Topics;
use crate::ros::dds;
use crate::sim::closed_loop::{SimMessage, Stamped, GROUND_TRUTH_TOPIC};
use crate::sim::physical::{PhysicalSim, PhysicalSummary};
use crate::sim::record::{FOOT_CONTACTS_TOPIC, JOINT_STATES_TOPIC};

struct Wire {
    points: Publisher<PointCloud2>,
    odom: Publisher<Odometry>,
    tf: Publisher<TFMessage>,
    tf_static: Publisher<TFMessage>,
    goal: Publisher<PoseStamped>,
    truth: Publisher<Odometry>,
    clock: Publisher<Clock>,
    joints: Publisher<JointState>,
    feet: Publisher<Float32MultiArray>,
    gait: Subscription<GaitPlan>,
    path: Subscription<Path>,
    status: Subscription<NavigatorStatus>,
}

impl Wire {
    fn new(node: &mut Node, t: &Topics) -> anyhow::Result<Self> {
        Ok(Wire {
            points: dds::publisher(node, &t.points, &dds::sensor_data())?,
            odom: dds::publisher(node, &t.odom, &dds::reliable(10))?,
            tf: dds::publisher(node, &t.tf, &dds::reliable(100))?,
            tf_static: dds::publisher(node, &t.tf_static, &dds::latched(1))?,
            // Latched, so a node started after the simulator gets it.
            goal: dds::publisher(node, &t.goal, &dds::latched(1))?,
            truth: dds::publisher(node, GROUND_TRUTH_TOPIC, &dds::reliable(10))?,
            clock: dds::publisher(node, "/clock", &dds::best_effort(1))?,
            joints: dds::publisher(node, JOINT_STATES_TOPIC, &dds::reliable(10))?,
            feet: dds::publisher(node, FOOT_CONTACTS_TOPIC, &dds::reliable(10))?,
            gait: dds::subscription(node, &t.gait_plan, &dds::latched(10))?,
            path: dds::subscription(node, &t.path, &dds::latched(10))?,
            status: dds::subscription(node, &t.status, &dds::reliable(100))?,
        })
    }

    fn publish(&self, m: &Stamped) {
        // A failed write is a lost sample, as on a real robot's network.
        let ok = match &m.message {
            SimMessage::Cloud(c) => self.points.publish(c.clone()).is_ok(),
            SimMessage::Odometry(o) => self.odom.publish((**o).clone()).is_ok(),
            SimMessage::Tf(t) => self.tf.publish(t.clone()).is_ok(),
            SimMessage::TfStatic(t) => self.tf_static.publish(t.clone()).is_ok(),
            SimMessage::Goal(g) => self.goal.publish(g.clone()).is_ok(),
            SimMessage::GroundTruth(o) => self.truth.publish((**o).clone()).is_ok(),
            SimMessage::JointState(j) => self.joints.publish((**j).clone()).is_ok(),
            SimMessage::FootContacts(f) => self.feet.publish(f.clone()).is_ok(),
            SimMessage::Nav(_) => true,
        };
        if !ok {
            tracing::debug!("a simulated message was not sent");
        }
    }

    /// What the node published since the last call, handed to the robot.
    fn take(&self, sim: &mut PhysicalSim, log_time_ns: u64, out: &mut Vec<Stamped>) {
        let mut came = Vec::new();
        while let Ok(Some((plan, _))) = self.gait.take() {
            came.push(Output::GaitPlan(plan));
        }
        while let Ok(Some((path, _))) = self.path.take() {
            came.push(Output::Path(path));
        }
        while let Ok(Some((status, _))) = self.status.take() {
            came.push(Output::Status(status));
        }
        for o in came {
            sim.deliver(&o);
            out.push(Stamped {
                log_time_ns,
                message: SimMessage::Nav(o),
            });
        }
    }
}

/// Runs `sim` (made with [`PhysicalSim::new_external`]) in real time times `rate`
/// over DDS on `node`, until it ends or `shutdown` completes. Waits first
/// for a subscriber on the points topic (the node), up to `wait`. Each
/// physics step's messages, and what came back during it, go to `sink`.
pub async fn run(
    sim: &mut PhysicalSim,
    node: &mut Node,
    topics: &Topics,
    rate: f64,
    wait: Duration,
    mut sink: impl FnMut(&PhysicalSim, Vec<Stamped>),
    shutdown: impl std::future::Future<Output = ()>,
) -> anyhow::Result<PhysicalSummary> {
    if !(rate.is_finite() && rate > 0.0) {
        anyhow::bail!("the real-time factor must be positive, not {rate}");
    }
    let wire = Wire::new(node, topics)?;
    tokio::pin!(shutdown);
    let waited = Instant::now();
    while wire.points.get_subscription_count(node) == 0 {
        if waited.elapsed() > wait {
            anyhow::bail!(
                "no subscriber on {} after {:.0} s: is `hexnav run` running on this DDS domain?",
                topics.points,
                wait.as_secs_f64()
            );
        }
        tokio::select! {
            _ = tokio::time::sleep(Duration::from_millis(100)) => {}
            _ = &mut shutdown => return Ok(sim.summary()),
        }
    }
    // Discovery of the node's readers for the other topics.
    tokio::time::sleep(Duration::from_millis(500)).await;
    let started = Instant::now();
    let start_sim_s = sim.time_s();
    while sim.outcome().is_none() {
        let due = Duration::from_secs_f64((sim.time_s() - start_sim_s) / rate);
        match due.checked_sub(started.elapsed()) {
            Some(wait) => tokio::select! {
                _ = tokio::time::sleep(wait) => {}
                _ = &mut shutdown => break,
            },
            // Behind real time: no sleep, but a stop is still heard.
            None => tokio::select! {
                biased;
                _ = &mut shutdown => break,
                _ = std::future::ready(()) => {}
            },
        }
        let mut messages = sim.step();
        if let Some(first) = messages.first() {
            let _ = wire.clock.publish(Clock {
                clock: Time::from_nanos(first.log_time_ns),
            });
        }
        for m in &messages {
            wire.publish(m);
        }
        wire.take(sim, sim.log_time_ns(), &mut messages);
        sink(sim, messages);
    }
    Ok(sim.summary())
}
