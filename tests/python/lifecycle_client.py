#!/usr/bin/env python3
"""Drives hexnav run's lifecycle from Eclipse Cyclone DDS, as `ros2 lifecycle
set` does under rmw_cyclonedds_cpp, beside the robot of fault_peer.py.

Usage: lifecycle_client.py [--domain N] [--node /hexnav]

The services are called on ROS 2's request/reply topics
(``rq/<node>/<service>Request``, ``rr/<node>/<service>Reply``, types
``lifecycle_msgs::srv::dds_::<Srv>_Request_`` / ``_Response_``), each
request and reply carrying rmw_cyclonedds_cpp's header (the client's 8-byte
id and a sequence number) before the message. ``<node>/transition_event``
is read throughout. The node must start with ``--autostart false``.

``/tf_static`` goes out once, at the start (before configure). Steps, each
recorded: get_state; get_available_transitions; 1.5 s of the
robot's odometry, clouds and goal while unconfigured; configure; 1.5 s
inactive; a deactivate (not open from inactive); activate, then until a
plan arrives (at most 5 s); deactivate, then 1.5 s; cleanup; shutdown.
Prints one JSON line with every answer, the outputs seen in each phase and
the transition events. Exit status: 0 done; 1 a call went unanswered or a
DDS failure; 3 no cyclonedds.
"""

import argparse
import json
import os
import random
import sys
import time
from dataclasses import dataclass, field

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cyclone_peer as cp  # noqa: E402
import fault_peer as fp  # noqa: E402

if cp.MISSING is None:
    from cyclonedds.idl import IdlStruct
    from cyclonedds.idl.types import int64, sequence, uint8, uint64
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    @dataclass
    class State(IdlStruct, typename="lifecycle_msgs::msg::dds_::State_"):
        id: uint8 = 0
        label: str = ""

    @dataclass
    class Transition(IdlStruct, typename="lifecycle_msgs::msg::dds_::Transition_"):
        id: uint8 = 0
        label: str = ""

    @dataclass
    class TransitionDescription(IdlStruct, typename="lifecycle_msgs::msg::dds_::TransitionDescription_"):
        transition: Transition = field(default_factory=Transition)
        start_state: State = field(default_factory=State)
        goal_state: State = field(default_factory=State)

    @dataclass
    class TransitionEvent(IdlStruct, typename="lifecycle_msgs::msg::dds_::TransitionEvent_"):
        timestamp: uint64 = 0
        transition: Transition = field(default_factory=Transition)
        start_state: State = field(default_factory=State)
        goal_state: State = field(default_factory=State)

    # Requests and replies: rmw_cyclonedds_cpp's header, then the message.
    @dataclass
    class ChangeStateRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::ChangeState_Request_"):
        client: uint64 = 0
        seq: int64 = 0
        transition: Transition = field(default_factory=Transition)

    @dataclass
    class ChangeStateResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::ChangeState_Response_"):
        client: uint64 = 0
        seq: int64 = 0
        success: bool = False

    @dataclass
    class GetStateRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetState_Request_"):
        client: uint64 = 0
        seq: int64 = 0
        structure_needs_at_least_one_member: uint8 = 0

    @dataclass
    class GetStateResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetState_Response_"):
        client: uint64 = 0
        seq: int64 = 0
        current_state: State = field(default_factory=State)

    @dataclass
    class GetTransitionsRequest(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetAvailableTransitions_Request_"):
        client: uint64 = 0
        seq: int64 = 0
        structure_needs_at_least_one_member: uint8 = 0

    @dataclass
    class GetTransitionsResponse(IdlStruct, typename="lifecycle_msgs::srv::dds_::GetAvailableTransitions_Response_"):
        client: uint64 = 0
        seq: int64 = 0
        available_transitions: sequence[TransitionDescription] = field(default_factory=list)


def log(text: str) -> None:
    print(f"lifecycle_client: {text}", file=sys.stderr, flush=True)


class Service:
    """A client of one service of the node."""

    def __init__(self, dp, node: str, name: str, request, response):
        q = cp.qos(True, depth=10)
        base = node.strip("/")
        self.name = name
        self.request_type = request
        self.w = DataWriter(dp, Topic(dp, f"rq/{base}/{name}Request", request), q)
        self.r = DataReader(dp, Topic(dp, f"rr/{base}/{name}Reply", response), q)
        self.client = random.getrandbits(63)
        self.seq = 0

    def ready(self) -> bool:
        return bool(self.w.get_matched_subscriptions()) and bool(self.r.get_matched_publications())

    def call(self, robot, limit_s: float = 5.0, **fields):
        self.seq += 1
        self.w.write(self.request_type(client=self.client, seq=self.seq, **fields))
        until = time.monotonic() + limit_s
        while time.monotonic() < until:
            for reply in cp.take_valid(self.r):
                if reply.client == self.client and reply.seq == self.seq:
                    return reply
            robot.poll()
            time.sleep(0.005)
        raise TimeoutError(f"{self.name}: no reply within {limit_s} s")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    parser.add_argument("--node", default="/hexnav")
    args = parser.parse_args()
    if cp.MISSING is not None:
        print(f"missing package: {cp.MISSING} (pip install cyclonedds==11.0.1)", file=sys.stderr)
        return 3
    try:
        print(json.dumps(run(args), sort_keys=True), flush=True)
    except Exception as error:  # noqa: BLE001 - any failure is a failed run
        log(f"failed: {type(error).__name__}: {error}")
        return 1
    return 0


def run(args) -> dict:
    robot = fp.Peer(argparse.Namespace(domain=args.domain, seed=1, fault="none"))
    robot.t0 = time.monotonic()
    # Latched, once, before configure: the configured Navigator must have it.
    robot.tf_static_w.write(fp.lidar_tf(fp.stamp_of(time.time_ns()), cp.LIDAR_Z_M, True))
    dp = robot.dp
    change = Service(dp, args.node, "change_state", ChangeStateRequest, ChangeStateResponse)
    get_state = Service(dp, args.node, "get_state", GetStateRequest, GetStateResponse)
    transitions = Service(dp, args.node, "get_available_transitions", GetTransitionsRequest, GetTransitionsResponse)
    events_r = DataReader(dp, Topic(dp, f"rt/{args.node.strip('/')}/transition_event", TransitionEvent), cp.qos(True, depth=50))
    events = []

    def pump(seconds: float, until=None) -> float:
        """The robot's inputs (goal A every second) for `seconds`, or until
        `until()`; the time it took."""
        start = time.monotonic()
        last_goal = -1e9
        while time.monotonic() - start < seconds:
            if time.monotonic() - last_goal >= 1.0:
                robot.send_goal(*fp.GOAL_A)
                last_goal = time.monotonic()
            robot.tick()
            robot.poll()
            for e in cp.take_valid(events_r):
                events.append({"t": round(robot.rel(), 4), "transition": [e.transition.id, e.transition.label],
                               "from": e.start_state.label, "to": e.goal_state.label})
            if until is not None and until():
                break
            time.sleep(0.05)
        return time.monotonic() - start

    until = time.monotonic() + 15
    while not all(s.ready() for s in (change, get_state, transitions)) and time.monotonic() < until:
        pump(0.1)
    pump(0.5)
    out = {}

    def state():
        return get_state.call(robot).current_state.label

    def ask(label: str, tid: int = 0) -> bool:
        ok = change.call(robot, transition=Transition(id=tid, label=label)).success
        log(f"{label or tid}: {ok}")
        return ok

    def phase(name: str, seconds: float) -> None:
        t = robot.rel()
        pump(seconds)
        got = [e for e in robot.events if e["t"] >= t and e["topic"] in ("path", "gait", "status", "map")]
        out[name] = {"outputs": len(got), "plans": sum(1 for e in got if e["topic"] == "gait" and e["n"] > 0),
                     "stops": sum(1 for e in got if e["topic"] == "gait" and e["n"] == 0)}

    out["state_0"] = state()
    out["transitions_0"] = [d.transition.label for d in transitions.call(robot).available_transitions]
    phase("unconfigured", 1.5)
    out["configure"] = ask("configure", 1)
    out["state_1"] = state()
    phase("inactive", 1.5)
    out["deactivate_from_inactive"] = ask("deactivate")
    out["activate"] = ask("activate")
    out["state_2"] = state()
    t = robot.rel()
    took = pump(5.0, until=lambda: any(e["topic"] == "gait" and e["n"] > 0 and e["t"] >= t for e in robot.events))
    out["plan_after_activate_s"] = round(took, 3)
    t = robot.rel()
    out["deactivate"] = ask("deactivate")
    phase("deactivated", 1.5)
    # A plan may have crossed the request: count from the first stop on.
    gaits = [e for e in robot.events if e["topic"] == "gait" and e["t"] >= t]
    first_stop = next((i for i, e in enumerate(gaits) if e["n"] == 0), None)
    out["stop_on_deactivate"] = first_stop is not None
    out["plans_after_deactivate"] = 0 if first_stop is None else sum(1 for e in gaits[first_stop:] if e["n"] > 0)
    out["state_3"] = state()
    out["cleanup"] = ask("cleanup")
    out["state_4"] = state()
    out["shutdown"] = ask("shutdown")
    pump(0.5)
    out["events"] = events
    return out


if __name__ == "__main__":
    sys.exit(main())
