//! Fuzzes the npz readers: any bytes as an archive of arrays, and as a
//! terrain dataset. Each gives its arrays or an error, never a panic or a
//! huge allocation.

#![no_main]

use hexnav::formats::npz::read_npz;
use hexnav::formats::terrain_npz::parse_terrain_npz;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: &[u8]| {
    let _ = read_npz(input);
    if let Ok(set) = parse_terrain_npz(input) {
        assert_eq!(set.is_empty(), set.len() == 0);
    }
});
