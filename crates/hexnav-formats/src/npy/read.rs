//! Reading: the header (magic, version, the Python dict with `descr`,
//! `fortran_order` and `shape`, each checked) and the data in any supported
//! dtype and either byte order.

use super::*;

/// The element types this module decodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Kind {
    F32,
    F64,
    I64,
    I32,
    I8,
    U8,
    Bool,
}

impl Kind {
    pub(super) fn from_dtype(dtype: &DType) -> Option<Kind> {
        let DType::Plain(ty) = dtype else {
            return None;
        };
        Some(match (ty.type_char(), ty.size_field()) {
            (TypeChar::Float, 4) => Kind::F32,
            (TypeChar::Float, 8) => Kind::F64,
            (TypeChar::Int, 8) => Kind::I64,
            (TypeChar::Int, 4) => Kind::I32,
            (TypeChar::Int, 1) => Kind::I8,
            (TypeChar::Uint, 1) => Kind::U8,
            (TypeChar::Bool, 1) => Kind::Bool,
            _ => return None,
        })
    }

    pub(super) fn item_size(self) -> u64 {
        match self {
            Kind::F64 | Kind::I64 => 8,
            Kind::F32 | Kind::I32 => 4,
            Kind::I8 | Kind::U8 | Kind::Bool => 1,
        }
    }
}

/// Reads one `.npy` file from `reader`, which must end right after the data.
///
/// `total_len`, when known, is the full length of the file (preamble, header
/// and data); it lets size mismatches be reported before any data is decoded.
pub(crate) fn read_npy_from<R: Read>(
    name: &str,
    mut reader: R,
    total_len: Option<u64>,
) -> Result<NpyArray, FormatError> {
    let header_err = |reason: String| FormatError::NpyHeader {
        array: name.to_owned(),
        reason,
    };

    // Preamble: magic, version, header length.
    let mut preamble = [0u8; 12];
    read_fully(&mut reader, &mut preamble[..8]).map_err(|got| {
        header_err(format!(
            "expected at least 10 bytes (magic, version, header length), found {got}"
        ))
    })?;
    if &preamble[..6] != MAGIC {
        return Err(header_err(format!(
            "expected magic \\x93NUMPY, found {}",
            escape_bytes(&preamble[..6])
        )));
    }
    let (major, minor) = (preamble[6], preamble[7]);
    let prefix_len = match (major, minor) {
        (1, 0) => 10,
        (2, 0) | (3, 0) => 12,
        _ => {
            return Err(header_err(format!(
                "expected format version 1.0, 2.0 or 3.0, found {major}.{minor}"
            )))
        }
    };
    read_fully(&mut reader, &mut preamble[8..prefix_len]).map_err(|_| {
        header_err(format!(
            "expected a {}-byte header length after the version, found end of file",
            prefix_len - 8
        ))
    })?;
    let header_len = if prefix_len == 10 {
        usize::from(u16::from_le_bytes([preamble[8], preamble[9]]))
    } else {
        let n = u32::from_le_bytes([preamble[8], preamble[9], preamble[10], preamble[11]]);
        usize::try_from(n).unwrap_or(usize::MAX)
    };
    if header_len > MAX_HEADER_LEN {
        return Err(header_err(format!(
            "expected a header of at most {MAX_HEADER_LEN} bytes, found a length of {header_len}"
        )));
    }
    let header_end = (prefix_len + header_len) as u64;
    if let Some(total) = total_len {
        if header_end > total {
            return Err(header_err(format!(
                "header length {header_len} runs past the end of the {total}-byte file"
            )));
        }
    }
    let mut header = vec![0u8; header_len];
    read_fully(&mut reader, &mut header).map_err(|got| {
        header_err(format!(
            "expected {header_len} header bytes, found {got} before end of file"
        ))
    })?;

    // Our own look at the header: the shape, so that npyz never multiplies
    // extents that overflow.
    let text = std::str::from_utf8(&header)
        .map_err(|_| header_err("expected ASCII/UTF-8 header text, found invalid bytes".into()))?;
    let shape_u64 = scan_shape(text).map_err(header_err)?;
    let too_large = || FormatError::TooLarge {
        array: name.to_owned(),
        shape: shape_u64.clone(),
    };
    let count = shape_u64
        .iter()
        .try_fold(1u64, |acc, &d| acc.checked_mul(d))
        .ok_or_else(too_large)?;
    let shape: Vec<usize> = shape_u64
        .iter()
        .map(|&d| usize::try_from(d))
        .collect::<Result<_, _>>()
        .map_err(|_| too_large())?;
    let count_usize = usize::try_from(count).map_err(|_| too_large())?;

    // Let npyz parse the header for real (dtype, order), then check it agrees.
    let mut head_bytes = preamble[..prefix_len].to_vec();
    head_bytes.extend_from_slice(&header);
    let file = NpyFile::new(Cursor::new(head_bytes).chain(&mut reader))
        .map_err(|e| header_err(one_line(e)))?;
    if file.shape() != shape_u64.as_slice() {
        return Err(header_err(format!(
            "ambiguous header: shape read as {shape_u64:?} and as {:?}",
            file.shape()
        )));
    }
    let dtype = file.dtype();
    let dtype_str = dtype.descr().trim_matches('\'').to_owned();
    let kind = Kind::from_dtype(&dtype).ok_or_else(|| FormatError::UnsupportedDtype {
        array: name.to_owned(),
        dtype: dtype_str.clone(),
    })?;
    let order = file.order();
    let data_len = count.checked_mul(kind.item_size()).ok_or_else(too_large)?;
    if let Some(total) = total_len {
        let found = total - header_end;
        if found != data_len {
            return Err(FormatError::DataLength {
                array: name.to_owned(),
                shape,
                dtype: dtype_str,
                expected: data_len,
                found,
            });
        }
    }

    let data_err = |e: std::io::Error| {
        if e.kind() == std::io::ErrorKind::UnexpectedEof {
            FormatError::NpyData {
                array: name.to_owned(),
                reason: format!("expected {data_len} data bytes, found end of data before that"),
            }
        } else {
            FormatError::NpyData {
                array: name.to_owned(),
                reason: one_line(e),
            }
        }
    };
    let type_err = |e: npyz::DTypeError| FormatError::UnsupportedDtype {
        array: name.to_owned(),
        dtype: format!("{dtype_str} ({})", one_line(e)),
    };
    macro_rules! decode {
        ($variant:ident, $t:ty) => {{
            let v: Vec<$t> = file
                .data::<$t>()
                .map_err(type_err)?
                .collect::<Result<_, _>>()
                .map_err(data_err)?;
            NpyData::$variant(if order == Order::Fortran {
                fortran_to_c(&shape, v)
            } else {
                v
            })
        }};
    }
    let data = match kind {
        Kind::F32 => decode!(F32, f32),
        Kind::F64 => decode!(F64, f64),
        Kind::I64 => decode!(I64, i64),
        Kind::I32 => decode!(I32, i32),
        Kind::I8 => decode!(I8, i8),
        Kind::U8 => decode!(U8, u8),
        Kind::Bool => decode!(Bool, bool),
    };
    if data.len() != count_usize {
        return Err(FormatError::NpyData {
            array: name.to_owned(),
            reason: format!("expected {count} elements, decoded {}", data.len()),
        });
    }
    // The reader must end here. Reading once more also makes a zip member
    // reader verify its checksum.
    let mut probe = [0u8; 1];
    match reader.read(&mut probe) {
        Ok(0) => {}
        Ok(_) => {
            return Err(FormatError::NpyData {
                array: name.to_owned(),
                reason: format!("expected the data to end after {data_len} bytes, found more"),
            })
        }
        Err(e) => return Err(data_err(e)),
    }
    Ok(NpyArray { shape, data })
}

/// Fills `buf` from `reader`; on a short read returns how many bytes were found.
pub(super) fn read_fully<R: Read>(reader: &mut R, buf: &mut [u8]) -> Result<(), usize> {
    let mut got = 0;
    while got < buf.len() {
        match reader.read(&mut buf[got..]) {
            Ok(0) | Err(_) => return Err(got),
            Ok(n) => got += n,
        }
    }
    Ok(())
}

/// Shows bytes the way Python would in a bytes literal.
pub(super) fn escape_bytes(bytes: &[u8]) -> String {
    let mut s = String::from("b'");
    for &b in bytes {
        s.extend(std::ascii::escape_default(b).map(char::from));
    }
    s.push('\'');
    s
}

/// Number of elements of `shape`, `None` on overflow.
pub(super) fn element_count(shape: &[usize]) -> Option<usize> {
    shape.iter().try_fold(1usize, |acc, &d| acc.checked_mul(d))
}

/// Finds the value of the top-level `'shape'` key in a `.npy` header dict and
/// parses it as a tuple (or list) of non-negative integers.
///
/// The scan understands Python string literals and bracket nesting, so a
/// `'shape'` inside a string or a nested structure is not mistaken for the key.
pub(super) fn scan_shape(text: &str) -> Result<Vec<u64>, String> {
    let b = text.as_bytes();
    let mut depth = 0usize;
    let mut i = 0usize;
    while i < b.len() {
        match b[i] {
            quote @ (b'\'' | b'"') => {
                let start = i + 1;
                let mut j = start;
                while j < b.len() && b[j] != quote {
                    j += if b[j] == b'\\' { 2 } else { 1 };
                }
                if j >= b.len() {
                    return Err("expected a closing quote, found end of header".into());
                }
                let literal = &text[start..j];
                i = j + 1;
                if depth == 1 && literal == "shape" {
                    let rest = text[i..].trim_start();
                    if let Some(value) = rest.strip_prefix(':') {
                        return parse_shape_tuple(value.trim_start());
                    }
                }
                continue;
            }
            b'{' | b'(' | b'[' => {
                depth += 1;
                if depth > MAX_HEADER_DEPTH {
                    return Err(format!(
                        "expected brackets nested at most {MAX_HEADER_DEPTH} deep, found deeper"
                    ));
                }
            }
            b'}' | b')' | b']' => depth = depth.saturating_sub(1),
            _ => {}
        }
        i += 1;
    }
    Err("expected a 'shape' key in the header dict, found none".into())
}

/// Parses `(2, 3)`, `(5,)`, `()` or `[2, 3]` at the start of `s`.
pub(super) fn parse_shape_tuple(s: &str) -> Result<Vec<u64>, String> {
    let close = match s.as_bytes().first() {
        Some(b'(') => ')',
        Some(b'[') => ']',
        _ => {
            return Err(format!(
                "expected 'shape' to be a tuple, found {:?}",
                s.chars().take(20).collect::<String>()
            ))
        }
    };
    let inner = &s[1..];
    let end = inner
        .find(close)
        .ok_or_else(|| format!("expected '{close}' closing the shape tuple, found none"))?;
    inner[..end]
        .split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| {
            let digits = t.strip_suffix('L').unwrap_or(t);
            digits.parse::<u64>().map_err(|_| {
                format!("expected non-negative integer extents in 'shape', found {t:?}")
            })
        })
        .collect()
}

/// Reorders Fortran-order (first index fastest) `data` of `shape` into C order.
pub(super) fn fortran_to_c<T: Copy>(shape: &[usize], data: Vec<T>) -> Vec<T> {
    let n = data.len();
    if shape.len() < 2 || n == 0 || element_count(shape) != Some(n) {
        return data;
    }
    let mut fstride = vec![1usize; shape.len()];
    for d in 1..shape.len() {
        fstride[d] = fstride[d - 1] * shape[d - 1];
    }
    let mut index = vec![0usize; shape.len()];
    let mut f = 0usize;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        out.push(data[f]);
        // Step the multi-index in C order (last axis fastest).
        for d in (0..shape.len()).rev() {
            index[d] += 1;
            f += fstride[d];
            if index[d] < shape[d] {
                break;
            }
            f -= fstride[d] * shape[d];
            index[d] = 0;
        }
    }
    out
}
