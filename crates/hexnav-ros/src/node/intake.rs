//! The intake: the node's subscriptions and the one `select!` loop that
//! stamps, counts and queues what they deliver. It never plans.

use super::*;

/// The node's readers.
pub(super) struct Subscriptions {
    points: ros2_client::Subscription<PointCloud2>,
    odom: ros2_client::Subscription<Odometry>,
    goal: ros2_client::Subscription<PoseStamped>,
    tf: ros2_client::Subscription<TFMessage>,
    tf_static: ros2_client::Subscription<TFMessage>,
    /// `/clock` (`rosgraph_msgs/Clock`, as ROS 2 publishes it) with
    /// `use_sim_time`.
    clock: Option<ros2_client::Subscription<Clock>>,
    /// The node's ROS time.
    pub(super) ros_clock: RosClock,
}

/// The node's ROS time: the system clock, or the newest `/clock` message
/// with `use_sim_time` (0 until one arrives).
#[derive(Default)]
pub(super) struct RosClock {
    sim: Option<AtomicU64>,
}

impl RosClock {
    pub(super) fn new(use_sim_time: bool) -> Self {
        Self {
            sim: use_sim_time.then(AtomicU64::default),
        }
    }

    /// Now [ns].
    pub(super) fn now(&self) -> u64 {
        match &self.sim {
            Some(t) => t.load(Ordering::Relaxed),
            None => u64::try_from(super::supervise::unix_ns()).unwrap_or(u64::MAX),
        }
    }

    fn set(&self, t: &hexnav_msgs::builtin_interfaces::Time) {
        if let Some(sim) = &self.sim {
            sim.store(t.to_nanos(), Ordering::Relaxed);
        }
    }
}

/// A tick: the output reader counts and the inbox's clock refreshed, a
/// tick for the Navigator; false once the Navigator's thread has failed.
fn on_tick(
    node: &ros2_client::Node,
    clock: &RosClock,
    inbox: &Inbox,
    reader_counts: &[(String, Arc<AtomicUsize>)],
) -> bool {
    if inbox.has_failed() {
        tracing::error!("the Navigator's thread failed: the node stops");
        return false;
    }
    for (topic, count) in reader_counts {
        count.store(node.subscription_count(topic), Ordering::Relaxed);
    }
    let now = clock.now();
    inbox.ros_now.store(now, Ordering::Relaxed);
    if now > 0 {
        inbox.with(|s| s.tick = Some(now));
    }
    true
}

/// Messages received per topic, and those that did not decode.
type IntakeCounts = (BTreeMap<String, u64>, BTreeMap<String, SkipEntry>);

impl Subscriptions {
    /// Subscribes to every input topic with its QoS.
    pub(super) fn open(
        node: &mut ros2_client::Node,
        t: &Topics,
        use_sim_time: bool,
    ) -> anyhow::Result<Self> {
        let sim = use_sim_time;
        Ok(Self {
            ros_clock: RosClock::new(use_sim_time),
            clock: if sim {
                Some(dds::subscription(node, "/clock", &dds::best_effort(1))?)
            } else {
                None
            },
            points: dds::subscription(node, &t.points, &dds::sensor_data())?,
            odom: dds::subscription(node, &t.odom, &dds::best_effort(50))?,
            goal: dds::subscription(node, &t.goal, &dds::reliable(10))?,
            tf: dds::subscription(node, &t.tf, &dds::best_effort(100))?,
            tf_static: dds::subscription(node, &t.tf_static, &dds::latched(100))?,
        })
    }

    /// One event per turn until `shutdown` completes (or a subscription
    /// ends): messages go to the inbox, ticks refresh the output reader
    /// counts and the inbox's clock.
    pub(super) async fn intake(
        &self,
        node: &ros2_client::Node,
        t: &Topics,
        inbox: &Inbox,
        reader_counts: &[(String, Arc<AtomicUsize>)],
        tick: Duration,
        shutdown: impl std::future::Future<Output = ()>,
    ) -> IntakeCounts {
        let clock = &self.ros_clock;
        let mut received: BTreeMap<String, u64> = BTreeMap::new();
        let mut malformed: BTreeMap<String, SkipEntry> = BTreeMap::new();
        let points = self.points.async_stream();
        futures::pin_mut!(points);
        let odom = self.odom.async_stream();
        futures::pin_mut!(odom);
        let goal = self.goal.async_stream();
        futures::pin_mut!(goal);
        let tf = self.tf.async_stream();
        futures::pin_mut!(tf);
        let tf_static = self.tf_static.async_stream();
        futures::pin_mut!(tf_static);
        let sim_clock = match &self.clock {
            Some(c) => c.async_stream().left_stream(),
            None => futures::stream::pending().right_stream(),
        };
        futures::pin_mut!(sim_clock);
        let mut ticks = tokio::time::interval(tick);
        ticks.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
        tokio::pin!(shutdown);
        loop {
            let (topic, result) = tokio::select! {
                m = points.next() => (&t.points, m.map(|r| r.map(|(m, _)| Intake::Cloud(m)))),
                m = odom.next() => (&t.odom, m.map(|r| r.map(|(m, _)| Intake::Q(Queued::Odometry(Box::new(m)))))),
                m = goal.next() => (&t.goal, m.map(|r| r.map(|(m, _)| Intake::Q(Queued::Goal(m))))),
                m = tf.next() => (&t.tf, m.map(|r| r.map(|(m, _)| Intake::Q(Queued::Transforms(m, false))))),
                m = tf_static.next() => (&t.tf_static, m.map(|r| r.map(|(m, _)| Intake::Q(Queued::Transforms(m, true))))),
                m = sim_clock.next() => {
                    if let Some(Ok((c, _))) = m {
                        clock.set(&c.clock);
                    }
                    continue;
                }
                _ = ticks.tick() => {
                    if !on_tick(node, clock, inbox, reader_counts) {
                        break;
                    }
                    continue;
                }
                _ = &mut shutdown => break,
            };
            let now = clock.now();
            inbox.ros_now.store(now, Ordering::Relaxed);
            match result {
                None => {
                    tracing::error!("the {topic} subscription ended");
                    break;
                }
                Some(Err(e)) => {
                    if note_skip(&mut malformed, topic, || format!("{e:?}")) {
                        tracing::warn!("{topic}: a message that does not decode, skipped: {e:?}");
                    }
                }
                Some(Ok(msg)) => {
                    *received.entry(topic.clone()).or_default() += 1;
                    match msg {
                        Intake::Cloud(c) if inbox.takes(None) => inbox.cloud(now, c),
                        Intake::Q(q) if inbox.takes(Some(&q)) => inbox.push(now, q),
                        _ => {}
                    }
                }
            }
        }
        (received, malformed)
    }
}
