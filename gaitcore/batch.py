"""Batched hybrid simulation of the passive walker: N initial states in lockstep.

The integrator is classic fourth-order Runge–Kutta with one common step ``dt`` for the
whole batch, vectorised over trajectories, with per-trajectory event detection and root
refinement. Why this and not an adaptive embedded pair: the passive swing is smooth and
non-stiff, so a fixed step set once from the accuracy wanted costs no more than an
adaptive one would, and it keeps every trajectory on the same structure (one array
operation per stage for the whole batch, no per-trajectory step-size bookkeeping). An
adaptive step common to the batch would be set by its worst member; per-trajectory
steps would break the lockstep. The default ``dt = 1 ms`` puts post-impact states
within ~1e-10 of :func:`gaitcore.simulate.simulate` at ``rtol = 1e-10`` (a test checks
1e-7 over several steps).

Events are those of ``simulate`` (the same :class:`~gaitcore.simulate.GuardRule`):
the guard ``max(clearance, min_step_length − dx)``, the fall of the hip and the stance
leg turning back, each a falling zero. A sign change within a step is refined by the
Illinois variant of regula falsi on ``h ↦ g(RK4(x, h))``, ``h ∈ [0, dt]``, so the event
state is as accurate as the integrator; the earliest event of a step wins. The impact is
:func:`gaitcore.impact.impact_map`'s extended-coordinate law, solved for the whole batch.

Terrain: :class:`~gaitcore.terrain.Flat` or :class:`~gaitcore.terrain.Slope`, where the
swing phase depends only on the state relative to the stance foot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitcore.impact import relabel
from gaitcore.model import CompassGait
from gaitcore.simulate import MAX_STEPS, MAX_TIME, GuardRule, Status
from gaitcore.terrain import Flat, Slope, Terrain

#: Upper bound on ``N × steps`` recorded post-impact states (memory, ~1.6 GB at most).
MAX_RECORDS = 50_000_000
_REFINE_ITERATIONS = 60


@dataclass(frozen=True, eq=False)
class BatchSimulation:
    """The result of :func:`simulate_batch` for N trajectories and up to K steps.

    Attributes:
        status: (N,) :class:`~gaitcore.simulate.Status` values (``str``), how each ended.
        steps_taken: (N,) completed foot strikes.
        q_post, dq_post: (N, K, 2) relabelled post-impact states after each step, NaN
            beyond ``steps_taken``.
        t_impact: (N, K) impact times [s]; step_length: (N, K) distance between the feet
            at impact [m].
        q_final, dq_final, t_final: where each run stopped (post-impact after a completed
            step, the event state otherwise).
        dt: the integrator step [s].
    """

    status: np.ndarray
    steps_taken: np.ndarray
    q_post: np.ndarray
    dq_post: np.ndarray
    t_impact: np.ndarray
    step_length: np.ndarray
    q_final: np.ndarray
    dq_final: np.ndarray
    t_final: np.ndarray
    dt: float

    @property
    def walking(self) -> np.ndarray:
        """(N,) the trajectories that completed every step."""
        return self.status == Status.STEPS_DONE.value

    @property
    def step_time(self) -> np.ndarray:
        """(N, K) duration of each step [s]."""
        start = np.concatenate([np.zeros((self.t_impact.shape[0], 1)),
                                self.t_impact[:, :-1]], axis=1)
        return self.t_impact - start


class _Dynamics:
    """The passive swing phase and its events, vectorised over rows of ``x (n, 4)``."""

    def __init__(self, model: CompassGait, angle: float, rule: GuardRule):
        m, l, b = model.leg_mass, model.leg_length, model.leg_com_from_hip
        a, g, mh = model.leg_com_from_foot, model.gravity, model.hip_mass
        i1, i2 = model.leg_inertia + m * a * a, model.leg_inertia
        # The constants of CompassGait.vector_field: (1.9) solved for q̈ in closed form.
        self.k11 = i1 + i2 + mh * l * l + m * (l * l + b * b)
        self.k12 = i2 + m * b * b
        self.mlb = m * l * b
        self.g1 = g * (m * a + mh * l + m * l)
        self.g2 = m * g * b
        self.l, self.tan, self.rule = l, math.tan(angle), rule

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """``ẋ = [q̇, M⁻¹(−C q̇ − G)]`` (1.9) with ``u = 0``."""
        q1, q2, dq1, dq2 = x[:, 0], x[:, 1], x[:, 2], x[:, 3]
        c2, s2, c12 = np.cos(q2), np.sin(q2), np.cos(q1 + q2)
        m11 = self.k11 + 2.0 * self.mlb * c2
        m12 = self.k12 + self.mlb * c2
        h = self.mlb * s2
        r1 = h * (2.0 * dq2 * dq1 + dq2 * dq2) - self.g1 * np.cos(q1) - self.g2 * c12
        r2 = -h * dq1 * dq1 - self.g2 * c12
        det = m11 * self.k12 - m12 * m12
        out = np.empty_like(x)
        out[:, 0], out[:, 1] = dq1, dq2
        out[:, 2] = (self.k12 * r1 - m12 * r2) / det
        out[:, 3] = (m11 * r2 - m12 * r1) / det
        return out

    def rk4(self, x: np.ndarray, h: float | np.ndarray) -> np.ndarray:
        h = np.asarray(h, dtype=float).reshape(-1, 1) if np.ndim(h) else h
        k1 = self(x)
        k2 = self(x + 0.5 * h * k1)
        k3 = self(x + 0.5 * h * k2)
        k4 = self(x + h * k3)
        return x + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)

    def swing_foot(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Swing foot relative to the stance foot, world frame (seed frame mirrored)."""
        q1, q12 = x[:, 0], x[:, 0] + x[:, 1]
        return (-self.l * (np.cos(q1) + np.cos(q12)), self.l * (np.sin(q1) + np.sin(q12)))

    def clearance(self, x: np.ndarray) -> np.ndarray:
        dx, dy = self.swing_foot(x)
        return dy + self.tan * dx  # h(x) = h0 − tan(γ)·x, and the stance foot is on it

    def events(self, x: np.ndarray) -> np.ndarray:
        """(n, 3): guard, fall, backwards — the functions of ``gaitcore.swing.SwingEvents``."""
        dx, dy = self.swing_foot(x)
        guard = np.maximum(dy + self.tan * dx, self.rule.min_step_length - dx)
        hx, hy = -self.l * np.cos(x[:, 0]), self.l * np.sin(x[:, 0])
        fall = np.minimum(hy + self.tan * hx, hy) - self.rule.min_hip_height
        return np.column_stack([guard, fall, x[:, 2]])


def _refine(dyn: _Dynamics, x: np.ndarray, g0: np.ndarray, g1: np.ndarray, j: np.ndarray,
            dt: float) -> np.ndarray:
    """Step fractions ``h ∈ [0, dt]`` where event ``j[i]`` of row ``i`` crosses zero.

    Illinois regula falsi on ``g_j(RK4(x, h))``: bracketing (the guard is only
    continuous, a ``max``), superlinear, and every evaluation is one batched RK4 step.
    """
    rows = np.arange(x.shape[0])
    a, b = np.zeros(rows.size), np.full(rows.size, dt)
    fa, fb = g0.copy(), g1.copy()
    for _ in range(_REFINE_ITERATIONS):
        if np.all(np.abs(b - a) <= 1e-15 * dt + 1e-17):
            break
        denom = fb - fa
        c = np.where(denom != 0.0, b - fb * (b - a) / np.where(denom != 0.0, denom, 1.0),
                     0.5 * (a + b))
        c = np.clip(c, np.minimum(a, b), np.maximum(a, b))
        fc = dyn.events(dyn.rk4(x, c))[rows, j]
        flip = fc * fb < 0.0
        a = np.where(flip, b, a)
        fa = np.where(flip, fb, 0.5 * fa)
        b, fb = c, fc
        hit = fc == 0.0
        a, fa = np.where(hit, c, a), np.where(hit, fc, fa)
    return b


def impact_batch(model: CompassGait, q: np.ndarray, dq: np.ndarray, normal: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`gaitcore.impact.impact_map` for rows of ``q, dq (n, 2)``.

    Solves ``[[M_e, −Jᵀ], [J, 0]] [q̇_e⁺; F] = [M_e q̇_e⁻; 0]`` [WGC07 §3.4.2] for all rows
    at once, then relabels. Returns ``(q⁺, q̇⁺, valid)``; ``valid`` is impact_map's test:
    the impulse pushes the landing foot up and the trailing foot lifts off.
    """
    jac = model.jacobians(q)
    coupling = (model.leg_mass * (jac["stance_com"] + jac["swing_com"])
                + model.hip_mass * jac["hip"])
    n = q.shape[0]
    kkt = np.zeros((n, 6, 6))
    kkt[:, :2, :2] = model.mass_matrix(q)
    kkt[:, :2, 2:4] = np.swapaxes(coupling, 1, 2)
    kkt[:, 2:4, :2] = coupling
    kkt[:, 2:4, 2:4] = model.total_mass * np.eye(2)
    kkt[:, 4:, :2] = jac["swing_foot"]
    kkt[:, 4:, 2:4] = np.eye(2)
    kkt[:, :4, 4:] = -np.swapaxes(kkt[:, 4:, :4], 1, 2)
    rhs = np.zeros((n, 6))
    rhs[:, :4] = np.einsum("nij,nj->ni", kkt[:, :4, :2], dq)  # the stance foot was at rest
    sol = np.linalg.solve(kkt, rhs[..., None])[..., 0]
    dq_e, impulse = sol[:, :4], sol[:, 4:]
    q_new, dq_new = relabel(q, dq_e[:, :2])
    scale = np.maximum(1e-12, np.linalg.norm(impulse, axis=1))
    pushes = impulse @ normal > 1e-12 * scale
    trail = dq_e[:, 2:] @ normal
    lifts = trail >= -1e-12 * np.maximum(1.0, np.linalg.norm(dq_e[:, 2:], axis=1))
    return q_new, dq_new, pushes & lifts


def _check(model: CompassGait, q0, dq0, terrain, steps, dt, t_max) -> tuple:
    q0, dq0 = np.atleast_2d(np.asarray(q0, float)), np.atleast_2d(np.asarray(dq0, float))
    if q0.ndim != 2 or q0.shape[1] != 2 or q0.shape != dq0.shape:
        raise ValueError(f"q0 and dq0 must both have shape (N, 2), got {q0.shape} and "
                         f"{dq0.shape}")
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(dq0))):
        raise ValueError("q0 and dq0 must be finite")
    if np.any((q0[:, 0] <= 0) | (q0[:, 0] >= math.pi)):
        raise ValueError("q0[:, 0] (stance-leg angle from the ground) must lie in (0, π)")
    if np.any((q0[:, 1] <= -2 * math.pi) | (q0[:, 1] >= 0)):
        raise ValueError("q0[:, 1] (swing leg relative to stance) must lie in (−2π, 0)")
    if not isinstance(terrain, (Flat, Slope)):
        raise ValueError("simulate_batch needs Flat or Slope terrain, got "
                         f"{type(terrain).__name__}")
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or not (
            1 <= steps <= MAX_STEPS):
        raise ValueError(f"steps must be an integer in [1, {MAX_STEPS}], got {steps!r}")
    if q0.shape[0] * steps > MAX_RECORDS:
        raise ValueError(f"N × steps must be ≤ {MAX_RECORDS}, got {q0.shape[0]} × {steps}")
    if not (isinstance(dt, float | int) and 1e-6 <= dt <= 0.05):
        raise ValueError(f"dt must be a number in [1e-6, 0.05] s, got {dt!r}")
    if not (isinstance(t_max, float | int) and 0 < t_max <= MAX_TIME):
        raise ValueError(f"t_max must be a number in (0, {MAX_TIME:g}] s, got {t_max!r}")
    return q0, dq0


def simulate_batch(model: CompassGait, q0: np.ndarray, dq0: np.ndarray, *,
                   terrain: Terrain | None = None, steps: int = 10, dt: float = 1e-3,
                   t_max: float | None = None, rule: GuardRule = GuardRule()
                   ) -> BatchSimulation:
    """Walk N passive walkers from ``(q0[i], dq0[i])`` (seed coordinates) for ``steps``.

    Args:
        model: the walker.
        q0, dq0: initial states, shape (N, 2) each (or (2,) for one).
        terrain: :class:`Flat` or :class:`Slope` (default flat).
        steps: foot strikes per trajectory, 1 … 10 000.
        dt: the RK4 step [s], in [1e-6, 0.05].
        t_max: simulated-time limit per trajectory [s]; default ``simulate``'s.
        rule: the guard and fall thresholds, as in ``simulate``.
    """
    terrain = Flat() if terrain is None else terrain
    t_max = min(MAX_TIME, 10.0 * steps) if t_max is None else t_max
    q0, dq0 = _check(model, q0, dq0, terrain, steps, dt, t_max)
    angle = terrain.angle if isinstance(terrain, Slope) else 0.0
    dyn = _Dynamics(model, angle, rule)
    normal = np.array([math.tan(angle), 1.0]) / math.hypot(math.tan(angle), 1.0)
    out = _Outputs(q0.shape[0], steps)
    idx = np.arange(q0.shape[0])
    x, t = np.hstack([q0, dq0]), np.zeros(q0.shape[0])
    k = np.zeros(q0.shape[0], dtype=int)
    g = dyn.events(x)
    while idx.size:
        x_new, t_new = dyn.rk4(x, dt), t + dt
        g_new = dyn.events(x_new)
        crossed = (g >= 0.0) & (g_new <= 0.0)  # solve_ivp's test for a falling zero
        hit = crossed.any(axis=1)
        stop = ~hit & (t_new > t_max)
        if stop.any():
            out.finish(idx[stop], Status.TIME_LIMIT, x_new[stop], t_new[stop])
        if hit.any():
            r = np.flatnonzero(hit)
            h, which = _first_event(dyn, x[r], g[r], g_new[r], crossed[r], dt)
            x_ev, t_new[r] = dyn.rk4(x[r], h), t[r] + h
            x_new[r], stop[r] = _end_of_step(model, dyn, normal, out, idx[r], x_ev, t_new[r],
                                             which, k[r], steps)
            k[r] += 1
            g_new[r] = dyn.events(x_new[r])
        keep = ~stop
        idx, x, t, k, g = idx[keep], x_new[keep], t_new[keep], k[keep], g_new[keep]
    return out.result(dt)


def _first_event(dyn: _Dynamics, x: np.ndarray, g0: np.ndarray, g1: np.ndarray,
                 crossed: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Per row: the step fraction of the earliest crossed event, and which event it is."""
    rr, jj = np.nonzero(crossed)
    h = np.full(crossed.shape, np.inf)
    h[rr, jj] = _refine(dyn, x[rr], g0[rr, jj], g1[rr, jj], jj, dt)
    which = np.argmin(h, axis=1)
    return h[np.arange(h.shape[0]), which], which


def _end_of_step(model: CompassGait, dyn: _Dynamics, normal: np.ndarray, out: _Outputs,
                 ids: np.ndarray, x: np.ndarray, t: np.ndarray, which: np.ndarray,
                 k: np.ndarray, steps: int) -> tuple[np.ndarray, np.ndarray]:
    """Apply the events of one step (``simulate``'s order of checks).

    Returns the state to continue from and which rows stop here.
    """
    stop = which != 0
    for code, status in ((1, Status.FELL), (2, Status.WALKED_BACKWARDS)):
        sel = which == code
        if sel.any():
            out.finish(ids[sel], status, x[sel], t[sel])
    # The guard fired with the foot below the surface: it passed min_step_length there.
    tripped = (which == 0) & (np.abs(dyn.clearance(x)) > 1e-7 * dyn.l)
    if tripped.any():
        out.finish(ids[tripped], Status.TRIPPED, x[tripped], t[tripped])
    stop |= tripped
    land = np.flatnonzero(~stop)
    x_next = x.copy()
    if land.size:
        q_post, dq_post, valid = impact_batch(model, x[land, :2], x[land, 2:], normal)
        dx, dy = dyn.swing_foot(x[land])
        out.record(ids[land], k[land], q_post, dq_post, t[land], np.hypot(dx, dy))
        x_next[land] = np.hstack([q_post, dq_post])
        bad, last = land[~valid], land[valid & (k[land] + 1 >= steps)]
        if bad.size:
            out.finish(ids[bad], Status.INVALID_IMPACT, x[bad], t[bad])
        if last.size:
            out.finish(ids[last], Status.STEPS_DONE, x_next[last], t[last])
        stop[bad] = stop[last] = True
    return x_next, stop


class _Outputs:
    """Per-trajectory records, filled in as steps and runs end."""

    def __init__(self, n: int, steps: int):
        self.status = np.full(n, Status.INTEGRATION_FAILED.value, dtype="<U20")
        self.steps_taken = np.zeros(n, dtype=int)
        self.q_post = np.full((n, steps, 2), np.nan)
        self.dq_post = np.full((n, steps, 2), np.nan)
        self.t_impact = np.full((n, steps), np.nan)
        self.step_length = np.full((n, steps), np.nan)
        self.x_final = np.full((n, 4), np.nan)
        self.t_final = np.full(n, np.nan)

    def record(self, ids, k, q_post, dq_post, t, length) -> None:
        self.q_post[ids, k], self.dq_post[ids, k] = q_post, dq_post
        self.t_impact[ids, k], self.step_length[ids, k] = t, length
        self.steps_taken[ids] = k + 1

    def finish(self, ids, status: Status, x, t) -> None:
        self.status[ids] = status.value
        self.x_final[ids], self.t_final[ids] = x, t

    def result(self, dt: float) -> BatchSimulation:
        assert not np.any(self.status == Status.INTEGRATION_FAILED.value)
        return BatchSimulation(status=self.status, steps_taken=self.steps_taken,
                               q_post=self.q_post, dq_post=self.dq_post,
                               t_impact=self.t_impact, step_length=self.step_length,
                               q_final=self.x_final[:, :2], dq_final=self.x_final[:, 2:],
                               t_final=self.t_final, dt=float(dt))


__all__ = ["BatchSimulation", "impact_batch", "simulate_batch"]
