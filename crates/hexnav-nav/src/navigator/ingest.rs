//! Ingest: odometry into the pose history (and the ground under the base),
//! goals, and clouds through the rasteriser into the rolling height grid.

use super::*;

/// With `grid.ground_from_odom`, the base must be this far inside a cell
/// for the cell to take the ground under it [m] (odometry noise at a
/// riser's edge would otherwise give the cell the other side's height).
pub(super) const STAND_MARGIN_M: f64 = 0.03;

impl Navigator {
    pub(super) fn on_odometry(&mut self, now_ns: u64, msg: &Odometry, out: &mut Vec<Output>) {
        let pose = match isometry_from_pose(&msg.pose.pose) {
            Ok(p) => p,
            Err(e) => {
                out.push(Output::Skipped {
                    kind: SkipKind::BadOdometry,
                    reason: e.to_string(),
                });
                return;
            }
        };
        let stamp = stamp_or(&msg.header.stamp, now_ns);
        if !self.odom.push(stamp, pose) {
            out.push(backwards(
                SkipKind::OdometryStampBackwards,
                stamp,
                "odometry",
            ));
            return;
        }
        self.last_odom_ns = Some(now_ns);
        let xy = (pose.translation.vector.x, pose.translation.vector.y);
        let g = &self.params.grid;
        match &mut self.grid {
            None => {
                self.grid = Some(HeightGrid::new(
                    g.size_cells,
                    g.resolution_m,
                    g.max_fused_points,
                    xy,
                ))
            }
            Some(grid) => {
                grid.recentre(xy, g.recentre_distance_m);
            }
        }
        if g.ground_from_odom {
            let ground = self.ground_under(&pose);
            if let Some(grid) = self.grid.as_mut() {
                grid.stand(xy.0, xy.1, ground, STAND_MARGIN_M);
            }
        }
    }

    pub(super) fn on_goal(&mut self, msg: &PoseStamped, out: &mut Vec<Output>) {
        let frame = msg.header.frame_id.trim_start_matches('/');
        let odom_frame = self.params.frames.odom.trim_start_matches('/');
        let pose = match isometry_from_pose(&msg.pose) {
            Ok(p) => p,
            Err(e) => {
                out.push(Output::Skipped {
                    kind: SkipKind::BadGoal,
                    reason: e.to_string(),
                });
                return;
            }
        };
        let odom_from_frame = if frame.is_empty() || frame == odom_frame {
            Some(Isometry3::identity())
        } else if frame == self.params.frames.base.trim_start_matches('/') {
            self.odom.latest().map(|(_, p)| p)
        } else {
            self.tree.lookup(odom_frame, frame)
        };
        let Some(odom_from_frame) = odom_from_frame else {
            out.push(Output::Skipped {
                kind: SkipKind::BadGoal,
                reason: format!("no transform from goal frame '{frame}' to '{odom_frame}'"),
            });
            return;
        };
        let p = (odom_from_frame * pose).translation.vector;
        self.goal = Some(Goal {
            x: p.x,
            y: p.y,
            z: p.z,
        });
        self.goal_changed = true;
    }

    pub(super) fn on_cloud(&mut self, now_ns: u64, msg: &PointCloud2, out: &mut Vec<Output>) {
        let stamp = stamp_or(&msg.header.stamp, now_ns);
        if self.last_cloud_stamp_ns.is_some_and(|last| stamp < last) {
            out.push(backwards(SkipKind::CloudStampBackwards, stamp, "cloud"));
            return;
        }
        let points = u64::from(msg.width) * u64::from(msg.height);
        let cap = self.params.filters.max_cloud_points;
        if points > cap {
            out.push(Output::Skipped {
                kind: SkipKind::CloudTooLarge,
                reason: format!("{points} points, above filters.max_cloud_points {cap}"),
            });
            return;
        }
        let decoder = match CloudLayout::of(msg).decoder() {
            Ok(d) => d,
            Err(e) => {
                out.push(Output::Skipped {
                    kind: SkipKind::BadCloud,
                    reason: e.to_string(),
                });
                return;
            }
        };
        let hold = (self.params.timeouts.odom_s * 1e9) as u64;
        let odom_from_base = match self.odom.at(stamp, hold) {
            Ok(p) => p,
            Err(e) => {
                out.push(Output::Skipped {
                    kind: SkipKind::NoPoseForCloud,
                    reason: e.to_string(),
                });
                return;
            }
        };
        let lidar_frame = msg.header.frame_id.trim_start_matches('/');
        let base_frame = self.params.frames.base.trim_start_matches('/');
        let base_from_lidar = if lidar_frame == base_frame {
            Isometry3::identity()
        } else {
            self.tree
                .lookup(base_frame, lidar_frame)
                .unwrap_or(self.base_from_lidar_default)
        };
        let Some(grid) = self.grid.as_mut() else {
            return; // unreachable: odometry exists, so the grid does
        };
        let mut raster = Rasteriser::new(
            &odom_from_base,
            &base_from_lidar,
            &self.params.filters,
            stamp,
            grid,
        );
        if self.height_estimate == HeightEstimate::Mean {
            raster = raster.without_clearing();
        }
        let mut stats = RasterStats::default();
        decoder.for_each_point(|p| raster.add(grid, p, &mut stats));
        self.last_raster = stats;
        self.counters.clouds += 1;
        self.counters.points_kept += stats.kept;
        self.counters.points_seen += stats.points;
        self.last_cloud_ns = Some(now_ns);
        self.last_cloud_stamp_ns = Some(stamp);
        self.dirty = true;
    }
}
