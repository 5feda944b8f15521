//! The publisher: the only part of the Navigator that builds wire messages
//! (path, gait plan, grid_map height map in its column-major layout,
//! status).

use super::*;

impl Navigator {
    pub(super) fn header(&self, now_ns: u64) -> Header {
        Header {
            stamp: time(now_ns),
            frame_id: self.params.frames.odom.clone(),
        }
    }

    pub(super) fn stop(&mut self, now_ns: u64, state: u8, reason: String, out: &mut Vec<Output>) {
        let header = self.header(now_ns);
        out.push(Output::GaitPlan(GaitPlan {
            header: header.clone(),
            commands: Vec::new(),
            poses: Vec::new(),
        }));
        out.push(Output::Path(Path {
            header,
            poses: Vec::new(),
        }));
        self.state = state;
        self.last_reason = reason.clone();
        let status = self.status(now_ns, reason, 0.0, 0, None);
        out.push(Output::Status(status));
    }

    pub(super) fn status(
        &self,
        now_ns: u64,
        reason: String,
        planning_ms: f32,
        iterations: u32,
        path: Option<(&[Cell], &[usize])>,
    ) -> NavigatorStatus {
        let goal = self
            .goal
            .map(|g| Point {
                x: g.x,
                y: g.y,
                z: g.z,
            })
            .unwrap_or_default();
        let distance = match (self.goal, self.odom.latest()) {
            (Some(g), Some((_, r))) => {
                let v = r.translation.vector;
                ((g.x - v.x).powi(2) + (g.y - v.y).powi(2)).sqrt() as f32
            }
            _ => f32::NAN,
        };
        let (path_cells, cycles) = match path {
            Some((cells, actions)) => {
                let res = self.params.grid.resolution_m;
                let gaits = &self.params.gaits;
                let walked = gait::reach_gaits(actions, gaits, res);
                let cmds = gait::commands(&walked, gaits, res, 0.0);
                (cells.len() as u32, cmds.iter().map(|c| c.cycles).sum())
            }
            None => (0, 0),
        };
        NavigatorStatus {
            header: self.header(now_ns),
            state: self.state,
            reason,
            planning_time_ms: planning_ms,
            iterations,
            path_cells,
            distance_to_goal_m: distance,
            cycles_to_goal: cycles,
            goal,
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub(super) fn publish_plan(
        &mut self,
        now_ns: u64,
        plan: &CurrentPlan,
        robot: &Isometry3<f64>,
        planning_ms: f32,
        iterations: u32,
        with_map: bool,
        out: &mut Vec<Output>,
    ) {
        let Some(grid) = self.grid.as_ref() else {
            return;
        };
        let header = self.header(now_ns);
        let res = grid.resolution();
        let poses = path_poses(grid, plan);
        let walked = gait::reach_gaits(&plan.path_actions, &self.params.gaits, res);
        let mut commands = gait::commands(&walked, &self.params.gaits, res, yaw(robot));
        if let Some(first) = commands.first_mut() {
            walk_from_the_base(grid, plan, &walked, robot, first);
        }
        out.push(Output::Path(Path {
            header: header.clone(),
            poses: poses
                .iter()
                .map(|p| PoseStamped {
                    header: header.clone(),
                    pose: *p,
                })
                .collect(),
        }));
        out.push(Output::GaitPlan(GaitPlan {
            header,
            commands,
            poses,
        }));
        if with_map {
            out.push(Output::HeightMap(self.grid_map(
                now_ns,
                &plan.map,
                &plan.unknown,
                Some((&plan.value_map, plan.goal_cell)),
            )));
        }
        self.last_reason = plan.note.clone();
        let status = self.status(
            now_ns,
            plan.note.clone(),
            planning_ms,
            iterations,
            Some((&plan.path_cells, &plan.path_actions)),
        );
        out.push(Output::Status(status));
    }

    /// The map the Navigator would plan on now, as `/hexnav/height_map`
    /// carries it (no value layer), for a robot something else drives: an
    /// exploration walk records what the robot perceived at each of its
    /// steps. `None` before a cloud and odometry, or with no ground under
    /// the robot yet.
    pub fn perceived_map(&self, now_ns: u64) -> Option<GridMap> {
        let (_, robot) = self.odom.latest()?;
        let t = robot.translation.vector;
        let here = Goal {
            x: t.x,
            y: t.y,
            z: t.z,
        };
        let pm = self.planning_map(here, &robot)?.ok()?;
        Some(self.grid_map(now_ns, &pm.map, &pm.unknown, None))
    }

    /// The window as a grid_map message: layers `elevation` (the planning
    /// map's height, NaN where `unknown`), `count` (points) and `value` (V, NaN where no way to
    /// the goal), in grid_map's storage order (column-major, index (0, 0) at
    /// the +x +y corner).
    pub(super) fn grid_map(
        &self,
        now_ns: u64,
        map: &HeightMap,
        unknown: &[bool],
        values: Option<(&ValueMap, Cell)>,
    ) -> GridMap {
        let Some(grid) = self.grid.as_ref() else {
            return GridMap::default();
        };
        let n = grid.size();
        let (cx, cy) = grid.centre();
        let counts = grid.counts();
        let layer = |f: &dyn Fn(Cell) -> f32| {
            let mut data = Vec::with_capacity(n * n);
            // grid_map index (i, j): i along -x, j along -y; column-major.
            for j in 0..n {
                for i in 0..n {
                    data.push(f(Cell::new(n - 1 - j, n - 1 - i)));
                }
            }
            Float32MultiArray {
                layout: MultiArrayLayout {
                    dim: vec![
                        MultiArrayDimension {
                            label: "column_index".into(),
                            size: n as u32,
                            stride: (n * n) as u32,
                        },
                        MultiArrayDimension {
                            label: "row_index".into(),
                            size: n as u32,
                            stride: n as u32,
                        },
                    ],
                    data_offset: 0,
                },
                data,
            }
        };
        let elevation = layer(&|c| {
            if unknown[c.row * map.cols() + c.col] {
                f32::NAN
            } else {
                map[c]
            }
        });
        let count = layer(&|c| counts[c] as f32);
        let value = layer(&|c| match values {
            Some((v, goal)) if v.reaches_goal(c) || c == goal => v.values[c],
            _ => f32::NAN,
        });
        let mut pose = Pose::default();
        pose.position.x = cx;
        pose.position.y = cy;
        pose.orientation = Quaternion::identity();
        GridMap {
            header: self.header(now_ns),
            info: GridMapInfo {
                resolution: grid.resolution(),
                length_x: n as f64 * grid.resolution(),
                length_y: n as f64 * grid.resolution(),
                pose,
            },
            layers: vec!["elevation".into(), "count".into(), "value".into()],
            basic_layers: vec!["elevation".into()],
            data: vec![elevation, count, value],
            outer_start_index: 0,
            inner_start_index: 0,
        }
    }
}

/// The path's poses: each cell's centre at its height, facing the
/// direction of the action taken from it.
fn path_poses(grid: &HeightGrid, plan: &CurrentPlan) -> Vec<Pose> {
    plan.path_cells
        .iter()
        .enumerate()
        .map(|(i, &c)| {
            let (x, y) = grid.cell_centre(c);
            let a = plan
                .path_actions
                .get(i)
                .or(plan.path_actions.last())
                .copied()
                .unwrap_or(0);
            let z = plan.map[c];
            let iso = Isometry3::new(
                nalgebra::Vector3::new(x, y, if z.is_finite() { z as f64 } else { 0.0 }),
                nalgebra::Vector3::z() * gait::direction_yaw(a % 8),
            );
            pose_from_isometry(&iso)
        })
        .collect()
}

/// Makes the first command walk from where the base is to the centre of its
/// segment's last cell.
fn walk_from_the_base(
    grid: &HeightGrid,
    plan: &CurrentPlan,
    walked: &[usize],
    robot: &Isometry3<f64>,
    first: &mut hexnav_msgs::hexnav_msgs::GaitCommand,
) {
    // The first command walks from where the base is to the centre of
    // its last cell, so the robot does not drift off the cell centres
    // the plan assumes (as a path tracker would).
    let run = walked
        .iter()
        .take_while(|&&a| Some(a) == walked.first().copied())
        .count();
    if let Some(&end) = plan.path_cells.get(run) {
        let (x, y) = grid.cell_centre(end);
        let v = robot.translation.vector;
        let (dx, dy) = (x - v.x, y - v.y);
        let distance = dx.hypot(dy);
        let step = first.step_length_m as f64;
        if distance > 1e-3 && step > 0.0 {
            first.direction_in_body_rad = gait::wrap_angle(dy.atan2(dx) - yaw(robot)) as f32;
            first.distance_m = distance as f32;
            first.cycles = (distance / step - 1e-9).ceil().max(1.0) as u32;
        }
    }
}
