//! NumPy `.npz` archives: zip files (stored or deflated, as `np.savez` and
//! `np.savez_compressed` write them) whose members are `.npy` files.
//!
//! [`read_npz`] decodes every array at once. [`NpzArchive`] reads members one at
//! a time, so a caller that converts each array to its own representation never
//! holds more than one decoded array (members are decoded straight from the
//! decompressor, never buffered as raw bytes).

use std::collections::BTreeMap;
use std::io::{BufReader, Cursor};

use zip::ZipArchive;

use super::npy::{read_npy_from, NpyArray};
use super::{one_line, FormatError};

/// Reads every array of an `.npz` archive held in `bytes`.
///
/// Keys are the member names without their `.npy` suffix (`arr_0.npy` ->
/// `arr_0`), as `np.load` reports them.
pub fn read_npz(bytes: &[u8]) -> Result<BTreeMap<String, NpyArray>, FormatError> {
    let mut archive = NpzArchive::new(bytes)?;
    let names: Vec<String> = archive.names().map(str::to_owned).collect();
    let mut out = BTreeMap::new();
    for name in names {
        if let Some(array) = archive.read(&name)? {
            out.insert(name, array);
        }
    }
    Ok(out)
}

/// An opened `.npz` archive whose arrays are decoded on demand.
pub struct NpzArchive<'a> {
    zip: ZipArchive<Cursor<&'a [u8]>>,
    /// Array name -> index of its member in the zip.
    members: BTreeMap<String, usize>,
}

impl std::fmt::Debug for NpzArchive<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NpzArchive")
            .field("arrays", &self.members.keys().collect::<Vec<_>>())
            .finish()
    }
}

impl<'a> NpzArchive<'a> {
    /// Opens the archive in `bytes` and lists its arrays.
    ///
    /// Every member must be named `<array>.npy` (directory entries are
    /// ignored); two members may not give the same array name.
    pub fn new(bytes: &'a [u8]) -> Result<Self, FormatError> {
        let zip = ZipArchive::new(Cursor::new(bytes)).map_err(|e| FormatError::Zip {
            reason: one_line(e),
        })?;
        let mut members = BTreeMap::new();
        for index in 0..zip.len() {
            let member = match zip.name_for_index(index) {
                Some(Ok(name)) => name.into_owned(),
                Some(Err(e)) => {
                    return Err(FormatError::NpzMember {
                        member: format!("#{index}"),
                        reason: one_line(e),
                    })
                }
                None => continue,
            };
            if member.ends_with('/') {
                continue;
            }
            let array = match member.strip_suffix(".npy") {
                Some(a) if !a.is_empty() => a.to_owned(),
                _ => {
                    return Err(FormatError::NpzMember {
                        reason: "expected a member named <array>.npy".to_owned(),
                        member,
                    })
                }
            };
            if members.insert(array.clone(), index).is_some() {
                return Err(FormatError::DuplicateArray { array });
            }
        }
        Ok(Self { zip, members })
    }

    /// The array names, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.members.keys().map(String::as_str)
    }

    /// True if the archive has an array called `name`.
    pub fn contains(&self, name: &str) -> bool {
        self.members.contains_key(name)
    }

    /// Decodes the array `name`; `Ok(None)` if there is no such array.
    pub fn read(&mut self, name: &str) -> Result<Option<NpyArray>, FormatError> {
        let Some(&index) = self.members.get(name) else {
            return Ok(None);
        };
        let member_err = |e: zip::result::ZipError| FormatError::NpzMember {
            member: format!("{name}.npy"),
            reason: one_line(e),
        };
        let file = self.zip.by_index(index).map_err(member_err)?;
        let size = file.size();
        let reader = BufReader::with_capacity(64 * 1024, file);
        read_npy_from(name, reader, Some(size)).map(Some)
    }

    /// Decodes the array `name`, which must exist: a missing array is a
    /// [`FormatError::MissingArray`] whose message describes it as `what`
    /// (e.g. "train mazes (N, m, m)").
    pub fn read_required(&mut self, name: &str, what: &str) -> Result<NpyArray, FormatError> {
        match self.read(name)? {
            Some(a) => Ok(a),
            None => Err(FormatError::MissingArray {
                array: name.to_owned(),
                expected: what.to_owned(),
                found: self.members.keys().cloned().collect(),
            }),
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use std::io::Write;

    use zip::write::SimpleFileOptions;
    use zip::{CompressionMethod, ZipWriter};

    use super::*;
    use crate::npy::tests::npy_f64;
    use crate::npy::{write_npy_f32, write_npy_i8, NpyData};

    /// Builds a zip with the given `(member name, bytes)` entries.
    pub(crate) fn make_zip(members: &[(&str, Vec<u8>)], deflate: bool) -> Vec<u8> {
        let mut w = ZipWriter::new(Cursor::new(Vec::new()));
        let method = if deflate {
            CompressionMethod::Deflated
        } else {
            CompressionMethod::Stored
        };
        let options = SimpleFileOptions::default().compression_method(method);
        for (name, bytes) in members {
            w.start_file(*name, options).unwrap();
            w.write_all(bytes).unwrap();
        }
        w.finish().unwrap().into_inner()
    }

    #[test]
    fn reads_stored_and_deflated() {
        for deflate in [false, true] {
            let zip = make_zip(
                &[
                    ("heights.npy", write_npy_f32(&[2, 2], &[1.0, 2.0, 3.0, 4.0])),
                    ("arr_0.npy", write_npy_i8(&[3], &[1, -1, 0])),
                    ("sub/x.npy", npy_f64(&[], &[2.5])),
                ],
                deflate,
            );
            let arrays = read_npz(&zip).unwrap();
            assert_eq!(
                arrays.keys().collect::<Vec<_>>(),
                vec!["arr_0", "heights", "sub/x"]
            );
            assert_eq!(arrays["heights"].shape, vec![2, 2]);
            assert_eq!(arrays["arr_0"].data, NpyData::I8(vec![1, -1, 0]));
            assert_eq!(arrays["sub/x"].data, NpyData::F64(vec![2.5]));
        }
    }

    #[test]
    fn lazy_reading() {
        let zip = make_zip(&[("a.npy", write_npy_i8(&[1], &[5]))], true);
        let mut npz = NpzArchive::new(&zip).unwrap();
        assert!(npz.contains("a"));
        assert!(!npz.contains("b"));
        assert_eq!(npz.read("b").unwrap(), None);
        assert_eq!(npz.read("a").unwrap().unwrap().data, NpyData::I8(vec![5]));
        // Reading twice works.
        assert!(npz.read("a").unwrap().is_some());
        assert_eq!(
            npz.read_required("b", "the b array").unwrap_err(),
            FormatError::MissingArray {
                array: "b".into(),
                expected: "the b array".into(),
                found: vec!["a".into()]
            }
        );
        assert!(format!("{npz:?}").contains("\"a\""));
    }

    #[test]
    fn empty_archive_is_empty_map() {
        let zip = make_zip(&[], false);
        assert!(read_npz(&zip).unwrap().is_empty());
    }

    #[test]
    fn malformed_archives() {
        assert!(matches!(read_npz(b""), Err(FormatError::Zip { .. })));
        assert!(matches!(
            read_npz(b"this is not a zip file at all, not even close"),
            Err(FormatError::Zip { .. })
        ));
        // A bare .npy file is not an .npz.
        assert!(matches!(
            read_npz(&write_npy_i8(&[1], &[1])),
            Err(FormatError::Zip { .. })
        ));
        let zip = make_zip(&[("notes.txt", b"hello".to_vec())], false);
        assert_eq!(
            read_npz(&zip).unwrap_err(),
            FormatError::NpzMember {
                member: "notes.txt".into(),
                reason: "expected a member named <array>.npy".into()
            }
        );
        let zip = make_zip(&[(".npy", write_npy_i8(&[1], &[1]))], false);
        assert!(matches!(read_npz(&zip), Err(FormatError::NpzMember { .. })));
        // A member that is not a .npy file: the error names the array.
        let zip = make_zip(&[("arr_0.npy", b"garbage".to_vec())], true);
        assert!(matches!(
            read_npz(&zip),
            Err(FormatError::NpyHeader { ref array, .. }) if array == "arr_0"
        ));
        // A truncated member.
        let mut short = write_npy_f32(&[4], &[1.0; 4]);
        short.truncate(short.len() - 3);
        let zip = make_zip(&[("h.npy", short)], false);
        assert!(matches!(
            read_npz(&zip),
            Err(FormatError::DataLength {
                expected: 16,
                found: 13,
                ..
            })
        ));
    }

    #[test]
    fn corrupted_member_data_is_an_error() {
        // Flip a data byte of a stored member: sizes still agree, the CRC does not.
        let npy = write_npy_f32(&[4], &[1.0; 4]);
        let mut zip = make_zip(&[("h.npy", npy.clone())], false);
        let pos = zip
            .windows(npy.len())
            .position(|w| w == npy.as_slice())
            .unwrap();
        let last = pos + npy.len() - 1;
        zip[last] ^= 0x01;
        let e = read_npz(&zip).unwrap_err();
        assert!(matches!(e, FormatError::NpyData { .. }), "{e:?}");
    }

    #[test]
    fn never_panics_on_truncations_and_bit_flips() {
        let zip = make_zip(
            &[
                ("a.npy", write_npy_f32(&[2, 2], &[1.0, 2.0, 3.0, 4.0])),
                ("b.npy", write_npy_i8(&[2], &[1, 2])),
            ],
            true,
        );
        for cut in 0..zip.len() {
            assert!(read_npz(&zip[..cut]).is_err());
        }
        for i in 0..zip.len() {
            let mut b = zip.clone();
            b[i] ^= 0x5a;
            let _ = read_npz(&b);
        }
    }
}
