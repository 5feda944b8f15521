//! The Navigator beside the physics: on the loop's own thread, or on a
//! thread of its own (as on a robot, where planning runs while the legs
//! walk). With a fixed latency the two give the same run: the Navigator
//! sees every input in order, and its answer to an input published at
//! step `s` reaches the robot at step `s + delay` either way — the loop
//! only waits for the planning thread when an answer falls due.

use std::collections::VecDeque;
use std::sync::mpsc::{channel, Receiver, Sender};
use std::thread::JoinHandle;
use std::time::Instant;

use hexnav_msgs::geometry_msgs::PoseStamped;
use hexnav_msgs::nav_msgs::Odometry;
use hexnav_msgs::sensor_msgs::PointCloud2;
use hexnav_msgs::tf2_msgs::TFMessage;
use hexnav_nav::navigator::{Counters, Input, Navigator, Output};

/// An input the planning thread owns.
pub enum Owned {
    /// A cloud.
    Cloud(PointCloud2),
    /// Odometry.
    Odometry(Odometry),
    /// A goal.
    Goal(PoseStamped),
    /// Transforms; true for `/tf_static`.
    Tf(TFMessage, bool),
}

impl Owned {
    fn input(&self) -> Input<'_> {
        match self {
            Owned::Cloud(c) => Input::Cloud(c),
            Owned::Odometry(o) => Input::Odometry(o),
            Owned::Goal(g) => Input::Goal(g),
            Owned::Tf(msg, is_static) => Input::Transforms {
                msg,
                is_static: *is_static,
            },
        }
    }
}

/// The Navigator's answer to one input.
pub struct Answer {
    /// The physics step the input was published at.
    pub input_step: u64,
    /// What it published.
    pub outputs: Vec<Output>,
    /// How long it took [s].
    pub took_s: f64,
    /// Its counters after the input.
    pub counters: Counters,
}

fn answer(nav: &mut Navigator, input_step: u64, log_time_ns: u64, input: Input<'_>) -> Answer {
    let started = Instant::now();
    let outputs = nav.handle(log_time_ns, input);
    Answer {
        input_step,
        outputs,
        took_s: started.elapsed().as_secs_f64(),
        counters: nav.counters(),
    }
}

type Job = (u64, u64, Owned);

/// Where the Navigator runs.
pub enum Planner {
    /// On the loop's thread.
    Inline(Box<Navigator>),
    /// On its own thread.
    Thread {
        /// Inputs to it.
        tx: Option<Sender<Job>>,
        /// Its answers, in input order.
        rx: Receiver<Answer>,
        /// Steps of the inputs not yet answered.
        in_flight: VecDeque<u64>,
        /// The thread.
        handle: Option<JoinHandle<()>>,
    },
}

impl Planner {
    /// `nav` on its own thread if `threaded`.
    pub fn new(nav: Navigator, threaded: bool) -> Self {
        if !threaded {
            return Planner::Inline(Box::new(nav));
        }
        let (tx, jobs) = channel::<Job>();
        let (answers, rx) = channel();
        let handle = std::thread::spawn(move || {
            let mut nav = nav;
            for (step, t, owned) in jobs {
                if answers
                    .send(answer(&mut nav, step, t, owned.input()))
                    .is_err()
                {
                    break;
                }
            }
        });
        Planner::Thread {
            tx: Some(tx),
            rx,
            in_flight: VecDeque::new(),
            handle: Some(handle),
        }
    }

    /// Hands the Navigator `input`, published at `step` (log time `t`).
    /// Inline, the answer comes back at once; on the thread, later from
    /// [`due`](Self::due). `own` makes the owned copy the thread needs.
    pub fn submit(
        &mut self,
        step: u64,
        t: u64,
        input: Input<'_>,
        own: impl FnOnce() -> Owned,
    ) -> Option<Answer> {
        match self {
            Planner::Inline(nav) => Some(answer(nav, step, t, input)),
            Planner::Thread { tx, in_flight, .. } => {
                if let Some(tx) = tx {
                    if tx.send((step, t, own())).is_ok() {
                        in_flight.push_back(step);
                    }
                }
                None
            }
        }
    }

    /// The answers to every input published at or before `step`, waiting
    /// for the planning thread if it has not given them yet.
    pub fn due(&mut self, step: u64) -> Vec<Answer> {
        let mut out = Vec::new();
        if let Planner::Thread { rx, in_flight, .. } = self {
            while in_flight.front().is_some_and(|&s| s <= step) {
                in_flight.pop_front();
                match rx.recv() {
                    Ok(a) => out.push(a),
                    Err(_) => in_flight.clear(),
                }
            }
        }
        out
    }
}

impl Drop for Planner {
    fn drop(&mut self) {
        if let Planner::Thread { tx, handle, .. } = self {
            tx.take();
            if let Some(h) = handle.take() {
                let _ = h.join();
            }
        }
    }
}
