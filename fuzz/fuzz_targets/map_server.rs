//! Fuzzes the map_server loader: map YAML text, a `\0` byte, then the
//! image's bytes (PGM or PNG). Any input gives a map or an error; a map's
//! cells are as many as its width times its height.

#![no_main]

use hexnav::formats::map_server::parse_map_server;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: &[u8]| {
    let split = input.iter().position(|&b| b == 0).unwrap_or(input.len());
    let Ok(yaml) = std::str::from_utf8(&input[..split]) else {
        return;
    };
    let image = input.get(split + 1..).unwrap_or_default().to_vec();
    if let Ok(map) = parse_map_server(yaml, |_| Ok(image.clone())) {
        assert_eq!(map.cells.as_slice().len(), map.width() * map.height());
    }
});
