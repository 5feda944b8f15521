//! Parameter checks: every value in range, the error naming the parameter
//! and the problem. The same checks run for a file, `-p` overrides and a
//! live parameter update.

use super::*;

/// Largest `grid.max_fused_points`: the grid allocates a weight per count.
pub const MAX_FUSED_POINTS: u32 = 65_536;
/// Largest `filters.max_cloud_points`: the decoder's own limit.
pub const MAX_CLOUD_POINTS: u64 = hexnav_msgs::pointcloud::MAX_POINTS;
/// Largest `planner.max_sweeps`.
pub const MAX_SWEEPS: usize = 10_000_000;
/// Largest range or height band of the filters [m].
const MAX_RANGE_M: f64 = 1000.0;
/// Largest offset on the robot (body box, lidar mounting, base height,
/// critical step) [m or rad].
const MAX_OFFSET_M: f64 = 100.0;
/// Longest period or timeout [s].
const MAX_PERIOD_S: f64 = 3600.0;
/// Largest step length, step height, rise or foot reach [m].
const MAX_GAIT_M: f64 = 10.0;
/// Largest `planner.inflation_m` [m].
const MAX_INFLATION_M: f64 = 2.0;
/// Most gaits a table may hold.
const MAX_GAITS: usize = 8;

impl GridParams {
    /// The window's edge [m]: no distance over the window exceeds it.
    pub fn edge_m(&self) -> f64 {
        self.size_cells as f64 * self.resolution_m
    }
}

impl Params {
    /// Checks every value; the error names the parameter and the problem.
    pub fn validate(&self) -> Result<(), NavError> {
        self.topics.validate()?;
        self.frames.validate()?;
        self.grid.validate()?;
        self.filters.validate()?;
        self.planner.validate(&self.grid)?;
        self.costmap.validate()?;
        self.timeouts.validate()?;
        self.gaits.validate()?;
        self.lidar.validate()
    }
}

impl Topics {
    fn validate(&self) -> Result<(), NavError> {
        for (name, topic) in [
            ("topics.points", &self.points),
            ("topics.odom", &self.odom),
            ("topics.goal", &self.goal),
            ("topics.tf", &self.tf),
            ("topics.tf_static", &self.tf_static),
            ("topics.path", &self.path),
            ("topics.gait_plan", &self.gait_plan),
            ("topics.height_map", &self.height_map),
            ("topics.status", &self.status),
        ] {
            check_topic(name, topic)?;
        }
        if !self.cmd_vel.is_empty() {
            check_topic("topics.cmd_vel", &self.cmd_vel)?;
        }
        Ok(())
    }
}

impl Frames {
    fn validate(&self) -> Result<(), NavError> {
        for (name, frame) in [("frames.odom", &self.odom), ("frames.base", &self.base)] {
            if frame.trim().is_empty() {
                return Err(invalid(name, "must not be empty"));
            }
        }
        Ok(())
    }
}

impl GridParams {
    fn validate(&self) -> Result<(), NavError> {
        let g = self;
        if !(8..=4096).contains(&g.size_cells) {
            return Err(invalid(
                "grid.size_cells",
                format!("must be in 8..=4096, got {}", g.size_cells),
            ));
        }
        in_range("grid.resolution_m", g.resolution_m, 0.01, 10.0)?;
        if g.min_points == 0 {
            return Err(invalid("grid.min_points", "must be at least 1"));
        }
        if !(1..=MAX_FUSED_POINTS).contains(&g.max_fused_points) {
            return Err(invalid(
                "grid.max_fused_points",
                format!(
                    "must be in 1..={MAX_FUSED_POINTS} (its table of weights is allocated), got {}",
                    g.max_fused_points
                ),
            ));
        }
        in_range(
            "grid.recentre_distance_m",
            g.recentre_distance_m,
            0.0,
            g.edge_m(),
        )?;
        Ok(())
    }
}

impl Filters {
    fn validate(&self) -> Result<(), NavError> {
        let f = self;
        in_range("filters.min_range_m", f.min_range_m, 0.0, MAX_RANGE_M)?;
        in_range("filters.max_range_m", f.max_range_m, 0.0, MAX_RANGE_M)?;
        if f.min_range_m >= f.max_range_m {
            return Err(invalid(
                "filters.min_range_m",
                format!("must be below filters.max_range_m ({})", f.max_range_m),
            ));
        }
        let b = f.body_box_m;
        if b.iter().any(|v| !within(*v, MAX_OFFSET_M)) || b[0] > b[1] || b[2] > b[3] || b[4] > b[5]
        {
            return Err(invalid(
                "filters.body_box_m",
                "must be [x_min, x_max, y_min, y_max, z_min, z_max] within +-100 m with min <= max",
            ));
        }
        if !(1..=MAX_CLOUD_POINTS).contains(&f.max_cloud_points) {
            return Err(invalid(
                "filters.max_cloud_points",
                format!(
                    "must be in 1..={MAX_CLOUD_POINTS}, got {}",
                    f.max_cloud_points
                ),
            ));
        }
        in_range("filters.odom_jump_m", f.odom_jump_m, 0.0, MAX_RANGE_M)?;
        let hb = f.height_band_m;
        if hb.iter().any(|v| !within(*v, MAX_RANGE_M)) || hb[0] >= hb[1] {
            return Err(invalid(
                "filters.height_band_m",
                "must be [low, high] within +-1000 m with low < high",
            ));
        }
        Ok(())
    }
}

impl PlannerParams {
    fn validate(&self, grid: &GridParams) -> Result<(), NavError> {
        let p = self;
        if p.weights.trim().is_empty() {
            return Err(invalid("planner.weights", "must name a weight file"));
        }
        if !(1..=MAX_SWEEPS).contains(&p.max_sweeps) {
            return Err(invalid(
                "planner.max_sweeps",
                format!("must be in 1..={MAX_SWEEPS}, got {}", p.max_sweeps),
            ));
        }
        positive("planner.epsilon", p.epsilon)?;
        in_range("planner.epsilon", p.epsilon, 0.0, 1e3)?;
        if !(p.gamma > 0.0 && p.gamma <= 1.0) {
            return Err(invalid(
                "planner.gamma",
                format!("must be in (0, 1], got {}", p.gamma),
            ));
        }
        positive("planner.goal_reward", p.goal_reward)?;
        in_range("planner.goal_reward", p.goal_reward, 0.0, 1e6)?;
        if !(p.living_cost < 0.0 && p.living_cost >= -1e6) {
            return Err(invalid(
                "planner.living_cost",
                format!("must be in [-1e6, 0), got {}", p.living_cost),
            ));
        }
        if !(p.prune_below.is_finite() && (0.0..1.0).contains(&p.prune_below)) {
            return Err(invalid(
                "planner.prune_below",
                format!("must be in [0, 1), got {}", p.prune_below),
            ));
        }
        if !["mean", "visible_max"].contains(&grid.height_estimate.as_str()) {
            return Err(invalid(
                "grid.height_estimate",
                format!(
                    "must be mean or visible_max, got {:?}",
                    grid.height_estimate
                ),
            ));
        }
        if !["cin", "rule", "costmap"].contains(&p.kind.as_str()) {
            return Err(invalid(
                "planner.kind",
                format!("must be cin, rule or costmap, got {:?}", p.kind),
            ));
        }
        if !["off", "uncertain", "all"].contains(&p.symmetrise.as_str()) {
            return Err(invalid(
                "planner.symmetrise",
                format!("must be off, uncertain or all, got {:?}", p.symmetrise),
            ));
        }
        p.validate_ranges(grid)
    }

    /// The numeric ranges of the planner's distances and periods.
    fn validate_ranges(&self, grid: &GridParams) -> Result<(), NavError> {
        let p = self;
        in_range(
            "planner.replan_period_s",
            p.replan_period_s,
            0.0,
            MAX_PERIOD_S,
        )?;
        in_range("planner.height_quantum_m", p.height_quantum_m, 0.0, 1.0)?;
        in_range("planner.base_height_m", p.base_height_m, 0.0, MAX_OFFSET_M)?;
        in_range(
            "planner.stall_timeout_s",
            p.stall_timeout_s,
            0.0,
            MAX_PERIOD_S,
        )?;
        // Distances over the window: the layers loop over the cells within
        // them, so none may exceed the window's edge.
        let edge = grid.edge_m();
        for (name, v) in [
            ("planner.goal_tolerance_m", p.goal_tolerance_m),
            ("planner.fill_unknown_m", p.fill_unknown_m),
            ("planner.inpaint_m", p.inpaint_m),
            ("planner.drop_estimate_m", p.drop_estimate_m),
            ("planner.cell_hysteresis_m", p.cell_hysteresis_m),
        ] {
            in_range(name, v, 0.0, edge)?;
        }
        // Inflation tests every cell against the square of cells within
        // it: at most 2 m (Nav2's inflation radii are a metre or two).
        in_range(
            "planner.inflation_m",
            p.inflation_m,
            0.0,
            edge.min(MAX_INFLATION_M),
        )?;
        in_range("planner.max_slope_deg", p.max_slope_deg, 0.0, 90.0)?;
        Ok(())
    }
}

impl Timeouts {
    fn validate(&self) -> Result<(), NavError> {
        positive("timeouts.odom_s", self.odom_s)?;
        positive("timeouts.cloud_s", self.cloud_s)?;
        in_range("timeouts.odom_s", self.odom_s, 0.0, MAX_PERIOD_S)?;
        in_range("timeouts.cloud_s", self.cloud_s, 0.0, MAX_PERIOD_S)?;
        positive("timeouts.plan_s", self.plan_s)?;
        in_range("timeouts.plan_s", self.plan_s, 0.0, MAX_PERIOD_S)?;
        in_range("timeouts.cloud_age_s", self.cloud_age_s, 0.0, MAX_PERIOD_S)?;
        Ok(())
    }
}

impl GaitTable {
    fn validate(&self) -> Result<(), NavError> {
        let t = self;
        if t.step_length_m.is_empty()
            || t.step_length_m.len() > MAX_GAITS
            || t.step_length_m.len() != t.step_height_m.len()
            || t.step_length_m.len() != t.rise_m.len()
        {
            return Err(invalid(
                "gaits",
                "step_length_m, step_height_m and rise_m must hold 1 to 8 gaits each, as many in each",
            ));
        }
        for (i, v) in t.step_length_m.iter().enumerate() {
            let name = format!("gaits.step_length_m[{i}]");
            positive(&name, *v)?;
            in_range(&name, *v, 0.0, MAX_GAIT_M)?;
        }
        for (i, v) in t.step_height_m.iter().enumerate() {
            in_range(&format!("gaits.step_height_m[{i}]"), *v, 0.0, MAX_GAIT_M)?;
        }
        for (i, v) in t.rise_m.iter().enumerate() {
            in_range(&format!("gaits.rise_m[{i}]"), *v, 0.0, MAX_GAIT_M)?;
        }
        positive("gaits.cycle_s", t.cycle_s)?;
        in_range("gaits.cycle_s", t.cycle_s, 0.0, MAX_PERIOD_S)?;
        in_range("gaits.foot_reach_m", t.foot_reach_m, 0.0, MAX_GAIT_M)?;
        Ok(())
    }
}

impl LidarExtrinsic {
    fn validate(&self) -> Result<(), NavError> {
        if self
            .xyz_m
            .iter()
            .chain(&self.rpy_rad)
            .any(|v| !within(*v, MAX_OFFSET_M))
        {
            return Err(invalid("lidar", "xyz_m and rpy_rad must be within +-100"));
        }
        Ok(())
    }
}

pub(super) fn invalid(name: &str, problem: impl Into<String>) -> NavError {
    NavError::InvalidParam {
        name: name.into(),
        problem: problem.into(),
    }
}

impl CostmapParams {
    fn validate(&self) -> Result<(), NavError> {
        positive("costmap.window_radius_m", self.window_radius_m)?;
        if self.window_radius_m > 2.0 {
            return Err(invalid(
                "costmap.window_radius_m",
                format!("must be at most 2 m, got {}", self.window_radius_m),
            ));
        }
        positive("costmap.critical_slope_rad", self.critical_slope_rad)?;
        in_range(
            "costmap.critical_slope_rad",
            self.critical_slope_rad,
            0.0,
            std::f64::consts::FRAC_PI_2,
        )?;
        positive("costmap.critical_step_m", self.critical_step_m)?;
        in_range(
            "costmap.critical_step_m",
            self.critical_step_m,
            0.0,
            MAX_OFFSET_M,
        )?;
        positive("costmap.critical_roughness_m", self.critical_roughness_m)?;
        in_range(
            "costmap.critical_roughness_m",
            self.critical_roughness_m,
            0.0,
            MAX_OFFSET_M,
        )?;
        for w in self.weights {
            in_range("costmap.weights", w, 0.0, 1e3)?;
        }
        in_range("costmap.cost_scale", self.cost_scale, 0.0, 1e3)?;
        if !(0.0..=1.0).contains(&self.unknown_traversability) {
            return Err(invalid(
                "costmap.unknown_traversability",
                format!("must be in [0, 1], got {}", self.unknown_traversability),
            ));
        }
        Ok(())
    }
}

fn positive(name: &str, v: f64) -> Result<(), NavError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(name, format!("must be a positive number, got {v}")))
    }
}

/// True if `v` is a number within `+-limit` (NaN is not).
fn within(v: f64, limit: f64) -> bool {
    v.is_finite() && v.abs() <= limit
}

fn in_range(name: &str, v: f64, lo: f64, hi: f64) -> Result<(), NavError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(invalid(name, format!("must be in [{lo}, {hi}], got {v}")))
    }
}

/// ROS 2 topic name rules (the subset that matters: non-empty, no spaces,
/// `[A-Za-z0-9_/~{}]`, no `//`, not ending in `/`).
fn check_topic(name: &str, topic: &str) -> Result<(), NavError> {
    crate::names::resolve(topic, "/", "hexnav")
        .map(|_| ())
        .map_err(|e| {
            let problem = match &e {
                NavError::BadName { problem, .. } => problem.to_string(),
                other => other.to_string(),
            };
            invalid(
                name,
                format!("{topic:?} is not a valid ROS topic name: {problem}"),
            )
        })
}
