"""Fixed URDF joints folded away: a link welded to its parent becomes part of the parent.

Robots often weld frames to a body with ``fixed`` joints (a foot, a sensor, a cover). A
rigid body is a rigid body: the welded link's mass joins its parent's (masses add, centres
of mass average, inertias move to the common centre by the parallel-axis theorem), joints
below it hang from the parent, and points named on it are re-expressed in the parent's
frame. After :func:`fold_fixed_joints` every joint of the robot moves.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # imported where used, at run time
    import yourdfpy


def fold_fixed_joints(robot: yourdfpy.Robot
                      ) -> tuple[yourdfpy.Robot, dict[str, tuple[str, np.ndarray]]]:
    """The robot without fixed joints, and ``link → (body it is welded into, 4×4 pose)``.

    The pose maps the welded link's coordinates into the body's frame; a link that is its
    own body maps to itself with the identity.
    """
    fixed = {j.child: j for j in robot.joints if j.type == "fixed"}

    def body(name: str, depth: int = 0) -> tuple[str, np.ndarray]:
        if name not in fixed or depth > len(fixed):
            return name, np.eye(4)
        parent, pose = body(fixed[name].parent, depth + 1)
        return parent, pose @ fixed[name].origin

    alias = {link.name: body(link.name) for link in robot.links}
    if not fixed:
        return robot, alias
    links = [_merged(link, robot.links, alias) for link in robot.links
             if alias[link.name][0] == link.name]
    joints = []
    for joint in robot.joints:
        if joint.type == "fixed":
            continue
        parent, pose = alias[joint.parent]
        joints.append(dataclasses.replace(joint, parent=parent, origin=pose @ joint.origin))
    return dataclasses.replace(robot, links=links, joints=joints), alias


def _merged(link, links, alias):
    """``link`` with the inertials of every link welded into it."""
    import yourdfpy

    welded = [o for o in links if o.name != link.name and alias[o.name][0] == link.name]
    if not welded:
        return link
    parts = []
    for other in [link, *welded]:
        if other.inertial is not None and other.inertial.mass:
            frame = alias[other.name][1] @ other.inertial.origin
            rot = frame[:3, :3]
            inertia = np.zeros((3, 3)) if other.inertial.inertia is None else np.asarray(
                other.inertial.inertia, dtype=float)
            parts.append((float(other.inertial.mass), frame[:3, 3], rot @ inertia @ rot.T))
    if not parts:
        return dataclasses.replace(link, inertial=None)
    mass = sum(m for m, _, _ in parts)
    com = sum(m * c for m, c, _ in parts) / mass
    total = np.zeros((3, 3))
    for m, c, inertia in parts:
        d = c - com
        total += inertia + m * (d @ d * np.eye(3) - np.outer(d, d))
    origin = np.eye(4)
    origin[:3, 3] = com
    return dataclasses.replace(link, inertial=yourdfpy.Inertial(origin=origin, mass=mass,
                                                                inertia=total))
