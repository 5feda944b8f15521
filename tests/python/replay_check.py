#!/usr/bin/env python3
"""Decode a bag written by `hexnav replay` with two independent readers and
print, per reader, what the last messages of hexnav's topics say, as JSON.

Usage: replay_check.py BAG

For each reader (rosbags AnyReader; mcap + mcap-ros2-support), every message
of every topic is decoded; the output holds per-topic counts and, from the
last message of each hexnav topic: /hexnav/gait_plan (per command: direction,
gait, cycles; number of poses), /hexnav/path (number of poses, last x, y),
/hexnav/height_map (layers, length of each data array, resolution),
/hexnav/status (state, path_cells, cycles_to_goal).
"""

import json
import sys
import traceback
from collections import Counter
from pathlib import Path


def summarise(topic, msg, out):
    if topic == "/hexnav/gait_plan":
        out[topic] = {
            "commands": [[c.direction, c.gait, c.cycles] for c in msg.commands],
            "poses": len(msg.poses),
        }
    elif topic == "/hexnav/path":
        last = msg.poses[-1].pose.position if msg.poses else None
        out[topic] = {
            "poses": len(msg.poses),
            "last": [round(last.x, 6), round(last.y, 6)] if last else None,
        }
    elif topic == "/hexnav/height_map":
        out[topic] = {
            "layers": list(msg.layers),
            "lengths": [len(d.data) for d in msg.data],
            "resolution": msg.info.resolution,
        }
    elif topic == "/hexnav/status":
        out[topic] = {
            "state": msg.state,
            "path_cells": msg.path_cells,
            "cycles_to_goal": msg.cycles_to_goal,
        }


def with_rosbags(path):
    from rosbags.highlevel import AnyReader

    counts, last = Counter(), {}
    with AnyReader([path]) as reader:
        for connection, _t, raw in reader.messages():
            msg = reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] += 1
            summarise(connection.topic, msg, last)
    return {"counts": dict(counts), "last": last}


def with_mcap(path):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    counts, last = Counter(), {}
    for file in files:
        with file.open("rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _s, channel, _m, msg in reader.iter_decoded_messages(log_time_order=True):
                counts[channel.topic] += 1
                summarise(channel.topic, msg, last)
    return {"counts": dict(counts), "last": last}


def main():
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    path = Path(sys.argv[1])
    try:
        result = {"rosbags": with_rosbags(path), "mcap": with_mcap(path)}
    except ImportError as error:
        print(f"missing package: {error.name}", file=sys.stderr)
        return 3
    except Exception:  # noqa: BLE001 - report any reader failure
        traceback.print_exc()
        return 1
    print(json.dumps(result, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
