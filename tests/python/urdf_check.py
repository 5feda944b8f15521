"""Loads a URDF with yourdfpy (an independent parser) and prints what it
found, as JSON: the links, the joints with their types, axes and limits,
and the foot positions forward kinematics gives at the given joint angles.

usage: urdf_check.py ROBOT.urdf '{"fl_coxa_joint": 0.1, ...}'
"""

import json
import sys

import yourdfpy


def main() -> None:
    robot = yourdfpy.URDF.load(sys.argv[1], build_scene_graph=True, load_meshes=False)
    angles = json.loads(sys.argv[2]) if len(sys.argv) > 2 else {}
    robot.update_cfg(angles)
    joints = {}
    for name, j in robot.joint_map.items():
        joints[name] = {
            "type": j.type,
            "parent": j.parent,
            "child": j.child,
            "axis": [float(v) for v in j.axis] if j.axis is not None else None,
            "limit": [float(j.limit.lower), float(j.limit.upper)] if j.limit is not None else None,
        }
    feet = {}
    for link in robot.link_map:
        if link.endswith("_foot_link"):
            t = robot.get_transform(link, "base_link")
            feet[link] = [float(t[0, 3]), float(t[1, 3]), float(t[2, 3])]
    print(json.dumps({"links": sorted(robot.link_map), "joints": joints, "feet": feet}))


if __name__ == "__main__":
    main()
