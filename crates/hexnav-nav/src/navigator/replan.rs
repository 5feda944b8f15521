//! Replanning: the planning map through the kernel layers into value
//! iteration (warm-started from the last plan's values when the goal and
//! window allow) and a policy, or a stop when none can be had.

use super::*;

impl Navigator {
    pub(super) fn replan(
        &mut self,
        now_ns: u64,
        goal: Goal,
        robot: &Isometry3<f64>,
        out: &mut Vec<Output>,
    ) {
        let t0 = (self.timer)();
        self.goal_changed = false;
        self.dirty = false;
        let pm = match self.planning_map(goal, robot) {
            None => return,
            Some(Err(reason)) => {
                self.plan = None;
                return self.stop(now_ns, StatusMsg::NO_PATH, reason.into(), out);
            }
            Some(Ok(pm)) => pm,
        };
        let traversability = if self.params.planner.kind == "costmap" {
            let res = self.params.grid.resolution_m;
            costmap::traversability(&pm.map, &pm.unknown, res, &self.params.costmap)
        } else {
            Vec::new()
        };
        let kernels = self.kernels(&pm, &traversability);
        let cancel = self.cancel.clone();
        let stop = move || {
            cancel
                .as_ref()
                .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
        };
        if stop() {
            return self.cancelled();
        }
        self.counters.plans += 1;
        match self.solve(&pm, &kernels, &traversability, &stop) {
            Err(CoreError::Cancelled) => {
                self.counters.plans -= 1;
                self.cancelled();
            }
            Ok(result) => {
                let ms = ((self.timer)().saturating_sub(t0)) as f32 / 1e6;
                self.adopt(now_ns, pm, kernels, result, robot, ms, out);
            }
            Err(CoreError::NoPath { .. })
                if self.params.planner.forget_stalls_on_no_path
                    && !(self.failed.is_empty()
                        && self.disproved.is_empty()
                        && self.refused.is_empty()) =>
            {
                // Recovery (as Nav2 clears its costmap): what the stalls
                // taught may be what walls the robot in (a step that failed
                // once on a foot's placement); forget it and plan again.
                self.failed.clear();
                self.disproved.clear();
                self.refused.clear();
                self.counters.stall_resets += 1;
                self.replan(now_ns, goal, robot, out);
            }
            Err(e) => {
                let ms = ((self.timer)().saturating_sub(t0)) as f32 / 1e6;
                self.no_path(now_ns, &pm, e, ms, out);
            }
        }
    }

    /// A plan found: it becomes the current plan, and is published.
    #[allow(clippy::too_many_arguments)]
    fn adopt(
        &mut self,
        now_ns: u64,
        pm: PlanningMap,
        kernels: Kernels,
        result: hexnav_core::planner::Plan,
        robot: &Isometry3<f64>,
        ms: f32,
        out: &mut Vec<Output>,
    ) {
        let iterations = result.value_map.iterations as u32;
        let current = CurrentPlan {
            kernels,
            value_map: result.value_map,
            map: pm.map,
            unknown: pm.unknown,
            goal_cell: pm.goal_cell,
            origin: pm.origin,
            path_cells: result.path.cells,
            path_actions: result.path.actions,
            planned_ns: now_ns,
            note: pm.note,
            clipped: pm.clipped,
        };
        self.state = if current.clipped {
            StatusMsg::GOAL_CLIPPED
        } else {
            StatusMsg::FOLLOWING
        };
        self.publish_plan(now_ns, &current, robot, ms, iterations, true, out);
        self.plan = Some(current);
    }

    /// No plan: a stop that says why, after the map the planner saw.
    fn no_path(
        &mut self,
        now_ns: u64,
        pm: &PlanningMap,
        e: CoreError,
        ms: f32,
        out: &mut Vec<Output>,
    ) {
        let reason = match e {
            CoreError::NoPath { .. } => {
                format!("no path to the goal through the current grid ({e})")
            }
            e => e.to_string(),
        };
        self.plan = None;
        // The map still shows what the planner saw.
        out.push(Output::HeightMap(self.grid_map(
            now_ns,
            &pm.map,
            &pm.unknown,
            None,
        )));
        self.stop(now_ns, StatusMsg::NO_PATH, reason, out);
        if let Some(Output::Status(s)) = out.last_mut() {
            s.planning_time_ms = ms;
        }
    }

    /// The planner's kernels on the planning map (the module's, or the
    /// rule's for `planner.kind` rule and costmap), with the kernel layers
    /// applied; cells the costmap's `traversability` scores lethal are
    /// closed.
    fn kernels(&mut self, pm: &PlanningMap, traversability: &[f32]) -> Kernels {
        let p = &self.params.planner;
        let (map, unknown) = (&pm.map, &pm.unknown);
        let mut kernels = if p.kind == "cin" {
            self.module_kernels(pm)
        } else {
            let dynamics = hexnav_core::env::Dynamics {
                actions: self.actions.clone(),
                slip: 0.0,
            };
            Kernels::from_dynamics(map, &dynamics)
        };
        let closed: Vec<bool> = traversability.iter().map(|&t| t < 0.0).collect();
        let input = layers::LayerInput {
            map,
            unknown,
            drops: &pm.drops,
            origin: pm.origin,
            goal: pm.goal_cell,
            closed: &closed,
        };
        layers::KernelLayers::new(self, &input).apply(&mut kernels);
        kernels
    }

    /// The capability module's kernels on the planning map.
    fn module_kernels(&mut self, pm: &PlanningMap) -> Kernels {
        let p = &self.params.planner;
        let (map, unknown) = (&pm.map, &pm.unknown);
        // Unknown cells away from the window's edge have every action
        // overridden by the layers (only the high step crosses them), so
        // the module is not asked about them.
        let edge = self.actions.reach();
        let (rows, cols) = (map.rows(), map.cols());
        let placeholder: Vec<bool> = if p.allow_unknown {
            (0..map.len())
                .map(|i| {
                    let (r, c) = (i / cols, i % cols);
                    unknown[i] && r >= edge && c >= edge && r + edge < rows && c + edge < cols
                })
                .collect()
        } else {
            Vec::new()
        };
        Kernels::from_model_except(
            map,
            &self.model,
            f32::INFINITY,
            self.kernel_options,
            &mut self.cache,
            &placeholder,
            if p.allow_unknown && p.unknown_reads_level {
                unknown
            } else {
                &[]
            },
        )
    }

    /// The plan over `kernels`: value iteration (warm-started), or for
    /// `planner.kind` costmap Dijkstra over the moves' traversability
    /// costs.
    fn solve(
        &self,
        pm: &PlanningMap,
        kernels: &Kernels,
        traversability: &[f32],
        stop: &dyn Fn() -> bool,
    ) -> Result<hexnav_core::planner::Plan, CoreError> {
        if self.params.planner.kind == "costmap" {
            let cols = pm.map.cols();
            // The goal is never closed (as the layers never close it).
            let cost = |_: Cell, a: usize, to: Cell| {
                let t = traversability[to.row * cols + to.col];
                let t = if to == pm.goal_cell { t.max(0.0) } else { t };
                costmap::move_cost(self.actions.actions[a].cost, t, &self.params.costmap)
            };
            let reward = self.params.planner.goal_reward as f32;
            return hexnav_core::planner::plan_shortest(
                kernels,
                pm.start,
                pm.goal_cell,
                reward,
                &cost,
            );
        }
        let warm = self.plan.as_ref().and_then(|p| {
            shifted_values(
                &p.value_map.values,
                p.goal_cell,
                p.origin,
                pm.goal_cell,
                pm.origin,
            )
        });
        plan_until(
            kernels,
            pm.start,
            pm.goal_cell,
            self.vi,
            warm.as_ref(),
            stop,
        )
    }

    /// A plan given up for a newer request: nothing published, the next
    /// input plans again.
    pub(super) fn cancelled(&mut self) {
        self.counters.cancelled += 1;
        self.goal_changed = self.goal.is_some();
        self.dirty = true;
    }
}
