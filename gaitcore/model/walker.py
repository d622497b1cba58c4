"""The general planar walker: a tree of rigid links on a point stance foot.

One convention for every walker (docs/theory.md §4.1): link 0 is the *root*, the
stance-side link that pivots on the stance foot (its frame origin); ``q[0]`` is its
absolute angle, counter-clockwise from the model frame's x axis, and every other ``q[i]``
is link ``i``'s angle relative to its parent (``θ_i = θ_parent + joint_offset_i + q_i``).
The model frame is the one in which angles turn counter-clockwise; world positions (x
forward, y up) are its mirror image through :func:`~gaitcore.model.compass.seed_to_world`,
as for :class:`~gaitcore.model.compass.CompassGait`, whose coordinates are exactly this
convention's two-link instance (:func:`as_walker`).

The numpy methods broadcast over leading axes like CompassGait's; :meth:`Walker.kernel_data`
hands the same model to the compiled kernels of :mod:`gaitcore.model.kernels`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from gaitcore.model import rigid_body as rb
from gaitcore.model.compass import CompassGait, seed_to_world
from gaitcore.model.kernels import CX, CY, INERTIA, JPHI, MASS, K
from gaitcore.model.walker_checks import check_links, check_mirror, check_points


@dataclass(frozen=True)
class Link:
    """One rigid link and the revolute joint to its parent.

    Attributes:
        name: unique name.
        parent: index of the parent link, ``-1`` for the root (the stance-foot pivot).
        joint: joint position in the parent's frame [m] (ignored for the root).
        joint_offset: angle added to the joint coordinate, ``θ = θ_parent + offset + q`` [rad].
        com: centre of mass in this link's frame [m].
        mass: [kg], ≥ 0.
        inertia: about the centre of mass [kg·m²], ≥ 0.
        armature: reflected rotor inertia on this joint, added to ``M``'s diagonal [kg·m²].
        actuated: a motor drives this joint (the root's pivot never is).
        torque_limit: motor torque bound [N·m], ``None`` for unlimited.
        joint_name: the joint's name (e.g. from a URDF); defaults to the link's.
    """

    name: str
    parent: int
    com: tuple[float, float]
    mass: float
    inertia: float
    joint: tuple[float, float] = (0.0, 0.0)
    joint_offset: float = 0.0
    armature: float = 0.0
    actuated: bool = False
    torque_limit: float | None = None
    joint_name: str = ""


class KernelData(NamedTuple):
    """The arrays and indices the kernels of :mod:`gaitcore.model.kernels` take.

    Points are ``(link, px, py)`` in the link's frame, for ``point_state``; the stance
    foot is always the root's origin ``(0, 0.0, 0.0)``. ``actuated[j]`` is the joint
    (coordinate) motor ``j`` drives, so ``B[actuated[j], j] = 1``.
    """

    parent: np.ndarray          # int64[n]
    geom: np.ndarray            # float64[n, K]
    gravity: float              # g [m/s²]
    B: np.ndarray               # float64[n, m]
    torque_limit: np.ndarray    # float64[m] [N·m], inf when unlimited
    actuated: np.ndarray        # int64[m]
    swing_link: int
    swing_px: float
    swing_py: float
    hip_link: int
    hip_px: float
    hip_py: float
    stance_link: int
    stance_px: float
    stance_py: float
    mirror: np.ndarray          # int64[n]
    mirror_offset: np.ndarray   # float64[n] [rad]


@dataclass(frozen=True, eq=False)
class Walker:
    """A planar walker with point feet, validated at construction.

    Attributes:
        name: a label.
        links: the links, parents before children, link 0 the root.
        points: named points ``name → (link index, x, y)`` in the link's frame; must
            include ``"swing_foot"`` and ``"hip"``; ``"stance_foot"`` is the root's origin.
        gravity: ``g`` [m/s²], > 0.
        mirror: the body that was link ``i`` becomes link ``mirror[i]`` after a foot strike
            (an involution; ``mirror[0]`` is the swing foot's link).
        mirror_offset: ``θ⁺[mirror[i]] = θ⁻[i] + mirror_offset[i]`` [rad]: the angle
            between the two frames a body has as a stance-side and as a swing-side link.
    """

    name: str
    links: tuple[Link, ...]
    points: Mapping[str, tuple[int, float, float]]
    gravity: float = 9.81
    mirror: tuple[int, ...] | None = None
    mirror_offset: tuple[float, ...] | None = None
    _parent: np.ndarray = field(init=False, repr=False)
    _geom: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        links = tuple(self.links) if isinstance(self.links, (list, tuple)) else self.links
        object.__setattr__(self, "links", links)
        parent, geom = check_links(links)
        if isinstance(self.gravity, bool) or not isinstance(self.gravity, (int, float)) \
                or not math.isfinite(self.gravity) or self.gravity <= 0:
            raise ValueError(f"gravity must be a finite number > 0, got {self.gravity!r}")
        object.__setattr__(self, "gravity", float(self.gravity))
        object.__setattr__(self, "points", check_points(self.points, links))
        object.__setattr__(self, "_parent", parent)
        object.__setattr__(self, "_geom", geom)
        _check_positive_definite(self)
        if self.mirror is not None or self.mirror_offset is not None:
            mirror, offset = check_mirror(self.mirror, self.mirror_offset, len(links),
                                          self.points["swing_foot"][0])
            object.__setattr__(self, "mirror", mirror)
            object.__setattr__(self, "mirror_offset", offset)
            _check_mirror_symmetry(self)

    # -- structure ---------------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of coordinates (= links)."""
        return len(self.links)

    @property
    def parent(self) -> np.ndarray:
        return self._parent.copy()

    @property
    def geom(self) -> np.ndarray:
        """``float64[n, K]`` link parameters, columns as in :mod:`gaitcore.model.kernels`."""
        return self._geom.copy()

    @property
    def actuated(self) -> tuple[int, ...]:
        return tuple(i for i, link in enumerate(self.links) if link.actuated)

    @property
    def B(self) -> np.ndarray:  # noqa: N802 - the textbook's name
        """``float64[n, m]``: column ``j`` puts motor ``j``'s torque on its joint coordinate."""
        out = np.zeros((self.n, len(self.actuated)))
        for j, i in enumerate(self.actuated):
            out[i, j] = 1.0
        return out

    @property
    def torque_limits(self) -> np.ndarray:
        return np.array([math.inf if self.links[i].torque_limit is None
                         else self.links[i].torque_limit for i in self.actuated])

    @property
    def total_mass(self) -> float:
        return float(self._geom[:, MASS].sum())

    def kernel_data(self) -> KernelData:
        """The arrays the compiled kernels take, and the indices the simulator needs."""
        if self.mirror is None:
            raise ValueError(f"walker {self.name!r} has no mirror data: it cannot relabel "
                             "stance and swing at a foot strike")
        sw, hip = self.points["swing_foot"], self.points["hip"]
        return KernelData(self.parent, self.geom, self.gravity, self.B, self.torque_limits,
                          np.array(self.actuated, dtype=np.int64),
                          sw[0], sw[1], sw[2], hip[0], hip[1], hip[2], 0, 0.0, 0.0,
                          np.array(self.mirror, dtype=np.int64),
                          np.array(self.mirror_offset, dtype=float))

    # -- equations of motion (docs/theory.md §4.2) ---------------------------------
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q)``, shape ``q.shape[:-1] + (n, n)`` [kg·m²]."""
        return rb.mass_matrix(self._parent, self._geom, self._q(q))

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``C(q, q̇)`` (Christoffel form: ``Ṁ − 2C`` skew), shape ``(..., n, n)``."""
        return rb.coriolis(self._parent, self._geom, self._q(q), self._q(dq))

    def gravity_vector(self, q: np.ndarray) -> np.ndarray:
        """``G(q) = ∂V/∂q``, shape ``(..., n)`` [N·m]."""
        return rb.gravity_vector(self._parent, self._geom, self.gravity, self._q(q))

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``h = C q̇ + G``, shape ``(..., n)`` [N·m]."""
        return rb.bias(self._parent, self._geom, self.gravity, self._q(q), self._q(dq))

    def accelerations(self, q: np.ndarray, dq: np.ndarray, u: np.ndarray | float = 0.0
                      ) -> np.ndarray:
        """``q̈ = M⁻¹ (B u − h)``; ``u`` broadcasts to ``(..., m)``."""
        q, dq = self._q(q), self._q(dq)
        lead = np.broadcast_shapes(q.shape, dq.shape)[:-1]
        u = np.broadcast_to(np.asarray(u, dtype=float), (*lead, len(self.actuated)))
        return rb.accelerations(self._parent, self._geom, self.gravity, self.B, q, dq, u)

    def stance_force(self, q: np.ndarray, dq: np.ndarray, u: np.ndarray | float = 0.0
                     ) -> np.ndarray:
        """Ground reaction on the stance foot (world frame, ``(..., 2)``) [N]: the total mass
        times the COM acceleration under ``u``, plus the weight. ``F_y < 0`` lifts the foot."""
        q, dq = self._q(q), self._q(dq)
        lead = np.broadcast_shapes(q.shape, dq.shape)[:-1]
        u = np.broadcast_to(np.asarray(u, dtype=float), (*lead, len(self.actuated)))
        f = rb.stance_force(self._parent, self._geom, self.gravity, self.B, q, dq, u)
        return seed_to_world(f)

    # -- kinematics (world frame) -------------------------------------------------------
    def points_world(self, q: np.ndarray, names: tuple[str, ...],
                     stance_foot: npt.ArrayLike = (0.0, 0.0)) -> np.ndarray:
        """World positions of named points, shape ``(..., len(names), 2)``."""
        link, local = self._point_arrays(names)
        r = rb.points(self._parent, self._geom, self._q(q), link, local)
        return np.asarray(stance_foot, dtype=float)[..., None, :] + seed_to_world(r)

    def point_jacobians(self, q: np.ndarray, names: tuple[str, ...]) -> np.ndarray:
        """World Jacobians ``∂r/∂q`` of named points, shape ``(..., len(names), 2, n)``."""
        link, local = self._point_arrays(names)
        jac = rb.jacobians(self._parent, self._geom, self._q(q), link, local)
        return jac * np.array([-1.0, 1.0])[:, None]

    def points_of(self, q: np.ndarray, stance_foot: npt.ArrayLike = (0.0, 0.0)
                  ) -> dict[str, np.ndarray]:
        """Every named point's world position, name → ``(..., 2)``."""
        names = tuple(self.points)
        r = self.points_world(q, names, stance_foot)
        return {name: r[..., j, :] for j, name in enumerate(names)}

    def jacobians(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """Every named point's world Jacobian, name → ``(..., 2, n)``."""
        names = tuple(self.points)
        jac = self.point_jacobians(q, names)
        return {name: jac[..., j, :, :] for j, name in enumerate(names)}

    def velocities(self, q: np.ndarray, dq: np.ndarray) -> dict[str, np.ndarray]:
        """Every named point's world velocity with the stance foot fixed."""
        dq = self._q(dq)
        return {k: np.einsum("...ij,...j->...i", j, dq) for k, j in self.jacobians(q).items()}

    def com(self, q: np.ndarray, stance_foot: npt.ArrayLike = (0.0, 0.0)) -> np.ndarray:
        """World position of the whole walker's centre of mass, ``(..., 2)``."""
        r = rb.points(self._parent, self._geom, self._q(q), np.arange(self.n),
                      self._geom[:, [CX, CY]])
        c = np.einsum("i,...ia->...a", self._geom[:, MASS], r) / self.total_mass
        return np.asarray(stance_foot, dtype=float) + seed_to_world(c)

    def com_jacobian(self, q: np.ndarray) -> np.ndarray:
        """World Jacobian of the centre of mass, ``(..., 2, n)``."""
        jac = rb.com_jacobians(self._parent, self._geom, self._q(q))
        j = np.einsum("i,...iak->...ak", self._geom[:, MASS], jac) / self.total_mass
        return j * np.array([-1.0, 1.0])[:, None]

    # -- energy and momentum --------------------------------------------------------------
    def kinetic_energy(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``½ q̇ᵀ M q̇`` [J]."""
        dq = self._q(dq)
        return 0.5 * np.einsum("...i,...ij,...j->...", dq, self.mass_matrix(q), dq)

    def potential_energy(self, q: np.ndarray, stance_foot_height: float | np.ndarray = 0.0
                         ) -> np.ndarray:
        """``V = g Σ m_i y_i`` [J], zero with every mass at the stance foot's height."""
        r = rb.points(self._parent, self._geom, self._q(q), np.arange(self.n),
                      self._geom[:, [CX, CY]])
        v = self.gravity * np.einsum("i,...i->...", self._geom[:, MASS], r[..., 1])
        return v + self.gravity * self.total_mass * np.asarray(stance_foot_height)

    def energy(self, q: np.ndarray, dq: np.ndarray,
               stance_foot_height: float | np.ndarray = 0.0) -> np.ndarray:
        """``K + V`` [J]."""
        return self.kinetic_energy(q, dq) + self.potential_energy(q, stance_foot_height)

    def angular_momentum(self, q: np.ndarray, dq: np.ndarray, about: npt.ArrayLike,
                         stance_foot: npt.ArrayLike = (0.0, 0.0),
                         stance_foot_velocity: npt.ArrayLike = (0.0, 0.0),
                         links: tuple[int, ...] | None = None) -> np.ndarray:
        """Angular momentum about the world point ``about`` [kg·m²/s], world z (out of page).

        ``Σ_i m_i (c_i − p) × v_i + I_i ω_i`` over ``links`` (default all) from the bodies'
        positions and velocities, independently of ``M``. Armature is not included.
        """
        q, dq = self._q(q), self._q(dq)
        idx = np.arange(self.n) if links is None else np.asarray(links, dtype=int)
        local = self._geom[idx][:, [CX, CY]]
        r = rb.points(self._parent, self._geom, q, idx, local)
        jac = rb.jacobians(self._parent, self._geom, q, idx, local)
        v = np.einsum("...iak,...k->...ia", jac, dq)
        r_w = np.asarray(stance_foot, dtype=float)[..., None, :] + seed_to_world(r)
        v_w = np.asarray(stance_foot_velocity, dtype=float)[..., None, :] + seed_to_world(v)
        d = r_w - np.asarray(about, dtype=float)[..., None, :]
        omega = -np.einsum("ik,...k->...i", rb.path_mask(self._parent)[idx], dq)
        m, inertia = self._geom[idx, MASS], self._geom[idx, INERTIA]
        cross = d[..., 0] * v_w[..., 1] - d[..., 1] * v_w[..., 0]
        return np.einsum("i,...i->...", m, cross) + np.einsum("i,...i->...", inertia, omega)

    # -- extended model for the impact (docs/theory.md §4.4) ------------------------
    def extended_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M_e`` for ``q_e = [q; p_x, p_y]``, ``p`` the stance foot in the world frame."""
        me = rb.extended_mass_matrix(self._parent, self._geom, self._q(q))
        flip = np.ones(self.n + 2)
        flip[self.n] = -1.0
        return me * flip[:, None] * flip[None, :]

    def extended_swing_jacobian(self, q: np.ndarray) -> np.ndarray:
        """``J_e = [J_swing, I₂]`` (world), shape ``(..., 2, n + 2)``."""
        jac = self.point_jacobians(q, ("swing_foot",))[..., 0, :, :]
        eye = np.broadcast_to(np.eye(2), (*jac.shape[:-2], 2, 2))
        return np.concatenate([jac, eye], axis=-1)

    def relabel(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Swap stance and swing: ``θ⁺[mirror[i]] = θ⁻[i] + mirror_offset[i]``, ``ω`` alike."""
        if self.mirror is None:
            raise ValueError(f"walker {self.name!r} has no mirror data")
        q, dq = self._q(q), self._q(dq)
        mask = rb.path_mask(self._parent)
        phi = self._geom[:, JPHI]
        theta = np.einsum("ik,...k->...i", mask, q) + mask @ phi
        omega = np.einsum("ik,...k->...i", mask, dq)
        perm = np.argsort(self.mirror)  # new link j was old link perm[j]
        theta_new = theta[..., perm] + np.asarray(self.mirror_offset)[perm]
        omega_new = omega[..., perm]
        inv = np.linalg.inv(mask)
        return (np.einsum("ki,...i->...k", inv, theta_new - mask @ phi),
                np.einsum("ki,...i->...k", inv, omega_new))

    # -- helpers ----------------------------------------------------------------------------
    def _q(self, q: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.ndim == 0 or q.shape[-1] != self.n:
            raise ValueError(f"a configuration of walker {self.name!r} has {self.n} entries "
                             f"(last axis), got shape {q.shape}")
        return q

    def _point_arrays(self, names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        unknown = [n for n in names if n not in self.points]
        if unknown:
            raise ValueError(f"unknown point(s) {unknown} of walker {self.name!r}; "
                             f"known: {sorted(self.points)}")
        rows = [self.points[n] for n in names]
        return (np.array([r[0] for r in rows], dtype=int),
                np.array([[r[1], r[2]] for r in rows], dtype=float))


def _check_positive_definite(walker: Walker) -> None:
    q = np.linspace(0.3, 1.1, walker.n)
    m = walker.mass_matrix(q)
    if not np.all(np.isfinite(m)) or np.linalg.eigvalsh(m)[0] <= 1e-12 * max(1.0, m.max()):
        raise ValueError(f"links: M(q) of walker {walker.name!r} is singular: some joint "
                         "moves neither mass, inertia nor armature")


def _check_mirror_symmetry(walker: Walker) -> None:
    """Relabelling must map the walker onto itself: the same motion pinned at the other
    foot has the same kinetic energy, the same potential energy up to the change of
    stance-foot height, and the new swing foot is the old stance foot."""
    rng = np.random.default_rng(0)
    q, dq = rng.uniform(-1.0, 1.0, (2, walker.n))
    q_new, dq_new = walker.relabel(q, dq)
    # The same motion with the swing foot pinned instead: the stance foot moves at −v_swing.
    v_swing = walker.point_jacobians(q, ("swing_foot",))[0] @ dq * np.array([-1.0, 1.0])
    dq_e = np.concatenate([dq, -v_swing])
    k0 = 0.5 * dq_e @ rb.extended_mass_matrix(walker._parent, walker._geom, q) @ dq_e
    k1 = walker.kinetic_energy(q_new, dq_new)
    foot = walker.points_world(q, ("swing_foot",))[0]
    v0 = walker.potential_energy(q)
    v1 = walker.potential_energy(q_new, stance_foot_height=foot[1])
    back = walker.points_world(q_new, ("swing_foot",), stance_foot=foot)[0]
    scale = max(1.0, abs(k0), abs(v0))
    if abs(k1 - k0) > 1e-9 * scale or abs(v1 - v0) > 1e-9 * scale \
            or np.abs(back).max() > 1e-9 * max(1.0, np.abs(foot).max()):
        raise ValueError(f"mirror: relabelling does not map walker {walker.name!r} onto "
                         "itself (the legs are not mirror images under mirror and "
                         "mirror_offset)")


def as_walker(model: CompassGait | Walker) -> Walker:
    """The general instance of a compass gait (a :class:`Walker` passes through).

    Link 0 is the stance leg (foot at its origin, hip at ``(l, 0)``), carrying the hip
    mass lumped into one rigid body; link 1 the swing leg, frame at the hip pointing to
    its foot, so ``q`` is exactly the compass coordinates (``q2 = −π`` legs together).
    """
    if isinstance(model, Walker):
        return model
    if not isinstance(model, CompassGait):
        raise ValueError(f"model must be a CompassGait or a Walker, got {type(model).__name__}")
    m, mh, l, a = model.leg_mass, model.hip_mass, model.leg_length, model.leg_com_from_foot
    b, ic = model.leg_com_from_hip, model.leg_inertia
    c = (m * a + mh * l) / (m + mh)
    stance = Link("stance_leg", -1, com=(c, 0.0), mass=m + mh,
                  inertia=ic + m * (a - c) ** 2 + mh * (l - c) ** 2, joint_name="stance_foot")
    swing = Link("swing_leg", 0, com=(b, 0.0), mass=m, inertia=ic, joint=(l, 0.0),
                 actuated=True, joint_name="hip")
    points = {"stance_foot": (0, 0.0, 0.0), "stance_com": (0, a, 0.0), "hip": (0, l, 0.0),
              "swing_com": (1, b, 0.0), "swing_foot": (1, l, 0.0)}
    return Walker("compass", (stance, swing), points, gravity=model.gravity,
                  mirror=(1, 0), mirror_offset=(-math.pi, math.pi))


assert K == 8  # geom's columns, as :mod:`gaitcore.model.kernels` documents them
