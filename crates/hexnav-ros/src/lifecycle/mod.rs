//! The managed-node state machine of ROS 2 (`rcl_lifecycle`'s default):
//! pure, no DDS. `unconfigured -> inactive -> active`, back by
//! `deactivate` and `cleanup`, and `shutdown` from any of them to
//! `finalized`. Each transition passes through its transition state
//! (`configuring`, `activating`, ...), as `~/transition_event` reports.
//!
//! The node (`node/lifecycle.rs`) serves the `lifecycle_msgs` services on
//! it and does the work of each transition; here every transition's work
//! succeeds or fails as the caller says.

pub mod msgs;

use msgs::{State, Transition, TransitionDescription};

/// `lifecycle_msgs/msg/State` ids.
pub mod state {
    /// Before creation.
    pub const UNKNOWN: u8 = 0;
    /// Created, not configured: no planner, no outputs.
    pub const UNCONFIGURED: u8 = 1;
    /// Configured, not running: inputs ignored, no outputs.
    pub const INACTIVE: u8 = 2;
    /// Running.
    pub const ACTIVE: u8 = 3;
    /// Shut down; the process ends.
    pub const FINALIZED: u8 = 4;
    /// Transition states.
    pub const CONFIGURING: u8 = 10;
    /// See [`CONFIGURING`].
    pub const CLEANINGUP: u8 = 11;
    /// See [`CONFIGURING`].
    pub const SHUTTINGDOWN: u8 = 12;
    /// See [`CONFIGURING`].
    pub const ACTIVATING: u8 = 13;
    /// See [`CONFIGURING`].
    pub const DEACTIVATING: u8 = 14;
    /// See [`CONFIGURING`].
    pub const ERRORPROCESSING: u8 = 15;
}

/// `lifecycle_msgs/msg/Transition` ids the user can ask for.
pub mod transition {
    /// unconfigured -> inactive.
    pub const CONFIGURE: u8 = 1;
    /// inactive -> unconfigured.
    pub const CLEANUP: u8 = 2;
    /// inactive -> active.
    pub const ACTIVATE: u8 = 3;
    /// active -> inactive.
    pub const DEACTIVATE: u8 = 4;
    /// unconfigured -> finalized.
    pub const UNCONFIGURED_SHUTDOWN: u8 = 5;
    /// inactive -> finalized.
    pub const INACTIVE_SHUTDOWN: u8 = 6;
    /// active -> finalized.
    pub const ACTIVE_SHUTDOWN: u8 = 7;
}

/// The label of state `id`.
pub fn state_label(id: u8) -> &'static str {
    match id {
        state::UNCONFIGURED => "unconfigured",
        state::INACTIVE => "inactive",
        state::ACTIVE => "active",
        state::FINALIZED => "finalized",
        state::CONFIGURING => "configuring",
        state::CLEANINGUP => "cleaningup",
        state::SHUTTINGDOWN => "shuttingdown",
        state::ACTIVATING => "activating",
        state::DEACTIVATING => "deactivating",
        state::ERRORPROCESSING => "errorprocessing",
        _ => "unknown",
    }
}

fn st(id: u8) -> State {
    State {
        id,
        label: state_label(id).into(),
    }
}

/// One user transition of the default machine: (id, label, from, via, to
/// on success, the id of the success transition).
const TRANSITIONS: [(u8, &str, u8, u8, u8, u8); 7] = [
    (
        transition::CONFIGURE,
        "configure",
        state::UNCONFIGURED,
        state::CONFIGURING,
        state::INACTIVE,
        10,
    ),
    (
        transition::CLEANUP,
        "cleanup",
        state::INACTIVE,
        state::CLEANINGUP,
        state::UNCONFIGURED,
        20,
    ),
    (
        transition::ACTIVATE,
        "activate",
        state::INACTIVE,
        state::ACTIVATING,
        state::ACTIVE,
        30,
    ),
    (
        transition::DEACTIVATE,
        "deactivate",
        state::ACTIVE,
        state::DEACTIVATING,
        state::INACTIVE,
        40,
    ),
    (
        transition::UNCONFIGURED_SHUTDOWN,
        "unconfigured_shutdown",
        state::UNCONFIGURED,
        state::SHUTTINGDOWN,
        state::FINALIZED,
        50,
    ),
    (
        transition::INACTIVE_SHUTDOWN,
        "inactive_shutdown",
        state::INACTIVE,
        state::SHUTTINGDOWN,
        state::FINALIZED,
        50,
    ),
    (
        transition::ACTIVE_SHUTDOWN,
        "active_shutdown",
        state::ACTIVE,
        state::SHUTTINGDOWN,
        state::FINALIZED,
        50,
    ),
];

/// What a requested transition does: the work to run, and the two events
/// (`start -> via`, `via -> goal`) to publish once it has run.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Step {
    /// The user transition (its id names the work).
    pub transition: u8,
    /// `start -> via`, then `via -> goal`.
    pub events: [TransitionDescription; 2],
}

/// The current state of a managed node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Machine {
    state: u8,
}

impl Default for Machine {
    fn default() -> Self {
        Self {
            state: state::UNCONFIGURED,
        }
    }
}

impl Machine {
    /// The primary state.
    pub fn state(&self) -> State {
        st(self.state)
    }

    /// True while active.
    pub fn is_active(&self) -> bool {
        self.state == state::ACTIVE
    }

    /// Every state of the machine (`~/get_available_states`).
    pub fn states() -> Vec<State> {
        use state::*;
        [
            UNKNOWN,
            UNCONFIGURED,
            INACTIVE,
            ACTIVE,
            FINALIZED,
            CONFIGURING,
            CLEANINGUP,
            SHUTTINGDOWN,
            ACTIVATING,
            DEACTIVATING,
            ERRORPROCESSING,
        ]
        .into_iter()
        .map(st)
        .collect()
    }

    /// Every transition (`~/get_transition_graph`): each user transition
    /// into its transition state, and the `*_success` and `*_failure`
    /// transitions out of it.
    pub fn graph() -> Vec<TransitionDescription> {
        let mut graph: Vec<TransitionDescription> = Vec::new();
        for t in &TRANSITIONS {
            let step = step_of(t);
            let failed = failure(&step.events);
            for d in [step.events[0].clone(), step.events[1].clone(), failed] {
                if !graph.contains(&d) {
                    graph.push(d);
                }
            }
        }
        graph
    }

    /// The transitions open from here (`~/get_available_transitions`).
    pub fn available(&self) -> Vec<TransitionDescription> {
        TRANSITIONS
            .iter()
            .filter(|t| t.2 == self.state)
            .map(|t| describe(t, t.3))
            .collect()
    }

    /// The transition a `~/change_state` request names: by label when it
    /// has one (`shutdown` is the shutdown open from here), else by id.
    /// `Err` says why it is not open from here.
    pub fn request(&self, asked: &Transition) -> Result<Step, String> {
        let open = TRANSITIONS.iter().filter(|t| t.2 == self.state);
        let found = if asked.label.is_empty() {
            open.clone().find(|t| t.0 == asked.id)
        } else {
            open.clone().find(|t| {
                t.1 == asked.label || (asked.label == "shutdown" && t.3 == state::SHUTTINGDOWN)
            })
        };
        let t = found.ok_or_else(|| {
            let names: Vec<&str> = open.map(|t| t.1).collect();
            format!(
                "transition {} '{}' is not open from '{}' (open: {})",
                asked.id,
                asked.label,
                state_label(self.state),
                names.join(", ")
            )
        })?;
        Ok(step_of(t))
    }

    /// The step's work ran: with `ok`, the machine is in its goal state;
    /// otherwise it goes back where it was (rcl's `*_failure`). Returns the
    /// events to publish.
    pub fn finish(&mut self, step: &Step, ok: bool) -> Vec<TransitionDescription> {
        let [begin, success] = step.events.clone();
        let end = if ok { success } else { failure(&step.events) };
        self.state = end.goal_state.id;
        vec![begin, end]
    }
}

/// The step of user transition `t`: into its transition state, and out of
/// it on success.
fn step_of(t: &(u8, &str, u8, u8, u8, u8)) -> Step {
    let success = TransitionDescription {
        transition: Transition {
            id: t.5,
            label: format!("{}_success", t.1.rsplit('_').next().unwrap_or(t.1)),
        },
        start_state: st(t.3),
        goal_state: st(t.4),
    };
    Step {
        transition: t.0,
        events: [describe(t, t.3), success],
    }
}

/// The `*_failure` transition of a step: back to where it began, except a
/// failed shutdown, which still ends `finalized` (as rcl's does).
fn failure(events: &[TransitionDescription; 2]) -> TransitionDescription {
    let [begin, success] = events;
    let mut end = success.clone();
    end.transition.id += 1;
    end.transition.label = end.transition.label.replace("_success", "_failure");
    if begin.goal_state.id != state::SHUTTINGDOWN {
        end.goal_state = begin.start_state.clone();
    }
    end
}

fn describe(t: &(u8, &str, u8, u8, u8, u8), goal: u8) -> TransitionDescription {
    TransitionDescription {
        transition: Transition {
            id: t.0,
            label: t.1.into(),
        },
        start_state: st(t.2),
        goal_state: st(goal),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ask(m: &mut Machine, label: &str) -> Result<Vec<TransitionDescription>, String> {
        let step = m.request(&Transition {
            id: 0,
            label: label.into(),
        })?;
        Ok(m.finish(&step, true))
    }

    #[test]
    fn the_default_machine_walks_up_and_down_and_shuts_down() {
        let mut m = Machine::default();
        assert_eq!(m.state().label, "unconfigured");
        let labels = |m: &Machine| -> Vec<String> {
            m.available()
                .into_iter()
                .map(|t| t.transition.label)
                .collect()
        };
        assert_eq!(labels(&m), ["configure", "unconfigured_shutdown"]);
        let events = ask(&mut m, "configure").unwrap();
        assert_eq!(
            (events[0].start_state.id, events[0].goal_state.id),
            (state::UNCONFIGURED, state::CONFIGURING)
        );
        assert_eq!(events[1].transition.id, 10);
        assert_eq!(events[1].transition.label, "configure_success");
        assert_eq!(m.state().id, state::INACTIVE);
        assert_eq!(labels(&m), ["cleanup", "activate", "inactive_shutdown"]);
        ask(&mut m, "activate").unwrap();
        assert!(m.is_active());
        ask(&mut m, "deactivate").unwrap();
        ask(&mut m, "cleanup").unwrap();
        assert_eq!(m.state().id, state::UNCONFIGURED);
        let events = ask(&mut m, "shutdown").unwrap();
        assert_eq!(events[1].transition.label, "shutdown_success");
        assert_eq!(m.state().id, state::FINALIZED);
        assert!(m.available().is_empty());
    }

    #[test]
    fn a_transition_not_open_is_refused_by_id_and_by_label() {
        let m = Machine::default();
        let by_id = m.request(&Transition {
            id: transition::ACTIVATE,
            label: String::new(),
        });
        assert!(by_id.unwrap_err().contains("open: configure"));
        assert!(m
            .request(&Transition {
                id: 0,
                label: "deactivate".into()
            })
            .is_err());
        assert!(m
            .request(&Transition {
                id: transition::CONFIGURE,
                label: String::new()
            })
            .is_ok());
    }

    #[test]
    fn failed_work_goes_back_to_the_start_state() {
        let mut m = Machine::default();
        let step = m
            .request(&Transition {
                id: transition::CONFIGURE,
                label: String::new(),
            })
            .unwrap();
        let events = m.finish(&step, false);
        assert_eq!(events[1].transition.id, 11);
        assert_eq!(events[1].transition.label, "configure_failure");
        assert_eq!(m.state().id, state::UNCONFIGURED);
    }

    #[test]
    fn every_state_and_the_graph_are_listed() {
        assert_eq!(Machine::states().len(), 11);
        let graph = Machine::graph();
        assert_eq!(
            graph.len(),
            17,
            "7 user transitions, 5 successes, 5 failures"
        );
        let shutdown_failure = graph
            .iter()
            .find(|t| t.transition.id == 51)
            .expect("shutdown_failure");
        assert_eq!(shutdown_failure.goal_state.id, state::FINALIZED);
    }
}
