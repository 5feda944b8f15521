//! Seeded scenes: continuous worlds for the physics hexapod, each one a
//! new layout per seed, plus real terrain ([`real`]).
//!
//! A [`Scene`] is a [`Ground`] (a height field at [`FIELD_SPACING_M`] and
//! boxes), a start pose, a goal and a time limit. [`Scene::generate`] is
//! deterministic per `(family, seed)`: one ChaCha8 stream per family and
//! seed. Nothing lines up with the planner's 0.2 m grid: every size and
//! position is drawn from a continuous range, the whole layout is turned by
//! a yaw drawn from the full circle (folded towards an axis only as far as
//! the field's 400 x 400 samples need) and shifted by a random offset, the
//! field's origin sits a random fraction of a cell off, and a few
//! millimetres of smooth roughness keep every height off whole centimetres.
//!
//! # Every world
//! - an enclosure of four walls (boxes standing [`WALL_HEIGHT_M`] above
//!   the highest ground or box under them), about 8-16 m a side;
//! - a start and a goal 4-12 m apart, each on a pad: nothing is placed
//!   within 1.2 m of them and the ground within 0.6 m is levelled (blending
//!   back to the terrain by 1.3 m);
//! - a route kept open by construction (below), then checked by
//!   [`walk::Walkability`] (steps up to 0.3 m, slopes up to 27 deg, 0.9 m
//!   of width): a layout that fails is drawn again from the next stream
//!   (the tests hold every family's first draw to pass for seeds 0..20);
//! - a time limit of [`LIMIT_FACTOR`] x the walking distance at
//!   [`LIMIT_SPEED_M_S`] (the slow gait's pace) plus [`LIMIT_MARGIN_S`].
//!
//! # How a route is kept
//! Most families draw a *route* first: a polyline from the start to the
//! goal through a few waypoints at random y. Its corridor, 0.8 m each side,
//! holds nothing the robot cannot climb: tall stones and kerbs keep out of
//! it; walls open a passable gap (at least 1.2 m) where the route crosses
//! them; a ditch too deep and wide to cross stops short of it; a step too
//! tall to climb gets a half-height block where the route meets it; a ramp
//! ridge's gentle lane is laid along it. Everything else (narrow gaps,
//! steep lanes, deep ditches, tall stones) is free to block the way
//! elsewhere, so the direct line is often not the way.
//!
//! # The paper's scenes, rebuilt
//! - `stairs`: a walled corridor 2.4-3.6 m wide with 3-6 risers up, each
//!   0.08-0.28 m, treads 0.3-0.9 m deep, a landing of 1.0-2.2 m, then (six
//!   seeds in ten) 2-7 risers down to the floor again; the flight skewed by
//!   up to 15 deg across the corridor. The corridor is the route.
//! - `uneven`: 10-14.5 x 5.5-9 m of gentle undulation (3-8 deg) with 10-30
//!   bumps and dips (0.04-0.22 m, 0.25-0.8 m across) and 0.3-0.6 stones
//!   drawn per square metre (boxes 0.12-0.7 m across at any yaw, 0.04-0.5
//!   m tall, three in ten over 0.3 m; none over 0.16 m on the route).
//! - `u_turn`: a 8.5-14 x 5.2-7.5 m room split by a wall (0.15-0.35 m
//!   thick) open 1.4-2.4 m at the far end: start and goal on either side.
//! - `narrow`: a wall across the room, 0.3-2 m thick (the passage's length),
//!   with one passage 0.6-1.6 m wide at a random y; passages under
//!   [`FIT_GAP_M`] come with a way around one end of the wall (1.3-2.2 m),
//!   wider ones with one too in a third of the seeds.
//! - `left_turn`: an L of corridors, 6-10 m east then 6-10 m north, each
//!   1.5-2.6 m wide, around a solid block.
//!
//! # Generated families
//! - `hills`: 10-16 x 9-14 m of 3-5 octaves of smooth noise (base cell 3-7
//!   m, gain 0.4-0.6) scaled so its steepest slope is 12-24 deg; start and
//!   goal on the flattest spots in the first and last thirds. Every slope is
//!   walkable, so every route is.
//! - `slopes`: one or two ridges 0.35-1.0 m high across the room, each cut
//!   into 1-5 lanes of planar ramps up to a plateau and down, 8-35 deg; the
//!   route's lane is gentle (8-20 deg), the others 18-35 deg with one of
//!   30-35 deg (too steep) in most; lanes meet in cliffs; the room is tilted
//!   0-4 deg.
//! - `rubble`: gentle ground with 1.5-3 stones drawn per square metre
//!   (boxes 0.1-0.8 m across, 0.03-0.55 m tall; those on the pads left
//!   out) and 15-40 bumps; on the route only stones up to 0.14 m, at half
//!   the density.
//! - `steps`: 3-6 terrace edges across the room (as many as fit, 2 m
//!   apart; yaw up to 15 deg), each 0.06-0.45 m up or down; edges over
//!   0.27 m get a half-height block of 1.3-2.2 m where the route meets
//!   them; 3-8 kerbs (0.2-0.45 m wide, 0.8-3 m long, 0.06-0.5 m tall; those
//!   over 0.28 m keep off the route).
//! - `ditches`: 3-5 trenches across the room (as many as fit; yaw up to 15
//!   deg): crossable ones (0.3-1.4 m wide, 0.06-0.22 m deep) run wall to
//!   wall; the others (0.5-1.6 m wide, 0.35-0.8 m deep) run from a wall to
//!   just short of the route, so the way is round their end (or become
//!   crossable where there is no room beside the route).
//! - `walls`: 2-4 walls across the room (0.12-0.4 m thick, yaw up to 20
//!   deg), each with a gap of 1.2-2.2 m where the route crosses it (wider
//!   if it crosses at a slant) and 0-2 more of 0.4-1.6 m elsewhere (some
//!   too narrow to pass); a wall whose pieces would close in on the route
//!   is left out.
//! - `mixed`: 13-16 x 7-11 m of gentle hills cut into 3-4 bands, each one
//!   feature of the above (rubble, steps, ditches, walls, a ramp ridge or
//!   steeper hills) along one route.
//!
//! Real terrain (a lidar map, grid_map's demo height images) is built by
//! [`real`], not by [`Scene::generate`].

use std::fmt;
use std::str::FromStr;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::ground::Ground;
use crate::PhysicsError;

mod build;
mod earthworks;
mod families;
mod features;
mod noise;
mod paper;
pub mod real;
pub mod walk;

#[cfg(test)]
mod tests;

/// Sample spacing of every generated field [m].
pub const FIELD_SPACING_M: f64 = 0.05;

/// How far walls stand above the highest ground under them [m].
pub const WALL_HEIGHT_M: f64 = 1.2;

/// The narrowest gap the scenes count as passable [m] (the robot needs
/// about 0.9 m): narrower passages always come with a way around.
pub const FIT_GAP_M: f64 = 1.1;

/// The pace time limits assume [m/s]: the slow gait's.
pub const LIMIT_SPEED_M_S: f64 = 0.2;

/// Time limits allow this many times the walking distance at
/// [`LIMIT_SPEED_M_S`] ...
pub const LIMIT_FACTOR: f64 = 3.0;

/// ... plus this much [s].
pub const LIMIT_MARGIN_S: f64 = 30.0;

/// Layouts drawn per `(family, seed)` before giving up.
const MAX_ATTEMPTS: u64 = 8;

/// What kind of world a scene is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// Risers up (and down) a walled corridor.
    Stairs,
    /// Undulating ground with bumps, dips and stones.
    Uneven,
    /// A room split by a wall, the goal back round its end.
    UTurn,
    /// A wall with one passage, maybe too narrow.
    Narrow,
    /// An L of corridors.
    LeftTurn,
    /// Rolling hills.
    Hills,
    /// Ridges of planar ramps, some too steep.
    Slopes,
    /// Dense stones.
    Rubble,
    /// Terrace edges and kerbs.
    Steps,
    /// Trenches, some to go round.
    Ditches,
    /// Walls with gaps.
    Walls,
    /// Bands of several of the above.
    Mixed,
    /// Real terrain, built by [`real`] (not in [`Family::ALL`]).
    Real,
}

impl Family {
    /// Every family [`Scene::generate`] builds.
    pub const ALL: [Family; 12] = [
        Family::Stairs,
        Family::Uneven,
        Family::UTurn,
        Family::Narrow,
        Family::LeftTurn,
        Family::Hills,
        Family::Slopes,
        Family::Rubble,
        Family::Steps,
        Family::Ditches,
        Family::Walls,
        Family::Mixed,
    ];

    /// The family's name (as serde writes it).
    pub fn name(self) -> &'static str {
        match self {
            Family::Stairs => "stairs",
            Family::Uneven => "uneven",
            Family::UTurn => "u_turn",
            Family::Narrow => "narrow",
            Family::LeftTurn => "left_turn",
            Family::Hills => "hills",
            Family::Slopes => "slopes",
            Family::Rubble => "rubble",
            Family::Steps => "steps",
            Family::Ditches => "ditches",
            Family::Walls => "walls",
            Family::Mixed => "mixed",
            Family::Real => "real",
        }
    }

    fn index(self) -> u64 {
        self as u64
    }
}

impl fmt::Display for Family {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Family {
    type Err = PhysicsError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Family::ALL
            .into_iter()
            .chain([Family::Real])
            .find(|f| f.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = Family::ALL.iter().map(|f| f.name()).collect();
                PhysicsError::Scene(format!(
                    "unknown scene family '{s}' (families: {})",
                    names.join(", ")
                ))
            })
    }
}

/// A world, where the robot starts, where it must go, and how long it may
/// take.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// `family-seed`, or the real terrain's name.
    pub name: String,
    /// What kind of world.
    pub family: Family,
    /// The seed it was drawn from.
    pub seed: u64,
    /// What it holds, with the values drawn.
    pub description: String,
    /// The ground (world frame, z up).
    pub ground: Ground,
    /// Start `[x, y, yaw]` [m, m, rad].
    pub start: [f64; 3],
    /// Goal `[x, y]` [m].
    pub goal: [f64; 2],
    /// Time limit [s].
    pub time_limit_s: f64,
}

impl Scene {
    /// The scene of `family` drawn from `seed`: the same for the same pair.
    pub fn generate(family: Family, seed: u64) -> Result<Scene, PhysicsError> {
        let mut last = None;
        for attempt in 0..MAX_ATTEMPTS {
            match Self::attempt(family, seed, attempt) {
                Ok(scene) => return Ok(scene),
                Err(e) => last = Some(e),
            }
        }
        Err(last.expect("at least one attempt"))
    }

    /// One draw of the layout, from stream `attempt`.
    fn attempt(family: Family, seed: u64, attempt: u64) -> Result<Scene, PhysicsError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream((family.index() << 8) | attempt);
        let r = &mut rng;
        let (builder, what) = match family {
            Family::Stairs => paper::stairs(r),
            Family::Uneven => paper::uneven(r),
            Family::UTurn => paper::u_turn(r),
            Family::Narrow => paper::narrow(r),
            Family::LeftTurn => paper::left_turn(r),
            Family::Hills => families::hills(r),
            Family::Slopes => families::slopes(r),
            Family::Rubble => families::rubble(r),
            Family::Steps => families::steps(r),
            Family::Ditches => families::ditches(r),
            Family::Walls => families::walls(r),
            Family::Mixed => families::mixed(r),
            Family::Real => {
                return Err(PhysicsError::Scene(
                    "real terrain is built from its data (scenes::real), not from a seed".into(),
                ))
            }
        };
        builder.finish(r, family, seed, what)
    }

    /// A scene of these parts whose start and goal are on walkable ground
    /// joined by a walkable route, inside its walls; its time limit from
    /// the route's walking distance.
    pub(crate) fn checked(
        name: String,
        family: Family,
        seed: u64,
        description: String,
        ground: Ground,
        start: [f64; 3],
        goal: [f64; 2],
    ) -> Result<Scene, PhysicsError> {
        let distance = build::route_check(&ground, [start[0], start[1]], goal)?;
        Ok(Scene {
            name,
            family,
            seed,
            description,
            ground,
            start,
            goal,
            time_limit_s: time_limit(distance),
        })
    }

    /// The walking distance from start to goal by [`walk::Walkability`]
    /// [m], or why there is no way.
    pub fn route_length(&self) -> Result<f64, PhysicsError> {
        build::route_check(&self.ground, [self.start[0], self.start[1]], self.goal)
    }

    /// The straight-line distance from start to goal [m].
    pub fn straight_distance(&self) -> f64 {
        (self.goal[0] - self.start[0]).hypot(self.goal[1] - self.start[1])
    }
}

/// The time limit for a route of `distance_m` [s].
pub fn time_limit(distance_m: f64) -> f64 {
    LIMIT_FACTOR * distance_m / LIMIT_SPEED_M_S + LIMIT_MARGIN_S
}
