//! Fuzzes CDR decoding of `sensor_msgs/PointCloud2`, an input of the
//! Navigator: any bytes decode to a message or an error, never a panic; a
//! decoded message re-encodes, decodes again, and re-encodes to the same
//! bytes (the first decode may have read big-endian or odd padding).

#![no_main]

use libfuzzer_sys::fuzz_target;

type Msg = hexnav::msgs::sensor_msgs::PointCloud2;

fuzz_target!(|data: &[u8]| {
    let Ok(msg) = hexnav::msgs::decode::<Msg>(data) else {
        return;
    };
    let again = hexnav::msgs::encode(&msg);
    let back = hexnav::msgs::decode::<Msg>(&again).expect("re-encoded message decodes");
    assert_eq!(hexnav::msgs::encode(&back), again, "encoding is stable");
    // A decoded cloud goes on to the point decoder, as the Navigator does.
    if let Ok(decoder) = hexnav::msgs::pointcloud::CloudLayout::of(&msg).decoder() {
        let stats = decoder.for_each_point(|p| assert!(p.iter().all(|v| v.is_finite())));
        assert!(stats.points + stats.non_finite <= decoder.len());
    }
});
