//! The Navigator beside the physics: on the loop's own thread, or on a
//! thread of its own (as on a robot, where planning runs while the legs
//! walk). With a fixed latency the two give the same run: the Navigator
//! sees every input in order, and its answer to an input published at
//! step `s` reaches the robot at step `s + delay` either way — the loop
//! only waits for the planning thread when an answer falls due.

use std::collections::VecDeque;

use nalgebra::{Isometry3, Point3, Vector3};
use rand_chacha::ChaCha8Rng;

use crate::closed_loop::LIDAR_FRAME;
use crate::lidar::{Lidar, RayHit};
use hexnav_msgs::builtin_interfaces::Time;
use hexnav_physics::caster::GroundCaster;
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
    Odometry(Box<Odometry>),
    /// A goal.
    Goal(PoseStamped),
    /// Transforms; true for `/tf_static`.
    Tf(TFMessage, bool),
}

impl Owned {
    fn input(&self) -> Input<'_> {
        match self {
            Owned::Cloud(c) => Input::Cloud(c),
            Owned::Odometry(o) => Input::Odometry(o.as_ref()),
            Owned::Goal(g) => Input::Goal(g),
            Owned::Tf(msg, is_static) => Input::Transforms {
                msg,
                is_static: *is_static,
            },
        }
    }
}

/// The lidar: its model, the ground it casts against, its mounting and
/// its noise.
pub struct SweepCaster {
    /// The validated lidar.
    pub lidar: Lidar,
    /// The ground's caster.
    pub caster: GroundCaster,
    /// The lidar on the body.
    pub base_from_lidar: Isometry3<f64>,
    /// Range noise.
    pub rng: ChaCha8Rng,
    /// Casting threads.
    pub threads: usize,
}

impl SweepCaster {
    /// The cloud of a revolution whose body poses (world from base, one a
    /// physics step) were `sweep`, stamped `start_ns`.
    pub fn cloud(&mut self, sweep: &[Isometry3<f64>], start_ns: u64) -> PointCloud2 {
        let steps = sweep.len().max(1);
        let azimuths = self.lidar.steps_per_revolution().max(1);
        let base_from_lidar = self.base_from_lidar;
        let pose_at = |k: usize| {
            let i = (k * steps / azimuths).min(steps - 1);
            sweep
                .get(i)
                .map_or(Isometry3::identity(), |p| p * base_from_lidar)
        };
        let caster = &self.caster;
        let cast = |o: &Point3<f64>, d: &Vector3<f64>, range: f64| {
            caster
                .cast_ray([o.x, o.y, o.z], [d.x, d.y, d.z], range)
                .map(|h| RayHit {
                    distance_m: h.distance_m,
                    normal: Vector3::from(h.normal),
                })
        };
        let stamp = Time::from_nanos(start_ns);
        let (cloud, _) = self.lidar.sweep(
            &cast,
            &pose_at,
            self.threads,
            stamp,
            LIDAR_FRAME,
            &mut self.rng,
        );
        cloud
    }
}

/// The Navigator's answer to one input.
pub struct Answer {
    /// The cloud the planning thread cast, with its log time, when the
    /// input was a sweep.
    pub cloud: Option<(u64, PointCloud2)>,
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
        cloud: None,
        input_step,
        outputs,
        took_s: started.elapsed().as_secs_f64(),
        counters: nav.counters(),
    }
}

/// Work for the planning thread.
pub enum Job {
    /// An input published at a step, with its log time.
    Input(u64, u64, Owned),
    /// A revolution to cast and hand the Navigator: its step, log time,
    /// body poses and stamp.
    Sweep(u64, u64, Vec<Isometry3<f64>>, u64),
}

/// Where the Navigator runs.
pub enum Planner {
    /// Outside the simulator (a node over DDS): inputs are not handed to
    /// it here, and nothing falls due.
    External,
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
    /// `nav` on its own thread (casting the lidar's sweeps with
    /// `lidar`) if `lidar` is given, else on this one.
    pub fn new(nav: Navigator, lidar: Option<SweepCaster>) -> Self {
        let Some(mut lidar) = lidar else {
            return Planner::Inline(Box::new(nav));
        };
        let (tx, jobs) = channel::<Job>();
        let (answers, rx) = channel();
        let handle = std::thread::spawn(move || {
            let mut nav = nav;
            for job in jobs {
                let a = match job {
                    Job::Input(step, t, owned) => answer(&mut nav, step, t, owned.input()),
                    Job::Sweep(step, t, sweep, start_ns) => {
                        let cloud = lidar.cloud(&sweep, start_ns);
                        let mut a = answer(&mut nav, step, t, Input::Cloud(&cloud));
                        a.cloud = Some((t, cloud));
                        a
                    }
                };
                if answers.send(a).is_err() {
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
            Planner::External => None,
            Planner::Inline(nav) => Some(answer(nav, step, t, input)),
            Planner::Thread { tx, in_flight, .. } => {
                if let Some(tx) = tx {
                    if tx.send(Job::Input(step, t, own())).is_ok() {
                        in_flight.push_back(step);
                    }
                }
                None
            }
        }
    }

    /// Hands the planning thread a revolution to cast and feed to the
    /// Navigator (logged at `t`, stamped `start_ns`).
    pub fn submit_sweep(&mut self, step: u64, t: u64, sweep: Vec<Isometry3<f64>>, start_ns: u64) {
        if let Planner::Thread {
            tx: Some(tx),
            in_flight,
            ..
        } = self
        {
            if tx.send(Job::Sweep(step, t, sweep, start_ns)).is_ok() {
                in_flight.push_back(step);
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
                    // The thread is gone: it panicked. So does the run.
                    Err(_) => {
                        if let Planner::Thread { handle, .. } = self {
                            if let Some(Err(panic)) = handle.take().map(|h| h.join()) {
                                std::panic::resume_unwind(panic);
                            }
                        }
                        panic!("the planning thread stopped");
                    }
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
