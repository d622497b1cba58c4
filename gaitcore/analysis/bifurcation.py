"""Bifurcations of the passive gait: the diagram over slope and the first period doubling,
found two independent ways (the diagram's period-1 branch splitting, and a return-map
eigenvalue crossing −1) [GTE98]."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.optimize import brentq

from gaitcore.analysis.sweep import Progress
from gaitcore.hybrid.limit_cycle import LimitCycle, find_limit_cycle
from gaitcore.hybrid.simulate import simulate
from gaitcore.model.compass import CompassGait
from gaitcore.terrain.profiles import Slope


# -- (a) the bifurcation diagram ------------------------------------------------------
@dataclass(frozen=True, eq=False)
class BifurcationDiagram:
    """Distinct step periods and inter-leg angles of the attractor at each slope.

    Attributes:
        slopes: (S,) slope angles [rad], in the order walked.
        periods, angles: per slope, the sorted distinct values of the last ``record``
            step periods [s] and inter-leg angles at impact ``−π − q2⁻`` [rad]
            (values closer than ``tol`` are one); empty where the walker failed.
        branches: (S,) number of distinct periods (0 where the walker failed).
        status: (S,) how the walk at each slope ended (:class:`WalkStatus` values).
        tol: the distinctness tolerance [s] and [rad].
    """

    slopes: np.ndarray
    periods: tuple[np.ndarray, ...]
    angles: tuple[np.ndarray, ...]
    branches: np.ndarray
    status: np.ndarray
    tol: float


def distinct(values: npt.ArrayLike, tol: float) -> np.ndarray:
    """Sorted cluster means of ``values``, a new cluster wherever a gap exceeds ``tol``."""
    v = np.sort(np.asarray(values, dtype=float))
    if v.size == 0:
        return v
    cuts = np.flatnonzero(np.diff(v) > tol) + 1
    return np.array([c.mean() for c in np.split(v, cuts)])


def bifurcation_diagram(model: CompassGait, slopes: np.ndarray, q0: np.ndarray,
                        dq0: np.ndarray, *, transient: int = 200, record: int = 32,
                        tol: float = 1e-6, rtol: float = 1e-11, atol: float = 1e-12,
                        progress: Progress | None = None) -> BifurcationDiagram:
    """Walk each slope from the previous slope's final state (continuation).

    Args:
        slopes: slope angles [rad] in walking order, each in (0, π/4).
        q0, dq0: post-impact start for the first slope (seed coordinates).
        transient: steps discarded at each slope, ≥ 1; record: steps kept, ≥ 2.
        tol: distinctness tolerance; must exceed the transient's leftover.
    """
    slopes = np.asarray(slopes, dtype=float)
    if slopes.ndim != 1 or slopes.size < 1 or np.any(~np.isfinite(slopes)) or np.any(
            (slopes <= 0) | (slopes >= math.pi / 4)):
        raise ValueError("slopes must be a non-empty 1-D array of angles in (0, π/4) rad")
    if transient < 1 or record < 2:
        raise ValueError(f"transient must be ≥ 1 and record ≥ 2, got {transient}, {record}")
    q, dq = np.asarray(q0, dtype=float), np.asarray(dq0, dtype=float)
    periods, angles, status = [], [], []
    for i, gamma in enumerate(slopes):
        sim = simulate(model, q, dq, terrain=Slope(float(gamma)), steps=transient + record,
                       rtol=rtol, atol=atol, sample_dt=None)
        status.append(sim.status.value)
        if sim.ok:
            last = sim.steps[-record:]
            periods.append(distinct([s.duration for s in last], tol))
            angles.append(distinct([-math.pi - s.q_pre[1] for s in last], tol))
            q, dq = sim.q_final, sim.dq_final
        else:  # keep the last good state for the next slope
            periods.append(np.empty(0))
            angles.append(np.empty(0))
        if progress is not None:
            progress(i + 1, slopes.size)
    return BifurcationDiagram(slopes=slopes, periods=tuple(periods), angles=tuple(angles),
                              branches=np.array([p.size for p in periods]),
                              status=np.array(status), tol=tol)


# -- (b) the first period doubling, two ways --------------------------------------------
@dataclass(frozen=True)
class PeriodDoubling:
    """Where the period-1 gait loses stability through a flip.

    Attributes:
        slope: the estimate [rad]; bracket: the two slopes known to enclose it.
        method: ``"diagram"`` or ``"eigenvalue"``; message: how it was found.
    """

    slope: float
    bracket: tuple[float, float]
    method: str
    message: str


def doubling_from_diagram(diagram: BifurcationDiagram, fit_points: int = 4
                          ) -> PeriodDoubling | None:
    """The first split of the period-1 branch of an increasing-slope diagram.

    The split lies between the last one-branch slope and the first two-branch slope.
    Inside that bracket: at a supercritical flip the squared separation of the two
    period-2 branches grows linearly with ``γ − γ_c``, so a line through the first
    ``fit_points`` two-branch slopes, extrapolated to zero, estimates ``γ_c``.
    """
    s, n = diagram.slopes, diagram.branches
    two = np.flatnonzero(n == 2)
    if two.size == 0 or two[0] == 0 or n[two[0] - 1] != 1:
        return None
    first = int(two[0])
    run = first + np.flatnonzero(np.cumprod(n[first:] == 2))[:fit_points]
    bracket = (float(s[first - 1]), float(s[first]))
    if run.size < 2:
        return PeriodDoubling(0.5 * sum(bracket), bracket, "diagram",
                              "midpoint of the bracket (one two-branch slope to fit)")
    sep2 = np.array([np.ptp(diagram.periods[i]) ** 2 for i in run])
    slope_fit, intercept = np.polyfit(s[run], sep2, 1)
    est = float(-intercept / slope_fit)
    return PeriodDoubling(est, bracket, "diagram",
                          f"zero of the squared period-2 separation fitted on {run.size} "
                          f"slopes in [{s[run[0]]:.5f}, {s[run[-1]]:.5f}]")


@dataclass(frozen=True, eq=False)
class PeriodOneBranch:
    """:func:`find_limit_cycle` continued along slopes (NaN where it did not converge)."""

    slopes: np.ndarray
    cycles: tuple[LimitCycle, ...]
    periods: np.ndarray
    angles: np.ndarray
    flip_eigenvalue: np.ndarray  # the most negative real eigenvalue (NaN if none is real)


def _flip_eigenvalue(cycle: LimitCycle) -> float:
    eig = cycle.eigenvalues
    real = eig.real[np.abs(eig.imag) <= 1e-9 * np.maximum(1.0, np.abs(eig))]
    return float(real.min()) if real.size else math.nan


def period_one_branch(model: CompassGait, slopes: np.ndarray, q: np.ndarray,
                      dq: np.ndarray) -> PeriodOneBranch:
    """Fixed points of the return map at each slope, each from the previous one."""
    cycles, q, dq = [], np.asarray(q, float), np.asarray(dq, float)
    for gamma in np.asarray(slopes, dtype=float):
        cycle = find_limit_cycle(model, q, dq, terrain=Slope(float(gamma)))
        cycles.append(cycle)
        if cycle.converged:
            q, dq = cycle.q, cycle.dq
    ok = [c.converged for c in cycles]
    return PeriodOneBranch(
        slopes=np.asarray(slopes, dtype=float), cycles=tuple(cycles),
        periods=np.array([c.period if k else math.nan for c, k in zip(cycles, ok, strict=True)]),
        angles=np.array([-math.pi - _pre_impact_q2(model, c) if k else math.nan
                         for c, k in zip(cycles, ok, strict=True)]),
        flip_eigenvalue=np.array([_flip_eigenvalue(c) if k else math.nan
                                  for c, k in zip(cycles, ok, strict=True)]))


def _pre_impact_q2(model: CompassGait, cycle: LimitCycle) -> float:
    # Relabelling is an involution on q: q2⁺ = −2π − q2⁻.
    return -2.0 * math.pi - float(cycle.q[1])


def doubling_from_eigenvalues(model: CompassGait, lo: float, hi: float, q: np.ndarray,
                              dq: np.ndarray, *, scan: int = 8, xtol: float = 1e-7
                              ) -> PeriodDoubling | None:
    """Where a real eigenvalue of the period-1 return map crosses −1 on ``[lo, hi]``.

    Continues the fixed point over ``scan`` slopes, then refines the first crossing by
    Brent's method on ``λ_min(γ) + 1`` to ``xtol`` [rad]. The eigenvalues come from
    find_limit_cycle's central differences (error ~1e-8), which bounds the accuracy.
    """
    grid = np.linspace(lo, hi, scan)
    branch = period_one_branch(model, grid, q, dq)
    f = branch.flip_eigenvalue + 1.0
    cross = np.flatnonzero((f[:-1] > 0) & (f[1:] <= 0))
    if cross.size == 0:
        return None
    i = int(cross[0])
    start = branch.cycles[i]

    def g(gamma: float) -> float:
        cycle = find_limit_cycle(model, start.q, start.dq, terrain=Slope(gamma))
        if not cycle.converged:
            raise ValueError(f"the period-1 gait was lost at slope {gamma}: {cycle.message}")
        return _flip_eigenvalue(cycle) + 1.0

    est = brentq(g, float(grid[i]), float(grid[i + 1]), xtol=xtol)
    return PeriodDoubling(float(est), (float(grid[i]), float(grid[i + 1])), "eigenvalue",
                          f"λ = −1 by Brent's method to {xtol:g} rad")


