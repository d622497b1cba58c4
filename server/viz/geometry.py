"""Geometry of a shown walk: terrain solids, the hip trail, any walker's links (numpy only).

The terrain is drawn from the same :class:`gaitcore.Terrain` object the physics used:
piecewise-flat kinds become boxes (one per block or stone, the stones standing on a pit
floor), continuous profiles (slopes, polylines) become the profile extruded in depth.
Positions are viewer coordinates (see :mod:`server.viz.poses`: x forward, y up, z out of
the page); the terrain spans ``z ∈ [−depth/2, depth/2]``.

A walker other than the compass gait is drawn from gaitcore's drawing of it
(``gaitcore.walker_drawing``): each link segment a capsule whose frame sits at the
segment's start with local +z along it, each link's mass a sphere at its centre of mass;
the stance side a little in front, the swing side a little behind the plane.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitcore.model.drawing import DrawingLayout, link_side, walker_drawing
from gaitcore.model.walker import Walker
from gaitcore.terrain.profiles import Blocks, Flat, Polyline, Slope, SteppingStones, Terrain
from server.viz.poses import Transform, to_viewer, z_to_direction

#: Depth (viewer z) of a walker's links by side [fraction of its scale length].
SIDE_DEPTH = {"stance": 0.03, "swing": -0.03, "body": 0.0}


@dataclass(frozen=True, eq=False)
class Box:
    """An axis-aligned box: centre and full dimensions, viewer frame [m]."""

    kind: str
    center: np.ndarray
    dimensions: np.ndarray


@dataclass(frozen=True, eq=False)
class Prism:
    """A triangle mesh (counter-clockwise faces seen from outside)."""

    kind: str
    vertices: np.ndarray
    faces: np.ndarray


def _box(kind: str, x0: float, x1: float, y0: float, y1: float, depth: float) -> Box:
    return Box(kind, np.array([(x0 + x1) / 2, (y0 + y1) / 2, 0.0]),
               np.array([x1 - x0, y1 - y0, depth]))


def extrude_profile(x: np.ndarray, y: np.ndarray, base: float, depth: float) -> Prism:
    """The solid between the profile ``y(x)`` and the level ``base``, ``depth`` deep.

    Vertex blocks: top front, top back, bottom front, bottom back (``n`` each).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    n = x.size
    assert n >= 2 and np.all(np.diff(x) > 0.0) and np.all(y > base)
    zf, zb = depth / 2, -depth / 2
    verts = np.concatenate([to_viewer(np.column_stack([x, y]), zf),
                            to_viewer(np.column_stack([x, y]), zb),
                            to_viewer(np.column_stack([x, np.full(n, base)]), zf),
                            to_viewer(np.column_stack([x, np.full(n, base)]), zb)])
    i = np.arange(n - 1)
    tf, tb, bf, bb = i, n + i, 2 * n + i, 3 * n + i
    quads = [
        (bf, bf + 1, tf + 1, tf),      # front, +z
        (bb + 1, bb, tb, tb + 1),      # back, −z
        (tf, tf + 1, tb + 1, tb),      # top, +y side
        (bb, bb + 1, bf + 1, bf),      # bottom, −y
    ]
    faces = [np.column_stack([a, b, c]) for a, b, c, _ in quads]
    faces += [np.column_stack([a, c, d]) for a, _, c, d in quads]
    last = n - 1
    faces.append(np.array([[3 * n, 2 * n, 0], [3 * n, 0, n]]))                   # x_min, −x
    faces.append(np.array([[2 * n + last, 3 * n + last, n + last],
                           [2 * n + last, n + last, last]]))                        # x_max, +x
    return Prism("ramp", verts.astype(np.float32), np.concatenate(faces).astype(np.uint32))


def terrain_solids(terrain: Terrain, x_min: float, x_max: float, depth: float,
                   thickness: float) -> list[Box | Prism]:
    """Solids drawing ``terrain`` on ``[x_min, x_max]``; ``thickness`` below its lowest top."""
    if not x_max > x_min:
        raise ValueError(f"x_max must exceed x_min, got [{x_min}, {x_max}]")
    if isinstance(terrain, Flat):
        h = terrain.ground_height
        return [_box("ground", x_min, x_max, h - thickness, h, depth)]
    if isinstance(terrain, Blocks):
        cuts = np.concatenate([[x_min], terrain.edges[(terrain.edges > x_min)
                                                     & (terrain.edges < x_max)], [x_max]])
        mids = (cuts[:-1] + cuts[1:]) / 2
        tops = terrain.height(mids)
        base = float(tops.min()) - thickness
        return [_box("block", a, b, base, h, depth)
                for a, b, h in zip(cuts[:-1], cuts[1:], tops, strict=True)]
    if isinstance(terrain, SteppingStones):
        floor = terrain.floor
        out: list[Box | Prism] = [_box("pit", x_min, x_max, floor - thickness, floor, depth)]
        for a, b, h in zip(terrain.starts, terrain.ends, terrain.heights, strict=True):
            lo, hi = max(a, x_min), min(b, x_max)
            if hi > lo:
                out.append(_box("stone", lo, hi, floor, h, depth))
        return out
    if isinstance(terrain, Slope):
        xs = np.array([x_min, x_max])
    elif isinstance(terrain, Polyline):
        inner = terrain.x[(terrain.x > x_min) & (terrain.x < x_max)]
        xs = np.concatenate([[x_min], inner, [x_max]])
    else:  # any other continuous profile: sample it
        xs, _ = terrain.profile(x_min, x_max, n=200)
        xs = np.unique(xs)
    ys = terrain.height(xs)
    return [extrude_profile(xs, ys, float(ys.min()) - thickness, depth)]


def view_extent(xs: np.ndarray, leg_length: float, margin: float = 2.0) -> tuple[float, float]:
    """x range of everything worth drawing, ``margin`` leg lengths beyond the walk."""
    xs = np.asarray(xs, dtype=float)
    return float(xs.min()) - margin * leg_length, float(xs.max()) + margin * leg_length


@dataclass(frozen=True, eq=False)
class TrailChunk:
    """A stretch of the hip path, shown once playback passes ``t_end``."""

    t_end: float
    segments: np.ndarray


def trail_chunks(t: np.ndarray, hip: np.ndarray, chunk: float) -> list[TrailChunk]:
    """Split the hip path into line-segment chunks of about ``chunk`` seconds each.

    Each chunk starts where the previous one ended, so the drawn trail has no gaps.
    """
    t, hip = np.asarray(t, dtype=float), np.asarray(hip, dtype=float)
    if t.size < 2:
        return []
    label = np.floor((t - t[0]) / chunk).astype(int)
    starts = np.flatnonzero(np.r_[True, np.diff(label) > 0])
    ends = np.r_[starts[1:], t.size - 1]
    pts = to_viewer(hip)
    out = []
    for a, b in zip(starts, ends, strict=True):
        if b > a:
            seg = np.stack([pts[a:b], pts[a + 1:b + 1]], axis=1)
            out.append(TrailChunk(float(t[b]), seg.astype(np.float32)))
    return out


def segment_name(j: int) -> str:
    return f"segment_{j:02d}"


def mass_name(j: int) -> str:
    return f"mass_{j:02d}"


def segment_lengths(layout: DrawingLayout) -> np.ndarray:
    """Length of each drawn segment [m] (rigid: the same at every configuration)."""
    return np.hypot(layout.segment_end[..., 0], layout.segment_end[..., 1])


def walker_poses(walker: Walker, layout: DrawingLayout, q: np.ndarray,
                 stance_foot: np.ndarray, scale: float) -> dict[str, Transform]:
    """Poses of every segment frame, every mass sphere and the hip, ``(..., 3)`` and
    ``(..., 4)``, of ``walker`` at ``q (..., n)`` with the stance foot at ``stance_foot``."""
    d = walker_drawing(walker, q, stance_foot, layout)
    start, end = d.segment_start, d.segment_end
    angle = np.arctan2(end[..., 1] - start[..., 1], end[..., 0] - start[..., 0])
    still = np.broadcast_to([1.0, 0.0, 0.0, 0.0], (*np.shape(q)[:-1], 4)).copy()
    out = {segment_name(j): Transform(to_viewer(start[..., j, :], SIDE_DEPTH[side] * scale),
                                      z_to_direction(angle[..., j]))
           for j, side in enumerate(layout.segment_side)}
    for j, k in enumerate(layout.mass_link):
        depth = SIDE_DEPTH[link_side(walker, int(k))] * scale
        out[mass_name(j)] = Transform(to_viewer(d.masses[..., j, :], depth), still)
    out["hip"] = Transform(to_viewer(d.points["hip"]), still)
    return out
