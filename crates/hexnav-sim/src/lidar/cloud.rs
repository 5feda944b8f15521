//! The cloud: the Velodyne driver's `PointXYZIRT` fields, one point's
//! bytes, and the `PointCloud2` around them.

use nalgebra::Vector3;

use super::*;
use hexnav_msgs::std_msgs::Header;

/// Bytes per point of the cloud ([`Lidar::scan`]).
pub const POINT_STEP: u32 = 22;

/// The fields of the Velodyne `PointXYZIRT` layout.
pub fn velodyne_fields() -> Vec<PointField> {
    let field = |name: &str, offset, datatype| PointField {
        name: name.to_owned(),
        offset,
        datatype,
        count: 1,
    };
    vec![
        field("x", 0, PointField::FLOAT32),
        field("y", 4, PointField::FLOAT32),
        field("z", 8, PointField::FLOAT32),
        field("intensity", 12, PointField::FLOAT32),
        field("ring", 16, PointField::UINT16),
        field("time", 18, PointField::FLOAT32),
    ]
}

/// Appends one point's bytes to `data`: `point` \[m\] and `intensity` as
/// `FLOAT32`, `ring` as `UINT16`, `time_s` as `FLOAT32`.
#[inline]
pub(super) fn push_point(
    data: &mut Vec<u8>,
    point: &Vector3<f64>,
    intensity: f64,
    ring: usize,
    time_s: f32,
) {
    let mut bytes = [0u8; POINT_STEP as usize];
    for (i, v) in [point.x, point.y, point.z, intensity]
        .into_iter()
        .enumerate()
    {
        bytes[4 * i..4 * i + 4].copy_from_slice(&(v as f32).to_le_bytes());
    }
    // ring < MAX_BEAMS fits a u16.
    bytes[16..18].copy_from_slice(&(ring as u16).to_le_bytes());
    bytes[18..22].copy_from_slice(&time_s.to_le_bytes());
    data.extend_from_slice(&bytes);
}

/// An unordered Velodyne cloud of `data` (whole points).
pub(super) fn velodyne_cloud(stamp: Time, frame_id: &str, data: Vec<u8>) -> PointCloud2 {
    let width = u32::try_from(data.len() / POINT_STEP as usize).unwrap_or(u32::MAX);
    PointCloud2 {
        header: Header::new(stamp, frame_id),
        height: 1,
        width,
        fields: velodyne_fields(),
        is_bigendian: false,
        point_step: POINT_STEP,
        row_step: width.saturating_mul(POINT_STEP),
        data,
        is_dense: true,
    }
}
