//! Action sets: the benchmark mechanisms (NEWS, Moore) and the hexapod's
//! 8 directions x 3 triangle gaits.

use serde::Serialize;

/// Which set of actions an environment uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Mechanism {
    /// 4 moves in GPPN's order N, E, W, S (N = row - 1, E = col + 1).
    News,
    /// 8 moves in GPPN's order N, E, W, S, NE, NW, SE, SW.
    Moore,
    /// The hexapod: 8 directions (E, NE, N, NW, W, SW, S, SE counter-clockwise
    /// from +x, rows along +y) x 3 triangle gaits.
    Hexapod,
}

impl Mechanism {
    /// The lowercase name used on the command line and in weight metadata.
    pub fn name(self) -> &'static str {
        match self {
            Mechanism::News => "news",
            Mechanism::Moore => "moore",
            Mechanism::Hexapod => "hexapod",
        }
    }
}

/// One triangle gait: (step length, step height, rise) plus the height difference
/// it can climb between neighbouring cells.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Gait {
    /// Horizontal distance per tripod cycle.
    pub step_length_m: f32,
    /// How high a foot lifts.
    pub step_height_m: f32,
    /// How far the body rises during the cycle.
    pub rise_m: f32,
    /// Largest |height difference| between neighbouring cells this gait climbs.
    pub max_climb_m: f32,
}

/// The paper's three gaits: high and short, middle, long and low.
pub const HEXAPOD_GAITS: [Gait; 3] = [
    Gait {
        step_length_m: 0.1,
        step_height_m: 0.3,
        rise_m: 0.3,
        max_climb_m: 0.3,
    },
    Gait {
        step_length_m: 0.2,
        step_height_m: 0.2,
        rise_m: 0.2,
        max_climb_m: 0.2,
    },
    Gait {
        step_length_m: 0.3,
        step_height_m: 0.1,
        rise_m: 0.1,
        max_climb_m: 0.1,
    },
];

/// The hexapod's 8 directions as `(dx, dy)`, counter-clockwise from +x.
pub const HEXAPOD_DIRECTIONS: [(i32, i32); 8] = [
    (1, 0),
    (1, 1),
    (0, 1),
    (-1, 1),
    (-1, 0),
    (-1, -1),
    (0, -1),
    (1, -1),
];

/// A map of `(drow, dcol)` offsets.
type Symmetry = fn(i32, i32) -> (i32, i32);

/// The 8 symmetries of the square acting on `(drow, dcol)` offsets.
const SYMMETRIES: [Symmetry; 8] = [
    |r, c| (r, c),
    |r, c| (c, -r),
    |r, c| (-r, -c),
    |r, c| (-c, r),
    |r, c| (r, -c),
    |r, c| (-r, c),
    |r, c| (c, r),
    |r, c| (-c, -r),
];

const DIRECTION_NAMES: [&str; 8] = ["E", "NE", "N", "NW", "W", "SW", "S", "SE"];

/// One action: a move to a neighbouring cell with its cost and climb limit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Action {
    /// Short name, e.g. `N` or `E/g2`.
    pub name: String,
    /// Row offset of the intended destination.
    pub drow: i32,
    /// Column offset of the intended destination.
    pub dcol: i32,
    /// Cost of attempting the action, in steps (mazes, terrain) or tripod cycles
    /// (hexapod). The living cost of the action is `living_cost * cost`.
    pub cost: f32,
    /// Largest |height difference| the move can climb (infinite for mazes).
    pub max_climb_m: f32,
    /// Hexapod direction index 0..7, if this is a hexapod action.
    pub direction: Option<usize>,
    /// Hexapod gait index 0..2, if this is a hexapod action.
    pub gait: Option<usize>,
}

/// An ordered set of actions; the index of an action is its id everywhere.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ActionSet {
    /// Which mechanism this is.
    pub mechanism: Mechanism,
    /// The actions in their canonical order.
    pub actions: Vec<Action>,
}

fn unit(name: &str, drow: i32, dcol: i32, max_climb_m: f32) -> Action {
    Action {
        name: name.to_string(),
        drow,
        dcol,
        cost: 1.0,
        max_climb_m,
        direction: None,
        gait: None,
    }
}

impl ActionSet {
    /// GPPN's NEWS moves with unit cost and no climb limit (mazes).
    pub fn news() -> Self {
        Self::news_with_climb(f32::INFINITY)
    }

    /// GPPN's Moore moves with unit cost and no climb limit (mazes).
    pub fn moore() -> Self {
        Self::moore_with_climb(f32::INFINITY)
    }

    /// NEWS moves with a climb limit.
    pub fn news_with_climb(max_climb_m: f32) -> Self {
        Self {
            mechanism: Mechanism::News,
            actions: vec![
                unit("N", -1, 0, max_climb_m),
                unit("E", 0, 1, max_climb_m),
                unit("W", 0, -1, max_climb_m),
                unit("S", 1, 0, max_climb_m),
            ],
        }
    }

    /// Moore moves with a climb limit (the terrain benchmark).
    pub fn moore_with_climb(max_climb_m: f32) -> Self {
        let mut set = Self::news_with_climb(max_climb_m);
        set.mechanism = Mechanism::Moore;
        set.actions.extend([
            unit("NE", -1, 1, max_climb_m),
            unit("NW", -1, -1, max_climb_m),
            unit("SE", 1, 1, max_climb_m),
            unit("SW", 1, -1, max_climb_m),
        ]);
        set
    }

    /// The hexapod's 24 actions, index `gait * 8 + direction`, on cells of
    /// `resolution_m`. The cost is the number of tripod cycles the move needs.
    pub fn hexapod(resolution_m: f32) -> Self {
        let mut actions = Vec::with_capacity(24);
        for (g, gait) in HEXAPOD_GAITS.iter().enumerate() {
            for (d, &(dx, dy)) in HEXAPOD_DIRECTIONS.iter().enumerate() {
                let distance = resolution_m * ((dx * dx + dy * dy) as f32).sqrt();
                actions.push(Action {
                    name: format!("{}/g{}", DIRECTION_NAMES[d], g),
                    drow: dy,
                    dcol: dx,
                    cost: distance / gait.step_length_m,
                    max_climb_m: gait.max_climb_m,
                    direction: Some(d),
                    gait: Some(g),
                });
            }
        }
        Self {
            mechanism: Mechanism::Hexapod,
            actions,
        }
    }

    /// Number of actions.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// True if there are no actions.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// The action names joined by commas (stored in weight metadata).
    pub fn names(&self) -> String {
        self.actions
            .iter()
            .map(|a| a.name.as_str())
            .collect::<Vec<_>>()
            .join(",")
    }

    /// For each symmetry of the square under which this action set is closed:
    /// the `F x F` patch permutation (`perm[k]` = where cell `k` goes) and the
    /// action map (`amap[a]` = the image of action `a`). The identity comes
    /// first. The dynamics depend only on the destination's height and
    /// ground, so a rotated or mirrored transition is as real as the original.
    pub fn symmetries(&self, f: usize) -> Vec<(Vec<usize>, Vec<usize>)> {
        let r = (f / 2) as i32;
        SYMMETRIES
            .iter()
            .filter_map(|t| {
                let perm: Vec<usize> = (0..f * f)
                    .map(|k| {
                        let (dr, dc) = t(k as i32 / f as i32 - r, k as i32 % f as i32 - r);
                        ((dr + r) * f as i32 + dc + r) as usize
                    })
                    .collect();
                let amap: Option<Vec<usize>> = self
                    .actions
                    .iter()
                    .map(|a| {
                        let (dr, dc) = t(a.drow, a.dcol);
                        self.actions
                            .iter()
                            .position(|b| b.drow == dr && b.dcol == dc && b.gait == a.gait)
                    })
                    .collect();
                amap.map(|amap| (perm, amap))
            })
            .collect()
    }

    /// Largest |row or column offset| of any action (the patch radius it needs).
    pub fn reach(&self) -> usize {
        self.actions
            .iter()
            .map(|a| a.drow.unsigned_abs().max(a.dcol.unsigned_abs()) as usize)
            .max()
            .unwrap_or(0)
    }

    /// The highest climb of any action [m] (0 for none).
    pub fn max_climb(&self) -> f32 {
        self.actions
            .iter()
            .map(|a| a.max_climb_m)
            .fold(0.0f32, f32::max)
    }
}
