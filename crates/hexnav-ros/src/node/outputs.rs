//! The node's publishers: each output topic gated until a subscriber is
//! seen (keeping only its latest message meanwhile), and the optional
//! `cmd_vel` twist.

use super::*;

/// A publisher that holds its messages back while no subscriber is
/// discovered, and sends the latest one held when one appears. (A RustDDS
/// writer with no matched reader keeps every sample, up to 8,192 of them:
/// half a gigabyte of height maps when no visualiser is running.)
pub(super) struct Gated<M: serde::Serialize> {
    pub(super) publisher: Publisher<M>,
    pub(super) topic: String,
    pub(super) readers: Arc<AtomicUsize>,
    pub(super) held: Option<M>,
}

impl<M: serde::Serialize> Gated<M> {
    pub(super) fn new(publisher: Publisher<M>, topic: &str) -> Self {
        Gated {
            publisher,
            topic: topic.to_string(),
            // Until the first count arrives, assume a reader.
            readers: Arc::new(AtomicUsize::new(1)),
            held: None,
        }
    }

    pub(super) fn send(&mut self, summary: &mut NodeSummary, msg: M) {
        if self.readers.load(Ordering::Relaxed) == 0 {
            *summary.held_back.entry(self.topic.clone()).or_default() += 1;
            self.held = Some(msg);
        } else {
            self.held = None;
            publish(summary, &self.publisher, &self.topic, msg);
        }
    }

    pub(super) fn flush(&mut self, summary: &mut NodeSummary) {
        if self.readers.load(Ordering::Relaxed) > 0 {
            if let Some(m) = self.held.take() {
                publish(summary, &self.publisher, &self.topic, m);
            }
        }
    }
}

pub(super) fn publish<M: serde::Serialize>(
    summary: &mut NodeSummary,
    publisher: &Publisher<M>,
    topic: &str,
    msg: M,
) {
    match publisher.publish(msg) {
        Ok(()) => *summary.published.entry(topic.to_string()).or_default() += 1,
        Err(e) => {
            if note_skip(&mut summary.publish_errors, topic, || e.to_string()) {
                tracing::warn!("publishing on {topic}: {e}");
            }
        }
    }
}

/// The output side, owned by the Navigator thread.
pub(super) struct Outputs {
    pub(super) path: Gated<Path>,
    pub(super) gait: Gated<GaitPlan>,
    pub(super) map: Gated<GridMap>,
    pub(super) status: Gated<NavigatorStatus>,
    pub(super) cmd_vel: Option<Gated<Twist>>,
    pub(super) cycle_s: f64,
}

impl Outputs {
    /// Advertises every output topic with its QoS (`cmd_vel` only when its
    /// topic is set).
    pub(super) fn open(
        node: &mut ros2_client::Node,
        t: &Topics,
        cycle_s: f64,
    ) -> anyhow::Result<Self> {
        Ok(Self {
            path: Gated::new(dds::publisher(node, &t.path, &dds::latched(1))?, &t.path),
            gait: Gated::new(
                dds::publisher(node, &t.gait_plan, &dds::latched(1))?,
                &t.gait_plan,
            ),
            map: Gated::new(
                dds::publisher(node, &t.height_map, &dds::latched(1))?,
                &t.height_map,
            ),
            status: Gated::new(
                dds::publisher(node, &t.status, &dds::reliable(10))?,
                &t.status,
            ),
            cmd_vel: if t.cmd_vel.is_empty() {
                None
            } else {
                Some(Gated::new(
                    dds::publisher(node, &t.cmd_vel, &dds::reliable(10))?,
                    &t.cmd_vel,
                ))
            },
            cycle_s,
        })
    }

    /// Each output topic and its reader count, for the intake loop to keep
    /// current.
    pub(super) fn reader_counts(&self) -> Vec<(String, Arc<AtomicUsize>)> {
        let mut v = vec![
            (self.path.topic.clone(), Arc::clone(&self.path.readers)),
            (self.gait.topic.clone(), Arc::clone(&self.gait.readers)),
            (self.map.topic.clone(), Arc::clone(&self.map.readers)),
            (self.status.topic.clone(), Arc::clone(&self.status.readers)),
        ];
        if let Some(c) = &self.cmd_vel {
            v.push((c.topic.clone(), Arc::clone(&c.readers)));
        }
        v
    }

    pub(super) fn flush(&mut self, s: &mut NodeSummary) {
        self.path.flush(s);
        self.gait.flush(s);
        self.map.flush(s);
        self.status.flush(s);
        if let Some(c) = &mut self.cmd_vel {
            c.flush(s);
        }
    }
}

/// The Twist a gait plan asks for: its first command's walking velocity in
/// the body frame (zero for a stop).
pub fn twist_of(plan: &GaitPlan, cycle_s: f64) -> Twist {
    let mut t = Twist::default();
    if let Some(c) = plan.commands.first() {
        let speed = c.step_length_m as f64 / cycle_s;
        let a = c.direction_in_body_rad as f64;
        t.linear = Vector3 {
            x: speed * a.cos(),
            y: speed * a.sin(),
            z: 0.0,
        };
    }
    t
}
