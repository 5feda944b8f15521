//! What a run reports: inputs skipped, counted by kind with the first
//! reason kept; percentiles of its timings.

use std::collections::BTreeMap;

use serde::Serialize;

/// Skipped inputs of one kind.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct SkipEntry {
    /// How many.
    pub count: usize,
    /// The first one's reason.
    pub first_reason: String,
}

/// Counts one skip of kind `key` in `map`; the first one's reason is kept,
/// and true says it was the first (to be logged).
pub fn note_skip(
    map: &mut BTreeMap<String, SkipEntry>,
    key: &str,
    reason: impl FnOnce() -> String,
) -> bool {
    let e = map.entry(key.to_string()).or_default();
    e.count += 1;
    if e.count == 1 {
        e.first_reason = reason();
        true
    } else {
        false
    }
}

/// The `p`-quantile (0..=1) of ascending `sorted` values, nearest rank
/// (`None` when empty).
pub fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    Some(sorted[i.min(sorted.len() - 1)])
}
