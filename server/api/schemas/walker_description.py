"""A walker's description: its structure, parameters and drawing (:class:`WalkerDescription`,
built by :meth:`WalkerDescription.from_core`).

The drawing is gaitcore's (``gaitcore.model.drawing``) in mid-stride: both feet on the
ground :data:`STRIDE` hip heights apart, closest to the standing posture
(``gaitcore.vhc.gait_design.feet_apart`` from ``standing_configuration``: feet together,
upright), so that the legs do not hide each other; or at the coordinates' zero with the
root upright for a walker without mirror data. Each segment is on the stance side, the
swing side (the links a foot strike swaps, by the walker's mirror data) or the body.
The parameters list each number of the walker's ``links``
form with the unit and bounds of its field in :class:`~server.api.schemas.walker.LinkSpec`.
"""

from __future__ import annotations

import functools
import inspect
import math
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field

from gaitcore import WALKERS, Walker
from gaitcore.model.drawing import walker_drawing
from gaitcore.vhc.gait_design import feet_apart, standing_configuration
from server.api.schemas.walker import LinkSpec, LinksWalker, walker_form

#: The drawing's step: feet this many hip heights apart, both on the ground.
STRIDE = 0.4


def preset_text(name: str) -> str:
    """The first paragraph of the preset constructor's docstring, on one line."""
    doc = inspect.getdoc(WALKERS[name]) or name
    return " ".join(doc.split("\n\n")[0].split())


def posture(walker: Walker, q: list[float] | None = None) -> tuple[np.ndarray, str]:
    """The configuration a walker is drawn in, and which one it is."""
    if q is not None:
        if len(q) != walker.n:
            raise ValueError(f"q must have {walker.n} entries for walker {walker.name!r}, "
                             f"got {len(q)}")
        return np.array(q, dtype=float), "given"
    if walker.mirror is not None:
        stand = standing_configuration(walker)
        hip = float(walker.points_world(stand, ("hip",))[0, 1])
        if hip > 0.0:
            return feet_apart(walker, STRIDE * hip, stand), "stride"
        return stand, "standing"
    zero = np.zeros(walker.n)
    zero[0] = math.pi / 2
    return zero, "zero"


def _field_schema(model: type[BaseModel], field: str) -> dict[str, Any]:
    """A field's JSON schema: a pair's item schema, a nullable number's number schema."""
    prop = model.model_json_schema()["properties"][field]
    if "items" in prop:
        prop = {**prop["items"], **{k: v for k, v in prop.items() if k != "items"}}
    for option in prop.get("anyOf", ()):
        if option.get("type") == "number":
            prop = {**option, **{k: v for k, v in prop.items() if k != "anyOf"}}
    return prop


@functools.cache
def _bounds(model: type[BaseModel], field: str
            ) -> tuple[float | None, float | None, bool, str, str]:
    """Lower bound, upper bound, whether the lower is exclusive, unit and description of a
    field, from its JSON schema."""
    prop = _field_schema(model, field)
    lo = prop.get("minimum", prop.get("exclusiveMinimum"))
    hi = prop.get("maximum", prop.get("exclusiveMaximum"))
    return (None if lo is None else float(lo), None if hi is None else float(hi),
            "exclusiveMinimum" in prop, str(prop.get("unit", "")),
            str(prop.get("description", "")))


def parameters(form: LinksWalker) -> list[Parameter]:
    """Every number of ``form``'s links with its unit and bounds."""
    out = []
    for i, link in enumerate(form.links):
        for field in ("mass", "inertia", "com", "joint", "joint_offset", "armature",
                      "torque_limit"):
            if field == "joint" and i == 0:
                continue  # the root's joint is the stance foot
            if field == "torque_limit" and not link.actuated:
                continue
            lo, hi, above, unit, text = _bounds(LinkSpec, field)
            value: Any = getattr(link, field)
            if isinstance(value, list):
                for axis, v in zip("xy", value, strict=True):
                    out.append(Parameter(path=f"links[{i}].{field}[{'xy'.index(axis)}]",
                                         value=v, unit=unit, minimum=lo, maximum=hi,
                                         exclusive_minimum=above,
                                         description=f"{link.name} {field} {axis}",
                                         meaning=text))
                continue
            out.append(Parameter(path=f"links[{i}].{field}", value=value, unit=unit,
                                 minimum=lo, maximum=hi, exclusive_minimum=above,
                                 description=f"{link.name} {field.replace('_', ' ')}",
                                 meaning=text))
    lo, hi, _, unit, text = _bounds(LinksWalker, "gravity")
    out.append(Parameter(path="gravity", value=form.gravity, unit=unit, minimum=lo,
                         maximum=hi, exclusive_minimum=False, description="gravity",
                         meaning=f"g {text}"))
    return out


def _pair(v: np.ndarray) -> tuple[float, float]:
    return float(v[0]), float(v[1])


class Parameter(BaseModel):
    """One number of a walker's ``links`` form, with its unit and bounds."""

    path: str = Field(description="where in the form, e.g. 'links[2].mass'",
                      examples=["links[2].mass"])
    value: float | None
    unit: str
    minimum: float | None = Field(description="lower bound; null: none")
    exclusive_minimum: bool = Field(False, description="the value must exceed minimum")
    maximum: float | None = Field(description="inclusive upper bound; null: none")
    description: str = Field(description="which number, e.g. 'torso mass'")
    meaning: str = Field(description="what it is (the field's description)")


class Segment(BaseModel):
    link: int
    label: str = Field(description="what the far end is: a child's joint or a named point")
    side: Literal["stance", "swing", "body"] = Field(
        description="stance or swing side (links a foot strike swaps), or the body (torso, "
                    "hip; every link of a walker without mirror data)")
    start: tuple[float, float] = Field(description="world [m]")
    end: tuple[float, float] = Field(description="world [m]")


class Joint(BaseModel):
    link: int
    name: str
    position: tuple[float, float] = Field(description="world [m]")
    actuated: bool
    torque_limit: float | None = Field(description="[N·m]; null: none")


class Mass(BaseModel):
    link: int
    name: str
    mass: float = Field(description="[kg]")
    inertia: float = Field(description="about the centre of mass [kg·m²]")
    position: tuple[float, float] = Field(description="world centre of mass [m]")


class WalkerDescription(BaseModel):
    """A walker's structure, parameters and its drawing at a posture (world frame, x
    forward, y up, the stance foot at the origin)."""

    name: str
    preset: str | None = Field(description="the preset's name, for a preset")
    description: str
    n: int = Field(description="coordinates (= links)")
    actuated: list[str] = Field(description="the motors' joint names, in input order")
    total_mass: float = Field(description="[kg]")
    gravity: float = Field(description="[m/s²]")
    height: float = Field(description="highest point of the drawing above the stance "
                                      "foot [m]")
    can_walk: bool = Field(description="has mirror data: a foot strike can relabel it")
    posture: list[float] = Field(description="the drawing's configuration q [rad]")
    posture_source: str = Field(description="'stride' (both feet on the ground, apart, close "
                                            "to standing upright), 'standing', 'given' or "
                                            "'zero' (the coordinates' zero, root upright)")
    segments: list[Segment]
    joints: list[Joint]
    masses: list[Mass]
    points: dict[str, tuple[float, float]] = Field(description="named points, world [m]")
    parameters: list[Parameter]
    form: dict[str, Any] = Field(
        description="the walker as a 'links' spec (LinksWalker): edit and send it. Its numbers "
                    "are the walker's own, also where they lie beyond the spec's input bounds "
                    "(a URDF's gravity, a compass stance link lumping two masses): sent back, "
                    "those answer 422")

    @classmethod
    def from_core(cls, walker: Walker, preset: str | None, description: str,
                  q: list[float] | None = None) -> WalkerDescription:
        """The description of ``walker`` (drawn at ``q``, default :func:`posture`)."""
        qq, source = posture(walker, q)
        d = walker_drawing(walker, qq)
        lay = d.layout
        links = walker.links
        segments = [Segment(link=int(k), label=lay.segment_label[j], side=lay.segment_side[j],
                            start=_pair(d.segment_start[j]), end=_pair(d.segment_end[j]))
                    for j, k in enumerate(lay.segment_link)]
        joints = [Joint(link=i, name=links[i].joint_name or links[i].name,
                        position=_pair(d.joints[i]), actuated=bool(links[i].actuated),
                        torque_limit=links[i].torque_limit) for i in range(walker.n)]
        masses = [Mass(link=int(k), name=links[k].name, mass=float(lay.mass[j]),
                       inertia=float(lay.inertia[j]), position=_pair(d.masses[j]))
                  for j, k in enumerate(lay.mass_link)]
        ys = np.concatenate([d.segment_end[:, 1], d.joints[:, 1], d.masses[:, 1]])
        form = walker_form(walker)
        return cls(
            name=walker.name, preset=preset, description=description, n=walker.n,
            actuated=[links[i].joint_name or links[i].name for i in walker.actuated],
            total_mass=walker.total_mass, gravity=walker.gravity, height=float(ys.max()),
            can_walk=walker.mirror is not None, posture=[float(v) for v in qq],
            posture_source=source, segments=segments, joints=joints, masses=masses,
            points={k: _pair(v) for k, v in d.points.items()}, parameters=parameters(form),
            form=form.model_dump(mode="json"))
