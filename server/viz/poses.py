"""Joint angles → world transforms of the walker's scene nodes (numpy only, no viser).

Frames. The physics lives in the world frame of docs/theory.md §2.2: x forward, y up, and z out of
the page (right-handed, so angular momenta about +z are counter-clockwise seen from the
camera). The viewer uses *the same axes*: the scene's up direction is set to +y
(:data:`SCENE_UP`), the planar walk lies in the viewer's z = 0 plane, and the default camera
sits on +z looking along −z with +y up, so the walker moves to the right of the screen.
:func:`to_viewer` is therefore the identity plus a z coordinate, and no mirroring happens
here: ``gaitcore.model.compass.seed_to_world`` stays the only place where the seed frame is
mirrored.

Nodes. A leg is a frame at its *foot* whose local +z axis points along the leg to the hip;
the cylinder, the foot cap and the leg's mass are its children at fixed local offsets, so a
frame update moves three nodes: the two legs and the hip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from gaitcore.model.compass import CompassGait

#: Up direction handed to ``SceneApi.set_up_direction``: the world's y axis.
SCENE_UP: Final = "+y"

#: Depth (viewer z) of each leg's centre line [fraction of the leg length], so the two
#: cylinders do not intersect where the legs pass each other.
LEG_DEPTH = {"stance_leg": 0.03, "swing_leg": -0.03}


def to_viewer(xy: np.ndarray, z: float | np.ndarray = 0.0) -> np.ndarray:
    """World ``(..., 2)`` points → viewer ``(..., 3)`` points ``(x, y, z)``."""
    xy = np.asarray(xy, dtype=float)
    zz = np.broadcast_to(np.asarray(z, dtype=float), xy.shape[:-1])
    return np.concatenate([xy, zz[..., None]], axis=-1)


def z_to_direction(angle: np.ndarray) -> np.ndarray:
    """Quaternions ``wxyz (..., 4)`` rotating local +z onto ``(cos a, sin a, 0)``.

    The rotation is a quarter turn about the in-plane axis ``ẑ × d = (−sin a, cos a, 0)``,
    the shortest rotation taking ``ẑ`` to ``d``; a unit quaternion, so a proper rotation.
    """
    a = np.asarray(angle, dtype=float)
    h = math.sqrt(0.5)
    return np.stack([np.full(a.shape, h), -h * np.sin(a), h * np.cos(a), np.zeros(a.shape)],
                    axis=-1)


def quaternion_matrix(wxyz: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``wxyz (..., 4)``."""
    w, x, y, z = np.moveaxis(np.asarray(wxyz, dtype=float), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], axis=-2)


def mass_radius(mass: float, leg_length: float) -> float:
    """Radius [m] of the sphere drawn for a point mass: ``0.04 l · m^(1/3)`` (m in kg).

    Cube-root scaling makes the sphere's *volume* proportional to the mass, so a 10 kg hip
    reads as twice a 5 kg leg; a massless hip gets radius 0 (and is drawn as a joint pin).
    """
    return 0.04 * leg_length * max(mass, 0.0) ** (1.0 / 3.0)


@dataclass(frozen=True)
class Transform:
    """Pose of one scene node in its parent (the scene root): viewer position and wxyz."""

    position: np.ndarray
    wxyz: np.ndarray


def walker_transforms(model: CompassGait, q: np.ndarray, stance_foot: np.ndarray
                      ) -> dict[str, Transform]:
    """Poses of ``stance_leg``, ``swing_leg`` (frames at the feet, +z to the hip) and ``hip``.

    Args:
        model: the walker (only its leg length is used).
        q: seed configurations ``(..., 2)``.
        stance_foot: world stance-foot positions ``(..., 2)``, broadcastable.
    Returns:
        name → :class:`Transform` with arrays ``(..., 3)`` and ``(..., 4)``.
    """
    pts = model.points(q, stance_foot)
    hip, st, sw = pts["hip"], pts["stance_foot"], pts["swing_foot"]
    l = model.leg_length
    a_st = np.arctan2(hip[..., 1] - st[..., 1], hip[..., 0] - st[..., 0])
    a_sw = np.arctan2(hip[..., 1] - sw[..., 1], hip[..., 0] - sw[..., 0])
    return {
        "stance_leg": Transform(to_viewer(st, LEG_DEPTH["stance_leg"] * l), z_to_direction(a_st)),
        "swing_leg": Transform(to_viewer(sw, LEG_DEPTH["swing_leg"] * l), z_to_direction(a_sw)),
        "hip": Transform(to_viewer(hip), np.broadcast_to([1.0, 0.0, 0.0, 0.0],
                                                         (*hip.shape[:-1], 4)).copy()),
    }


def leg_points(model: CompassGait, leg: Transform) -> tuple[np.ndarray, np.ndarray]:
    """Viewer positions of the foot and the hip end of a leg frame (for checks and tests)."""
    axis = quaternion_matrix(leg.wxyz)[..., :, 2]
    return leg.position, leg.position + model.leg_length * axis


def camera_target(hip_xy: np.ndarray, leg_length: float, drop: float = 0.0) -> np.ndarray:
    """Viewer point the side-on camera looks at: a little below the hip, so the feet and
    the terrain under them stay in view. Continuous through impacts, as the hip is.
    ``drop`` [leg lengths] lowers it further, raising the walker in the picture (above a
    phone viewer's control sheet)."""
    hip = np.asarray(hip_xy, dtype=float)
    return to_viewer(hip - np.array([0.0, (0.35 + drop) * leg_length]))


def camera_offset(leg_length: float) -> np.ndarray:
    """Default camera position relative to :func:`camera_target`: on +z (out of the page),
    slightly above, far enough to see about three step lengths either side."""
    return np.array([0.0, 0.25, 3.2]) * leg_length
