//! Fuzzes the lifecycle service requests' handling: any sequence of
//! `~/change_state` requests (an id and a label of any bytes), each
//! answered by the state machine, with `~/get_available_transitions`
//! between them. Never a panic; the node is always in a primary state; a
//! transition is made only if it was open, and every open one is accepted.

#![no_main]

use hexnav::ros::lifecycle::msgs::Transition;
use hexnav::ros::lifecycle::{state, Machine};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|input: &[u8]| {
    let mut m = Machine::default();
    // Requests: [id, label length, label bytes...]*.
    let mut rest = input;
    while let [id, len, tail @ ..] = rest {
        let n = (*len as usize).min(tail.len());
        let label = String::from_utf8_lossy(&tail[..n]).into_owned();
        rest = &tail[n..];
        let open = m.available();
        let asked = Transition { id: *id, label };
        match m.request(&asked) {
            Ok(step) => {
                assert!(open.iter().any(|t| t.transition.id == step.transition));
                let ok = id % 7 != 0; // some work "fails"
                m.finish(&step, ok);
            }
            Err(_) => {
                let by_id = asked.label.is_empty() && open.iter().any(|t| t.transition.id == asked.id);
                assert!(!by_id, "an open transition was refused");
            }
        }
        let s = m.state().id;
        assert!(
            [state::UNCONFIGURED, state::INACTIVE, state::ACTIVE, state::FINALIZED].contains(&s),
            "{s}"
        );
    }
});
