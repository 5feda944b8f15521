//! The hexapod's build: a box body and six legs of three revolute joints
//! (coxa about the body's z, femur and tibia about the leg's horizontal
//! axis), their sizes, masses, motors and joint limits, and the legs'
//! kinematics (forward and inverse).
//!
//! # Frames and angles
//! The body frame is `base_link`: its origin the body box's centre, x
//! forward, y left, z up. A leg's frame sits at its mount on the body's
//! side, rotated by the leg's yaw so that x points outward; `y` is its left
//! and z up. The coxa angle `gamma` turns the leg about z (counter-clockwise
//! positive); the femur angle `theta1` pitches the femur about the leg's y,
//! positive **down**, from horizontal; the tibia angle `theta2` pitches the
//! tibia relative to the femur, positive down (the knee bends up and out, as
//! an insect's). The foot is a ball at the tibia's end; positions are of its
//! centre.
//!
//! # Size
//! The default build is sized for the paper's three triangle gaits: the
//! body stands 0.35 m over flat ground with its underside at 0.31 m, and a
//! foot reaches from 0.33 m below the femur joint (standing) to above it
//! (a 0.3 m step height), its feet's centres 0.81 m apart lengthwise and
//! 0.84 m across,
//! 10.2 kg in all. Legs are numbered front-left, middle-left, rear-left,
//! front-right, middle-right, rear-right; tripod A is legs 0, 2, 4 and
//! tripod B legs 1, 3, 5.

use serde::{Deserialize, Serialize};

use crate::PhysicsError;

/// Legs of the robot.
pub const LEGS: usize = 6;

/// The legs of each tripod.
pub const TRIPODS: [[usize; 3]; 2] = [[0, 2, 4], [1, 3, 5]];

/// Leg names, in order (URDF joint and link names start with them).
pub const LEG_NAMES: [&str; LEGS] = ["fl", "ml", "rl", "fr", "mr", "rr"];

/// Joint names of one leg, after the leg's name.
pub const JOINT_NAMES: [&str; 3] = ["coxa", "femur", "tibia"];

/// The robot's build.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotSpec {
    /// Body box size (length x, width y, height z) [m].
    pub body_size_m: [f64; 3],
    /// Body mass [kg].
    pub body_mass_kg: f64,
    /// Front and rear leg mounts' distance ahead of / behind the centre [m].
    pub mount_x_m: f64,
    /// Leg mounts' distance left / right of the centre [m].
    pub mount_y_m: f64,
    /// Yaw of the front legs outward from the body's y axis [rad] (rear
    /// legs the mirror; middle legs point straight out).
    pub corner_leg_splay_rad: f64,
    /// Coxa, femur, tibia lengths (joint to joint; the tibia to the foot's
    /// centre) [m].
    pub link_lengths_m: [f64; 3],
    /// Coxa, femur, tibia masses [kg].
    pub link_masses_kg: [f64; 3],
    /// Link capsule radii [m].
    pub link_radii_m: [f64; 3],
    /// Foot ball radius [m].
    pub foot_radius_m: f64,
    /// Foot mass [kg].
    pub foot_mass_kg: f64,
    /// Foot friction coefficient.
    pub foot_friction: f64,
    /// Standing foot: horizontal distance out from the femur joint [m].
    pub stance_reach_m: f64,
    /// Standing foot: depth below the femur joint [m].
    pub stance_depth_m: f64,
    /// Motor stiffness [N m / rad].
    pub motor_stiffness: f64,
    /// Motor damping [N m s / rad].
    pub motor_damping: f64,
    /// Motor torque limit [N m].
    pub motor_max_torque_nm: f64,
    /// Joint speed limit the controller keeps to [rad/s].
    pub joint_max_speed_rad_s: f64,
    /// Joint limits `[min, max]` of coxa, femur, tibia angles [rad].
    pub joint_limits_rad: [[f64; 2]; 3],
}

impl Default for RobotSpec {
    fn default() -> Self {
        Self {
            body_size_m: [0.44, 0.26, 0.08],
            body_mass_kg: 6.0,
            mount_x_m: 0.2,
            mount_y_m: 0.13,
            corner_leg_splay_rad: std::f64::consts::FRAC_PI_4,
            link_lengths_m: [0.05, 0.28, 0.38],
            link_masses_kg: [0.15, 0.3, 0.22],
            link_radii_m: [0.02, 0.018, 0.014],
            foot_radius_m: 0.02,
            foot_mass_kg: 0.03,
            foot_friction: 0.9,
            stance_reach_m: 0.24,
            stance_depth_m: 0.33,
            motor_stiffness: 1000.0,
            motor_damping: 25.0,
            motor_max_torque_nm: 50.0,
            joint_max_speed_rad_s: 8.0,
            joint_limits_rad: [[-0.9, 0.9], [-1.9, 1.3], [0.2, 2.9]],
        }
    }
}

impl RobotSpec {
    /// A reason if the build is unusable.
    pub fn validate(&self) -> Result<(), PhysicsError> {
        let positive = self
            .body_size_m
            .iter()
            .chain(&self.link_lengths_m)
            .chain(&self.link_masses_kg)
            .chain(&self.link_radii_m)
            .chain(&[
                self.body_mass_kg,
                self.foot_radius_m,
                self.foot_mass_kg,
                self.stance_reach_m,
                self.stance_depth_m,
                self.motor_stiffness,
                self.motor_max_torque_nm,
                self.joint_max_speed_rad_s,
            ])
            .all(|v| v.is_finite() && *v > 0.0);
        let nonneg = [
            self.mount_x_m,
            self.mount_y_m,
            self.corner_leg_splay_rad,
            self.foot_friction,
            self.motor_damping,
        ]
        .iter()
        .all(|v| v.is_finite() && *v >= 0.0);
        if !(positive && nonneg) {
            return Err(PhysicsError::Param(
                "robot: sizes, masses, motor gains and limits must be finite and > 0".into(),
            ));
        }
        if self
            .joint_limits_rad
            .iter()
            .any(|[lo, hi]| lo >= hi || lo.is_nan() || hi.is_nan())
        {
            return Err(PhysicsError::Param(
                "robot: each joint limit needs min < max".into(),
            ));
        }
        let stance = self.leg_ik(0, self.nominal_foot(0));
        if stance.is_none() {
            return Err(PhysicsError::Param(
                "robot: the standing foot is out of the leg's reach".into(),
            ));
        }
        Ok(())
    }

    /// Leg `leg`'s mount `(x, y)` in the body frame and its yaw (outward).
    pub fn mount(&self, leg: usize) -> ([f64; 2], f64) {
        use std::f64::consts::FRAC_PI_2;
        let side = if leg < 3 { 1.0 } else { -1.0 };
        let (x, yaw) = match leg % 3 {
            0 => (self.mount_x_m, FRAC_PI_2 - self.corner_leg_splay_rad),
            1 => (0.0, FRAC_PI_2),
            _ => (-self.mount_x_m, FRAC_PI_2 + self.corner_leg_splay_rad),
        };
        ([x, side * self.mount_y_m], side * yaw)
    }

    /// The standing foot of leg `leg` in the body frame.
    pub fn nominal_foot(&self, leg: usize) -> [f64; 3] {
        let ([mx, my], yaw) = self.mount(leg);
        let out = self.link_lengths_m[0] + self.stance_reach_m;
        [
            mx + out * yaw.cos(),
            my + out * yaw.sin(),
            -self.stance_depth_m,
        ]
    }

    /// Height of the body's centre over flat ground when standing [m].
    pub fn standing_height(&self) -> f64 {
        self.stance_depth_m + self.foot_radius_m
    }

    /// Joint angles `[gamma, theta1, theta2]` that put leg `leg`'s foot at
    /// `foot` (body frame), knee up; `None` if the point is out of reach.
    /// Angles are not clamped to the joint limits.
    pub fn leg_ik(&self, leg: usize, foot: [f64; 3]) -> Option<[f64; 3]> {
        let ([mx, my], yaw) = self.mount(leg);
        let (dx, dy) = (foot[0] - mx, foot[1] - my);
        let (s, c) = yaw.sin_cos();
        let (px, py) = (c * dx + s * dy, -s * dx + c * dy);
        let gamma = py.atan2(px);
        let rho = px.hypot(py) - self.link_lengths_m[0];
        let depth = -foot[2];
        let [_, f, t] = self.link_lengths_m;
        let d2 = rho * rho + depth * depth;
        let cos2 = (d2 - f * f - t * t) / (2.0 * f * t);
        if !(-1.0..=1.0).contains(&cos2) {
            return None;
        }
        let theta2 = cos2.acos();
        let theta1 = depth.atan2(rho) - (t * theta2.sin()).atan2(f + t * theta2.cos());
        Some([gamma, theta1, theta2])
    }

    /// Like [`leg_ik`](Self::leg_ik), but a point out of reach is moved
    /// along the line from the femur joint to the nearest point within
    /// reach (1 mm inside it).
    pub fn leg_ik_clamped(&self, leg: usize, foot: [f64; 3]) -> [f64; 3] {
        let ([mx, my], yaw) = self.mount(leg);
        let (dx, dy) = (foot[0] - mx, foot[1] - my);
        let (s, c) = yaw.sin_cos();
        let (px, py) = (c * dx + s * dy, -s * dx + c * dy);
        let gamma = py.atan2(px);
        let [coxa, f, t] = self.link_lengths_m;
        let (rho, depth) = (px.hypot(py) - coxa, -foot[2]);
        let r = rho.hypot(depth);
        let (lo, hi) = ((f - t).abs() + 1e-3, f + t - 1e-3);
        let k = if r > 0.0 { r.clamp(lo, hi) / r } else { 1.0 };
        let (rho, depth) = if r > 0.0 {
            (rho * k, depth * k)
        } else {
            (lo, 0.0)
        };
        let cos2 = ((rho * rho + depth * depth - f * f - t * t) / (2.0 * f * t)).clamp(-1.0, 1.0);
        let theta2 = cos2.acos();
        let theta1 = depth.atan2(rho) - (t * theta2.sin()).atan2(f + t * theta2.cos());
        [gamma, theta1, theta2]
    }

    /// Where leg `leg`'s foot is (body frame) at joint angles `q`.
    pub fn leg_fk(&self, leg: usize, q: [f64; 3]) -> [f64; 3] {
        let ([mx, my], yaw) = self.mount(leg);
        let [coxa, f, t] = self.link_lengths_m;
        let rho = coxa + f * q[1].cos() + t * (q[1] + q[2]).cos();
        let z = -(f * q[1].sin() + t * (q[1] + q[2]).sin());
        let a = yaw + q[0];
        [mx + rho * a.cos(), my + rho * a.sin(), z]
    }

    /// Total mass [kg].
    pub fn mass(&self) -> f64 {
        self.body_mass_kg
            + LEGS as f64 * (self.link_masses_kg.iter().sum::<f64>() + self.foot_mass_kg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ik_inverts_fk_over_the_legs_workspace() {
        let spec = RobotSpec::default();
        for leg in 0..LEGS {
            let nominal = spec.nominal_foot(leg);
            for (dx, dy, dz) in [
                (0.0, 0.0, 0.0),
                (0.1, 0.0, 0.0),
                (-0.08, 0.07, 0.1),
                (0.0, -0.05, 0.3),
                (0.05, 0.05, -0.1),
            ] {
                let p = [nominal[0] + dx, nominal[1] + dy, nominal[2] + dz];
                let q = spec.leg_ik(leg, p).expect("in reach");
                let back = spec.leg_fk(leg, q);
                for i in 0..3 {
                    assert!((back[i] - p[i]).abs() < 1e-9, "leg {leg} {p:?} -> {back:?}");
                }
            }
        }
        // Beyond the leg's length: out of reach.
        assert!(spec.leg_ik(0, [2.0, 2.0, -0.3]).is_none());
    }

    #[test]
    fn the_standing_pose_is_within_the_joint_limits_and_the_legs_mirror() {
        let spec = RobotSpec::default();
        spec.validate().unwrap();
        for leg in 0..LEGS {
            let q = spec.leg_ik(leg, spec.nominal_foot(leg)).unwrap();
            for (i, (a, [lo, hi])) in q.iter().zip(spec.joint_limits_rad).enumerate() {
                assert!(*a > lo && *a < hi, "leg {leg} joint {i}: {a}");
            }
        }
        let (l, r) = (spec.nominal_foot(0), spec.nominal_foot(3));
        assert!((l[0] - r[0]).abs() < 1e-12 && (l[1] + r[1]).abs() < 1e-12);
        // A 0.3 m step height is within reach of the standing leg.
        let mut lifted = spec.nominal_foot(1);
        lifted[2] += 0.3;
        let q = spec.leg_ik(1, lifted).unwrap();
        for (a, [lo, hi]) in q.iter().zip(spec.joint_limits_rad) {
            assert!(*a > lo && *a < hi, "{q:?}");
        }
        assert!((spec.mass() - 10.2).abs() < 0.05, "{}", spec.mass());
    }
}
