//! CDR payloads as ROS 2 sends and records them: a 4-byte encapsulation
//! header, then the message body in plain (XCDR1) CDR.
//!
//! The body's alignment is relative to the start of the body, not of the
//! payload: an `f64` sits at a multiple of 8 counted from the byte after the
//! header.
//!
//! Decoding is safe on any input. `cdr-encoding` checks every length prefix
//! against the bytes left before it slices or copies (strings, `uint8[]`), and
//! gives serde no size hint for other sequences, so a prefix claiming four
//! billion elements allocates nothing up front: the elements are read one by
//! one until the input runs out (and serde caps any preallocation from a hint
//! at 1 MiB anyway). Every element of every type here takes at least one byte,
//! so that loop is bounded by the input length. The tests hold this.

use byteorder::{BigEndian, LittleEndian};

use super::RosMessage;
use crate::WireError;

/// Encapsulation header of a little-endian CDR payload (`CDR_LE`).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Encapsulation header of a big-endian CDR payload (`CDR_BE`).
pub const CDR_BE_HEADER: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// The most bytes [`decode`] accepts after the message body: DDS
/// implementations pad a payload to a multiple of 4 (and record how much in
/// the header's options). More left over means the bytes hold a different,
/// larger type.
pub const MAX_TRAILING_PADDING: usize = 3;

/// The payload ROS 2 sends and rosbag2 records for `message`: the
/// little-endian header [`CDR_LE_HEADER`], then the CDR body.
///
/// CDR length prefixes are 32 bits: a string or sequence of more than
/// `u32::MAX` elements cannot be represented (and is not checked for).
///
/// # Panics
///
/// Only if `T`'s `Serialize` implementation asks for something CDR has no
/// form for (a sequence of unknown length, a custom serialisation error);
/// never for the types in this module, whose serde derives are plain structs,
/// `Vec`s, strings, byte blocks and fixed arrays.
pub fn encode<T: RosMessage>(message: &T) -> Vec<u8> {
    let mut bytes = Vec::with_capacity(CDR_LE_HEADER.len() + 2 * std::mem::size_of::<T>());
    bytes.extend_from_slice(&CDR_LE_HEADER);
    // The serializer counts alignment from its own first byte, i.e. from the
    // start of the body, as CDR requires.
    if let Err(error) = cdr_encoding::to_writer::<T, LittleEndian, _>(&mut bytes, message) {
        panic!("{}: Serialize impl has no CDR form: {error}", T::TYPE_NAME);
    }
    bytes
}

/// Decodes a payload as sent by ROS 2 or stored in a bag: a 4-byte
/// encapsulation header (`00 01` little-endian or `00 00` big-endian; the
/// options bytes are ignored), then a CDR body of type `T`, then at most
/// [`MAX_TRAILING_PADDING`] bytes of padding.
///
/// Never panics; any bytes that are not such a payload give a [`WireError`].
pub fn decode<T: RosMessage>(bytes: &[u8]) -> Result<T, WireError> {
    let type_name = T::TYPE_NAME;
    let Some((header, body)) = bytes.split_first_chunk::<4>() else {
        return Err(WireError::MissingHeader {
            type_name,
            len: bytes.len(),
        });
    };
    let decoded = match [header[0], header[1]] {
        [0x00, 0x01] => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        [0x00, 0x00] => cdr_encoding::from_bytes::<T, BigEndian>(body),
        id => return Err(WireError::UnsupportedEncapsulation { type_name, id }),
    };
    let (message, consumed) = decoded.map_err(|error| match error {
        cdr_encoding::Error::Eof => WireError::Truncated { type_name },
        other => WireError::Malformed {
            type_name,
            reason: other.to_string(),
        },
    })?;
    let count = body.len().saturating_sub(consumed);
    if count > MAX_TRAILING_PADDING {
        return Err(WireError::TrailingBytes { type_name, count });
    }
    Ok(message)
}

#[cfg(test)]
mod tests {
    use super::super::{builtin_interfaces::Time, geometry_msgs, sensor_msgs, std_msgs};
    use super::*;

    fn header(sec: i32, nanosec: u32, frame: &str) -> std_msgs::Header {
        std_msgs::Header {
            stamp: Time { sec, nanosec },
            frame_id: frame.to_string(),
        }
    }

    #[test]
    fn header_bytes_by_hand() {
        let bytes = encode(&header(1, 500_000_000, "map"));
        #[rustfmt::skip]
        let expected = [
            0x00, 0x01, 0x00, 0x00, // CDR_LE encapsulation
            0x01, 0x00, 0x00, 0x00, // stamp.sec = 1
            0x00, 0x65, 0xcd, 0x1d, // stamp.nanosec = 500_000_000 = 0x1dcd6500
            0x04, 0x00, 0x00, 0x00, // frame_id length, NUL included
            b'm', b'a', b'p', 0x00,
        ];
        assert_eq!(bytes, expected);
        assert_eq!(
            decode::<std_msgs::Header>(&bytes).unwrap(),
            header(1, 500_000_000, "map")
        );
    }

    #[test]
    fn big_endian_header_decodes() {
        #[rustfmt::skip]
        let bytes = [
            0x00, 0x00, 0x00, 0x00, // CDR_BE encapsulation
            0x00, 0x00, 0x00, 0x01,
            0x1d, 0xcd, 0x65, 0x00,
            0x00, 0x00, 0x00, 0x04,
            b'm', b'a', b'p', 0x00,
        ];
        assert_eq!(
            decode::<std_msgs::Header>(&bytes).unwrap(),
            header(1, 500_000_000, "map")
        );
    }

    #[test]
    fn alignment_counts_from_the_body_not_the_payload() {
        // frame "ab": the body is 8 (stamp) + 4 (length) + 3 ("ab\0") = 15 bytes
        // long before position.x, which is padded to body offset 16 (payload 20),
        // not to payload offset 24.
        let pose = geometry_msgs::PoseStamped {
            header: header(0, 0, "ab"),
            pose: geometry_msgs::Pose {
                position: geometry_msgs::Point {
                    x: 1.0,
                    y: 0.0,
                    z: 0.0,
                },
                orientation: geometry_msgs::Quaternion::identity(),
            },
        };
        let bytes = encode(&pose);
        assert_eq!(&bytes[16..19], b"ab\0");
        assert_eq!(bytes[19], 0, "one byte of padding");
        assert_eq!(&bytes[20..28], &1.0f64.to_le_bytes());
        assert_eq!(bytes.len(), 4 + 16 + 7 * 8);
        assert_eq!(&bytes[bytes.len() - 8..], &1.0f64.to_le_bytes(), "w = 1");
    }

    #[test]
    fn point_field_bytes_by_hand() {
        let field = sensor_msgs::PointField {
            name: "x".to_string(),
            offset: 0,
            datatype: sensor_msgs::PointField::FLOAT32,
            count: 1,
        };
        #[rustfmt::skip]
        let expected = [
            0x00, 0x01, 0x00, 0x00,
            0x02, 0x00, 0x00, 0x00, b'x', 0x00, // name
            0x00, 0x00,                         // pad to 4
            0x00, 0x00, 0x00, 0x00,             // offset
            0x07,                               // datatype FLOAT32
            0x00, 0x00, 0x00,                   // pad to 4
            0x01, 0x00, 0x00, 0x00,             // count
        ];
        assert_eq!(encode(&field), expected);
    }

    #[test]
    fn padding_after_the_body_is_accepted_up_to_three_bytes() {
        let mut bytes = encode(&header(1, 2, "map"));
        for _ in 0..MAX_TRAILING_PADDING {
            bytes.push(0);
            assert!(decode::<std_msgs::Header>(&bytes).is_ok());
        }
        bytes.push(0);
        assert_eq!(
            decode::<std_msgs::Header>(&bytes),
            Err(WireError::TrailingBytes {
                type_name: "std_msgs/msg/Header",
                count: 4
            })
        );
    }

    #[test]
    fn another_type_is_caught_by_its_length() {
        let bytes = encode(&geometry_msgs::PoseStamped::default());
        assert!(matches!(
            decode::<std_msgs::Header>(&bytes),
            Err(WireError::TrailingBytes { .. })
        ));
    }

    #[test]
    fn header_errors() {
        assert_eq!(
            decode::<Time>(&[0, 1, 0]),
            Err(WireError::MissingHeader {
                type_name: "builtin_interfaces/msg/Time",
                len: 3
            })
        );
        let mut bytes = encode(&Time::default());
        bytes[1] = 0x07; // XCDR2 little-endian
        let error = decode::<Time>(&bytes).unwrap_err();
        assert_eq!(
            error,
            WireError::UnsupportedEncapsulation {
                type_name: "builtin_interfaces/msg/Time",
                id: [0, 7]
            }
        );
        assert!(error.to_string().contains("00 07"), "{error}");
    }

    #[test]
    fn every_truncation_is_an_error() {
        let cloud = sensor_msgs::PointCloud2 {
            header: header(3, 4, "lidar"),
            height: 1,
            width: 2,
            fields: vec![sensor_msgs::PointField {
                name: "x".into(),
                offset: 0,
                datatype: sensor_msgs::PointField::FLOAT32,
                count: 1,
            }],
            is_bigendian: false,
            point_step: 4,
            row_step: 8,
            data: vec![1, 2, 3, 4, 5, 6, 7, 8],
            is_dense: true,
        };
        let bytes = encode(&cloud);
        for len in 0..bytes.len() {
            assert!(
                decode::<sensor_msgs::PointCloud2>(&bytes[..len]).is_err(),
                "{len} of {} bytes",
                bytes.len()
            );
        }
        assert_eq!(decode::<sensor_msgs::PointCloud2>(&bytes).unwrap(), cloud);
    }

    #[test]
    fn bad_values_are_malformed() {
        let mut bytes = encode(&sensor_msgs::PointCloud2::default());
        // is_dense is the last byte.
        let last = bytes.len() - 1;
        bytes[last] = 2;
        assert!(matches!(
            decode::<sensor_msgs::PointCloud2>(&bytes),
            Err(WireError::Malformed { .. })
        ));
        let mut bytes = encode(&header(0, 0, "ab"));
        bytes[16] = 0xff; // not UTF-8
        let error = decode::<std_msgs::Header>(&bytes).unwrap_err();
        assert!(matches!(error, WireError::Malformed { .. }), "{error}");
    }
}
