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
        let jump = self.params.filters.odom_jump_m;
        if let Some((last_stamp, last)) = self.odom.latest() {
            let moved = (pose.translation.vector - last.translation.vector).norm();
            if stamp >= last_stamp && jump > 0.0 && moved > jump {
                self.odometry_jumped(now_ns, moved, out);
            }
        }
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

    /// Odometry moved `moved_m` between two messages: a reset or a
    /// relocalisation. What was built in the old frame goes, and the robot
    /// stops until clouds rebuild the map around the new pose.
    fn odometry_jumped(&mut self, now_ns: u64, moved_m: f64, out: &mut Vec<Output>) {
        self.forget_frame();
        self.counters.resets += 1;
        let reason = format!(
            "odometry jumped {moved_m:.2} m (above filters.odom_jump_m {} m): height map, \
             pose history and plan dropped; waiting for a cloud",
            self.params.filters.odom_jump_m
        );
        self.stale_key = "cloud".into();
        self.stop(now_ns, StatusMsg::STALE_INPUT, reason, out);
    }

    /// The clock went back `back_ns` (a bag played in a loop, a simulator
    /// reset): every stamp held is from the future now. As tf2 does, the
    /// pose history and `/tf` transforms go; the map and plan go with them.
    pub(super) fn time_jumped(&mut self, now_ns: u64, back_ns: u64, out: &mut Vec<Output>) {
        self.forget_frame();
        self.tree.clear_dynamic();
        self.last_odom_ns = None;
        self.counters.resets += 1;
        let reason = format!(
            "the clock jumped back {:.2} s: pose history, transforms, height map and plan \
             dropped; waiting for odometry and a cloud",
            back_ns as f64 / 1e9
        );
        self.stale_key = "odometry+cloud".into();
        self.stop(now_ns, StatusMsg::STALE_INPUT, reason, out);
    }

    /// Drops what was built in the odom frame as it was: the grid (made
    /// again at the next odometry), the plan, the walk and the stall memory
    /// (global cells), the poses and the cloud stamps.
    fn forget_frame(&mut self) {
        self.odom.clear();
        self.grid = None;
        self.plan = None;
        self.walking = None;
        self.failed.clear();
        self.disproved.clear();
        self.refused.clear();
        self.last_cloud_ns = None;
        self.last_cloud_stamp_ns = None;
        self.clouds_skipped = (0, None);
        self.dirty = false;
    }

    pub(super) fn on_goal(&mut self, now_ns: u64, msg: &PoseStamped, out: &mut Vec<Output>) {
        let frame = msg.header.frame_id.trim_start_matches('/');
        let odom_frame = self.params.frames.odom.trim_start_matches('/');
        let pose = match isometry_from_pose(&msg.pose) {
            Ok(p) => p,
            Err(e) => return self.reject_goal(now_ns, e.to_string(), out),
        };
        let odom_from_frame = if frame.is_empty() || frame == odom_frame {
            Some(Isometry3::identity())
        } else if frame == self.params.frames.base.trim_start_matches('/') {
            self.odom.latest().map(|(_, p)| p)
        } else {
            self.tree.lookup(odom_frame, frame)
        };
        let Some(odom_from_frame) = odom_from_frame else {
            let reason = format!("no transform from goal frame '{frame}' to '{odom_frame}'");
            return self.reject_goal(now_ns, reason, out);
        };
        let p = (odom_from_frame * pose).translation.vector;
        self.goal = Some(Goal {
            x: p.x,
            y: p.y,
            z: p.z,
        });
        self.goal_changed = true;
    }

    /// A goal that cannot be used: skipped and counted, and a status
    /// saying so (as Nav2 rejects a goal); the goal in hand, if any, stays.
    fn reject_goal(&mut self, now_ns: u64, reason: String, out: &mut Vec<Output>) {
        let status = self.status(now_ns, format!("goal rejected: {reason}"), 0.0, 0, None);
        out.push(Output::Skipped {
            kind: SkipKind::BadGoal,
            reason,
        });
        out.push(Output::Status(status));
    }

    /// The cloud's stamp, or why it is skipped before decoding: above the
    /// point cap (first: whatever its stamp, it is counted as what it is),
    /// older than the newest fused, a duplicate of it, or too old.
    fn admit_cloud(&self, now_ns: u64, msg: &PointCloud2) -> Result<u64, (SkipKind, String)> {
        let skip = |kind, reason| (kind, reason);
        let points = u64::from(msg.width) * u64::from(msg.height);
        let cap = self.params.filters.max_cloud_points;
        if points > cap {
            let reason = format!("{points} points, above filters.max_cloud_points {cap}");
            return Err(skip(SkipKind::CloudTooLarge, reason));
        }
        let stamp = stamp_or(&msg.header.stamp, now_ns);
        match self.last_cloud_stamp_ns {
            Some(last) if stamp < last => {
                let reason = format!(
                    "stamp {:.3} s is older than the previous cloud",
                    stamp as f64 / 1e9
                );
                return Err(skip(SkipKind::CloudStampBackwards, reason));
            }
            Some(last) if stamp == last => {
                let reason = format!("stamp {:.3} s was fused already", stamp as f64 / 1e9);
                return Err(skip(SkipKind::DuplicateCloud, reason));
            }
            _ => {}
        }
        let age_s = now_ns.saturating_sub(stamp) as f64 / 1e9;
        let limit_s = self.params.timeouts.cloud_age_s;
        if limit_s > 0.0 && age_s > limit_s {
            let hint = if age_s > 3600.0 {
                " (stamps of another clock: a recording played without its /clock? \
                 -p use_sim_time:=true, or timeouts.cloud_age_s: 0 for no check)"
            } else {
                ""
            };
            let reason =
                format!("stamped {age_s:.2} s ago, above timeouts.cloud_age_s {limit_s} s{hint}");
            return Err(skip(SkipKind::StaleCloud, reason));
        }
        Ok(stamp)
    }

    /// `base_from_lidar` for a cloud in `lidar_frame`: from the transforms,
    /// or the parameters when `lidar.from_params`; else a skip.
    fn base_from_lidar(&self, lidar_frame: &str) -> Result<Isometry3<f64>, (SkipKind, String)> {
        let lidar_frame = lidar_frame.trim_start_matches('/');
        let base_frame = self.params.frames.base.trim_start_matches('/');
        if lidar_frame == base_frame {
            return Ok(Isometry3::identity());
        }
        match self.tree.lookup(base_frame, lidar_frame) {
            Some(t) => Ok(t),
            None if self.params.lidar.from_params => Ok(self.base_from_lidar_default),
            None => Err((
                SkipKind::NoTransformForCloud,
                format!(
                    "no transform from '{lidar_frame}' to '{base_frame}' on /tf or /tf_static \
                     (set lidar.from_params: true to use lidar.xyz_m and lidar.rpy_rad)"
                ),
            )),
        }
    }

    /// After a cloud: fused (the count went past `fused`), the skips are
    /// forgotten; skipped (a skip among `out[from..]`), counted.
    pub(super) fn note_cloud(&mut self, fused: usize, from: usize, out: &[Output]) {
        if self.counters.clouds > fused {
            self.clouds_skipped = (0, None);
            return;
        }
        let skip = out
            .get(from..)
            .unwrap_or_default()
            .iter()
            .find_map(|o| match o {
                Output::Skipped { kind, reason } => Some((*kind, reason.clone())),
                _ => None,
            });
        if let Some(skip) = skip {
            let n = self.clouds_skipped.0.saturating_add(1);
            self.clouds_skipped = (n, Some(skip));
        }
    }

    pub(super) fn on_cloud(&mut self, now_ns: u64, msg: &PointCloud2, out: &mut Vec<Output>) {
        let stamp = match self.admit_cloud(now_ns, msg) {
            Ok(stamp) => stamp,
            Err((kind, reason)) => return out.push(Output::Skipped { kind, reason }),
        };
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
                // Stamps an hour or more apart are two clocks, not a delay.
                let apart_s = match &e {
                    NavError::StampTooNew { ahead_ms, .. } => ahead_ms / 1e3,
                    NavError::StampTooOld {
                        stamp_ns,
                        oldest_ns,
                    } => oldest_ns.saturating_sub(*stamp_ns) as f64 / 1e9,
                    _ => 0.0,
                };
                let reason = if apart_s >= 3600.0 {
                    format!(
                        "{e} (the cloud's and the odometry's stamps are {apart_s:.0} s apart: \
                         stamped by different clocks?)"
                    )
                } else {
                    e.to_string()
                };
                out.push(Output::Skipped {
                    kind: SkipKind::NoPoseForCloud,
                    reason,
                });
                return;
            }
        };
        let base_from_lidar = match self.base_from_lidar(&msg.header.frame_id) {
            Ok(t) => t,
            Err((kind, reason)) => return out.push(Output::Skipped { kind, reason }),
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

    /// Every stale input, each with its age and a key (a status goes out
    /// when the set of keys changes, not on every message).
    pub(super) fn stale_inputs(&self, now_ns: u64) -> Vec<(&'static str, String)> {
        let t = &self.params.timeouts;
        let age = |last: Option<u64>| last.map(|l| now_ns.saturating_sub(l) as f64 / 1e9);
        let mut parts: Vec<(&'static str, String)> = Vec::new();
        match age(self.last_odom_ns) {
            None => parts.push(("odometry", "no odometry received".into())),
            Some(a) if a > t.odom_s => parts.push((
                "odometry",
                format!("no odometry for {a:.2} s (limit {} s)", t.odom_s),
            )),
            _ => {}
        }
        let skipped = match &self.clouds_skipped {
            (n, Some((kind, why))) if *n > 0 => Some(format!(
                "{n} received, all skipped ({}: {why})",
                kind.name()
            )),
            _ => None,
        };
        match (age(self.last_cloud_ns), skipped) {
            (None, None) => parts.push(("cloud", "no point cloud received".into())),
            (None, Some(s)) => parts.push(("cloud-skipped", format!("no point cloud fused: {s}"))),
            (Some(a), None) if a > t.cloud_s => parts.push((
                "cloud",
                format!("no point cloud for {a:.2} s (limit {} s)", t.cloud_s),
            )),
            (Some(a), Some(s)) if a > t.cloud_s => parts.push((
                "cloud-skipped",
                format!(
                    "no point cloud fused for {a:.2} s (limit {} s): since then {s}",
                    t.cloud_s
                ),
            )),
            _ => {}
        }
        parts
    }
}
