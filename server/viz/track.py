"""A walk prepared for display: samples, impacts and interpolation in time (numpy only).

:func:`walk_from` accepts anything with a :class:`gaitcore.Simulation`'s sample arrays
(``t, q, dq, step, stance_foot, energy``), so a plan-execution result with the same arrays
can be shown too, or a stored object holding ``.simulation``, ``.terrain`` and ``.model``.
:class:`Track` answers "where is everything at playback time τ": it interpolates the
configuration linearly between display samples of the same step and never across an
impact, where the state jumps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gaitcore.model.compass import CompassGait
from gaitcore.model.drawing import DrawingLayout, drawing_layout
from gaitcore.model.walker import Walker
from gaitcore.terrain.profiles import Terrain
from server.viz.geometry import walker_poses
from server.viz.poses import Transform, walker_transforms

#: Number of steps overlaid in the phase portrait (the current one and the previous ones).
PHASE_STEPS = 6
#: θ grid of the phase portrait; the plot's x values must be sorted, so each step's
#: trajectory is resampled onto one grid (θ = q1 grows monotonically through a step).
PHASE_GRID = 240
#: Most points in the energy plot.
ENERGY_POINTS = 800


@dataclass(frozen=True, eq=False)
class Walk:
    """What the viewer shows: display samples, the ground, the walker and a plan."""

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    step: np.ndarray
    stance_foot: np.ndarray
    energy: np.ndarray
    terrain: Terrain
    model: CompassGait | Walker
    planned_footholds: np.ndarray
    status: str
    message: str
    title: str


def _array(result: Any, name: str, shape_tail: tuple[int, ...]) -> np.ndarray:
    if not hasattr(result, name):
        raise ValueError(f"a walk to show needs the sample array {name!r} of a gaitcore "
                         f"Simulation; {type(result).__name__} has none")
    arr = np.asarray(getattr(result, name), dtype=float)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        raise ValueError(f"{name} must have shape (n, {', '.join(map(str, shape_tail))})"
                         if shape_tail else f"{name} must have shape (n,)")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must contain only finite numbers")
    return arr


def walk_from(result: Any, terrain: Terrain | None = None,
              model: CompassGait | Walker | None = None,
              footholds: np.ndarray | None = None, title: str | None = None) -> Walk:
    """Normalise a simulation (or an object holding one) into a :class:`Walk`.

    Args:
        result: a ``Simulation``-like object, or an object with ``.simulation``,
            ``.terrain``, ``.model`` and optionally ``.footholds`` or ``.plan.footholds``.
        terrain, model: required unless ``result`` carries them.
        footholds: planned footholds ``(k, 2)`` [m], world frame, drawn as markers.
        title: shown above the playback controls.
    """
    if hasattr(result, "simulation"):
        terrain = terrain if terrain is not None else getattr(result, "terrain", None)
        model = model if model is not None else getattr(result, "model", None)
        if footholds is None:
            plan = getattr(result, "plan", None)
            footholds = getattr(result, "footholds", getattr(plan, "footholds", None))
        result = result.simulation
    if not isinstance(terrain, Terrain):
        raise ValueError(f"terrain must be a gaitcore Terrain, got {type(terrain).__name__}")
    if not isinstance(model, (CompassGait, Walker)):
        raise ValueError(f"model must be a gaitcore CompassGait or Walker, got "
                         f"{type(model).__name__}")
    t = _array(result, "t", ())
    n = t.size
    dof = 2 if isinstance(model, CompassGait) else model.n
    arrays = {"q": _array(result, "q", (dof,)), "dq": _array(result, "dq", (dof,)),
              "stance_foot": _array(result, "stance_foot", (2,)),
              "energy": _array(result, "energy", ()), "step": _array(result, "step", ())}
    if n < 1 or any(a.shape[0] != n for a in arrays.values()):
        raise ValueError(f"the sample arrays must share one length ≥ 1, got t: {n} and "
                         + ", ".join(f"{k}: {a.shape[0]}" for k, a in arrays.items()))
    if np.any(np.diff(t) < 0.0) or np.any(np.diff(arrays["step"]) < 0.0):
        raise ValueError("t and step must be non-decreasing")
    planned = np.empty((0, 2)) if footholds is None else np.asarray(footholds, dtype=float)
    if planned.ndim != 2 or planned.shape[1] != 2 or not np.all(np.isfinite(planned)):
        raise ValueError(f"footholds must be finite points of shape (k, 2), got {planned.shape}")
    status = str(getattr(result, "status", ""))
    return Walk(t=t, q=arrays["q"], dq=arrays["dq"], step=arrays["step"].astype(int),
                stance_foot=arrays["stance_foot"], energy=arrays["energy"], terrain=terrain,
                model=model, planned_footholds=planned, status=status,
                message=str(getattr(result, "message", "")),
                title=title if title is not None else f"{terrain.kind} walk")


@dataclass(frozen=True)
class State:
    """The walk at playback time ``t``: interpolated sample and readouts."""

    t: float
    index: int
    step: int
    q: np.ndarray
    dq: np.ndarray
    stance_foot: np.ndarray
    energy: float
    transforms: dict[str, Transform]


class Track:
    """A :class:`Walk` with everything the player needs precomputed."""

    def __init__(self, walk: Walk):
        self.walk = walk
        w = walk
        self.t0, self.t1 = float(w.t[0]), float(w.t[-1])
        #: A walker other than the compass gait is drawn link by link (its layout).
        self.layout: DrawingLayout | None = None
        if isinstance(w.model, CompassGait):
            self.hip = w.model.points(w.q, w.stance_foot)["hip"]
            #: The walker's size [m]: scales the scene, the camera and the markers.
            self.leg_length = w.model.leg_length
        else:
            self.layout = drawing_layout(w.model)
            self.hip = w.model.points_world(w.q, ("hip",), w.stance_foot)[:, 0, :]
            reach = float(np.hypot(*(self.hip[0] - w.stance_foot[0])))
            self.leg_length = reach if reach > 1e-6 else 1.0
        jumps = np.flatnonzero(np.diff(w.step) > 0) + 1
        #: Post-impact sample indices; the impact time and the new stance foot.
        self.impact_index = jumps
        self.impact_t = w.t[jumps]
        self.impact_foothold = w.stance_foot[jumps]
        self._phase_grid, self._phase = self._phase_table()
        stride = max(1, -(-w.t.size // ENERGY_POINTS))
        keep = np.union1d(np.arange(0, w.t.size, stride), np.r_[jumps - 1, jumps, w.t.size - 1])
        self._energy_idx = keep[(keep >= 0) & (keep < w.t.size)]

    @property
    def duration(self) -> float:
        return self.t1 - self.t0

    @property
    def steps(self) -> int:
        """Completed foot strikes in the walk."""
        return int(self.impact_index.size)

    def clamp(self, t: float) -> float:
        return min(max(float(t), self.t0), self.t1)

    def state(self, t: float) -> State:
        """Interpolate the walk at time ``t`` (clamped to the walk)."""
        w = self.walk
        t = self.clamp(t)
        i = int(np.searchsorted(w.t, t, side="right")) - 1
        i = min(max(i, 0), w.t.size - 1)
        q, dq, e = w.q[i], w.dq[i], float(w.energy[i])
        if i + 1 < w.t.size and w.step[i + 1] == w.step[i] and w.t[i + 1] > w.t[i]:
            s = (t - w.t[i]) / (w.t[i + 1] - w.t[i])
            q = q + s * (w.q[i + 1] - q)
            dq = dq + s * (w.dq[i + 1] - dq)
            e = e + s * (float(w.energy[i + 1]) - e)
        foot = w.stance_foot[i]
        if self.layout is None:
            assert isinstance(w.model, CompassGait)
            poses = walker_transforms(w.model, q, foot)
        else:
            assert isinstance(w.model, Walker)
            poses = walker_poses(w.model, self.layout, q, foot, self.leg_length)
        return State(t=t, index=i, step=int(w.step[i]), q=q, dq=dq, stance_foot=foot,
                     energy=e, transforms=poses)

    def impacts_before(self, t: float) -> int:
        """How many impacts have happened at time ``t``."""
        return int(np.searchsorted(self.impact_t, t, side="right"))

    # -- plots -------------------------------------------------------------------------
    def _phase_table(self) -> tuple[np.ndarray, np.ndarray]:
        """Each step's θ̇(θ) resampled on one θ grid, NaN outside the step's θ range."""
        w = self.walk
        theta, dtheta = w.q[:, 0], w.dq[:, 0]
        lo, hi = float(theta.min()), float(theta.max())
        grid = np.linspace(lo, hi if hi > lo else lo + 1e-3, PHASE_GRID)
        steps = np.unique(w.step)
        table = np.full((int(steps.max()) + 1, PHASE_GRID), np.nan)
        for k in steps:
            sel = w.step == k
            th, dth = theta[sel], dtheta[sel]
            if np.any(np.diff(th) < 0.0):  # not a forward swing: order by θ for interp
                order = np.argsort(th, kind="stable")
                th, dth = th[order], dth[order]
            inside = (grid >= th[0]) & (grid <= th[-1])
            table[k, inside] = np.interp(grid[inside], th, dth)
        return grid, table

    def phase_series(self, t: float) -> tuple[np.ndarray, ...]:
        """``(θ grid, θ̇ of step k−5, …, θ̇ of the current step k)`` up to time ``t``;
        the current step is cut at its present θ, earlier steps are whole."""
        st = self.state(t)
        out = [self._phase_grid]
        for k in range(st.step - PHASE_STEPS + 1, st.step + 1):
            row = self._phase[k] if 0 <= k < self._phase.shape[0] else None
            if row is None:
                out.append(np.full(PHASE_GRID, np.nan))
            elif k == st.step:
                out.append(np.where(self._phase_grid <= st.q[0], row, np.nan))
            else:
                out.append(row.copy())
        return tuple(out)

    def phase_limits(self) -> tuple[tuple[float, float], tuple[float, float]]:
        th, dth = self.walk.q[:, 0], self.walk.dq[:, 0]
        pad = 0.05 * max(float(np.ptp(dth)), 1e-3)
        return ((float(th.min()), float(th.max())),
                (float(dth.min()) - pad, float(dth.max()) + pad))

    def energy_series(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """``(t, energy)`` of the display samples up to time ``t`` (at least one point)."""
        idx = self._energy_idx
        n = max(1, int(np.searchsorted(self.walk.t[idx], t, side="right")))
        return self.walk.t[idx[:n]], self.walk.energy[idx[:n]]

    def energy_limits(self) -> tuple[float, float]:
        e = self.walk.energy
        pad = 0.05 * max(float(np.ptp(e)), 1e-3)
        return float(e.min()) - pad, float(e.max()) + pad
