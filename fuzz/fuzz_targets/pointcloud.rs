//! Fuzzes the PointCloud2 decoder: the input bytes choose a layout (fields,
//! steps, sizes, byte order) and the rest is the point data.
//!
//! Oracles beyond "no panic": a decoder's counts add up to its length, every
//! delivered point is finite, and the specialised loop (`for_each_point`)
//! agrees with the generic per-channel loop that
//! `for_each_point_with_intensity` runs.

#![no_main]

use hexnav::msgs::pointcloud::{CloudLayout, FieldDesc};
use libfuzzer_sys::arbitrary::{Result, Unstructured};
use libfuzzer_sys::fuzz_target;

const NAMES: [&str; 6] = ["x", "y", "z", "intensity", "rgb", "X"];

/// A small value most of the time, any u32 sometimes.
fn size(u: &mut Unstructured, small: u32) -> Result<u32> {
    Ok(if u.ratio(7, 8)? {
        u.int_in_range(0..=small)?
    } else {
        u.arbitrary()?
    })
}

fn field(u: &mut Unstructured) -> Result<FieldDesc> {
    let name = NAMES[usize::from(u.int_in_range(0u8..=5)?)];
    let offset = size(u, 40)?;
    let datatype = if u.ratio(7, 8)? {
        u.int_in_range(1..=8)?
    } else {
        u.arbitrary()?
    };
    let count = if u.ratio(7, 8)? { 1 } else { size(u, 3)? };
    Ok(FieldDesc::new(name, offset, datatype, count))
}

fuzz_target!(|input: &[u8]| {
    let mut u = Unstructured::new(input);
    let Ok(layout) = (|| -> Result<_> {
        let n = u.int_in_range(0..=8)?;
        let fields = (0..n).map(|_| field(&mut u)).collect::<Result<Vec<_>>>()?;
        Ok((
            fields,
            size(&mut u, 64)?,
            size(&mut u, 8)?,
            size(&mut u, 48)?,
            size(&mut u, 1024)?,
            u.arbitrary::<bool>()?,
        ))
    })() else {
        return;
    };
    let (fields, width, height, point_step, row_step, is_bigendian) = layout;
    let data = u.take_rest();
    let layout = CloudLayout {
        width,
        height,
        fields: &fields,
        is_bigendian,
        point_step,
        row_step,
        data,
    };
    let Ok(decoder) = layout.decoder() else {
        return;
    };
    let decoded = decoder.to_vec();
    assert_eq!(
        decoded.stats.points + decoded.stats.non_finite,
        decoder.len()
    );
    assert_eq!(decoded.points.len(), decoded.stats.points);
    assert!(decoded.points.iter().flatten().all(|c| c.is_finite()));
    let mut generic = Vec::with_capacity(decoded.points.len());
    if let Ok(stats) = decoder.for_each_point_with_intensity(|p, _| generic.push(p)) {
        assert_eq!(stats, decoded.stats);
        assert_eq!(generic, decoded.points);
    }
});
