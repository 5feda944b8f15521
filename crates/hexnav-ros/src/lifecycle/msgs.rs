//! `lifecycle_msgs`: the messages and services of a managed node, field
//! for field in `.msg`/`.srv` order (a request with no fields carries the
//! `structure_needs_at_least_one_member` byte the IDL gives it).

use hexnav_msgs::RosMessage;
use serde::{Deserialize, Serialize};

/// `lifecycle_msgs/msg/State`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct State {
    /// A `PRIMARY_STATE_*` or `TRANSITION_STATE_*` id.
    pub id: u8,
    /// Its name (`unconfigured`, `active`, ...).
    pub label: String,
}

/// `lifecycle_msgs/msg/Transition`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Transition {
    /// A `TRANSITION_*` id.
    pub id: u8,
    /// Its name (`configure`, `activate`, ...).
    pub label: String,
}

/// `lifecycle_msgs/msg/TransitionDescription`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct TransitionDescription {
    /// The transition.
    pub transition: Transition,
    /// Where it starts.
    pub start_state: State,
    /// Where it goes.
    pub goal_state: State,
}

/// `lifecycle_msgs/msg/TransitionEvent` (`~/transition_event`).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct TransitionEvent {
    /// When [ns].
    pub timestamp: u64,
    /// The transition.
    pub transition: Transition,
    /// Where it started.
    pub start_state: State,
    /// Where it went.
    pub goal_state: State,
}

/// `lifecycle_msgs/srv/ChangeState` request.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ChangeStateRequest {
    /// The transition asked for (by label, or by id when the label is empty).
    pub transition: Transition,
}

/// `lifecycle_msgs/srv/ChangeState` response.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ChangeStateResponse {
    /// True if the transition was made.
    pub success: bool,
}

/// The request of `GetState`, `GetAvailableStates` and
/// `GetAvailableTransitions`: no fields.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Empty {
    /// The byte an empty IDL structure carries.
    pub structure_needs_at_least_one_member: u8,
}

/// `lifecycle_msgs/srv/GetState` response.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct GetStateResponse {
    /// The primary state.
    pub current_state: State,
}

/// `lifecycle_msgs/srv/GetAvailableStates` response.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct GetAvailableStatesResponse {
    /// Every state.
    pub available_states: Vec<State>,
}

/// `lifecycle_msgs/srv/GetAvailableTransitions` response (also of
/// `~/get_transition_graph`).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct GetAvailableTransitionsResponse {
    /// The transitions.
    pub available_transitions: Vec<TransitionDescription>,
}

macro_rules! messages {
    ($($ty:ty),*) => { $(impl ros2_client::Message for $ty {})* };
}
messages!(
    State,
    Transition,
    TransitionDescription,
    TransitionEvent,
    ChangeStateRequest,
    ChangeStateResponse,
    Empty,
    GetStateResponse,
    GetAvailableStatesResponse,
    GetAvailableTransitionsResponse
);

impl RosMessage for State {
    const TYPE_NAME: &'static str = "lifecycle_msgs/msg/State";
    const DEFINITION: &'static str = "\
uint8 PRIMARY_STATE_UNKNOWN = 0
uint8 PRIMARY_STATE_UNCONFIGURED = 1
uint8 PRIMARY_STATE_INACTIVE = 2
uint8 PRIMARY_STATE_ACTIVE = 3
uint8 PRIMARY_STATE_FINALIZED = 4
uint8 TRANSITION_STATE_CONFIGURING = 10
uint8 TRANSITION_STATE_CLEANINGUP = 11
uint8 TRANSITION_STATE_SHUTTINGDOWN = 12
uint8 TRANSITION_STATE_ACTIVATING = 13
uint8 TRANSITION_STATE_DEACTIVATING = 14
uint8 TRANSITION_STATE_ERRORPROCESSING = 15
uint8 id
string label
";
    fn dependencies() -> Vec<hexnav_msgs::MessageSchema> {
        Vec::new()
    }
}

impl RosMessage for Transition {
    const TYPE_NAME: &'static str = "lifecycle_msgs/msg/Transition";
    const DEFINITION: &'static str = "\
uint8 TRANSITION_CREATE = 0
uint8 TRANSITION_CONFIGURE = 1
uint8 TRANSITION_CLEANUP = 2
uint8 TRANSITION_ACTIVATE = 3
uint8 TRANSITION_DEACTIVATE = 4
uint8 TRANSITION_UNCONFIGURED_SHUTDOWN = 5
uint8 TRANSITION_INACTIVE_SHUTDOWN = 6
uint8 TRANSITION_ACTIVE_SHUTDOWN = 7
uint8 TRANSITION_DESTROY = 8
uint8 TRANSITION_ON_CONFIGURE_SUCCESS = 10
uint8 TRANSITION_ON_CONFIGURE_FAILURE = 11
uint8 TRANSITION_ON_CONFIGURE_ERROR = 12
uint8 TRANSITION_ON_CLEANUP_SUCCESS = 20
uint8 TRANSITION_ON_CLEANUP_FAILURE = 21
uint8 TRANSITION_ON_CLEANUP_ERROR = 22
uint8 TRANSITION_ON_ACTIVATE_SUCCESS = 30
uint8 TRANSITION_ON_ACTIVATE_FAILURE = 31
uint8 TRANSITION_ON_ACTIVATE_ERROR = 32
uint8 TRANSITION_ON_DEACTIVATE_SUCCESS = 40
uint8 TRANSITION_ON_DEACTIVATE_FAILURE = 41
uint8 TRANSITION_ON_DEACTIVATE_ERROR = 42
uint8 TRANSITION_ON_SHUTDOWN_SUCCESS = 50
uint8 TRANSITION_ON_SHUTDOWN_FAILURE = 51
uint8 TRANSITION_ON_SHUTDOWN_ERROR = 52
uint8 TRANSITION_ON_ERROR_SUCCESS = 60
uint8 TRANSITION_ON_ERROR_FAILURE = 61
uint8 TRANSITION_ON_ERROR_ERROR = 62
uint8 TRANSITION_CALLBACK_SUCCESS = 97
uint8 TRANSITION_CALLBACK_FAILURE = 98
uint8 TRANSITION_CALLBACK_ERROR = 99
uint8 id
string label
";
    fn dependencies() -> Vec<hexnav_msgs::MessageSchema> {
        Vec::new()
    }
}

impl RosMessage for TransitionEvent {
    const TYPE_NAME: &'static str = "lifecycle_msgs/msg/TransitionEvent";
    const DEFINITION: &'static str = "\
uint64 timestamp
Transition transition
State start_state
State goal_state
";
    fn dependencies() -> Vec<hexnav_msgs::MessageSchema> {
        vec![
            hexnav_msgs::MessageSchema::of::<Transition>(),
            hexnav_msgs::MessageSchema::of::<State>(),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_transition_event_encodes_as_its_fields_in_order() {
        let e = TransitionEvent {
            timestamp: 7,
            transition: Transition {
                id: 1,
                label: "configure".into(),
            },
            start_state: State {
                id: 1,
                label: "unconfigured".into(),
            },
            goal_state: State {
                id: 10,
                label: "configuring".into(),
            },
        };
        let bytes = hexnav_msgs::encode(&e);
        assert_eq!(hexnav_msgs::decode::<TransitionEvent>(&bytes).unwrap(), e);
        // CDR header, then the u64 stamp, then the transition's id.
        assert_eq!(&bytes[4..12], &7u64.to_le_bytes());
        assert_eq!(bytes[12], 1);
    }
}
