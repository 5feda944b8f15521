//! The Navigator's thread: it takes what the inbox holds, runs the
//! Navigator and publishes what comes out, timing cloud to plan.

use super::*;

pub(super) struct Worker {
    pub(super) nav: Navigator,
    pub(super) out: Outputs,
    pub(super) summary: NodeSummary,
    pub(super) latencies: Vec<f32>,
    /// Arrival of the newest fused cloud no plan has used yet.
    pub(super) unplanned_cloud: Option<Instant>,
}

pub(super) const MAX_LATENCY_SAMPLES: usize = 1 << 20;

impl Worker {
    /// A worker for `nav`, publishing on `out`, its summary naming `topics`.
    pub(super) fn new(nav: Navigator, out: Outputs, topics: &Topics) -> Self {
        Self {
            nav,
            out,
            summary: NodeSummary {
                topics: Some(topics.clone()),
                final_state: "idle".into(),
                ..NodeSummary::default()
            },
            latencies: Vec::new(),
            unplanned_cloud: None,
        }
    }

    /// Publishes the Navigator's outputs; true if a plan (path or gait
    /// plan) went out.
    pub(super) fn emit(&mut self, outputs: Vec<Output>) -> bool {
        let mut planned = false;
        let s = &mut self.summary;
        let o = &mut self.out;
        o.flush(s);
        for output in outputs {
            match output {
                Output::Path(m) => {
                    planned = true;
                    o.path.send(s, m);
                }
                Output::GaitPlan(m) => {
                    planned = true;
                    if let Some(p) = &mut o.cmd_vel {
                        p.send(s, twist_of(&m, o.cycle_s));
                    }
                    o.gait.send(s, m);
                }
                Output::HeightMap(m) => o.map.send(s, m),
                Output::Status(m) => {
                    s.final_state =
                        hexnav_msgs::hexnav_msgs::NavigatorStatus::state_name(m.state).to_string();
                    if !m.reason.is_empty() {
                        tracing::info!("status {}: {}", s.final_state, m.reason);
                    }
                    o.status.send(s, m);
                }
                Output::Skipped { kind, reason } => {
                    if note_skip(&mut s.skipped, kind.name(), || reason.clone()) {
                        tracing::warn!("skipped input ({}): {reason}", kind.name());
                    } else {
                        tracing::debug!("skipped input ({}): {reason}", kind.name());
                    }
                }
            }
        }
        planned
    }

    /// Publishes `outputs`; when they hold a new plan, the latency from the
    /// arrival of the newest cloud it was planned on.
    pub(super) fn emit_timed(&mut self, outputs: Vec<Output>, plans_before: usize) {
        let planned = self.emit(outputs);
        if planned && self.nav.counters().plans > plans_before {
            if let Some(arrived) = self.unplanned_cloud.take() {
                if self.latencies.len() < MAX_LATENCY_SAMPLES {
                    self.latencies.push(arrived.elapsed().as_secs_f32() * 1e3);
                }
            }
        }
    }

    pub(super) fn run(mut self, inbox: Arc<Inbox>) -> NodeSummary {
        while let Some(work) = inbox.take() {
            if let Some(p) = work.params {
                if let Err(e) = self.nav.set_params(p) {
                    tracing::warn!("parameters not applied: {e}");
                }
            }
            for (now, q) in work.queue {
                let before = self.nav.counters().plans;
                let outputs = match &q {
                    Queued::Odometry(m) => self.nav.handle(now, Input::Odometry(m)),
                    Queued::Goal(m) => self.nav.handle(now, Input::Goal(m)),
                    Queued::Transforms(m, is_static) => self.nav.handle(
                        now,
                        Input::Transforms {
                            msg: m,
                            is_static: *is_static,
                        },
                    ),
                };
                self.emit_timed(outputs, before);
            }
            if let Some((now, arrived, cloud)) = work.cloud {
                let before = self.nav.counters().plans;
                let fused = self.nav.counters().clouds;
                let outputs = self.nav.handle(now, Input::Cloud(&cloud));
                if self.nav.counters().clouds > fused {
                    self.unplanned_cloud = Some(arrived);
                }
                self.emit_timed(outputs, before);
            }
            if let Some(now) = work.tick {
                let before = self.nav.counters().plans;
                let outputs = self.nav.handle(now, Input::Tick);
                self.emit_timed(outputs, before);
            }
            if let Some(now) = work.stop {
                let outputs = self.nav.shutdown(now, "hexnav is shutting down");
                self.emit(outputs);
                break;
            }
        }
        let mut s = self.summary;
        s.plans = self.nav.counters().plans;
        s.plans_cancelled = self.nav.counters().cancelled;
        s.clouds_superseded = inbox.state.lock().map(|st| st.superseded).unwrap_or(0);
        let mut l: Vec<f64> = self.latencies.iter().map(|&x| f64::from(x)).collect();
        l.sort_by(f64::total_cmp);
        s.latency_ms_p50 = percentile(&l, 0.5);
        s.latency_ms_p99 = percentile(&l, 0.99);
        s.latency_ms_max = l.last().copied();
        s.latency_samples = l.len();
        s
    }
}
