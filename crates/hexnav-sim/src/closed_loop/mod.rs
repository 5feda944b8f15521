//! The closed loop: the world, the lidar, odometry and the hexapod around
//! one [`Navigator`], driven through the same door the live node and replay
//! use. Each [`Sim::step`] advances one odometry period and returns every
//! message of that period, stamped, in the order the Navigator saw them:
//! recorded in that order, a bag replays to the same plans.
//!
//! Frames: `world` (the true frame; `odom` coincides with it at t = 0 and
//! drifts from it as the robot walks), `odom`, `base_link`, the lidar's.
//!
//! `types.rs` holds the parameters, errors, messages and summary; this file
//! the loop itself.

mod types;

use crate::SimError;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::hexapod::{gauss, CycleRecord, Hexapod, Pose2};
use super::lidar::{Lidar, Raycaster};
use super::world::World;
use hexnav_core::capability::CapabilityModel;
use hexnav_msgs::builtin_interfaces::Time;
use hexnav_msgs::geometry_msgs::{PoseStamped, TransformStamped};
use hexnav_msgs::hexnav_msgs::NavigatorStatus;
use hexnav_msgs::nav_msgs::Odometry;
use hexnav_msgs::sensor_msgs::PointCloud2;
use hexnav_msgs::std_msgs::Header;
use hexnav_msgs::tf2_msgs::TFMessage;
use hexnav_nav::navigator::{Input, Navigator, Output};
use hexnav_nav::params::Params;
use hexnav_nav::transforms::{isometry_from_xyz_rpy, pose_from_isometry, transform_from_isometry};

pub use types::{
    block_robot_params, describe_block_robot, BlockRobot, Outcome, SimMessage, SimParams,
    SimSummary, Stamped, BLOCK_ROBOT,
};

/// Bag time of the simulation's t = 0 [ns] (2023-11-14, so stamps look
/// like a recording's).
pub const START_NS: u64 = 1_700_000_000_000_000_000;

/// The true-pose topic.
pub const GROUND_TRUTH_TOPIC: &str = "/sim/ground_truth";

/// The lidar's frame.
pub const LIDAR_FRAME: &str = "lidar";

/// The world frame of the ground truth.
pub const WORLD_FRAME: &str = "world";

/// The closed loop.
pub struct Sim {
    world: World,
    params: SimParams,
    seed: u64,
    /// The Navigator in the loop.
    nav: Navigator,
    robot: Hexapod,
    lidar: Lidar,
    caster: Raycaster,
    base_from_lidar: Isometry3<f64>,
    rng: ChaCha8Rng,
    lidar_rng: ChaCha8Rng,
    tick: u64,
    ticks_per_scan: u64,
    period_ns: u64,
    /// Odometry drift (x, y, yaw) and the true position it was last updated at.
    drift: Pose2,
    last_xy: (f64, f64),
    outcome: Option<Outcome>,
    no_path_since_s: Option<f64>,
    last_status: Option<NavigatorStatus>,
    trajectory: Vec<(f64, f64)>,
    cycles: Vec<CycleRecord>,
    last_path: Vec<(f64, f64)>,
    frames: (String, String, String),
}

impl Sim {
    /// A run of `world` with `seed`, the Navigator planning with `nav_params`
    /// and the capability `model`.
    pub fn new(
        world: World,
        params: SimParams,
        nav_params: Params,
        model: CapabilityModel,
        seed: u64,
    ) -> Result<Self, SimError> {
        world.validate()?;
        params.hexapod.validate().map_err(SimError::Param)?;
        if !(params.odom_rate_hz.is_finite() && params.odom_rate_hz >= 1.0) {
            return Err(SimError::Param(format!(
                "odom_rate_hz must be >= 1, not {}",
                params.odom_rate_hz
            )));
        }
        for (name, v) in [
            ("drift_per_m", params.drift_per_m),
            ("yaw_drift_per_m", params.yaw_drift_per_m),
            ("odom_noise_m", params.odom_noise_m),
            ("no_path_timeout_s", params.no_path_timeout_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SimError::Param(format!("{name} must be >= 0, not {v}")));
            }
        }
        let lidar = params.lidar.validate()?;
        let caster = Raycaster::new(params.raycast, &world.terrain)?;
        let ratio = params.odom_rate_hz / params.lidar.rate_hz;
        let ticks_per_scan = ratio.round().max(1.0) as u64;
        let period_ns = (1e9 / params.odom_rate_hz).round() as u64;
        let base_from_lidar =
            isometry_from_xyz_rpy(nav_params.lidar.xyz_m, nav_params.lidar.rpy_rad);
        let frames = (
            nav_params.frames.odom.clone(),
            nav_params.frames.base.clone(),
            LIDAR_FRAME.to_string(),
        );
        let nav = Navigator::new(nav_params, model)?;
        let start = Pose2 {
            x: world.start.0,
            y: world.start.1,
            yaw: world.start.2,
        };
        let robot = Hexapod::new(params.hexapod.clone(), start);
        Ok(Self {
            last_xy: (start.x, start.y),
            trajectory: vec![(start.x, start.y)],
            world,
            params,
            seed,
            nav,
            robot,
            lidar,
            caster,
            base_from_lidar,
            rng: ChaCha8Rng::seed_from_u64(seed),
            lidar_rng: ChaCha8Rng::seed_from_u64(seed ^ 0x11da_5eed),
            tick: 0,
            ticks_per_scan,
            period_ns,
            drift: Pose2 {
                x: 0.0,
                y: 0.0,
                yaw: 0.0,
            },
            outcome: None,
            no_path_since_s: None,
            last_status: None,
            cycles: Vec::new(),
            last_path: Vec::new(),
            frames,
        })
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// How the run ended, once it has.
    pub fn outcome(&self) -> Option<Outcome> {
        self.outcome
    }

    /// Simulated time [s].
    pub fn time_s(&self) -> f64 {
        (self.tick * self.period_ns) as f64 / 1e9
    }

    /// The true trajectory so far (x, y per odometry period).
    pub fn trajectory(&self) -> &[(f64, f64)] {
        &self.trajectory
    }

    /// Every tripod cycle so far.
    pub fn cycles(&self) -> &[CycleRecord] {
        &self.cycles
    }

    /// The last published path (odom frame x, y).
    pub fn last_path(&self) -> &[(f64, f64)] {
        &self.last_path
    }

    /// The run so far.
    pub fn summary(&self) -> SimSummary {
        let t = self.time_s();
        let p = self.robot.pose_at(t);
        let counters = self.nav.counters();
        SimSummary {
            world: self.world.name.clone(),
            seed: self.seed,
            outcome: self.outcome,
            reached: self.outcome == Some(Outcome::Reached),
            sim_time_s: t,
            time_limit_s: self.world.time_limit_s,
            distance_to_goal_m: (p.x - self.world.goal.0).hypot(p.y - self.world.goal.1),
            robot: self.robot.stats(),
            replans: counters.plans,
            follows: counters.follows,
            clouds: counters.clouds,
            final_reason: self
                .last_status
                .as_ref()
                .map(|s| s.reason.clone())
                .unwrap_or_default(),
            final_state: hexnav_msgs::hexnav_msgs::NavigatorStatus::state_name(self.nav.state())
                .into(),
            optimal_cycles: self.world.optimal_cycles(),
        }
    }

    /// Hands one input to the Navigator, gives the robot any new plan, and
    /// returns the outputs stamped `now`.
    fn feed(&mut self, now: u64, input: Input<'_>) -> Vec<Stamped> {
        let mut out = Vec::new();
        for o in self.nav.handle(now, input) {
            match &o {
                Output::GaitPlan(plan) => self.robot.set_plan(plan),
                Output::Path(path) => {
                    self.last_path = path
                        .poses
                        .iter()
                        .map(|p| (p.pose.position.x, p.pose.position.y))
                        .collect();
                }
                Output::Status(s) => self.last_status = Some(s.clone()),
                _ => {}
            }
            out.push(Stamped {
                log_time_ns: now,
                message: SimMessage::Nav(o),
            });
        }
        out
    }

    fn world_from_base(&self, t_s: f64) -> Isometry3<f64> {
        let p = self.robot.pose_at(t_s);
        let z = self.robot.base_z(&self.world.terrain, t_s);
        Isometry3::from_parts(
            Translation3::new(p.x, p.y, z),
            UnitQuaternion::from_euler_angles(0.0, 0.0, p.yaw),
        )
    }

    /// Advances one odometry period and returns its messages in log-time
    /// order. Does nothing once the run has ended.
    pub fn step(&mut self) -> Vec<Stamped> {
        let mut out = Vec::new();
        if self.outcome.is_some() {
            return out;
        }
        let t_ns = self.tick * self.period_ns;
        let t_s = t_ns as f64 / 1e9;
        let now = START_NS + t_ns;
        let stamp = Time::from_nanos(now);
        let (odom_frame, base_frame, lidar_frame) = self.frames.clone();
        if self.tick == 0 {
            let tf = tf_message(stamp, &base_frame, &lidar_frame, &self.base_from_lidar);
            self.publish(&mut out, now, SimMessage::TfStatic(tf));
        }
        let cycles = self.robot.advance(t_s, &self.world.terrain, &mut self.rng);
        self.cycles.extend(cycles);
        let world_from_base = self.world_from_base(t_s);
        let p = self.robot.pose_at(t_s);
        self.trajectory.push((p.x, p.y));
        let odom_from_base = self.odom_from_base(&world_from_base, p);
        let velocity = {
            let q = self.robot.pose_at(t_s + 1e-3);
            ((q.x - p.x) / 1e-3, (q.y - p.y) / 1e-3)
        };
        let odometry = |frame: &str, pose: &Isometry3<f64>| {
            odometry_message(stamp, frame, &base_frame, pose, p.yaw, velocity)
        };
        let odom = odometry(&odom_frame, &odom_from_base);
        self.publish(&mut out, now, SimMessage::Odometry(Box::new(odom)));
        let tf = tf_message(stamp, &odom_frame, &base_frame, &odom_from_base);
        self.publish(&mut out, now + 1_000, SimMessage::Tf(tf));
        if self.tick == 0 {
            let goal = self.goal(stamp, &odom_frame);
            self.publish(&mut out, now + 2_000, SimMessage::Goal(goal));
        }
        if self.tick % self.ticks_per_scan == self.ticks_per_scan - 1 {
            let cloud = self.scan(world_from_base, stamp, &lidar_frame);
            self.publish(&mut out, now + 3_000, SimMessage::Cloud(cloud));
        }
        let truth = Box::new(odometry(WORLD_FRAME, &world_from_base));
        self.publish(&mut out, now + 4_000, SimMessage::GroundTruth(truth));
        self.tick += 1;
        self.judge(t_s);
        out
    }

    /// Appends `message`, logged at `log_time_ns`, to `out`, and after it
    /// what the Navigator publishes on being fed it (every message but the
    /// ground truth is an input).
    fn publish(&mut self, out: &mut Vec<Stamped>, log_time_ns: u64, message: SimMessage) {
        let input = message.input();
        let outputs = match input {
            Some(input) => self.feed(log_time_ns, input),
            None => Vec::new(),
        };
        out.push(Stamped {
            log_time_ns,
            message,
        });
        out.extend(outputs);
    }

    /// Odometry's pose of the base, whose true pose is `world_from_base`
    /// (`p` in the plane): drifting with the distance walked since the last
    /// period, plus noise.
    fn odom_from_base(&mut self, world_from_base: &Isometry3<f64>, p: Pose2) -> Isometry3<f64> {
        let walked = (p.x - self.last_xy.0).hypot(p.y - self.last_xy.1);
        self.last_xy = (p.x, p.y);
        let sp = &self.params;
        self.drift.x += gauss(&mut self.rng) * sp.drift_per_m * walked;
        self.drift.y += gauss(&mut self.rng) * sp.drift_per_m * walked;
        self.drift.yaw += gauss(&mut self.rng) * sp.yaw_drift_per_m * walked;
        let (nx, ny) = (
            gauss(&mut self.rng) * sp.odom_noise_m,
            gauss(&mut self.rng) * sp.odom_noise_m,
        );
        let t = world_from_base.translation.vector;
        Isometry3::from_parts(
            Translation3::new(t.x + self.drift.x + nx, t.y + self.drift.y + ny, t.z),
            UnitQuaternion::from_euler_angles(0.0, 0.0, p.yaw + self.drift.yaw),
        )
    }

    /// The world's goal, stamped `stamp` in the odom frame.
    fn goal(&self, stamp: Time, odom_frame: &str) -> PoseStamped {
        let mut goal = PoseStamped {
            header: Header::new(stamp, odom_frame),
            ..PoseStamped::default()
        };
        goal.pose.position.x = self.world.goal.0;
        goal.pose.position.y = self.world.goal.1;
        goal
    }

    /// One lidar revolution from the base's true pose, stamped `stamp`.
    fn scan(&mut self, world_from_base: Isometry3<f64>, stamp: Time, frame: &str) -> PointCloud2 {
        let world_from_lidar = world_from_base * self.base_from_lidar;
        let (cloud, _) = self.lidar.scan_with(
            &self.caster,
            &self.world.terrain,
            &world_from_lidar,
            stamp,
            frame,
            &mut self.lidar_rng,
        );
        cloud
    }

    fn judge(&mut self, t_s: f64) {
        let state = self.nav.state();
        if state == NavigatorStatus::REACHED {
            self.outcome = Some(Outcome::Reached);
        } else if state == NavigatorStatus::NO_PATH {
            let since = *self.no_path_since_s.get_or_insert(t_s);
            if t_s - since >= self.params.no_path_timeout_s {
                self.outcome = Some(Outcome::NoPath);
            }
        } else {
            self.no_path_since_s = None;
        }
        if self.outcome.is_none() && t_s >= self.world.time_limit_s {
            self.outcome = Some(Outcome::TimeLimit);
        }
    }

    /// Runs to the end, handing each period's messages to `sink`.
    pub fn run(&mut self, mut sink: impl FnMut(&Sim, Vec<Stamped>)) -> SimSummary {
        while self.outcome.is_none() {
            let messages = self.step();
            sink(self, messages);
        }
        self.summary()
    }
}

/// A `/tf` message of one transform, `parent` -> `child`, stamped `stamp`.
fn tf_message(stamp: Time, parent: &str, child: &str, pose: &Isometry3<f64>) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: Header::new(stamp, parent),
            child_frame_id: child.to_owned(),
            transform: transform_from_isometry(pose),
        }],
    }
}

/// An odometry message of the base frame `child` at `pose` in `frame`,
/// stamped `stamp`, with `velocity` (x, y in the world) turned into the
/// body frame of heading `yaw`.
fn odometry_message(
    stamp: Time,
    frame: &str,
    child: &str,
    pose: &Isometry3<f64>,
    yaw: f64,
    velocity: (f64, f64),
) -> Odometry {
    let mut m = Odometry {
        header: Header::new(stamp, frame),
        child_frame_id: child.to_owned(),
        ..Odometry::default()
    };
    m.pose.pose = pose_from_isometry(pose);
    // Velocity in the body frame.
    let (c, s) = (yaw.cos(), yaw.sin());
    m.twist.twist.linear.x = c * velocity.0 + s * velocity.1;
    m.twist.twist.linear.y = -s * velocity.0 + c * velocity.1;
    set_covariances(&mut m);
    m
}

/// The simulators' odometry covariances: 1e-4 on the pose's diagonal, 1e-3
/// on the twist's.
pub(crate) fn set_covariances(m: &mut Odometry) {
    for i in [0, 7, 14, 21, 28, 35] {
        m.pose.covariance[i] = 1e-4;
        m.twist.covariance[i] = 1e-3;
    }
}
