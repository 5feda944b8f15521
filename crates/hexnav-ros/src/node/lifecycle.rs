//! The node as a managed node, as Nav2's servers are: the `lifecycle_msgs`
//! services (`~/change_state`, `~/get_state`, `~/get_available_states`,
//! `~/get_available_transitions`, `~/get_transition_graph`) and
//! `~/transition_event`, on the state machine of `crate::lifecycle`.
//!
//! What each transition does here:
//! - `configure`, `cleanup`: a fresh Navigator from the parameters in use
//!   (the map, goal and stall memory go; `/tf_static` is kept).
//! - `activate`: inputs reach the Navigator and its outputs are published.
//! - `deactivate`: a stop (empty GaitPlan and Path, IDLE status) goes out,
//!   then nothing more; odometry, clouds and goals are ignored (counted)
//!   until the next `activate`. Transforms are always taken.
//! - `shutdown`: a stop if active, then the node leaves the graph and the
//!   process exits 0 (`finalized`).
//!
//! Requests and replies use the request/reply mapping of
//! `rmw_cyclonedds_cpp` (the request id in the payload) unless
//! `RMW_IMPLEMENTATION` names eProsima's or RTI's (`Enhanced` mapping).

use ros2_client::{Server, ServiceMapping, ServiceTypeName};

use super::supervise::{lock, Sink};
use super::*;
use crate::lifecycle::msgs::*;
use crate::lifecycle::{transition, Machine};

/// The service mapping `RMW_IMPLEMENTATION` asks for.
fn service_mapping() -> ServiceMapping {
    match std::env::var("RMW_IMPLEMENTATION") {
        Ok(v) if v.contains("fastrtps") || v.contains("connext") => ServiceMapping::Enhanced,
        _ => ServiceMapping::Cyclone,
    }
}

/// The lifecycle services and the transition-event topic.
pub(super) struct Services {
    change: Server<ChangeStateRequest, ChangeStateResponse>,
    get_state: Server<Empty, GetStateResponse>,
    states: Server<Empty, GetAvailableStatesResponse>,
    transitions: Server<Empty, GetAvailableTransitionsResponse>,
    graph: Server<Empty, GetAvailableTransitionsResponse>,
    events: Publisher<TransitionEvent>,
}

fn server<Q, R>(
    node: &mut ros2_client::Node,
    service: &str,
    ty: &str,
) -> anyhow::Result<Server<Q, R>>
where
    Q: ros2_client::Message + Clone + 'static,
    R: ros2_client::Message + 'static,
{
    let fqn = node.fully_qualified_name();
    let full = format!("{}/{service}", fqn.trim_end_matches('/'));
    let name = ros2_client::Name::parse(&full).map_err(|e| anyhow::anyhow!("{full}: {e:?}"))?;
    let qos = dds::reliable(10);
    node.create_server::<Q, R>(
        service_mapping(),
        &name,
        &ServiceTypeName::new("lifecycle_msgs", ty),
        qos.clone(),
        qos,
    )
    .map_err(|e| anyhow::anyhow!("service {full}: {e:?}"))
}

impl Services {
    pub(super) fn open(node: &mut ros2_client::Node) -> anyhow::Result<Self> {
        let events_topic = format!(
            "{}/transition_event",
            node.fully_qualified_name().trim_end_matches('/')
        );
        Ok(Self {
            change: server(node, "change_state", "ChangeState")?,
            get_state: server(node, "get_state", "GetState")?,
            states: server(node, "get_available_states", "GetAvailableStates")?,
            transitions: server(node, "get_available_transitions", "GetAvailableTransitions")?,
            graph: server(node, "get_transition_graph", "GetAvailableTransitions")?,
            events: dds::publisher(node, &events_topic, &dds::reliable(10))?,
        })
    }
}

/// The managed node's state and what its transitions act on.
pub(super) struct Managed {
    pub(super) machine: Machine,
    pub(super) inbox: Arc<Inbox>,
    pub(super) sink: Arc<Mutex<Sink>>,
    /// The odom frame, for a stop's header.
    pub(super) frame: String,
}

impl Managed {
    /// Unconfigured, acting on `inbox` and `sink`.
    pub(super) fn new(inbox: &Arc<Inbox>, sink: &Arc<Mutex<Sink>>, frame: &str) -> Self {
        lock(sink).summary.lifecycle_state = Machine::default().state().label;
        Self {
            machine: Machine::default(),
            inbox: Arc::clone(inbox),
            sink: Arc::clone(sink),
            frame: frame.to_string(),
        }
    }

    /// Asks for transition `id` (as `~/change_state` would); true if made.
    pub(super) fn change(
        &mut self,
        asked: &Transition,
        events: &Publisher<TransitionEvent>,
    ) -> bool {
        let step = match self.machine.request(asked) {
            Ok(s) => s,
            Err(e) => {
                tracing::warn!("lifecycle: {e}");
                return false;
            }
        };
        self.work(step.transition);
        let now = self.inbox.ros_now.load(Ordering::Relaxed);
        let done = self.machine.finish(&step, true);
        for d in done {
            tracing::info!(
                "lifecycle: {} ({} -> {})",
                d.transition.label,
                d.start_state.label,
                d.goal_state.label
            );
            let event = TransitionEvent {
                timestamp: now,
                transition: d.transition,
                start_state: d.start_state,
                goal_state: d.goal_state,
            };
            if let Err(e) = events.publish(event) {
                tracing::warn!("publishing a transition event: {e}");
            }
        }
        lock(&self.sink).summary.lifecycle_state = self.machine.state().label;
        true
    }

    /// The work of user transition `t`. None of it fails: a rebuild uses
    /// parameters and weights checked at start (a `ros2 param set` cannot
    /// change the weights or the gait table); were it to fail, the error is
    /// logged and the Navigator in hand stays.
    fn work(&mut self, t: u8) {
        match t {
            transition::CONFIGURE | transition::CLEANUP => {
                self.inbox.with(|s| s.commands.push(Command::Rebuild));
            }
            transition::ACTIVATE => {
                lock(&self.sink).active = true;
                self.inbox.active.store(true, Ordering::Release);
            }
            transition::DEACTIVATE
            | transition::UNCONFIGURED_SHUTDOWN
            | transition::INACTIVE_SHUTDOWN
            | transition::ACTIVE_SHUTDOWN => self.deactivate(),
            _ => {}
        }
    }

    /// Inputs ignored from now on, a stop out if outputs were on, then no
    /// more outputs; the Navigator forgets its goal.
    fn deactivate(&mut self) {
        self.inbox.active.store(false, Ordering::Release);
        self.inbox.cancel.store(true, Ordering::Relaxed);
        let now = self.inbox.ros_now.load(Ordering::Relaxed);
        let mut sink = lock(&self.sink);
        if sink.active {
            sink.stop(now, &self.frame, NavigatorStatus::IDLE, "deactivated");
            sink.active = false;
        }
        drop(sink);
        self.inbox.forget();
    }

    /// Configures and activates (`--autostart`), with their events.
    pub(super) fn autostart(&mut self, services: &Services) {
        for id in [transition::CONFIGURE, transition::ACTIVATE] {
            let asked = Transition {
                id,
                label: String::new(),
            };
            self.change(&asked, &services.events);
        }
    }

    /// Serves the lifecycle services until `done` is notified; notifies
    /// `finalized` when a shutdown transition is made.
    pub(super) async fn serve(
        &mut self,
        services: &Services,
        finalized: &tokio::sync::Notify,
        done: &tokio::sync::Notify,
    ) {
        let change = services.change.receive_request_stream();
        let get_state = services.get_state.receive_request_stream();
        let states = services.states.receive_request_stream();
        let transitions = services.transitions.receive_request_stream();
        let graph = services.graph.receive_request_stream();
        futures::pin_mut!(change, get_state, states, transitions, graph);
        loop {
            let reply = tokio::select! {
                r = change.next() => r.map(|r| r.map(|(id, q)| {
                    let success = self.change(&q.transition, &services.events);
                    services.change.send_response(id, ChangeStateResponse { success })
                })),
                r = get_state.next() => r.map(|r| r.map(|(id, _)| {
                    let current_state = self.machine.state();
                    services.get_state.send_response(id, GetStateResponse { current_state })
                })),
                r = states.next() => r.map(|r| r.map(|(id, _)| {
                    let available_states = Machine::states();
                    services.states.send_response(id, GetAvailableStatesResponse { available_states })
                })),
                r = transitions.next() => r.map(|r| r.map(|(id, _)| {
                    let available_transitions = self.machine.available();
                    services.transitions.send_response(id, GetAvailableTransitionsResponse { available_transitions })
                })),
                r = graph.next() => r.map(|r| r.map(|(id, _)| {
                    let available_transitions = Machine::graph();
                    services.graph.send_response(id, GetAvailableTransitionsResponse { available_transitions })
                })),
                _ = done.notified() => return,
            };
            match reply {
                None => return,
                Some(Err(e)) => {
                    let mut sink = lock(&self.sink);
                    if note_skip(&mut sink.summary.malformed, "lifecycle services", || {
                        format!("{e:?}")
                    }) {
                        tracing::warn!("a lifecycle request that does not decode, skipped: {e:?}");
                    }
                }
                Some(Ok(Err(e))) => tracing::warn!("a lifecycle reply not sent: {e:?}"),
                Some(Ok(Ok(()))) => {}
            }
            if self.machine.state().id == crate::lifecycle::state::FINALIZED {
                finalized.notify_one();
            }
        }
    }
}
