//! NumPy `.npy` arrays: reading (through the `npyz` crate) and writing.
//!
//! Reading accepts format versions 1.0, 2.0 and 3.0, either byte order, and both
//! C and Fortran order (Fortran-order data is transposed so that
//! [`NpyArray::data`] is always C order, i.e. row-major). Before `npyz` sees a
//! header it is checked here: its length against the input, its nesting depth,
//! and its shape against overflow and against the number of data bytes, so a
//! hostile header can neither make us allocate what the input does not hold nor
//! make the decoder overflow.

use std::io::{Cursor, Read};

use npyz::{DType, NpyFile, Order, TypeChar};

use super::{one_line, FormatError};
use hexnav_core::grid::{Grid, HeightMap};

mod read;
mod write;

pub(crate) use read::*;
pub use write::*;

/// The `.npy` magic string.
const MAGIC: &[u8; 6] = b"\x93NUMPY";
/// Longest header text accepted (format 1.0 allows at most 65535 bytes; NumPy
/// itself refuses headers over 10000 bytes by default).
const MAX_HEADER_LEN: usize = 1 << 16;
/// Deepest bracket nesting accepted in a header (NumPy writes depth 2).
const MAX_HEADER_DEPTH: usize = 16;
/// Name used in errors by [`read_npy`], which has no array name.
const UNNAMED: &str = "array";

/// The elements of an array, in C (row-major) order, in their stored type.
#[derive(Debug, Clone, PartialEq)]
pub enum NpyData {
    /// `float32` (`<f4` / `>f4`).
    F32(Vec<f32>),
    /// `float64` (`<f8` / `>f8`).
    F64(Vec<f64>),
    /// `int64` (`<i8` / `>i8`).
    I64(Vec<i64>),
    /// `int32` (`<i4` / `>i4`).
    I32(Vec<i32>),
    /// `int8` (`|i1`).
    I8(Vec<i8>),
    /// `uint8` (`|u1`).
    U8(Vec<u8>),
    /// `bool` (`|b1`).
    Bool(Vec<bool>),
}

impl NpyData {
    /// Number of elements.
    pub fn len(&self) -> usize {
        match self {
            NpyData::F32(v) => v.len(),
            NpyData::F64(v) => v.len(),
            NpyData::I64(v) => v.len(),
            NpyData::I32(v) => v.len(),
            NpyData::I8(v) => v.len(),
            NpyData::U8(v) => v.len(),
            NpyData::Bool(v) => v.len(),
        }
    }

    /// True if there are no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// NumPy's name for the element type, e.g. `"float64"`.
    pub fn dtype_name(&self) -> &'static str {
        match self {
            NpyData::F32(_) => "float32",
            NpyData::F64(_) => "float64",
            NpyData::I64(_) => "int64",
            NpyData::I32(_) => "int32",
            NpyData::I8(_) => "int8",
            NpyData::U8(_) => "uint8",
            NpyData::Bool(_) => "bool",
        }
    }

    /// True for the floating-point variants.
    pub fn is_float(&self) -> bool {
        matches!(self, NpyData::F32(_) | NpyData::F64(_))
    }
}

/// A decoded `.npy` array: its shape and its elements in C order.
///
/// The product of `shape` always equals `data.len()` for arrays returned by the
/// readers here (a 0-d array has `shape == []` and one element).
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// Extent of each dimension, outermost first.
    pub shape: Vec<usize>,
    /// The elements, row-major.
    pub data: NpyData,
}

impl NpyArray {
    /// An array from its parts; `None` if the shape's element count is not `data.len()`.
    pub fn new(shape: Vec<usize>, data: NpyData) -> Option<Self> {
        (element_count(&shape) == Some(data.len())).then_some(Self { shape, data })
    }

    /// Number of dimensions.
    pub fn rank(&self) -> usize {
        self.shape.len()
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        self.data.len()
    }

    /// True if the array has no elements (some extent is 0).
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The elements converted to `f32` (`as` casts: `f64` and large integers
    /// are rounded; `bool` becomes 0 or 1).
    pub fn to_f32_vec(&self) -> Vec<f32> {
        match &self.data {
            NpyData::F32(v) => v.clone(),
            NpyData::F64(v) => v.iter().map(|&x| x as f32).collect(),
            NpyData::I64(v) => v.iter().map(|&x| x as f32).collect(),
            NpyData::I32(v) => v.iter().map(|&x| x as f32).collect(),
            NpyData::I8(v) => v.iter().map(|&x| f32::from(x)).collect(),
            NpyData::U8(v) => v.iter().map(|&x| f32::from(x)).collect(),
            NpyData::Bool(v) => v.iter().map(|&x| f32::from(u8::from(x))).collect(),
        }
    }

    /// The elements converted to `f64` (exact except for integers beyond 2^53).
    pub fn to_f64_vec(&self) -> Vec<f64> {
        match &self.data {
            NpyData::F32(v) => v.iter().map(|&x| f64::from(x)).collect(),
            NpyData::F64(v) => v.clone(),
            NpyData::I64(v) => v.iter().map(|&x| x as f64).collect(),
            NpyData::I32(v) => v.iter().map(|&x| f64::from(x)).collect(),
            NpyData::I8(v) => v.iter().map(|&x| f64::from(x)).collect(),
            NpyData::U8(v) => v.iter().map(|&x| f64::from(x)).collect(),
            NpyData::Bool(v) => v.iter().map(|&x| f64::from(u8::from(x))).collect(),
        }
    }

    /// Iterates over the elements as `f64` without copying the array (same
    /// conversions as [`NpyArray::to_f64_vec`]).
    pub fn iter_f64(&self) -> Box<dyn Iterator<Item = f64> + '_> {
        match &self.data {
            NpyData::F32(v) => Box::new(v.iter().map(|&x| f64::from(x))),
            NpyData::F64(v) => Box::new(v.iter().copied()),
            NpyData::I64(v) => Box::new(v.iter().map(|&x| x as f64)),
            NpyData::I32(v) => Box::new(v.iter().map(|&x| f64::from(x))),
            NpyData::I8(v) => Box::new(v.iter().map(|&x| f64::from(x))),
            NpyData::U8(v) => Box::new(v.iter().map(|&x| f64::from(x))),
            NpyData::Bool(v) => Box::new(v.iter().map(|&x| f64::from(u8::from(x)))),
        }
    }

    /// The multi-index (C order) of the element at linear position `i`.
    pub fn unravel(&self, mut i: usize) -> Vec<usize> {
        let mut index = vec![0; self.shape.len()];
        for (slot, &extent) in index.iter_mut().zip(&self.shape).rev() {
            if extent > 0 {
                *slot = i % extent;
                i /= extent;
            }
        }
        index
    }

    /// The elements as `i64`, for integer and bool arrays.
    ///
    /// Floating-point arrays are refused with [`FormatError::Dtype`] naming
    /// `name`, rather than silently truncated.
    pub fn to_i64_vec(&self, name: &str) -> Result<Vec<i64>, FormatError> {
        match &self.data {
            NpyData::I64(v) => Ok(v.clone()),
            NpyData::I32(v) => Ok(v.iter().map(|&x| i64::from(x)).collect()),
            NpyData::I8(v) => Ok(v.iter().map(|&x| i64::from(x)).collect()),
            NpyData::U8(v) => Ok(v.iter().map(|&x| i64::from(x)).collect()),
            NpyData::Bool(v) => Ok(v.iter().map(|&x| i64::from(x)).collect()),
            NpyData::F32(_) | NpyData::F64(_) => Err(FormatError::Dtype {
                array: name.to_owned(),
                expected: "an integer dtype".to_owned(),
                found: self.data.dtype_name().to_owned(),
            }),
        }
    }

    /// Checks that the array has exactly `rank` dimensions; the error names `name`.
    pub fn expect_rank(&self, name: &str, rank: usize) -> Result<(), FormatError> {
        if self.rank() == rank {
            Ok(())
        } else {
            Err(FormatError::Shape {
                array: name.to_owned(),
                expected: format!("{rank} dimension{}", if rank == 1 { "" } else { "s" }),
                found: self.shape.clone(),
            })
        }
    }
}

/// Turns a 2-D numeric array `(rows, cols)` into a [`HeightMap`] (values in
/// metres, converted to `f32`; NaN = no ground). Errors name the array `heights`.
///
/// Float and integer dtypes are accepted; `bool` is refused.
pub fn height_map(array: &NpyArray) -> Result<HeightMap, FormatError> {
    let values = height_values(array, "heights")?;
    let (rows, cols) = match array.shape.as_slice() {
        &[r, c] => (r, c),
        _ => {
            return Err(FormatError::Shape {
                array: "heights".to_owned(),
                expected: "2 dimensions (rows, cols)".to_owned(),
                found: array.shape.clone(),
            })
        }
    };
    Grid::from_vec(rows, cols, values).ok_or_else(|| FormatError::Shape {
        array: "heights".to_owned(),
        expected: format!("{} elements for {rows} x {cols}", rows.saturating_mul(cols)),
        found: array.shape.clone(),
    })
}

/// The elements of a height array as `f32`, refusing `bool` arrays.
pub(crate) fn height_values(array: &NpyArray, name: &str) -> Result<Vec<f32>, FormatError> {
    if matches!(array.data, NpyData::Bool(_)) {
        return Err(FormatError::Dtype {
            array: name.to_owned(),
            expected: "numeric heights in metres (float32 or float64, NaN = no ground)".to_owned(),
            found: array.data.dtype_name().to_owned(),
        });
    }
    Ok(array.to_f32_vec())
}

/// Reads a whole `.npy` file held in `bytes`. Errors call the array `"array"`;
/// use [`read_npy_named`] to give it a name.
pub fn read_npy(bytes: &[u8]) -> Result<NpyArray, FormatError> {
    read_npy_named(UNNAMED, bytes)
}

/// Reads a whole `.npy` file held in `bytes`; errors name the array `name`.
///
/// The file must hold exactly the data its header describes: trailing bytes are
/// reported as [`FormatError::DataLength`] just like missing ones.
pub fn read_npy_named(name: &str, bytes: &[u8]) -> Result<NpyArray, FormatError> {
    read_npy_from(name, bytes, Some(bytes.len() as u64))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A hand-made `.npy` file: `header_dict` padded NumPy-style, then `data`.
    pub(crate) fn npy_bytes(header_dict: &str, data: &[u8]) -> Vec<u8> {
        let mut dict = header_dict.to_owned();
        let unpadded = 10 + dict.len() + 1;
        dict.extend(std::iter::repeat_n(' ', (64 - unpadded % 64) % 64));
        dict.push('\n');
        let mut out = b"\x93NUMPY\x01\x00".to_vec();
        out.extend_from_slice(&(dict.len() as u16).to_le_bytes());
        out.extend_from_slice(dict.as_bytes());
        out.extend_from_slice(data);
        out
    }

    /// A little-endian float64 `.npy` file of `shape`.
    pub(crate) fn npy_f64(shape: &[usize], data: &[f64]) -> Vec<u8> {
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
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        npy_bytes(
            &format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape_text}, }}"),
            &bytes,
        )
    }

    /// A little-endian int64 `.npy` file of `shape`.
    pub(crate) fn npy_i64(shape: &[usize], data: &[i64]) -> Vec<u8> {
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
        let bytes: Vec<u8> = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        npy_bytes(
            &format!("{{'descr': '<i8', 'fortran_order': False, 'shape': {shape_text}, }}"),
            &bytes,
        )
    }

    #[test]
    fn f32_roundtrip_and_alignment() {
        let data = [1.0f32, -2.5, f32::NAN, 4.0, 5.0, 6.0];
        let bytes = write_npy_f32(&[2, 3], &data);
        // Data starts on a 64-byte boundary, header ends with a newline.
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + header_len) % 64, 0);
        assert_eq!(bytes[10 + header_len - 1], b'\n');
        assert!(std::str::from_utf8(&bytes[10..10 + header_len])
            .unwrap()
            .starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }"));
        let a = read_npy(&bytes).unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        let NpyData::F32(v) = &a.data else {
            panic!("expected f32, got {:?}", a.data)
        };
        assert_eq!(v[0], 1.0);
        assert_eq!(v[1], -2.5);
        assert!(v[2].is_nan());
        assert_eq!(a.to_f32_vec()[5], 6.0);
        assert!(a.expect_rank("x", 2).is_ok());
    }

    #[test]
    fn i8_roundtrip_scalar_and_1d() {
        let a = read_npy(&write_npy_i8(&[4], &[-1, 0, 100, 127])).unwrap();
        assert_eq!(a.shape, vec![4]);
        assert_eq!(a.data, NpyData::I8(vec![-1, 0, 100, 127]));
        assert_eq!(a.to_i64_vec("a").unwrap(), vec![-1, 0, 100, 127]);
        let s = read_npy(&write_npy_i8(&[], &[7])).unwrap();
        assert_eq!(s.shape, Vec::<usize>::new());
        assert_eq!(s.len(), 1);
        let e = read_npy(&write_npy_i8(&[0, 3], &[])).unwrap();
        assert_eq!(e.shape, vec![0, 3]);
        assert!(e.is_empty());
    }

    #[test]
    #[should_panic(expected = "does not hold")]
    fn writer_rejects_wrong_length() {
        write_npy_f32(&[2, 2], &[1.0]);
    }

    #[test]
    fn big_endian_and_other_dtypes() {
        let be: Vec<u8> = [1.5f64, -3.0]
            .iter()
            .flat_map(|x| x.to_be_bytes())
            .collect();
        let a = read_npy(&npy_bytes(
            "{'descr': '>f8', 'fortran_order': False, 'shape': (2,), }",
            &be,
        ))
        .unwrap();
        assert_eq!(a.data, NpyData::F64(vec![1.5, -3.0]));

        let be: Vec<u8> = [7i32, -9].iter().flat_map(|x| x.to_be_bytes()).collect();
        let a = read_npy(&npy_bytes(
            "{'descr': '>i4', 'fortran_order': False, 'shape': (2,), }",
            &be,
        ))
        .unwrap();
        assert_eq!(a.data, NpyData::I32(vec![7, -9]));
        assert_eq!(a.to_f32_vec(), vec![7.0, -9.0]);

        let a = read_npy(&npy_bytes(
            "{'descr': '|b1', 'fortran_order': False, 'shape': (3,), }",
            &[1, 0, 1],
        ))
        .unwrap();
        assert_eq!(a.data, NpyData::Bool(vec![true, false, true]));
        assert_eq!(a.to_i64_vec("b").unwrap(), vec![1, 0, 1]);

        let a = read_npy(&npy_bytes(
            "{'descr': '|u1', 'fortran_order': False, 'shape': (2,), }",
            &[255, 3],
        ))
        .unwrap();
        assert_eq!(a.data, NpyData::U8(vec![255, 3]));

        let a = read_npy(&npy_i64(&[1, 2], &[-5, 1 << 40])).unwrap();
        assert_eq!(a.data, NpyData::I64(vec![-5, 1 << 40]));
        assert_eq!(a.to_f64_vec(), vec![-5.0, (1u64 << 40) as f64]);
    }

    #[test]
    fn version_2_header() {
        let mut bytes = write_npy_f32(&[2], &[1.0, 2.0]);
        // Re-wrap the same header text as a version 2.0 file (u32 length).
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        let rest = bytes.split_off(10);
        let mut v2 = b"\x93NUMPY\x02\x00".to_vec();
        v2.extend_from_slice(&(header_len as u32).to_le_bytes());
        v2.extend_from_slice(&rest);
        let a = read_npy(&v2).unwrap();
        assert_eq!(a.data, NpyData::F32(vec![1.0, 2.0]));
    }

    #[test]
    fn fortran_order_is_transposed() {
        // The 2x3 C array [[0,1,2],[3,4,5]] stored column-major.
        let f: Vec<u8> = [0i64, 3, 1, 4, 2, 5]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let a = read_npy(&npy_bytes(
            "{'descr': '<i8', 'fortran_order': True, 'shape': (2, 3), }",
            &f,
        ))
        .unwrap();
        assert_eq!(a.shape, vec![2, 3]);
        assert_eq!(a.data, NpyData::I64(vec![0, 1, 2, 3, 4, 5]));
        // 3-d: element (i, j, k) of a (2, 3, 4) array is stored at i + 2j + 6k.
        let c: Vec<i64> = (0..24).collect();
        let mut fort = vec![0i64; 24];
        for i in 0..2 {
            for j in 0..3 {
                for k in 0..4 {
                    fort[i + 2 * j + 6 * k] = c[i * 12 + j * 4 + k];
                }
            }
        }
        assert_eq!(fortran_to_c(&[2, 3, 4], fort), c);
    }

    #[test]
    fn accessor_errors() {
        let a = read_npy(&write_npy_f32(&[5, 8], &[0.0; 40])).unwrap();
        assert_eq!(
            a.expect_rank("arr_0", 3).unwrap_err().to_string(),
            "arr_0: expected 3 dimensions, found shape [5, 8]"
        );
        assert!(matches!(
            a.to_i64_vec("goals"),
            Err(FormatError::Dtype { ref array, ref found, .. }) if array == "goals" && found == "float32"
        ));
        assert_eq!(a.unravel(0), vec![0, 0]);
        assert_eq!(a.unravel(13), vec![1, 5]);
        assert_eq!(a.iter_f64().count(), 40);
        assert!(NpyArray::new(vec![2, 2], NpyData::U8(vec![1, 2, 3])).is_none());
        assert!(NpyArray::new(vec![3], NpyData::U8(vec![1, 2, 3])).is_some());
    }

    #[test]
    fn height_map_from_2d_arrays() {
        let a = read_npy(&write_npy_f32(
            &[2, 3],
            &[0.0, 0.1, f32::NAN, 0.3, 0.4, 0.5],
        ))
        .unwrap();
        let h = height_map(&a).unwrap();
        assert_eq!((h.rows(), h.cols()), (2, 3));
        assert!(h.as_slice()[2].is_nan());
        assert_eq!(h.as_slice()[4], 0.4);
        let ints = read_npy(&npy_i64(&[1, 2], &[3, 4])).unwrap();
        assert_eq!(height_map(&ints).unwrap().as_slice(), &[3.0, 4.0]);
        let cube = read_npy(&write_npy_f32(&[1, 2, 2], &[0.0; 4])).unwrap();
        assert_eq!(
            height_map(&cube).unwrap_err().to_string(),
            "heights: expected 2 dimensions (rows, cols), found shape [1, 2, 2]"
        );
        let b = read_npy(&npy_bytes(
            "{'descr': '|b1', 'fortran_order': False, 'shape': (1, 1), }",
            &[1],
        ))
        .unwrap();
        assert!(matches!(height_map(&b), Err(FormatError::Dtype { .. })));
    }

    #[test]
    fn malformed_headers() {
        let good = write_npy_f32(&[2], &[1.0, 2.0]);
        let header = |bytes: &[u8]| match read_npy_named("x", bytes) {
            Err(FormatError::NpyHeader { array, reason }) => {
                assert_eq!(array, "x");
                reason
            }
            other => panic!("expected NpyHeader error, got {other:?}"),
        };
        assert!(header(b"").contains("expected at least 10 bytes"));
        assert!(header(b"\x93NUMPY").contains("found 6"));
        assert!(header(b"PK\x03\x04abcdefgh").contains("expected magic"));
        let mut v9 = good.clone();
        v9[6] = 9;
        assert!(header(&v9).contains("found 9.0"));
        // Header length beyond the file.
        let mut long = good.clone();
        long[8] = 0xff;
        long[9] = 0xff;
        assert!(header(&long).contains("runs past the end"));
        // Version 2 with a 4 GB header length must not allocate it.
        let mut huge = b"\x93NUMPY\x02\x00".to_vec();
        huge.extend_from_slice(&u32::MAX.to_le_bytes());
        assert!(header(&huge).contains("at most 65536"));
        // Truncated header when reading from a stream of unknown length.
        let e = read_npy_from("x", &good[..40], None).unwrap_err();
        assert!(e.to_string().contains("header bytes"), "{e}");
        // Not a dict / no shape / bad shape / garbage.
        assert!(header(&npy_bytes("[1, 2]", &[])).contains("'shape'"));
        assert!(
            header(&npy_bytes("{'descr': '<f4', 'fortran_order': False}", &[]))
                .contains("'shape' key")
        );
        assert!(header(&npy_bytes(
            "{'descr': '<f4', 'fortran_order': False, 'shape': (2, -1), }",
            &[]
        ))
        .contains("non-negative integer"));
        assert!(header(&npy_bytes(
            "{'descr': '<f4', 'fortran_order': False, 'shape': 5}",
            &[]
        ))
        .contains("tuple"));
        assert!(header(&npy_bytes("{'descr': '<f4", &[])).contains("closing quote"));
        assert!(header(&npy_bytes(
            &format!(
                "{{'a': {}1{}, 'shape': (1,)}}",
                "(".repeat(40),
                ")".repeat(40)
            ),
            &[]
        ))
        .contains("nested"));
        // npyz's own parse errors come through as NpyHeader too.
        assert!(!header(&npy_bytes(
            "{'descr': '<f4', 'fortran_order': 3, 'shape': (1,), }",
            &[0; 4]
        ))
        .is_empty());
        // A 'shape' inside a string is not the key.
        assert!(header(&npy_bytes("{'descr': \"'shape': (1,)\"}", &[])).contains("'shape' key"));
    }

    #[test]
    fn overflowing_shape_is_refused() {
        let e = read_npy(&npy_bytes(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (4294967296, 4294967296), }",
            &[],
        ))
        .unwrap_err();
        assert!(matches!(e, FormatError::TooLarge { .. }), "{e:?}");
        let e = read_npy(&npy_bytes(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999999999999999,), }",
            &[],
        ))
        .unwrap_err();
        assert!(matches!(e, FormatError::NpyHeader { .. }), "{e:?}");
        // Element count fits, byte count does not.
        let e = read_npy(&npy_bytes(
            "{'descr': '<f8', 'fortran_order': False, 'shape': (4611686018427387904,), }",
            &[],
        ))
        .unwrap_err();
        assert!(matches!(e, FormatError::TooLarge { .. }), "{e:?}");
    }

    #[test]
    fn wrong_data_length_and_dtypes() {
        let mut short = write_npy_f32(&[2, 3], &[0.0; 6]);
        short.truncate(short.len() - 1);
        assert_eq!(
            read_npy_named("arr_0", &short).unwrap_err(),
            FormatError::DataLength {
                array: "arr_0".into(),
                shape: vec![2, 3],
                dtype: "<f4".into(),
                expected: 24,
                found: 23
            }
        );
        let mut long = write_npy_f32(&[2], &[0.0; 2]);
        long.push(0);
        assert!(matches!(
            read_npy(&long),
            Err(FormatError::DataLength {
                expected: 8,
                found: 9,
                ..
            })
        ));
        let e = read_npy(&npy_bytes(
            "{'descr': '<c16', 'fortran_order': False, 'shape': (1,), }",
            &[0; 16],
        ))
        .unwrap_err();
        assert_eq!(
            e,
            FormatError::UnsupportedDtype {
                array: "array".into(),
                dtype: "<c16".into()
            }
        );
        assert!(matches!(
            read_npy(&npy_bytes(
                "{'descr': [('a', '<f4'), ('b', '<i4')], 'fortran_order': False, 'shape': (1,), }",
                &[0; 8],
            )),
            Err(FormatError::UnsupportedDtype { .. })
        ));
        assert!(matches!(
            read_npy(&npy_bytes(
                "{'descr': '<u2', 'fortran_order': False, 'shape': (1,), }",
                &[0; 2]
            )),
            Err(FormatError::UnsupportedDtype { .. })
        ));
        // A bool byte other than 0/1.
        let e = read_npy(&npy_bytes(
            "{'descr': '|b1', 'fortran_order': False, 'shape': (2,), }",
            &[1, 7],
        ))
        .unwrap_err();
        assert!(matches!(e, FormatError::NpyData { .. }), "{e:?}");
        // Streaming read that runs out of data.
        let good = write_npy_f32(&[4], &[0.0; 4]);
        let e = read_npy_from("s", &good[..good.len() - 2], None).unwrap_err();
        assert!(e.to_string().contains("end of data"), "{e}");
    }

    #[test]
    fn never_panics_on_truncations_and_bit_flips() {
        let good = write_npy_f32(&[3, 2], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
        for cut in 0..good.len() {
            assert!(read_npy(&good[..cut]).is_err());
        }
        for i in 0..good.len() {
            for bit in 0..8 {
                let mut b = good.clone();
                b[i] ^= 1 << bit;
                let _ = read_npy(&b);
            }
        }
    }
}
