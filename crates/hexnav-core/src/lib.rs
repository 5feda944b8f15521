//! The planning core: pure functions from values to values. Nothing here reads
//! a clock, a socket, a file or an environment variable.

pub mod actions;
pub mod capability;
pub mod dijkstra;
pub mod env;
mod error;
pub mod grid;
pub mod kernels;
pub mod metrics;
pub mod path;
pub mod planner;
pub mod value_iteration;

pub use error::CoreError;

/// The item with the largest weight (the first on ties); `None` if empty.
pub fn most_likely<T>(items: impl IntoIterator<Item = (T, f32)>) -> Option<T> {
    let mut best: Option<(T, f32)> = None;
    for (t, w) in items {
        if best.as_ref().is_none_or(|b| w > b.1) {
            best = Some((t, w));
        }
    }
    best.map(|b| b.0)
}
