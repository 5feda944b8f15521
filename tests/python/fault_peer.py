#!/usr/bin/env python3
"""A robot stack on Eclipse Cyclone DDS that injects one fault into hexnav run.

Usage: fault_peer.py --fault NAME [--domain N] [--seed S]

The same robot as ``cyclone_peer.py`` (standing at the origin, flat ground,
``base_link -> lidar`` 0.3 m up, odometry and clouds at 10 Hz, goal A at
(2, 0) in ``odom``) until hexnav answers with a plan; then the fault, for a
few seconds, while every Path, GaitPlan, NavigatorStatus and GridMap the node
publishes is recorded with its time. Faults:

- ``drop``: 30% of clouds and 30% of odometry messages are not sent.
- ``delay``: every cloud and odometry message goes out 150-250 ms after its
  stamp (uniform jitter).
- ``reorder-dup``: every cloud is sent twice, and each pair of ticks goes
  out in reverse order (odometry and clouds older than ones already sent).
- ``odom-jump``: odometry jumps 5 m east at 0.5 s and resets to the origin
  at 4 s (as robot_localization's set_pose does).
- ``tf``: no transform at all for 3 s (this fault starts at once, not after
  a plan), clouds from a lidar 0.5 m up; then ``base_link -> lidar`` on
  ``/tf`` at 0.5 m; at 6 s the clouds pause, at 6.1 s the transform
  changes to 0.3 m, and at 6.4 s the clouds come back to match, over
  10 x 10 m of ground instead of 6 x 6 (most of the map is then seen only
  through the new transform).
- ``clock``: stamps and ``/clock`` (rosgraph_msgs/Clock) in simulated time;
  at 0.5 s the clock jumps back 10 s (a bag played in a loop).
- ``burst``: for 3 s clouds (and odometry) at 100 Hz.
- ``huge-cloud``: one cloud of 2,000,000 points (x, y, z as int8: 6 MB),
  from a second participant about 1 s in.
- ``goal-flood``: goals at 100 Hz for 2 s along y = -2, the last at B.
- ``bad-goal-frame``: a goal at B in frame ``map``, which has no transform.
- ``bad-poses``: odometry with NaN, then at x = -1e300; goals with NaN and at
  x = 1e300.

Goal B is (0, 2). Except for ``tf``, ``odom-jump``, ``goal-flood`` and
``bad-goal-frame``, goal B is sent at 1.5 s (re-sent every second) so a
replan under the fault is seen. Prints one JSON line:

  {"fault": name, "plan_s": t, "events": [{"t": s, "topic": "path", ...}],
   "sent": [{"t": s, "what": "..."}], "unix_ns": fault start}

with ``t`` in seconds from the fault's start. Exit status: 0 done; 1 no
first plan within 20 s or a DDS failure; 2 bad usage; 3 no cyclonedds.
Configure Cyclone for loopback with CYCLONEDDS_URI.
"""

import argparse
import json
import math
import os
import random
import sys
import time
from dataclasses import dataclass, field

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import cyclone_peer as cp  # noqa: E402

if cp.MISSING is None:
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.idl import IdlStruct
    from cyclonedds.idl.types import float32, float64, sequence, uint16, uint32
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    @dataclass
    class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
        clock: cp.Time = field(default_factory=cp.Time)

    @dataclass
    class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
        label: str = ""
        size: uint32 = 0
        stride: uint32 = 0

    @dataclass
    class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
        dim: sequence[MultiArrayDimension] = field(default_factory=list)
        data_offset: uint32 = 0

    @dataclass
    class Float32MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float32MultiArray_"):
        layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
        data: sequence[float32] = field(default_factory=list)

    @dataclass
    class GridMapInfo(IdlStruct, typename="grid_map_msgs::msg::dds_::GridMapInfo_"):
        resolution: float64 = 0.0
        length_x: float64 = 0.0
        length_y: float64 = 0.0
        pose: cp.Pose = field(default_factory=cp.Pose)

    @dataclass
    class GridMap(IdlStruct, typename="grid_map_msgs::msg::dds_::GridMap_"):
        header: cp.Header = field(default_factory=cp.Header)
        info: GridMapInfo = field(default_factory=GridMapInfo)
        layers: sequence[str] = field(default_factory=list)
        basic_layers: sequence[str] = field(default_factory=list)
        data: sequence[Float32MultiArray] = field(default_factory=list)
        outer_start_index: uint16 = 0
        inner_start_index: uint16 = 0


GOAL_A = (2.0, 0.0)
GOAL_B = (0.0, 2.0)
DURATION_S = {"tf": 9.0, "odom-jump": 7.5, "clock": 6.0, "goal-flood": 5.0}
FIRST_PLAN_TIMEOUT_S = 20.0


def log(text: str) -> None:
    print(f"fault_peer: {text}", file=sys.stderr, flush=True)


def stamp_of(ns: int) -> "cp.Time":
    return cp.Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def ground_cloud(lidar_z: float, half_m: float = 3.0):
    """(points, data): flat ground (z 0) seen from a lidar `lidar_z` above
    the base, out to `half_m` each way."""
    return cp.ground_cloud_data(half_m=half_m, lidar_z=lidar_z)


def cloud_msg(stamp, points: int, data: bytes) -> "cp.PointCloud2":
    fields = [cp.PointField(name=n, offset=4 * i, datatype=cp.FLOAT32, count=1) for i, n in enumerate("xyz")]
    return cp.PointCloud2(
        header=cp.Header(stamp=stamp, frame_id="lidar"),
        height=1,
        width=points,
        fields=fields,
        is_bigendian=False,
        point_step=16,
        row_step=16 * points,
        data=data,
        is_dense=True,
    )


def odom_msg(stamp, x: float = 0.0, y: float = 0.0) -> "cp.Odometry":
    return cp.Odometry(
        header=cp.Header(stamp=stamp, frame_id="odom"),
        child_frame_id="base_link",
        pose=cp.PoseWithCovariance(pose=cp.Pose(position=cp.Point(x=x, y=y, z=cp.BASE_Z_M))),
    )


def goal_msg(stamp, x: float, y: float, frame: str = "odom") -> "cp.PoseStamped":
    return cp.PoseStamped(
        header=cp.Header(stamp=stamp, frame_id=frame),
        pose=cp.Pose(position=cp.Point(x=x, y=y)),
    )


def lidar_tf(stamp, z: float, static: bool) -> "cp.TFMessage":
    return cp.TFMessage(
        transforms=[
            cp.TransformStamped(
                header=cp.Header(stamp=stamp, frame_id="base_link"),
                child_frame_id="lidar",
                transform=cp.Transform(translation=cp.Vector3(z=z)),
            )
        ]
    )


def send_huge_cloud(domain: int, sim_offset_ns: int) -> None:
    """One cloud of 2,000,000 points from a participant of its own, in the
    most compact layout PointCloud2 has (x, y, z as int8, 3 bytes a point:
    6 MB). At float32's 16 bytes a point it is 32 MB, which best-effort UDP
    here does not deliver in one piece (net.core.rmem_max 4 MiB)."""
    dp = DomainParticipant(domain)
    w = DataWriter(dp, Topic(dp, "rt/points", cp.PointCloud2), cp.qos(False, depth=1))
    points = 2_000_000
    fields = [cp.PointField(name=n, offset=i, datatype=1, count=1) for i, n in enumerate("xyz")]  # INT8
    cloud = cp.PointCloud2(
        header=cp.Header(stamp=stamp_of(0), frame_id="lidar"),
        height=1,
        width=points,
        fields=fields,
        is_bigendian=False,
        point_step=3,
        row_step=3 * points,
        data=bytes([1, 1, 0xFF]) * points,  # (1, 1, -1) m from the lidar
        is_dense=True,
    )
    until = time.monotonic() + 10
    while not w.get_matched_subscriptions() and time.monotonic() < until:
        time.sleep(0.05)
    time.sleep(0.5)
    cloud.header.stamp = stamp_of(time.time_ns() - sim_offset_ns)
    w.write(cloud)
    log(f"huge cloud written: {points} points, {len(cloud.data) / 1e6:.0f} MB")
    time.sleep(2.0)


def median(values):
    v = sorted(x for x in values if math.isfinite(x))
    return None if not v else v[len(v) // 2]


class Peer:
    def __init__(self, args):
        self.args = args
        self.rng = random.Random(args.seed)
        dp = DomainParticipant(args.domain)
        self.dp = dp

        def topic(name, kind):
            return Topic(dp, f"rt/{name}", kind)

        q = cp.qos
        self.tf_static_w = DataWriter(dp, topic("tf_static", cp.TFMessage), q(True, True, 100))
        self.tf_w = DataWriter(dp, topic("tf", cp.TFMessage), q(False, depth=100))
        self.odom_w = DataWriter(dp, topic("odom", cp.Odometry), q(False, depth=10))
        self.points_w = DataWriter(dp, topic("points", cp.PointCloud2), q(False, depth=5))
        self.goal_w = DataWriter(dp, topic("goal_pose", cp.PoseStamped), q(True, depth=300))
        self.clock_w = DataWriter(dp, topic("clock", Clock), q(False, depth=1))
        self.path_r = DataReader(dp, topic("hexnav/path", cp.Path), q(True, True, 32))
        self.gait_r = DataReader(dp, topic("hexnav/gait_plan", cp.GaitPlan), q(True, True, 32))
        self.status_r = DataReader(dp, topic("hexnav/status", cp.NavigatorStatus), q(True, depth=100))
        self.map_r = DataReader(dp, topic("hexnav/height_map", GridMap), q(True, True, 4))
        self.events = []
        self.sent = []
        self.t0 = None  # monotonic fault start
        self.pending = []  # (due monotonic, writer, message)
        self.lidar_z = cp.LIDAR_Z_M
        self.clouds = {}
        self.sim_offset_ns = 0  # sim time = wall - offset (clock fault)
        self.paused = False  # no clouds (tf fault)
        self.half_m = 3.0  # the ground seen: a square this far each way

    # -- time and sending ------------------------------------------------

    def rel(self) -> float:
        return 0.0 if self.t0 is None else time.monotonic() - self.t0

    def stamp_ns(self) -> int:
        return time.time_ns() - self.sim_offset_ns

    def note(self, what: str) -> None:
        self.sent.append({"t": round(self.rel(), 4), "what": what})
        log(f"{self.rel():.2f} s: {what}")

    def cloud_data(self):
        key = (self.lidar_z, self.half_m)
        if key not in self.clouds:
            self.clouds[key] = ground_cloud(self.lidar_z, half_m=self.half_m)
        return self.clouds[key]

    def later(self, delay_s: float, writer, msg) -> None:
        self.pending.append((time.monotonic() + delay_s, writer, msg))

    def flush(self) -> None:
        now = time.monotonic()
        due = sorted((p for p in self.pending if p[0] <= now), key=lambda p: p[0])
        self.pending = [p for p in self.pending if p[0] > now]
        for _, writer, msg in due:
            writer.write(msg)

    # -- reading ---------------------------------------------------------

    def poll(self) -> None:
        t = round(self.rel(), 4)
        for s in cp.take_valid(self.path_r):
            e = {"t": t, "topic": "path", "n": len(s.poses)}
            if s.poses:
                e["first"] = cp.xy(s.poses[0].pose)
                e["last"] = cp.xy(s.poses[-1].pose)
            self.events.append(e)
        for s in cp.take_valid(self.gait_r):
            self.events.append({"t": t, "topic": "gait", "n": len(s.commands)})
        for s in cp.take_valid(self.status_r):
            name = cp.STATES[s.state] if s.state < len(cp.STATES) else str(s.state)
            self.events.append({"t": t, "topic": "status", "state": name, "reason": s.reason})
        for s in cp.take_valid(self.map_r):
            if s.data and s.layers and s.layers[0] == "elevation":
                self.events.append({"t": t, "topic": "map", "median": median(s.data[0].data)})

    def has_plan(self) -> bool:
        return any(e["topic"] == "path" and e["n"] > 0 for e in self.events)

    # -- one 100 ms tick of the robot -------------------------------------

    def tick(self, odom_x: float = 0.0) -> None:
        """Odometry and a cloud stamped now, shaped by the fault."""
        stamp = stamp_of(self.stamp_ns())
        odom = odom_msg(stamp, x=odom_x)
        points, data = self.cloud_data()
        cloud = cloud_msg(stamp, points, data)
        fault = self.args.fault if self.t0 is not None else None
        if self.args.fault == "clock":
            self.clock_w.write(Clock(clock=stamp))
        if fault == "drop":
            if self.rng.random() >= 0.3:
                self.odom_w.write(odom)
            if self.rng.random() >= 0.3:
                self.points_w.write(cloud)
        elif fault == "delay":
            self.later(self.rng.uniform(0.15, 0.25), self.odom_w, odom)
            self.later(self.rng.uniform(0.15, 0.25), self.points_w, cloud)
        elif fault == "reorder-dup":
            # Held one tick, then sent after the next one: each pair reversed.
            self.held = getattr(self, "held", [])
            self.held.append((odom, cloud))
            if len(self.held) == 2:
                for o, c in reversed(self.held):
                    self.odom_w.write(o)
                    self.points_w.write(c)
                    self.points_w.write(c)
                self.held = []
        else:
            self.odom_w.write(odom)
            if not self.paused:
                self.points_w.write(cloud)

    # -- the run -----------------------------------------------------------

    def wait_for_reader(self, writer, limit_s: float = 10.0) -> None:
        until = time.monotonic() + limit_s
        while not writer.get_matched_subscriptions() and time.monotonic() < until:
            self.tick()
            time.sleep(0.1)
        time.sleep(0.3)  # Cyclone may drop a sample written the instant it matched

    def send_goal(self, x: float, y: float, frame: str = "odom") -> None:
        self.goal_w.write(goal_msg(stamp_of(self.stamp_ns()), x, y, frame))

    def first_plan(self) -> float:
        """Goal A until a plan comes back; its time [s]."""
        start = time.monotonic()
        self.wait_for_reader(self.goal_w)
        last_goal = -math.inf
        while time.monotonic() - start < FIRST_PLAN_TIMEOUT_S:
            if time.monotonic() - last_goal >= 1.0:
                self.send_goal(*GOAL_A)
                last_goal = time.monotonic()
            self.tick()
            self.poll()
            if self.has_plan():
                return time.monotonic() - start
            time.sleep(0.1)
        raise TimeoutError(f"no plan within {FIRST_PLAN_TIMEOUT_S} s: {self.events[-5:]}")

    def run(self) -> dict:
        a = self.args
        if a.fault == "clock":
            self.sim_offset_ns = time.time_ns() - 100 * 1_000_000_000  # sim time starts near 100 s
        if a.fault == "tf":
            self.lidar_z = 0.5
            self.wait_for_reader(self.goal_w)
            plan_s = None
        else:
            self.tf_static_w.write(lidar_tf(stamp_of(self.stamp_ns()), cp.LIDAR_Z_M, True))
            plan_s = self.first_plan()
            self.events = []
        self.t0 = time.monotonic()
        unix_ns = time.time_ns()
        self.note(f"fault {a.fault} begins")
        duration = DURATION_S.get(a.fault, 5.0)
        steps = getattr(self, "steps_" + a.fault.replace("-", "_"))()
        next_tick = self.t0
        goal_b_from = None if a.fault in ("tf", "odom-jump", "goal-flood", "bad-goal-frame") else 1.5
        last_b = -math.inf
        while self.rel() < duration:
            now = self.rel()
            for at, action in list(steps):
                if now >= at:
                    action()
                    steps.remove((at, action))
            if goal_b_from is not None and now >= goal_b_from and now - last_b >= 1.0:
                self.send_goal(*GOAL_B)
                last_b = now
                self.note("goal B")
            if time.monotonic() >= next_tick:
                self.tick(odom_x=self.odom_x(now))
                next_tick += self.period(now)
            self.flush()
            self.poll()
            time.sleep(0.002)
        return {"fault": a.fault, "plan_s": plan_s, "unix_ns": unix_ns, "events": self.events, "sent": self.sent}

    # -- the faults' schedules: [(time from the fault's start, action)] -----

    def odom_x(self, now: float) -> float:
        if self.args.fault == "odom-jump" and 0.5 <= now < 4.0:
            return 5.0
        return 0.0

    def period(self, now: float) -> float:
        return 0.01 if self.args.fault == "burst" and now < 3.0 else 0.1

    def steps_drop(self):
        return []

    def steps_delay(self):
        return []

    def steps_reorder_dup(self):
        return []

    def steps_odom_jump(self):
        return [(0.5, lambda: self.note("odometry jumps 5 m east")), (4.0, lambda: self.note("odometry reset to the origin"))]

    def steps_tf(self):
        def tf(z):
            def go():
                self.tf_z = z
                self.note(f"/tf base_link -> lidar at {z} m")
            return go

        def clouds(z):
            def go():
                self.lidar_z = z
                self.half_m = 5.0
                self.paused = False
                self.note(f"clouds from a lidar {z} m up, 10 x 10 m of ground")
            return go

        def pause():
            self.paused = True
            self.note("clouds pause (the lidar is remounted)")

        def publish():
            if self.tf_z is not None:
                self.tf_w.write(lidar_tf(stamp_of(self.stamp_ns()), self.tf_z, False))

        self.tf_z = None
        # The lidar is remounted: no clouds while the transform changes,
        # so that no cloud meets the transform of the other mounting.
        steps = [(3.0, tf(0.5)), (6.0, pause), (6.1, tf(0.3)), (6.4, clouds(0.3))]
        steps += [(i / 10 + 0.05, publish) for i in range(30, 90)]  # /tf at 10 Hz
        steps += [(0.0, lambda: self.send_goal(*GOAL_A)), (1.0, lambda: self.send_goal(*GOAL_A))]
        return steps

    def steps_clock(self):
        def back():
            self.sim_offset_ns += 10 * 1_000_000_000
            self.note("the clock jumps back 10 s")
        return [(0.5, back)]

    def steps_burst(self):
        return [(0.0, lambda: self.note("clouds and odometry at 100 Hz")), (3.0, lambda: self.note("burst ends"))]

    def steps_huge_cloud(self):
        # Sent by a second process (its own participant): writing 32 MB
        # takes Python over a second, and the robot's odometry must not
        # pause meanwhile.
        import multiprocessing

        def start():
            self.huge = multiprocessing.get_context("spawn").Process(
                target=send_huge_cloud, args=(self.args.domain, self.sim_offset_ns))
            self.huge.start()
            self.note("a second participant sends one cloud of 2000000 points (6 MB)")
        return [(0.0, start)]

    def steps_goal_flood(self):
        steps = []
        n = 200
        for i in range(n):
            # Along y = -2 from x = 2 to x = -2, every one 4 m or more from
            # B; the last is B itself.
            x, y = (2 - 4 * i / (n - 2), -2.0) if i < n - 1 else GOAL_B
            steps.append((0.5 + i * 0.01, lambda x=x, y=y: self.send_goal(x, y)))
        steps.append((0.5, lambda: self.note(f"{n} goals at 100 Hz, the last at B")))
        steps.append((0.5 + n * 0.01, lambda: self.note("flood ends")))
        return steps

    def steps_bad_goal_frame(self):
        def bad():
            self.send_goal(*GOAL_B, frame="map")
            self.note("goal B in frame map")
        return [(0.5, bad)]

    def steps_bad_poses(self):
        def odom(x):
            def go():
                self.odom_w.write(odom_msg(stamp_of(self.stamp_ns()), x=x))
                self.note(f"odometry at x = {x}")
            return go

        def goal(x):
            def go():
                self.send_goal(x, 0.0)
                self.note(f"goal at x = {x}")
            return go
        return [(0.3, odom(math.nan)), (0.6, odom(-1e300)), (0.9, goal(math.nan)), (1.2, goal(1e300))]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--domain", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0") or 0))
    parser.add_argument("--fault", required=True, choices=[
        "drop", "delay", "reorder-dup", "odom-jump", "tf", "clock", "burst", "huge-cloud",
        "goal-flood", "bad-goal-frame", "bad-poses"])
    parser.add_argument("--seed", type=int, default=1)
    try:
        args = parser.parse_args()
    except SystemExit as e:
        return 2 if e.code else 0
    if cp.MISSING is not None:
        print(f"missing package: {cp.MISSING} (pip install cyclonedds==11.0.1)", file=sys.stderr)
        return 3
    try:
        out = Peer(args).run()
    except Exception as error:  # noqa: BLE001 - any DDS failure is a failed run
        log(f"failed: {type(error).__name__}: {error}")
        return 1
    print(json.dumps(out, sort_keys=True), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
