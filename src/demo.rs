//! A synthetic recording for demos and replay tests: the robot standing still
//! on flat ground, a wall between it and the goal, and a 0.25 m platform in
//! the only gap, so the path must go around the wall and the high-step gait
//! is needed exactly at the platform's edges.
//!
//! The "lidar" here samples the surface on a regular lattice (no occlusion,
//! no beams): a stand-in until the simulator records real scenario bags.

use std::path::Path;

use crate::bag::{BagError, BagWriter, FinishedBag, OfferedQos, WriteOptions};
use crate::msgs::builtin_interfaces::Time;
use crate::msgs::geometry_msgs::{PoseStamped, TransformStamped};
use crate::msgs::nav_msgs::Odometry;
use crate::msgs::sensor_msgs::{PointCloud2, PointField};
use crate::msgs::std_msgs::Header;
use crate::msgs::tf2_msgs::TFMessage;
use crate::msgs::{encode, RosMessage};
use crate::nav::transforms::{isometry_from_xyz_rpy, pose_from_isometry, transform_from_isometry};

/// Height of the wall [m] (no gait climbs it).
pub const WALL_M: f64 = 1.0;
/// Height of the platform in the gap [m] (only the high-step gait climbs it).
pub const PLATFORM_M: f64 = 0.25;
/// The goal, behind the wall [m, odom].
pub const GOAL_XY: (f64, f64) = (6.0, 0.0);
/// Base height above the ground [m].
pub const BASE_HEIGHT_M: f64 = 0.15;
/// Lidar mount: base_link -> lidar translation [m].
pub const LIDAR_XYZ_M: [f64; 3] = [0.0, 0.0, 0.3];

/// The scene's surface height at `(x, y)` (odom), or `None` off the ground.
pub fn height(x: f64, y: f64) -> Option<f64> {
    if !(-2.0..=8.0).contains(&x) || !(-4.0..=4.0).contains(&y) {
        return None;
    }
    if (3.0..3.4).contains(&x) && y < 2.0 {
        return Some(WALL_M);
    }
    if (2.0..4.4).contains(&x) && y >= 2.0 {
        return Some(PLATFORM_M);
    }
    Some(0.0)
}

/// One message of the recording, with its topic and log time.
#[derive(Debug, Clone)]
pub enum DemoMessage {
    /// `/points`.
    Cloud(PointCloud2),
    /// `/odom`.
    Odometry(Box<Odometry>),
    /// `/goal_pose`.
    Goal(PoseStamped),
    /// `/tf_static`.
    TfStatic(TFMessage),
}

/// A cloud in the lidar frame with a VLP-16-like 32-byte layout
/// (x, y, z, intensity f32; ring u16; 2 bytes padding; time f32; 8 bytes
/// of padding as Velodyne drivers leave), the surface sampled every
/// `spacing_m` within 12 m of the lidar.
pub fn cloud(stamp: Time, spacing_m: f64) -> PointCloud2 {
    let lidar_z = BASE_HEIGHT_M + LIDAR_XYZ_M[2];
    let mut data = Vec::new();
    let mut n = 0u32;
    let steps = (12.0 / spacing_m) as i64;
    for iy in -steps..=steps {
        for ix in -steps..=steps {
            // Lattice points sit mid-way, never on a cell or feature edge.
            let (x, y) = ((ix as f64 + 0.5) * spacing_m, (iy as f64 + 0.5) * spacing_m);
            let Some(h) = height(x, y) else { continue };
            let (px, py, pz) = (x as f32, y as f32, (h - lidar_z) as f32);
            if px.hypot(py) > 12.0 {
                continue;
            }
            let ring = ((n % 16) as u16).to_le_bytes();
            for v in [px, py, pz, 100.0f32] {
                data.extend_from_slice(&v.to_le_bytes());
            }
            data.extend_from_slice(&ring);
            data.extend_from_slice(&[0, 0]);
            data.extend_from_slice(&0.0f32.to_le_bytes());
            data.extend_from_slice(&[0; 8]);
            n += 1;
        }
    }
    let field = |name: &str, offset, datatype| PointField {
        name: name.into(),
        offset,
        datatype,
        count: 1,
    };
    PointCloud2 {
        header: Header::new(stamp, "lidar"),
        height: 1,
        width: n,
        fields: vec![
            field("x", 0, PointField::FLOAT32),
            field("y", 4, PointField::FLOAT32),
            field("z", 8, PointField::FLOAT32),
            field("intensity", 12, PointField::FLOAT32),
            field("ring", 16, PointField::UINT16),
            field("time", 20, PointField::FLOAT32),
        ],
        is_bigendian: false,
        point_step: 32,
        row_step: 32 * n,
        data,
        is_dense: true,
    }
}

/// The recording: `/tf_static` first, odometry at 50 Hz, a cloud at 10 Hz,
/// and the goal after 0.25 s; `seconds` long. Log times start at
/// `start_ns`. Each item: `(log time [ns], topic, message)`.
pub fn recording(seconds: f64, start_ns: u64) -> Vec<(u64, &'static str, DemoMessage)> {
    recording_with(seconds, start_ns, 0.05)
}

/// [`recording`] with clouds sampled every `spacing_m`.
pub fn recording_with(
    seconds: f64,
    start_ns: u64,
    spacing_m: f64,
) -> Vec<(u64, &'static str, DemoMessage)> {
    let mut out = Vec::new();
    let base = isometry_from_xyz_rpy([0.0, 0.0, BASE_HEIGHT_M], [0.0, 0.0, 0.0]);
    let lidar = isometry_from_xyz_rpy(LIDAR_XYZ_M, [0.0, 0.0, 0.0]);
    let tf = TransformStamped {
        header: Header::new(Time::from_nanos(start_ns), "base_link"),
        child_frame_id: "lidar".into(),
        transform: transform_from_isometry(&lidar),
    };
    out.push((
        start_ns,
        "/tf_static",
        DemoMessage::TfStatic(TFMessage {
            transforms: vec![tf],
        }),
    ));
    let ticks = (seconds * 50.0).round() as u64;
    for i in 0..=ticks {
        let now = start_ns + i * 20_000_000;
        let stamp = Time::from_nanos(now);
        let mut odom = Odometry {
            header: Header::new(stamp, "odom"),
            child_frame_id: "base_link".into(),
            ..Odometry::default()
        };
        odom.pose.pose = pose_from_isometry(&base);
        out.push((now, "/odom", DemoMessage::Odometry(Box::new(odom))));
        if i % 5 == 2 {
            out.push((now, "/points", DemoMessage::Cloud(cloud(stamp, spacing_m))));
        }
        if i == 12 {
            let mut goal = PoseStamped {
                header: Header::new(stamp, "odom"),
                ..PoseStamped::default()
            };
            goal.pose.position.x = GOAL_XY.0;
            goal.pose.position.y = GOAL_XY.1;
            out.push((now, "/goal_pose", DemoMessage::Goal(goal)));
        }
    }
    out
}

/// Writes [`recording_with`] as a rosbag2 bag (folder, or bare `.mcap`):
/// `/points` (sensor-data QoS), `/odom`, `/tf_static` (latched), `/goal_pose`.
/// Returns what was written and the message count.
pub fn write_bag(
    path: &Path,
    seconds: f64,
    spacing_m: f64,
) -> Result<(FinishedBag, usize), BagError> {
    let mut writer = BagWriter::create(path, &WriteOptions::default())?;
    let points = writer.add_topic(
        "/points",
        PointCloud2::TYPE_NAME,
        &PointCloud2::schema_text(),
        &OfferedQos::sensor_data(),
    )?;
    let odom = writer.add_topic(
        "/odom",
        Odometry::TYPE_NAME,
        &Odometry::schema_text(),
        &OfferedQos::reliable(10),
    )?;
    let tf_static = writer.add_topic(
        "/tf_static",
        TFMessage::TYPE_NAME,
        &TFMessage::schema_text(),
        &OfferedQos::latched(),
    )?;
    let goal = writer.add_topic(
        "/goal_pose",
        PoseStamped::TYPE_NAME,
        &PoseStamped::schema_text(),
        &OfferedQos::reliable(1),
    )?;
    let mut count = 0;
    for (t, _, msg) in recording_with(seconds, 1_700_000_000_000_000_000, spacing_m) {
        let (topic, bytes) = match &msg {
            DemoMessage::Cloud(m) => (points, encode(m)),
            DemoMessage::Odometry(m) => (odom, encode(m.as_ref())),
            DemoMessage::TfStatic(m) => (tf_static, encode(m)),
            DemoMessage::Goal(m) => (goal, encode(m)),
        };
        writer.write(topic, t, t, &bytes)?;
        count += 1;
    }
    Ok((writer.finish()?, count))
}
