//! Parameter checks: every value in range, the error naming the parameter
//! and the problem. The same checks run for a file, `-p` overrides and a
//! live parameter update.

use super::*;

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
        positive("grid.resolution_m", g.resolution_m)?;
        if g.min_points == 0 {
            return Err(invalid("grid.min_points", "must be at least 1"));
        }
        if g.max_fused_points == 0 {
            return Err(invalid("grid.max_fused_points", "must be at least 1"));
        }
        non_negative("grid.recentre_distance_m", g.recentre_distance_m)?;
        Ok(())
    }
}

impl Filters {
    fn validate(&self) -> Result<(), NavError> {
        let f = self;
        non_negative("filters.min_range_m", f.min_range_m)?;
        positive("filters.max_range_m", f.max_range_m)?;
        if f.min_range_m >= f.max_range_m {
            return Err(invalid(
                "filters.min_range_m",
                format!("must be below filters.max_range_m ({})", f.max_range_m),
            ));
        }
        let b = f.body_box_m;
        if b.iter().any(|v| !v.is_finite()) || b[0] > b[1] || b[2] > b[3] || b[4] > b[5] {
            return Err(invalid(
                "filters.body_box_m",
                "must be finite [x_min, x_max, y_min, y_max, z_min, z_max] with min <= max",
            ));
        }
        let hb = f.height_band_m;
        if hb.iter().any(|v| !v.is_finite()) || hb[0] >= hb[1] {
            return Err(invalid(
                "filters.height_band_m",
                "must be finite [low, high] with low < high",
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
        if p.max_sweeps == 0 {
            return Err(invalid("planner.max_sweeps", "must be at least 1"));
        }
        positive("planner.epsilon", p.epsilon)?;
        if !(p.gamma > 0.0 && p.gamma <= 1.0) {
            return Err(invalid(
                "planner.gamma",
                format!("must be in (0, 1], got {}", p.gamma),
            ));
        }
        positive("planner.goal_reward", p.goal_reward)?;
        if !(p.living_cost.is_finite() && p.living_cost < 0.0) {
            return Err(invalid(
                "planner.living_cost",
                format!("must be negative, got {}", p.living_cost),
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
        non_negative("planner.replan_period_s", p.replan_period_s)?;
        non_negative("planner.goal_tolerance_m", p.goal_tolerance_m)?;
        non_negative("planner.height_quantum_m", p.height_quantum_m)?;
        non_negative("planner.fill_unknown_m", p.fill_unknown_m)?;
        non_negative("planner.base_height_m", p.base_height_m)?;
        non_negative("planner.inpaint_m", p.inpaint_m)?;
        non_negative("planner.drop_estimate_m", p.drop_estimate_m)?;
        non_negative("planner.stall_timeout_s", p.stall_timeout_s)?;
        non_negative("planner.cell_hysteresis_m", p.cell_hysteresis_m)?;
        non_negative("planner.inflation_m", p.inflation_m)?;
        Ok(())
    }
}

impl Timeouts {
    fn validate(&self) -> Result<(), NavError> {
        positive("timeouts.odom_s", self.odom_s)?;
        positive("timeouts.cloud_s", self.cloud_s)?;
        Ok(())
    }
}

impl GaitTable {
    fn validate(&self) -> Result<(), NavError> {
        let t = self;
        if t.step_length_m.is_empty()
            || t.step_length_m.len() != t.step_height_m.len()
            || t.step_length_m.len() != t.rise_m.len()
        {
            return Err(invalid(
                "gaits",
                "step_length_m, step_height_m and rise_m must be non-empty and of equal length",
            ));
        }
        for (i, v) in t.step_length_m.iter().enumerate() {
            positive(&format!("gaits.step_length_m[{i}]"), *v)?;
        }
        for (i, v) in t.step_height_m.iter().chain(&t.rise_m).enumerate() {
            non_negative(&format!("gaits[{i}] height"), *v)?;
        }
        positive("gaits.cycle_s", t.cycle_s)?;
        non_negative("gaits.foot_reach_m", t.foot_reach_m)?;
        Ok(())
    }
}

impl LidarExtrinsic {
    fn validate(&self) -> Result<(), NavError> {
        if self
            .xyz_m
            .iter()
            .chain(&self.rpy_rad)
            .any(|v| !v.is_finite())
        {
            return Err(invalid("lidar", "xyz_m and rpy_rad must be finite"));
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
        positive("costmap.critical_step_m", self.critical_step_m)?;
        positive("costmap.critical_roughness_m", self.critical_roughness_m)?;
        for w in self.weights {
            non_negative("costmap.weights", w)?;
        }
        non_negative("costmap.cost_scale", self.cost_scale)?;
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

fn non_negative(name: &str, v: f64) -> Result<(), NavError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(name, format!("must be >= 0, got {v}")))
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
