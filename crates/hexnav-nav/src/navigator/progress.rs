//! The progress checker: a stall is the base not moving for
//! `stall_timeout_s`; every first step commanded meanwhile is remembered as
//! failed, with what the stall proves about its target cell.

use super::*;

/// The robot counts as walking while its base moves this far within
/// `planner.stall_timeout_s` [m] (more than a slipping foot moves it).
pub(super) const STALL_PROGRESS_M: f64 = 0.05;

/// The robot's progress along a plan since it last moved.
#[derive(Debug, Clone)]
pub(super) struct Walking {
    /// When the window opened: the base was at `anchor` [ns].
    pub(super) since_ns: u64,
    /// The last odometry seen [ns].
    pub(super) last_ns: u64,
    /// Where the base was then (odom frame) [m].
    pub(super) anchor: (f64, f64),
    /// The first steps commanded since.
    pub(super) tried: Vec<TriedStep>,
}

/// A first step commanded while the robot did not move.
#[derive(Debug, Clone)]
pub(super) struct TriedStep {
    /// Its global cell.
    pub(super) from: (i64, i64),
    /// Its action.
    pub(super) action: usize,
    /// For how long it was the step commanded [ns].
    pub(super) commanded_ns: u64,
    /// The global target cell a stall on it proves the map wrong about.
    pub(super) disproves: Option<(i64, i64)>,
    /// The global target cell, if the map did not know it (a stall on the
    /// high step into it refuses it).
    pub(super) unknown_target: Option<(i64, i64)>,
}

impl Navigator {
    /// While the robot walks a plan: if its base has not moved
    /// [`STALL_PROGRESS_M`] for `planner.stall_timeout_s`, the first steps
    /// it was commanded meanwhile for a tripod cycle or more (or, if none
    /// was, the longest commanded; cell and action, and the same direction
    /// with every gait that clears no more) are marked failing and the next
    /// step replans. Every step of the window is blamed, not only the last:
    /// a robot standing on a cell boundary flips between two cells' steps
    /// as odometry noise moves it across, and neither may ever be commanded
    /// for the whole timeout.
    pub(super) fn check_stall(&mut self, now_ns: u64) {
        let timeout = self.params.planner.stall_timeout_s;
        if timeout <= 0.0
            || !(self.state == StatusMsg::FOLLOWING || self.state == StatusMsg::GOAL_CLIPPED)
        {
            self.walking = None;
            return;
        }
        let Some(plan) = self.plan.as_ref() else {
            self.walking = None;
            return;
        };
        // The step as walked: with the gait the feet's reach gave it.
        let res = self.params.grid.resolution_m;
        let walked = crate::gait::reach_gaits(&plan.path_actions, &self.params.gaits, res);
        let (Some(&cell), Some(&action)) = (plan.path_cells.first(), walked.first()) else {
            self.walking = None;
            return;
        };
        let Some((_, robot)) = self.odom.latest() else {
            return;
        };
        let v = robot.translation.vector;
        let at = (v.x, v.y);
        let walking = match self.walking.as_mut() {
            Some(w) if (at.0 - w.anchor.0).hypot(at.1 - w.anchor.1) < STALL_PROGRESS_M => w,
            _ => {
                // Progress (or a first plan): a new window from here.
                self.walking = Some(Walking {
                    since_ns: now_ns,
                    last_ns: now_ns,
                    anchor: at,
                    tried: Vec::new(),
                });
                return;
            }
        };
        let dt = now_ns.saturating_sub(walking.last_ns);
        walking.last_ns = now_ns;
        // The step commanded since the last odometry: the plan's first,
        // whichever cell odometry now puts the robot in.
        let global = global_cell(plan.origin, cell);
        // What a stall on it would prove, from the plan commanding it now.
        let (disproves, unknown_target) = stall_evidence(&self.actions, plan, cell, action);
        match walking
            .tried
            .iter_mut()
            .find(|t| t.from == global && t.action == action)
        {
            Some(t) => {
                t.commanded_ns += dt;
                t.disproves = disproves;
                t.unknown_target = unknown_target;
            }
            None => walking.tried.push(TriedStep {
                from: global,
                action,
                commanded_ns: dt,
                disproves,
                unknown_target,
            }),
        }
        if (now_ns.saturating_sub(walking.since_ns) as f64) < timeout * 1e9 {
            return;
        }
        let tried = std::mem::take(&mut walking.tried);
        self.walking = None;
        self.blame(tried);
    }

    /// A stall: the steps `tried` meanwhile for a tripod cycle or more
    /// (if the first step changed so often that none was, the longest
    /// commanded) are marked failing, with the same direction's gaits that
    /// clear no more, and what each proves about its target is remembered;
    /// the next step replans.
    fn blame(&mut self, tried: Vec<TriedStep>) {
        // Steps commanded for a tripod cycle or more; if the first step
        // changed so often that none was, the longest commanded.
        let longest = tried.iter().map(|t| t.commanded_ns).max().unwrap_or(0);
        let cycle_ns = ((self.params.gaits.cycle_s * 1e9) as u64).min(longest);
        let mut blamed = false;
        for step in tried
            .iter()
            .filter(|t| t.commanded_ns > 0 && t.commanded_ns >= cycle_ns)
        {
            blamed = true;
            // A gait that clears no more than the one that stalled cannot
            // make that step either.
            if let Some(stalled) = self.actions.actions.get(step.action) {
                for (a, other) in self.actions.actions.iter().enumerate() {
                    if other.drow == stalled.drow
                        && other.dcol == stalled.dcol
                        && other.max_climb_m <= stalled.max_climb_m
                    {
                        self.failed.insert((step.from, a));
                    }
                }
            }
            self.failed.insert((step.from, step.action));
            if self.params.planner.distrust_after_stalls > 0 {
                if let Some(g) = step.disproves {
                    *self.disproved.entry(g).or_insert(0) += 1;
                }
            }
            if self.params.planner.refuse_unknown_after_stall {
                if let Some(g) = step.unknown_target {
                    self.refused.insert(g);
                }
            }
            self.counters.stalls += 1;
        }
        if blamed {
            self.dirty = true;
            // Replan now, whatever the period.
            if let Some(p) = self.plan.as_mut() {
                p.planned_ns = 0;
            }
        }
    }
}

/// A cell in global coordinates (the window's origin plus its column, row).
type GlobalCell = (i64, i64);

/// What a stall on `action` from the plan's `cell` would prove: the global
/// target cell the map was wrong about (it showed the step within the
/// gait's limit), and the global target cell the map did not know.
fn stall_evidence(
    actions: &ActionSet,
    plan: &CurrentPlan,
    cell: Cell,
    action: usize,
) -> (Option<GlobalCell>, Option<GlobalCell>) {
    let (rows, cols) = (plan.map.rows(), plan.map.cols());
    let target = actions
        .actions
        .get(action)
        .and_then(|act| Some((act, cell.offset(act.drow, act.dcol, rows, cols)?)));
    let to_global = |t: Cell| global_cell(plan.origin, t);
    let disproves = target.and_then(|(act, t)| {
        stall_disproves_target(&plan.map, &plan.unknown, cell, t, act.max_climb_m)
            .then(|| to_global(t))
    });
    let unknown_target =
        target.and_then(|(_, t)| plan.unknown[plan.map.index(t)].then(|| to_global(t)));
    (disproves, unknown_target)
}
