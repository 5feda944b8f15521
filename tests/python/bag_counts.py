#!/usr/bin/env python3
"""Decode every message of a rosbag2 MCAP recording with two independent
readers and print the per-topic message counts as JSON.

Usage: bag_counts.py BAG

BAG is a bag folder (metadata.yaml + .mcap files) or a bare .mcap file.

- rosbags: ``rosbags.highlevel.AnyReader``, whose typestore registers the
  types from the message definitions stored in the file;
- mcap: ``mcap.reader.make_reader`` with ``mcap_ros2.decoder.DecoderFactory``.

Output on stdout, one line:
  {"mcap": {"/topic": n, ...}, "rosbags": {"/topic": n, ...}}

Exit status: 0 done; 1 a reader failed (message on stderr); 2 bad usage;
3 a package is missing (``pip install rosbags mcap mcap-ros2-support``).
"""

import json
import sys
import traceback
from collections import Counter
from pathlib import Path


def read_with_rosbags(path: Path) -> dict:
    from rosbags.highlevel import AnyReader

    counts: Counter = Counter()
    with AnyReader([path]) as reader:
        for connection, _timestamp, rawdata in reader.messages():
            reader.deserialize(rawdata, connection.msgtype)
            counts[connection.topic] += 1
    return dict(counts)


def read_with_mcap(path: Path) -> dict:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    files = sorted(path.glob("*.mcap")) if path.is_dir() else [path]
    if not files:
        raise RuntimeError(f"no .mcap files in {path}")
    counts: Counter = Counter()
    for file in files:
        with file.open("rb") as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            for _schema, channel, _message, decoded in reader.iter_decoded_messages():
                if decoded is None:
                    raise RuntimeError(f"{file}: {channel.topic}: not decoded")
                counts[channel.topic] += 1
    return dict(counts)


def main() -> int:
    if len(sys.argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    path = Path(sys.argv[1])
    try:
        import mcap  # noqa: F401
        import mcap_ros2  # noqa: F401
        import rosbags  # noqa: F401
    except ImportError as error:
        print(f"missing package: {error.name}", file=sys.stderr)
        return 3
    try:
        result = {"rosbags": read_with_rosbags(path), "mcap": read_with_mcap(path)}
    except Exception:  # noqa: BLE001 - report any reader failure
        traceback.print_exc()
        return 1
    print(json.dumps(result, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
