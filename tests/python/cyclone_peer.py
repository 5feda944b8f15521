#!/usr/bin/env python3
"""A robot stack on Eclipse Cyclone DDS (Python ``cyclonedds``) for hexnav run.

Usage: cyclone_peer.py [--domain N] [--timeout S] [--goal X Y] [--until-stop]

Plays a hexapod standing still on flat ground, as ROS 2 nodes would on the
wire (topics ``rt/<name>``, types ``pkg::msg::dds_::Type_``, plain CDR):

- ``/tf_static`` (reliable, transient local): base_link -> lidar, 0.3 m up
  (the node's default mounting, so a lost transform changes nothing);
- at 10 Hz, ``/odom`` (best effort): frame odom, child base_link, at the
  origin with the base 0.15 m above the ground (base z 0.15, ground z 0),
  identity orientation;
- at 10 Hz, ``/points`` (best effort): a flat ground grid in the lidar frame
  (x, y, z float32 at offsets 0, 4, 8, point_step 16), 6 x 6 m at 0.1 m
  spacing around the robot at z = -0.45 (ground z 0), stamped now;
- ``/goal_pose`` (reliable): frame odom at (X, Y), default (2, 0),
  re-sent every second, since Cyclone may drop a sample written the moment a
  reader matches.

It reads ``/hexnav/path`` and ``/hexnav/gait_plan`` (reliable, transient
local, depth 1) and ``/hexnav/status`` (reliable). Once it holds a non-empty
Path and a non-empty GaitPlan it prints one JSON line on stdout and exits 0:

  {"path": {"frame_id": "odom", "poses": n, "last": [x, y]},
   "gait_plan": {"frame_id": "odom", "commands": [{"direction": d, "gait": g,
   "cycles": c, ...}, ...], "poses": n, "last": [x, y]},
   "status": {"state": s, "reason": "..."} or null, "elapsed_s": t}

With --until-stop it goes on after that plan, polling every 2 ms, until an
empty GaitPlan (a stop) arrives, and adds to the line
``"stop": {"unix_ns": t, "status": {...} or null}``: the wall-clock time
the stop was taken and the status that came with it.

Progress goes to stderr. Exit status: 0 a plan arrived; 1 timeout (no plan
within S seconds, default 20) or a DDS failure; 2 bad usage; 3 the
``cyclonedds`` package is missing (``pip install cyclonedds==11.0.1``).

Configure Cyclone for loopback with CYCLONEDDS_URI (the domain id comes from
--domain, default ROS_DOMAIN_ID, else 0).
"""

import argparse
import json
import math
import os
import struct
import sys
import time
from dataclasses import dataclass, field

try:
    from cyclonedds.core import Policy, Qos
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.idl import IdlStruct
    from cyclonedds.idl.types import array, float32, float64, int32, sequence, uint8, uint32
    from cyclonedds.internal import InvalidSample
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration
except ImportError as error:  # reported by main()
    MISSING = error.name or "cyclonedds"
else:
    MISSING = None

if MISSING is None:
    # ------------------------------------------------------------------
    # ROS 2 message types, field for field in .msg order.

    @dataclass
    class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
        sec: int32 = 0
        nanosec: uint32 = 0

    @dataclass
    class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
        stamp: Time = field(default_factory=Time)
        frame_id: str = ""

    @dataclass
    class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
        x: float64 = 0.0
        y: float64 = 0.0
        z: float64 = 0.0

    @dataclass
    class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
        x: float64 = 0.0
        y: float64 = 0.0
        z: float64 = 0.0
        w: float64 = 1.0

    @dataclass
    class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
        position: Point = field(default_factory=Point)
        orientation: Quaternion = field(default_factory=Quaternion)

    @dataclass
    class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
        header: Header = field(default_factory=Header)
        pose: Pose = field(default_factory=Pose)

    @dataclass
    class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
        pose: Pose = field(default_factory=Pose)
        covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)

    @dataclass
    class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
        x: float64 = 0.0
        y: float64 = 0.0
        z: float64 = 0.0

    @dataclass
    class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
        linear: Vector3 = field(default_factory=Vector3)
        angular: Vector3 = field(default_factory=Vector3)

    @dataclass
    class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
        twist: Twist = field(default_factory=Twist)
        covariance: array[float64, 36] = field(default_factory=lambda: [0.0] * 36)

    @dataclass
    class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
        translation: Vector3 = field(default_factory=Vector3)
        rotation: Quaternion = field(default_factory=Quaternion)

    @dataclass
    class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
        header: Header = field(default_factory=Header)
        child_frame_id: str = ""
        transform: Transform = field(default_factory=Transform)

    @dataclass
    class PointField(IdlStruct, typename="sensor_msgs::msg::dds_::PointField_"):
        name: str = ""
        offset: uint32 = 0
        datatype: uint8 = 0
        count: uint32 = 0

    @dataclass
    class PointCloud2(IdlStruct, typename="sensor_msgs::msg::dds_::PointCloud2_"):
        header: Header = field(default_factory=Header)
        height: uint32 = 0
        width: uint32 = 0
        fields: sequence[PointField] = field(default_factory=list)
        is_bigendian: bool = False
        point_step: uint32 = 0
        row_step: uint32 = 0
        data: sequence[uint8] = field(default_factory=bytes)
        is_dense: bool = False

    @dataclass
    class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
        header: Header = field(default_factory=Header)
        child_frame_id: str = ""
        pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
        twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)

    @dataclass
    class Path(IdlStruct, typename="nav_msgs::msg::dds_::Path_"):
        header: Header = field(default_factory=Header)
        poses: sequence[PoseStamped] = field(default_factory=list)

    @dataclass
    class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
        transforms: sequence[TransformStamped] = field(default_factory=list)

    @dataclass
    class GaitCommand(IdlStruct, typename="hexnav_msgs::msg::dds_::GaitCommand_"):
        direction: uint8 = 0
        gait: uint8 = 0
        direction_in_body_rad: float32 = 0.0
        step_length_m: float32 = 0.0
        step_height_m: float32 = 0.0
        rise_m: float32 = 0.0
        cycles: uint32 = 0
        distance_m: float32 = 0.0

    @dataclass
    class GaitPlan(IdlStruct, typename="hexnav_msgs::msg::dds_::GaitPlan_"):
        header: Header = field(default_factory=Header)
        commands: sequence[GaitCommand] = field(default_factory=list)
        poses: sequence[Pose] = field(default_factory=list)

    @dataclass
    class NavigatorStatus(IdlStruct, typename="hexnav_msgs::msg::dds_::NavigatorStatus_"):
        header: Header = field(default_factory=Header)
        state: uint8 = 0
        reason: str = ""
        planning_time_ms: float32 = 0.0
        iterations: uint32 = 0
        path_cells: uint32 = 0
        distance_to_goal_m: float32 = 0.0
        cycles_to_goal: uint32 = 0
        goal: Point = field(default_factory=Point)


FLOAT32 = 7
STATES = ["IDLE", "PLANNING", "FOLLOWING", "REACHED", "NO_PATH", "STALE_INPUT", "GOAL_CLIPPED", "FAULT"]
BASE_Z_M = 0.15  # base above the ground (params planner.base_height_m)
LIDAR_Z_M = 0.3  # lidar above the base (params lidar.xyz_m)


def log(text: str) -> None:
    print(f"cyclone_peer: {text}", file=sys.stderr, flush=True)


def stamp_now() -> "Time":
    ns = time.time_ns()
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ground_cloud_data(half_m: float = 3.0, spacing_m: float = 0.1, lidar_z: float = LIDAR_Z_M) -> "tuple[int, bytes]":
    """Flat ground in the frame of a lidar `lidar_z` above the base: (points,
    x y z float32 + 4 pad bytes each)."""
    n = int(round(2 * half_m / spacing_m)) + 1
    z = -(BASE_Z_M + lidar_z)
    packer = struct.Struct("<fffxxxx")
    data = bytearray()
    for i in range(n):
        for j in range(n):
            data += packer.pack(-half_m + i * spacing_m, -half_m + j * spacing_m, z)
    return n * n, bytes(data)


def qos(reliable: bool, transient_local: bool = False, depth: int = 10) -> "Qos":
    policies = [
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
        if reliable
        else Policy.Reliability.BestEffort,
        Policy.Durability.TransientLocal if transient_local else Policy.Durability.Volatile,
        Policy.History.KeepLast(depth=depth),
    ]
    return Qos(*policies)


def take_valid(reader) -> list:
    """Samples from `reader`, without the InvalidSample a leaving writer causes."""
    return [s for s in reader.take(N=16) if not isinstance(s, InvalidSample)]


def xy(pose) -> "list[float]":
    return [round(pose.position.x, 4), round(pose.position.y, 4)]


def poll_plans(path_r, gait_r, counts, path, gait, stop_ns):
    """Takes the Path and GaitPlan samples waiting: the newest non-empty
    of each, and the time of the first empty GaitPlan after a non-empty one
    (a stop)."""
    for s in take_valid(path_r):
        counts["path"] += 1
        if s.poses:
            path = s
    for s in take_valid(gait_r):
        counts["gait_plan"] += 1
        if s.commands:
            gait = s
        elif gait is not None and stop_ns is None:
            stop_ns = time.time_ns()
    return path, gait, stop_ns


def run(args) -> int:
    dp = DomainParticipant(args.domain)

    def topic(name, kind):
        return Topic(dp, f"rt/{name}", kind)

    tf_static_w = DataWriter(dp, topic("tf_static", TFMessage), qos(True, True, 100))
    odom_w = DataWriter(dp, topic("odom", Odometry), qos(False, depth=10))
    points_w = DataWriter(dp, topic("points", PointCloud2), qos(False, depth=5))
    goal_w = DataWriter(dp, topic("goal_pose", PoseStamped), qos(True, depth=10))
    # Deep enough that a plan and the stop right after it both arrive.
    path_r = DataReader(dp, topic("hexnav/path", Path), qos(True, True, 32))
    gait_r = DataReader(dp, topic("hexnav/gait_plan", GaitPlan), qos(True, True, 32))
    status_r = DataReader(dp, topic("hexnav/status", NavigatorStatus), qos(True, depth=10))

    tf_static_w.write(
        TFMessage(
            transforms=[
                TransformStamped(
                    header=Header(stamp=stamp_now(), frame_id="base_link"),
                    child_frame_id="lidar",
                    transform=Transform(translation=Vector3(z=LIDAR_Z_M)),
                )
            ]
        )
    )
    points, data = ground_cloud_data()
    fields = [PointField(name=n, offset=4 * i, datatype=FLOAT32, count=1) for i, n in enumerate("xyz")]
    log(
        f"domain {args.domain}: {points} ground points per cloud, goal ({args.goal[0]}, {args.goal[1]}); "
        f"waiting for hexnav (timeout {args.timeout} s)"
    )

    start = time.monotonic()
    deadline = start + args.timeout
    goal_matched_at = None
    goals_sent = 0
    last_goal_sent = -math.inf
    path = gait = status = plan = stop_ns = None
    counts = {"path": 0, "gait_plan": 0, "status": 0}
    matched_logged = set()
    period = 0.1
    tick = start
    while True:
        now = time.monotonic()
        if now > deadline:
            break
        # Who has matched (the node's readers and writers).
        for name, matched in (
            ("/goal_pose", goal_w.get_matched_subscriptions),
            ("/points", points_w.get_matched_subscriptions),
            ("/odom", odom_w.get_matched_subscriptions),
            ("/hexnav/path", path_r.get_matched_publications),
            ("/hexnav/gait_plan", gait_r.get_matched_publications),
        ):
            if name not in matched_logged and matched():
                matched_logged.add(name)
                log(f"matched {name} after {now - start:.2f} s")
        stamp = stamp_now()
        odom_w.write(
            Odometry(
                header=Header(stamp=stamp, frame_id="odom"),
                child_frame_id="base_link",
                pose=PoseWithCovariance(pose=Pose(position=Point(z=BASE_Z_M))),
            )
        )
        points_w.write(
            PointCloud2(
                header=Header(stamp=stamp, frame_id="lidar"),
                height=1,
                width=points,
                fields=fields,
                is_bigendian=False,
                point_step=16,
                row_step=16 * points,
                data=data,
                is_dense=True,
            )
        )
        # The goal: first ~0.3 s after the node's reader matched (Cyclone
        # drops a sample written the instant a match appears), then every
        # second until a plan comes back.
        if goal_matched_at is None and goal_w.get_matched_subscriptions():
            goal_matched_at = now
        if goal_matched_at is not None and now - goal_matched_at >= 0.3 and now - last_goal_sent >= 1.0:
            goal_w.write(
                PoseStamped(
                    header=Header(stamp=stamp, frame_id="odom"),
                    pose=Pose(position=Point(x=args.goal[0], y=args.goal[1])),
                )
            )
            goals_sent += 1
            last_goal_sent = now
            log(f"goal sent ({goals_sent}) at {now - start:.2f} s")

        path, gait, stop_ns = poll_plans(path_r, gait_r, counts, path, gait, stop_ns)
        for s in take_valid(status_r):
            counts["status"] += 1
            if status is None or (s.state, s.reason) != (status.state, status.reason):
                name = STATES[s.state] if s.state < len(STATES) else str(s.state)
                log(f"status {name}: {s.reason!r}")
            status = s

        if path is not None and gait is not None and plan is None:
            plan = {
                "elapsed_s": round(time.monotonic() - start, 3),
                "goals_sent": goals_sent,
                "received": counts,
                "path": {
                    "frame_id": path.header.frame_id,
                    "poses": len(path.poses),
                    "first": xy(path.poses[0].pose),
                    "last": xy(path.poses[-1].pose),
                },
                "gait_plan": {
                    "frame_id": gait.header.frame_id,
                    "commands": [
                        {
                            "direction": c.direction,
                            "gait": c.gait,
                            "cycles": c.cycles,
                            "distance_m": round(c.distance_m, 4),
                            "step_length_m": round(c.step_length_m, 4),
                            "direction_in_body_rad": round(c.direction_in_body_rad, 4),
                        }
                        for c in gait.commands
                    ],
                    "poses": len(gait.poses),
                    "last": xy(gait.poses[-1]) if gait.poses else None,
                },
                "status": None
                if status is None
                else {
                    "state": STATES[status.state] if status.state < len(STATES) else status.state,
                    "reason": status.reason,
                    "path_cells": status.path_cells,
                    "cycles_to_goal": status.cycles_to_goal,
                },
            }
            if not args.until_stop:
                print(json.dumps(plan, sort_keys=True), flush=True)
                return 0
            log(f"plan received at {now - start:.2f} s; waiting for a stop")

        tick += period
        # Waiting for a stop: the readers polled every 2 ms, so that its
        # arrival time is taken within 2 ms.
        while args.until_stop and stop_ns is None and time.monotonic() < tick:
            path, gait, stop_ns = poll_plans(path_r, gait_r, counts, path, gait, stop_ns)
            time.sleep(0.002)
        if stop_ns is not None and plan is not None:
            time.sleep(0.05)  # the status published beside it
            for s in take_valid(status_r):
                status = s
            plan["stop"] = {
                "unix_ns": stop_ns,
                "status": None
                if status is None
                else {
                    "state": STATES[status.state] if status.state < len(STATES) else status.state,
                    "reason": status.reason,
                },
            }
            print(json.dumps(plan, sort_keys=True), flush=True)
            return 0
        time.sleep(max(0.0, tick - time.monotonic()))

    missing = [n for n in ("/goal_pose", "/points", "/odom", "/hexnav/path", "/hexnav/gait_plan") if n not in matched_logged]
    last = "none" if status is None else f"{STATES[status.state] if status.state < len(STATES) else status.state} {status.reason!r}"
    log(
        f"timeout: no non-empty Path and GaitPlan within {args.timeout} s "
        f"(received {counts}, goals sent {goals_sent}, never matched {missing or 'nothing'}, "
        f"last status {last}, path poses {len(path.poses) if path else None}, "
        f"gait commands {len(gait.commands) if gait else None})"
    )
    return 1


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    parser.add_argument("--timeout", type=float, default=20.0)
    parser.add_argument("--goal", type=float, nargs=2, default=[2.0, 0.0], metavar=("X", "Y"))
    parser.add_argument("--until-stop", action="store_true")
    try:
        args = parser.parse_args()
    except SystemExit as e:
        return 2 if e.code else 0
    if MISSING is not None:
        print(f"missing package: {MISSING} (pip install cyclonedds==11.0.1)", file=sys.stderr)
        return 3
    try:
        return run(args)
    except Exception as error:  # noqa: BLE001 - any DDS failure is a failed run
        log(f"failed: {type(error).__name__}: {error}")
        return 1


if __name__ == "__main__":
    sys.exit(main())
