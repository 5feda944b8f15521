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
    let head = read_head(name, &mut reader, total_len)?;
    let extents = Extents::scan(name, &head.bytes[head.prefix_len..])?;
    let header_end = head.bytes.len() as u64;

    // Let npyz parse the header for real (dtype, order), then check it agrees.
    let file = NpyFile::new(Cursor::new(head.bytes).chain(&mut reader))
        .map_err(|e| header_err(name, one_line(e)))?;
    if file.shape() != extents.shape_u64.as_slice() {
        return Err(header_err(
            name,
            format!(
                "ambiguous header: shape read as {:?} and as {:?}",
                extents.shape_u64,
                file.shape()
            ),
        ));
    }
    let (kind, dtype_str) = element_kind(name, &file)?;
    let data_len = extents.data_len(name, kind, &dtype_str, total_len.map(|t| t - header_end))?;

    let data = decode_data(name, file, kind, &dtype_str, &extents.shape, data_len)?;
    if data.len() != extents.count_usize {
        return Err(FormatError::NpyData {
            array: name.to_owned(),
            reason: format!(
                "expected {} elements, decoded {}",
                extents.count,
                data.len()
            ),
        });
    }
    expect_end(name, &mut reader, data_len)?;
    Ok(NpyArray {
        shape: extents.shape,
        data,
    })
}

/// The element type of `file`, and its dtype as written.
fn element_kind<R: Read>(name: &str, file: &NpyFile<R>) -> Result<(Kind, String), FormatError> {
    let dtype = file.dtype();
    let dtype_str = dtype.descr().trim_matches('\'').to_owned();
    let kind = Kind::from_dtype(&dtype).ok_or_else(|| FormatError::UnsupportedDtype {
        array: name.to_owned(),
        dtype: dtype_str.clone(),
    })?;
    Ok((kind, dtype_str))
}

/// A `FormatError::NpyHeader` for array `name`.
fn header_err(name: &str, reason: String) -> FormatError {
    FormatError::NpyHeader {
        array: name.to_owned(),
        reason,
    }
}

/// The head of a `.npy` file as read: preamble (magic, version, header
/// length) and header text, checked against the file's length.
struct Head {
    /// The preamble followed by the header.
    bytes: Vec<u8>,
    /// Length of the preamble: where the header starts.
    prefix_len: usize,
}

/// Reads the preamble and the header, checking the magic, the version and
/// the header's length (against [`MAX_HEADER_LEN`] and `total_len`).
fn read_head<R: Read>(
    name: &str,
    reader: &mut R,
    total_len: Option<u64>,
) -> Result<Head, FormatError> {
    let (preamble, prefix_len) = read_preamble(name, reader)?;
    let header_len = if prefix_len == 10 {
        usize::from(u16::from_le_bytes([preamble[8], preamble[9]]))
    } else {
        let n = u32::from_le_bytes([preamble[8], preamble[9], preamble[10], preamble[11]]);
        usize::try_from(n).unwrap_or(usize::MAX)
    };
    if header_len > MAX_HEADER_LEN {
        return Err(header_err(
            name,
            format!(
                "expected a header of at most {MAX_HEADER_LEN} bytes, found a length of {header_len}"
            ),
        ));
    }
    if let Some(total) = total_len {
        if (prefix_len + header_len) as u64 > total {
            return Err(header_err(
                name,
                format!("header length {header_len} runs past the end of the {total}-byte file"),
            ));
        }
    }
    let mut bytes = preamble[..prefix_len].to_vec();
    bytes.resize(prefix_len + header_len, 0);
    read_fully(reader, &mut bytes[prefix_len..]).map_err(|got| {
        header_err(
            name,
            format!("expected {header_len} header bytes, found {got} before end of file"),
        )
    })?;
    Ok(Head { bytes, prefix_len })
}

/// Reads the magic, the version and the header length: the preamble's
/// bytes (10 of them used for version 1.0, else 12) and its length.
fn read_preamble<R: Read>(name: &str, reader: &mut R) -> Result<([u8; 12], usize), FormatError> {
    let mut preamble = [0u8; 12];
    read_fully(reader, &mut preamble[..8]).map_err(|got| {
        header_err(
            name,
            format!("expected at least 10 bytes (magic, version, header length), found {got}"),
        )
    })?;
    if &preamble[..6] != MAGIC {
        return Err(header_err(
            name,
            format!(
                "expected magic \\x93NUMPY, found {}",
                escape_bytes(&preamble[..6])
            ),
        ));
    }
    let (major, minor) = (preamble[6], preamble[7]);
    let prefix_len = match (major, minor) {
        (1, 0) => 10,
        (2, 0) | (3, 0) => 12,
        _ => {
            return Err(header_err(
                name,
                format!("expected format version 1.0, 2.0 or 3.0, found {major}.{minor}"),
            ))
        }
    };
    read_fully(reader, &mut preamble[8..prefix_len]).map_err(|_| {
        header_err(
            name,
            format!(
                "expected a {}-byte header length after the version, found end of file",
                prefix_len - 8
            ),
        )
    })?;
    Ok((preamble, prefix_len))
}

/// The shape as our own scan of the header reads it (so that npyz never
/// multiplies extents that overflow), with its element count.
struct Extents {
    shape_u64: Vec<u64>,
    shape: Vec<usize>,
    count: u64,
    count_usize: usize,
}

impl Extents {
    /// Scans the header text for its shape and checks that the shape and
    /// its element count fit.
    fn scan(name: &str, header: &[u8]) -> Result<Self, FormatError> {
        let text = std::str::from_utf8(header).map_err(|_| {
            header_err(
                name,
                "expected ASCII/UTF-8 header text, found invalid bytes".into(),
            )
        })?;
        let shape_u64 = scan_shape(text).map_err(|reason| header_err(name, reason))?;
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
        Ok(Self {
            shape_u64,
            shape,
            count,
            count_usize,
        })
    }

    /// The number of data bytes of elements of `kind`, checked against the
    /// `found` bytes after the header, when known.
    fn data_len(
        &self,
        name: &str,
        kind: Kind,
        dtype_str: &str,
        found: Option<u64>,
    ) -> Result<u64, FormatError> {
        let data_len = self
            .count
            .checked_mul(kind.item_size())
            .ok_or_else(|| self.too_large(name))?;
        match found {
            Some(found) if found != data_len => Err(FormatError::DataLength {
                array: name.to_owned(),
                shape: self.shape.clone(),
                dtype: dtype_str.to_owned(),
                expected: data_len,
                found,
            }),
            _ => Ok(data_len),
        }
    }

    /// A `FormatError::TooLarge` for this shape.
    fn too_large(&self, name: &str) -> FormatError {
        FormatError::TooLarge {
            array: name.to_owned(),
            shape: self.shape_u64.clone(),
        }
    }
}

/// A `FormatError::NpyData` for a read of the `data_len` data bytes that failed.
fn data_err(name: &str, data_len: u64, e: std::io::Error) -> FormatError {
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
}

/// Decodes the data of `file` as `kind`, in C order.
fn decode_data<R: Read>(
    name: &str,
    file: NpyFile<R>,
    kind: Kind,
    dtype_str: &str,
    shape: &[usize],
    data_len: u64,
) -> Result<NpyData, FormatError> {
    let order = file.order();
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
                .map_err(|e| data_err(name, data_len, e))?;
            NpyData::$variant(if order == Order::Fortran {
                fortran_to_c(shape, v)
            } else {
                v
            })
        }};
    }
    Ok(match kind {
        Kind::F32 => decode!(F32, f32),
        Kind::F64 => decode!(F64, f64),
        Kind::I64 => decode!(I64, i64),
        Kind::I32 => decode!(I32, i32),
        Kind::I8 => decode!(I8, i8),
        Kind::U8 => decode!(U8, u8),
        Kind::Bool => decode!(Bool, bool),
    })
}

/// Checks that `reader` ends right after the data. Reading once more also
/// makes a zip member reader verify its checksum.
fn expect_end<R: Read>(name: &str, reader: &mut R, data_len: u64) -> Result<(), FormatError> {
    let mut probe = [0u8; 1];
    match reader.read(&mut probe) {
        Ok(0) => Ok(()),
        Ok(_) => Err(FormatError::NpyData {
            array: name.to_owned(),
            reason: format!("expected the data to end after {data_len} bytes, found more"),
        }),
        Err(e) => Err(data_err(name, data_len, e)),
    }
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
