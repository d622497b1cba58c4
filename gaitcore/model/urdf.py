"""A :class:`~gaitcore.model.walker.Walker` from a planar URDF, and back.

``load_urdf`` reads a robot whose joints all turn about one horizontal axis ``n`` (URDF's
+z is up, gravity along −z), re-roots its tree at the stance foot and expresses it in the
walker's convention (docs/theory.md §4.1, §4.6):

- the plane's axes are ``ŷ = z`` (up) and ``x̂ = ŷ × n``; positive angles turn about ``n``;
- every non-root coordinate is its URDF joint angle, negated where the re-rooted tree runs
  a joint backwards (child to parent), so the URDF's zero pose is ``q[1:] = 0``; the input
  ``u`` acts on these coordinates (a URDF joint torque ``τ`` on a backwards joint is
  ``−τ``);
- link frames keep the URDF orientation, with the origin moved to the joint towards the
  stance foot; the root's frame starts at the stance foot with its x axis pointing at its
  first joint, so ``q[0]`` is that link's angle from the ground (``π/2`` upright).

Walker data the URDF format has no field for (named points, the stance foot, mirror pairs
for relabelling, armature) come from arguments or from an optional ``<walker>`` element,
which URDF parsers ignore::

    <walker name="rabbit" gravity="9.81" stance_link="left_shin" stance_xyz="0 0 0.4">
      <point name="swing_foot" link="right_shin" xyz="0 0 0.4"/>
      <mirror link="left_shin" image="right_shin"/>   <!-- offset="…" optional -->
      <armature joint="q1_left" value="0.83"/>
    </walker>

``to_urdf`` writes the *pivot* form: a massless ``ground`` link and the stance pivot as a
continuous joint, each link's URDF frame equal to its walker frame, so an independent
rigid-body library built from the text has exactly the walker's coordinates.

The parser is yourdfpy (maintained, pure Python on lxml, reads URDF into plain dataclasses
without needing meshes); the text is first checked by :mod:`gaitcore.model.urdf_xml`.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from gaitcore.model.urdf_fixed import fold_fixed_joints
from gaitcore.model.urdf_xml import read_source, safe_tree, transmissions
from gaitcore.model.walker import Link, Walker

_MOVING = ("revolute", "continuous")
_UP = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class _Plane:
    normal: np.ndarray
    ex: np.ndarray

    def vec(self, v: np.ndarray) -> np.ndarray:
        return np.array([float(v @ self.ex), float(v @ _UP)])

    def angle(self, rot: np.ndarray, where: str) -> float:
        if np.abs(rot @ self.normal - self.normal).max() > 1e-9:
            raise ValueError(f"urdf: {where}: origin rotates out of the walker's plane "
                             f"(only rotations about {self.normal.tolist()} are planar)")
        e = rot @ self.ex
        return math.atan2(float(e @ _UP), float(e @ self.ex))


def _rot(angle: float, v: np.ndarray) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _meta(root) -> dict:
    el = root.find("walker")
    out: dict = {"points": {}, "mirror": [], "armature": {}}
    if el is None:
        return out
    for key in ("name", "gravity", "stance_link", "stance_xyz", "pivot"):
        if el.get(key) is not None:
            out[key] = el.get(key)
    for p in el.findall("point"):
        out["points"][p.get("name")] = (p.get("link"), _xyz(p.get("xyz"), "walker/point"))
    for m in el.findall("mirror"):
        off = m.get("offset")
        out["mirror"].append((m.get("link"), m.get("image"),
                              None if off is None else _number(off, "walker/mirror offset")))
    for a in el.findall("armature"):
        out["armature"][a.get("joint")] = _number(a.get("value"), "walker/armature value")
    if "gravity" in out:
        out["gravity"] = _number(out["gravity"], "walker gravity")
    return out


def _number(text: str | None, where: str) -> float:
    try:
        value = float(text or "")  # a missing attribute (None) fails as "" does
    except (TypeError, ValueError):
        raise ValueError(f"urdf: {where} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"urdf: {where} must be finite, got {text!r}")
    return value


def _xyz(text: str | None, where: str) -> np.ndarray:
    try:
        v = np.array([float(t) for t in (text or "").split()])
    except ValueError:
        raise ValueError(f"urdf: {where}: xyz must be three numbers, got {text!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ValueError(f"urdf: {where}: xyz must be three finite numbers, got {text!r}")
    return v


def load_urdf(source: str | bytes | os.PathLike, *,
              stance_foot: tuple[str, Sequence[float]] | None = None,
              points: Mapping[str, tuple[str, Sequence[float]]] | None = None,
              mirror: Sequence[tuple[str, str]] | None = None,
              rotor_inertia: bool = False, gravity: float | None = None,
              name: str | None = None) -> Walker:
    """Build a walker from a planar URDF (a path, URDF text or bytes).

    Args:
        stance_foot: ``(link name, xyz in that link's frame)`` of the stance foot;
            defaults to the ``<walker>`` element or, for the pivot form, the pivot.
        points: named points ``name → (link name, xyz)``; must include ``swing_foot`` and
            ``hip`` (with the ``<walker>`` element's points as defaults).
        mirror: pairs of links that swap roles at a foot strike (stance ↔ swing side).
        rotor_inertia: add ``reduction² · motor inertia`` from ``<transmission>`` elements
            to the joints' armature (off by default).
        gravity, name: override the ``<walker>`` element's (default 9.81, the robot name).
    Raises:
        ValueError naming the element for anything a planar point-foot walker cannot be:
        prismatic, floating, planar or out-of-plane joints, a missing inertial, a loop,
        links not connected to the stance foot, malformed or unsafe XML. Links welded by
        ``fixed`` joints are folded into their parent body (:mod:`gaitcore.model.urdf_fixed`).
    """
    import yourdfpy  # imported here: it loads trimesh, seconds that only URDF users pay

    root = safe_tree(read_source(source))
    meta = _meta(root)
    try:
        robot = yourdfpy.URDF.load(io.BytesIO(_bytes(root)), build_scene_graph=False,
                                   load_meshes=False, load_collision_meshes=False).robot
    except (ValueError, TypeError, KeyError, AttributeError, IndexError) as exc:
        raise ValueError(f"urdf: malformed element ({exc})") from None
    robot = _normalised(robot)
    _check_parents(robot)
    robot, alias = fold_fixed_joints(robot)
    joints = _check_joints(robot)
    plane = _plane(joints)
    pivot = _pivot(robot, joints, meta, stance_foot)
    if pivot is not None:
        stance_link, foot = pivot.child, np.zeros(3)
    else:
        stance_link, foot = _welded(alias, *_stance(stance_foot, meta), "stance_foot")
    order, via = _tree(robot, joints, stance_link, pivot)
    armature = dict(meta["armature"])
    if rotor_inertia:
        for joint, (ratio, inertia) in transmissions(root).items():
            armature[joint] = armature.get(joint, 0.0) + ratio * ratio * inertia
    frames = _frames(order, via, joints, plane, foot, pivot)
    links = _links(robot, order, via, frames, plane, pivot, armature)
    all_points = {k: v for k, v in meta["points"].items()}
    all_points.update(points or {})
    all_points = {k: _welded(alias, link, xyz, f"points[{k!r}]")
                  for k, (link, xyz) in all_points.items()}
    walker_points = _points(all_points, order, frames, plane)
    mirror_data = _mirror(mirror, meta, order, frames, alias)
    g = gravity if gravity is not None else meta.get("gravity", 9.81)
    return Walker(name or meta.get("name") or robot.name, links, walker_points, gravity=g,
                  mirror=mirror_data[0], mirror_offset=mirror_data[1])


def _bytes(root) -> bytes:
    from lxml import etree

    return etree.tostring(root)


def _normalised(robot):
    """URDF's defaults filled in (identity origins, x axis, zero inertia), every number
    checked finite."""
    import dataclasses

    joints, links = [], []
    for joint in robot.joints:
        origin = np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)
        axis = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, float)
        if not (np.all(np.isfinite(origin)) and np.all(np.isfinite(axis))) or not axis.any():
            raise ValueError(f"urdf: joint {joint.name!r}: origin and axis must be finite "
                             "(and the axis non-zero)")
        joints.append(dataclasses.replace(joint, origin=origin, axis=axis))
    for link in robot.links:
        inertial = link.inertial
        if inertial is not None:
            origin = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, float)
            inertia = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(
                inertial.inertia, dtype=float)
            mass = inertial.mass
            if mass is None or not (np.isfinite(mass) and np.all(np.isfinite(origin))
                                    and np.all(np.isfinite(inertia))):
                raise ValueError(f"urdf: link {link.name!r}: <inertial> needs a finite mass, "
                                 "origin and inertia")
            inertial = dataclasses.replace(inertial, origin=origin, inertia=inertia,
                                           mass=float(mass))
        links.append(dataclasses.replace(link, inertial=inertial))
    return dataclasses.replace(robot, joints=joints, links=links)


def _check_parents(robot) -> None:
    names = {link.name for link in robot.links}
    children: dict[str, str] = {}
    for joint in robot.joints:
        for end in (joint.parent, joint.child):
            if end not in names:
                raise ValueError(f"urdf: joint {joint.name!r} names a link {end!r} that "
                                 "does not exist")
        if joint.child in children:
            raise ValueError(f"urdf: link {joint.child!r} is the child of joints "
                             f"{children[joint.child]!r} and {joint.name!r}: the links form "
                             "a loop")
        children[joint.child] = joint.name


def _check_joints(robot) -> dict:
    for joint in robot.joints:
        if joint.type not in _MOVING:
            raise ValueError(f"urdf: joint {joint.name!r} has type {joint.type!r}; a planar "
                             "walker has revolute, continuous or fixed joints only")
    return {j.name: j for j in robot.joints}


def _welded(alias, link, xyz, where) -> tuple[str, np.ndarray]:
    """A point of a link folded into its body by a fixed joint, in the body's frame."""
    if link not in alias:
        raise ValueError(f"urdf: {where}: no link named {link!r}")
    body, pose = alias[link]
    return body, (pose @ np.append(np.asarray(xyz, dtype=float), 1.0))[:3]


def _plane(joints: dict) -> _Plane:
    if not joints:
        raise ValueError("urdf: a walker needs at least one joint")
    first = next(iter(joints.values()))
    normal = np.asarray(first.axis if first.axis is not None else (1.0, 0.0, 0.0), dtype=float)
    normal = normal / np.linalg.norm(normal)
    if abs(normal @ _UP) > 1e-9:
        raise ValueError(f"urdf: joint {first.name!r}: the axis must be horizontal "
                         "(perpendicular to z, the URDF's up)")
    for joint in joints.values():
        axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), float)
        axis = axis / np.linalg.norm(axis)
        if abs(abs(axis @ normal) - 1.0) > 1e-9:
            raise ValueError(f"urdf: joint {joint.name!r}: axis {axis.tolist()} is not "
                             f"parallel to {normal.tolist()} (an out-of-plane joint)")
    return _Plane(normal, np.cross(_UP, normal))


def _pivot(robot, joints, meta, stance_foot):
    if stance_foot is not None or "stance_link" in meta:
        return None
    if "pivot" in meta:
        if meta["pivot"] not in joints:
            raise ValueError(f"urdf: walker/pivot: no joint named {meta['pivot']!r}")
        return joints[meta["pivot"]]
    child_links = {j.child for j in robot.joints}
    roots = [link for link in robot.links if link.name not in child_links]
    out = [j for j in robot.joints if roots and j.parent == roots[0].name]
    if len(roots) == 1 and roots[0].inertial is None and len(out) == 1:
        return out[0]
    raise ValueError("urdf: stance_foot: name the stance foot (link, xyz), in the arguments or "
                     "a <walker stance_link=… stance_xyz=…> element")


def _stance(stance_foot, meta) -> tuple[str, np.ndarray]:
    if stance_foot is not None:
        link, xyz = stance_foot
        return link, _xyz(" ".join(str(v) for v in xyz), "stance_foot")
    return meta["stance_link"], _xyz(meta.get("stance_xyz", "0 0 0"), "walker/stance_xyz")


def _tree(robot, joints, stance_link, pivot):
    """Links in breadth-first order from the stance link, and the joint to each's parent."""
    names = {link.name for link in robot.links}
    if stance_link not in names:
        raise ValueError(f"urdf: stance_foot: no link named {stance_link!r}")
    adjacent: dict[str, list] = {n: [] for n in names}
    for joint in joints.values():
        if pivot is not None and joint.name == pivot.name:
            continue
        adjacent[joint.parent].append((joint, joint.child, +1))
        adjacent[joint.child].append((joint, joint.parent, -1))
    order, seen = [stance_link], {stance_link}
    via: dict[str, tuple | None] = {stance_link: None}  # link → (joint, parent, sign)
    for link in order:
        for joint, other, direction in adjacent[link]:
            if other not in seen:
                seen.add(other)
                order.append(other)
                via[other] = (joint, link, direction)
    ground = {pivot.parent} if pivot is not None else set()
    missing = sorted(names - seen - ground)
    if missing:
        raise ValueError(f"urdf: link(s) {missing} are not connected to the stance foot")
    return _document_order(order, via, [link.name for link in robot.links]), via


def _document_order(order: list[str], via: dict, document: list[str]) -> list[str]:
    """Parents before children, otherwise in the order the URDF lists its links (so a
    walker written by ``to_urdf`` comes back with its links in their original order)."""
    rank = {name: document.index(name) for name in order}
    out, placed = [order[0]], {order[0]}
    pending = sorted(order[1:], key=rank.__getitem__)
    while pending:
        nxt = next(name for name in pending if via[name][1] in placed)
        pending.remove(nxt)
        out.append(nxt)
        placed.add(nxt)
    return out


def _frames(order, via, joints, plane, foot, pivot) -> dict:
    """Walker frame of each link in its URDF frame: ``(origin (2,), angle β)``, plus the
    joint data ``(position in the parent's walker frame, offset, sign)``."""
    out = {}
    root = order[0]
    if pivot is not None:
        sign = _sign(pivot, plane)
        out[root] = (np.zeros(2), 0.0, np.zeros(2), plane.angle(pivot.origin[:3, :3],
                                                                 f"joint {pivot.name!r}"), sign)
    else:
        foot2 = plane.vec(foot)
        first = next((v for k, v in via.items() if v is not None and v[1] == root), None)
        if first is None:
            raise ValueError(f"urdf: the stance link {root!r} has no joint to another link")
        joint, _, direction = first
        target = plane.vec(joint.origin[:3, 3]) if direction > 0 else np.zeros(2)
        d = target - foot2
        if np.hypot(*d) < 1e-12:
            raise ValueError(f"urdf: stance_foot lies on joint {joint.name!r}")
        out[root] = (foot2, math.atan2(d[1], d[0]), np.zeros(2), 0.0, 1.0)
    for link in order[1:]:
        joint, parent, direction = via[link]
        p_origin, p_beta = out[parent][:2]
        t = plane.vec(joint.origin[:3, 3])
        phi = plane.angle(joint.origin[:3, :3], f"joint {joint.name!r}")
        sign = _sign(joint, plane)
        if direction > 0:  # URDF parent → child, as in the walker
            out[link] = (np.zeros(2), 0.0, _rot(-p_beta, t - p_origin), phi - p_beta, sign)
        else:  # run backwards: the walker's child is the URDF joint's parent
            out[link] = (t, 0.0, _rot(-p_beta, -p_origin), -p_beta - phi, -sign)
    return out


def _sign(joint, plane) -> float:
    axis = np.asarray(joint.axis if joint.axis is not None else (1.0, 0.0, 0.0), float)
    return 1.0 if axis @ plane.normal > 0 else -1.0


def _links(robot, order, via, frames, plane, pivot, armature) -> tuple[Link, ...]:
    by_name = {link.name: link for link in robot.links}
    index = {name: i for i, name in enumerate(order)}
    out = []
    for i, name in enumerate(order):
        inertial = by_name[name].inertial
        if inertial is None or inertial.mass is None:
            raise ValueError(f"urdf: link {name!r} has no <inertial> (mass and inertia)")
        origin, beta, joint_xy, offset, _ = frames[name]
        rot = inertial.origin[:3, :3]
        inertia = float(plane.normal @ rot @ np.asarray(inertial.inertia) @ rot.T @ plane.normal)
        com = _rot(-beta, plane.vec(inertial.origin[:3, 3]) - origin)
        joint = pivot if i == 0 else via[name][0]
        limit = getattr(joint, "limit", None) if joint is not None else None
        effort = getattr(limit, "effort", None)
        out.append(Link(
            name, -1 if i == 0 else index[via[name][1]], com=(com[0], com[1]),
            mass=float(inertial.mass), inertia=inertia, joint=(joint_xy[0], joint_xy[1]),
            joint_offset=offset, actuated=i > 0,
            armature=armature.get(joint.name, 0.0) if joint is not None else 0.0,
            torque_limit=float(effort) if i > 0 and effort else None,
            joint_name=joint.name if joint is not None else "stance_foot"))
    return tuple(out)


def _local(name, xyz, order, frames, plane, where) -> tuple[int, float, float]:
    if name not in frames:
        raise ValueError(f"urdf: {where}: no link named {name!r} in the walker")
    origin, beta = frames[name][:2]
    p = _rot(-beta, plane.vec(np.asarray(xyz, dtype=float)) - origin)
    return order.index(name), float(p[0]), float(p[1])


def _points(points, order, frames, plane) -> dict:
    return {key: _local(link, xyz, order, frames, plane, f"points[{key!r}]")
            for key, (link, xyz) in points.items()}


def _mirror(mirror, meta, order, frames, alias):
    pairs = [(a, b, None) for a, b in mirror] if mirror is not None else meta["mirror"]
    if not pairs:
        return None, None
    pairs = [(alias.get(a, (a,))[0], alias.get(b, (b,))[0], off) for a, b, off in pairs]
    image = {name: name for name in order}
    offset = {}
    for a, b, off in pairs:
        for link in (a, b):
            if link not in frames:
                raise ValueError(f"urdf: mirror: no link named {link!r} in the walker")
        image[a], image[b] = b, a
        if off is not None:
            offset[a] = off
    perm = tuple(order.index(image[name]) for name in order)
    # A body's walker frame differs between its stance-side and swing-side roles by β.
    offsets = tuple(offset.get(name, frames[image[name]][1] - frames[name][1]) for name in order)
    return perm, offsets
