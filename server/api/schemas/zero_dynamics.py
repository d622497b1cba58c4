"""POST /api/zero-dynamics: a constraint's closed-form zero dynamics, limits and gait.

Arrays are sampled on the response grid (at most ``max_points`` points taken from the
full grid of ``num``); every scalar is computed on the full grid. A number that is not
finite (``Z_hi`` with no upper limit, ``T`` of an entry speed that stalls, ``Z*`` with no
fixed point) is ``null``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, Field, model_validator

from gaitcore import (
    AdmissibleInterval,
    Constraint,
    GaitStatus,
    HybridZeroDynamics,
    HZDInterval,
    ImpactFactor,
    Limit,
    RestrictedFixedPoint,
    Slope,
    StepPrediction,
    VirtualConstraint,
    ZeroDynamics,
)
from server.api.schemas.common import Request, Two
from server.api.schemas.constraint import (
    MAX_GRID,
    AnyConstraintSpec,
    ResolvedConstraint,
    ResolvedOutputs,
    constraint_dict,
    output_names,
    outputs_dict,
)
from server.api.schemas.walker import WalkerSpec

#: Most points of each array in a response (the grid itself may be finer).
MAX_POINTS = 2001
#: Most entry speeds for step times, and for phase-portrait curves.
MAX_SPEEDS, MAX_CURVES = 64, 32
#: Steps iterated from each portrait speed by default and at most; most return-map points.
DEFAULT_ITERATES, MAX_ITERATES, MAX_MAP_POINTS = 10, 100, 1001

EntrySpeed = Annotated[float, Field(ge=0.0, le=1e4, description="Z0 = θ̇0² [rad²/s²]")]


class ZeroDynamicsRequest(Request):
    """A constraint on a walker, the ground under the stance foot and the limits."""

    model: WalkerSpec = "goswami"
    constraint: AnyConstraintSpec
    next_constraint: AnyConstraintSpec | None = Field(
        None, description="the constraint after the foot strike, for δ and the fixed point "
                          "(default: the same one again, a periodic gait); of the same "
                          "family as constraint (the compass gait's q2 = φ(q1), or outputs)")
    slope: float | None = Field(None, gt=-math.pi / 4, lt=math.pi / 4,
                                description="terrain slope angle [rad] under the stance foot "
                                            "(positive descends forward); default flat")
    normal: Two[Annotated[float, Field(ge=-1e3, le=1e3)]] | None = Field(
        None, description="or the upward terrain normal (world x forward, y up), any length")
    u_max: float | None = Field(None, gt=0.0, le=1e5,
                                description="|u| ≤ u_max [N·m], every motor (a general "
                                            "walker's default: its own joint limits)")
    min_normal_force: float | None = Field(None, ge=-1e6, le=1e6,
                                           description="F_n ≥ this [N] (0: the foot stays down)")
    mu: float | None = Field(None, ge=0.0, le=100.0, description="|F_t| ≤ μ F_n [–]")
    num: int = Field(501, ge=7, le=MAX_GRID, description="θ grid points of the computation")
    max_points: int = Field(501, ge=7, le=MAX_POINTS,
                            description="most points per array in the response")
    step_time_z0: Annotated[list[EntrySpeed], Field(max_length=MAX_SPEEDS)] = Field(
        default_factory=list, description="entry speeds Z0 whose step time T(Z0) to report")
    portrait_z0: Annotated[list[EntrySpeed], Field(max_length=MAX_CURVES)] = Field(
        default_factory=list, description="entry speeds Z0 whose curve Z(θ; Z0) to report, "
                                          "and whose step-to-step iterates Z⁺ₖ")
    iterate_steps: int = Field(DEFAULT_ITERATES, ge=0, le=MAX_ITERATES,
                               description="steps of the restricted map iterated from each "
                                           "portrait_z0 (step_iterates)")
    return_map_z: Annotated[list[EntrySpeed], Field(max_length=MAX_MAP_POINTS)] | None = Field(
        None, description="post-impact speeds Z⁺ at which to evaluate the restricted map "
                          "(return_map); default: 61 points from 0 to 1.6 × the largest of "
                          "z_lo, z_hi, Z* and 0.1, and Z* itself")

    @model_validator(mode="after")
    def _one_ground(self) -> ZeroDynamicsRequest:
        if self.slope is not None and self.normal is not None:
            raise ValueError("give the terrain as slope or as normal, not both")
        if self.normal is not None:
            nx, ny = self.normal
            if not (ny > 0.0 and ny >= abs(nx) * 1e-3):
                raise ValueError(f"normal must point up (normal[1] > 0, at most ~89.9° from "
                                 f"vertical), got {self.normal}")
        return self

    def unit_normal(self) -> np.ndarray:
        if self.normal is not None:
            n = np.array(self.normal, dtype=float)
            return n / np.hypot(*n)
        return np.asarray(Slope(self.slope or 0.0).normal(0.0), dtype=float)


# Literals of the core's names (pydantic documents each as an inline enum, which the UI
# reads); mypy cannot evaluate a Literal built at run time, so it checks them as str.
if TYPE_CHECKING:
    LimitName = str
    GaitStatusName = str
else:
    LimitName = Literal[tuple(limit.value for limit in Limit)]
    GaitStatusName = Literal[tuple(s.value for s in GaitStatus)]
Numbers = list[float | None]


class Admissible(BaseModel):
    """Entry speeds ``Z0 ∈ (z_lo, z_hi)`` from which the step respects every limit."""

    z_lo: float | None = Field(description="[rad²/s²]; null when no speed is admissible")
    z_hi: float | None = Field(description="[rad²/s²]; null when nothing bounds it")
    lower_limit: LimitName = Field(description="what binds below")
    upper_limit: LimitName = Field(description="what binds above ('none': nothing)")
    theta_lo: float | None = Field(description="θ where the lower limit binds [rad]")
    theta_hi: float | None = Field(description="θ where the upper limit binds [rad]")
    feasible: bool
    message: str


class ImpactOut(BaseModel):
    """The foot strike from the end of ``constraint`` to the start of ``next_constraint``."""

    delta: float = Field(description="δ: θ̇⁺ = δ θ̇⁻")
    invariance_defect: float = Field(description="|q̇⁺ − δ Φ_next'(θ0)| per unit θ̇⁻; 0 "
                                                 "for an impact-invariant pair")
    defect: tuple[float, float] = Field(description="q̇⁺ − δ Φ_next'(θ0) per unit θ̇⁻")
    post_velocity: tuple[float, float] = Field(description="q̇⁺ per unit θ̇⁻")
    slope_required: float | None = Field(description="start slope φ_next'(θ0) that would "
                                                     "make the pair invariant")
    configuration_gap: float = Field(description="|relabel(Φ(θf)) − Φ_next(θ0)| [rad]; "
                                                 "≈ 0 if the next step may follow")


class FixedPointOut(BaseModel):
    """``Z* = δ²Ψ_f / (1 − δ²Γ_f)``: the constraint repeated with this δ (docs/theory.md §10)."""

    status: GaitStatusName
    message: str
    z_star: float | None = Field(description="post-impact θ̇² [rad²/s²]")
    theta_dot_plus: float | None = Field(description="[rad/s]")
    theta_dot_minus: float | None = Field(description="[rad/s]")
    multiplier: float | None = Field(description="δ²Γ_f; stable iff < 1")
    period: float | None = Field(description="step time T(Z*) [s]")


class StepTime(BaseModel):
    z0: float
    T: float | None = Field(description="[s]; null if the walker stalls (Z0 below the "
                                        "minimum entry speed)")


class PortraitCurve(BaseModel):
    z0: float
    Z: Numbers = Field(description="Z(θ; Z0) = Γ Z0 + Ψ on `theta` [rad²/s²]; θ̇ = √Z "
                                   "where Z > 0")
    completes: bool = Field(description="Z > 0 on the whole step (the walker gets over)")


class FeasibleBand(BaseModel):
    """The speeds allowed at each θ of `theta` under the request's limits (docs/theory.md
    §9.3, gaitcore.feasible_band): ``z_lo ≤ Z ≤ z_hi``; the portrait's shading."""

    z_lo: Numbers = Field(description="[rad²/s²]; 0 where only Z > 0 binds")
    z_hi: Numbers = Field(description="[rad²/s²]; null where nothing bounds Z above "
                                      "(or, with z_lo > z_hi, where no Z is allowed)")


class ReturnMap(BaseModel):
    """The restricted map ``Z⁺ₖ₊₁ = δ² (Γ_f Z⁺ₖ + Ψ_f)`` (docs/theory.md §10.3,
    gaitcore.restricted_map) at the points ``z``."""

    z: list[float] = Field(description="Z⁺ₖ [rad²/s²], increasing")
    z_next: Numbers = Field(description="Z⁺ₖ₊₁ [rad²/s²]")


class StepIterates(BaseModel):
    """The restricted map iterated from one entry speed (gaitcore.predict_steps)."""

    z0: float
    z_plus: Numbers = Field(description="Z⁺ₖ, k = 0 … completed [rad²/s²] (null past the "
                                        "largest double)")
    z_minus: Numbers = Field(description="Z just before each impact [rad²/s²]")
    completed: int = Field(description="steps completed before the walker stalled")
    message: str = Field(description="empty, or why the iteration stopped")


@dataclass(frozen=True, eq=False)
class ZeroDynamicsAnalysis:
    """What gaitcore computed for one request (:mod:`server.compute.tasks.constraints`),
    the input of :meth:`ZeroDynamicsResult.from_core`. ``grid``: the indices of the full
    grid kept in the response; ``portrait``: ``Z(θ; Z0)`` on the full grid, one row per
    ``portrait_z0``; ``band``: :func:`gaitcore.feasible_band`; ``return_map``: ``(z,
    z_next)``."""

    zd: ZeroDynamics
    after: Constraint
    factor: ImpactFactor
    interval: AdmissibleInterval
    fixed_point: RestrictedFixedPoint
    grid: np.ndarray
    step_time_z0: Sequence[float]
    step_times: np.ndarray
    portrait_z0: Sequence[float]
    portrait: np.ndarray
    band: tuple[np.ndarray, np.ndarray]
    return_map: tuple[np.ndarray, np.ndarray]
    iterates: Sequence[StepPrediction]


def _finite(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _band(band: tuple[np.ndarray, np.ndarray], k: np.ndarray) -> FeasibleBand:
    """The band on the response grid ``k`` (an infinite edge is serialised as null)."""
    return FeasibleBand.model_construct(z_lo=band[0][k].tolist(), z_hi=band[1][k].tolist())


def _resolved(c: Constraint) -> ResolvedConstraint:
    spec: dict[str, Any] = constraint_dict(c)
    return ResolvedConstraint.model_construct(**spec)



class ZeroDynamicsResult(BaseModel):
    """``α θ̈ + β θ̇² + γ = 0`` (docs/theory.md §8.1), ``Z(θ) = Γ Z0 + Ψ`` (3.3) and what follows.

    Torque and the stance-foot reaction are affine in ``Z = θ̇²`` at each θ:
    ``u = torque_z Z + torque_0`` and likewise ``F_n``, ``F_t``; with ``Z = Γ Z0 + Ψ``
    a UI can shade the entry speeds where a limit fails at each θ.
    """

    constraint: ResolvedConstraint
    next_constraint: ResolvedConstraint
    normal: tuple[float, float] = Field(description="unit upward terrain normal used")
    num: int = Field(description="points of the computation grid")
    theta: list[float] = Field(description="response grid [rad] (a subset of the full grid, "
                                           "both ends included)")
    alpha: Numbers = Field(description="α = B⊥ M Φ' [kg·m²]")
    beta: Numbers = Field(description="β = B⊥ (M Φ'' + C Φ') [kg·m²]")
    gamma: Numbers = Field(description="γ = B⊥ G [N·m]")
    Gamma: Numbers = Field(description="Γ(θ, θ0) [–]")
    Psi: Numbers = Field(description="Ψ(θ, θ0) [rad²/s²]")
    kinetic: Numbers = Field(description="kinetic energy = kinetic · Z [kg·m²]")
    potential: Numbers = Field(description="V(Φ) [J], stance foot at height 0")
    torque_z: Numbers = Field(description="hip torque u = torque_z Z + torque_0 [N·m]")
    torque_0: Numbers
    normal_force_z: Numbers = Field(description="F_n = normal_force_z Z + normal_force_0 [N]")
    normal_force_0: Numbers
    tangential_force_z: Numbers = Field(description="F_t (forward along the ground) "
                                                    "= tangential_force_z Z + "
                                                    "tangential_force_0 [N]")
    tangential_force_0: Numbers
    Gamma_f: float | None = Field(description="Γ(θf, θ0): the step's gain on Z")
    Psi_f: float | None = Field(description="Ψ(θf, θ0) [rad²/s²]")
    min_entry_speed: float | None = Field(description="least Z0 with Z > 0 on the whole "
                                                      "step [rad²/s²]")
    admissible: Admissible
    impact: ImpactOut
    fixed_point: FixedPointOut
    step_times: list[StepTime]
    portrait: list[PortraitCurve]
    feasible_band: FeasibleBand
    return_map: ReturnMap
    step_iterates: list[StepIterates] = Field(description="one per portrait_z0")

    @classmethod
    def from_core(cls, a: ZeroDynamicsAnalysis) -> ZeroDynamicsResult:
        """The response of one analysis, built without validating it again (gaitcore made
        it; the request was validated at the boundary)."""
        zd, k, iv, fp, factor = a.zd, a.grid, a.interval, a.fixed_point, a.factor
        fz, f0 = zd.resolved_forces()
        arrays = {"alpha": zd.alpha, "beta": zd.beta, "gamma": zd.gamma, "Gamma": zd.Gamma,
                  "Psi": zd.Psi, "kinetic": zd.kinetic, "potential": zd.potential,
                  "torque_z": zd.torque_z, "torque_0": zd.torque_0, "normal_force_z": fz[0],
                  "normal_force_0": f0[0], "tangential_force_z": fz[1], "tangential_force_0": f0[1]}
        return cls.model_construct(
            constraint=_resolved(zd.constraint), next_constraint=_resolved(a.after),
            normal=tuple(zd.normal.tolist()), num=int(zd.theta.size), theta=zd.theta[k].tolist(),
            **{name: v[k].tolist() for name, v in arrays.items()},
            Gamma_f=_finite(zd.Gamma_f), Psi_f=_finite(zd.Psi_f),
            min_entry_speed=_finite(zd.min_entry_speed),
            admissible=Admissible.model_construct(
                z_lo=iv.z_lo, z_hi=iv.z_hi, lower_limit=iv.lower_limit.value,
                upper_limit=iv.upper_limit.value, theta_lo=iv.theta_lo, theta_hi=iv.theta_hi,
                feasible=bool(iv.feasible), message=iv.message),
            impact=ImpactOut.model_construct(
                delta=float(factor.delta), invariance_defect=float(factor.invariance_defect),
                defect=tuple(factor.defect.tolist()),
                post_velocity=tuple(factor.post_velocity.tolist()),
                slope_required=float(factor.slope_required),
                configuration_gap=float(factor.configuration_gap)),
            fixed_point=FixedPointOut.model_construct(
                status=fp.status.value, message=fp.message, z_star=fp.z_star,
                theta_dot_plus=fp.theta_dot_plus, theta_dot_minus=fp.theta_dot_minus,
                multiplier=fp.multiplier, period=fp.period),
            step_times=[StepTime.model_construct(z0=float(z0), T=float(t))
                        for z0, t in zip(a.step_time_z0, a.step_times, strict=True)],
            portrait=[PortraitCurve.model_construct(z0=float(z0), Z=a.portrait[i, k].tolist(),
                                                    completes=bool(np.all(a.portrait[i] > 0.0)))
                      for i, z0 in enumerate(a.portrait_z0)],
            feasible_band=_band(a.band, k),
            return_map=ReturnMap.model_construct(z=a.return_map[0].tolist(),
                                                 z_next=a.return_map[1].tolist()),
            step_iterates=[StepIterates.model_construct(
                z0=float(z0), z_plus=p.z_plus.tolist(), z_minus=p.z_minus.tolist(),
                completed=int(p.completed), message=p.message)
                for z0, p in zip(a.portrait_z0, a.iterates, strict=True)])



# -- a general walker's outputs (docs/theory.md §13) ------------------------------------
class WalkerAdmissible(BaseModel):
    """Entry speeds ``Z⁺ ∈ (z_lo, z_hi)`` from which the step respects every limit
    (gaitcore.hzd_admissible_interval)."""

    z_lo: float | None = Field(description="[rad²/s²]; null when no speed is admissible")
    z_hi: float | None = Field(description="[rad²/s²]; null when nothing bounds it")
    lower_limit: str = Field(description="what binds below: 'positive_speed', "
                                         "'torque:<joint>', 'normal_force', 'friction' or "
                                         "'none'")
    upper_limit: str = Field(description="what binds above, likewise")
    theta_lo: float | None = Field(description="θ where the lower limit binds [rad]")
    theta_hi: float | None = Field(description="θ where the upper limit binds [rad]")
    feasible: bool
    message: str


class WalkerImpactOut(BaseModel):
    """The foot strike from the end of ``constraint`` to the start of ``next_constraint``
    (gaitcore.hzd_impact_factor); velocities in the walker's n coordinates."""

    delta: float = Field(description="δ: θ̇⁺ = δ θ̇⁻")
    invariance_defect: float = Field(description="|q̇⁺ − δ Φ_next'(θ⁺)| per unit θ̇⁻; 0 "
                                                 "for an impact-invariant pair")
    defect: list[float] = Field(description="q̇⁺ − δ Φ_next'(θ⁺) per unit θ̇⁻")
    post_velocity: list[float] = Field(description="q̇⁺ per unit θ̇⁻")
    slope_required: float | None = Field(description="the phase rate c q̇⁺ per unit θ̇⁻ "
                                                     "(what δ is on an invariant pair)")
    configuration_gap: float = Field(description="|q⁺ − Φ_next(θ⁺)| [rad]; ≈ 0 if the next "
                                                 "step may follow")


class MotorTorque(BaseModel):
    """One motor's torque on the manifold, ``u = z Z + zero`` at each θ [N·m]."""

    name: str = Field(description="the joint")
    z: Numbers = Field(description="[N·m per rad²/s²]")
    zero: Numbers = Field(description="[N·m]")


@dataclass(frozen=True, eq=False)
class WalkerZeroDynamicsAnalysis:
    """What gaitcore computed for one request on a general walker's outputs, the input of
    :meth:`WalkerZeroDynamicsResult.from_core` (fields as :class:`ZeroDynamicsAnalysis`;
    ``band``: :func:`gaitcore.hzd_feasible_band`)."""

    zd: HybridZeroDynamics
    after: VirtualConstraint
    factor: ImpactFactor
    interval: HZDInterval
    fixed_point: RestrictedFixedPoint
    grid: np.ndarray
    step_time_z0: Sequence[float]
    step_times: np.ndarray
    portrait_z0: Sequence[float]
    portrait: np.ndarray
    band: tuple[np.ndarray, np.ndarray]
    return_map: tuple[np.ndarray, np.ndarray]
    iterates: Sequence[StepPrediction]


def _outputs(c: VirtualConstraint) -> ResolvedOutputs:
    spec: dict[str, Any] = outputs_dict(c)
    return ResolvedOutputs.model_construct(**spec)


class WalkerZeroDynamicsResult(BaseModel):
    """A general walker's hybrid zero dynamics ``α θ̈ + β θ̇² + γ = 0`` on ``y = 0``
    (docs/theory.md §13.2), ``Z(θ) = Γ Z⁺ + Ψ`` and what follows, as
    :class:`ZeroDynamicsResult` for the compass gait; one torque per motor."""

    walker: str
    outputs: list[str] = Field(description="each output's name (its joint), H0's row order")
    constraint: ResolvedOutputs
    next_constraint: ResolvedOutputs
    normal: tuple[float, float] = Field(description="unit upward terrain normal used")
    num: int = Field(description="points of the computation grid")
    theta: list[float] = Field(description="response grid [rad] (a subset of the full grid, "
                                           "both ends included)")
    alpha: Numbers = Field(description="α = B⊥ M Φ' [kg·m²]")
    beta: Numbers = Field(description="β = B⊥ (M Φ'' + C Φ') [kg·m²]")
    gamma: Numbers = Field(description="γ = B⊥ G [N·m]")
    Gamma: Numbers = Field(description="Γ(θ, θ⁺) [–]")
    Psi: Numbers = Field(description="Ψ(θ, θ⁺) [rad²/s²]")
    kinetic: Numbers = Field(description="kinetic energy = kinetic · Z [kg·m²]")
    potential: Numbers = Field(description="V(Φ) [J], stance foot at height 0")
    torques: list[MotorTorque] = Field(description="one per motor")
    normal_force_z: Numbers = Field(description="F_n = normal_force_z Z + normal_force_0 [N]")
    normal_force_0: Numbers
    tangential_force_z: Numbers = Field(description="F_t (forward along the ground) "
                                                    "= tangential_force_z Z + "
                                                    "tangential_force_0 [N]")
    tangential_force_0: Numbers
    swing_foot: list[tuple[float, float]] = Field(
        description="world (x, y) of the swing foot relative to the stance foot [m]")
    Gamma_f: float | None = Field(description="Γ(θ⁻, θ⁺): the step's gain on Z")
    Psi_f: float | None = Field(description="Ψ(θ⁻, θ⁺) [rad²/s²]")
    min_entry_speed: float | None = Field(description="least Z⁺ with Z > 0 on the whole "
                                                      "step [rad²/s²]")
    admissible: WalkerAdmissible
    impact: WalkerImpactOut
    fixed_point: FixedPointOut
    step_times: list[StepTime]
    portrait: list[PortraitCurve]
    feasible_band: FeasibleBand = Field(description="the speeds allowed at each θ under "
                                                    "every motor's torque limit, the normal "
                                                    "force and friction "
                                                    "(gaitcore.hzd_feasible_band)")
    return_map: ReturnMap
    step_iterates: list[StepIterates] = Field(description="one per portrait_z0")

    @classmethod
    def from_core(cls, a: WalkerZeroDynamicsAnalysis) -> WalkerZeroDynamicsResult:
        """The response of one analysis, built without validating it again."""
        zd, k, iv, fp, factor = a.zd, a.grid, a.interval, a.fixed_point, a.factor
        fz, f0 = zd.normal_tangent()
        arrays = {"alpha": zd.alpha, "beta": zd.beta, "gamma": zd.gamma, "Gamma": zd.Gamma,
                  "Psi": zd.Psi, "kinetic": zd.kinetic, "potential": zd.potential,
                  "normal_force_z": fz[0], "normal_force_0": f0[0],
                  "tangential_force_z": fz[1], "tangential_force_0": f0[1]}
        names = output_names(zd.walker, zd.constraint)
        joints = [zd.walker.links[i].joint_name or zd.walker.links[i].name
                  for i in zd.walker.actuated]
        return cls.model_construct(
            walker=zd.walker.name, outputs=names, constraint=_outputs(zd.constraint),
            next_constraint=_outputs(a.after), normal=tuple(zd.normal.tolist()),
            num=int(zd.theta.size), theta=zd.theta[k].tolist(),
            **{name: v[k].tolist() for name, v in arrays.items()},
            torques=[MotorTorque.model_construct(name=name, z=zd.torque_z[k, j].tolist(),
                                                 zero=zd.torque_0[k, j].tolist())
                     for j, name in enumerate(joints)],
            swing_foot=list(map(tuple, zd.swing_foot[k].tolist())),
            Gamma_f=_finite(zd.Gamma_f), Psi_f=_finite(zd.Psi_f),
            min_entry_speed=_finite(zd.min_entry_speed),
            admissible=WalkerAdmissible.model_construct(
                z_lo=_finite(iv.z_lo), z_hi=_finite(iv.z_hi), lower_limit=iv.lower_limit,
                upper_limit=iv.upper_limit, theta_lo=_finite(iv.theta_lo),
                theta_hi=_finite(iv.theta_hi), feasible=bool(iv.feasible),
                message=iv.message),
            impact=WalkerImpactOut.model_construct(
                delta=float(factor.delta), invariance_defect=float(factor.invariance_defect),
                defect=factor.defect.tolist(), post_velocity=factor.post_velocity.tolist(),
                slope_required=_finite(factor.slope_required),
                configuration_gap=float(factor.configuration_gap)),
            fixed_point=FixedPointOut.model_construct(
                status=fp.status.value, message=fp.message, z_star=fp.z_star,
                theta_dot_plus=fp.theta_dot_plus, theta_dot_minus=fp.theta_dot_minus,
                multiplier=fp.multiplier, period=fp.period),
            step_times=[StepTime.model_construct(z0=float(z0), T=float(t))
                        for z0, t in zip(a.step_time_z0, a.step_times, strict=True)],
            portrait=[PortraitCurve.model_construct(z0=float(z0), Z=a.portrait[i, k].tolist(),
                                                    completes=bool(np.all(a.portrait[i] > 0.0)))
                      for i, z0 in enumerate(a.portrait_z0)],
            feasible_band=_band(a.band, k),
            return_map=ReturnMap.model_construct(z=a.return_map[0].tolist(),
                                                 z_next=a.return_map[1].tolist()),
            step_iterates=[StepIterates.model_construct(
                z0=float(z0), z_plus=p.z_plus.tolist(), z_minus=p.z_minus.tolist(),
                completed=int(p.completed), message=p.message)
                for z0, p in zip(a.portrait_z0, a.iterates, strict=True)])
