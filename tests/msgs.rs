//! The wire message types against their definitions.
//!
//! - hexnav's own `.msg` files in `msg/` and the Rust structs agree field by
//!   field (names, order, types) and constant by constant;
//! - for every type, the bytes `encode` produces are exactly what an
//!   independent reader driven only by the type's `schema_text` finds: each
//!   field in `.msg` order, of the `.msg` type, at CDR alignment, with the
//!   value the struct holds (so the schema texts of the standard types also
//!   match the Rust layouts);
//! - round trips in both byte orders, and no panic on any input bytes.

use std::collections::HashMap;
use std::fmt;

use byteorder::BigEndian;
use hexnav::msgs::{
    builtin_interfaces::{Duration, Time},
    decode, encode,
    geometry_msgs::{
        Point, Pose, PoseStamped, PoseWithCovariance, Quaternion, Transform, TransformStamped,
        Twist, TwistWithCovariance, Vector3,
    },
    grid_map_msgs::{GridMap, GridMapInfo},
    hexnav_msgs::{GaitCommand, GaitPlan, NavigatorStatus},
    nav_msgs::{MapMetaData, OccupancyGrid, Odometry, Path},
    sensor_msgs::{PointCloud2, PointField},
    std_msgs::{Float32MultiArray, Header, MultiArrayDimension, MultiArrayLayout},
    tf2_msgs::TFMessage,
    RosMessage, WireError, CDR_BE_HEADER, SCHEMA_SEPARATOR,
};
use proptest::prelude::*;
use serde::de::{Deserialize, Deserializer, MapAccess, SeqAccess, Visitor};

// ---------------------------------------------------------------------------
// A `.msg` parser (independent of the crate's).

#[derive(Debug, Clone, PartialEq)]
struct FieldDef {
    /// The type as written, e.g. `float64[36]`, `GaitCommand[]`.
    ty: String,
    name: String,
}

#[derive(Debug, Clone, PartialEq)]
struct ConstantDef {
    ty: String,
    name: String,
    value: String,
}

#[derive(Debug, Default, PartialEq)]
struct MsgDef {
    fields: Vec<FieldDef>,
    constants: Vec<ConstantDef>,
}

/// Fields and constants of one `.msg` text, comments dropped. (No string
/// constants here, so `#` always starts a comment.)
fn parse_msg(text: &str) -> MsgDef {
    let mut def = MsgDef::default();
    for line in text.lines() {
        let line = line.split('#').next().unwrap().trim();
        if line.is_empty() {
            continue;
        }
        let (ty, rest) = line
            .split_once(char::is_whitespace)
            .unwrap_or_else(|| panic!("no name in {line:?}"));
        let rest = rest.trim();
        if let Some((name, value)) = rest.split_once('=') {
            def.constants.push(ConstantDef {
                ty: ty.to_string(),
                name: name.trim().to_string(),
                value: value.trim().to_string(),
            });
        } else {
            // `float64 w 1`: a field with a default value.
            let name = rest.split_whitespace().next().unwrap();
            def.fields.push(FieldDef {
                ty: ty.to_string(),
                name: name.to_string(),
            });
        }
    }
    def
}

/// A `ros2msg` schema text split into `pkg/Type -> fields`, with the name of
/// the top-level type.
struct Schema {
    top: String,
    types: HashMap<String, Vec<FieldDef>>,
}

fn parse_schema(top_type_name: &str, text: &str) -> Schema {
    let top = top_type_name.replacen("/msg/", "/", 1);
    let mut blocks = vec![(top.clone(), String::new())];
    let mut lines = text.lines();
    while let Some(line) = lines.next() {
        if line == SCHEMA_SEPARATOR {
            let msg_line = lines.next().expect("a MSG: line after the separator");
            let name = msg_line
                .strip_prefix("MSG: ")
                .unwrap_or_else(|| panic!("expected MSG:, got {msg_line:?}"));
            blocks.push((name.to_string(), String::new()));
        } else {
            let block = &mut blocks.last_mut().unwrap().1;
            block.push_str(line);
            block.push('\n');
        }
    }
    let mut types = HashMap::new();
    for (name, text) in blocks {
        let fields = parse_msg(&text).fields;
        assert!(
            types.insert(name.clone(), fields).is_none(),
            "{top_type_name}: {name} has two blocks"
        );
    }
    Schema { top, types }
}

// ---------------------------------------------------------------------------
// An order-preserving value tree, read from JSON text or from CDR bytes.

#[derive(Debug, Clone, PartialEq)]
enum Ordered {
    Bool(bool),
    Num(f64),
    Str(String),
    List(Vec<Ordered>),
    Object(Vec<(String, Ordered)>),
}

impl Ordered {
    fn keys(&self) -> Vec<&str> {
        match self {
            Ordered::Object(entries) => entries.iter().map(|(k, _)| k.as_str()).collect(),
            other => panic!("not an object: {other:?}"),
        }
    }
}

impl<'de> Deserialize<'de> for Ordered {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct OrderedVisitor;
        impl<'de> Visitor<'de> for OrderedVisitor {
            type Value = Ordered;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("JSON")
            }
            fn visit_bool<E>(self, v: bool) -> Result<Ordered, E> {
                Ok(Ordered::Bool(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Ordered, E> {
                Ok(Ordered::Num(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Ordered, E> {
                Ok(Ordered::Num(v as f64))
            }
            fn visit_f64<E>(self, v: f64) -> Result<Ordered, E> {
                Ok(Ordered::Num(v))
            }
            fn visit_str<E>(self, v: &str) -> Result<Ordered, E> {
                Ok(Ordered::Str(v.to_string()))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Ordered, A::Error> {
                let mut items = Vec::new();
                while let Some(item) = seq.next_element()? {
                    items.push(item);
                }
                Ok(Ordered::List(items))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Ordered, A::Error> {
                let mut entries = Vec::new();
                while let Some((k, v)) = map.next_entry::<String, Ordered>()? {
                    entries.push((k, v));
                }
                Ok(Ordered::Object(entries))
            }
        }
        deserializer.deserialize_any(OrderedVisitor)
    }
}

/// `value` as serde_json writes it, with field order kept.
fn json_tree<T: serde::Serialize>(value: &T) -> Ordered {
    serde_json::from_str(&serde_json::to_string(value).unwrap()).unwrap()
}

/// Reads a little-endian CDR body field by field as the schema says.
struct SchemaReader<'a> {
    schema: &'a Schema,
    body: &'a [u8],
    pos: usize,
}

impl SchemaReader<'_> {
    fn take(&mut self, n: usize) -> &[u8] {
        assert!(
            self.pos + n <= self.body.len(),
            "schema reads past the end of the bytes"
        );
        let bytes = &self.body[self.pos..self.pos + n];
        self.pos += n;
        bytes
    }

    fn align(&mut self, n: usize) {
        let pad = (n - self.pos % n) % n;
        let padding = self.take(pad);
        assert!(padding.iter().all(|&b| b == 0), "nonzero padding");
    }

    fn u32(&mut self) -> u32 {
        self.align(4);
        u32::from_le_bytes(self.take(4).try_into().unwrap())
    }

    fn primitive(&mut self, ty: &str) -> Option<Ordered> {
        macro_rules! num {
            ($t:ty) => {{
                let n = std::mem::size_of::<$t>();
                self.align(n);
                Ordered::Num(<$t>::from_le_bytes(self.take(n).try_into().unwrap()) as f64)
            }};
        }
        Some(match ty {
            "bool" => match self.take(1)[0] {
                0 => Ordered::Bool(false),
                1 => Ordered::Bool(true),
                b => panic!("bool {b}"),
            },
            "int8" => num!(i8),
            "uint8" | "byte" | "char" => num!(u8),
            "int16" => num!(i16),
            "uint16" => num!(u16),
            "int32" => num!(i32),
            "uint32" => num!(u32),
            "int64" => num!(i64),
            "uint64" => num!(u64),
            "float32" => num!(f32),
            "float64" => num!(f64),
            "string" => {
                let len = self.u32() as usize;
                let bytes = self.take(len);
                let (nul, text) = bytes.split_last().expect("string length includes the NUL");
                assert_eq!(*nul, 0, "string ends in NUL");
                Ordered::Str(String::from_utf8(text.to_vec()).unwrap())
            }
            _ => return None,
        })
    }

    fn message(&mut self, type_name: &str) -> Ordered {
        let fields = self
            .schema
            .types
            .get(type_name)
            .unwrap_or_else(|| panic!("no block for {type_name} in the schema text"))
            .clone();
        let package = type_name.split('/').next().unwrap();
        let mut entries = Vec::new();
        for field in fields {
            let (base, count) = match field.ty.split_once('[') {
                None => (field.ty.as_str(), None),
                Some((base, rest)) => {
                    let size = rest.strip_suffix(']').unwrap();
                    let count = if size.is_empty() {
                        self.u32() as usize
                    } else {
                        size.parse().unwrap()
                    };
                    (base, Some(count))
                }
            };
            let value = match count {
                None => self.value(base, package),
                Some(n) => Ordered::List((0..n).map(|_| self.value(base, package)).collect()),
            };
            entries.push((field.name, value));
        }
        Ordered::Object(entries)
    }

    fn value(&mut self, base: &str, package: &str) -> Ordered {
        if let Some(v) = self.primitive(base) {
            return v;
        }
        let resolved = if base.contains('/') {
            base.replacen("/msg/", "/", 1)
        } else {
            format!("{package}/{base}")
        };
        self.message(&resolved)
    }
}

/// Walks `T`'s encoding with `T::schema_text()` alone, checks that it uses
/// every byte, and returns what it read.
fn read_by_schema<T: RosMessage>(message: &T) -> Ordered {
    let bytes = encode(message);
    assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
    let schema = parse_schema(T::TYPE_NAME, &T::schema_text());
    let mut reader = SchemaReader {
        schema: &schema,
        body: &bytes[4..],
        pos: 0,
    };
    let value = reader.message(&schema.top);
    assert_eq!(
        reader.pos,
        bytes.len() - 4,
        "{}: bytes left over",
        T::TYPE_NAME
    );
    value
}

// ---------------------------------------------------------------------------
// The Rust side's field names and ROS types, recorded by a serde serializer.

/// What serialising a value shows of its type: its ROS type (`float32`,
/// `string`, `Pose[]`, `float64[36]`; a struct by its Rust name, which is the
/// ROS type's name) and, for a struct, its fields in order.
#[derive(Debug)]
struct Recorded {
    ty: String,
    fields: Vec<(String, String)>,
}

impl Recorded {
    fn leaf(ty: &str) -> Self {
        Recorded {
            ty: ty.to_string(),
            fields: Vec::new(),
        }
    }
}

#[derive(Debug)]
struct Unsupported(String);

impl fmt::Display for Unsupported {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Unsupported {}

impl serde::ser::Error for Unsupported {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Unsupported(msg.to_string())
    }
}

struct TypeOf;

struct SeqType {
    fixed: Option<usize>,
    element: Option<String>,
}

struct StructType {
    name: &'static str,
    fields: Vec<(String, String)>,
}

macro_rules! leaf {
    ($($method:ident: $t:ty => $ros:literal),* $(,)?) => {
        $(fn $method(self, _: $t) -> Result<Recorded, Unsupported> {
            Ok(Recorded::leaf($ros))
        })*
    };
}

macro_rules! unsupported {
    ($($what:literal),*) => {
        Err(Unsupported(format!("no ROS type for {}", [$($what),*].join(""))))
    };
}

impl serde::Serializer for TypeOf {
    type Ok = Recorded;
    type Error = Unsupported;
    type SerializeSeq = SeqType;
    type SerializeTuple = SeqType;
    type SerializeTupleStruct = serde::ser::Impossible<Recorded, Unsupported>;
    type SerializeTupleVariant = serde::ser::Impossible<Recorded, Unsupported>;
    type SerializeMap = serde::ser::Impossible<Recorded, Unsupported>;
    type SerializeStruct = StructType;
    type SerializeStructVariant = serde::ser::Impossible<Recorded, Unsupported>;

    leaf!(
        serialize_bool: bool => "bool",
        serialize_i8: i8 => "int8",
        serialize_i16: i16 => "int16",
        serialize_i32: i32 => "int32",
        serialize_i64: i64 => "int64",
        serialize_u8: u8 => "uint8",
        serialize_u16: u16 => "uint16",
        serialize_u32: u32 => "uint32",
        serialize_u64: u64 => "uint64",
        serialize_f32: f32 => "float32",
        serialize_f64: f64 => "float64",
        serialize_str: &str => "string",
        serialize_bytes: &[u8] => "uint8[]",
    );

    fn serialize_char(self, _: char) -> Result<Recorded, Unsupported> {
        unsupported!("char")
    }
    fn serialize_none(self) -> Result<Recorded, Unsupported> {
        unsupported!("Option")
    }
    fn serialize_some<T: ?Sized + serde::Serialize>(self, _: &T) -> Result<Recorded, Unsupported> {
        unsupported!("Option")
    }
    fn serialize_unit(self) -> Result<Recorded, Unsupported> {
        unsupported!("()")
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<Recorded, Unsupported> {
        unsupported!("a unit struct")
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
    ) -> Result<Recorded, Unsupported> {
        unsupported!("an enum")
    }
    fn serialize_newtype_struct<T: ?Sized + serde::Serialize>(
        self,
        _: &'static str,
        _: &T,
    ) -> Result<Recorded, Unsupported> {
        unsupported!("a newtype")
    }
    fn serialize_newtype_variant<T: ?Sized + serde::Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<Recorded, Unsupported> {
        unsupported!("an enum")
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<SeqType, Unsupported> {
        Ok(SeqType {
            fixed: None,
            element: None,
        })
    }
    fn serialize_tuple(self, len: usize) -> Result<SeqType, Unsupported> {
        Ok(SeqType {
            fixed: Some(len),
            element: None,
        })
    }
    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleStruct, Unsupported> {
        unsupported!("a tuple struct")
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, Unsupported> {
        unsupported!("an enum")
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Unsupported> {
        unsupported!("a map")
    }
    fn serialize_struct(self, name: &'static str, _: usize) -> Result<StructType, Unsupported> {
        Ok(StructType {
            name,
            fields: Vec::new(),
        })
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, Unsupported> {
        unsupported!("an enum")
    }
    // `int8[]` takes its list-of-numbers path here, as in JSON.
    fn is_human_readable(&self) -> bool {
        true
    }
}

impl SeqType {
    fn add<T: ?Sized + serde::Serialize>(&mut self, value: &T) -> Result<(), Unsupported> {
        let ty = value.serialize(TypeOf)?.ty;
        match &self.element {
            None => self.element = Some(ty),
            Some(first) if *first == ty => {}
            Some(first) => return Err(Unsupported(format!("mixed sequence {first} / {ty}"))),
        }
        Ok(())
    }

    fn finish(self) -> Result<Recorded, Unsupported> {
        // An empty sequence shows no element type: "?".
        let element = self.element.unwrap_or_else(|| "?".to_string());
        let size = self.fixed.map(|n| n.to_string()).unwrap_or_default();
        Ok(Recorded::leaf(&format!("{element}[{size}]")))
    }
}

impl serde::ser::SerializeSeq for SeqType {
    type Ok = Recorded;
    type Error = Unsupported;
    fn serialize_element<T: ?Sized + serde::Serialize>(
        &mut self,
        v: &T,
    ) -> Result<(), Unsupported> {
        self.add(v)
    }
    fn end(self) -> Result<Recorded, Unsupported> {
        self.finish()
    }
}

impl serde::ser::SerializeTuple for SeqType {
    type Ok = Recorded;
    type Error = Unsupported;
    fn serialize_element<T: ?Sized + serde::Serialize>(
        &mut self,
        v: &T,
    ) -> Result<(), Unsupported> {
        self.add(v)
    }
    fn end(self) -> Result<Recorded, Unsupported> {
        self.finish()
    }
}

impl serde::ser::SerializeStruct for StructType {
    type Ok = Recorded;
    type Error = Unsupported;
    fn serialize_field<T: ?Sized + serde::Serialize>(
        &mut self,
        key: &'static str,
        value: &T,
    ) -> Result<(), Unsupported> {
        self.fields
            .push((key.to_string(), value.serialize(TypeOf)?.ty));
        Ok(())
    }
    fn end(self) -> Result<Recorded, Unsupported> {
        Ok(Recorded {
            ty: self.name.to_string(),
            fields: self.fields,
        })
    }
}

/// `(name, type)` of each field of `T`'s `.msg` text, message types by their
/// bare name (`std_msgs/Header` -> `Header`), as [`TypeOf`] records them.
fn definition_fields<T: RosMessage>() -> Vec<(String, String)> {
    parse_msg(T::DEFINITION)
        .fields
        .into_iter()
        .map(|f| {
            let ty = match f.ty.rsplit_once('/') {
                Some((_, bare)) => bare.to_string(),
                None => f.ty,
            };
            (f.name, ty)
        })
        .collect()
}

// ---------------------------------------------------------------------------
// Samples: every field set, every sequence non-empty, values exact in f32,
// hexnav's integers too wide for a narrower type.

fn time() -> Time {
    Time::new(1_765_432_100, 250_000_000)
}

fn header(frame: &str) -> Header {
    Header::new(time(), frame)
}

fn point() -> Point {
    Point {
        x: 1.5,
        y: -2.25,
        z: 0.125,
    }
}

fn quaternion() -> Quaternion {
    Quaternion {
        x: 0.0625,
        y: -0.125,
        z: 0.5,
        w: 0.75,
    }
}

fn pose() -> Pose {
    Pose {
        position: point(),
        orientation: quaternion(),
    }
}

fn covariance(scale: f64) -> [f64; 36] {
    std::array::from_fn(|i| i as f64 * scale)
}

fn vector3() -> Vector3 {
    Vector3 {
        x: 0.5,
        y: 1.0,
        z: -4.0,
    }
}

fn twist() -> Twist {
    Twist {
        linear: vector3(),
        angular: Vector3 {
            x: 0.0,
            y: 0.25,
            z: 8.0,
        },
    }
}

fn transform_stamped() -> TransformStamped {
    TransformStamped {
        header: header("odom"),
        child_frame_id: "base_link".into(),
        transform: Transform {
            translation: vector3(),
            rotation: quaternion(),
        },
    }
}

fn point_field(name: &str, offset: u32) -> PointField {
    PointField {
        name: name.into(),
        offset,
        datatype: PointField::FLOAT32,
        count: 1,
    }
}

fn point_cloud() -> PointCloud2 {
    PointCloud2 {
        header: header("lidar"),
        height: 1,
        width: 2,
        fields: vec![
            point_field("x", 0),
            point_field("y", 4),
            point_field("z", 8),
        ],
        is_bigendian: false,
        point_step: 12,
        row_step: 24,
        data: (0..24).map(|i| (i * 11) as u8).collect(),
        is_dense: true,
    }
}

fn odometry() -> Odometry {
    Odometry {
        header: header("odom"),
        child_frame_id: "base_link".into(),
        pose: PoseWithCovariance {
            pose: pose(),
            covariance: covariance(0.5),
        },
        twist: TwistWithCovariance {
            twist: twist(),
            covariance: covariance(-0.25),
        },
    }
}

fn multi_array(values: &[f32]) -> Float32MultiArray {
    Float32MultiArray {
        layout: MultiArrayLayout {
            dim: vec![
                MultiArrayDimension {
                    label: "column_index".into(),
                    size: 2,
                    stride: values.len() as u32,
                },
                MultiArrayDimension {
                    label: "row_index".into(),
                    size: values.len() as u32 / 2,
                    stride: values.len() as u32 / 2,
                },
            ],
            data_offset: 0,
        },
        data: values.to_vec(),
    }
}

fn grid_map() -> GridMap {
    GridMap {
        header: header("map"),
        info: GridMapInfo {
            resolution: 0.2,
            length_x: 0.4,
            length_y: 0.6,
            pose: pose(),
        },
        layers: vec!["elevation".into(), "traversability".into()],
        basic_layers: vec!["elevation".into()],
        data: vec![
            multi_array(&[0.5, 1.5, -2.0, 0.0, 3.25, 7.0]),
            multi_array(&[1.0, 0.0, 0.5, 0.25, 0.125, 1.0]),
        ],
        outer_start_index: 1,
        inner_start_index: 2,
    }
}

fn gait_command(direction: u8) -> GaitCommand {
    GaitCommand {
        direction,
        gait: 2,
        direction_in_body_rad: 0.75,
        step_length_m: 0.125,
        step_height_m: 0.0625,
        rise_m: 0.03125,
        cycles: 70_003,
        distance_m: 0.375,
    }
}

fn gait_plan() -> GaitPlan {
    GaitPlan {
        header: header("map"),
        commands: vec![gait_command(GaitCommand::DIRECTION_NE), gait_command(7)],
        poses: vec![pose(), Pose::default(), pose()],
    }
}

fn navigator_status() -> NavigatorStatus {
    NavigatorStatus {
        header: header("map"),
        state: NavigatorStatus::GOAL_CLIPPED,
        reason: "goal (50.0, 3.0) is outside the 40 m window".into(),
        planning_time_ms: 12.5,
        iterations: 100_041,
        path_cells: 65_624,
        distance_to_goal_m: 17.75,
        cycles_to_goal: 70_140,
        goal: point(),
    }
}

/// Runs `$check` on a sample and on the default value of every type.
macro_rules! for_every_type {
    ($check:ident) => {
        $check(&time());
        $check(&Duration::new(-2, 300_000_000));
        $check(&header("map"));
        $check(&multi_array(&[1.0, 2.0]).layout.dim[0]);
        $check(&multi_array(&[1.0, 2.0]).layout);
        $check(&multi_array(&[1.0, 2.0, 3.0, 4.0]));
        $check(&point());
        $check(&quaternion());
        $check(&pose());
        $check(&PoseStamped {
            header: header("ab"),
            pose: pose(),
        });
        $check(&odometry().pose);
        $check(&vector3());
        $check(&twist());
        $check(&odometry().twist);
        $check(&transform_stamped().transform);
        $check(&transform_stamped());
        $check(&point_field("intensity", 12));
        $check(&point_cloud());
        $check(&odometry());
        $check(&Path {
            header: header("map"),
            poses: vec![
                PoseStamped {
                    header: header("map"),
                    pose: pose(),
                },
                PoseStamped::default(),
            ],
        });
        $check(&MapMetaData {
            map_load_time: time(),
            resolution: 0.25,
            width: 3,
            height: 2,
            origin: pose(),
        });
        $check(&OccupancyGrid {
            header: header("map"),
            info: MapMetaData {
                map_load_time: time(),
                resolution: 0.25,
                width: 3,
                height: 2,
                origin: pose(),
            },
            data: vec![0, 100, -1, 50, 0, -128],
        });
        $check(&TFMessage {
            transforms: vec![transform_stamped(), TransformStamped::default()],
        });
        $check(&grid_map().info);
        $check(&grid_map());
        $check(&gait_command(4));
        $check(&gait_plan());
        $check(&navigator_status());

        $check(&Time::default());
        $check(&Duration::default());
        $check(&Header::default());
        $check(&MultiArrayDimension::default());
        $check(&MultiArrayLayout::default());
        $check(&Float32MultiArray::default());
        $check(&Point::default());
        $check(&Quaternion::default());
        $check(&Pose::default());
        $check(&PoseStamped::default());
        $check(&PoseWithCovariance::default());
        $check(&Vector3::default());
        $check(&Twist::default());
        $check(&TwistWithCovariance::default());
        $check(&Transform::default());
        $check(&TransformStamped::default());
        $check(&PointField::default());
        $check(&PointCloud2::default());
        $check(&Odometry::default());
        $check(&Path::default());
        $check(&MapMetaData::default());
        $check(&OccupancyGrid::default());
        $check(&TFMessage::default());
        $check(&GridMapInfo::default());
        $check(&GridMap::default());
        $check(&GaitCommand::default());
        $check(&GaitPlan::default());
        $check(&NavigatorStatus::default());
    };
}

// ---------------------------------------------------------------------------
// hexnav_msgs: the `.msg` files and the structs.

fn msg_file(name: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("msg")
        .join(format!("{name}.msg"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The `.msg` file of `T`, its `DEFINITION` and its serde field order agree;
/// its constants are `constants`.
fn check_against_msg_file<T: RosMessage + Default>(constants: &[(&str, &str, u8)]) {
    let name = T::TYPE_NAME.rsplit('/').next().unwrap();
    let file = parse_msg(&msg_file(name));
    assert_eq!(
        file,
        parse_msg(T::DEFINITION),
        "{name}: DEFINITION differs from msg/{name}.msg"
    );
    let file_names: Vec<&str> = file.fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        json_tree(&T::default()).keys(),
        file_names,
        "{name}: struct fields vs .msg fields"
    );
    let file_constants: Vec<(&str, &str, String)> = file
        .constants
        .iter()
        .map(|c| (c.ty.as_str(), c.name.as_str(), c.value.clone()))
        .collect();
    let rust_constants: Vec<(&str, &str, String)> = constants
        .iter()
        .map(|&(ty, name, value)| (ty, name, value.to_string()))
        .collect();
    assert_eq!(file_constants, rust_constants, "{name}: constants");
}

#[test]
fn gait_command_matches_its_msg_file() {
    check_against_msg_file::<GaitCommand>(&[
        ("uint8", "DIRECTION_E", GaitCommand::DIRECTION_E),
        ("uint8", "DIRECTION_NE", GaitCommand::DIRECTION_NE),
        ("uint8", "DIRECTION_N", GaitCommand::DIRECTION_N),
        ("uint8", "DIRECTION_NW", GaitCommand::DIRECTION_NW),
        ("uint8", "DIRECTION_W", GaitCommand::DIRECTION_W),
        ("uint8", "DIRECTION_SW", GaitCommand::DIRECTION_SW),
        ("uint8", "DIRECTION_S", GaitCommand::DIRECTION_S),
        ("uint8", "DIRECTION_SE", GaitCommand::DIRECTION_SE),
    ]);
    // The types, field by field, in order.
    let fields: Vec<(String, String)> = parse_msg(&msg_file("GaitCommand"))
        .fields
        .into_iter()
        .map(|f| (f.ty, f.name))
        .collect();
    let expected = [
        ("uint8", "direction"),
        ("uint8", "gait"),
        ("float32", "direction_in_body_rad"),
        ("float32", "step_length_m"),
        ("float32", "step_height_m"),
        ("float32", "rise_m"),
        ("uint32", "cycles"),
        ("float32", "distance_m"),
    ];
    let expected: Vec<(String, String)> = expected
        .iter()
        .map(|(t, n)| (t.to_string(), n.to_string()))
        .collect();
    assert_eq!(fields, expected);
}

#[test]
fn gait_plan_matches_its_msg_file() {
    check_against_msg_file::<GaitPlan>(&[]);
}

#[test]
fn navigator_status_matches_its_msg_file() {
    check_against_msg_file::<NavigatorStatus>(&[
        ("uint8", "IDLE", NavigatorStatus::IDLE),
        ("uint8", "PLANNING", NavigatorStatus::PLANNING),
        ("uint8", "FOLLOWING", NavigatorStatus::FOLLOWING),
        ("uint8", "REACHED", NavigatorStatus::REACHED),
        ("uint8", "NO_PATH", NavigatorStatus::NO_PATH),
        ("uint8", "STALE_INPUT", NavigatorStatus::STALE_INPUT),
        ("uint8", "GOAL_CLIPPED", NavigatorStatus::GOAL_CLIPPED),
        ("uint8", "FAULT", NavigatorStatus::FAULT),
    ]);
}

#[test]
fn every_gait_command_field_has_a_unit_comment() {
    for line in msg_file("GaitCommand").lines() {
        let code = line.split('#').next().unwrap().trim();
        if !code.is_empty() && !code.contains('=') {
            let comment = line.split_once('#').map(|(_, c)| c).unwrap_or("");
            assert!(
                comment.contains('[') && comment.contains(']'),
                "no [unit] on {line:?}"
            );
        }
    }
}

#[test]
fn point_field_constants_match_the_definition() {
    let constants = parse_msg(PointField::DEFINITION).constants;
    let expected = [
        ("INT8", PointField::INT8),
        ("UINT8", PointField::UINT8),
        ("INT16", PointField::INT16),
        ("UINT16", PointField::UINT16),
        ("INT32", PointField::INT32),
        ("UINT32", PointField::UINT32),
        ("FLOAT32", PointField::FLOAT32),
        ("FLOAT64", PointField::FLOAT64),
    ];
    let found: Vec<(String, String)> = constants
        .iter()
        .map(|c| (c.name.clone(), c.value.clone()))
        .collect();
    let expected: Vec<(String, String)> = expected
        .iter()
        .map(|(n, v)| (n.to_string(), v.to_string()))
        .collect();
    assert_eq!(found, expected);
}

// ---------------------------------------------------------------------------
// Every type: the bytes against the schema text, round trips.

#[test]
fn every_struct_has_the_fields_and_types_of_its_definition() {
    fn check<T: RosMessage>(message: &T) {
        let recorded = message.serialize(TypeOf).unwrap();
        let expected = definition_fields::<T>();
        assert_eq!(
            recorded.fields.len(),
            expected.len(),
            "{}: {:?}",
            T::TYPE_NAME,
            recorded.fields
        );
        for ((name, ty), (msg_name, msg_ty)) in recorded.fields.iter().zip(&expected) {
            assert_eq!(name, msg_name, "{}", T::TYPE_NAME);
            match ty.strip_prefix("?[") {
                // An empty sequence: only its array suffix shows.
                Some(suffix) => assert!(
                    msg_ty.ends_with(&format!("[{suffix}")),
                    "{}.{name}",
                    T::TYPE_NAME
                ),
                None => assert_eq!(ty, msg_ty, "{}.{name}", T::TYPE_NAME),
            }
        }
        assert_eq!(recorded.ty, T::TYPE_NAME.rsplit('/').next().unwrap());
    }
    for_every_type!(check);
}

#[test]
fn every_encoding_reads_back_by_its_schema_text() {
    fn check<T: RosMessage>(message: &T) {
        assert_eq!(
            read_by_schema(message),
            json_tree(message),
            "{}",
            T::TYPE_NAME
        );
    }
    for_every_type!(check);
}

#[test]
fn every_type_round_trips_in_both_byte_orders() {
    fn check<T: RosMessage + PartialEq + fmt::Debug>(message: &T) {
        let little = encode(message);
        assert_eq!(&decode::<T>(&little).unwrap(), message, "{}", T::TYPE_NAME);
        let mut big = CDR_BE_HEADER.to_vec();
        big.extend(cdr_encoding::to_vec::<T, BigEndian>(message).unwrap());
        assert_eq!(
            &decode::<T>(&big).unwrap(),
            message,
            "{} (big-endian)",
            T::TYPE_NAME
        );
        assert_eq!(big.len(), little.len());
    }
    for_every_type!(check);
}

#[test]
fn every_truncation_of_every_sample_is_an_error() {
    fn check<T: RosMessage + fmt::Debug>(message: &T) {
        let bytes = encode(message);
        for len in 0..bytes.len() {
            assert!(
                decode::<T>(&bytes[..len]).is_err(),
                "{}: {len} bytes",
                T::TYPE_NAME
            );
        }
    }
    for_every_type!(check);
}

#[test]
fn header_bytes_by_hand() {
    let bytes = encode(&Header::new(Time::from_secs_f64(1.5), "map"));
    #[rustfmt::skip]
    let expected: [u8; 20] = [
        0x00, 0x01, 0x00, 0x00,   // encapsulation: CDR little-endian, no options
        0x01, 0x00, 0x00, 0x00,   // stamp.sec = 1
        0x00, 0x65, 0xcd, 0x1d,   // stamp.nanosec = 500_000_000
        0x04, 0x00, 0x00, 0x00,   // frame_id: 4 bytes, NUL included
        b'm', b'a', b'p', 0x00,
    ];
    assert_eq!(bytes, expected);
}

#[test]
fn odometry_layout_by_hand() {
    // Body offsets: stamp 0..8, frame_id length 8..12, "odom\0" 12..17; the
    // child_frame_id length is aligned to 20 (3 bytes of padding), "base_link\0"
    // 24..34; the first f64 (pose.position.x) is aligned to 40 (6 bytes); then
    // 7 + 36 + 6 + 36 f64s follow without gaps. The payload adds 4 to each.
    let bytes = encode(&odometry());
    let body = &bytes[4..];
    assert_eq!(&body[12..17], b"odom\0");
    assert_eq!(&body[17..20], &[0, 0, 0]);
    assert_eq!(&body[20..24], &10u32.to_le_bytes());
    assert_eq!(&body[24..34], b"base_link\0");
    assert_eq!(&body[34..40], &[0; 6]);
    assert_eq!(&body[40..48], &1.5f64.to_le_bytes());
    assert_eq!(body.len(), 40 + (7 + 36 + 6 + 36) * 8);
}

#[test]
fn point_cloud_schema_has_each_nested_type_once() {
    let text = PointCloud2::schema_text();
    assert!(text.starts_with(PointCloud2::DEFINITION.trim_end()));
    for name in [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "sensor_msgs/PointField",
    ] {
        let block = format!("{SCHEMA_SEPARATOR}\nMSG: {name}\n");
        assert_eq!(text.matches(&block).count(), 1, "{name} in\n{text}");
    }
    assert_eq!(text.matches("MSG: ").count(), 3);
    assert_eq!(text.matches(SCHEMA_SEPARATOR).count(), 3);
    // Every separator line is exactly 80 '='.
    for line in text.lines().filter(|l| l.starts_with('=')) {
        assert_eq!(line, "=".repeat(80));
    }
}

#[test]
fn gait_plan_schema_names_hexnav_types() {
    let text = GaitPlan::schema_text();
    for name in [
        "hexnav_msgs/GaitCommand",
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
    ] {
        assert_eq!(
            text.matches(&format!("\nMSG: {name}\n")).count(),
            1,
            "{name}"
        );
    }
    assert_eq!(GaitPlan::TYPE_NAME, "hexnav_msgs/msg/GaitPlan");
    assert_eq!(
        NavigatorStatus::TYPE_NAME,
        "hexnav_msgs/msg/NavigatorStatus"
    );
    assert_eq!(GaitCommand::TYPE_NAME, "hexnav_msgs/msg/GaitCommand");
}

// ---------------------------------------------------------------------------
// Hostile bytes.

/// `bytes` with the 4 bytes before the first occurrence of `after` set to
/// `u32::MAX` (a length prefix claiming four billion elements).
fn huge_prefix_before(mut bytes: Vec<u8>, after: &[u8]) -> Vec<u8> {
    let at = bytes
        .windows(after.len())
        .position(|w| w == after)
        .expect("marker in the bytes");
    bytes[at - 4..at].copy_from_slice(&u32::MAX.to_le_bytes());
    bytes
}

#[test]
fn huge_length_prefixes_are_errors() {
    let cloud = point_cloud();
    // data (uint8[]), fields (PointField[]), a string (frame_id).
    let data_marker = &cloud.data[..4];
    let bytes = huge_prefix_before(encode(&cloud), data_marker);
    assert_eq!(
        decode::<PointCloud2>(&bytes),
        Err(WireError::Truncated {
            type_name: "sensor_msgs/msg/PointCloud2"
        })
    );
    let bytes = huge_prefix_before(encode(&cloud), &[2, 0, 0, 0, b'x', 0]);
    assert!(decode::<PointCloud2>(&bytes).is_err());
    let bytes = huge_prefix_before(encode(&cloud), b"lidar\0");
    assert!(matches!(
        decode::<PointCloud2>(&bytes),
        Err(WireError::Truncated { .. })
    ));

    // string[], Float32MultiArray[], float32[] in a grid map.
    let map = grid_map();
    let bytes = huge_prefix_before(encode(&map), b"elevation\0");
    assert!(decode::<GridMap>(&bytes).is_err());
    let first_floats: Vec<u8> = [0.5f32, 1.5].iter().flat_map(|v| v.to_le_bytes()).collect();
    let bytes = huge_prefix_before(encode(&map), &first_floats);
    assert!(decode::<GridMap>(&bytes).is_err());

    // GaitCommand[] (elements of fixed size).
    let plan = gait_plan();
    let bytes = huge_prefix_before(encode(&plan), &[GaitCommand::DIRECTION_NE, 2]);
    assert!(matches!(
        decode::<GaitPlan>(&bytes),
        Err(WireError::Truncated { .. })
    ));
}

#[test]
fn errors_are_one_line() {
    let errors = [
        decode::<Odometry>(&[]).unwrap_err(),
        decode::<Odometry>(&[0, 3, 0, 0]).unwrap_err(),
        decode::<Odometry>(&[0, 1, 0, 0, 1]).unwrap_err(),
        decode::<PointCloud2>(&[0, 1, 0, 0, 1, 0, 0, 0, 0xff, 0]).unwrap_err(),
    ];
    for error in errors {
        let text = error.to_string();
        assert!(!text.contains('\n'), "{text}");
        assert!(text.starts_with("nav_msgs/msg/Odometry") || text.starts_with("sensor_msgs"));
    }
}

proptest! {
    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let _ = decode::<PointCloud2>(&bytes);
        let _ = decode::<Odometry>(&bytes);
        let _ = decode::<GridMap>(&bytes);
        let _ = decode::<GaitPlan>(&bytes);
    }

    #[test]
    fn random_bodies_never_panic(body in proptest::collection::vec(any::<u8>(), 0..600), big_endian: bool) {
        let mut bytes = vec![0, u8::from(!big_endian), 0, 0];
        bytes.extend(body);
        let _ = decode::<PointCloud2>(&bytes);
        let _ = decode::<Odometry>(&bytes);
    }

    #[test]
    fn corrupted_messages_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        cut in any::<prop::sample::Index>(),
    ) {
        for mut bytes in [encode(&point_cloud()), encode(&odometry())] {
            for (index, value) in &edits {
                let i = index.index(bytes.len());
                bytes[i] = *value;
            }
            let len = cut.index(bytes.len() + 1);
            let _ = decode::<PointCloud2>(&bytes[..len]);
            let _ = decode::<Odometry>(&bytes[..len]);
            let _ = decode::<PointCloud2>(&bytes);
            let _ = decode::<Odometry>(&bytes);
        }
    }
}
