"""Periodic gaits: fixed points of the step-to-step (Poincaré) return map.

The section is "just after impact" on flat ground or a constant slope, where both feet
are on the ground. There ``q2`` is fixed by ``q1`` (legs symmetric about the slope
normal: ``q2 = 2γ − 2 q1``), so the return map acts on ``z = (q1, q̇1, q̇2)``. Newton's
method solves ``P(z) = z`` with a central-difference Jacobian of ``P``; the eigenvalues
of that Jacobian at the fixed point decide stability (all inside the unit circle).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from gaitcore.hybrid.simulate import Controller, GuardRule, WalkStatus, simulate
from gaitcore.model.compass import CompassGait, to_drake
from gaitcore.terrain.profiles import Flat, Slope, Terrain


class CycleStatus(enum.StrEnum):
    CONVERGED = "converged"
    NOT_CONVERGED = "not_converged"
    STEP_FAILED = "step_failed"


@dataclass(frozen=True, eq=False)
class LimitCycle:
    """A periodic gait found by :func:`find_limit_cycle`.

    Attributes:
        status, message: whether Newton converged, and if not why.
        q, dq: the post-impact fixed point (seed coordinates).
        drake_state: the same in Drake's ``[θ_st, θ_sw, θ̇_st, θ̇_sw]``.
        period: step time [s]; step_length: distance between the feet at impact [m]
            (both None unless converged).
        eigenvalues: of the return map's Jacobian in ``(q1, q̇1, q̇2)``, largest modulus
            first (empty unless converged).
        stable: all eigenvalues strictly inside the unit circle.
        iterations, residual: Newton iterations used, final ``|P(z) − z|``.
    """

    status: CycleStatus
    message: str
    q: np.ndarray
    dq: np.ndarray
    drake_state: np.ndarray
    period: float | None
    step_length: float | None
    eigenvalues: np.ndarray
    stable: bool
    iterations: int
    residual: float

    @property
    def converged(self) -> bool:
        return self.status is CycleStatus.CONVERGED


class _StepFailedError(Exception):
    """Internal: one return-map evaluation did not complete a step."""


class ReturnMap:
    """``P(z)`` on the post-impact section of a flat or sloped terrain."""

    def __init__(self, model: CompassGait, terrain: Terrain, controller: Controller | None,
                 rule: GuardRule, rtol: float, atol: float, on_step=None):
        if isinstance(terrain, Flat):
            self.angle = 0.0
        elif isinstance(terrain, Slope):
            self.angle = terrain.angle
        else:
            raise ValueError("a limit cycle needs a periodic terrain: Flat or Slope, got "
                             f"{type(terrain).__name__}")
        self.model, self.terrain, self.controller = model, terrain, controller
        self.rule, self.rtol, self.atol, self.on_step = rule, rtol, atol, on_step

    def state(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Full post-impact state on the section from ``z = (q1, q̇1, q̇2)``."""
        return np.array([z[0], 2.0 * self.angle - 2.0 * z[0]]), np.array([z[1], z[2]])

    def step(self, z: np.ndarray):
        q, dq = self.state(z)
        try:
            sim = simulate(self.model, q, dq, terrain=self.terrain, controller=self.controller,
                           steps=1, t_max=30.0, rule=self.rule, rtol=self.rtol,
                           atol=self.atol, sample_dt=None, on_step=self.on_step)
        except ValueError as exc:  # the iterate left the walker's configuration space
            raise _StepFailedError(str(exc)) from exc
        if sim.status is not WalkStatus.STEPS_DONE:
            raise _StepFailedError(sim.message)
        return sim

    def __call__(self, z: np.ndarray) -> np.ndarray:
        sim = self.step(z)
        return np.array([sim.q_final[0], sim.dq_final[0], sim.dq_final[1]])

    def jacobian(self, z: np.ndarray, rel_step: float = 1e-6) -> np.ndarray:
        jac = np.empty((3, 3))
        for i in range(3):
            h = rel_step * max(1.0, abs(z[i]))
            e = np.zeros(3)
            e[i] = h
            jac[:, i] = (self(z + e) - self(z - e)) / (2.0 * h)
        return jac


def find_limit_cycle(model: CompassGait, q_guess: np.ndarray, dq_guess: np.ndarray, *,
                     terrain: Terrain | None = None, controller: Controller | None = None,
                     rule: GuardRule = GuardRule(), tol: float = 1e-10,
                     max_iterations: int = 30, rtol: float = 1e-12,
                     atol: float = 1e-13, on_step=None) -> LimitCycle:
    """Newton's method on the post-impact return map, from a post-impact guess.

    Args:
        model: the walker.
        q_guess, dq_guess: guess of the post-impact state; ``q_guess[1]`` is replaced by
            the section's value (both feet on the ground).
        terrain: :class:`Flat` or :class:`Slope` (default flat).
        controller: hip torque ``u(t, q, dq)``, ``None`` for the passive walker.
        tol: convergence threshold on ``|P(z) − z|`` (rad and rad/s).
        max_iterations: Newton iterations, 1 … 200.
        rtol, atol: integrator tolerances; keep them well below ``tol``.
        on_step: passed to every :func:`simulate` of the return map (one call per
            evaluation of ``P``), e.g. to count evaluations for a progress report.
    """
    terrain = Flat() if terrain is None else terrain
    if not (isinstance(max_iterations, int) and 1 <= max_iterations <= 200):
        raise ValueError(f"max_iterations must be an integer in [1, 200], got {max_iterations!r}")
    if not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be a finite number > 0, got {tol!r}")
    q_guess, dq_guess = np.asarray(q_guess, dtype=float), np.asarray(dq_guess, dtype=float)
    if q_guess.shape != (2,) or dq_guess.shape != (2,) or not (
            np.all(np.isfinite(q_guess)) and np.all(np.isfinite(dq_guess))):
        raise ValueError("q_guess and dq_guess must be finite vectors of length 2")
    pmap = ReturnMap(model, terrain, controller, rule, rtol, atol, on_step)
    z = np.array([q_guess[0], dq_guess[0], dq_guess[1]])
    try:
        z, residual, iterations = _newton(pmap, z, tol, max_iterations)
    except _StepFailedError as exc:
        return _failed(pmap, z, CycleStatus.STEP_FAILED,
                       f"a step from a Newton iterate failed: {exc}", 0)
    if residual > tol:
        return _failed(pmap, z, CycleStatus.NOT_CONVERGED,
                       f"no fixed point within {max_iterations} iterations "
                       f"(residual {residual:.3g} > tol {tol:g})", iterations, residual)
    try:
        jac = pmap.jacobian(z)
        sim = pmap.step(z)
    except _StepFailedError as exc:
        return _failed(pmap, z, CycleStatus.STEP_FAILED,
                       f"a step near the fixed point failed: {exc}", iterations, residual)
    eig = np.linalg.eigvals(jac)
    eig = eig[np.lexsort((eig.imag, -np.abs(eig)))]
    q, dq = pmap.state(z)
    return LimitCycle(status=CycleStatus.CONVERGED,
                      message=f"converged in {iterations} iterations",
                      q=q, dq=dq, drake_state=to_drake(q, dq), period=sim.t_final,
                      step_length=sim.steps[0].step_length, eigenvalues=eig,
                      stable=bool(np.max(np.abs(eig)) < 1.0), iterations=iterations,
                      residual=residual)


def _newton(pmap: ReturnMap, z: np.ndarray, tol: float, max_iterations: int
            ) -> tuple[np.ndarray, float, int]:
    """Damped Newton on ``r(z) = P(z) − z``; returns ``(z, |r|, iterations)``."""
    r = pmap(z) - z
    norm = float(np.linalg.norm(r))
    for it in range(1, max_iterations + 1):
        if norm <= tol:
            return z, norm, it - 1
        dz = np.linalg.solve(pmap.jacobian(z) - np.eye(3), -r)
        for scale in 0.5 ** np.arange(8):  # halve until the residual falls
            trial = z + scale * dz
            try:
                r_trial = pmap(trial) - trial
            except _StepFailedError:
                continue
            if np.linalg.norm(r_trial) < norm:
                break
        else:
            return z, norm, it  # no damped step improves: not converged
        z, r, norm = trial, r_trial, float(np.linalg.norm(r_trial))
    return z, norm, max_iterations


def _failed(pmap: ReturnMap, z: np.ndarray, status: CycleStatus, message: str,
            iterations: int, residual: float = math.inf) -> LimitCycle:
    q, dq = pmap.state(z)
    return LimitCycle(status=status, message=message, q=q, dq=dq, drake_state=to_drake(q, dq),
                      period=None, step_length=None, eigenvalues=np.empty(0, complex),
                      stable=False,
                      iterations=iterations, residual=residual)
