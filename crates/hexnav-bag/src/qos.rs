//! The offered QoS profiles rosbag2 keeps per topic, as the YAML text it
//! stores in the MCAP channel metadata (`offered_qos_profiles`) and in
//! `metadata.yaml`.
//!
//! The text uses the integer policy codes of rosbag2 metadata versions up to
//! 8 (rmw's enums: history 1 = keep last, 2 = keep all; reliability 1 =
//! reliable, 2 = best effort; durability 1 = transient local, 2 = volatile;
//! liveliness 1 = automatic). That is what rosbag2 expects in an MCAP file
//! without a `rosbag2` metadata record and in a version-5 `metadata.yaml`,
//! which is what [`BagWriter`](super::BagWriter) writes; Jazzy and Python
//! `rosbags` read it too. Durations are written as rmw's "infinite", as a
//! recorder writes what it discovered from a default publisher.

use std::fmt::Write as _;

/// rmw's `RMW_DURATION_INFINITE`: seconds and nanoseconds.
const INFINITE_S_NS: (u64, u64) = (9_223_372_036, 854_775_807);

/// History policy of a QoS profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QosHistory {
    /// Keep the last `depth` samples.
    KeepLast {
        /// Queue depth.
        depth: u32,
    },
    /// Keep every sample.
    KeepAll,
}

/// Reliability policy of a QoS profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QosReliability {
    /// Resend until delivered.
    Reliable,
    /// Send once.
    BestEffort,
}

/// Durability policy of a QoS profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QosDurability {
    /// Only subscribers present at publication get a sample.
    Volatile,
    /// Late subscribers get the last samples ("latched").
    TransientLocal,
}

/// One publisher's offered QoS profile.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QosProfile {
    /// History and depth.
    pub history: QosHistory,
    /// Reliability.
    pub reliability: QosReliability,
    /// Durability.
    pub durability: QosDurability,
}

impl QosProfile {
    /// Reliable, volatile, keep last `depth`: rclcpp's default profile.
    pub fn reliable(depth: u32) -> Self {
        Self {
            history: QosHistory::KeepLast { depth },
            reliability: QosReliability::Reliable,
            durability: QosDurability::Volatile,
        }
    }

    /// Best effort, volatile, keep last 5: rclcpp's `SensorDataQoS`.
    pub fn sensor_data() -> Self {
        Self {
            history: QosHistory::KeepLast { depth: 5 },
            reliability: QosReliability::BestEffort,
            durability: QosDurability::Volatile,
        }
    }

    /// Reliable, transient local, keep last 1: a latched topic such as a map
    /// or `/tf_static`.
    pub fn latched() -> Self {
        Self {
            history: QosHistory::KeepLast { depth: 1 },
            reliability: QosReliability::Reliable,
            durability: QosDurability::TransientLocal,
        }
    }

    fn write_yaml(&self, out: &mut String) {
        let (history, depth) = match self.history {
            QosHistory::KeepLast { depth } => (1, depth),
            QosHistory::KeepAll => (2, 0),
        };
        let reliability = match self.reliability {
            QosReliability::Reliable => 1,
            QosReliability::BestEffort => 2,
        };
        let durability = match self.durability {
            QosDurability::TransientLocal => 1,
            QosDurability::Volatile => 2,
        };
        let (sec, nsec) = INFINITE_S_NS;
        let duration = |out: &mut String, key: &str| {
            let _ = write!(out, "\n  {key}:\n    sec: {sec}\n    nsec: {nsec}");
        };
        let _ = write!(
            out,
            "- history: {history}\n  depth: {depth}\n  reliability: {reliability}\n  \
             durability: {durability}"
        );
        duration(out, "deadline");
        duration(out, "lifespan");
        out.push_str("\n  liveliness: 1");
        duration(out, "liveliness_lease_duration");
        out.push_str("\n  avoid_ros_namespace_conventions: false");
    }
}

/// The `offered_qos_profiles` text of one topic: a YAML list with one
/// profile per publisher that was recorded, or empty when unknown.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct OfferedQos(String);

impl OfferedQos {
    /// The text for these profiles, in the form `ros2 bag record` writes.
    pub fn new(profiles: &[QosProfile]) -> Self {
        let mut text = String::new();
        for (i, profile) in profiles.iter().enumerate() {
            if i > 0 {
                text.push('\n');
            }
            profile.write_yaml(&mut text);
        }
        Self(text)
    }

    /// One publisher with [`QosProfile::reliable`].
    pub fn reliable(depth: u32) -> Self {
        Self::new(&[QosProfile::reliable(depth)])
    }

    /// One publisher with [`QosProfile::sensor_data`].
    pub fn sensor_data() -> Self {
        Self::new(&[QosProfile::sensor_data()])
    }

    /// One publisher with [`QosProfile::latched`] (maps, `/tf_static`).
    pub fn latched() -> Self {
        Self::new(&[QosProfile::latched()])
    }

    /// No profiles recorded: players use their defaults.
    pub fn unspecified() -> Self {
        Self(String::new())
    }

    /// Text taken as it is, e.g. from a bag being copied.
    pub fn verbatim(text: impl Into<String>) -> Self {
        Self(text.into())
    }

    /// The YAML text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reliable_profile_text_is_rosbag2s() {
        let expected = "- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n  \
                        deadline:\n    sec: 9223372036\n    nsec: 854775807\n  \
                        lifespan:\n    sec: 9223372036\n    nsec: 854775807\n  \
                        liveliness: 1\n  \
                        liveliness_lease_duration:\n    sec: 9223372036\n    nsec: 854775807\n  \
                        avoid_ros_namespace_conventions: false";
        assert_eq!(OfferedQos::reliable(10).as_str(), expected);
    }

    #[test]
    fn profiles_parse_as_a_yaml_list() {
        let text = OfferedQos::new(&[QosProfile::sensor_data(), QosProfile::latched()]);
        let value: serde_yaml_ng::Value = serde_yaml_ng::from_str(text.as_str()).unwrap();
        let list = value.as_sequence().unwrap();
        assert_eq!(list.len(), 2);
        assert_eq!(list[0]["reliability"].as_u64(), Some(2));
        assert_eq!(list[0]["depth"].as_u64(), Some(5));
        assert_eq!(list[1]["durability"].as_u64(), Some(1));
        assert_eq!(list[1]["deadline"]["nsec"].as_u64(), Some(854_775_807));
    }
}
