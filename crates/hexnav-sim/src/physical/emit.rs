//! What the loop publishes each period: odometry with `/tf` and the true
//! pose, the joints with the legs' transforms and the feet's contacts, and
//! a cloud at the end of each lidar revolution.

use std::time::Instant;

use nalgebra::{Isometry3, Vector3};

use super::{sensors, PhysicalSim, PHYSICS_HZ};
use crate::closed_loop::{SimMessage, Stamped, START_NS, WORLD_FRAME};
use hexnav_msgs::builtin_interfaces::Time;

impl PhysicalSim {
    pub(super) fn odometry(&mut self, out: &mut Vec<Stamped>, truth: &Isometry3<f64>) {
        let now = self.now_ns();
        let stamp = Time::from_nanos(now);
        let (odom_frame, base) = self.frames.clone();
        let s = self.robot.state().clone();
        if let Some(&[x, y]) = self.trajectory.last() {
            self.walked_m += (s.position[0] - x).hypot(s.position[1] - y);
        }
        self.trajectory.push([s.position[0], s.position[1]]);
        let odom_truth = self.world_from_odom.inverse() * truth;
        let odom_pose = self
            .drift
            .odom_from_base(&odom_truth, &self.params, &mut self.rng);
        let odom_rot = self.world_from_odom.rotation.inverse() * truth.rotation;
        let v_odom = self.world_from_odom.rotation.inverse() * Vector3::from(s.linear_velocity);
        let odom = sensors::odometry(
            stamp,
            &odom_frame,
            &base,
            &odom_pose,
            v_odom.into(),
            &odom_rot,
        );
        self.publish(out, now, SimMessage::Odometry(Box::new(odom)));
        let tf = sensors::tf_message(stamp, &[(&odom_frame, &base, odom_pose)]);
        self.publish(out, now + 1_000, SimMessage::Tf(tf));
        let truth_msg = sensors::odometry(
            stamp,
            WORLD_FRAME,
            &base,
            truth,
            s.linear_velocity,
            &truth.rotation,
        );
        out.push(Stamped {
            log_time_ns: now + 4_000,
            message: SimMessage::GroundTruth(Box::new(truth_msg)),
        });
    }

    pub(super) fn joints(&mut self, out: &mut Vec<Stamped>) {
        let now = self.now_ns();
        let stamp = Time::from_nanos(now);
        let s = self.robot.state();
        let dt = 1.0 / self.params.joint_rate_hz;
        let js = sensors::joint_state(stamp, s, self.previous_joints.as_ref(), dt);
        self.previous_joints = Some(s.joints);
        let base = self.frames.1.clone();
        let links = sensors::leg_transforms(self.robot.spec(), s, &base);
        let refs: Vec<(&str, &str, Isometry3<f64>)> = links
            .iter()
            .map(|(p, c, t)| (p.as_str(), c.as_str(), *t))
            .collect();
        out.push(Stamped {
            log_time_ns: now + 6_000,
            message: SimMessage::JointState(Box::new(js)),
        });
        out.push(Stamped {
            log_time_ns: now + 7_000,
            message: SimMessage::Tf(sensors::tf_message(stamp, &refs)),
        });
        out.push(Stamped {
            log_time_ns: now + 8_000,
            message: SimMessage::FootContacts(sensors::foot_contacts(s)),
        });
    }

    /// The revolution that just ended, each azimuth cast from the pose the
    /// lidar had then.
    pub(super) fn scan(&mut self, out: &mut Vec<Stamped>) {
        let steps = self.sweep.len().max(1);
        let start_step = self.step + 1 - steps as u64;
        let start_ns = START_NS + (start_step as f64 * 1e9 / PHYSICS_HZ).round() as u64;
        let sweep = std::mem::take(&mut self.sweep);
        let t = self.now_ns() + 3_000;
        match self.lidar.as_mut() {
            Some(lidar) => {
                let started = Instant::now();
                let cloud = lidar.cloud(&sweep, start_ns);
                self.timing.1 += started.elapsed().as_secs_f64();
                self.publish(out, t, SimMessage::Cloud(cloud));
            }
            None => self.planner.submit_sweep(self.step, t, sweep, start_ns),
        }
    }
}
