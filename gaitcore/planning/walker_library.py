"""Motion primitives for any walker: impact-invariant Bézier HZD steps between foot
configurations [MU13; WGC07 §6.3] (docs/theory.md §11.6, §13.6).

The compass gait's configuration (both feet on the ground) fixes its joints; a walker with
more joints needs a posture too. For every configuration ``(step_length, height_change)``
this module fixes one pre-impact posture ``q⁻`` and one velocity direction ``v``
(``c v = 1``): on flat ground those of the gait optimiser's periodic gait for that step
length (:func:`~gaitcore.vhc.optimize.optimize_gait`, each search warm-started from the
previous, shorter step's optimum), and for a height change the nearest posture (least
change of every joint, the landing leg's hip-to-foot length kept) that puts the swing
foot on the raised or lowered foothold.

A primitive ``(a → b)`` leaves ``a``'s impact on its manifold and ends at ``b``'s posture
and direction (:func:`~gaitcore.vhc.gait_design.transition_constraint`), so every pair
that may follow each other is impact-invariant and ``δ`` depends on ``b`` alone. Its inner
Bézier columns are those of the optimal gaits: the straight line between its second and
second-last column plus the optimal gaits' deviation from theirs (the mean of ``a``'s and
``b``'s), scaled by each of ``spec.shapes`` — more or less bend (a knee's flexion, a
leg's swing), hence more or less energy put back, which gives the planner its choice of
speeds. Each primitive keeps its ``Γ, Ψ``, admissible interval (every motor's torque
limit, the normal force, friction) and ``δ``: the interval index, the backward recursion,
the viability map and the planners work on it unchanged.

For rough ground (docs/theory.md §11.6b) a primitive may be raised in degree, leave and
reach its impacts without curvature (friction no longer bounds its entry speed right
after the impact) and be reshaped, least, to keep the stance link turning forward.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import least_squares, linprog

from gaitcore.model.walker import Walker
from gaitcore.planning.gait_cache import gait_key, load_gaits, store_gaits
from gaitcore.planning.library import (
    MAX_CONFIGURATIONS,
    TABLE,
    PrimitiveLibrary,
    analyse_all,
    assemble,
    touchdown_from,
)
from gaitcore.vhc.gait_design import design_of, transition_constraint
from gaitcore.vhc.hzd import hybrid_zero_dynamics
from gaitcore.vhc.hzd_interval import hzd_admissible_interval
from gaitcore.vhc.invariance import strike
from gaitcore.vhc.optimize import GaitLimits, optimize_gait
from gaitcore.vhc.outputs import VirtualConstraint
from gaitcore.vhc.zero_dynamics import SingularConstraintError

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class GaitLibrarySpec:
    """How to build a library for a general walker.

    Attributes:
        step_lengths: horizontal foot displacements [m], strictly increasing, > 0.
        height_changes: vertical foot displacements [m], strictly increasing.
        shapes: one primitive each per pair of configurations: a number scales the
            optimal gaits' inner bend; a pair ``(bend, lean)`` also leans the torso
            forward by ``lean`` [rad] through the inner columns (the stance hip turns by
            ``lean``, the swing hip back by as much: the swing thigh keeps its angle).
            A forward lean keeps the centre of mass ahead of the stance foot longer,
            which gravity turns into speed; a backward lean brakes.
        speed: the optimiser's target speed [m/s] (None: free).
        limits: the optimiser's limits (friction, clearance, torque).
        mu: friction coefficient of the primitives' intervals (None: not checked).
        min_normal_force: least stance normal force [N] (None: not checked).
        torque_limit: ``|u_j|`` bound of the intervals [N·m] (None: the walker's own).
        grid: zero-dynamics grid points per primitive.
        min_step_length: the simulator's guard ignores the swing foot until it is this
            far ahead of the stance foot [m].
        degree: Bézier degree of every output of the optimal gaits.
        elevation: the primitives' degree is ``degree + elevation`` (≥ 0): each is
            designed at ``degree`` and raised exactly (the same curve), which leaves more
            inner columns free between the impact's two and the end's two for
            ``stance_rate`` to reshape.
        smooth_ends: ``"start"`` sets ``α₂ = 2α₁ − α₀``, ``"end"`` sets
            ``α_{M−2} = 2α_{M−1} − α_M``: the outputs leave the impact (reach the next)
            without curvature in the phase. Else a primitive between unlike
            configurations bends sharply there, and the joints' acceleration at high
            speed pulls the stance foot sideways beyond friction (or off the ground)
            right after the impact or just before the next.
        pairs: explicit configurations instead of the grid (not supported: None).
        hip_drop: for a step down, the pre-impact hip is drawn to the flat posture's
            hip lowered by this share of the drop, in [0, 1] (the stance knee bends
            instead of the walker pitching forward to reach down). 0 moves every joint
            least, as before; a step up always draws the hip up with the foothold.
        stance_rate: None, or the least rate ``dq[0]/dθ`` [–] (> 0) the stance link keeps
            in a primitive whose designed path would turn it back: its inner columns are
            changed least to keep it (:func:`stance_link_forward`); None leaves such a
            primitive infeasible.
    """

    step_lengths: tuple[float, ...] = (0.3, 0.35, 0.4)
    height_changes: tuple[float, ...] = (-0.05, -0.025, 0.0, 0.025, 0.05)
    shapes: tuple[float, ...] = (1.0, 0.5, 1.5)
    speed: float | None = None
    limits: GaitLimits = field(default_factory=GaitLimits)
    mu: float | None = 0.6
    min_normal_force: float | None = 0.0
    torque_limit: float | None = None
    grid: int = 401
    min_step_length: float = 0.05
    degree: int = 5
    pairs: None = None
    hip_drop: float = 0.0
    stance_rate: float | None = None
    elevation: int = 0
    smooth_ends: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("step_lengths", "height_changes"):
            arr = np.asarray(getattr(self, name), dtype=float)
            if arr.ndim != 1 or arr.size < 1 or not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be a non-empty list of finite numbers")
            if np.any(np.diff(arr) <= 0):
                raise ValueError(f"{name} must be strictly increasing, got {arr.tolist()}")
            object.__setattr__(self, name, tuple(float(v) for v in arr))
        if min(self.step_lengths) <= 0:
            raise ValueError("step_lengths must all be > 0")
        object.__setattr__(self, "shapes", _shapes(self.shapes))
        if not (isinstance(self.hip_drop, (int, float)) and 0.0 <= self.hip_drop <= 1.0):
            raise ValueError(f"hip_drop must lie in [0, 1], got {self.hip_drop!r}")
        if not (isinstance(self.elevation, int) and 0 <= self.elevation <= 8):
            raise ValueError(f"elevation must be an integer in [0, 8], got {self.elevation!r}")
        if isinstance(self.smooth_ends, list):
            object.__setattr__(self, "smooth_ends", tuple(self.smooth_ends))
        ends = self.smooth_ends
        if not (isinstance(ends, tuple) and set(ends) <= {"start", "end"}
                and len(set(ends)) == len(ends)):
            raise ValueError(f"smooth_ends must hold 'start' and/or 'end' once, got {ends!r}")
        if self.degree + self.elevation - 3 <= len(ends):
            raise ValueError(f"smooth_ends {ends!r} leaves no inner column free at degree "
                             f"{self.degree + self.elevation}: raise elevation")
        r = self.stance_rate
        if r is not None and not (isinstance(r, (int, float)) and math.isfinite(r)
                                  and 0.0 < r < 1.0):
            raise ValueError(f"stance_rate must be None or a number in (0, 1), got {r!r}")
        n = len(self.step_lengths) * len(self.height_changes)
        if n > MAX_CONFIGURATIONS:
            raise ValueError(f"at most {MAX_CONFIGURATIONS} configurations, got {n}")
        if not (isinstance(self.grid, int) and 51 <= self.grid <= 5001):
            raise ValueError(f"grid must be an integer in [51, 5001], got {self.grid!r}")
        if not (isinstance(self.degree, int) and self.degree >= 4):
            raise ValueError(f"degree must be an integer ≥ 4, got {self.degree!r}")
        if not isinstance(self.limits, GaitLimits):
            raise ValueError("limits must be a GaitLimits")
        if self.pairs is not None:
            raise ValueError("pairs: a general walker's library takes the grid only")

    @property
    def primitive_degree(self) -> int:
        """The primitives' Bézier degree."""
        return self.degree + self.elevation

    @property
    def configurations(self) -> np.ndarray:
        """``(step_length, height_change)`` of every configuration, shape ``(C, 2)``."""
        lengths, heights = np.meshgrid(self.step_lengths, self.height_changes, indexing="ij")
        return np.column_stack([lengths.ravel(), heights.ravel()])

    def to_dict(self) -> dict:
        out = {k: getattr(self, k) for k in ("step_lengths", "height_changes", "shapes",
                                             "speed", "mu", "min_normal_force",
                                             "torque_limit", "grid", "min_step_length",
                                             "degree", "hip_drop")}
        # The new choices' defaults are left out: older specs read and hash the same.
        if self.stance_rate is not None:
            out["stance_rate"] = self.stance_rate
        if self.elevation:
            out["elevation"] = self.elevation
        if self.smooth_ends:
            out["smooth_ends"] = list(self.smooth_ends)
        lim = self.limits
        out["limits"] = {"mu": lim.mu, "min_clearance": lim.min_clearance,
                         "torque_limits": lim.torque_limits, "margin": lim.margin,
                         "max_multiplier": lim.max_multiplier, "swing_path": lim.swing_path}
        return out

    @classmethod
    def from_dict(cls, d: dict) -> GaitLibrarySpec:
        d = dict(d)
        lim = dict(d.pop("limits"))
        if isinstance(lim.get("torque_limits"), list):
            lim["torque_limits"] = tuple(lim["torque_limits"])
        rest: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v
                                for k, v in d.items()}
        return cls(limits=GaitLimits(**lim), **rest)


def _shapes(shapes) -> tuple:
    """``shapes`` as a tuple of floats (a bend's scaling) and ``(bend, lean)`` pairs."""
    try:
        out = tuple(float(v) if np.ndim(v) == 0 else (float(v[0]), float(v[1]))
                    for v in shapes if np.ndim(v) == 0 or len(v) == 2)
        ok = len(out) == len(shapes) and len(out) > 0 and bool(np.all(np.isfinite(
            [x for v in out for x in np.atleast_1d(v)])))
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError("shapes must be a non-empty list of finite numbers (a bend's "
                         "scaling) or (bend, lean) pairs")
    return out


@dataclass(frozen=True)
class _Posture:
    """One configuration's pre-impact posture and velocity direction, and the inner
    columns' deviation of its optimal gait from the straight line."""

    q: np.ndarray
    v: np.ndarray
    bend: np.ndarray


def _line(a: np.ndarray) -> np.ndarray:
    """The inner columns ``α_2 … α_{M−2}`` on the straight line from ``α_1`` to
    ``α_{M−1}`` (evenly spaced, as the Bézier control points are)."""
    big_m = a.shape[1] - 1
    t = (np.arange(2, big_m - 1) - 1.0) / (big_m - 2.0)
    return a[:, [1]] + (a[:, [big_m - 1]] - a[:, [1]]) * t


def _bend(vc: VirtualConstraint) -> np.ndarray:
    """``α_2 … α_{M−2}`` minus the straight line from ``α_1`` to ``α_{M−1}``."""
    a = np.asarray(vc.coefficients)
    return a[:, 2:vc.degree - 1] - _line(a)


def optimal_gaits(walker: Walker, spec: GaitLibrarySpec, progress: Progress | None = None,
                  *, cache: str | os.PathLike | None = None) -> list[VirtualConstraint]:
    """The optimiser's periodic gait for every step length, each search warm-started
    from the previous optimum (neighbouring configurations have neighbouring gaits).

    ``cache``: a directory of :mod:`~gaitcore.planning.gait_cache` entries: the gaits
    are read from it when an entry of the same inputs is there and valid, else found
    and stored in it (None: always found).
    """
    if cache is None:
        return _optimal_gaits(walker, spec, progress)
    key = gait_key(walker, spec)
    gaits = load_gaits(cache, key)
    if gaits is None or len(gaits) != len(spec.step_lengths):
        gaits = _optimal_gaits(walker, spec, progress)
        store_gaits(cache, key, gaits)
    elif progress:
        progress(len(gaits), len(spec.step_lengths))
    return gaits


def _optimal_gaits(walker: Walker, spec: GaitLibrarySpec, progress: Progress | None
                   ) -> list[VirtualConstraint]:
    gaits: list[VirtualConstraint] = []
    initial = None
    for i, length in enumerate(spec.step_lengths):
        g = optimize_gait(walker, step_length=length, speed=spec.speed, limits=spec.limits,
                          degree=spec.degree, initial=initial)
        if not g.ok and initial is not None:  # a warm start can stall: try the generic one
            g = optimize_gait(walker, step_length=length, speed=spec.speed,
                              limits=spec.limits, degree=spec.degree)
        if not g.ok or g.constraint is None:
            raise ValueError(f"walker {walker.name!r}: no periodic gait of step length "
                             f"{length} m meets the limits: {g.reason}")
        gaits.append(g.constraint)
        initial = design_of(walker, g.constraint)
        if progress:
            progress(i + 1, len(spec.step_lengths))
    return gaits


def elevated(vc: VirtualConstraint, degree: int) -> VirtualConstraint:
    """``vc`` as a Bézier curve of ``degree`` ≥ its own: the same curve
    (``α'_i = i/(M+1) α_{i−1} + (1 − i/(M+1)) α_i`` per degree raised)."""
    a = np.asarray(vc.coefficients, dtype=float)
    if degree < a.shape[1] - 1:
        raise ValueError(f"cannot lower a constraint's degree {a.shape[1] - 1} to {degree}")
    while a.shape[1] - 1 < degree:
        big_m = a.shape[1] - 1
        t = np.arange(1, big_m + 1) / (big_m + 1)
        a = np.column_stack([a[:, 0], t * a[:, :-1] + (1.0 - t) * a[:, 1:], a[:, -1]])
    return vc if a.shape == np.shape(vc.coefficients) else vc.with_coefficients(a)


def _posture(walker: Walker, vc: VirtualConstraint, length: float, height: float,
             hip_drop: float = 0.0) -> _Posture:
    """The nearest posture to ``vc``'s pre-impact one with the swing foot at
    ``(length, height)`` and the landing leg's hip-to-foot length (as near as it can
    be), the hip raised with a higher foothold and lowered by ``hip_drop`` of a lower
    one's drop; the direction and bend of ``vc``."""
    q0 = np.asarray(vc.end)
    hip0, foot0 = walker.points_world(q0, ("hip", "swing_foot"))
    reach = float(np.hypot(*(foot0 - hip0)))
    rise = 10.0 if height > 0.0 or (height < 0.0 and hip_drop > 0.0) else 0.0
    follow = 1.0 if height > 0.0 else hip_drop

    def residual(q):
        hip, foot = walker.points_world(q, ("hip", "swing_foot"))
        # The landing leg keeps its hip-to-foot length, and the hip rises with a raised
        # foothold: after the impact the new stance leg is as extended as on flat ground
        # and the hip as far behind it (else a step up starts crouched, with the hip far
        # back, and needs much more speed to get over). Down, the joints change least,
        # or the hip is held back and lowered by hip_drop of the drop (else the walker
        # pitches forward to reach down and arrives too fast).
        return np.concatenate([100.0 * (foot - [length, height]),
                               [10.0 * (np.hypot(*(foot - hip)) - reach)],
                               rise * (hip - hip0 - [0.0, follow * height]), q - q0])

    q = least_squares(residual, q0, xtol=1e-14, ftol=1e-14, gtol=1e-14).x
    target = np.array([length, height])
    for _ in range(50):  # onto the foothold exactly: least-norm Newton steps
        err = walker.points_world(q, ("swing_foot",))[0] - target
        if np.hypot(*err) <= 1e-13:
            break
        q = q - np.linalg.pinv(walker.point_jacobians(q, ("swing_foot",))[0]) @ err
    foot = walker.points_world(q, ("swing_foot",))[0]
    if np.hypot(*(foot - [length, height])) > 1e-9:
        raise ValueError(f"walker {walker.name!r} cannot put its swing foot at "
                         f"({length}, {height}) m")
    v = vc.tangent(np.asarray(vc.theta_minus))
    return _Posture(q=q, v=v / float(vc.c @ v), bend=_bend(vc))


def stance_link_forward(vc: VirtualConstraint, rate: float, first: int = 2,
                        last: int | None = None, samples: int = 201
                        ) -> VirtualConstraint | None:
    """``vc`` with its inner columns changed least (in the largest change of
    ``w α_i``, w the stance link's row of ``[H₀; c]⁻¹``) so that the stance link turns
    forward at least at ``rate`` per unit phase everywhere: ``dq₀/dθ ≥ rate`` at
    ``samples`` evenly spaced ``s``; None if no inner columns do.

    ``q₀(θ) = w h_d(θ) + w_θ θ`` is linear in the Bézier columns, and so is its slope
    ``w_θ + (M/Δθ) Σ_i (w α_{i+1} − w α_i) b_{i,M−1}(s)``: a linear programme in the
    inner columns' component along ``w`` (the impact fixes ``α₀, α₁``, the end posture
    and direction ``α_{M−1}, α_M``, so the impacts stay invariant).
    """
    a = np.array(vc.coefficients, dtype=float)
    big_m = vc.degree
    inverse = np.linalg.inv(np.vstack([vc.H0, vc.c]))
    w, w_theta = inverse[0, :-1], float(inverse[0, -1])
    p = w @ a
    s = np.linspace(0.0, 1.0, samples)
    basis = np.stack([math.comb(big_m - 1, i) * s**i * (1.0 - s) ** (big_m - 1 - i)
                      for i in range(big_m)], axis=1)                     # (S, M)
    slope = big_m / vc.span * (basis @ (np.eye(big_m + 1, k=1) - np.eye(big_m + 1))[:-1])
    inner = np.arange(first, big_m - 1 if last is None else last + 1)
    n = inner.size
    # Unknowns: the changes d of w α_inner and their bounds t (|d| ≤ t); least max t.
    cost = np.r_[np.zeros(n), 1.0]
    a_ub = np.vstack([np.hstack([-slope[:, inner], np.zeros((s.size, 1))]),
                      np.hstack([np.eye(n), -np.ones((n, 1))]),
                      np.hstack([-np.eye(n), -np.ones((n, 1))])])
    b_ub = np.r_[w_theta + slope @ p - rate, np.zeros(2 * n)]
    res = linprog(cost, A_ub=a_ub, b_ub=b_ub, bounds=[(None, None)] * n + [(0.0, None)])
    if res.status != 0:
        return None
    a[:, inner] += np.outer(w / float(w @ w), res.x[:n])
    return vc.with_coefficients(a)


def _forward_direction(posture: _Posture, c: np.ndarray, rate: float) -> _Posture:
    """``posture`` with the least change of its velocity direction (``c v = 1`` kept) that
    has the stance link turning forward at ``rate`` at least as the foot lands
    (``v₀ ≥ rate``): an optimal gait may land with its stance link turning back, which
    the simulator takes for walking backwards."""
    if posture.v[0] >= rate:
        return posture
    rows = np.vstack([np.eye(c.size)[0], c])
    v = posture.v + np.linalg.pinv(rows) @ np.array([rate - posture.v[0], 0.0])
    return _Posture(q=posture.q, v=v, bend=posture.bend)


def _smooth_ends(vc: VirtualConstraint, ends: tuple[str, ...]) -> VirtualConstraint:
    """``vc`` with ``α₂ = 2α₁ − α₀`` (``"start"`` in ``ends``) and/or
    ``α_{M−2} = 2α_{M−1} − α_M`` (``"end"``): the outputs leave the impact, or reach the
    next, without curvature in the phase (``d²h_d/dθ² = 0`` there)."""
    a = np.array(vc.coefficients, dtype=float)
    if "start" in ends:
        a[:, 2] = 2.0 * a[:, 1] - a[:, 0]
    if "end" in ends:
        a[:, -3] = 2.0 * a[:, -2] - a[:, -1]
    return vc.with_coefficients(a)


def _free_columns(degree: int, ends: tuple[str, ...]) -> tuple[int, int]:
    """The first and last inner columns :func:`_smooth_ends` leaves free."""
    return 3 if "start" in ends else 2, degree - (3 if "end" in ends else 2)


def _shape(shape) -> tuple[float, float]:
    return (float(shape), 0.0) if np.ndim(shape) == 0 else (float(shape[0]), float(shape[1]))


def _analyse(args) -> dict:
    """Everything the library stores about primitive ``(a → b)`` of shape ``s``."""
    walker, spec, a, b, s, pa, pb, h0, c = args
    row: dict = {"start": a, "end": b, "shape": s}
    try:
        draft = transition_constraint(walker, h0, c, pa.q, pa.v, pb.q, pb.v,
                                      np.zeros((h0.shape[0], spec.degree - 3)))
        coeffs = np.array(draft.coefficients)
        bend, lean = _shape(spec.shapes[s])
        coeffs[:, 2:spec.degree - 1] = _line(coeffs) + bend * 0.5 * (pa.bend + pb.bend)
        coeffs[1:3, 2:spec.degree - 1] += np.array([[lean], [-lean]])
        vc = elevated(draft.with_coefficients(coeffs), spec.primitive_degree)
        if spec.smooth_ends:
            vc = _smooth_ends(vc, spec.smooth_ends)
        zd = hybrid_zero_dynamics(walker, vc, num=spec.grid)
        if spec.stance_rate is not None and not np.all(vc.tangent(zd.theta)[:, 0] > 0.0):
            forward = stance_link_forward(vc, spec.stance_rate,
                                          *_free_columns(vc.degree, spec.smooth_ends))
            if forward is not None:
                vc = forward
                zd = hybrid_zero_dynamics(walker, vc, num=spec.grid)
    except (ValueError, SingularConstraintError, np.linalg.LinAlgError):
        return row | {"feasible": False}
    if not np.all(vc.tangent(zd.theta)[:, 0] > 0.0):
        # The stance link turns back somewhere along the path while the phase advances
        # (a crouched stance knee straightening): at any speed the walker's stance leg
        # then rotates backwards, which the simulator ends as a failed step.
        return row | {"feasible": False, "theta0": vc.theta_plus, "thetaf": vc.theta_minus,
                      "coefficients": vc.coefficients}
    limits = None if spec.torque_limit is None else np.full(h0.shape[0], spec.torque_limit)
    iv = hzd_admissible_interval(zd, torque_limits=limits,
                                 min_normal_force=spec.min_normal_force, mu=spec.mu)
    pick = np.linspace(0, zd.theta.size - 1, TABLE).round().astype(int)
    path = zd.swing_foot
    row.update(theta0=vc.theta_plus, thetaf=vc.theta_minus, coefficients=vc.coefficients,
               feasible=bool(iv.feasible), gamma_f=zd.Gamma_f, psi_f=zd.Psi_f,
               z_lo=iv.z_lo, z_hi=iv.z_hi, lower_limit=iv.lower_limit,
               upper_limit=iv.upper_limit, theta_table=zd.theta[pick],
               gamma_table=zd.Gamma[pick], psi_table=zd.Psi[pick],
               torque_z=zd.torque_z[pick], torque_0=zd.torque_0[pick],
               kinetic_f=float(zd.kinetic[-1]), potential_f=float(zd.potential[-1]),
               foot_path=path[pick], touchdown_from=touchdown_from(path, spec))
    return row


def build_walker_library(walker: Walker, spec: GaitLibrarySpec | None = None, *,
                         gaits: list[VirtualConstraint] | None = None,
                         workers: int | None = None, progress: Progress | None = None,
                         gait_cache: str | os.PathLike | None = None) -> PrimitiveLibrary:
    """Design and analyse every primitive ``(a → b)`` of ``spec``'s configurations for
    ``walker`` (module docstring).

    Args:
        walker: the walker (one degree of underactuation, mirror data for the impact).
        spec: the configurations and design choices (default :class:`GaitLibrarySpec`).
        gaits: the optimal flat gaits per step length, if already found
            (:func:`optimal_gaits`); else they are found first (read from and stored
            in the directory ``gait_cache`` when given: :mod:`~gaitcore.planning.gait_cache`).
        workers: processes for the analysis; default all cores, 1 runs here.
        progress: called as ``progress(done, total)`` as primitives complete.
    """
    if not isinstance(walker, Walker):
        raise ValueError("walker must be a Walker (a compass gait uses build_library)")
    spec = GaitLibrarySpec() if spec is None else spec
    gaits = optimal_gaits(walker, spec, cache=gait_cache) if gaits is None else list(gaits)
    if len(gaits) != len(spec.step_lengths):
        raise ValueError(f"gaits: one per step length ({len(spec.step_lengths)}), got "
                         f"{len(gaits)}")
    configs = spec.configurations
    n_h = len(spec.height_changes)
    postures = [_posture(walker, gaits[i // n_h], float(configs[i, 0]), float(configs[i, 1]),
                         spec.hip_drop) for i in range(len(configs))]
    h0, c = np.asarray(gaits[0].H0), np.asarray(gaits[0].c)
    if spec.stance_rate is not None:
        postures = [_forward_direction(p, c, spec.stance_rate) for p in postures]
    n = len(configs)
    jobs = [(walker, spec, a, b, s, postures[a], postures[b], h0, c) for a in range(n)
            for b in range(n) for s in range(len(spec.shapes))]
    rows = analyse_all(_analyse, jobs, workers, progress)
    # δ into b = c Δ(q⁻_b) v_b: the phase rate after the impact per unit θ̇⁻.
    delta = np.array([float(c @ strike(walker, p.q, p.v)[1]) for p in postures])
    return assemble(walker, spec, configs, delta, rows,
                    coefficient_shape=(h0.shape[0], spec.primitive_degree + 1),
                    torque_shape=(TABLE, h0.shape[0]), outputs=h0, phase=c)


def flat_start(library: PrimitiveLibrary, step_length: float) -> tuple[int, float]:
    """A brisk start: the configuration of ``step_length`` on flat ground and the highest
    fixed point of its periodic primitives cut to their intervals (θ̇⁺² [rad²/s²])."""
    c = library.configuration_of(step_length, 0.0)
    if c is None:
        raise ValueError(f"the library has no flat configuration of {step_length} m")
    k = np.flatnonzero((library.start == c) & (library.end == c) & library.feasible)
    if k.size == 0:
        raise ValueError(f"no feasible periodic primitive at {step_length} m")
    step = library.step_map(k)
    k = k[step.multiplier() < 1]
    if k.size == 0:
        raise ValueError(f"no stable periodic primitive at {step_length} m")
    z = np.clip(library.step_map(k).fixed_point(), library.z_lo[k], library.z_hi[k])
    return int(c), float(np.max(z))


__all__ = ["GaitLibrarySpec", "build_walker_library", "flat_start", "optimal_gaits"]
