"""Motion primitives: a library of Bézier steps between foot configurations [MU13].

A *configuration* is the geometry of both feet on the ground at an impact: the swing foot
``step_length`` ahead and ``height_change`` above the stance foot. The library's
configurations are a grid of those two numbers. A *primitive* ``(a → b)`` is a Bézier
virtual constraint that starts where a step into configuration ``a`` left the walker
(relabelled) and ends with the feet in configuration ``b``; primitive ``(b → c)`` may
follow it, and only those (configuration continuity, docs/theory.md §11.1).

Every primitive ending in ``b`` ends with the same slope, so the impact into any
successor is the same, and every successor's start slope is chosen to be tangent to it:
all pairs are impact-invariant, and ``δ`` depends on ``b`` alone. Each primitive stores
what planning needs, so that a step costs O(1) arithmetic: ``Γ_f, Ψ_f``, the admissible
entry interval ``[Z_lo, Z_hi]`` (speed, torque, contact and friction limits), coarse
tables of ``Γ(θ), Ψ(θ)``, torque and energy for step time and effort, and the swing
foot's path relative to the stance foot for clearance checks.

File format (:meth:`PrimitiveLibrary.save`): one ``.npz`` holding every array below under
its attribute name, plus ``metadata``, a JSON string with ``format`` =
``"gait-explorer/primitive-library"``, ``version`` = 1, the model parameters and the
:class:`LibrarySpec`.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gaitcore.hybrid.impact import impact_matrix, relabel
from gaitcore.model.compass import CompassGait
from gaitcore.model.walker import Link, Walker, as_walker
from gaitcore.planning.intervals import IntervalIndex, StepMap
from gaitcore.vhc.constraints import BezierConstraint, feet_configuration
from gaitcore.vhc.outputs import VirtualConstraint
from gaitcore.vhc.zero_dynamics import admissible_interval, zero_dynamics

FORMAT = "gait-explorer/primitive-library"
VERSION = 1
#: Samples of the coarse per-primitive tables (θ grid of step time, effort, foot path).
TABLE = 61
MAX_CONFIGURATIONS = 64

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class LibrarySpec:
    """How to build a library.

    Attributes:
        step_lengths: horizontal foot displacements of the configurations [m], each in
            (0, 2 l), strictly increasing.
        height_changes: vertical foot displacements [m], strictly increasing.
        slope_end: ``φ'(θf)`` of every primitive when ``touchdown_descent`` is None.
        touchdown_descent: the least ratio of the swing foot's downward to forward speed
            as it lands [–]. Where ``slope_end`` would bring the foot in flatter than that
            (or rising, as it does into a higher foothold, striking the riser instead),
            that configuration's ``φ'(θf)`` is raised to the slope that meets it. None
            uses ``slope_end`` everywhere.
        shapes: one primitive per shape for every pair of configurations: each is the
            pair of offsets added to the two inner Bézier coefficients of the
            straight-line curve [rad]. Negative values swing the leg forward early, which
            lifts the foot and lets the hip torque put back the energy an impact takes;
            shapes that put back more or less give the planner a choice of speed. The
            default mixes a gentle shape with strong ones: on flat ground the heavy-hip
            walker's 0.3 m step settles at ``Z* ≈ 0.33`` with the first and ``≈ 0.87``
            with the second; the last two would settle above their own normal-force
            limits, so they accelerate the walker and the planner alternates shapes.
        u_max: hip torque limit [N·m] or None. mu: friction coefficient or None.
        min_normal_force: least stance-foot normal force [N] or None.
        grid: zero-dynamics grid points per primitive.
        min_step_length: the simulator's guard ignores the swing foot until it is this far
            ahead of the stance foot [m] (:class:`~gaitcore.hybrid.simulate.GuardRule`); the
            touchdown check below starts there.
        pairs: explicit ``(step_length, height_change)`` configurations instead of the
            grid (e.g. for a slope, :meth:`for_slope`).
    """

    step_lengths: tuple[float, ...] = (0.20, 0.25, 0.30, 0.35, 0.40, 0.45)
    height_changes: tuple[float, ...] = (-0.05, -0.025, 0.0, 0.025, 0.05)
    slope_end: float = -1.5
    shapes: tuple[tuple[float, float], ...] = ((-0.6, -0.45), (-1.2, -1.2), (-2.0, -2.0),
                                               (-2.5, -3.0))
    u_max: float | None = None
    mu: float | None = None
    min_normal_force: float | None = 0.0
    grid: int = 401
    min_step_length: float = 0.05
    pairs: tuple[tuple[float, float], ...] | None = None
    touchdown_descent: float | None = 0.05

    @classmethod
    def for_slope(cls, angle: float, step_lengths: tuple[float, ...] = (0.3, 0.35, 0.4, 0.45,
                                                                       0.5, 0.55), **kw
                  ) -> LibrarySpec:
        """Configurations on a constant slope (positive ``angle`` descends) [rad]."""
        pairs = tuple((float(s), -math.tan(angle) * float(s)) for s in step_lengths)
        return cls(step_lengths=tuple(step_lengths), pairs=pairs, **kw)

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
        if self.pairs is not None:
            pairs = np.asarray(self.pairs, dtype=float)
            if pairs.ndim != 2 or pairs.shape[1] != 2 or not np.all(np.isfinite(pairs)):
                raise ValueError("pairs must be a list of finite (step_length, height_change)")
            if np.any(pairs[:, 0] <= 0):
                raise ValueError("pairs: every step_length must be > 0")
            object.__setattr__(self, "pairs", tuple(map(tuple, pairs.tolist())))
        n = len(self.configurations)
        if n > MAX_CONFIGURATIONS:
            raise ValueError(f"at most {MAX_CONFIGURATIONS} configurations (step_lengths × "
                             f"height_changes), got {n}")
        shapes = np.asarray(self.shapes, dtype=float)
        if shapes.ndim != 2 or shapes.shape[1] != 2 or shapes.shape[0] < 1 or not np.all(
                np.isfinite(shapes)):
            raise ValueError("shapes must be a non-empty list of finite (offset, offset) pairs")
        object.__setattr__(self, "shapes", tuple(map(tuple, shapes.tolist())))
        if not (isinstance(self.grid, int) and 51 <= self.grid <= 5001):
            raise ValueError(f"grid must be an integer in [51, 5001], got {self.grid!r}")
        for name in ("slope_end",):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be finite")
        d = self.touchdown_descent
        if d is not None and not (isinstance(d, (int, float)) and math.isfinite(d)
                                  and 0.0 <= d <= 2.0):
            raise ValueError(f"touchdown_descent must lie in [0, 2] or be None, got {d!r}")

    @property
    def configurations(self) -> np.ndarray:
        """``(step_length, height_change)`` of every configuration, shape ``(C, 2)``."""
        if self.pairs is not None:
            return np.array(self.pairs, dtype=float)
        lengths, heights = np.meshgrid(self.step_lengths, self.height_changes, indexing="ij")
        return np.column_stack([lengths.ravel(), heights.ravel()])


@dataclass(frozen=True, eq=False)
class PrimitiveLibrary:
    """Primitives ``(start[k] → end[k])`` and their precomputed closed forms.

    Arrays have one row per primitive ``k`` unless noted; infeasible primitives keep
    their row with ``feasible[k] = False`` (and NaN intervals) so indices are stable.
    """

    model: Any                   # CompassGait, or a Walker for a general walker's library
    spec: Any                    # LibrarySpec, or a GaitLibrarySpec for a general walker
    configurations: np.ndarray   # (C, 2): step_length, height_change
    delta: np.ndarray            # (C,): θ̇⁺/θ̇⁻ of an impact into configuration c
    start: np.ndarray            # int, configuration the primitive starts from
    end: np.ndarray              # int, configuration it lands in
    shape: np.ndarray            # int, index into spec.shapes
    theta0: np.ndarray
    thetaf: np.ndarray
    coefficients: np.ndarray     # (K, n+1) Bézier coefficients
    feasible: np.ndarray         # bool
    gamma_f: np.ndarray
    psi_f: np.ndarray
    z_lo: np.ndarray
    z_hi: np.ndarray
    lower_limit: np.ndarray      # str: which limit binds below
    upper_limit: np.ndarray
    theta_table: np.ndarray      # (K, TABLE) phase samples
    gamma_table: np.ndarray      # (K, TABLE) Γ(θ, θ0)
    psi_table: np.ndarray        # (K, TABLE) Ψ(θ, θ0)
    torque_z: np.ndarray         # (K, TABLE) u = torque_z Z + torque_0
    torque_0: np.ndarray
    kinetic_f: np.ndarray        # kinetic energy per unit Z at impact [kg·m²]
    potential_f: np.ndarray      # potential energy at impact, stance foot at 0 [J]
    foot_path: np.ndarray        # (K, TABLE, 2) swing foot relative to the stance foot
    touchdown_from: np.ndarray   # x ahead of the stance foot beyond which the swing foot
    #                              stays above its landing height until it lands [m]
    outputs: np.ndarray | None = None  # H₀ of a general walker's constraints, (m, n)
    phase: np.ndarray | None = None    # their phase row c, (n,)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __len__(self) -> int:
        return int(self.start.size)

    @property
    def size(self) -> int:
        return len(self)

    def constraint(self, k: int) -> Any:
        """The constraint of primitive ``k``: a :class:`BezierConstraint` for the compass
        gait, a :class:`~gaitcore.vhc.outputs.VirtualConstraint` for a general walker."""
        if self.outputs is None or self.phase is None:
            return BezierConstraint(self.coefficients[k], float(self.theta0[k]),
                                    float(self.thetaf[k]))
        return VirtualConstraint(self.outputs, self.phase, float(self.theta0[k]),
                                 float(self.thetaf[k]), self.coefficients[k])

    @property
    def walker(self) -> Walker:
        """The library's walker as a :class:`Walker` (a compass gait's two-link instance)."""
        return as_walker(self.model)

    def check_walker(self, model: CompassGait | Walker) -> None:
        """Raise ValueError (naming both walkers) unless ``model`` is the library's walker:
        a library's primitives are valid for the walker they were made for only."""
        if describe_walker(model) != describe_walker(self.model):
            mine, theirs = as_walker(self.model).name, as_walker(model).name
            raise ValueError(f"this primitive library was made for walker {mine!r} "
                             f"({_summary(self.model)}), not for walker {theirs!r} "
                             f"({_summary(model)})")

    def successors(self, configuration: int) -> np.ndarray:
        """Primitives that may follow a landing in ``configuration``."""
        return np.flatnonzero(self.start == configuration)

    def feasible_from(self, configuration: int, z: float) -> np.ndarray:
        """Primitives starting from ``configuration`` whose interval contains ``Z⁺ = z``:
        a stabbing query on that configuration's interval tree, ``O(log K + k)``."""
        key = ("index", configuration)
        if key not in self._cache:
            ids = self.successors(configuration)
            ok = ids[self.feasible[ids]]
            self._cache[key] = (ok, IntervalIndex(self.z_lo[ok], self.z_hi[ok]))
        ids, tree = self._cache[key]
        return ids[tree.stab(z)]

    def step_map(self, k: int | np.ndarray) -> StepMap:
        """The step map of primitive ``k`` (or of an array of primitives at once): its
        interval, ``Γ_f, Ψ_f`` and the impact factor into its end configuration."""
        return StepMap(self.z_lo[k], self.z_hi[k], self.gamma_f[k], self.psi_f[k],
                       self.delta[self.end[k]])

    def configuration_of(self, step_length: float, height_change: float,
                         tol: float = 1e-6) -> int | None:
        """Index of the configuration with these foot displacements, or None."""
        d = np.abs(self.configurations - [step_length, height_change]).max(axis=1)
        i = int(np.argmin(d))
        return i if d[i] <= tol else None

    def step_time(self, k: int, z: float) -> float:
        """``T(Z0) = ∫ dθ / sqrt(Γ Z0 + Ψ)`` on the coarse table (Simpson) [s]."""
        zz = self.gamma_table[k] * z + self.psi_table[k]
        if np.any(zz <= 0):
            return math.inf
        return _simpson(1.0 / np.sqrt(zz), self.theta_table[k])

    def step_times(self, ks: np.ndarray, zs: np.ndarray) -> np.ndarray:
        """:meth:`step_time` of each pair ``(ks[i], zs[i])`` at once (the same sums in the
        same order, so the same floats) [s]."""
        ks, zs = np.asarray(ks, dtype=int), np.asarray(zs, dtype=float)
        zz = self.gamma_table[ks] * zs[:, None] + self.psi_table[ks]
        with np.errstate(invalid="ignore", divide="ignore"):
            t = _simpson_rows(1.0 / np.sqrt(zz), self.theta_table[ks])
        return np.where(np.any(zz <= 0, axis=1), math.inf, t)

    def effort(self, k: int, z: float) -> float:
        """``∫ u² dt = ∫ u(θ, Z)² / sqrt(Z) dθ`` along the step [N²·m²·s]."""
        zz = self.gamma_table[k] * z + self.psi_table[k]
        if np.any(zz <= 0):
            return math.inf
        if self.torque_z.ndim == 3:  # one column per motor
            u = self.torque_z[k] * zz[:, None] + self.torque_0[k]
            return _simpson(np.sum(u * u, axis=1) / np.sqrt(zz), self.theta_table[k])
        u = self.torque_z[k] * zz + self.torque_0[k]
        return _simpson(u * u / np.sqrt(zz), self.theta_table[k])

    # -- persistence -------------------------------------------------------------------
    _ARRAYS = ("configurations", "delta", "start", "end", "shape", "theta0", "thetaf",
               "coefficients", "feasible", "gamma_f", "psi_f", "z_lo", "z_hi", "lower_limit",
               "upper_limit", "theta_table", "gamma_table", "psi_table", "torque_z", "torque_0",
               "kinetic_f", "potential_f", "foot_path", "touchdown_from")

    def save(self, path: str | Path) -> Path:
        """Write the library as ``.npz`` (see the module docstring for the format)."""
        path = Path(path)
        if isinstance(self.model, CompassGait):
            meta = {"format": FORMAT, "version": VERSION, "model": self.model.to_dict(),
                    "spec": asdict(self.spec)}
        else:
            meta = {"format": FORMAT, "version": VERSION,
                    "walker": describe_walker(self.model), "spec": self.spec.to_dict()}
        arrays = {name: getattr(self, name) for name in self._ARRAYS}
        if self.outputs is not None and self.phase is not None:
            arrays.update(outputs=self.outputs, phase=self.phase)
        arrays["lower_limit"] = arrays["lower_limit"].astype("U32")
        arrays["upper_limit"] = arrays["upper_limit"].astype("U32")
        with path.open("wb") as f:
            np.savez_compressed(f, metadata=np.array(json.dumps(meta)), **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path, walker: CompassGait | Walker | None = None
             ) -> PrimitiveLibrary:
        """Read a library written by :meth:`save`; checks the format and version, and,
        given ``walker``, that the library was made for it (:meth:`check_walker`)."""
        lib = cls._read(path)
        if walker is not None:
            lib.check_walker(walker)
        return lib

    @classmethod
    def _read(cls, path: str | Path) -> PrimitiveLibrary:
        with np.load(Path(path), allow_pickle=False) as data:
            try:
                meta = json.loads(str(data["metadata"]))
            except (KeyError, ValueError) as exc:
                raise ValueError(f"{path} is not a primitive library (no metadata)") from exc
            if meta.get("format") != FORMAT or meta.get("version") != VERSION:
                raise ValueError(f"{path}: expected {FORMAT} version {VERSION}, got "
                                 f"{meta.get('format')} version {meta.get('version')}")
            arrays = {name: data[name] for name in cls._ARRAYS}
            if "walker" in meta:
                from gaitcore.planning.walker_library import GaitLibrarySpec

                return cls(model=walker_from_description(meta["walker"]),
                           spec=GaitLibrarySpec.from_dict(meta["spec"]),
                           outputs=data["outputs"], phase=data["phase"], **arrays)
        spec = meta["spec"]
        spec["shapes"] = tuple(map(tuple, spec["shapes"]))
        spec.setdefault("touchdown_descent", None)  # files from before the option existed
        if spec.get("pairs") is not None:
            spec["pairs"] = tuple(map(tuple, spec["pairs"]))
        return cls(model=CompassGait(**meta["model"]), spec=LibrarySpec(**spec), **arrays)


def describe_walker(model: CompassGait | Walker) -> dict:
    """A walker's full description as plain data (links, points, gravity, mirror): two
    walkers with equal descriptions have the same dynamics."""
    w = as_walker(model)
    return {"name": w.name, "links": [asdict(link) for link in w.links],
            "points": {k: list(v) for k, v in w.points.items()}, "gravity": w.gravity,
            "mirror": None if w.mirror is None else list(w.mirror),
            "mirror_offset": None if w.mirror_offset is None else list(w.mirror_offset)}


def walker_from_description(d: dict) -> Walker:
    """The :class:`Walker` of :func:`describe_walker`'s output (validated again)."""
    try:
        fields: list[dict[str, Any]] = [{k: tuple(v) if isinstance(v, list) else v
                                         for k, v in link.items()} for link in d["links"]]
        links = tuple(Link(**f) for f in fields)
        return Walker(name=d["name"], links=links,
                      points={k: tuple(v) for k, v in d["points"].items()},
                      gravity=d["gravity"],
                      mirror=None if d["mirror"] is None else tuple(d["mirror"]),
                      mirror_offset=None if d["mirror_offset"] is None
                      else tuple(d["mirror_offset"]))
    except (KeyError, TypeError) as exc:
        raise ValueError(f"the library's walker description is malformed: {exc}") from exc


def _summary(model: CompassGait | Walker) -> str:
    w = as_walker(model)
    return f"{w.n} links, {w.total_mass:.4g} kg"


def _simpson(f: np.ndarray, x: np.ndarray) -> float:
    h = (x[-1] - x[0]) / (x.size - 1)
    return float(h / 3.0 * (f[0] + f[-1] + 4.0 * f[1:-1:2].sum() + 2.0 * f[2:-1:2].sum()))


def _simpson_rows(f: np.ndarray, x: np.ndarray) -> np.ndarray:
    """:func:`_simpson` of each row of ``f`` over the same row of ``x``."""
    h = (x[:, -1] - x[:, 0]) / (x.shape[1] - 1)
    return h / 3.0 * (f[:, 0] + f[:, -1] + 4.0 * f[:, 1:-1:2].sum(axis=1)
                      + 2.0 * f[:, 2:-1:2].sum(axis=1))


# -- building ----------------------------------------------------------------------------
def end_slope(model: CompassGait, spec: LibrarySpec, q_minus: np.ndarray) -> float:
    """``φ'(θf)`` of every primitive landing in ``q_minus``: ``spec.slope_end``, raised
    (with ``spec.touchdown_descent`` set) to the slope at which the swing foot comes down
    onto its foothold at that ratio of downward to forward speed, where ``slope_end``
    brings it in flatter. (Through the relevant range, a more negative ``φ'(θf)`` swings
    the foot forward faster and so brings it in flatter.)"""
    if spec.touchdown_descent is None:
        return spec.slope_end
    J = model.jacobians(q_minus)["swing_foot"]     # world frame, per unit q̇
    r = -spec.touchdown_descent
    den = J[1, 1] - r * J[0, 1]
    if abs(den) < 1e-9:
        raise ValueError("the swing foot cannot come down at that touchdown_descent here")
    return max(spec.slope_end, float(-(J[1, 0] - r * J[0, 0]) / den))


def _post_impact_tangent(model: CompassGait, spec: LibrarySpec, q_minus: np.ndarray
                         ) -> np.ndarray:
    """``q̇⁺`` per unit ``θ̇⁻`` after landing in ``q_minus`` at its end slope,
    ``Δ(q⁻) [1, φ'(θf)]`` (docs/theory.md §10.1): the same for every primitive ending there."""
    return impact_matrix(model, q_minus) @ np.array([1.0, end_slope(model, spec, q_minus)])


def _design(model: CompassGait, spec: LibrarySpec, a: int, b: int, shape: int,
            configs: np.ndarray) -> BezierConstraint:
    """Primitive ``(a → b)`` of shape ``shape``, impact-invariant with every primitive
    ending in ``a``: the straight-line quintic between the end configurations, its inner
    coefficients moved by the shape's offsets, and ``ϑ_1`` set so that
    ``φ'(θ0) = q̇2⁺ / q̇1⁺``."""
    q_a = feet_configuration(model, *configs[a])
    q_start, _ = relabel(q_a, np.zeros(2))
    q_end = feet_configuration(model, *configs[b])
    post = _post_impact_tangent(model, spec, q_a)
    if post[0] <= 0.0:
        raise ValueError("the impact into this configuration reverses the walker")
    draft = BezierConstraint.from_configurations(q_start, q_end, post[1] / post[0],
                                                 end_slope(model, spec, q_end))
    coeffs = draft.coefficients.copy()
    coeffs[2] += spec.shapes[shape][0]
    coeffs[3] += spec.shapes[shape][1]
    return BezierConstraint(coeffs, draft.theta0, draft.thetaf)


def _analyse(args: tuple[CompassGait, LibrarySpec, int, int, int, np.ndarray]) -> dict:
    """Everything the library stores about one primitive (run in worker processes)."""
    model, spec, a, b, shape, configs = args
    row: dict = {"start": a, "end": b, "shape": shape}
    try:
        c = _design(model, spec, a, b, shape, configs)
    except ValueError:
        return row | {"feasible": False}
    row.update(theta0=c.theta0, thetaf=c.thetaf, coefficients=c.coefficients)
    try:
        zd = zero_dynamics(model, c, num=spec.grid)
    except ValueError:  # singular constraint: α vanishes on the step
        return row | {"feasible": False}
    iv = admissible_interval(zd, u_max=spec.u_max, min_normal_force=spec.min_normal_force,
                             mu=spec.mu)
    pick = np.linspace(0, zd.theta.size - 1, TABLE).round().astype(int)
    pts = model.points(c.configuration(zd.theta))
    path = pts["swing_foot"] - pts["stance_foot"]
    row.update(feasible=bool(iv.feasible), gamma_f=zd.Gamma_f, psi_f=zd.Psi_f,
               z_lo=iv.z_lo, z_hi=iv.z_hi, lower_limit=iv.lower_limit.value,
               upper_limit=iv.upper_limit.value, theta_table=zd.theta[pick],
               gamma_table=zd.Gamma[pick], psi_table=zd.Psi[pick],
               torque_z=zd.torque_z[pick], torque_0=zd.torque_0[pick],
               kinetic_f=float(zd.kinetic[-1]), potential_f=float(zd.potential[-1]),
               foot_path=path[pick], touchdown_from=touchdown_from(path, spec))
    return row


def touchdown_from(path: np.ndarray, spec: Any) -> float:
    """On the full grid: the farthest point ahead of ``min_step_length`` (before landing)
    where the swing foot is not above its landing height. A landing surface that reaches
    back past it would be struck early, so the planner requires the landing block to
    begin beyond it; ``inf`` when the foot comes up to its landing point from below.

    The foot's height where it first passes ``min_step_length`` is interpolated, not
    sampled: the simulator's guard starts there, and a foot below the landing height at
    that instant (a dip the grid can straddle) strikes a surface at the landing height at
    once. Then the result is just beyond ``min_step_length``, so the landing block must
    begin ahead of it."""
    ms = spec.min_step_length
    x, y = path[:-1, 0], path[:-1, 1]
    land = path[-1, 1] + 1e-9
    low = (x >= ms) & (y <= land)
    ahead = np.flatnonzero(path[:, 0] >= ms)
    low_at_start = False
    if ahead.size and ahead[0] > 0:
        i = ahead[0]
        (x0, y0), (x1, y1) = path[i - 1], path[i]
        low_at_start = y0 + (ms - x0) / (x1 - x0) * (y1 - y0) <= land
    if not (low.any() or low_at_start):
        return float(ms)
    if low.any() and low[-1]:
        return math.inf
    return max(float(x[low].max()) if low.any() else ms, ms + 1e-6)



def analyse_all(analyse: Callable[[Any], dict], jobs: list, workers: int | None,
                progress: Progress | None) -> list[dict]:
    """``analyse(job)`` for every job, in order: in this process (``workers = 1``) or on a
    pool of ``workers`` processes (default all cores), reporting ``progress(done, total)``."""
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers must be ≥ 1, got {workers}")
    rows: list[dict] = []
    if workers == 1:
        for row in map(analyse, jobs):
            rows.append(row)
            if progress:
                progress(len(rows), len(jobs))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            for row in pool.map(analyse, jobs, chunksize=max(1, len(jobs) // (8 * workers))):
                rows.append(row)
                if progress:
                    progress(len(rows), len(jobs))
    return rows

def build_library(model: CompassGait, spec: LibrarySpec | None = None, *,
                  workers: int | None = None, progress: Progress | None = None
                  ) -> PrimitiveLibrary:
    """Design and analyse every primitive ``(a → b)`` of ``spec``'s configurations.

    Args:
        model: the walker.
        spec: the configurations and design choices (default :class:`LibrarySpec`).
        workers: processes to use; default all cores, 1 runs in this process.
        progress: called as ``progress(done, total)`` as primitives complete.
    """
    spec = LibrarySpec() if spec is None else spec
    configs = spec.configurations
    for i, (length, height) in enumerate(configs):
        if math.hypot(length, height) >= 2 * model.leg_length:
            raise ValueError(f"configuration {i} ({length}, {height}) m is beyond the reach "
                             f"of legs of length {model.leg_length} m")
    n = len(configs)
    jobs = [(model, spec, a, b, s, configs) for a in range(n) for b in range(n)
            for s in range(len(spec.shapes))]
    rows = analyse_all(_analyse, jobs, workers, progress)
    delta = np.array([_impact_delta(model, spec, configs, c) for c in range(n)])
    return assemble(model, spec, configs, delta, rows)


def _impact_delta(model: CompassGait, spec: LibrarySpec, configs: np.ndarray, c: int) -> float:
    """``δ`` into configuration ``c``: with impact-invariant successors ``θ̇⁺/θ̇⁻ = q̇1⁺``
    per unit ``θ̇⁻`` (their tangent is ``[1, φ']``)."""
    return float(_post_impact_tangent(model, spec, feet_configuration(model, *configs[c]))[0])


def assemble(model: CompassGait | Walker, spec: Any, configs: np.ndarray, delta: np.ndarray,
             rows: list[dict], coefficient_shape: tuple[int, ...] = (6,),
             torque_shape: tuple[int, ...] = (TABLE,), outputs: np.ndarray | None = None,
             phase: np.ndarray | None = None) -> PrimitiveLibrary:
    """The library of the analysed primitives ``rows`` (infeasible ones keep NaN rows)."""
    k = len(rows)
    out: dict[str, Any] = {  # field → array (Any: the dict field _cache is a keyword too)
        "start": np.array([r["start"] for r in rows], dtype=int),
        "end": np.array([r["end"] for r in rows], dtype=int),
        "shape": np.array([r["shape"] for r in rows], dtype=int),
        "feasible": np.array([r.get("feasible", False) for r in rows], dtype=bool),
        "lower_limit": np.array([r.get("lower_limit", "none") for r in rows], dtype="U32"),
        "upper_limit": np.array([r.get("upper_limit", "none") for r in rows], dtype="U32"),
    }
    for name in ("theta0", "thetaf", "gamma_f", "psi_f", "z_lo", "z_hi", "kinetic_f",
                 "potential_f", "touchdown_from"):
        out[name] = np.array([r.get(name, np.nan) for r in rows], dtype=float)
    for name, shape in (("coefficients", coefficient_shape), ("theta_table", (TABLE,)),
                        ("gamma_table", (TABLE,)), ("psi_table", (TABLE,)),
                        ("torque_z", torque_shape), ("torque_0", torque_shape),
                        ("foot_path", (TABLE, 2))):
        arr = np.full((k, *shape), np.nan)
        for i, r in enumerate(rows):
            if name in r:
                arr[i] = r[name]
        out[name] = arr
    return PrimitiveLibrary(model=model, spec=spec, configurations=configs, delta=delta,
                            outputs=outputs, phase=phase, **out)
