//! Poses and transforms: `odom_from_base` from odometry, interpolated to a
//! cloud's stamp, and a small transform tree for `base_from_lidar` from
//! `/tf_static` and `/tf`. Names follow `a_from_b`: it maps coordinates in
//! frame `b` to frame `a`.

use std::collections::{BTreeMap, VecDeque};

use crate::NavError;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

use hexnav_msgs::geometry_msgs::{Pose, Transform};

fn unit_quaternion(x: f64, y: f64, z: f64, w: f64) -> Result<UnitQuaternion<f64>, NavError> {
    if ![x, y, z, w].iter().all(|v| v.is_finite()) {
        return Err(NavError::NonFinitePose);
    }
    let q = Quaternion::new(w, x, y, z);
    if q.norm() < 1e-6 {
        return Err(NavError::ZeroQuaternion);
    }
    Ok(UnitQuaternion::from_quaternion(q))
}

/// Largest coordinate a pose or transform may have [m]: no robot's odom
/// frame spans more, and grid cell indices stay far from overflow.
pub const MAX_COORDINATE_M: f64 = 1e6;

fn translation(x: f64, y: f64, z: f64) -> Result<Translation3<f64>, NavError> {
    if ![x, y, z].iter().all(|v| v.is_finite()) {
        return Err(NavError::NonFinitePose);
    }
    if let Some(&value_m) = [x, y, z].iter().find(|v| v.abs() > MAX_COORDINATE_M) {
        return Err(NavError::PositionOutOfRange {
            value_m,
            limit_m: MAX_COORDINATE_M,
        });
    }
    Ok(Translation3::new(x, y, z))
}

/// A `geometry_msgs/Pose` as an isometry (quaternion normalised).
pub fn isometry_from_pose(pose: &Pose) -> Result<Isometry3<f64>, NavError> {
    let p = &pose.position;
    let q = &pose.orientation;
    Ok(Isometry3::from_parts(
        translation(p.x, p.y, p.z)?,
        unit_quaternion(q.x, q.y, q.z, q.w)?,
    ))
}

/// A `geometry_msgs/Transform` as an isometry (quaternion normalised).
pub fn isometry_from_transform(t: &Transform) -> Result<Isometry3<f64>, NavError> {
    let p = &t.translation;
    let q = &t.rotation;
    Ok(Isometry3::from_parts(
        translation(p.x, p.y, p.z)?,
        unit_quaternion(q.x, q.y, q.z, q.w)?,
    ))
}

/// An isometry as a `geometry_msgs/Pose`.
pub fn pose_from_isometry(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    let mut pose = Pose::default();
    pose.position.x = t.x;
    pose.position.y = t.y;
    pose.position.z = t.z;
    pose.orientation.x = q.i;
    pose.orientation.y = q.j;
    pose.orientation.z = q.k;
    pose.orientation.w = q.w;
    pose
}

/// An isometry as a `geometry_msgs/Transform`.
pub fn transform_from_isometry(iso: &Isometry3<f64>) -> Transform {
    let pose = pose_from_isometry(iso);
    let mut t = Transform::default();
    t.translation.x = pose.position.x;
    t.translation.y = pose.position.y;
    t.translation.z = pose.position.z;
    t.rotation = pose.orientation;
    t
}

/// An isometry from translation and roll/pitch/yaw.
pub fn isometry_from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}

/// Yaw (rotation about +z) of an isometry.
pub fn yaw(iso: &Isometry3<f64>) -> f64 {
    iso.rotation.euler_angles().2
}

/// Recent `odom_from_base` poses by stamp, for interpolation.
#[derive(Debug, Clone)]
pub struct PoseHistory {
    poses: VecDeque<(u64, Isometry3<f64>)>,
    keep_ns: u64,
}

impl PoseHistory {
    /// A history keeping `keep_s` seconds of poses.
    pub fn new(keep_s: f64) -> Self {
        Self {
            poses: VecDeque::new(),
            keep_ns: (keep_s.max(0.0) * 1e9) as u64,
        }
    }

    /// Adds a pose. Returns false (and keeps nothing) if `stamp_ns` is older
    /// than the newest pose held: stamps must not go backwards. An equal stamp
    /// replaces the newest pose.
    pub fn push(&mut self, stamp_ns: u64, pose: Isometry3<f64>) -> bool {
        if let Some(&(last, _)) = self.poses.back() {
            if stamp_ns < last {
                return false;
            }
            if stamp_ns == last {
                self.poses.pop_back();
            }
        }
        self.poses.push_back((stamp_ns, pose));
        while let Some(&(first, _)) = self.poses.front() {
            if stamp_ns - first > self.keep_ns && self.poses.len() > 2 {
                self.poses.pop_front();
            } else {
                break;
            }
        }
        true
    }

    /// The newest pose and its stamp.
    pub fn latest(&self) -> Option<(u64, Isometry3<f64>)> {
        self.poses.back().copied()
    }

    /// Forgets every pose.
    pub fn clear(&mut self) {
        self.poses.clear();
    }

    /// The pose at `stamp_ns`: interpolated between the two poses around it
    /// (translation linearly, rotation by slerp); a stamp up to `hold_ns`
    /// after the newest pose gets the newest pose.
    pub fn at(&self, stamp_ns: u64, hold_ns: u64) -> Result<Isometry3<f64>, NavError> {
        let (&(first, _), &(last, last_pose)) = match (self.poses.front(), self.poses.back()) {
            (Some(a), Some(b)) => (a, b),
            _ => return Err(NavError::NoOdometry),
        };
        if stamp_ns >= last {
            if stamp_ns - last <= hold_ns {
                return Ok(last_pose);
            }
            return Err(NavError::StampTooNew {
                stamp_ns,
                ahead_ms: (stamp_ns - last) as f64 / 1e6,
            });
        }
        if stamp_ns < first {
            return Err(NavError::StampTooOld {
                stamp_ns,
                oldest_ns: first,
            });
        }
        // First pose with stamp > stamp_ns; its predecessor is <= stamp_ns.
        let i = self.poses.partition_point(|&(t, _)| t <= stamp_ns);
        let (t0, p0) = self.poses[i - 1];
        let (t1, p1) = self.poses[i];
        let s = (stamp_ns - t0) as f64 / (t1 - t0) as f64;
        let translation = p0.translation.vector.lerp(&p1.translation.vector, s);
        let rotation = p0
            .rotation
            .try_slerp(&p1.rotation, s, 1e-9)
            .unwrap_or(if s < 0.5 { p0.rotation } else { p1.rotation });
        Ok(Isometry3::from_parts(
            Translation3::from(translation),
            rotation,
        ))
    }
}

/// Frame names as tf2 uses them (a leading `/` is ignored, as tf2 does).
fn frame(name: &str) -> &str {
    name.trim_start_matches('/')
}

/// The latest transform of every `(parent, child)` edge seen on `/tf` and
/// `/tf_static` (enough for fixed mounts like `base_link -> lidar`).
#[derive(Debug, Clone, Default)]
pub struct TransformTree {
    /// child -> (parent, parent_from_child, static)
    edges: BTreeMap<String, (String, Isometry3<f64>, bool)>,
}

impl TransformTree {
    /// An empty tree.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records `parent_from_child`. A dynamic transform never replaces a
    /// static one for the same child.
    pub fn insert(
        &mut self,
        parent: &str,
        child: &str,
        parent_from_child: Isometry3<f64>,
        is_static: bool,
    ) {
        let child = frame(child).to_string();
        if let Some((_, _, true)) = self.edges.get(&child) {
            if !is_static {
                return;
            }
        }
        self.edges.insert(
            child,
            (frame(parent).to_string(), parent_from_child, is_static),
        );
    }

    /// Forgets every transform from `/tf`, keeping those from `/tf_static`.
    pub fn clear_dynamic(&mut self) {
        self.edges.retain(|_, (_, _, is_static)| *is_static);
    }

    /// `target_from_source`, by walking both frames up to a common ancestor.
    pub fn lookup(&self, target: &str, source: &str) -> Option<Isometry3<f64>> {
        let (target, source) = (frame(target), frame(source));
        // root_from_frame for every ancestor of `source`.
        let chain = |start: &str| {
            let mut out = vec![(start.to_string(), Isometry3::identity())];
            let mut cur = start.to_string();
            let mut acc = Isometry3::identity();
            while let Some((parent, parent_from_child, _)) = self.edges.get(&cur) {
                if out.iter().any(|(f, _)| f == parent) || out.len() > 64 {
                    break; // a cycle in the tree
                }
                acc = parent_from_child * acc;
                out.push((parent.clone(), acc));
                cur = parent.clone();
            }
            out
        };
        let from_source = chain(source); // (ancestor, ancestor_from_source)
        let from_target = chain(target); // (ancestor, ancestor_from_target)
        for (a, a_from_target) in &from_target {
            if let Some((_, a_from_source)) = from_source.iter().find(|(f, _)| f == a) {
                return Some(a_from_target.inverse() * a_from_source);
            }
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_between_poses_and_refuses_backwards_stamps() {
        let mut h = PoseHistory::new(5.0);
        assert_eq!(h.at(0, 0), Err(NavError::NoOdometry));
        h.push(
            1_000,
            isometry_from_xyz_rpy([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        );
        h.push(
            3_000,
            isometry_from_xyz_rpy([2.0, 0.0, 0.0], [0.0, 0.0, 1.0]),
        );
        let mid = h.at(2_000, 0).unwrap();
        assert!((mid.translation.vector.x - 1.0).abs() < 1e-12);
        assert!((yaw(&mid) - 0.5).abs() < 1e-9);
        assert!(!h.push(2_000, Isometry3::identity()));
        assert!(matches!(h.at(500, 0), Err(NavError::StampTooOld { .. })));
        assert!(h.at(3_400, 500).is_ok());
        assert!(matches!(
            h.at(3_600, 500),
            Err(NavError::StampTooNew { .. })
        ));
    }

    #[test]
    fn tree_composes_chains_and_ignores_leading_slashes() {
        let mut tree = TransformTree::new();
        tree.insert(
            "base_link",
            "/mount",
            isometry_from_xyz_rpy([0.0, 0.0, 1.0], [0.0, 0.0, 0.0]),
            true,
        );
        tree.insert(
            "mount",
            "lidar",
            isometry_from_xyz_rpy([0.5, 0.0, 0.0], [0.0, 0.0, 0.0]),
            true,
        );
        let base_from_lidar = tree.lookup("base_link", "lidar").unwrap();
        let p = base_from_lidar * nalgebra::Point3::origin();
        assert!((p.x - 0.5).abs() < 1e-12 && (p.z - 1.0).abs() < 1e-12);
        let lidar_from_base = tree.lookup("lidar", "/base_link").unwrap();
        assert!(
            ((lidar_from_base * base_from_lidar)
                .translation
                .vector
                .norm())
                < 1e-12
        );
        assert!(tree.lookup("base_link", "nowhere").is_none());
        // A dynamic transform does not replace a static one.
        tree.insert("base_link", "mount", Isometry3::identity(), false);
        assert!(
            (tree
                .lookup("base_link", "mount")
                .unwrap()
                .translation
                .vector
                .z
                - 1.0)
                .abs()
                < 1e-12
        );
    }

    #[test]
    fn bad_quaternions_are_errors() {
        let mut pose = Pose::default();
        pose.orientation.w = 0.0;
        assert_eq!(isometry_from_pose(&pose), Err(NavError::ZeroQuaternion));
        pose.orientation.w = f64::NAN;
        assert_eq!(isometry_from_pose(&pose), Err(NavError::NonFinitePose));
    }

    #[test]
    fn a_position_beyond_the_sane_range_is_an_error() {
        let mut pose = Pose::default();
        pose.orientation.w = 1.0;
        pose.position.x = -1e300;
        assert_eq!(
            isometry_from_pose(&pose),
            Err(NavError::PositionOutOfRange {
                value_m: -1e300,
                limit_m: MAX_COORDINATE_M
            })
        );
        pose.position.x = 0.9e6;
        assert!(isometry_from_pose(&pose).is_ok());
    }
}
