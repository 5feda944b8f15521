//! From a planned cell path to triangle-gait commands: the path is cut into
//! segments of equal (direction, gait), and each becomes one command whose
//! tripod cycle count comes from the gait's step length.

use std::f64::consts::{PI, SQRT_2};

use crate::params::GaitTable;
use hexnav_msgs::hexnav_msgs::{GaitCommand, GaitPlan};

/// Wraps an angle to `(-pi, pi]`.
pub fn wrap_angle(a: f64) -> f64 {
    let mut a = a.rem_euclid(2.0 * PI);
    if a > PI {
        a -= 2.0 * PI;
    }
    a
}

/// The odom-frame heading of grid direction `d` (0 = +x, counter-clockwise
/// in steps of 45 degrees).
pub fn direction_yaw(d: usize) -> f64 {
    d as f64 * PI / 4.0
}

/// Turns hexapod actions (`gait * 8 + direction`) along a path into
/// commands. `body_yaw` is the robot's heading in the grid frame, for the
/// walking direction relative to the body; `resolution_m` the cell edge.
pub fn commands(
    actions: &[usize],
    gaits: &GaitTable,
    resolution_m: f64,
    body_yaw: f64,
) -> Vec<GaitCommand> {
    let mut out: Vec<GaitCommand> = Vec::new();
    let mut i = 0;
    while i < actions.len() {
        let a = actions[i];
        let mut j = i + 1;
        while j < actions.len() && actions[j] == a {
            j += 1;
        }
        let (gait, dir) = (a / 8, a % 8);
        let steps = (j - i) as f64;
        let step = if dir % 2 == 1 { SQRT_2 } else { 1.0 };
        let distance = steps * step * resolution_m;
        let length = gaits.step_length_m.get(gait).copied().unwrap_or(f64::NAN);
        // Whole tripod cycles; a hair of slack so 0.6 / 0.2 is 3, not 4.
        let cycles = (distance / length - 1e-9).ceil().max(1.0);
        out.push(GaitCommand {
            direction: dir as u8,
            gait: gait as u8,
            direction_in_body_rad: wrap_angle(direction_yaw(dir) - body_yaw) as f32,
            step_length_m: length as f32,
            step_height_m: gaits.step_height_m.get(gait).copied().unwrap_or(f64::NAN) as f32,
            rise_m: gaits.rise_m.get(gait).copied().unwrap_or(f64::NAN) as f32,
            cycles: if cycles.is_finite() { cycles as u32 } else { 0 },
            distance_m: distance as f32,
        });
        i = j;
    }
    out
}

/// A plan's path actions (`gait * 8 + direction`, one per move between its
/// poses) back from its commands. The first command walks from wherever the
/// base is, so its moves are the ones the later commands leave; `None` if
/// the commands do not fit the poses.
pub fn plan_actions(plan: &GaitPlan, resolution_m: f64) -> Option<Vec<usize>> {
    let moves = plan.poses.len().checked_sub(1)?;
    let (first, rest) = plan.commands.split_first()?;
    let mut counts = Vec::with_capacity(plan.commands.len());
    for c in rest {
        let cell = resolution_m * if c.direction % 2 == 1 { SQRT_2 } else { 1.0 };
        let n = (c.distance_m as f64 / cell).round();
        if !(1.0..=1e6).contains(&n) {
            return None;
        }
        counts.push(n as usize);
    }
    let later: usize = counts.iter().sum();
    let n_first = moves.checked_sub(later).filter(|&n| n >= 1)?;
    let mut actions = Vec::with_capacity(moves);
    for (c, n) in std::iter::once((first, n_first)).chain(rest.iter().zip(counts)) {
        if c.direction >= 8 {
            return None;
        }
        actions.extend(std::iter::repeat_n(
            c.gait as usize * 8 + c.direction as usize,
            n,
        ));
    }
    Some(actions)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segments_of_equal_direction_and_gait() {
        let gaits = GaitTable::default();
        // 3 x E on the long gait (2), 2 x NE on the high gait (0), 1 x E long.
        let actions = [16, 16, 16, 1, 1, 16];
        let c = commands(&actions, &gaits, 0.2, PI / 2.0);
        assert_eq!(c.len(), 3);
        assert_eq!((c[0].direction, c[0].gait, c[0].cycles), (0, 2, 2)); // 0.6 m / 0.3
        assert!((c[0].distance_m - 0.6).abs() < 1e-6);
        assert!((c[0].direction_in_body_rad + std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert_eq!((c[1].direction, c[1].gait), (1, 0));
        assert!((c[1].distance_m - 0.4 * SQRT_2 as f32).abs() < 1e-6);
        assert_eq!(c[1].cycles, 6); // 0.566 m / 0.1 -> 6
        assert_eq!((c[1].step_height_m, c[1].rise_m), (0.3, 0.3));
        assert_eq!(c[2].cycles, 1); // 0.2 m / 0.3 -> 1
        assert!(commands(&[], &gaits, 0.2, 0.0).is_empty());
    }

    #[test]
    fn angles_wrap() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!(wrap_angle(-PI) > 0.0);
    }
}
