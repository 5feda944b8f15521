//! Every PointCloud2 in the real third-party bags of `../shared/data`, read
//! with the bag reader, decoded from CDR and through the point-cloud decoder:
//! layouts, point counts and known coordinates (taken from the files with
//! Python `rosbags` and numpy).

use std::path::PathBuf;

use hexnav::bag::BagReader;
use hexnav::msgs::decode;
use hexnav::msgs::pointcloud::CloudLayout;
use hexnav::msgs::sensor_msgs::PointCloud2;

fn clouds(bag: &str, topic: &str) -> Vec<PointCloud2> {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(bag);
    let reader = BagReader::open(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut messages = reader.messages().unwrap();
    let out: Vec<PointCloud2> = messages
        .by_ref()
        .filter(|m| m.topic.name == topic)
        .map(|m| decode::<PointCloud2>(&m.data).unwrap())
        .collect();
    assert!(messages.damage().is_empty());
    out
}

fn points(c: &PointCloud2) -> Vec<[f32; 3]> {
    let decoded = CloudLayout::of(c).to_vec().unwrap();
    assert_eq!(decoded.stats.non_finite, 0);
    decoded.points
}

fn field_names(c: &PointCloud2) -> Vec<(&str, u32, u8)> {
    c.fields
        .iter()
        .map(|f| (f.name.as_str(), f.offset, f.datatype))
        .collect()
}

#[test]
fn velodyne_frame_in_the_rosbags_bag() {
    let c = clouds("derived_realclouds_rosbags_mcap", "/velodyne_points");
    assert_eq!(c.len(), 1);
    let c = &c[0];
    assert_eq!(c.header.frame_id, "velodyne");
    assert_eq!(
        (c.header.stamp.sec, c.header.stamp.nanosec),
        (1_673_400_472, 188_016_708)
    );
    assert_eq!(
        (c.width, c.height, c.point_step, c.row_step),
        (14_831, 1, 32, 474_592)
    );
    assert_eq!(
        field_names(c),
        [
            ("x", 0, 7),
            ("y", 4, 7),
            ("z", 8, 7),
            ("intensity", 12, 2),
            ("return_type", 13, 2),
            ("channel", 14, 4),
            ("azimuth", 16, 7),
            ("elevation", 20, 7),
            ("distance", 24, 7),
            ("time_stamp", 28, 6)
        ]
    );
    let p = points(c);
    assert_eq!(p.len(), 14_831);
    assert_eq!(p[7415], [-4.5684576, -0.28902367, 1.0568202]);
}

#[test]
fn map_cloud_in_the_rosbags_bag() {
    let c = clouds("derived_realclouds_rosbags_mcap", "/map_cloud");
    assert_eq!(c.len(), 1);
    assert_eq!(c[0].header.frame_id, "map");
    let p = points(&c[0]);
    assert_eq!(p.len(), 101_080);
    let (lo, hi) = p
        .iter()
        .fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), q| {
            (
                std::array::from_fn(|i| lo[i].min(q[i])),
                std::array::from_fn(|i| hi[i].max(q[i])),
            )
        });
    // About 29 m x 29 m, heights -1.75 .. 2.45 m (the data README).
    assert!(
        (hi[0] - lo[0] - 29.0).abs() < 1.5 && (hi[1] - lo[1] - 29.0).abs() < 1.5,
        "{lo:?} {hi:?}"
    );
    assert!(
        (lo[2] + 1.75).abs() < 0.05 && (hi[2] - 2.45).abs() < 0.05,
        "{lo:?} {hi:?}"
    );
}

#[test]
fn sick_laser_scan_cloud() {
    let c = clouds("sick_rms_lms_converted_ros2_mcap", "/cloud");
    assert_eq!(c.len(), 89);
    let mut total = 0;
    let mut origin = 0;
    for m in &c {
        assert_eq!(m.header.frame_id, "cloud");
        let p = points(m);
        assert_eq!(p.len(), 541);
        assert!(p.iter().all(|q| q[2] == 0.0), "a 2-D scan");
        origin += p.iter().filter(|q| **q == [0.0, 0.0, 0.0]).count();
        total += p.len();
    }
    assert_eq!(total, 48_149);
    assert_eq!(origin, 2_345);
    let p = points(&c[0]);
    assert_eq!(p[0], [-0.02969833, -0.029698642, 0.0]);
    assert_eq!(p[270], [1.337, -2.1392163e-06, 0.0]);
    assert_eq!(p[540], [-0.021920128, 0.021920493, 0.0]);
}

#[test]
fn sick_radar_clouds() {
    let raw = clouds("sick_rms_lms_converted_ros2_mcap", "/cloud_radar_rawtarget");
    assert_eq!(raw.len(), 139);
    assert_eq!(raw[0].point_step, 20);
    let counts: Vec<usize> = raw.iter().map(|m| points(m).len()).collect();
    assert_eq!(counts.iter().sum::<usize>(), 1_077);
    assert_eq!(counts.iter().filter(|&&n| n == 8).count(), 104);
    assert_eq!(counts.iter().filter(|&&n| n == 7).count(), 35);
    assert_eq!(points(&raw[0])[0], [1.0, 0.0, 0.0]);

    let track = clouds("sick_rms_lms_converted_ros2_mcap", "/cloud_radar_track");
    assert_eq!(track.len(), 108);
    assert_eq!(track[0].point_step, 32);
    assert!(track.iter().all(|m| points(m).len() == 6));
    assert_eq!(
        points(&track[0])[0],
        [f32::from_le_bytes([0x88, 0x16, 0x99, 0x40]), 0.0, 0.0]
    );
}
