//! `builtin_interfaces`: ROS time stamps and durations.

use serde::{Deserialize, Serialize};

const NANOS_PER_SEC: i64 = 1_000_000_000;

/// `builtin_interfaces/msg/Time`: a point in time, `sec + nanosec * 1e-9`
/// seconds since the epoch of its clock.
///
/// Negative times keep `nanosec` positive: -1.7 s is `{sec: -2, nanosec: 3e8}`.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct Time {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds to add to `sec`, in `[0, 1e9)`.
    pub nanosec: u32,
}

ros_message!(
    Time,
    "builtin_interfaces/msg/Time",
    "\
# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9), to be added to the seconds component.
# e.g.
# The time -1.7 seconds is represented as {sec: -2, nanosec: 3e8}
# The time 1.7 seconds is represented as {sec: 1, nanosec: 7e8}
uint32 nanosec
",
    []
);

impl Time {
    /// The latest representable time (2038-01-19 on the Unix epoch).
    pub const MAX: Time = Time {
        sec: i32::MAX,
        nanosec: 999_999_999,
    };

    /// A time from its two components.
    pub const fn new(sec: i32, nanosec: u32) -> Self {
        Time { sec, nanosec }
    }

    /// A time from unsigned nanoseconds since the epoch (MCAP's log times);
    /// saturates at [`Time::MAX`].
    pub fn from_nanos(nanos: u64) -> Self {
        let nanosec = (nanos % NANOS_PER_SEC as u64) as u32;
        match i32::try_from(nanos / NANOS_PER_SEC as u64) {
            Ok(sec) => Time { sec, nanosec },
            Err(_) => Time::MAX,
        }
    }

    /// Nanoseconds since the epoch; 0 for times before the epoch, which
    /// unsigned nanoseconds cannot hold.
    pub fn to_nanos(&self) -> u64 {
        u64::try_from(total_nanos(self.sec, self.nanosec)).unwrap_or(0)
    }

    /// A time from seconds since the epoch, rounded to the nearest nanosecond;
    /// saturates at the ends of the `i32` seconds range, NaN gives 0.
    pub fn from_secs_f64(secs: f64) -> Self {
        let (sec, nanosec) = split_secs_f64(secs);
        Time { sec, nanosec }
    }

    /// Seconds since the epoch (about 0.2 µs resolution for present-day
    /// stamps).
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}

/// `builtin_interfaces/msg/Duration`: a signed span of time,
/// `sec + nanosec * 1e-9` seconds.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct Duration {
    /// Whole seconds.
    pub sec: i32,
    /// Nanoseconds to add to `sec`, in `[0, 1e9)`.
    pub nanosec: u32,
}

ros_message!(
    Duration,
    "builtin_interfaces/msg/Duration",
    "\
# Duration defines a period between two time points.
# Messages of this datatype are of ROS Time following this design:
# https://design.ros2.org/articles/clock_and_time.html

# Seconds component, range is valid over any possible int32 value.
int32 sec

# Nanoseconds component in the range of [0, 1e9).
uint32 nanosec
",
    []
);

impl Duration {
    /// A duration from its two components.
    pub const fn new(sec: i32, nanosec: u32) -> Self {
        Duration { sec, nanosec }
    }

    /// A duration from signed nanoseconds; saturates at the ends of the `i32`
    /// seconds range.
    pub fn from_nanos(nanos: i64) -> Self {
        let sec = nanos.div_euclid(NANOS_PER_SEC);
        let nanosec = nanos.rem_euclid(NANOS_PER_SEC) as u32;
        match i32::try_from(sec) {
            Ok(sec) => Duration { sec, nanosec },
            Err(_) if sec > 0 => Duration {
                sec: i32::MAX,
                nanosec: 999_999_999,
            },
            Err(_) => Duration {
                sec: i32::MIN,
                nanosec: 0,
            },
        }
    }

    /// Signed nanoseconds (always representable).
    pub fn to_nanos(&self) -> i64 {
        total_nanos(self.sec, self.nanosec)
    }

    /// A duration from seconds, rounded to the nearest nanosecond; saturates at
    /// the ends of the `i32` seconds range, NaN gives 0.
    pub fn from_secs_f64(secs: f64) -> Self {
        let (sec, nanosec) = split_secs_f64(secs);
        Duration { sec, nanosec }
    }

    /// The duration in seconds.
    pub fn as_secs_f64(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }
}

fn total_nanos(sec: i32, nanosec: u32) -> i64 {
    // |sec| * 1e9 + 2^32 < 2^63: no overflow, even for nanosec >= 1e9.
    i64::from(sec) * NANOS_PER_SEC + i64::from(nanosec)
}

/// `secs` as (whole seconds rounded down, nanoseconds in `[0, 1e9)`), saturated
/// to the `i32` seconds range; NaN gives zero.
fn split_secs_f64(secs: f64) -> (i32, u32) {
    if secs.is_nan() {
        return (0, 0);
    }
    let whole = secs.floor();
    let mut sec = whole;
    let mut nanosec = ((secs - whole) * 1e9).round();
    if nanosec >= 1e9 {
        sec += 1.0;
        nanosec -= 1e9;
    }
    if sec > f64::from(i32::MAX) {
        (i32::MAX, 999_999_999)
    } else if sec < f64::from(i32::MIN) {
        (i32::MIN, 0)
    } else {
        (sec as i32, nanosec as u32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nanos_round_trip() {
        let t = Time::from_nanos(1_500_000_000);
        assert_eq!(t, Time::new(1, 500_000_000));
        assert_eq!(t.to_nanos(), 1_500_000_000);
        let now = 1_765_000_000_123_456_789;
        assert_eq!(Time::from_nanos(now).to_nanos(), now);
        assert_eq!(Time::from_nanos(u64::MAX), Time::MAX);
        assert_eq!(Time::new(-1, 0).to_nanos(), 0);
    }

    #[test]
    fn seconds_round_trip() {
        assert_eq!(Time::from_secs_f64(1.5), Time::new(1, 500_000_000));
        assert_eq!(Time::from_secs_f64(1.7), Time::new(1, 700_000_000));
        assert_eq!(Time::from_secs_f64(-1.7), Time::new(-2, 300_000_000));
        assert_eq!(Time::new(-2, 300_000_000).as_secs_f64(), -1.7);
        assert_eq!(Time::from_secs_f64(0.999_999_999_9), Time::new(1, 0));
        assert_eq!(Time::from_secs_f64(f64::NAN), Time::default());
        assert_eq!(Time::from_secs_f64(f64::INFINITY), Time::MAX);
        assert_eq!(
            Time::from_secs_f64(f64::NEG_INFINITY),
            Time::new(i32::MIN, 0)
        );
        let t = Time::new(1_765_000_000, 123_456_789);
        assert!(
            (Time::from_secs_f64(t.as_secs_f64()).to_nanos() as i64 - t.to_nanos() as i64).abs()
                < 1000
        );
    }

    #[test]
    fn durations_are_signed() {
        assert_eq!(
            Duration::from_nanos(-1_700_000_000),
            Duration::new(-2, 300_000_000)
        );
        assert_eq!(Duration::new(-2, 300_000_000).to_nanos(), -1_700_000_000);
        assert_eq!(
            Duration::from_secs_f64(-0.25),
            Duration::new(-1, 750_000_000)
        );
        assert_eq!(Duration::new(-1, 750_000_000).as_secs_f64(), -0.25);
        assert_eq!(Duration::from_nanos(i64::MAX).sec, i32::MAX);
        assert_eq!(Duration::from_nanos(i64::MIN), Duration::new(i32::MIN, 0));
    }

    #[test]
    fn times_order_by_value() {
        assert!(Time::new(1, 0) < Time::new(1, 1));
        assert!(Time::new(-1, 999_999_999) < Time::new(0, 0));
    }
}
