//! The Navigator's own reactions to faulty inputs, sans IO (the same
//! faults over DDS are `ros_faults.rs`): duplicate and stale clouds, a
//! cloud with no transform to the base, a jump of odometry or of the
//! clock.

use std::path::PathBuf;

use hexnav::core::capability::CapabilityModel;
use hexnav::demo::{self, DemoMessage};
use hexnav::msgs::builtin_interfaces::Time;
use hexnav::msgs::hexnav_msgs::NavigatorStatus;
use hexnav::nav::navigator::{Input, Navigator, Output, SkipKind};
use hexnav::nav::params::Params;

mod common;
use common::feed;

const S: u64 = 1_000_000_000;

fn navigator(params: Params) -> Navigator {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("params/capability-hexapod.safetensors");
    let model = CapabilityModel::from_safetensors(&std::fs::read(path).unwrap()).unwrap();
    Navigator::new(params, model).unwrap()
}

/// The demo recording (half a second from 1 s) into a Navigator with
/// `params`: it has a plan at the end.
fn planning(params: Params) -> (Navigator, Vec<(u64, &'static str, DemoMessage)>) {
    let mut nav = navigator(params);
    let rec = demo::recording(0.5, S);
    for (t, _, m) in &rec {
        feed(&mut nav, *t, m);
    }
    assert!(nav.current_plan().is_some(), "the demo plans");
    (nav, rec)
}

fn skipped(out: &[Output], kind: SkipKind) -> bool {
    out.iter()
        .any(|o| matches!(o, Output::Skipped { kind: k, .. } if *k == kind))
}

fn status(out: &[Output]) -> Option<&NavigatorStatus> {
    out.iter().rev().find_map(|o| match o {
        Output::Status(s) => Some(s),
        _ => None,
    })
}

fn stops(out: &[Output]) -> bool {
    out.iter()
        .any(|o| matches!(o, Output::GaitPlan(p) if p.commands.is_empty()))
}

fn odometry(rec: &[(u64, &'static str, DemoMessage)]) -> hexnav::msgs::nav_msgs::Odometry {
    rec.iter()
        .rev()
        .find_map(|(_, _, m)| match m {
            DemoMessage::Odometry(o) => Some(o.as_ref().clone()),
            _ => None,
        })
        .unwrap()
}

#[test]
fn a_duplicate_cloud_and_one_older_than_the_age_limit_are_skipped() {
    let (mut nav, _) = planning(Params::default());
    let fused = nav.counters().clouds;
    let now = 2 * S;
    let fresh = demo::cloud(Time::from_nanos(now - S / 10), 0.2);
    assert!(!skipped(
        &nav.handle(now, Input::Cloud(&fresh)),
        SkipKind::DuplicateCloud
    ));
    let again = nav.handle(now, Input::Cloud(&fresh));
    assert!(skipped(&again, SkipKind::DuplicateCloud), "{again:?}");
    assert_eq!(nav.counters().clouds, fused + 1);
    // Newer than any fused, but 1.4 s old: above timeouts.cloud_age_s
    // (1 s). With the check off (0), the same cloud is fused.
    for (age_s, skip) in [(1.0, true), (0.0, false)] {
        let mut params = Params::default();
        params.timeouts.cloud_age_s = age_s;
        params.timeouts.odom_s = 2.0; // the pose at 1.6 s is still held
        let (mut nav, _) = planning(params);
        let fused = nav.counters().clouds;
        let late = demo::cloud(Time::from_nanos(16 * S / 10), 0.2);
        let out = nav.handle(3 * S, Input::Cloud(&late));
        assert_eq!(skipped(&out, SkipKind::StaleCloud), skip, "{out:?}");
        assert_eq!(nav.counters().clouds, fused + usize::from(!skip), "{out:?}");
    }
}

#[test]
fn a_cloud_with_no_transform_to_the_base_is_skipped_unless_the_parameters_stand_in() {
    for from_params in [false, true] {
        let mut params = Params::default();
        params.lidar.from_params = from_params;
        let mut nav = navigator(params);
        let mut no_tf = Vec::new();
        for (t, _, m) in demo::recording(0.5, S) {
            if !matches!(m, DemoMessage::TfStatic(_)) {
                no_tf.extend(feed(&mut nav, t, &m));
            }
        }
        let skipped = skipped(&no_tf, SkipKind::NoTransformForCloud);
        assert_eq!(skipped, !from_params, "from_params {from_params}");
        assert_eq!(nav.current_plan().is_some(), from_params);
        // The status says the clouds came and why none was used.
        if !from_params {
            let reason = &status(&no_tf).expect("a status").reason;
            assert!(
                reason.contains("no point cloud fused: ")
                    && reason
                        .contains("received, all skipped (no transform for the cloud's frame: "),
                "{reason}"
            );
        }
    }
}

#[test]
fn an_odometry_jump_drops_the_map_and_stops_until_a_cloud_comes() {
    let (mut nav, rec) = planning(Params::default());
    let mut odom = odometry(&rec);
    odom.header.stamp = Time::from_nanos(2 * S);
    odom.pose.pose.position.x += 5.0;
    let out = nav.handle(2 * S, Input::Odometry(&odom));
    assert!(stops(&out), "{out:?}");
    let s = status(&out).unwrap();
    assert_eq!(s.state, NavigatorStatus::STALE_INPUT);
    assert!(s.reason.contains("odometry jumped 5.00 m"), "{}", s.reason);
    assert!(nav.current_plan().is_none());
    assert_eq!(nav.counters().resets, 1);
    // The map is new, around the new pose.
    let centre = nav.grid().unwrap().cell_of(odom.pose.pose.position.x, 0.0);
    assert!(centre.is_some());
    // A step within the limit is a walk.
    odom.header.stamp = Time::from_nanos(2 * S + S / 10);
    odom.pose.pose.position.x += 0.3;
    let out = nav.handle(2 * S + S / 10, Input::Odometry(&odom));
    assert!(!stops(&out));
    assert_eq!(nav.counters().resets, 1);
    // An old message far away is a stamp gone backwards, not a jump.
    let mut stale = odom.clone();
    stale.header.stamp = Time::from_nanos(S);
    stale.pose.pose.position.x -= 5.0;
    let out = nav.handle(2 * S + S / 5, Input::Odometry(&stale));
    assert!(skipped(&out, SkipKind::OdometryStampBackwards), "{out:?}");
    assert_eq!(nav.counters().resets, 1);
    // A cloud (from the robot's new place) plans again.
    let cloud = demo::cloud(Time::from_nanos(2 * S + S / 10), 0.1);
    let fused = nav.counters().clouds;
    nav.handle(2 * S + S / 5, Input::Cloud(&cloud));
    assert_eq!(nav.counters().clouds, fused + 1);
    assert!(nav.current_plan().is_some() || nav.state() == NavigatorStatus::NO_PATH);
}

#[test]
fn the_clock_going_back_drops_poses_transforms_and_map() {
    let (mut nav, rec) = planning(Params::default());
    // Back less than the staleness limits (0.5 s): nothing happens.
    let out = nav.handle(S + S / 4, Input::Tick);
    assert!(!stops(&out) && nav.counters().resets == 0, "{out:?}");
    // Back 1 s, more than the limits (a bag played again from its start).
    let out = nav.handle(S / 2, Input::Tick);
    assert!(stops(&out), "{out:?}");
    assert!(status(&out).unwrap().reason.contains("clock jumped back"));
    assert_eq!(nav.counters().resets, 1);
    assert!(nav.current_plan().is_none());
    // The recording again from the earlier time plans again (its stamps
    // would be "backwards" without the reset).
    let again: Vec<_> = demo::recording(0.5, S / 2);
    let mut out = Vec::new();
    for (t, _, m) in &again {
        out.extend(feed(&mut nav, *t, m));
    }
    assert!(!skipped(&out, SkipKind::OdometryStampBackwards), "{out:?}");
    assert!(nav.current_plan().is_some());
    let _ = rec;
}

#[test]
fn a_cloud_stamped_by_another_clock_than_the_odometry_says_so() {
    let (mut nav, _) = planning(Params::default());
    // The demo's odometry is stamped near 1 s; a cloud stamped two hours
    // later (a sensor on its own clock), arriving then.
    let later = 2 * 3600 * S;
    let cloud = demo::cloud(Time::from_nanos(later), 0.2);
    let out = nav.handle(later, Input::Cloud(&cloud));
    let reason = out
        .iter()
        .find_map(|o| match o {
            Output::Skipped {
                kind: SkipKind::NoPoseForCloud,
                reason,
            } => Some(reason.clone()),
            _ => None,
        })
        .expect("skipped for want of a pose");
    assert!(reason.contains("stamped by different clocks?"), "{reason}");
    // A cloud only a little ahead of the odometry is not called that.
    let (mut nav, _) = planning(Params::default());
    let near = demo::cloud(Time::from_nanos(3 * S), 0.2);
    let out = nav.handle(3 * S, Input::Cloud(&near));
    assert!(!format!("{out:?}").contains("different clocks"), "{out:?}");
}
