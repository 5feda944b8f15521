//! Fuzzes the PCD reader on whole files (the seed corpus holds ASCII, binary
//! and binary_compressed files), then decodes whatever it accepts.

#![no_main]

use hexnav::formats::pcd::parse_pcd;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: &[u8]| {
    let Ok(pcd) = parse_pcd(input) else {
        return;
    };
    assert_eq!(pcd.data.len(), pcd.len() * pcd.point_step as usize);
    if let Ok(decoded) = pcd.layout().to_vec() {
        assert_eq!(decoded.stats.points + decoded.stats.non_finite, pcd.len());
    }
});
