//! A triangle-gait controller: `GaitCommand`s in, joint targets out, as a
//! hexapod's own controller would run them.
//!
//! # The gait
//! One tripod cycle is two half cycles. In each, one tripod swings while the
//! other stands and pushes the body half a step length in the command's
//! direction, so the body advances one step length a cycle. A swinging
//! foot
//! 1. lifts straight up by the command's step height,
//! 2. moves at that height to its touchdown point, a quarter step ahead of
//!    its standing position — or stops where it stubs against something
//!    (a riser's face, a wall), and then the body pushes no further that
//!    half cycle (it does not walk into what the foot met),
//! 3. comes down, and keeps coming down past where it lifted from **until
//!    it stands** on ground whose surface faces up (terrain adaptation), at
//!    most `max_reach_down_m` lower.
//!
//! A swinging foot moves at most `max_foot_speed_m_s` relative to the body,
//! so a high step takes longer than half a cycle (the slow gait's cycle is
//! about 1.1 s, not 0.5 s). The standing feet push only once the swinging
//! feet are off the ground, and a half cycle ends when its push is done and
//! every swinging foot stands; a foot still in the air holds the body (the
//! other tripod never lifts while one is in the air) until it lands; one
//! that finds no ground within reach for another half cycle lifts and steps
//! back to where it lifted from, and after four half cycles the gait goes
//! on regardless. Nothing here knows the
//! terrain: a riser higher than the step height stops a foot against its
//! face, a foot set on an edge slides off it, a slope too steep for the
//! feet's friction lets them slip, a body too low scrapes.
//!
//! # Where the body is meant to be
//! The standing feet hold their footholds in the world; their targets are
//! those footholds seen from where the body is *meant* to be: a planned
//! position that moves at the commanded speed, held within `max_lead_m` of
//! the body's true position (so feet that slip cost distance instead of
//! winding the legs up), with the heading the body had when the
//! controller started: a hexapod walks any direction without turning, so
//! it holds its heading, and a plan's directions (relative to the heading
//! the Navigator saw) are turned into the world when the plan arrives. The
//! legs' position motors pull the body there.
//!
//! # Body height and attitude
//! The body is held level (targets are computed in a level frame, so the
//! standing legs level the body against their footholds) at a height over
//! the footholds: the standing depth over the mean of the six feet's last
//! footholds, blended towards the highest one so the body rises ahead of a
//! climb. It follows that height at most the command's rise per cycle
//! going up, and two rises per cycle going down. Standing feet press
//! `preload_m` into their footholds, so a leg bears load as soon as it is
//! down.

use std::collections::VecDeque;

use hexnav_msgs::hexnav_msgs::GaitCommand;

use crate::robot::{RobotSpec, LEGS, TRIPODS};
use crate::world::RobotState;

/// How the controller moves.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GaitParams {
    /// One tripod cycle [s].
    pub cycle_s: f64,
    /// How far below its lift-off height a foot reaches for the ground [m].
    pub max_reach_down_m: f64,
    /// Farthest the body's planned position may run ahead of (or lag
    /// behind) where it is, before the plan waits for it [m]. It bounds
    /// how hard the legs pull a body that something holds back (0.2 m let
    /// them tip it over against walls and risers: on train seeds 0-2 of
    /// u_turn, walls, stairs and left_turn, 8 falls of 12 against 4 at
    /// 0.1 m; below 0.1 m, walking loses up to 12% of its step length).
    pub max_lead_m: f64,
    /// Weight of the highest foothold in the body's height reference
    /// (0: the mean of the footholds, 1: the highest).
    pub climb_bias: f64,
    /// Fastest a swinging foot moves relative to the body [m/s]: a high
    /// step takes longer than half a cycle, and the body waits for it.
    pub max_foot_speed_m_s: f64,
    /// How fast a foot still in the air below its lift-off height keeps
    /// reaching down for the ground [m/s].
    pub probe_speed_m_s: f64,
    /// How far below its foothold a standing foot's target is, so that
    /// the leg bears load as soon as it is down [m].
    pub preload_m: f64,
}

impl Default for GaitParams {
    fn default() -> Self {
        Self {
            cycle_s: 0.5,
            max_reach_down_m: 0.3,
            max_lead_m: 0.1,
            climb_bias: 0.5,
            max_foot_speed_m_s: 1.2,
            probe_speed_m_s: 0.5,
            preload_m: 0.01,
        }
    }
}

/// One command being walked.
#[derive(Debug, Clone, Copy)]
struct Segment {
    /// Walking direction in the world [rad].
    direction_rad: f64,
    step_m: f64,
    lift_m: f64,
    rise_m: f64,
    left_m: f64,
}

#[derive(Debug, Clone, Copy)]
struct Swing {
    /// Target at lift-off (level frame).
    from: [f64; 3],
    /// Touchdown point (level frame x, y).
    to: [f64; 2],
    /// World height of the foot at lift-off.
    z0: f64,
    lift_m: f64,
    touched: bool,
    /// Fractions of the swing spent lifting and lifting + moving.
    lift_end: f64,
    move_end: f64,
    /// Where the foot stubbed against something while moving (level
    /// frame x, y): it goes no further, and comes down there.
    stubbed: Option<[f64; 2]>,
}

#[derive(Debug, Clone, Copy)]
struct LegState {
    /// Foot target in the level frame: x, y from the body's centre along
    /// its heading, z from the reference height.
    target: [f64; 3],
    /// World position of the foot at its last touchdown.
    foothold: [f64; 3],
    swing: Option<Swing>,
}

/// What the controller has done.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct GaitStats {
    /// Distance the standing feet were commanded to push [m].
    pub commanded_m: f64,
    /// Half cycles completed.
    pub half_cycles: u64,
    /// Time the body was held for a foot not yet down [s].
    pub waiting_s: f64,
    /// Swings that ended without the foot touching.
    pub missed_touchdowns: u64,
    /// Swings that stubbed against an obstacle (the body then stopped for
    /// the rest of the half cycle).
    pub stubs: u64,
}

/// The controller.
#[derive(Debug, Clone)]
pub struct GaitController {
    spec: RobotSpec,
    params: GaitParams,
    plan: VecDeque<Segment>,
    /// The held heading, and where the body is meant to be (world x, y).
    yaw_ref: f64,
    body_d: [f64; 2],
    legs: [LegState; LEGS],
    /// The tripod swinging, while a half cycle is under way.
    swinging: Option<usize>,
    next_tripod: usize,
    phase_s: f64,
    /// This half cycle's duration [s].
    half_s: f64,
    /// How far the standing feet have still to push the body this half
    /// cycle [m].
    push_left_m: f64,
    z_ref: f64,
    last: [[f64; 3]; LEGS],
    stats: GaitStats,
}

/// How far a foot that stubbed backs off from what it met [m].
const STUB_BACK_OFF_M: f64 = 0.03;

/// A swinging foot that has not found ground this many half cycles after
/// lifting lifts again and steps back to where it lifted from.
const RETREAT: f64 = 2.0;

/// A half cycle ends after this many half cycles even with a foot in the
/// air (the foot then stands where it is).
const GIVE_UP: f64 = 4.0;

/// Share of a half cycle the standing feet push in: the rest is for the
/// swinging feet to leave the ground first.
const PUSH_SHARE: f64 = 0.85;

fn smoothstep(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * (3.0 - 2.0 * u)
}

impl GaitController {
    /// A controller standing as the robot now stands.
    pub fn new(spec: RobotSpec, params: GaitParams, state: &RobotState) -> Self {
        let z_ref = state.position[2];
        let legs = std::array::from_fn(|l| LegState {
            target: spec.nominal_foot(l),
            foothold: state.feet[l],
            swing: None,
        });
        let last =
            std::array::from_fn(|l| spec.leg_ik(l, spec.nominal_foot(l)).unwrap_or([0.0; 3]));
        Self {
            half_s: 0.5 * params.cycle_s,
            push_left_m: 0.0,
            spec,
            params,
            plan: VecDeque::new(),
            yaw_ref: state.rpy[2],
            body_d: [state.position[0], state.position[1]],
            legs,
            swinging: None,
            next_tripod: 0,
            phase_s: 0.0,
            z_ref,
            last,
            stats: GaitStats::default(),
        }
    }

    /// Walk `commands` from now, replacing what was left; their directions
    /// are relative to the body's heading now (as the Navigator saw it),
    /// and walked in the world whatever the body's heading does after.
    pub fn set_plan(&mut self, commands: &[GaitCommand], state: &RobotState) {
        let heading = state.rpy[2];
        self.plan = commands
            .iter()
            .filter(|c| c.distance_m.is_finite() && c.distance_m > 0.0)
            .filter(|c| c.step_length_m.is_finite() && c.step_length_m > 0.0)
            .map(|c| Segment {
                direction_rad: heading + f64::from(c.direction_in_body_rad),
                step_m: f64::from(c.step_length_m),
                lift_m: f64::from(c.step_height_m).clamp(0.0, 0.5),
                rise_m: f64::from(c.rise_m).clamp(0.0, 0.5),
                left_m: f64::from(c.distance_m),
            })
            .filter(|s| s.direction_rad.is_finite())
            .collect();
    }

    /// True when nothing is left to walk and no foot is in the air.
    pub fn idle(&self) -> bool {
        self.plan.is_empty() && self.swinging.is_none()
    }

    /// What the controller has done so far.
    pub fn stats(&self) -> GaitStats {
        self.stats
    }

    /// Every foot's target (level frame: from the body's centre along its
    /// heading, z from the reference height) [m].
    pub fn foot_targets(&self) -> [[f64; 3]; LEGS] {
        std::array::from_fn(|l| self.legs[l].target)
    }

    /// The body's reference height [m].
    pub fn height_reference(&self) -> f64 {
        self.z_ref
    }

    /// Advances `dt` seconds from `state`; returns every joint's target.
    pub fn tick(&mut self, state: &RobotState, dt: f64) -> [[f64; 3]; LEGS] {
        if self.swinging.is_none() && !self.plan.is_empty() {
            self.start_half(state);
        }
        let waiting = self.half_done() && !self.swing_landed();
        let v = self.body_motion(state, dt, waiting);
        self.advance_body(state, v, dt);
        for l in 0..LEGS {
            if self.legs[l].swing.is_none() {
                let f = self.legs[l].foothold;
                self.legs[l].target = self.level([f[0], f[1], f[2] - self.params.preload_m]);
            }
        }
        self.update_height(dt);
        if self.swinging.is_some() {
            self.phase_s += dt;
            self.swing_feet(state);
            if waiting {
                self.stats.waiting_s += dt;
            }
            self.maybe_end_half(state);
        }
        self.joint_targets(dt)
    }

    fn half(&self) -> f64 {
        self.half_s
    }

    fn half_done(&self) -> bool {
        self.swinging.is_some() && self.phase_s >= self.half()
    }

    fn swing_landed(&self) -> bool {
        self.legs.iter().all(|l| l.swing.is_none_or(|s| s.touched))
    }

    /// The body's planned velocity (world x, y).
    fn body_motion(&mut self, state: &RobotState, dt: f64, waiting: bool) -> [f64; 2] {
        if self.swinging.is_none() || waiting || self.lifting_off(state) {
            return [0.0, 0.0];
        }
        let Some(seg) = self.plan.front_mut() else {
            self.push_left_m = 0.0;
            return [0.0, 0.0];
        };
        let speed = 0.5 * seg.step_m / (PUSH_SHARE * self.half_s);
        let ds = (speed * dt).min(seg.left_m).min(self.push_left_m);
        seg.left_m -= ds;
        self.push_left_m -= ds;
        let phi = seg.direction_rad;
        if seg.left_m <= 1e-9 {
            self.plan.pop_front();
        }
        self.stats.commanded_m += ds;
        let v = ds / dt;
        [v * phi.cos(), v * phi.sin()]
    }

    /// Moves the planned body position by `v dt`, kept within
    /// `max_lead_m` of the body's true position (feet that slip cost
    /// distance rather than winding the legs up).
    fn advance_body(&mut self, state: &RobotState, v: [f64; 2], dt: f64) {
        let [x, y] = [self.body_d[0] + v[0] * dt, self.body_d[1] + v[1] * dt];
        let (dx, dy) = (x - state.position[0], y - state.position[1]);
        let d = dx.hypot(dy);
        let k = if d > self.params.max_lead_m {
            self.params.max_lead_m / d
        } else {
            1.0
        };
        self.body_d = [state.position[0] + k * dx, state.position[1] + k * dy];
    }

    /// A world point in the level frame of the planned body: from its
    /// planned position along the held heading, z from the reference height.
    fn level(&self, p: [f64; 3]) -> [f64; 3] {
        let (dx, dy) = (p[0] - self.body_d[0], p[1] - self.body_d[1]);
        let (s, c) = self.yaw_ref.sin_cos();
        [c * dx + s * dy, -s * dx + c * dy, p[2] - self.z_ref]
    }

    /// True while a foot that is to swing still stands on the ground in
    /// the lift phase: the body waits for it to leave rather than drag it.
    fn lifting_off(&self, state: &RobotState) -> bool {
        let u = self.phase_s / self.half();
        self.legs.iter().enumerate().any(|(l, leg)| {
            leg.swing
                .is_some_and(|sw| !sw.touched && u < sw.lift_end && state.contacts[l])
        })
    }

    fn update_height(&mut self, dt: f64) {
        let n = LEGS as f64;
        let mean = self.legs.iter().map(|l| l.foothold[2]).sum::<f64>() / n;
        let high = self
            .legs
            .iter()
            .map(|l| l.foothold[2])
            .fold(f64::NEG_INFINITY, f64::max);
        let ground = mean + self.params.climb_bias * (high - mean);
        let goal = ground + self.spec.stance_depth_m;
        let rise = self.plan.front().map_or(0.1, |s| s.rise_m.max(0.05));
        let up = rise / self.params.cycle_s * dt;
        self.z_ref += (goal - self.z_ref).clamp(-2.0 * up, up);
    }

    fn start_half(&mut self, state: &RobotState) {
        let tripod = self.next_tripod;
        self.next_tripod = 1 - tripod;
        self.swinging = Some(tripod);
        self.phase_s = 0.0;
        let seg = self.plan.front().copied();
        let (step, lift) = seg.map_or((0.0, 0.05), |s| (s.step_m, s.lift_m));
        self.push_left_m = 0.5 * step;
        // The swing's path: up by the lift, half a step along, down again.
        let path = 2.0 * lift + 0.5 * step;
        self.half_s = (0.5 * self.params.cycle_s).max(path / self.params.max_foot_speed_m_s);
        let (lift_end, move_end) = if path > 0.0 {
            (lift / path, (lift + 0.5 * step) / path)
        } else {
            (0.25, 0.75)
        };
        for &l in &TRIPODS[tripod] {
            let nominal = self.spec.nominal_foot(l);
            let to = match seg {
                Some(s) => {
                    let phi = s.direction_rad - self.yaw_ref;
                    let ahead = 0.25 * s.step_m.min(s.left_m.max(0.0) * 2.0);
                    [
                        nominal[0] + ahead * phi.cos(),
                        nominal[1] + ahead * phi.sin(),
                    ]
                }
                None => [nominal[0], nominal[1]],
            };
            let leg = &mut self.legs[l];
            leg.swing = Some(Swing {
                from: leg.target,
                to,
                z0: state.feet[l][2],
                lift_m: lift,
                touched: false,
                lift_end,
                move_end,
                stubbed: None,
            });
        }
    }

    #[allow(clippy::needless_range_loop)] // legs by index: state, feet, legs
    fn swing_feet(&mut self, state: &RobotState) {
        let u = self.phase_s / self.half();
        let late_s = (self.phase_s - self.half()).max(0.0);
        let reach = self.params.max_reach_down_m;
        let probe = self.params.probe_speed_m_s * late_s;
        let mut stubbed = false;
        let feet: [[f64; 3]; LEGS] = std::array::from_fn(|l| self.level(state.feet[l]));
        for l in 0..LEGS {
            let z_ref = self.z_ref;
            let leg = &mut self.legs[l];
            let Some(sw) = leg.swing.as_mut() else {
                continue;
            };
            if sw.touched {
                continue;
            }
            let apex = sw.z0 + sw.lift_m;
            let lowering = u >= sw.move_end;
            let (xy, z) = if u < sw.lift_end {
                let k = smoothstep(u / sw.lift_end);
                ([sw.from[0], sw.from[1]], sw.z0 + sw.lift_m * k)
            } else if !lowering {
                let k = smoothstep((u - sw.lift_end) / (sw.move_end - sw.lift_end));
                let x = sw.from[0] + (sw.to[0] - sw.from[0]) * k;
                let xy = [x, sw.from[1] + (sw.to[1] - sw.from[1]) * k];
                if sw.stubbed.is_none() && state.foot_touches[l] {
                    // Back off from what the foot met, so that it comes
                    // down beside it rather than pressed against it.
                    let (dx, dy) = (sw.to[0] - sw.from[0], sw.to[1] - sw.from[1]);
                    let d = dx.hypot(dy).max(1e-9);
                    let back = STUB_BACK_OFF_M.min(d);
                    sw.stubbed = Some([feet[l][0] - back * dx / d, feet[l][1] - back * dy / d]);
                    stubbed = true;
                }
                (sw.stubbed.unwrap_or(xy), apex)
            } else if u < 1.0 {
                let k = (u - sw.move_end) / (1.0 - sw.move_end);
                (sw.stubbed.unwrap_or(sw.to), apex - sw.lift_m * k)
            } else if u < RETREAT {
                let xy = sw.stubbed.unwrap_or(sw.to);
                (xy, (sw.z0 - probe).max(sw.z0 - reach))
            } else if u < RETREAT + 0.5 {
                // No ground within reach there: lift and step back.
                ([sw.from[0], sw.from[1]], apex)
            } else {
                let down = self.params.probe_speed_m_s * (u - RETREAT - 0.5) * self.half_s;
                ([sw.from[0], sw.from[1]], (apex - down).max(sw.z0 - reach))
            };
            leg.target = [xy[0], xy[1], z - z_ref];
            if lowering && state.contacts[l] {
                sw.touched = true;
                leg.foothold = state.feet[l];
            }
        }
        if stubbed {
            // A foot met an obstacle on its way: the body does not walk
            // into it; this half cycle pushes no further.
            self.push_left_m = 0.0;
            self.stats.stubs += 1;
        }
    }

    fn maybe_end_half(&mut self, state: &RobotState) {
        let timed_out = self.phase_s >= GIVE_UP * self.half();
        let pushed = self.push_left_m <= 1e-9;
        if !(self.half_done() && (self.swing_landed() && pushed || timed_out)) {
            return;
        }
        for l in 0..LEGS {
            if let Some(sw) = self.legs[l].swing.take() {
                if !sw.touched {
                    // Standing in the air: hold it there, but do not take
                    // its height for ground.
                    self.stats.missed_touchdowns += 1;
                    let f = state.feet[l];
                    self.legs[l].foothold = [f[0], f[1], sw.z0.min(f[2])];
                }
            }
        }
        self.swinging = None;
        self.stats.half_cycles += 1;
    }

    /// Joint targets from the foot targets: inverse kinematics (a target out
    /// of reach pulled back into it), joint limits, and the speed limit.
    fn joint_targets(&mut self, dt: f64) -> [[f64; 3]; LEGS] {
        let max_step = self.spec.joint_max_speed_rad_s * dt;
        for l in 0..LEGS {
            let q = self.spec.leg_ik_clamped(l, self.legs[l].target);
            let limits = self.spec.joint_limits_rad;
            for ((last, want), [lo, hi]) in self.last[l].iter_mut().zip(q).zip(limits) {
                *last += (want.clamp(lo, hi) - *last).clamp(-max_step, max_step);
            }
        }
        self.last
    }
}
