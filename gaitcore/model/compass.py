"""The compass-gait walker: parameters, equations of motion, kinematics and energies.

Coordinates (docs/theory.md §2.1): ``q1`` is the stance-leg angle from the ground
(foot → hip, counter-clockwise, ``π/2`` upright) and ``q2`` the swing-leg angle relative
to the stance leg (``−π`` with the legs together). In the seed frame the walker advances
towards −x; :func:`seed_to_world` mirrors that frame into the world frame (x forward,
y up), and it is the only place where the mirroring happens.

Arrays follow one convention: a configuration is ``q[..., 2]`` and every function
broadcasts over the leading axes, so a grid of configurations costs one call.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

#: Actuation matrix of (1.9): the hip torque acts on q2 only.
B = np.array([0.0, 1.0])


#: Least ``min over q2 of det M / (M11 M22)`` accepted: below it M⁻¹ is numerically
#: meaningless (the stance leg has almost no inertia about its foot).
MIN_MASS_CONDITIONING = 1e-8


def _parameter(default: float, doc: str, unit: str, **bound: float | str) -> Any:
    """A parameter field whose metadata carries its meaning, unit and bound (``gt``/``ge``
    a number; ``lt`` the name of another field), which :meth:`CompassGait.__post_init__`
    checks and the layers above read (one fact, one place)."""
    return field(default=default, metadata={"doc": doc, "unit": unit, **bound})


def _check_bound(name: str, value: float, bound: Mapping[str, Any]) -> None:
    """``value`` finite and within the numeric bound of its field's metadata."""
    if "gt" in bound and not (math.isfinite(value) and value > bound["gt"]):
        raise ValueError(f"{name} must be a finite number > {bound['gt']:g}, got {value!r}")
    if "ge" in bound and not (math.isfinite(value) and value >= bound["ge"]):
        raise ValueError(f"{name} must be a finite number ≥ {bound['ge']:g}, got {value!r}")


@dataclass(frozen=True)
class CompassGait:
    """A compass gait with two identical rigid legs and a point mass at the hip.

    Attributes:
        leg_mass: mass ``m`` of each leg [kg], > 0.
        leg_length: length ``l`` of each leg [m], > 0.
        leg_com_from_foot: distance ``a`` from a foot to its leg's centre of mass [m],
            in (0, leg_length).
        leg_inertia: inertia ``I_c`` of a leg about its own centre of mass [kg·m²], ≥ 0.
        hip_mass: point mass ``m_H`` at the hip [kg], ≥ 0.
        gravity: gravitational acceleration ``g`` [m/s²], > 0.

    The bounds are in each field's metadata (``dataclasses.fields``); the mass matrix must
    also be well conditioned (:data:`MIN_MASS_CONDITIONING`).
    """

    leg_mass: float = _parameter(5.0, "mass of each leg", "kg", gt=0.0)
    leg_length: float = _parameter(1.0, "leg length", "m", gt=0.0)
    leg_com_from_foot: float = _parameter(0.5, "foot to leg centre of mass", "m", gt=0.0,
                                          lt="leg_length")
    leg_inertia: float = _parameter(5.0 / 12.0, "leg inertia about its centre of mass",
                                    "kg·m²", ge=0.0)
    hip_mass: float = _parameter(0.0, "point mass at the hip", "kg", ge=0.0)
    gravity: float = _parameter(9.81, "gravitational acceleration", "m/s²", gt=0.0)

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
                raise ValueError(f"{f.name} must be a number, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        for f in fields(self):
            _check_bound(f.name, getattr(self, f.name), f.metadata)
        if not self.leg_com_from_foot < self.leg_length:
            raise ValueError(
                "leg_com_from_foot must lie in (0, leg_length) = "
                f"(0, {self.leg_length}), got {self.leg_com_from_foot!r}")
        if self.mass_conditioning() < MIN_MASS_CONDITIONING:
            raise ValueError(
                "leg_com_from_foot, leg_inertia, hip_mass: these parameters make the mass "
                "matrix M(q) singular or nearly so with the legs together (det M / (M11 M22) "
                f"< {MIN_MASS_CONDITIONING:g}): the stance leg has almost no inertia about its "
                "foot; raise leg_com_from_foot, leg_inertia or hip_mass")

    def mass_conditioning(self) -> float:
        """``min over q2 of det M / (M11 M22)`` [–], in [0, 1]: 1 for a diagonal M, 0 for a
        singular one. ``det M`` is a concave quadratic in ``cos q2`` (its ``cos² q2``
        coefficient is ``−(m l b)²``, docs/theory.md §3.2), so the minimum is at
        ``q2 = 0`` or ``π``."""
        m = self.mass_matrix(np.array([[0.0, 0.0], [0.0, math.pi]]))
        scale = m[:, 0, 0] * m[:, 1, 1]
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(scale > 0.0, np.linalg.det(m) / scale, 0.0)
        return float(np.min(np.nan_to_num(ratio, nan=0.0)))

    # -- presets -------------------------------------------------------------------
    @classmethod
    def seed(cls, leg_mass: float = 5.0, leg_length: float = 1.0,
             gravity: float = 9.81) -> CompassGait:
        """The course notes' walker: two uniform rods, no hip mass (docs/theory.md §3.3)."""
        return cls(leg_mass=leg_mass, leg_length=leg_length,
                   leg_com_from_foot=leg_length / 2.0,
                   leg_inertia=leg_mass * leg_length**2 / 12.0, hip_mass=0.0,
                   gravity=gravity)

    @classmethod
    def goswami(cls) -> CompassGait:
        """The compass gait of [GTE98] and Drake: point-mass legs, a 10 kg hip."""
        return cls(leg_mass=5.0, leg_length=1.0, leg_com_from_foot=0.5,
                   leg_inertia=0.0, hip_mass=10.0, gravity=9.81)

    @classmethod
    def heavy_hip(cls) -> CompassGait:
        """Uniform-rod legs (5 kg, 1 m) under a 40 kg hip: the planning examples' walker.

        Its heavy hip keeps the stance foot loaded (``F_n ≥ 0``) over a wider range of
        speeds than the Goswami walker's, so its motion primitives admit wider intervals
        of entry speeds and it can climb and descend blocks of a few centimetres.
        """
        return cls(leg_mass=5.0, leg_length=1.0, leg_com_from_foot=0.5,
                   leg_inertia=5.0 / 12.0, hip_mass=40.0, gravity=9.81)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    # -- derived constants ---------------------------------------------------------
    @property
    def leg_com_from_hip(self) -> float:
        """``b = l − a``, the distance from the hip to a leg's centre of mass [m]."""
        return self.leg_length - self.leg_com_from_foot

    @property
    def total_mass(self) -> float:
        return 2.0 * self.leg_mass + self.hip_mass

    @property
    def B(self) -> np.ndarray:  # noqa: N802 - the textbook's name
        return B.copy()

    # -- equations of motion (1.9) -------------------------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q)`` of (1.9), shape ``q.shape[:-1] + (2, 2)``.

        ``M11 = I1 + I2 + m_H l² + m (l² + b² + 2 l b cos q2)``,
        ``M12 = I2 + m (b² + l b cos q2)``, ``M22 = I2 + m b²`` (docs/theory.md §3.2).
        """
        m, l, a, b = self.leg_mass, self.leg_length, self.leg_com_from_foot, self.leg_com_from_hip
        i1, i2, mh = self.leg_inertia + m * a * a, self.leg_inertia, self.hip_mass
        c2 = np.cos(np.asarray(q, dtype=float)[..., 1])
        out = np.empty((*c2.shape, 2, 2))
        out[..., 0, 0] = i1 + i2 + mh * l * l + m * (l * l + b * b + 2.0 * l * b * c2)
        out[..., 0, 1] = out[..., 1, 0] = i2 + m * (b * b + l * b * c2)
        out[..., 1, 1] = i2 + m * b * b
        return out

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``C(q, q̇)`` of (1.9): ``h [[−2 q̇2, −q̇2], [q̇1, 0]]`` with ``h = m l b sin q2``."""
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        h = self.leg_mass * self.leg_length * self.leg_com_from_hip * np.sin(q[..., 1])
        h = np.broadcast_to(h, np.broadcast_shapes(q.shape, dq.shape)[:-1])
        out = np.zeros((*h.shape, 2, 2))
        out[..., 0, 0] = -2.0 * h * dq[..., 1]
        out[..., 0, 1] = -h * dq[..., 1]
        out[..., 1, 0] = h * dq[..., 0]
        return out

    def gravity_vector(self, q: np.ndarray) -> np.ndarray:
        """``G(q) = ∂V/∂q`` of (1.9), shape ``q.shape``."""
        m, l, a, b = self.leg_mass, self.leg_length, self.leg_com_from_foot, self.leg_com_from_hip
        g, mh = self.gravity, self.hip_mass
        q = np.asarray(q, dtype=float)
        c1, c12 = np.cos(q[..., 0]), np.cos(q[..., 0] + q[..., 1])
        out = np.empty(q.shape)
        out[..., 0] = m * g * a * c1 + mh * g * l * c1 + m * g * (l * c1 + b * c12)
        out[..., 1] = m * g * b * c12
        return out

    def accelerations(self, q: np.ndarray, dq: np.ndarray, u: float | np.ndarray = 0.0
                      ) -> np.ndarray:
        """``q̈ = M⁻¹ (B u − C q̇ − G)``, broadcasting over leading axes."""
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        rhs = -np.einsum("...ij,...j->...i", self.coriolis(q, dq), dq) - self.gravity_vector(q)
        rhs = rhs + np.multiply.outer(np.asarray(u, dtype=float), B)
        return np.linalg.solve(self.mass_matrix(q), rhs[..., None])[..., 0]

    def vector_field(self):
        """A fast scalar right-hand side ``f(x, u) -> (q̈1, q̈2)`` for the integrator.

        Written out with :mod:`math` on floats: the simulator calls it tens of
        thousands of times per second, where numpy's per-call overhead would dominate.
        It is the same (1.9) as :meth:`accelerations` (a test checks it).
        """
        m, l, b = self.leg_mass, self.leg_length, self.leg_com_from_hip
        a, g, mh = self.leg_com_from_foot, self.gravity, self.hip_mass
        i1, i2 = self.leg_inertia + m * a * a, self.leg_inertia
        k11 = i1 + i2 + mh * l * l + m * (l * l + b * b)
        k12 = i2 + m * b * b
        mlb = m * l * b
        g1 = g * (m * a + mh * l + m * l)
        g2 = m * g * b
        cos, sin = math.cos, math.sin

        def f(q1: float, q2: float, dq1: float, dq2: float, u: float) -> tuple[float, float]:
            c2, s2 = cos(q2), sin(q2)
            c12 = cos(q1 + q2)
            m11 = k11 + 2.0 * mlb * c2
            m12 = k12 + mlb * c2
            h = mlb * s2
            r1 = h * (2.0 * dq2 * dq1 + dq2 * dq2) - g1 * cos(q1) - g2 * c12
            r2 = u - h * dq1 * dq1 - g2 * c12
            det = m11 * k12 - m12 * m12
            return (k12 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det

        return f

    # -- energies --------------------------------------------------------------------
    def kinetic_energy(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``½ q̇ᵀ M(q) q̇`` [J]."""
        dq = np.asarray(dq, dtype=float)
        return 0.5 * np.einsum("...i,...ij,...j->...", dq, self.mass_matrix(q), dq)

    def potential_energy(self, q: np.ndarray, stance_foot_height: float | np.ndarray = 0.0
                         ) -> np.ndarray:
        """``V(q)`` [J], zero with every mass at the stance foot's height."""
        m, l, a, b = self.leg_mass, self.leg_length, self.leg_com_from_foot, self.leg_com_from_hip
        q = np.asarray(q, dtype=float)
        s1, s12 = np.sin(q[..., 0]), np.sin(q[..., 0] + q[..., 1])
        v = self.gravity * (m * a * s1 + self.hip_mass * l * s1 + m * (l * s1 + b * s12))
        return v + self.gravity * self.total_mass * np.asarray(stance_foot_height)

    def energy(self, q: np.ndarray, dq: np.ndarray,
               stance_foot_height: float | np.ndarray = 0.0) -> np.ndarray:
        """Total mechanical energy ``K + V`` [J]."""
        return self.kinetic_energy(q, dq) + self.potential_energy(q, stance_foot_height)

    # -- kinematics -------------------------------------------------------------------
    def points(self, q: np.ndarray, stance_foot: np.ndarray = (0.0, 0.0)) -> dict[str, np.ndarray]:
        """World positions of the stance foot, hip, swing foot and the two leg COMs.

        Args:
            q: configurations, shape ``(..., 2)``.
            stance_foot: world position ``(x, y)`` of the stance foot [m], broadcastable.
        Returns:
            name → array of shape ``(..., 2)`` (world x forward, y up).
        """
        l, a, b = self.leg_length, self.leg_com_from_foot, self.leg_com_from_hip
        q = np.asarray(q, dtype=float)
        e1 = _unit(q[..., 0])
        e12 = _unit(q[..., 0] + q[..., 1])
        foot = np.broadcast_to(np.asarray(stance_foot, dtype=float), e1.shape)
        rel = {
            "stance_foot": np.zeros_like(e1),
            "stance_com": a * e1,
            "hip": l * e1,
            "swing_com": l * e1 + b * e12,
            "swing_foot": l * (e1 + e12),
        }
        return {k: foot + seed_to_world(v) for k, v in rel.items()}

    def jacobians(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """``∂r/∂q`` in the world frame for each point of :meth:`points`, shape ``(..., 2, 2)``.

        Rows are (x, y), columns (q1, q2). Velocities are ``J q̇`` plus the stance
        foot's own velocity (zero in swing).
        """
        l, a, b = self.leg_length, self.leg_com_from_foot, self.leg_com_from_hip
        q = np.asarray(q, dtype=float)
        d1 = _unit_derivative(q[..., 0])
        d12 = _unit_derivative(q[..., 0] + q[..., 1])
        zero = np.zeros_like(d1)
        cols = {
            "stance_foot": (zero, zero),
            "stance_com": (a * d1, zero),
            "hip": (l * d1, zero),
            "swing_com": (l * d1 + b * d12, b * d12),
            "swing_foot": (l * (d1 + d12), l * d12),
        }
        return {k: np.stack([seed_to_world(c1), seed_to_world(c2)], axis=-1)
                for k, (c1, c2) in cols.items()}

    def velocities(self, q: np.ndarray, dq: np.ndarray) -> dict[str, np.ndarray]:
        """World velocities of the points of :meth:`points` with the stance foot fixed."""
        dq = np.asarray(dq, dtype=float)
        return {k: np.einsum("...ij,...j->...i", jac, dq) for k, jac in self.jacobians(q).items()}

    def angular_momentum(self, q: np.ndarray, dq: np.ndarray, about: np.ndarray,
                         stance_foot: np.ndarray = (0.0, 0.0),
                         stance_foot_velocity: np.ndarray = (0.0, 0.0),
                         bodies: tuple[str, ...] = ("stance_leg", "hip", "swing_leg"),
                         ) -> np.ndarray:
        """Angular momentum about the world point ``about`` [kg·m²/s], world z (out of page).

        Computed from the bodies' positions and velocities, ``Σ m (r − p) × v + I_c ω``,
        so it checks the equations of motion independently of how they were derived.
        ``bodies`` selects a subset: ``"stance_leg"``, ``"hip"``, ``"swing_leg"``.
        """
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        pts = self.points(q, stance_foot)
        vel = self.velocities(q, dq)
        v0 = np.asarray(stance_foot_velocity, dtype=float)
        p = np.asarray(about, dtype=float)
        # In the mirrored world frame a counter-clockwise seed rotation is clockwise.
        omega = {"stance_leg": -dq[..., 0], "swing_leg": -(dq[..., 0] + dq[..., 1])}
        parts = {"stance_leg": ("stance_com", self.leg_mass),
                 "hip": ("hip", self.hip_mass),
                 "swing_leg": ("swing_com", self.leg_mass)}
        total = np.zeros(np.broadcast_shapes(q.shape, dq.shape)[:-1])
        for body in bodies:
            point, mass = parts[body]
            r = pts[point] - p
            v = vel[point] + v0
            total = total + mass * (r[..., 0] * v[..., 1] - r[..., 1] * v[..., 0])
            if body in omega:
                total = total + self.leg_inertia * omega[body]
        return total


def seed_to_world(xy: np.ndarray) -> np.ndarray:
    """Mirror seed-frame vectors ``(..., 2)`` into the world frame (x forward, y up).

    These signs make the walker advance towards −x (docs/theory.md §2.2); the world frame,
    Drake's and the viewer's, has x pointing forward. This is the only place where the
    two frames meet.
    """
    xy = np.asarray(xy, dtype=float)
    return np.stack([-xy[..., 0], xy[..., 1]], axis=-1)


def _unit(angle: np.ndarray) -> np.ndarray:
    return np.stack([np.cos(angle), np.sin(angle)], axis=-1)


def _unit_derivative(angle: np.ndarray) -> np.ndarray:
    return np.stack([-np.sin(angle), np.cos(angle)], axis=-1)


# -- Drake's absolute-angle convention (docs/theory.md §2.3) -------------------------------------
def to_drake(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Seed ``(q, q̇)`` → Drake's ``[θ_st, θ_sw, θ̇_st, θ̇_sw]``, shape ``(..., 4)``.

    ``θ_st = q1 − π/2``, ``θ_sw = q1 + q2 + π/2`` wrapped into ``[−π, π)``,
    ``θ̇_st = q̇1``, ``θ̇_sw = q̇1 + q̇2``. Angles are from the vertical, walking to +x.
    """
    q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
    st = q[..., 0] - np.pi / 2
    sw = _wrap(q[..., 0] + q[..., 1] + np.pi / 2, -np.pi)
    return np.stack([st, sw, dq[..., 0], dq[..., 0] + dq[..., 1]], axis=-1)


def from_drake(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drake's ``[θ_st, θ_sw, θ̇_st, θ̇_sw]`` → seed ``(q, q̇)``, with ``q2`` in ``[−2π, 0)``."""
    x = np.asarray(x, dtype=float)
    if x.shape[-1] != 4:
        raise ValueError("a Drake state has 4 entries [θ_st, θ_sw, θ̇_st, θ̇_sw], "
                         f"got shape {x.shape}")
    q1 = x[..., 0] + np.pi / 2
    q2 = _wrap(x[..., 1] - x[..., 0] - np.pi, -2.0 * np.pi)
    return (np.stack([q1, q2], axis=-1),
            np.stack([x[..., 2], x[..., 3] - x[..., 2]], axis=-1))


def _wrap(angle: np.ndarray, low: float) -> np.ndarray:
    """Wrap into ``[low, low + 2π)``."""
    return low + np.mod(angle - low, 2.0 * np.pi)
