//! What the physics closed loop takes and gives: its parameters, how a run
//! ended, and the run's summary.

use serde::{Deserialize, Serialize};

use crate::lidar::LidarModel;
use crate::SimError;
use hexnav_physics::gait::{GaitParams, GaitStats};
use hexnav_physics::hexapod::{ContactStats, Fall};
use hexnav_physics::robot::RobotSpec;

/// Everything the physics world adds to the Navigator's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhysicalParams {
    /// The robot's build.
    pub robot: RobotSpec,
    /// Its gait controller.
    pub gait: GaitParams,
    /// The lidar.
    pub lidar: LidarModel,
    /// The lidar's mounting on the body (base_link) [m].
    pub lidar_xyz_m: [f64; 3],
    /// Odometry, `/tf` and ground truth rate [Hz]; must divide the physics
    /// rate (240 Hz).
    pub odom_rate_hz: f64,
    /// `/joint_states` and the legs' `/tf` rate [Hz]; must divide 240.
    pub joint_rate_hz: f64,
    /// Odometry drift in x and y, standard deviation per metre walked [m/m].
    pub drift_per_m: f64,
    /// Odometry drift in z, standard deviation per metre walked [m/m].
    pub z_drift_per_m: f64,
    /// Odometry heading drift, standard deviation per metre walked [rad/m].
    pub yaw_drift_per_m: f64,
    /// Odometry position noise per message, standard deviation [m].
    pub odom_noise_m: f64,
    /// Odometry roll and pitch noise per message, standard deviation [rad].
    pub attitude_noise_rad: f64,
    /// The Navigator's outputs reach the robot this long after its input
    /// [s], when `measured_latency` is off (deterministic runs).
    pub planning_latency_s: f64,
    /// The Navigator's outputs reach the robot after the time it took to
    /// compute them, as on a robot (runs then depend on the machine).
    pub measured_latency: bool,
    /// Draw the odom frame's offset (0..0.2 m in x and y) and yaw for each
    /// run, so that no run's planning grid lines up with the world.
    pub random_odom_frame: bool,
    /// End a run this long after the Navigator last said "no path" with
    /// nothing else since [s].
    pub no_path_timeout_s: f64,
    /// Lidar casting threads (1 = on the loop's thread).
    pub lidar_threads: usize,
    /// Run the Navigator on a thread of its own while the physics steps on
    /// (the same run as on one thread; ignored with `measured_latency`).
    pub planning_thread: bool,
}

impl Default for PhysicalParams {
    fn default() -> Self {
        Self {
            robot: RobotSpec::default(),
            gait: GaitParams::default(),
            lidar: LidarModel::default(),
            lidar_xyz_m: [0.1, 0.0, 0.15],
            odom_rate_hz: 48.0,
            joint_rate_hz: 24.0,
            drift_per_m: 0.01,
            z_drift_per_m: 0.005,
            yaw_drift_per_m: 0.005,
            odom_noise_m: 0.002,
            attitude_noise_rad: 0.002,
            planning_latency_s: 0.1,
            measured_latency: false,
            random_odom_frame: true,
            no_path_timeout_s: 10.0,
            lidar_threads: 1,
            planning_thread: false,
        }
    }
}

/// Physics steps per second.
pub const PHYSICS_HZ: f64 = hexnav_physics::world::STEP_HZ;

impl PhysicalParams {
    /// A reason if a value is unusable.
    pub fn validate(&self) -> Result<(), SimError> {
        self.robot.validate()?;
        for (name, hz) in [
            ("odom_rate_hz", self.odom_rate_hz),
            ("joint_rate_hz", self.joint_rate_hz),
            ("lidar.rate_hz", self.lidar.rate_hz),
        ] {
            let ratio = PHYSICS_HZ / hz;
            if !(hz.is_finite() && hz > 0.0 && (ratio - ratio.round()).abs() < 1e-9) {
                return Err(SimError::Param(format!(
                    "{name} must divide {PHYSICS_HZ} Hz, not {hz}"
                )));
            }
        }
        for (name, v) in [
            ("drift_per_m", self.drift_per_m),
            ("z_drift_per_m", self.z_drift_per_m),
            ("yaw_drift_per_m", self.yaw_drift_per_m),
            ("odom_noise_m", self.odom_noise_m),
            ("attitude_noise_rad", self.attitude_noise_rad),
            ("planning_latency_s", self.planning_latency_s),
            ("no_path_timeout_s", self.no_path_timeout_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(SimError::Param(format!("{name} must be >= 0, not {v}")));
            }
        }
        if !self.lidar_xyz_m.iter().all(|v| v.is_finite())
            || !(1..=64).contains(&self.lidar_threads)
        {
            return Err(SimError::Param(
                "lidar_xyz_m must be finite and lidar_threads 1..=64".into(),
            ));
        }
        Ok(())
    }

    /// Physics steps per `hz` period.
    pub fn steps_per(hz: f64) -> u64 {
        (PHYSICS_HZ / hz).round().max(1.0) as u64
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhysicalOutcome {
    /// The Navigator said "reached" with the true base within the goal
    /// tolerance (and the judge's slack for odometry noise).
    Reached,
    /// The Navigator said "reached" with the true base farther away
    /// (odometry drift).
    WrongPlace,
    /// The robot fell (tipped over, or its body came to rest on the ground).
    Fell,
    /// The time limit passed first.
    TimeLimit,
    /// The Navigator found no path for `no_path_timeout_s`.
    NoPath,
}

impl PhysicalOutcome {
    /// Its name in tables and JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::Reached => "reached",
            Self::WrongPlace => "wrong_place",
            Self::Fell => "fell",
            Self::TimeLimit => "time_limit",
            Self::NoPath => "no_path",
        }
    }
}

/// What a run did.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct PhysicalSummary {
    /// The scene's name and family.
    pub scene: String,
    /// The family.
    pub family: String,
    /// The seed.
    pub seed: u64,
    /// How it ended (`None` while running).
    pub outcome: Option<PhysicalOutcome>,
    /// How it fell, if it did.
    pub fall: Option<Fall>,
    /// Simulated time [s].
    pub sim_time_s: f64,
    /// The scene's time limit [s].
    pub time_limit_s: f64,
    /// True distance from the goal at the end [m].
    pub distance_to_goal_m: f64,
    /// Straight-line distance from start to goal [m].
    pub straight_line_m: f64,
    /// Horizontal distance the body walked [m].
    pub walked_m: f64,
    /// The gait controller's totals.
    pub gait: GaitStats,
    /// Contacts met.
    pub contacts: ContactStats,
    /// Plans the Navigator computed.
    pub replans: usize,
    /// Stalls the Navigator detected.
    pub stalls: usize,
    /// Clouds fused.
    pub clouds: usize,
    /// Mean and largest time the Navigator took to answer an input [s].
    pub planning_mean_s: f64,
    /// Largest time the Navigator took for one input [s].
    pub planning_max_s: f64,
    /// The Navigator's last status reason.
    pub final_reason: String,
    /// Wall-clock time the run took [s] (0 when not measured).
    pub wall_s: f64,
    /// Where the time went: physics steps (with the gait controller),
    /// lidar sweeps, the Navigator [s of wall clock].
    pub time_physics_s: f64,
    /// Lidar sweeps [s].
    pub time_lidar_s: f64,
    /// The Navigator [s].
    pub time_navigator_s: f64,
}

impl PhysicalSummary {
    /// True if the run succeeded.
    pub fn success(&self) -> bool {
        self.outcome == Some(PhysicalOutcome::Reached)
    }
}
