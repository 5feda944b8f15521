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
/// The actions are walked as given: [`reach_gaits`] first gives the gaits
/// the feet need.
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

/// The path's actions with each move's gait raised to the highest-lifting
/// gait of the moves whose step (the middle of the move) lies within
/// `gaits.foot_reach_m` of the body during it: the feet stand ahead of and
/// behind the body's centre, so they meet a riser before the body's cell
/// does and leave it after. The Navigator's paths start at the robot's
/// cell, so there only the moves ahead count (a riser already passed is
/// no longer in the path). Directions are kept; a reach of 0 changes
/// nothing.
pub fn reach_gaits(actions: &[usize], gaits: &GaitTable, resolution_m: f64) -> Vec<usize> {
    let reach = gaits.foot_reach_m.max(0.0);
    let length = |a: usize| resolution_m * if a % 8 % 2 == 1 { SQRT_2 } else { 1.0 };
    let lift = |a: usize| gaits.step_height_m.get(a / 8).copied().unwrap_or(f64::NAN);
    // Distance along the path to the start of each move, and to its middle.
    let mut start = Vec::with_capacity(actions.len() + 1);
    start.push(0.0);
    for &a in actions {
        start.push(start[start.len() - 1] + length(a));
    }
    let middle: Vec<f64> = (0..actions.len())
        .map(|j| 0.5 * (start[j] + start[j + 1]))
        .collect();
    let mut lo = 0;
    (0..actions.len())
        .map(|i| {
            let (from, to) = (start[i] - reach, start[i + 1] + reach);
            while middle[lo] < from {
                lo += 1;
            }
            let gait = (lo..actions.len())
                .take_while(|&j| middle[j] <= to)
                .map(|j| actions[j])
                .fold(
                    actions[i],
                    |best, a| if lift(a) > lift(best) { a } else { best },
                )
                / 8;
            gait * 8 + actions[i] % 8
        })
        .collect()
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
    fn the_feet_lift_for_a_step_within_their_reach() {
        let mut gaits = GaitTable {
            foot_reach_m: 0.0,
            ..GaitTable::default()
        };
        // Seven moves east on the long gait (2), the fourth onto a riser on
        // the high gait (0).
        let actions = [16, 16, 16, 0, 16, 16, 16];
        assert_eq!(reach_gaits(&actions, &gaits, 0.2), actions);
        gaits.foot_reach_m = 0.35;
        // Moves whose body span comes within 0.35 m of the riser's middle
        // (0.7 m along): the second (0.2-0.4 m), third, the riser, and the
        // two after it (1.0-1.2 m starts 0.3 m past it); not the first or last.
        assert_eq!(reach_gaits(&actions, &gaits, 0.2), [16, 0, 0, 0, 0, 0, 16]);
        let c = commands(&reach_gaits(&actions, &gaits, 0.2), &gaits, 0.2, 0.0);
        assert_eq!(c.len(), 3);
        assert_eq!((c[0].gait, c[1].gait, c[2].gait), (2, 0, 2));
        // 1.0 m on the high gait's 0.1 m a cycle.
        assert_eq!(c[1].cycles, 10);
        // Directions stay; a medium step next to a high one rises to it.
        assert_eq!(reach_gaits(&[10, 1], &gaits, 0.2), [2, 1]);
        // A reach below 0 is none.
        gaits.foot_reach_m = -1.0;
        assert_eq!(reach_gaits(&actions, &gaits, 0.2), actions);
        assert!(reach_gaits(&[], &gaits, 0.2).is_empty());
    }

    #[test]
    fn angles_wrap() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!(wrap_angle(-PI) > 0.0);
    }
}
