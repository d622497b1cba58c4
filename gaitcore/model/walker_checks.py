"""Validation of a walker's links, named points and mirror data, one field at a time.

Each check raises a ``ValueError`` naming the field (``links[2] ('torso').mass``) and
returns the normalised value; :class:`gaitcore.model.walker.Walker` calls them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from gaitcore.model.kernels import K

if TYPE_CHECKING:  # walker.py imports this module; the checks take its Link
    from gaitcore.model.walker import Link

_MAX_LINKS = 64


def _number(where: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise ValueError(f"{where} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{where} must be finite, got {value!r}")
    return value


def _pair(where: str, value: object) -> tuple[float, float]:
    if not isinstance(value, (tuple, list, np.ndarray)) or len(value) != 2:
        raise ValueError(f"{where} must be a pair (x, y), got {value!r}")
    return _number(f"{where}[0]", value[0]), _number(f"{where}[1]", value[1])


def check_links(links: object) -> tuple[np.ndarray, np.ndarray]:
    """``parent int64[n]`` and ``geom float64[n, K]`` from validated links."""
    from gaitcore.model.walker import Link

    if not isinstance(links, tuple) or not links or not all(isinstance(x, Link) for x in links):
        raise ValueError(f"links must be a non-empty sequence of Link, got {links!r}")
    if len(links) > _MAX_LINKS:
        raise ValueError(f"links: at most {_MAX_LINKS} links, got {len(links)}")
    names = [link.name for link in links]
    for i, name in enumerate(names):
        if not isinstance(name, str) or not name:
            raise ValueError(f"links[{i}].name must be a non-empty string, got {name!r}")
        if names.index(name) != i:
            raise ValueError(f"links[{i}].name {name!r} is not unique")
    parent = np.empty(len(links), dtype=np.int64)
    geom = np.zeros((len(links), K))
    for i, link in enumerate(links):
        parent[i] = _check_parent(i, link)
        geom[i] = _check_geometry(f"links[{i}] ({link.name!r})", link)
    if links[0].actuated:
        raise ValueError("links[0].actuated must be False: the stance foot is a passive pivot")
    if geom[:, 5].sum() <= 0.0:
        raise ValueError("links: the walker's total mass must be > 0")
    return parent, geom


def _check_parent(i: int, link: Link) -> int:
    p = link.parent
    if isinstance(p, bool) or not isinstance(p, (int, np.integer)):
        raise ValueError(f"links[{i}].parent must be an integer, got {p!r}")
    if i == 0 and p != -1:
        raise ValueError(f"links[0].parent must be -1 (the root on the stance foot), got {p}")
    if i > 0 and not 0 <= p < i:
        raise ValueError(f"links[{i}] ({link.name!r}).parent must be an earlier link in "
                         f"[0, {i}), got {p}")
    return int(p)


def _check_geometry(where: str, link: Link) -> np.ndarray:
    jx, jy = _pair(f"{where}.joint", link.joint)
    cx, cy = _pair(f"{where}.com", link.com)
    row = [jx, jy, _number(f"{where}.joint_offset", link.joint_offset), cx, cy]
    for name in ("mass", "inertia", "armature"):
        value = _number(f"{where}.{name}", getattr(link, name))
        if value < 0:
            raise ValueError(f"{where}.{name} must be ≥ 0, got {value!r}")
        row.append(value)
    if not isinstance(link.actuated, (bool, np.bool_)):
        raise ValueError(f"{where}.actuated must be True or False, got {link.actuated!r}")
    if link.torque_limit is not None:
        limit = _number(f"{where}.torque_limit", link.torque_limit)
        if limit <= 0:
            raise ValueError(f"{where}.torque_limit must be > 0 or None, got {limit!r}")
    return np.array(row)


def check_points(points: object, links: tuple) -> dict[str, tuple[int, float, float]]:
    """Named points ``name → (link, x, y)``; ``stance_foot`` is the root's origin."""
    if not isinstance(points, Mapping):
        raise ValueError(f"points must be a mapping name → (link, x, y), got {points!r}")
    out: dict[str, tuple[int, float, float]] = {"stance_foot": (0, 0.0, 0.0)}
    for name, spec in points.items():
        where = f"points[{name!r}]"
        if not isinstance(spec, (tuple, list)) or len(spec) != 3:
            raise ValueError(f"{where} must be (link index, x, y), got {spec!r}")
        link = spec[0]
        if isinstance(link, bool) or not isinstance(link, (int, np.integer)) \
                or not 0 <= link < len(links):
            raise ValueError(f"{where}: link must be an index in [0, {len(links)}), got {link!r}")
        x, y = _pair(where, spec[1:])
        if name == "stance_foot" and (link, x, y) != (0, 0.0, 0.0):
            raise ValueError(f"{where} must be (0, 0, 0): the root's origin is the stance foot")
        out[str(name)] = (int(link), x, y)
    for required in ("swing_foot", "hip"):
        if required not in out:
            raise ValueError(f"points must name a {required!r} point")
    return out


def check_mirror(mirror: object, offset: object, n: int, swing_link: int
                 ) -> tuple[tuple[int, ...], tuple[float, ...]]:
    """A permutation with ``mirror[0]`` the swing foot's link, and ``n`` finite offsets."""
    if mirror is None or offset is None:
        raise ValueError("mirror and mirror_offset must be given together")
    if not isinstance(mirror, (tuple, list)) or sorted(
            int(m) if isinstance(m, (int, np.integer)) and not isinstance(m, bool) else -1
            for m in mirror) != list(range(n)):
        raise ValueError(f"mirror must be a permutation of 0..{n - 1}, got {mirror!r}")
    mirror = tuple(int(m) for m in mirror)
    if any(mirror[mirror[i]] != i for i in range(n)):
        raise ValueError(f"mirror must swap links in pairs (an involution), got {mirror!r}")
    if mirror[0] != swing_link:
        raise ValueError(f"mirror[0] must be the swing foot's link {swing_link}: the landing "
                         f"leg becomes the stance leg, got {mirror[0]}")
    if not isinstance(offset, (tuple, list)) or len(offset) != n:
        raise ValueError(f"mirror_offset must have {n} entries, got {offset!r}")
    return mirror, tuple(_number(f"mirror_offset[{i}]", v) for i, v in enumerate(offset))
