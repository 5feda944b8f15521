//! The hexapod as a whole: the physics world, the gait controller running
//! at every physics step, and how a walk ends — a fall (the body tilted
//! past [`FALL_TILT_RAD`], or resting on the ground for
//! [`RESTING_S`]) — and what it met on the way (body and link contacts).

use hexnav_msgs::hexnav_msgs::GaitCommand;

use crate::gait::{GaitController, GaitParams, GaitStats};
use crate::ground::Ground;
use crate::robot::RobotSpec;
use crate::world::{PhysicsWorld, RobotState, STEP_HZ};
use crate::PhysicsError;

/// Body tilt that counts as a fall [rad] (45 deg).
pub const FALL_TILT_RAD: f64 = std::f64::consts::FRAC_PI_4;

/// The body touching the ground this long without a break counts as a
/// fall: it is resting on it, not scraping past [s].
pub const RESTING_S: f64 = 1.0;

/// How the robot fell.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Fall {
    /// Tilted past 45 degrees.
    Tipped,
    /// The body rests on the ground.
    Resting,
    /// The physics diverged (a non-finite state).
    Diverged,
}

/// Contacts met on the way.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactStats {
    /// Times the body box came to touch the ground.
    pub body_collisions: u64,
    /// Time the body touched the ground [s].
    pub body_contact_s: f64,
    /// Times a leg link (not a foot) came to touch the ground.
    pub link_collisions: u64,
    /// Largest tilt [rad].
    pub max_tilt_rad: f64,
}

/// The robot in its world.
pub struct Hexapod {
    world: PhysicsWorld,
    gait: GaitParams,
    controller: GaitController,
    state: RobotState,
    fall: Option<Fall>,
    contacts: ContactStats,
    resting_s: f64,
    was_body: bool,
    was_link: bool,
}

impl Hexapod {
    /// The robot built as `spec` standing at `start` (`x, y, yaw`) on
    /// `ground`, settled for half a second (its state's time counts the
    /// settling; falls and contacts count from after it).
    pub fn new(
        ground: &Ground,
        spec: RobotSpec,
        gait: GaitParams,
        start: [f64; 3],
    ) -> Result<Self, PhysicsError> {
        if !(gait.cycle_s.is_finite() && gait.cycle_s > 0.05) {
            return Err(PhysicsError::Param(format!(
                "gait cycle must be > 0.05 s, not {}",
                gait.cycle_s
            )));
        }
        let world = PhysicsWorld::new(ground, spec.clone(), start)?;
        let state = world.state();
        let controller = GaitController::new(spec.clone(), gait.clone(), &state);
        let mut robot = Self {
            world,
            gait: gait.clone(),
            controller,
            state,
            fall: None,
            contacts: ContactStats::default(),
            resting_s: 0.0,
            was_body: false,
            was_link: false,
        };
        for _ in 0..(STEP_HZ / 2.0) as usize {
            robot.step();
        }
        robot.controller = GaitController::new(spec, gait, &robot.state);
        robot.contacts = ContactStats::default();
        robot.fall = None;
        robot.resting_s = 0.0;
        robot.was_body = false;
        robot.was_link = false;
        Ok(robot)
    }

    /// Walk `commands` from now (replacing any plan under way).
    pub fn set_plan(&mut self, commands: &[GaitCommand]) {
        self.controller.set_plan(commands, &self.state);
    }

    /// One physics step (`1 / STEP_HZ` s). Does nothing after a fall.
    pub fn step(&mut self) {
        if self.fall.is_some() {
            return;
        }
        let dt = 1.0 / STEP_HZ;
        let targets = self.controller.tick(&self.state, dt);
        self.world.step(&targets);
        if self.world.diverged() {
            self.fall = Some(Fall::Diverged);
            return;
        }
        self.state = self.world.state();
        self.judge(dt);
    }

    /// Steps until `time_s` of simulated time (or a fall).
    pub fn run_until(&mut self, time_s: f64) {
        while self.fall.is_none() && self.state.time_s + 0.5 / STEP_HZ < time_s {
            self.step();
        }
    }

    fn judge(&mut self, dt: f64) {
        let s = &self.state;
        let c = &mut self.contacts;
        c.max_tilt_rad = c.max_tilt_rad.max(s.tilt_rad());
        if s.body_contact {
            c.body_contact_s += dt;
            self.resting_s += dt;
            if !self.was_body {
                c.body_collisions += 1;
            }
        } else {
            self.resting_s = 0.0;
        }
        if s.link_contact && !self.was_link {
            c.link_collisions += 1;
        }
        self.was_body = s.body_contact;
        self.was_link = s.link_contact;
        if s.tilt_rad() > FALL_TILT_RAD {
            self.fall = Some(Fall::Tipped);
        } else if self.resting_s >= RESTING_S {
            self.fall = Some(Fall::Resting);
        }
    }

    /// The robot after the last step.
    pub fn state(&self) -> &RobotState {
        &self.state
    }

    /// How it fell, if it did.
    pub fn fall(&self) -> Option<Fall> {
        self.fall
    }

    /// True when the plan is walked and every foot is down.
    pub fn idle(&self) -> bool {
        self.controller.idle()
    }

    /// The gait controller's totals.
    pub fn gait_stats(&self) -> GaitStats {
        self.controller.stats()
    }

    /// The gait controller.
    pub fn controller(&self) -> &GaitController {
        &self.controller
    }

    /// The contacts met so far.
    pub fn contact_stats(&self) -> ContactStats {
        self.contacts
    }

    /// The robot's build.
    pub fn spec(&self) -> &RobotSpec {
        self.world.spec()
    }

    /// The gait's parameters.
    pub fn gait_params(&self) -> &GaitParams {
        &self.gait
    }
}
