//! ROS 2 wire message types: plain serde structs in `.msg` field order, their
//! `ros2msg` schema text, and CDR encoding.
//!
//! One module per ROS package (`geometry_msgs`, `sensor_msgs`, ...), one struct
//! per message with the ROS field names. Each type implements [`RosMessage`],
//! which carries its type name and `.msg` text, so the same struct serves a DDS
//! publisher (serde), an MCAP writer ([`RosMessage::schema_text`]) and a bag
//! reader ([`decode`]). The `hexnav_msgs` definitions are the `.msg` files in
//! the workspace's `msg/` folder, included verbatim.
//!
//! Pure: nothing here reads a file, a clock or a socket. [`decode`] never
//! panics on any input bytes; every problem is a [`WireError`].
//!
//! Layout conventions the serde derives rely on:
//! - `uint8[]` is a `Vec<u8>` with `#(serde(with = "serde_bytes"))` (one copy
//!   instead of one serde call per byte); `int8[]` uses the same path.
//! - fixed arrays longer than 32 (`float64[36]`) use `serde_big_array`, so they
//!   serialise as CDR arrays without a length prefix.

use serde::{de::DeserializeOwned, Serialize};

/// Implements [`RosMessage`] for a type: its full type name, its `.msg` text
/// and the message types its fields use directly.
macro_rules! ros_message {
    ($ty:ty, $type_name:literal, $definition:expr, [$($dep:ty),* $(,)?]) => {
        impl $crate::RosMessage for $ty {
            const TYPE_NAME: &'static str = $type_name;
            const DEFINITION: &'static str = $definition;
            fn dependencies() -> Vec<$crate::MessageSchema> {
                vec![$($crate::MessageSchema::of::<$dep>()),*]
            }
        }
    };
}

pub mod builtin_interfaces;
mod cdr;
mod error;
pub mod geometry_msgs;
pub mod grid_map_msgs;
pub mod hexnav_msgs;
pub mod nav_msgs;
pub mod pointcloud;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod std_msgs;
pub mod tf2_msgs;

pub use cdr::{decode, encode, CDR_BE_HEADER, CDR_LE_HEADER, MAX_TRAILING_PADDING};
pub use error::WireError;

/// The line that separates the blocks of a `ros2msg` schema text.
pub const SCHEMA_SEPARATOR: &str =
    "================================================================================";

/// A ROS 2 message type: a serde struct in `.msg` field order that knows its
/// name and definition.
pub trait RosMessage: Serialize + DeserializeOwned {
    /// The full type name, e.g. `"sensor_msgs/msg/PointCloud2"`.
    const TYPE_NAME: &'static str;
    /// This type's own `.msg` text (comments and constants included), without
    /// the definitions of the types it uses.
    const DEFINITION: &'static str;
    /// The message types this type's fields use directly (not recursively),
    /// each once.
    fn dependencies() -> Vec<MessageSchema>;
    /// The full `ros2msg` schema text MCAP and rosbag2 store for this type; see
    /// [`MessageSchema::schema_text`].
    fn schema_text() -> String {
        MessageSchema::of::<Self>().schema_text()
    }
}

/// A message type as data: its name, its own `.msg` text and how to get the
/// types it uses. [`RosMessage::dependencies`] returns these, so the schema of
/// any type can be walked without naming its Rust type.
#[derive(Debug, Clone, Copy)]
pub struct MessageSchema {
    /// The full type name, e.g. `"std_msgs/msg/Header"`.
    pub type_name: &'static str,
    /// The type's own `.msg` text.
    pub definition: &'static str,
    /// The message types its fields use directly.
    pub dependencies: fn() -> Vec<MessageSchema>,
}

impl MessageSchema {
    /// The schema of `T`.
    pub fn of<T: RosMessage>() -> Self {
        MessageSchema {
            type_name: T::TYPE_NAME,
            definition: T::DEFINITION,
            dependencies: T::dependencies,
        }
    }

    /// The name used in a schema text's `MSG:` lines: `pkg/Type`, without the
    /// `/msg/` of the full name.
    pub fn short_name(&self) -> String {
        short_type_name(self.type_name)
    }

    /// The full `ros2msg` schema text: this type's `.msg` text, then for every
    /// type it uses, recursively and once each (depth first, in field order), a
    /// line of 80 `=`, a line `MSG: pkg/Type` and that type's `.msg` text.
    pub fn schema_text(&self) -> String {
        let mut text = String::with_capacity(1024);
        text.push_str(self.definition.trim_end());
        text.push('\n');
        let mut seen = vec![self.type_name];
        append_dependencies(self, &mut seen, &mut text);
        text
    }
}

/// `pkg/msg/Type` -> `pkg/Type` (names without `/msg/` are returned as they are).
pub fn short_type_name(type_name: &str) -> String {
    type_name.replacen("/msg/", "/", 1)
}

/// Appends the blocks of `schema`'s dependencies not yet in `seen`, depth first.
/// Message types cannot contain themselves, so the recursion ends.
fn append_dependencies(schema: &MessageSchema, seen: &mut Vec<&'static str>, text: &mut String) {
    for dependency in (schema.dependencies)() {
        if seen.contains(&dependency.type_name) {
            continue;
        }
        seen.push(dependency.type_name);
        text.push_str(SCHEMA_SEPARATOR);
        text.push_str("\nMSG: ");
        text.push_str(&dependency.short_name());
        text.push('\n');
        text.push_str(dependency.definition.trim_end());
        text.push('\n');
        append_dependencies(&dependency, seen, text);
    }
}

/// serde for `int8[]` as `Vec<i8>`: one byte block in CDR (the same bytes as an
/// element-wise sequence, without a serde call per element), a plain list of
/// numbers in human-readable formats.
pub(crate) mod int8_sequence {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    /// Serialises `data` as bytes (binary formats) or a list of numbers.
    pub fn serialize<S: Serializer>(data: &[i8], serializer: S) -> Result<S::Ok, S::Error> {
        if serializer.is_human_readable() {
            data.serialize(serializer)
        } else {
            let bytes: Vec<u8> = data.iter().map(|&v| v as u8).collect();
            serializer.serialize_bytes(&bytes)
        }
    }

    /// The inverse of [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(deserializer: D) -> Result<Vec<i8>, D::Error> {
        if deserializer.is_human_readable() {
            Vec::<i8>::deserialize(deserializer)
        } else {
            let bytes = serde_bytes::ByteBuf::deserialize(deserializer)?;
            Ok(bytes.into_vec().into_iter().map(|b| b as i8).collect())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeSet;

    /// Every type in the module, as schemas.
    fn all_schemas() -> Vec<MessageSchema> {
        use super::{
            builtin_interfaces as bi, geometry_msgs as gm, grid_map_msgs as gmm, hexnav_msgs as hx,
            nav_msgs as nm, sensor_msgs as sm, std_msgs as st, tf2_msgs as tf,
        };
        vec![
            MessageSchema::of::<bi::Time>(),
            MessageSchema::of::<bi::Duration>(),
            MessageSchema::of::<st::Header>(),
            MessageSchema::of::<st::MultiArrayDimension>(),
            MessageSchema::of::<st::MultiArrayLayout>(),
            MessageSchema::of::<st::Float32MultiArray>(),
            MessageSchema::of::<gm::Point>(),
            MessageSchema::of::<gm::Quaternion>(),
            MessageSchema::of::<gm::Pose>(),
            MessageSchema::of::<gm::PoseStamped>(),
            MessageSchema::of::<gm::PoseWithCovariance>(),
            MessageSchema::of::<gm::Vector3>(),
            MessageSchema::of::<gm::Twist>(),
            MessageSchema::of::<gm::TwistWithCovariance>(),
            MessageSchema::of::<gm::Transform>(),
            MessageSchema::of::<gm::TransformStamped>(),
            MessageSchema::of::<sm::PointField>(),
            MessageSchema::of::<sm::PointCloud2>(),
            MessageSchema::of::<sm::JointState>(),
            MessageSchema::of::<nm::Odometry>(),
            MessageSchema::of::<nm::Path>(),
            MessageSchema::of::<nm::MapMetaData>(),
            MessageSchema::of::<nm::OccupancyGrid>(),
            MessageSchema::of::<tf::TFMessage>(),
            MessageSchema::of::<gmm::GridMapInfo>(),
            MessageSchema::of::<gmm::GridMap>(),
            MessageSchema::of::<hx::GaitCommand>(),
            MessageSchema::of::<hx::GaitPlan>(),
            MessageSchema::of::<hx::NavigatorStatus>(),
        ]
    }

    const PRIMITIVES: &[&str] = &[
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
        "uint32", "int64", "uint64", "string", "wstring",
    ];

    /// The message types a `.msg` text's fields name, resolved to full names
    /// (`pkg/msg/Type`; a bare `Type` is in `package`).
    fn referenced_types(definition: &str, package: &str) -> BTreeSet<String> {
        let mut types = BTreeSet::new();
        for line in definition.lines() {
            let line = line.split('#').next().unwrap_or("").trim();
            let Some(field_type) = line.split_whitespace().next() else {
                continue;
            };
            let base = field_type.split(['[', '<']).next().unwrap_or(field_type);
            if PRIMITIVES.contains(&base) {
                continue;
            }
            let full = match base.split_once('/') {
                Some((pkg, name)) => format!("{pkg}/msg/{name}"),
                None => format!("{package}/msg/{base}"),
            };
            types.insert(full);
        }
        types
    }

    #[test]
    fn dependencies_are_exactly_the_types_the_definition_names() {
        for schema in all_schemas() {
            let package = schema.type_name.split('/').next().unwrap();
            let named = referenced_types(schema.definition, package);
            let declared: Vec<&str> = (schema.dependencies)()
                .iter()
                .map(|d| d.type_name)
                .collect();
            let declared_set: BTreeSet<String> = declared.iter().map(|s| s.to_string()).collect();
            assert_eq!(named, declared_set, "{}", schema.type_name);
            assert_eq!(declared.len(), declared_set.len(), "{}", schema.type_name);
        }
    }

    #[test]
    fn type_names_are_pkg_msg_type() {
        let mut names = BTreeSet::new();
        for schema in all_schemas() {
            let parts: Vec<&str> = schema.type_name.split('/').collect();
            assert_eq!(parts.len(), 3, "{}", schema.type_name);
            assert_eq!(parts[1], "msg", "{}", schema.type_name);
            assert!(names.insert(schema.type_name), "{} twice", schema.type_name);
        }
    }

    #[test]
    fn schema_text_lists_every_nested_type_once() {
        for schema in all_schemas() {
            let text = schema.schema_text();
            let blocks: Vec<&str> = text.split(SCHEMA_SEPARATOR).collect();
            assert!(blocks[0].starts_with(schema.definition.trim_end()));
            let mut seen = BTreeSet::new();
            for block in &blocks[1..] {
                let name = block
                    .strip_prefix("\nMSG: ")
                    .and_then(|rest| rest.lines().next())
                    .unwrap_or_else(|| panic!("{}: bad block {block:?}", schema.type_name));
                assert!(seen.insert(name.to_string()), "{name} twice");
            }
            // Every type named anywhere in the text has a block.
            let mut expected = BTreeSet::new();
            let mut stack = vec![schema];
            while let Some(s) = stack.pop() {
                for d in (s.dependencies)() {
                    if expected.insert(d.short_name()) {
                        stack.push(d);
                    }
                }
            }
            assert_eq!(seen, expected, "{}", schema.type_name);
        }
    }

    #[test]
    fn schema_text_of_a_leaf_is_its_definition() {
        let text = builtin_interfaces::Time::schema_text();
        assert_eq!(
            text,
            format!("{}\n", builtin_interfaces::Time::DEFINITION.trim_end())
        );
        assert!(!text.contains("MSG:"));
    }

    #[test]
    fn short_names_drop_msg() {
        assert_eq!(
            short_type_name("sensor_msgs/msg/PointCloud2"),
            "sensor_msgs/PointCloud2"
        );
        assert_eq!(short_type_name("std_msgs/Header"), "std_msgs/Header");
    }

    #[test]
    fn int8_sequence_is_a_byte_block_in_cdr_and_numbers_in_json() {
        let grid = nav_msgs::OccupancyGrid {
            data: vec![-1, 0, 100, 127, -128],
            ..Default::default()
        };
        let bytes = encode(&grid);
        assert_eq!(
            &bytes[bytes.len() - 9..],
            &[5, 0, 0, 0, 0xff, 0, 100, 127, 0x80]
        );
        assert_eq!(decode::<nav_msgs::OccupancyGrid>(&bytes).unwrap(), grid);
        let json = serde_json::to_value(&grid).unwrap();
        assert_eq!(json["data"], serde_json::json!([-1, 0, 100, 127, -128]));
        let back: nav_msgs::OccupancyGrid = serde_json::from_value(json).unwrap();
        assert_eq!(back, grid);
    }
}
