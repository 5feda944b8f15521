//! The closed loop in the physics world: a [`Scene`] of continuous
//! terrain, the rapier hexapod walking it under its gait controller, a
//! lidar cast against the same ground from the moving body, drifting
//! odometry, and one [`Navigator`] driven through the same door as the
//! live node and replay.
//!
//! # Time
//! The loop advances one physics step (1/240 s) at a time. Odometry, `/tf`
//! and the true pose go out every `odom_rate_hz` period, joint states and
//! the legs' transforms every `joint_rate_hz` period, and a cloud at the end
//! of each lidar revolution, each azimuth cast from the pose the lidar had
//! when it fired. The Navigator sees every input when it is published, and
//! what it publishes reaches the robot (and the bag) only after
//! `planning_latency_s` — or, with `measured_latency`, after the time it
//! really took — as on a robot: a robot walks its old plan while the new one
//! is being made.
//!
//! # Frames
//! `world` (the scene's frame and the ground truth's), `odom` (drawn per
//! run: its origin a random 0..0.2 m from the start in x and y and a random
//! yaw, so that the Navigator's grid lines up with nothing in the world),
//! `base_link` (the body's centre), the lidar's, and the legs' links.
//!
//! # How a run ends
//! `reached` when the Navigator says so with the true base within its goal
//! tolerance plus [`JUDGE_SLACK_M`] (`wrong_place` when it says so farther
//! away), `fell` when the
//! robot tips past 45 degrees or its body rests on the ground, `no_path`
//! after `no_path_timeout_s` of "no path", `time_limit` at the scene's limit.

mod emit;
mod planner;
mod sensors;
mod types;

use std::collections::VecDeque;
use std::time::Instant;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::closed_loop::{SimMessage, Stamped, LIDAR_FRAME, START_NS};
use crate::SimError;
use hexnav_core::capability::CapabilityModel;
use hexnav_msgs::builtin_interfaces::Time;
use hexnav_msgs::geometry_msgs::PoseStamped;
use hexnav_msgs::hexnav_msgs::NavigatorStatus;
use hexnav_msgs::std_msgs::Header;
use hexnav_nav::navigator::{Navigator, Output};
use hexnav_nav::params::Params;
use hexnav_physics::caster::GroundCaster;
use hexnav_physics::hexapod::Hexapod;
use hexnav_physics::robot::LEGS;
use hexnav_physics::scenes::{Family, Scene};

pub use sensors::{joint_name, link_name};
pub use types::{PhysicalOutcome, PhysicalParams, PhysicalSummary, PHYSICS_HZ};

/// Outputs waiting for their moment.
struct Pending {
    release_step: u64,
    outputs: Vec<Output>,
}

/// How far past the goal tolerance the true base may be when the Navigator
/// says "reached" and the run still counts as reached [m]. The Navigator
/// judges on odometry (noisy by millimetres), and its status is judged
/// when it reaches the robot, a latency later (0.1 s by default, or the
/// network's over DDS), while the robot walks on at up to 0.6 m/s: a
/// claim that close to the tolerance's edge is the estimate's and the
/// latency's, not a wrong place (that is odometry drift beyond it).
pub const JUDGE_SLACK_M: f64 = 0.05;

/// The closed loop in the physics world.
pub struct PhysicalSim {
    scene: Scene,
    params: PhysicalParams,
    seed: u64,
    planner: planner::Planner,
    counters: hexnav_nav::navigator::Counters,
    goal_tolerance_m: f64,
    frames: (String, String),
    robot: Hexapod,
    /// The lidar, when the loop casts it (else the planning thread does).
    lidar: Option<planner::SweepCaster>,
    world_from_odom: Isometry3<f64>,
    base_from_lidar: Isometry3<f64>,
    rng: ChaCha8Rng,
    step: u64,
    t0_s: f64,
    sweep: Vec<Isometry3<f64>>,
    pending: VecDeque<Pending>,
    drift: sensors::Drift,
    previous_joints: Option<[[f64; 3]; LEGS]>,
    outcome: Option<PhysicalOutcome>,
    no_path_since_s: Option<f64>,
    last_status: Option<NavigatorStatus>,
    trajectory: Vec<[f64; 2]>,
    last_path: Vec<[f64; 2]>,
    walked_m: f64,
    planning: (f64, f64, usize),
    /// Wall clock in the physics and in the lidar [s].
    timing: (f64, f64),
    /// The scene's goal goes to the Navigator at the start.
    publish_goal: bool,
}

impl PhysicalSim {
    /// A run of `scene` with `seed`, the Navigator planning with
    /// `nav_params` and `model`.
    pub fn new(
        scene: Scene,
        params: PhysicalParams,
        nav_params: Params,
        model: CapabilityModel,
        seed: u64,
    ) -> Result<Self, SimError> {
        Self::build(scene, params, nav_params, Some(model), seed)
    }

    /// A run whose Navigator is outside the simulator (`hexnav sim --live`:
    /// a `hexnav run` over DDS). [`step`](Self::step) returns the sensor
    /// messages, the lidar cast on this thread; the caller hands back what
    /// the node publishes with [`deliver`](Self::deliver), when it arrives
    /// (the network and the node's compute are the latency). `nav_params`
    /// give the frames and the goal tolerance.
    pub fn new_external(
        scene: Scene,
        params: PhysicalParams,
        nav_params: Params,
        seed: u64,
    ) -> Result<Self, SimError> {
        nav_params
            .validate()
            .map_err(|e| SimError::Param(e.to_string()))?;
        Self::build(scene, params, nav_params, None, seed)
    }

    fn build(
        scene: Scene,
        params: PhysicalParams,
        nav_params: Params,
        model: Option<CapabilityModel>,
        seed: u64,
    ) -> Result<Self, SimError> {
        params.validate()?;
        let lidar = params.lidar.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let [sx, sy, syaw] = scene.start;
        let world_from_odom = odom_frame(scene.start, params.random_odom_frame, &mut rng);
        let robot = Hexapod::new(
            &scene.ground,
            params.robot.clone(),
            params.gait.clone(),
            [sx, sy, syaw],
        )?;
        let caster = GroundCaster::new(&scene.ground);
        let [lx, ly, lz] = params.lidar_xyz_m;
        let frames = (
            nav_params.frames.odom.clone(),
            nav_params.frames.base.clone(),
        );
        let goal_tolerance_m = nav_params.planner.goal_tolerance_m;
        let nav = match model {
            Some(model) => Some(Navigator::new(nav_params, model)?),
            None => None,
        };
        let base_from_lidar = Isometry3::translation(lx, ly, lz);
        let sweeps = planner::SweepCaster {
            lidar,
            caster,
            base_from_lidar,
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x11da_5eed),
            threads: params.lidar_threads,
        };
        let (planner, lidar) = match nav {
            None => (planner::Planner::External, Some(sweeps)),
            Some(nav) if params.planning_thread && !params.measured_latency => {
                (planner::Planner::new(nav, Some(sweeps)), None)
            }
            Some(nav) => (planner::Planner::new(nav, None), Some(sweeps)),
        };
        let t0_s = robot.state().time_s;
        let start = robot.state().position;
        Ok(Self {
            trajectory: vec![[start[0], start[1]]],
            scene,
            seed,
            planner,
            counters: Default::default(),
            goal_tolerance_m,
            frames,
            robot,
            lidar,
            world_from_odom,
            base_from_lidar,
            rng,
            step: 0,
            t0_s,
            sweep: Vec::new(),
            pending: VecDeque::new(),
            drift: sensors::Drift::default(),
            previous_joints: None,
            outcome: None,
            no_path_since_s: None,
            last_status: None,
            last_path: Vec::new(),
            walked_m: 0.0,
            planning: (0.0, 0.0, 0),
            timing: (0.0, 0.0),
            publish_goal: true,
            params,
        })
    }

    /// The same run without a goal for the Navigator: it maps but plans
    /// nothing, and the caller drives the robot with
    /// [`deliver`](Self::deliver) (an exploration walk, see
    /// [`crate::explore`]). Call it before the first step.
    pub fn without_goal(mut self) -> Self {
        self.publish_goal = false;
        self
    }

    /// The Navigator, when it runs on the loop's thread.
    pub fn navigator(&self) -> Option<&Navigator> {
        match &self.planner {
            planner::Planner::Inline(nav) => Some(nav),
            _ => None,
        }
    }

    /// The log time of the step just taken [ns].
    pub fn log_time_ns(&self) -> u64 {
        self.now_ns()
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The robot.
    pub fn robot(&self) -> &Hexapod {
        &self.robot
    }

    /// The odom frame in the world.
    pub fn world_from_odom(&self) -> &Isometry3<f64> {
        &self.world_from_odom
    }

    /// How the run ended, once it has.
    pub fn outcome(&self) -> Option<PhysicalOutcome> {
        self.outcome
    }

    /// Simulated time since the run began [s].
    pub fn time_s(&self) -> f64 {
        self.step as f64 / PHYSICS_HZ
    }

    /// The true trajectory (world x, y, one point per odometry period).
    pub fn trajectory(&self) -> &[[f64; 2]] {
        &self.trajectory
    }

    /// The last published path, in the world frame.
    pub fn last_path(&self) -> &[[f64; 2]] {
        &self.last_path
    }

    fn now_ns(&self) -> u64 {
        START_NS + (self.step as f64 * 1e9 / PHYSICS_HZ).round() as u64
    }

    /// Advances one physics step and returns its messages in log-time
    /// order. Does nothing once the run has ended.
    pub fn step(&mut self) -> Vec<Stamped> {
        let mut out = Vec::new();
        if self.outcome.is_some() {
            return out;
        }
        if self.step == 0 {
            self.first_messages(&mut out);
            let truth = sensors::world_from_base(self.robot.state());
            self.odometry(&mut out, &truth);
        }
        let started = Instant::now();
        self.robot.step();
        self.timing.0 += started.elapsed().as_secs_f64();
        self.step += 1;
        let truth = sensors::world_from_base(self.robot.state());
        self.sweep.push(truth);
        self.release(&mut out);
        let rates = (
            self.params.odom_rate_hz,
            self.params.joint_rate_hz,
            self.params.lidar.rate_hz,
        );
        let odom_due = self.step % PhysicalParams::steps_per(rates.0) == 0;
        if odom_due {
            self.odometry(&mut out, &truth);
        }
        if self.step % PhysicalParams::steps_per(rates.1) == 0 {
            self.joints(&mut out);
        }
        if self.step % PhysicalParams::steps_per(rates.2) == 0 {
            self.scan(&mut out);
        }
        self.judge();
        if self.outcome == Some(PhysicalOutcome::Fell) && !odom_due {
            // The robot's own last word: its attitude as it fell.
            self.odometry(&mut out, &truth);
            out.sort_by_key(|m| m.log_time_ns);
        }
        out
    }

    /// Runs to the end, handing each step's messages to `sink`.
    pub fn run(&mut self, mut sink: impl FnMut(&PhysicalSim, Vec<Stamped>)) -> PhysicalSummary {
        while self.outcome.is_none() {
            let messages = self.step();
            sink(self, messages);
        }
        let rest = self.finish();
        sink(self, rest);
        self.summary()
    }

    /// After the end: the clouds the planning thread still had (published
    /// before the end, as on one thread), and its last answers counted.
    /// What the Navigator answered after the end is not released, on one
    /// thread or two.
    pub fn finish(&mut self) -> Vec<Stamped> {
        let mut out = Vec::new();
        for a in self.planner.due(u64::MAX) {
            let mut a = a;
            a.outputs.clear();
            self.accept(a, &mut out);
        }
        out
    }

    fn first_messages(&mut self, out: &mut Vec<Stamped>) {
        let now = self.now_ns();
        let stamp = Time::from_nanos(now);
        let (odom, base) = self.frames.clone();
        let tf = sensors::tf_message(stamp, &[(&base, LIDAR_FRAME, self.base_from_lidar)]);
        self.publish(out, now, SimMessage::TfStatic(tf));
        if !self.publish_goal {
            return;
        }
        let [gx, gy] = self.scene.goal;
        let gz = self.scene.ground.height_at(gx, gy).unwrap_or(0.0);
        let goal_odom = self.world_from_odom.inverse() * Point3::new(gx, gy, gz);
        let mut goal = PoseStamped {
            header: Header::new(stamp, &odom),
            ..PoseStamped::default()
        };
        goal.pose.position.x = goal_odom.x;
        goal.pose.position.y = goal_odom.y;
        goal.pose.position.z = goal_odom.z;
        self.publish(out, now + 2_000, SimMessage::Goal(goal));
    }

    /// Appends `message` and feeds it to the Navigator; what it answers is
    /// held back for the planning latency.
    fn publish(&mut self, out: &mut Vec<Stamped>, log_time_ns: u64, message: SimMessage) {
        let input = message.input();
        if let Some(input) = input {
            let own = || match &message {
                SimMessage::Cloud(c) => planner::Owned::Cloud(c.clone()),
                SimMessage::Odometry(o) => planner::Owned::Odometry(o.clone()),
                SimMessage::Tf(tf) => planner::Owned::Tf(tf.clone(), false),
                SimMessage::TfStatic(tf) => planner::Owned::Tf(tf.clone(), true),
                SimMessage::Goal(g) => planner::Owned::Goal(g.clone()),
                _ => planner::Owned::Tf(Default::default(), false),
            };
            if let Some(answer) = self.planner.submit(self.step, log_time_ns, input, own) {
                self.accept(answer, out);
            }
        }
        out.push(Stamped {
            log_time_ns,
            message,
        });
    }

    /// Files an answer of the Navigator's for release after its latency.
    fn accept(&mut self, mut a: planner::Answer, out: &mut Vec<Stamped>) {
        if let Some((t, cloud)) = a.cloud.take() {
            out.push(Stamped {
                log_time_ns: t,
                message: SimMessage::Cloud(cloud),
            });
        }
        let (sum, max, n) = self.planning;
        self.planning = (sum + a.took_s, max.max(a.took_s), n + 1);
        self.counters = a.counters;
        if a.outputs.is_empty() {
            return;
        }
        let latency_s = if self.params.measured_latency {
            a.took_s
        } else {
            self.params.planning_latency_s
        };
        let release_step = a.input_step + Self::delay_steps(latency_s);
        let at = self
            .pending
            .partition_point(|p| p.release_step <= release_step);
        self.pending.insert(
            at,
            Pending {
                release_step,
                outputs: a.outputs,
            },
        );
    }

    fn delay_steps(latency_s: f64) -> u64 {
        (latency_s * PHYSICS_HZ).ceil().max(1.0) as u64
    }

    /// Hands the robot (and the bag) what the Navigator published, once its
    /// latency has passed.
    fn release(&mut self, out: &mut Vec<Stamped>) {
        if !self.params.measured_latency {
            let delay = Self::delay_steps(self.params.planning_latency_s);
            for a in self.planner.due(self.step.saturating_sub(delay)) {
                self.accept(a, out);
            }
        }
        let now = self.now_ns();
        while self
            .pending
            .front()
            .is_some_and(|p| p.release_step <= self.step)
        {
            let Some(p) = self.pending.pop_front() else {
                break;
            };
            for o in p.outputs {
                self.deliver(&o);
                out.push(Stamped {
                    log_time_ns: now + 5_000,
                    message: SimMessage::Nav(o),
                });
            }
        }
    }

    /// Something the Navigator published reaches the robot: a gait plan is
    /// walked from now, a path is kept for the picture, and a status of
    /// "reached" or "no path" ends the run as [`step`](Self::step) says.
    pub fn deliver(&mut self, output: &Output) {
        match output {
            Output::GaitPlan(plan) => self.robot.set_plan(&plan.commands),
            Output::Path(path) => {
                self.last_path = path
                    .poses
                    .iter()
                    .map(|q| {
                        let w = self.world_from_odom
                            * Point3::new(q.pose.position.x, q.pose.position.y, 0.0);
                        [w.x, w.y]
                    })
                    .collect();
            }
            Output::Status(s) => self.last_status = Some(s.clone()),
            _ => {}
        }
    }

    fn judge(&mut self) {
        let t = self.time_s();
        if self.robot.fall().is_some() {
            self.outcome = Some(PhysicalOutcome::Fell);
            return;
        }
        let state = self
            .last_status
            .as_ref()
            .map_or(NavigatorStatus::IDLE, |s| s.state);
        if state == NavigatorStatus::REACHED {
            let d = self.distance_to_goal();
            self.outcome = Some(if d <= self.goal_tolerance_m + JUDGE_SLACK_M {
                PhysicalOutcome::Reached
            } else {
                PhysicalOutcome::WrongPlace
            });
        } else if state == NavigatorStatus::NO_PATH {
            let since = *self.no_path_since_s.get_or_insert(t);
            if t - since >= self.params.no_path_timeout_s {
                self.outcome = Some(PhysicalOutcome::NoPath);
            }
        } else {
            self.no_path_since_s = None;
        }
        if self.outcome.is_none() && t >= self.scene.time_limit_s {
            self.outcome = Some(PhysicalOutcome::TimeLimit);
        }
    }

    fn distance_to_goal(&self) -> f64 {
        let p = self.robot.state().position;
        (p[0] - self.scene.goal[0]).hypot(p[1] - self.scene.goal[1])
    }

    /// The run so far.
    pub fn summary(&self) -> PhysicalSummary {
        let counters = self.counters;
        let [sx, sy, _] = self.scene.start;
        let (sum, max, n) = self.planning;
        PhysicalSummary {
            scene: self.scene.name.clone(),
            family: match self.scene.family {
                Family::Real => self.scene.name.clone(),
                f => f.name().to_string(),
            },
            seed: self.seed,
            outcome: self.outcome,
            fall: self.robot.fall(),
            sim_time_s: self.time_s(),
            time_limit_s: self.scene.time_limit_s,
            distance_to_goal_m: self.distance_to_goal(),
            straight_line_m: (self.scene.goal[0] - sx).hypot(self.scene.goal[1] - sy),
            walked_m: self.walked_m,
            gait: self.robot.gait_stats(),
            contacts: self.robot.contact_stats(),
            replans: counters.plans,
            stalls: counters.stalls,
            clouds: counters.clouds,
            planning_mean_s: if n > 0 { sum / n as f64 } else { 0.0 },
            planning_max_s: max,
            final_reason: self
                .last_status
                .as_ref()
                .map(|s| s.reason.clone())
                .unwrap_or_default(),
            wall_s: 0.0,
            time_physics_s: self.timing.0,
            time_lidar_s: self.timing.1,
            time_navigator_s: sum,
        }
    }

    /// Simulated time since the robot was built, settling included [s].
    pub fn physics_time_s(&self) -> f64 {
        self.t0_s + self.time_s()
    }
}

/// The odom frame in the world: at the start with the start's heading, or
/// (`random`) 0..0.2 m from it in x and y with any yaw.
fn odom_frame([sx, sy, syaw]: [f64; 3], random: bool, rng: &mut ChaCha8Rng) -> Isometry3<f64> {
    let (ox, oy, yaw) = if random {
        let (ox, oy) = (rng.random::<f64>() * 0.2, rng.random::<f64>() * 0.2);
        (
            ox,
            oy,
            (rng.random::<f64>() * 2.0 - 1.0) * std::f64::consts::PI,
        )
    } else {
        (0.0, 0.0, syaw)
    };
    Isometry3::from_parts(
        Translation3::new(sx + ox, sy + oy, 0.0),
        UnitQuaternion::from_euler_angles(0.0, 0.0, yaw),
    )
}

/// Sets the robot-description parameters of `nav` for the physics robot
/// (how high its base stands over the ground under its feet); the
/// Navigator's planning parameters are left as they are.
pub fn describe_robot(nav: &mut Params, params: &PhysicalParams) {
    nav.planner.base_height_m = params.robot.standing_height() + params.gait.preload_m;
}

#[cfg(test)]
mod tests;
