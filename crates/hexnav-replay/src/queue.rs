//! A blocking single-producer queue between pipeline stages, bounded by the
//! bytes it holds rather than by a message count: point clouds of a few MB
//! and odometry of a few hundred bytes share one stream, so a count bound
//! is either too small to ride out a 30 ms replan or unbounded in memory.

use std::collections::VecDeque;
use std::sync::{Arc, Condvar, Mutex, MutexGuard};

struct State<T> {
    items: VecDeque<(T, usize)>,
    bytes: usize,
    sender_gone: bool,
    receiver_gone: bool,
}

struct Shared<T> {
    state: Mutex<State<T>>,
    changed: Condvar,
    capacity_bytes: usize,
}

impl<T> Shared<T> {
    fn lock(&self) -> MutexGuard<'_, State<T>> {
        // A stage that panicked leaves the queue consistent (every update is
        // one push or pop), so a poisoned lock is still usable.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The sending half.
pub struct Sender<T>(Arc<Shared<T>>);

/// The receiving half; iterate it to drain the queue until the sender is
/// dropped.
pub struct Receiver<T>(Arc<Shared<T>>);

/// A queue holding at most `capacity_bytes` (as the sender counts them),
/// though always at least one item, so an item larger than the bound still
/// passes.
pub fn bounded<T>(capacity_bytes: usize) -> (Sender<T>, Receiver<T>) {
    let shared = Arc::new(Shared {
        state: Mutex::new(State {
            items: VecDeque::new(),
            bytes: 0,
            sender_gone: false,
            receiver_gone: false,
        }),
        changed: Condvar::new(),
        capacity_bytes,
    });
    (Sender(shared.clone()), Receiver(shared))
}

impl<T> Sender<T> {
    /// Queues `item`, counted as `bytes`, waiting while the queue is full.
    /// Gives the item back if the receiver is gone.
    pub fn send(&self, item: T, bytes: usize) -> Result<(), T> {
        let shared = &self.0;
        let mut state = shared.lock();
        while !state.receiver_gone
            && !state.items.is_empty()
            && state.bytes + bytes > shared.capacity_bytes
        {
            state = shared
                .changed
                .wait(state)
                .unwrap_or_else(|e| e.into_inner());
        }
        if state.receiver_gone {
            return Err(item);
        }
        state.bytes += bytes;
        state.items.push_back((item, bytes));
        shared.changed.notify_all();
        Ok(())
    }
}

impl<T> Drop for Sender<T> {
    fn drop(&mut self) {
        self.0.lock().sender_gone = true;
        self.0.changed.notify_all();
    }
}

impl<T> Receiver<T> {
    /// The next item, waiting for one; `None` once the sender is gone and
    /// the queue is empty.
    pub fn recv(&self) -> Option<T> {
        let shared = &self.0;
        let mut state = shared.lock();
        loop {
            if let Some((item, bytes)) = state.items.pop_front() {
                state.bytes -= bytes;
                shared.changed.notify_all();
                return Some(item);
            }
            if state.sender_gone {
                return None;
            }
            state = shared
                .changed
                .wait(state)
                .unwrap_or_else(|e| e.into_inner());
        }
    }
}

impl<T> Iterator for Receiver<T> {
    type Item = T;

    fn next(&mut self) -> Option<T> {
        self.recv()
    }
}

impl<T> Drop for Receiver<T> {
    fn drop(&mut self) {
        let mut state = self.0.lock();
        state.receiver_gone = true;
        state.items.clear();
        state.bytes = 0;
        drop(state);
        self.0.changed.notify_all();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delivers_in_order_and_ends_when_the_sender_goes() {
        let (tx, rx) = bounded::<u32>(10);
        let producer = std::thread::spawn(move || {
            for i in 0..100 {
                tx.send(i, 4).unwrap();
            }
        });
        let got: Vec<u32> = rx.collect();
        producer.join().unwrap();
        assert_eq!(got, (0..100).collect::<Vec<_>>());
    }

    #[test]
    fn an_item_larger_than_the_bound_still_passes() {
        let (tx, rx) = bounded::<&str>(1);
        tx.send("big", 1_000).unwrap();
        assert_eq!(rx.recv(), Some("big"));
    }

    #[test]
    fn the_sender_waits_while_full_and_fails_once_the_receiver_goes() {
        let (tx, rx) = bounded::<u8>(8);
        tx.send(1, 8).unwrap();
        let producer = std::thread::spawn(move || tx.send(2, 8));
        // The second send cannot complete until the first item is taken.
        std::thread::sleep(std::time::Duration::from_millis(20));
        assert!(!producer.is_finished());
        drop(rx);
        assert_eq!(producer.join().unwrap(), Err(2));
    }
}
