"""One swing phase: the guard rule, its events, and their integration.

The swing ends at a foot strike (the guard), a fall, or when the stance leg starts to
rotate backwards. :func:`integrate_swing` runs scipy's ``solve_ivp`` with those events,
in bounded chunks, and catches foot strikes that hide inside an integrator step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from gaitcore.model.compass import CompassGait
from gaitcore.model.kernels import point_state, stance_force
from gaitcore.model.walker import Walker, as_walker
from gaitcore.terrain.profiles import Terrain


@dataclass(frozen=True)
class GuardRule:
    """When a swing foot meeting the terrain counts as a foot strike.

    The swing foot must be *ahead* of the stance foot by at least ``min_step_length``
    (world x) when its clearance above the terrain crosses zero going down. The
    alternative, any zero of the clearance, is wrong for a compass gait: with equal
    legs the swing foot touches the ground at mid-stance, when the legs pass each other
    (and on a real robot the foot is lifted there), so that scuff is not an impact. This
    is the course notes' ``q2 < −π + ε`` rule made to work on uneven ground, like Drake's
    ``max(2γ − θ_st − θ_sw, θ_sw − θ_st)``. A foot that moves past the line
    ``min_step_length`` while below the surface, or into a riser, has tripped.

    Attributes:
        min_step_length: [m], ≥ 0, as a fraction it is usually a few % of the leg.
        min_hip_height: the walker has fallen when the hip is this close to the
            terrain below it or to the stance foot's height [m].
        check_swing_path: also trip a swing foot that enters terrain rising above the
            stance foot's ground anywhere on its path (:meth:`SwingEvents.scuff`), e.g.
            the block behind the stance foot when descending stairs. Off by default:
            without it the foot is checked only where it strikes or crosses the guard
            line, as before.
        check_lift_off: end the walk as ``fell`` where the ground's normal force on the
            stance foot reaches zero (:meth:`SwingEvents.lift`): past it the foot would
            have to be pulled down, and a point foot lifts off. ``None`` (the default):
            on for a general :class:`~gaitcore.model.walker.Walker`, off for a
            :class:`CompassGait`, whose published results were computed without it
            (turned on, a compass gait is integrated as a general walker).
    """

    min_step_length: float = 0.05
    min_hip_height: float = 0.3
    check_swing_path: bool = False
    check_lift_off: bool | None = None

    def __post_init__(self) -> None:
        for name in ("min_step_length", "min_hip_height"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite number ≥ 0, got {v!r}")
        if not isinstance(self.check_swing_path, bool):
            raise ValueError(f"check_swing_path must be True or False, got "
                             f"{self.check_swing_path!r}")
        if self.check_lift_off is not None and not isinstance(self.check_lift_off, bool):
            raise ValueError(f"check_lift_off must be True, False or None, got "
                             f"{self.check_lift_off!r}")

    def lift_off(self, model: object) -> bool:
        """Whether the lift-off check is on for ``model``."""
        if self.check_lift_off is None:
            return isinstance(model, Walker)
        return self.check_lift_off


class SwingEvents:
    """The events of one swing phase, bound to its stance foot (world): the guard, a
    fall, walking backwards, the swing foot inside rising terrain (:meth:`scuff`).

    ``model`` is a :class:`CompassGait` (its closed forms) or any
    :class:`~gaitcore.model.walker.Walker` (its swing foot and hip from the model
    kernel's ``point_state``; ``l`` is then the walker's stretched leg,
    :func:`leg_length`, which scales the same thresholds)."""

    def __init__(self, model: CompassGait | Walker, terrain: Terrain, foot: np.ndarray,
                 rule: GuardRule, u_of: Callable | None = None):
        self.foot, self.terrain, self.rule, self.u_of = foot, terrain, rule, u_of
        self.walker: Walker | None = None
        if isinstance(model, Walker):
            self.walker, self.l, self._data = model, leg_length(model), model.kernel_data()
        else:
            self.l = model.leg_length
        self._lifting: Walker | None = as_walker(model) if rule.lift_off(model) else None
        if self._lifting is not None:
            self._lift_data = self._lifting.kernel_data()
            self._lift_normal = np.asarray(terrain.normal(foot[0]), dtype=float)
        self.events = [_terminal(self.guard), _terminal(self.fall), _terminal(self.backwards),
                       _terminal(self.scuff if rule.check_swing_path else _never),
                       _terminal(self.lift if self._lifting is not None else _never)]

    def _point(self, x: np.ndarray, which: str) -> tuple[float, float, float, float]:
        """World position and velocity of the swing foot or the hip (a general walker)."""
        d, n = self._data, self._data.parent.size
        link, px, py = ((d.swing_link, d.swing_px, d.swing_py) if which == "swing"
                        else (d.hip_link, d.hip_px, d.hip_py))
        mx, my, vx, vy = point_state(d.parent, d.geom, x[:n], x[n:], link, px, py)
        return self.foot[0] - mx, self.foot[1] + my, -vx, vy

    def swing_foot(self, x: np.ndarray) -> tuple[float, float]:
        if self.walker is not None:
            return self._point(x, "swing")[:2]
        # World frame: the seed frame mirrored (see model.seed_to_world).
        q1, q12 = x[0], x[0] + x[1]
        return (self.foot[0] - self.l * (math.cos(q1) + math.cos(q12)),
                self.foot[1] + self.l * (math.sin(q1) + math.sin(q12)))

    def hip(self, x: np.ndarray) -> tuple[float, float]:
        if self.walker is not None:
            return self._point(x, "hip")[:2]
        return self.foot[0] - self.l * math.cos(x[0]), self.foot[1] + self.l * math.sin(x[0])

    def clearance(self, x: np.ndarray) -> float:
        fx, fy = self.swing_foot(x)
        return fy - float(self.terrain.contact_height(fx))

    def guard_rate(self, x: np.ndarray) -> float:
        """``d(guard)/dt``: of the clearance, or of the distance behind the guard line,
        whichever :meth:`guard` takes."""
        if self.walker is not None:
            _, _, vx, vy = self._point(x, "swing")
        else:
            q1, q12 = x[0], x[0] + x[1]
            w1, w12 = x[2], x[2] + x[3]
            vx = self.l * (math.sin(q1) * w1 + math.sin(q12) * w12)
            vy = self.l * (math.cos(q1) * w1 + math.cos(q12) * w12)
        fx, _ = self.swing_foot(x)
        if self.clearance(x) >= self.foot[0] + self.rule.min_step_length - fx:
            return vy - float(self.terrain.slope(fx)) * vx
        return -vx

    def guard(self, t: float, x: np.ndarray) -> float:
        fx, _ = self.swing_foot(x)
        behind = self.foot[0] + self.rule.min_step_length - fx
        return max(self.clearance(x), behind)

    def fall(self, t: float, x: np.ndarray) -> float:
        hx, hy = self.hip(x)
        above = min(hy - float(self.terrain.height(hx)), hy - self.foot[1])
        return above - self.rule.min_hip_height

    def backwards(self, t: float, x: np.ndarray) -> float:
        return x[x.size // 2]  # the stance link's rate, q̇[0]

    def scuff(self, t: float, x: np.ndarray) -> float:
        """Negative when the swing foot is inside terrain that rises above the stance
        foot's ground (its tangent line at the stance foot), anywhere on the swing path:
        ``max(clearance, ref − h) + tol`` with ``tol = 1e-7 l``, the landing check's.

        On a plane it never fires: there the compass gait's swing foot passes the stance
        foot at ground level, the scuff the guard rule forgives. On blocks it catches a
        foot driven into a higher block behind the stance foot (descending stairs) or
        into the riser ahead of it before the guard line.
        """
        fx, fy = self.swing_foot(x)
        ground = float(self.terrain.height(fx))
        ref = self.foot[1] + float(self.terrain.slope(self.foot[0])) * (fx - self.foot[0])
        return max(fy - ground, ref - ground) + SCUFF_TOL * self.l

    def lift(self, t: float, x: np.ndarray) -> float:
        """The ground's normal force on the stance foot over the walker's weight (negative:
        the foot lifts off), from the model kernel's ``stance_force`` under the law's torques."""
        w, d = self._lifting, self._lift_data
        assert w is not None
        n, m = w.n, len(w.actuated)
        u = np.zeros(m) if self.u_of is None else np.broadcast_to(
            np.asarray(self.u_of(t, x[:n], x[n:]), dtype=float).reshape(-1), (m,))
        fx, fy = stance_force(d.parent, d.geom, d.gravity, d.B, x[:n], x[n:],
                              np.ascontiguousarray(u))
        nx, ny = self._lift_normal
        return float(-fx * nx + fy * ny) / (w.total_mass * w.gravity)


def leg_length(walker: Walker) -> float:
    """The walker's stretched leg [m]: the joint-to-joint lengths from the stance foot up
    the chain to the hip point (the compass gait's ``l``). The guard and fall thresholds
    scale with it."""
    link, px, py = walker.points["hip"]
    total = math.hypot(px, py)
    while walker.links[link].parent >= 0:
        total += math.hypot(*walker.links[link].joint)
        link = walker.links[link].parent
    return total


def _never(t: float, x: np.ndarray) -> float:
    return 1.0


def _terminal(method):
    """An event function for ``solve_ivp`` that stops the integration on a falling zero."""
    def event(t: float, x: np.ndarray) -> float:
        return method(t, x)
    event.terminal, event.direction = True, -1.0
    return event


#: Depth of terrain a swing foot may reach before it has tripped, as a fraction of the leg.
SCUFF_TOL = 1e-7

#: Length of one integration call [s]; keeps the display grid of a long swing bounded.
_CHUNK = 10.0


def _grid(t0: float, t1: float, dt: float) -> np.ndarray:
    """``t0, t0 + dt, …`` strictly below ``t1``, then ``t1``."""
    ts = t0 + dt * np.arange(math.ceil((t1 - t0) / dt) + 1)
    return np.append(ts[ts < t1], t1)


GUARD, FALL, BACKWARDS, SCUFF, LIFT, _DIP = range(6)
TIME_LIMIT, FAILED = -1, -2


@dataclass(frozen=True, eq=False)
class SwingEnd:
    """How one swing phase ended: an event index (GUARD, FALL, BACKWARDS, or TIME_LIMIT /
    FAILED), when, and the state there."""

    which: int
    t: float
    x: np.ndarray
    message: str = ""


def integrate_swing(rhs, t: float, t_max: float, x: np.ndarray, ends: SwingEvents,
                    options: dict, sample_dt: float | None,
                    record: Callable[[np.ndarray, np.ndarray], None]) -> SwingEnd:
    """Integrate one swing phase until an event or ``t_max``, in bounded chunks.

    The integrator looks at the guard only at the ends of its steps, so a swing foot that
    dips into the ground and out again within one step would go unseen. A fourth,
    non-terminal event marks every local minimum of the guard function; if the guard is
    negative at one, the crossing before it is found by Brent's method on re-integrated
    states, and the step ends there.
    """
    events = [*ends.events, _dip_event(ends)]
    while True:
        t_end = min(t_max, t + _CHUNK)
        t_eval = None if sample_dt is None else _grid(t, t_end, sample_dt)
        # A state so large that scipy's step-size heuristics overflow is an expected
        # outcome, not a bug: it ends as integration_failed (or a fall) below.
        with np.errstate(over="ignore", invalid="ignore"):
            sol = solve_ivp(rhs, (t, t_end), x, events=events, t_eval=t_eval, **options)
        if sol.status == -1:
            return SwingEnd(FAILED, t, x, sol.message)
        hit = [e[0] if len(e) else np.inf for e in sol.t_events[:_DIP]]
        which = int(np.argmin(hit)) if sol.status == 1 else TIME_LIMIT
        missed = _missed_strike(rhs, t, x, sol, ends, options, min(hit))
        if sample_dt is not None:
            last = missed[0] if missed else math.inf
            done = missed is not None or which != TIME_LIMIT or t_end >= t_max
            n = sol.t.size if done else sol.t.size - 1  # t_end starts the next chunk
            keep = sol.t[:n] <= last
            record(sol.t[:n][keep], sol.y[:, :n][:, keep])
        if missed is not None:
            return SwingEnd(GUARD, *missed)
        if which != TIME_LIMIT:
            return SwingEnd(which, float(sol.t_events[which][0]), sol.y_events[which][0])
        if t_end >= t_max:
            return SwingEnd(TIME_LIMIT, float(sol.t[-1]), sol.y[:, -1])
        t, x = t_end, sol.y[:, -1]


def _missed_strike(rhs, t0: float, x0: np.ndarray, sol, ends: SwingEvents, options: dict,
                   t_stop: float) -> tuple[float, np.ndarray] | None:
    """The first foot strike hidden inside an integrator step, before ``t_stop``: a local
    minimum of the guard below zero, bracketed by the minimum before it (or the start).

    The sign at the minimum is confirmed on the re-integrated state the crossing is
    searched on: a guard that only touches zero (as it does where the legs cross with
    ``min_step_length = 0``) can be negative on the interpolant and not on the
    re-integration, and is then no crossing.
    """
    t_lo, x_lo = t0, x0
    for t_min, x_min in zip(sol.t_events[_DIP], sol.y_events[_DIP], strict=True):
        if t_min >= t_stop:
            break
        if ends.guard(t_min, x_min) < 0.0:
            found = _guard_crossing(rhs, t_lo, x_lo, t_min, ends, options)
            if found is not None:
                return found
        t_lo, x_lo = t_min, x_min
    return None


def _dip_event(ends: SwingEvents):
    """Zero (rising) at each local minimum of the guard function (about one a step, where
    the foot passes the guard line, and one at every dip towards the ground)."""
    def dip(t: float, x: np.ndarray) -> float:
        return ends.guard_rate(x)
    dip.terminal, dip.direction = False, 1.0  # type: ignore[attr-defined]
    return dip


def _guard_crossing(rhs, t0: float, x0: np.ndarray, t1: float, ends: SwingEvents,
                    options: dict) -> tuple[float, np.ndarray] | None:
    """The guard's zero between ``t0`` (guard > 0) and ``t1`` (guard < 0) by Brent's method,
    each trial state integrated from ``(t0, x0)`` at the run's tolerances; None when the
    re-integrated guard does not change sign on ``[t0, t1]``."""
    def state(t: float) -> np.ndarray:
        return x0 if t == t0 else solve_ivp(rhs, (t0, t), x0, **options).y[:, -1]

    def guard(t: float) -> float:
        return ends.guard(t, state(t))

    g0, g1 = guard(t0), guard(t1)
    if not (g0 >= 0.0 > g1):
        return None
    t_cross = brentq(guard, t0, t1, xtol=1e-13, rtol=1e-14)
    return t_cross, state(t_cross)


__all__ = ["BACKWARDS", "FAILED", "FALL", "GUARD", "LIFT", "SCUFF", "TIME_LIMIT", "GuardRule",
           "SwingEnd", "SwingEvents", "integrate_swing", "leg_length"]
