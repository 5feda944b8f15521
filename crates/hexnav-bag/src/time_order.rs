//! Log-time order for the messages of one MCAP file, with a bounded buffer.
//!
//! A file's data section is a sequence of *units*: chunks and loose message
//! records. Before reading, a cheap scan of the record headers gives each
//! unit's earliest log time (a chunk header's `message_start_time`, a loose
//! message's own `log_time`). Once unit `k` has been read, no later unit holds
//! a message older than the minimum of those times over the units after `k`;
//! every buffered message up to that bound can go out. Messages with equal
//! times keep their file order.
//!
//! For the common recording, written in time order, the buffer holds about one
//! chunk. Overlapping chunks hold more, in proportion to the overlap; a file
//! with no usable bounds is buffered whole (the load-and-sort fallback).
//! Nothing here does I/O.

use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

/// For each unit, the earliest start time of the units after it
/// (`u64::MAX` after the last).
pub fn later_minima(unit_start_ns: &[u64]) -> Vec<u64> {
    let mut later = vec![u64::MAX; unit_start_ns.len()];
    let mut running = u64::MAX;
    for k in (0..unit_start_ns.len()).rev() {
        later[k] = running;
        running = running.min(unit_start_ns[k]);
    }
    later
}

/// A unit holds a message older than one already released: its header lied
/// about its start time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OrderViolation;

struct Pending<T> {
    key: Reverse<(u64, u64)>,
    item: T,
}

impl<T> PartialEq for Pending<T> {
    fn eq(&self, other: &Self) -> bool {
        self.key == other.key
    }
}
impl<T> Eq for Pending<T> {}
impl<T> PartialOrd for Pending<T> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl<T> Ord for Pending<T> {
    fn cmp(&self, other: &Self) -> Ordering {
        self.key.cmp(&other.key)
    }
}

/// Reorders one file's messages into log-time order, unit by unit.
pub struct TimeOrder<T> {
    later_min_ns: Vec<u64>,
    next_unit: usize,
    /// Messages up to this time may go out; `None` holds everything.
    bound_ns: Option<u64>,
    heap: BinaryHeap<Pending<T>>,
    arrivals: u64,
    last_released_ns: Option<u64>,
}

impl<T> TimeOrder<T> {
    /// An empty buffer for a file whose units have these later minima (see
    /// [`later_minima`]). Units beyond the list hold everything until
    /// [`Self::release_all`].
    pub fn new(later_min_ns: Vec<u64>) -> Self {
        Self {
            later_min_ns,
            next_unit: 0,
            bound_ns: None,
            heap: BinaryHeap::new(),
            arrivals: 0,
            last_released_ns: None,
        }
    }

    /// Adds the next unit's messages, `(log time, item)` in file order.
    /// Refuses (and drops) the unit if it holds a message older than one
    /// already released.
    pub fn push_unit(&mut self, items: Vec<(u64, T)>) -> Result<(), OrderViolation> {
        let oldest = items.iter().map(|(t, _)| *t).min();
        if let (Some(oldest), Some(released)) = (oldest, self.last_released_ns) {
            if oldest < released {
                return Err(OrderViolation);
            }
        }
        for (log_time_ns, item) in items {
            self.heap.push(Pending {
                key: Reverse((log_time_ns, self.arrivals)),
                item,
            });
            self.arrivals += 1;
        }
        self.bound_ns = self.later_min_ns.get(self.next_unit).copied();
        self.next_unit += 1;
        Ok(())
    }

    /// No more units: everything buffered may go out.
    pub fn release_all(&mut self) {
        self.bound_ns = Some(u64::MAX);
    }

    /// The next message in log-time order, if it may go out yet.
    pub fn pop(&mut self) -> Option<(u64, T)> {
        let bound = self.bound_ns?;
        let Reverse((time, _)) = self.heap.peek()?.key;
        if time > bound {
            return None;
        }
        let pending = self.heap.pop()?;
        self.last_released_ns = Some(time);
        Some((time, pending.item))
    }

    /// Messages buffered now.
    #[cfg(test)]
    pub fn buffered(&self) -> usize {
        self.heap.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drain<T>(order: &mut TimeOrder<T>) -> Vec<(u64, T)> {
        std::iter::from_fn(|| order.pop()).collect()
    }

    #[test]
    fn later_minima_look_ahead() {
        assert_eq!(later_minima(&[5, 3, 9, 7]), [3, 7, 7, u64::MAX]);
        assert!(later_minima(&[]).is_empty());
    }

    #[test]
    fn sorted_units_stream_with_one_unit_buffered() {
        let mut order = TimeOrder::new(later_minima(&[0, 10, 20]));
        order.push_unit(vec![(5, 'b'), (0, 'a')]).unwrap();
        assert_eq!(drain(&mut order), [(0, 'a'), (5, 'b')]);
        order.push_unit(vec![(10, 'c'), (25, 'd')]).unwrap();
        assert_eq!(drain(&mut order), [(10, 'c')]);
        assert_eq!(order.buffered(), 1);
        order.push_unit(vec![(20, 'e')]).unwrap();
        assert_eq!(drain(&mut order), [(20, 'e'), (25, 'd')]);
    }

    #[test]
    fn overlapping_units_wait_and_equal_times_keep_file_order() {
        let mut order = TimeOrder::new(later_minima(&[5, 8, 3]));
        order.push_unit(vec![(5, 1), (9, 2)]).unwrap();
        order.push_unit(vec![(8, 3), (5, 4)]).unwrap();
        assert!(order.pop().is_none(), "unit 2 starts at 3: hold");
        order.push_unit(vec![(3, 5), (5, 6)]).unwrap();
        let times: Vec<_> = drain(&mut order);
        assert_eq!(times, [(3, 5), (5, 1), (5, 4), (5, 6), (8, 3), (9, 2)]);
    }

    #[test]
    fn units_beyond_the_scan_are_held_until_release() {
        let mut order = TimeOrder::new(Vec::new());
        order.push_unit(vec![(7, 'x')]).unwrap();
        assert!(order.pop().is_none());
        order.release_all();
        assert_eq!(drain(&mut order), [(7, 'x')]);
    }

    #[test]
    fn a_unit_older_than_released_messages_is_refused() {
        let mut order = TimeOrder::new(later_minima(&[10, 20]));
        order.push_unit(vec![(10, 'a')]).unwrap();
        assert_eq!(drain(&mut order), [(10, 'a')]);
        assert_eq!(order.push_unit(vec![(4, 'z')]), Err(OrderViolation));
    }
}
