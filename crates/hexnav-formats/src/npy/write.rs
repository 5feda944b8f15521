//! Writing `.npy` version 1.0 files (what the tests and `eval
//! --policies-out` write).

use super::*;

/// Builds a version-1.0 `.npy` header (preamble included) for `descr` and `shape`,
/// padded so the data starts at a multiple of 64 bytes as NumPy does.
pub(super) fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let shape_text = match shape {
        [] => "()".to_owned(),
        [d] => format!("({d},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut dict =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_text}, }}");
    let unpadded = MAGIC.len() + 4 + dict.len() + 1;
    dict.extend(std::iter::repeat_n(' ', (64 - unpadded % 64) % 64));
    dict.push('\n');
    let mut out = Vec::with_capacity(MAGIC.len() + 4 + dict.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    // Our dicts are far below 64 KiB: a shape has at most a few dozen extents.
    out.extend_from_slice(&u16::try_from(dict.len()).unwrap_or(u16::MAX).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out
}

/// Panics with a clear message if `shape` does not describe `len` elements.
pub(super) fn check_writer_shape(shape: &[usize], len: usize) {
    assert!(
        element_count(shape) == Some(len),
        "npy writer: shape {shape:?} does not hold {len} elements"
    );
}

/// Writes an `int8` (`|i1`) array as a version-1.0 `.npy` file, C order.
///
/// # Panics
///
/// If the product of `shape` is not `data.len()` (a programming error).
pub fn write_npy_i8(shape: &[usize], data: &[i8]) -> Vec<u8> {
    check_writer_shape(shape, data.len());
    let mut out = npy_header("|i1", shape);
    out.extend(data.iter().map(|&x| x.to_le_bytes()[0]));
    out
}

/// Writes a little-endian `float32` (`<f4`) array as a version-1.0 `.npy` file, C order.
///
/// # Panics
///
/// If the product of `shape` is not `data.len()` (a programming error).
pub fn write_npy_f32(shape: &[usize], data: &[f32]) -> Vec<u8> {
    check_writer_shape(shape, data.len());
    let mut out = npy_header("<f4", shape);
    out.reserve(data.len() * 4);
    for x in data {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}
