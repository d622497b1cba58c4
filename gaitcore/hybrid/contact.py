"""The ground reaction in the terrain's frame: normal and tangential force on the stance
foot and the friction ratio they need (docs/theory.md §17)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gaitcore.hybrid.simulate import Simulation
from gaitcore.terrain.profiles import Terrain


@dataclass(frozen=True)
class ResolvedReaction:
    """Per sample of a walk: ``normal`` ``F_n = F·n`` and ``tangential`` ``F_t = F·t``
    [N] of the ground's force ``F`` on the stance foot, with ``n`` the terrain's upward
    unit normal under the stance foot and ``t = (n_y, −n_x)`` the unit tangent pointing
    forward along the ground; ``ratio`` ``|F_t| / F_n`` where ``F_n > 0``, NaN where the
    ground would have to pull (no friction coefficient holds the foot there)."""

    normal: np.ndarray
    tangential: np.ndarray
    ratio: np.ndarray


def resolved_ground_reaction(sim: Simulation, terrain: Terrain) -> ResolvedReaction:
    """The walk's ground reaction ``sim.ground_reaction`` resolved along the normal and
    tangent of ``terrain`` at each sample's stance foot ``sim.stance_foot[:, 0]``.

    The foot does not slip while ``|F_t| ≤ μ F_n`` [WGC07 §6.3]: ``ratio`` is the least
    friction coefficient ``μ`` that holds it at each sample.
    """
    if not isinstance(sim, Simulation):
        raise ValueError(f"sim must be a gaitcore Simulation, got {type(sim).__name__}")
    if not isinstance(terrain, Terrain):
        raise ValueError(f"terrain must be a gaitcore Terrain, got {type(terrain).__name__}")
    if sim.ground_reaction is None:
        raise ValueError("sim.ground_reaction is None: this walk carries no ground reaction")
    force = np.asarray(sim.ground_reaction, dtype=float).reshape(-1, 2)
    x = np.asarray(sim.stance_foot, dtype=float).reshape(-1, 2)[:, 0]
    if x.shape[0] != force.shape[0]:
        raise ValueError(f"sim.stance_foot has {x.shape[0]} samples, sim.ground_reaction "
                         f"{force.shape[0]}")
    n = np.asarray(terrain.normal(x), dtype=float).reshape(-1, 2)
    tangent = np.stack([n[:, 1], -n[:, 0]], axis=-1)
    normal = np.einsum("ij,ij->i", force, n)
    tangential = np.einsum("ij,ij->i", force, tangent)
    pushing = normal > 0.0
    ratio = np.full(normal.shape, np.nan)
    ratio[pushing] = np.abs(tangential[pushing]) / normal[pushing]
    return ResolvedReaction(normal=normal, tangential=tangential, ratio=ratio)
