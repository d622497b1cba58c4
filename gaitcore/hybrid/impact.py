"""The rigid, perfectly inelastic foot strike and the relabelling of the legs.

The course notes' (1.12) balances only the inertia terms and is not an impact law
(docs/theory.md §6.3). We use the extended-coordinate impact of [WGC07 §3.4.2]: add the stance-foot
position ``p`` to the coordinates, and solve

    [[M_e, −Jᵀ], [J, 0]] · [q̇_e⁺ ; F] = [M_e q̇_e⁻ ; 0]

for the post-impact velocities and the impulse ``F`` on the landing foot, with ``J`` the
landing foot's Jacobian (it stops dead: ``J q̇_e⁺ = 0``). The old stance foot receives no
impulse and must lift off. Then the legs swap roles (:func:`relabel`).

The same law holds for any :class:`~gaitcore.model.walker.Walker` (docs/theory.md
§4.4): ``M_e`` is ``n + 2`` square, ``J`` the swing foot's ``2 × (n + 2)`` Jacobian, and the
relabelling maps each link's absolute angle onto its mirror image's. A
:class:`~gaitcore.model.compass.CompassGait` keeps its own closed-form path, unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from gaitcore.model.compass import CompassGait
from gaitcore.model.walker import Walker


@dataclass(frozen=True, eq=False)
class Impact:
    """What a foot strike did.

    Attributes:
        q, dq: relabelled post-impact state (the landing leg is the new stance leg).
        impulse: ground impulse on the landing foot, world frame (x, y) [N·s].
        trailing_foot_velocity: world velocity of the old stance foot just after impact
            [m/s]; it must leave the ground.
        kinetic_energy_lost: ``K⁻ − K⁺`` [J], ≥ 0 for a rigid impact.
        valid: the impulse pushes the landing foot out of the ground and the trailing
            foot lifts off; otherwise the single-impact model does not apply.
        message: why an impact is invalid (empty when valid).
    """

    q: np.ndarray
    dq: np.ndarray
    impulse: np.ndarray
    trailing_foot_velocity: np.ndarray
    kinetic_energy_lost: float
    valid: bool
    message: str


def relabel(q: np.ndarray, dq: np.ndarray, model: Walker | None = None
            ) -> tuple[np.ndarray, np.ndarray]:
    """The change of coordinates at impact, (1.10)–(1.11), corrected (docs/theory.md §6.2).

    ``q1⁺ = q1 + q2 + π``, ``q2⁺ = −2π − q2`` (the course notes write ``2π − q2``, which leaves
    ``(−2π, 0)``), ``q̇1⁺ = q̇1 + q̇2``, ``q̇2⁺ = −q̇2``. With a :class:`Walker`, its own
    mirror relabelling (:meth:`Walker.relabel`, of which this is the compass instance).
    """
    if isinstance(model, Walker):
        return model.relabel(q, dq)
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    q_new = np.stack([q[..., 0] + q[..., 1] + math.pi, -2.0 * math.pi - q[..., 1]], axis=-1)
    dq_new = np.stack([dq[..., 0] + dq[..., 1], -dq[..., 1]], axis=-1)
    return q_new, dq_new


_RELABEL_VELOCITY = np.array([[1.0, 1.0], [0.0, -1.0]])


def extended_mass_matrix(model: CompassGait | Walker, q: np.ndarray) -> np.ndarray:
    """``M_e`` (4×4) for coordinates ``[q1, q2, p_x, p_y]`` with ``p`` the stance foot (world).

    For a :class:`Walker`, ``(n + 2)`` square for ``[q; p_x, p_y]``.
    """
    if isinstance(model, Walker):
        return model.extended_mass_matrix(q)
    jac = model.jacobians(q)
    coupling = (model.leg_mass * (jac["stance_com"] + jac["swing_com"])
                + model.hip_mass * jac["hip"])  # Σ m_i ∂r_i/∂q, rows (x, y)
    me = np.zeros((4, 4))
    me[:2, :2] = model.mass_matrix(q)
    me[:2, 2:] = coupling.T
    me[2:, :2] = coupling
    me[2:, 2:] = model.total_mass * np.eye(2)
    return me


def _solve(model: CompassGait, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear maps ``q̇⁻ ↦ q̇_e⁺`` (4×2) and ``q̇⁻ ↦ F`` (2×2) of the impact at ``q``."""
    me = extended_mass_matrix(model, q)
    jac = np.hstack([model.jacobians(q)["swing_foot"], np.eye(2)])  # 2×4
    kkt = np.zeros((6, 6))
    kkt[:4, :4] = me
    kkt[:4, 4:] = -jac.T
    kkt[4:, :4] = jac
    rhs = np.zeros((6, 2))
    rhs[:4, :] = me[:, :2]  # q̇_e⁻ = [q̇⁻; 0, 0]: the stance foot was at rest
    sol = np.linalg.solve(kkt, rhs)
    return sol[:4], sol[4:]


def impact_matrix(model: CompassGait | Walker, q: np.ndarray) -> np.ndarray:
    """``Δ(q⁻)``: the linear map (n×n, 2×2 for the compass) from pre-impact ``q̇⁻`` to
    relabelled ``q̇⁺`` (docs/theory.md §10)."""
    if isinstance(model, Walker):
        return _impact_matrix_general(model, _checked(model, q, np.zeros(model.n))[0])
    vel, _ = _solve(model, np.asarray(q, dtype=float))
    return _RELABEL_VELOCITY @ vel[:2]


def impact_map(model: CompassGait | Walker, q: np.ndarray, dq: np.ndarray,
               normal: npt.ArrayLike = (0.0, 1.0),
               trailing_normal: np.ndarray | None = None,
               friction: float | None = None) -> Impact:
    """Apply the foot strike at pre-impact state ``(q, q̇)`` with the stance foot at rest.

    Args:
        model: the walker (a compass gait, or any :class:`Walker` with mirror data).
        q, dq: pre-impact configuration and velocity, shape (n,) (seed coordinates, (2,),
            for the compass).
        normal: unit upward terrain normal at the landing point (world).
        trailing_normal: terrain normal under the old stance foot (defaults to ``normal``).
        friction: Coulomb coefficient ``μ``; when given, the impulse must also lie in the
            friction cone ``|F_t| ≤ μ F_n``.
    Returns:
        An :class:`Impact`; ``valid`` is False when the impulse would pull the landing
        foot into the air, push the trailing foot into the ground or leave the cone.
    """
    if isinstance(model, Walker):
        q, dq = _checked(model, q, dq)
        return _impact_map_general(model, q, dq, normal, trailing_normal, friction)
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    if q.shape != (2,) or dq.shape != (2,) or not (np.all(np.isfinite(q))
                                                   and np.all(np.isfinite(dq))):
        raise ValueError(f"q and dq must be finite vectors of length 2, got {q!r}, {dq!r}")
    n = np.asarray(normal, dtype=float)
    n_trail = n if trailing_normal is None else np.asarray(trailing_normal, dtype=float)
    vel_map, force_map = _solve(model, q)
    dq_e = vel_map @ dq
    impulse = force_map @ dq
    q_new, dq_new = relabel(q, dq_e[:2])
    lost = float(model.kinetic_energy(q, dq) - model.kinetic_energy(q_new, dq_new))
    problems = []
    scale = max(1e-12, float(np.linalg.norm(impulse)))
    if impulse @ n <= 1e-12 * scale:
        problems.append(f"the ground would have to pull the landing foot (normal impulse "
                        f"{impulse @ n:.3g} N·s ≤ 0)")
    if dq_e[2:] @ n_trail < -1e-12 * max(1.0, float(np.linalg.norm(dq_e[2:]))):
        problems.append(f"the trailing foot would be driven into the ground (normal velocity "
                        f"{dq_e[2:] @ n_trail:.3g} m/s < 0)")
    problems += friction_problems(impulse, n, friction)
    return Impact(q=q_new, dq=dq_new, impulse=impulse, trailing_foot_velocity=dq_e[2:],
                  kinetic_energy_lost=lost, valid=not problems,
                  message="; ".join(problems))


def friction_problems(impulse: np.ndarray, normal: np.ndarray, friction: float | None
                      ) -> list[str]:
    """Why ``impulse`` lies outside the friction cone ``|F_t| ≤ μ F_n`` (empty if inside)."""
    if friction is None:
        return []
    if isinstance(friction, bool) or not isinstance(friction, (int, float)) \
            or not math.isfinite(friction) or friction < 0:
        raise ValueError(f"friction must be a finite number ≥ 0 or None, got {friction!r}")
    f_n = float(impulse @ normal)
    f_t = float(impulse @ np.array([normal[1], -normal[0]]))
    if abs(f_t) > friction * f_n + 1e-12 * max(1.0, abs(f_n)):
        return [f"the impulse leaves the friction cone (|F_t| = {abs(f_t):.3g} N·s > "
                f"μ F_n = {friction * f_n:.3g} N·s)"]
    return []


def _checked(model: Walker, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    if q.shape != (model.n,) or dq.shape != (model.n,) or not (
            np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
        raise ValueError(f"q and dq must be finite vectors of length {model.n}, "
                         f"got {q!r}, {dq!r}")
    return q, dq


# -- any walker (docs/theory.md §4.4) ------------------------------------------------
def _solve_general(model: Walker, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear maps ``q̇⁻ ↦ q̇_e⁺`` ((n+2)×n) and ``q̇⁻ ↦ F`` (2×n) of the impact at ``q``."""
    n = model.n
    me = model.extended_mass_matrix(q)
    jac = model.extended_swing_jacobian(q)
    kkt = np.zeros((n + 4, n + 4))
    kkt[:n + 2, :n + 2] = me
    kkt[:n + 2, n + 2:] = -jac.T
    kkt[n + 2:, :n + 2] = jac
    rhs = np.zeros((n + 4, n))
    rhs[:n + 2, :] = me[:, :n]
    sol = np.linalg.solve(kkt, rhs)
    return sol[:n + 2], sol[n + 2:]


def _relabel_velocity(model: Walker) -> np.ndarray:
    """The linear velocity part of :meth:`Walker.relabel` as an n×n matrix."""
    eye = np.eye(model.n)
    return model.relabel(np.zeros((model.n, model.n)), eye)[1].T


def _impact_matrix_general(model: Walker, q: np.ndarray) -> np.ndarray:
    vel, _ = _solve_general(model, q)
    return _relabel_velocity(model) @ vel[:model.n]


def _impact_map_general(model: Walker, q: np.ndarray, dq: np.ndarray, normal, trailing_normal,
                        friction: float | None) -> Impact:
    if model.mirror is None:
        raise ValueError(f"walker {model.name!r} has no mirror data: it cannot relabel "
                         "stance and swing at a foot strike")
    n_land = np.asarray(normal, dtype=float)
    n_trail = n_land if trailing_normal is None else np.asarray(trailing_normal, dtype=float)
    vel_map, force_map = _solve_general(model, q)
    dq_e = vel_map @ dq
    impulse = force_map @ dq
    q_new, dq_new = model.relabel(q, dq_e[:model.n])
    lost = float(model.kinetic_energy(q, dq) - model.kinetic_energy(q_new, dq_new))
    trailing = dq_e[model.n:]
    problems = []
    scale = max(1e-12, float(np.linalg.norm(impulse)))
    if impulse @ n_land <= 1e-12 * scale:
        problems.append(f"the ground would have to pull the landing foot (normal impulse "
                        f"{impulse @ n_land:.3g} N·s ≤ 0)")
    if trailing @ n_trail < -1e-12 * max(1.0, float(np.linalg.norm(trailing))):
        problems.append(f"the trailing foot would be driven into the ground (normal velocity "
                        f"{trailing @ n_trail:.3g} m/s < 0)")
    problems += friction_problems(impulse, n_land, friction)
    return Impact(q=q_new, dq=dq_new, impulse=impulse, trailing_foot_velocity=trailing,
                  kinetic_energy_lost=lost, valid=not problems, message="; ".join(problems))
