//! Navigation suites: which seeds are for tuning, choosing and reporting,
//! what one run reports, and a suite's table (success with its Wilson
//! interval, SPL, falls, stalls, time) per family and split.
//!
//! # The split
//! Every family has three disjoint seed ranges ([`Split::range`]): train
//! (tune anything on it), validation (choose settings on it) and held-out
//! (report only). A suite names its split and a count; it runs the first
//! `count` seeds of that range, so a held-out table never touches a seed a
//! setting was chosen on.

use std::collections::BTreeMap;
use std::ops::Range;

use serde::{Deserialize, Serialize};

use crate::physical::{PhysicalOutcome, PhysicalSummary};

/// A seed range's purpose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Split {
    /// Tune on it.
    Train,
    /// Choose settings on it.
    Validation,
    /// Report only.
    HeldOut,
}

impl Split {
    /// Every split.
    pub const ALL: [Split; 3] = [Split::Train, Split::Validation, Split::HeldOut];

    /// Its seeds: train 0..10,000, validation 10,000..20,000, held-out
    /// 20,000..30,000 (the same for every family).
    pub fn range(self) -> Range<u64> {
        match self {
            Split::Train => 0..10_000,
            Split::Validation => 10_000..20_000,
            Split::HeldOut => 20_000..30_000,
        }
    }

    /// Its name on the command line and in tables.
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Validation => "validation",
            Split::HeldOut => "held-out",
        }
    }

    /// The split a seed belongs to.
    pub fn of(seed: u64) -> Option<Split> {
        Split::ALL.into_iter().find(|s| s.range().contains(&seed))
    }
}

impl std::str::FromStr for Split {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Split::ALL
            .into_iter()
            .find(|x| x.name() == s)
            .ok_or_else(|| format!("unknown split '{s}' (train, validation, held-out)"))
    }
}

/// One run of a suite.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunRecord {
    /// The split of its seed.
    pub split: Split,
    /// What the run did.
    pub summary: PhysicalSummary,
    /// The reference's shortest feasible path [m] (`None`: it found none).
    pub l_opt_m: Option<f64>,
    /// Success weighted by path length: `S l_opt / max(l_walked, l_opt)`.
    pub spl: f64,
    /// The true trajectory, thinned (world x, y).
    pub trajectory: Vec<[f64; 2]>,
    /// The last plan (world x, y).
    pub last_path: Vec<[f64; 2]>,
}

impl RunRecord {
    /// The record of `summary`, its SPL from `l_opt_m`.
    pub fn new(
        summary: PhysicalSummary,
        l_opt_m: Option<f64>,
        trajectory: &[[f64; 2]],
        last_path: &[[f64; 2]],
    ) -> Self {
        let spl = spl(&summary, l_opt_m);
        let keep = trajectory.len().div_ceil(400).max(1);
        Self {
            split: Split::of(summary.seed).unwrap_or(Split::Train),
            l_opt_m,
            spl,
            trajectory: trajectory.iter().step_by(keep).copied().collect(),
            last_path: last_path.to_vec(),
            summary,
        }
    }
}

impl RunRecord {
    /// SPL again against another reference path `l_opt_m`.
    pub fn rescore(&mut self, l_opt_m: Option<f64>) {
        self.l_opt_m = l_opt_m;
        self.spl = spl(&self.summary, l_opt_m);
    }
}

fn spl(summary: &PhysicalSummary, l_opt_m: Option<f64>) -> f64 {
    match (summary.success(), l_opt_m) {
        (true, Some(l)) => l / summary.walked_m.max(l).max(1e-9),
        _ => 0.0,
    }
}

/// The Wilson score interval of `k` successes in `n` runs at 95%.
pub fn wilson(k: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n) = (k as f64, n as f64);
    let z = 1.959_963_984_540_054_f64;
    let p = k / n;
    let d = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / d;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// One row of a suite's table.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
pub struct Row {
    /// Runs.
    pub runs: usize,
    /// Successes.
    pub reached: usize,
    /// Success rate and its 95% Wilson interval.
    pub success: f64,
    /// Lower end of the interval.
    pub success_lo: f64,
    /// Upper end of the interval.
    pub success_hi: f64,
    /// Mean SPL over the runs the reference found a path in.
    pub spl: f64,
    /// Runs the reference found no path in.
    pub no_reference: usize,
    /// Runs by outcome.
    pub outcomes: BTreeMap<String, usize>,
    /// Falls.
    pub falls: usize,
    /// Stalls the Navigator detected, in all.
    pub stalls: usize,
    /// Times the body came to touch the ground, in all.
    pub body_collisions: u64,
    /// Mean simulated time to the goal over successes [s].
    pub time_to_goal_s: f64,
    /// Mean planning time per input [ms].
    pub planning_ms: f64,
}

impl Row {
    /// The row of `runs`.
    pub fn of<'a>(runs: impl IntoIterator<Item = &'a RunRecord>) -> Row {
        let mut row = Row::default();
        let (mut spl_sum, mut spl_n, mut time_sum, mut plan_sum) = (0.0, 0, 0.0, 0.0);
        for r in runs {
            let s = &r.summary;
            row.runs += 1;
            let outcome = s.outcome.map_or("running", PhysicalOutcome::name);
            *row.outcomes.entry(outcome.to_string()).or_default() += 1;
            if s.success() {
                row.reached += 1;
                time_sum += s.sim_time_s;
            }
            if s.outcome == Some(PhysicalOutcome::Fell) {
                row.falls += 1;
            }
            row.stalls += s.stalls;
            row.body_collisions += s.contacts.body_collisions;
            plan_sum += s.planning_mean_s;
            match r.l_opt_m {
                Some(_) => {
                    spl_sum += r.spl;
                    spl_n += 1;
                }
                None => row.no_reference += 1,
            }
        }
        if row.runs > 0 {
            row.success = row.reached as f64 / row.runs as f64;
            (row.success_lo, row.success_hi) = wilson(row.reached, row.runs);
            row.planning_ms = 1e3 * plan_sum / row.runs as f64;
        }
        if spl_n > 0 {
            row.spl = spl_sum / spl_n as f64;
        }
        if row.reached > 0 {
            row.time_to_goal_s = time_sum / row.reached as f64;
        }
        row
    }
}

/// A suite's table: a row per (family, split) and per split overall.
pub fn table(records: &[RunRecord]) -> BTreeMap<(String, Split), Row> {
    let mut groups: BTreeMap<(String, Split), Vec<&RunRecord>> = BTreeMap::new();
    for r in records {
        groups
            .entry((r.summary.family.clone(), r.split))
            .or_default()
            .push(r);
        groups.entry(("all".into(), r.split)).or_default().push(r);
    }
    groups
        .into_iter()
        .map(|(k, runs)| (k, Row::of(runs)))
        .collect()
}

/// The table as Markdown: a row per family, the splits side by side.
pub fn markdown(records: &[RunRecord]) -> String {
    let t = table(records);
    let splits: Vec<Split> = Split::ALL
        .into_iter()
        .filter(|s| t.keys().any(|(_, x)| x == s))
        .collect();
    let mut families: Vec<&String> = t.keys().map(|(f, _)| f).collect();
    families.dedup();
    families.sort_by_key(|f| (f.as_str() == "all", f.as_str()));
    families.dedup();
    let mut out = String::from("| family |");
    for s in &splits {
        out += &format!(
            " {n} runs | {n} success [95% CI] | {n} SPL | {n} falls | {n} stalls |",
            n = s.name()
        );
    }
    out += "\n|---|";
    out += &"---:|".repeat(5 * splits.len());
    out += "\n";
    for f in families {
        out += &format!("| {f} |");
        for s in &splits {
            match t.get(&(f.clone(), *s)) {
                Some(r) => {
                    out += &format!(
                        " {} | {:.0}% [{:.0}, {:.0}] | {:.2} | {} | {} |",
                        r.runs,
                        100.0 * r.success,
                        100.0 * r.success_lo,
                        100.0 * r.success_hi,
                        r.spl,
                        r.falls,
                        r.stalls
                    );
                }
                None => out += " | | | | |",
            }
        }
        out += "\n";
    }
    out
}

/// Planners side by side on the same worlds: `planners` names each
/// planner's runs; only the (family, seed) worlds every planner ran are
/// compared (a world a suite ran twice counts once, its first run). A
/// headline row per planner over all those worlds (success with its Wilson
/// interval, SPL, falls, stalls, time to the goal over the planner's own
/// successes, planning time), then success per family, a column per
/// planner.
pub fn compare_markdown(planners: &[(String, Vec<RunRecord>)]) -> String {
    let key = |r: &RunRecord| (r.summary.family.clone(), r.summary.seed);
    let mut common: Option<std::collections::BTreeSet<(String, u64)>> = None;
    for (_, runs) in planners {
        let worlds: std::collections::BTreeSet<_> = runs.iter().map(key).collect();
        common = Some(match common {
            None => worlds,
            Some(c) => c.intersection(&worlds).cloned().collect(),
        });
    }
    let common = common.unwrap_or_default();
    let shared: Vec<(&String, Vec<&RunRecord>)> = planners
        .iter()
        .map(|(name, runs)| {
            (
                name,
                runs.iter().filter(|r| common.contains(&key(r))).collect(),
            )
        })
        .collect();
    let ci = |r: &Row| {
        format!(
            "{:.0}% [{:.0}, {:.0}]",
            100.0 * r.success,
            100.0 * r.success_lo,
            100.0 * r.success_hi
        )
    };
    let mut out = format!(
        "{} worlds every planner ran.\n\n| planner | success [95% CI] | SPL | falls | stalls | time to goal [s] (its successes) | planning [ms] |\n|---|---:|---:|---:|---:|---:|---:|\n",
        common.len()
    );
    for (name, runs) in &shared {
        let r = Row::of(runs.iter().copied());
        out += &format!(
            "| {name} | {} | {:.2} | {} | {} | {:.1} | {:.1} |\n",
            ci(&r),
            r.spl,
            r.falls,
            r.stalls,
            r.time_to_goal_s,
            r.planning_ms
        );
    }
    let mut families: Vec<&String> = common.iter().map(|(f, _)| f).collect();
    families.dedup();
    out += "\n| family | worlds |";
    for (name, _) in &shared {
        out += &format!(" {name} |");
    }
    out += "\n|---|---:|";
    out += &"---:|".repeat(shared.len());
    out += "\n";
    for f in families {
        let n = common.iter().filter(|(g, _)| g == f).count();
        out += &format!("| {f} | {n} |");
        for (_, runs) in &shared {
            let r = Row::of(runs.iter().copied().filter(|r| &r.summary.family == f));
            out += &format!(" {}/{} |", r.reached, r.runs);
        }
        out += "\n";
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_known_intervals() {
        // 8 of 10: [0.490, 0.943]; 0 of 10: [0, 0.278].
        let (lo, hi) = wilson(8, 10);
        assert!(
            (lo - 0.490).abs() < 1e-3 && (hi - 0.943).abs() < 1e-3,
            "{lo} {hi}"
        );
        let (lo, hi) = wilson(0, 10);
        assert!(lo == 0.0 && (hi - 0.278).abs() < 1e-3, "{hi}");
    }

    #[test]
    fn the_splits_are_disjoint_and_named() {
        for a in Split::ALL {
            for b in Split::ALL {
                if a != b {
                    let (ra, rb) = (a.range(), b.range());
                    assert!(ra.end <= rb.start || rb.end <= ra.start);
                }
            }
            assert_eq!(a.name().parse::<Split>(), Ok(a));
            assert_eq!(Split::of(a.range().start), Some(a));
        }
        assert_eq!(Split::of(u64::MAX), None);
    }

    /// A run of `family` seed `seed`, reached or fallen.
    fn run(family: &str, seed: u64, reached: bool) -> RunRecord {
        let summary = PhysicalSummary {
            family: family.into(),
            seed,
            outcome: Some(if reached {
                PhysicalOutcome::Reached
            } else {
                PhysicalOutcome::Fell
            }),
            ..PhysicalSummary::default()
        };
        RunRecord {
            split: Split::HeldOut,
            summary,
            l_opt_m: Some(1.0),
            spl: if reached { 1.0 } else { 0.0 },
            trajectory: Vec::new(),
            last_path: Vec::new(),
        }
    }

    /// Only the worlds both planners ran are compared: a world one of
    /// them lacks is left out of both.
    #[test]
    fn planners_are_compared_on_the_worlds_they_share() {
        let a = vec![
            run("hills", 1, true),
            run("hills", 2, true),
            run("walls", 1, false),
        ];
        let b = vec![
            run("hills", 1, false),
            run("walls", 1, true),
            run("walls", 9, true),
        ];
        let md = compare_markdown(&[("a".into(), a), ("b".into(), b)]);
        assert!(md.starts_with("2 worlds every planner ran."), "{md}");
        assert!(md.contains("| a | 50% ["), "{md}");
        assert!(md.contains("| b | 50% ["), "{md}");
        assert!(md.contains("| hills | 1 | 1/1 | 0/1 |"), "{md}");
        assert!(md.contains("| walls | 1 | 0/1 | 1/1 |"), "{md}");
        let a_row = md.lines().find(|l| l.starts_with("| a |")).unwrap();
        assert!(
            a_row.contains("| 0.50 | 1 | 0 |"),
            "SPL, falls, stalls of a: {md}"
        );
        let b_row = md.lines().find(|l| l.starts_with("| b |")).unwrap();
        assert!(b_row.contains("| 0.50 | 1 | 0 |"), "{md}");
    }
}
