"""What a picture of a walker shows: its links as segments, its joints and its masses.

A link is drawn as the segments from its frame origin (the joint towards the stance foot)
to everything it carries further out: its children's joints and its named points
(a foot, the hip, the torso's top). An end lying on a longer segment of the same link,
pointing the same way, is left out (the compass leg's centre of mass lies on the leg).
Masses sit at the links' centres of mass (docs/theory.md §4.1). Positions are world
coordinates (x forward, y up) by the walker's own kinematics, so a drawing is exact at
any configuration; :func:`walker_drawing` broadcasts over leading axes of ``q``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from gaitcore.model import rigid_body as rb
from gaitcore.model.compass import seed_to_world
from gaitcore.model.kernels import CX, CY, INERTIA, JX, JY, MASS
from gaitcore.model.walker import Walker

#: Which side of the walker a link is on (see :class:`DrawingLayout`).
Side = Literal["stance", "swing", "body"]


@dataclass(frozen=True, eq=False)
class DrawingLayout:
    """The fixed part of a walker's drawing, in link frames.

    Attributes:
        segment_link: ``int[s]`` the link each segment belongs to.
        segment_end: ``float[s, 2]`` the far end in that link's frame [m] (the near end is
            the link's origin).
        segment_label: what the far end is (a child link's joint or a named point).
        segment_side: ``"stance"`` or ``"swing"`` for a link the foot strike swaps with
            another (by the walker's mirror data: the lower index is the stance side),
            ``"body"`` for a link that is its own image (a torso) or without mirror data.
        joint_link: ``int[j]`` links whose origins are joints (every link; link 0's
            origin is the stance foot's pivot).
        mass_link: ``int[k]`` links with mass > 0; ``mass``, ``inertia`` theirs [kg],
            [kg·m²] about the centre of mass.
    """

    segment_link: np.ndarray
    segment_end: np.ndarray
    segment_label: tuple[str, ...]
    segment_side: tuple[Side, ...]
    joint_link: np.ndarray
    mass_link: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True, eq=False)
class WalkerDrawing:
    """A walker's picture at configurations ``q (..., n)``, world frame [m].

    Attributes:
        layout: the :class:`DrawingLayout`.
        segment_start, segment_end: ``(..., s, 2)``.
        joints: ``(..., n, 2)`` every link's origin (its joint; link 0's: the stance foot).
        masses: ``(..., k, 2)`` the centres of mass of ``layout.mass_link``.
        points: named point → ``(..., 2)``.
    """

    layout: DrawingLayout
    segment_start: np.ndarray
    segment_end: np.ndarray
    joints: np.ndarray
    masses: np.ndarray
    points: dict[str, np.ndarray]


def _outer_ends(ends: list[tuple[np.ndarray, str]]) -> list[tuple[np.ndarray, str]]:
    """Drop repeats, ends at the origin and ends lying on a longer end's segment in the
    same direction."""
    unique: list[tuple[np.ndarray, str]] = []
    for e, label in ends:
        if math.hypot(*e) > 1e-12 and not any(np.allclose(e, f, atol=1e-12)
                                               for f, _ in unique):
            unique.append((e, label))

    def covered(e: np.ndarray) -> bool:
        r = math.hypot(*e)
        return any(math.hypot(*f) > r + 1e-12 and e @ f > 0
                   and abs(e[0] * f[1] - e[1] * f[0]) <= 1e-9 * (f @ f) for f, _ in unique)

    return [(e, label) for e, label in unique if not covered(e)]


def link_side(walker: Walker, link: int) -> Side:
    """``"stance"``, ``"swing"`` or ``"body"`` (see :class:`DrawingLayout`)."""
    if walker.mirror is None or walker.mirror[link] == link:
        return "body"
    return "stance" if link < walker.mirror[link] else "swing"


def drawing_layout(walker: Walker) -> DrawingLayout:
    """The segments, joints and masses of ``walker`` (module docstring)."""
    geom = walker.geom
    links: list[int] = []
    labels: list[str] = []
    ends: list[np.ndarray] = []
    for i, link in enumerate(walker.links):
        carried = [(geom[c, [JX, JY]], walker.links[c].joint_name or walker.links[c].name)
                   for c in range(walker.n) if walker.links[c].parent == i]
        carried += [(np.array([x, y]), name) for name, (k, x, y) in walker.points.items()
                    if k == i]
        if not carried or all(math.hypot(*e) < 1e-12 for e, _ in carried):
            carried.append((geom[i, [CX, CY]], f"{link.name} centre of mass"))
        for end, label in _outer_ends(carried):
            links.append(i)
            ends.append(end)
            labels.append(label)
    heavy = np.flatnonzero(geom[:, MASS] > 0.0)
    return DrawingLayout(np.array(links, dtype=np.int64),
                         np.array(ends, dtype=float).reshape(-1, 2), tuple(labels),
                         tuple(link_side(walker, i) for i in links),
                         np.arange(walker.n, dtype=np.int64), heavy,
                         geom[heavy, MASS].copy(), geom[heavy, INERTIA].copy())


def walker_drawing(walker: Walker, q: np.ndarray,
                   stance_foot: np.ndarray | tuple[float, float] = (0.0, 0.0),
                   layout: DrawingLayout | None = None) -> WalkerDrawing:
    """The picture of ``walker`` at ``q (..., n)`` with its stance foot at ``stance_foot``
    (``layout``: :func:`drawing_layout`'s, when already at hand)."""
    layout = drawing_layout(walker) if layout is None else layout
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] != walker.n or not np.all(np.isfinite(q)):
        raise ValueError(f"q must be finite with {walker.n} entries (last axis), got shape "
                         f"{q.shape}")
    parent, geom = walker.parent, walker.geom
    foot = np.asarray(stance_foot, dtype=float)

    def world(link: np.ndarray, local: np.ndarray) -> np.ndarray:
        if link.size == 0:
            return np.zeros((*q.shape[:-1], 0, 2))
        r = rb.points(parent, geom, q, link, local)
        return foot[..., None, :] + seed_to_world(r)

    seg = layout.segment_link
    return WalkerDrawing(
        layout,
        world(seg, np.zeros((seg.size, 2))),
        world(seg, layout.segment_end),
        world(layout.joint_link, np.zeros((walker.n, 2))),
        world(layout.mass_link, geom[layout.mass_link][:, [CX, CY]]),
        walker.points_of(q, foot),
    )


__all__ = ["DrawingLayout", "WalkerDrawing", "drawing_layout", "link_side", "walker_drawing"]
