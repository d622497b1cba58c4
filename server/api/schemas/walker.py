"""Any walker as a request field: a preset's name, compass parameters, links, or a URDF.

:data:`WalkerSpec` is the discriminated union: a string is a preset of
``gaitcore.WALKERS``; an object is told apart by ``kind`` — ``"compass"`` (the default, so
the compass gait's parameter object of the older endpoints keeps working), ``"links"``
(the general walker, field for field ``gaitcore.Link`` and ``gaitcore.Walker``) or
``"urdf"`` (a planar URDF document, at most :data:`MAX_URDF_BYTES`, read by
``gaitcore.load_urdf``, which refuses DTDs and entities). :func:`build_walker` turns any
of them into a ``gaitcore.Walker``; gaitcore judges what only it can (a singular mass
matrix, a mirror that is not a symmetry, a malformed URDF element) and its sentence
becomes a 422 naming the element.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, TypeVar

from pydantic import Discriminator, Field, Tag, model_validator

from gaitcore import CompassGait, Link, Walker, as_walker, load_urdf, walker_preset
from server.api.schemas.common import Angle, ModelParameters, Request

#: Largest URDF document accepted over HTTP [bytes] (a planar walker's is a few kB).
MAX_URDF_BYTES = 256 * 1024
#: At most this many links (gaitcore's own cap) and named points.
MAX_LINKS = 64
MAX_POINTS = 64

WalkerPresetName = Literal["seed", "goswami", "heavy_hip", "three_link", "rabbit"]

Length = Annotated[float, Field(ge=-100.0, le=100.0, description="[m]")]
Name = Annotated[str, Field(min_length=1, max_length=64)]
_T = TypeVar("_T")
#: JSON arrays of exactly two and three items (requests are strict: lists, not tuples).
Pair = Annotated[list[_T], Field(min_length=2, max_length=2)]
Triple = Annotated[list[_T], Field(min_length=3, max_length=3)]


def _unit(unit: str) -> dict[str, Any]:
    return {"unit": unit}


class CompassWalker(ModelParameters):
    """The compass gait's parameters (``gaitcore.CompassGait``); ``kind`` may be left out."""

    kind: Literal["compass"] = "compass"

    def build(self) -> CompassGait:
        return CompassGait(**self.model_dump(exclude={"kind"}))


class LinkSpec(Request):
    """One rigid link and the revolute joint to its parent (``gaitcore.Link``)."""

    name: Name = Field(description="unique name")
    parent: int = Field(ge=-1, le=MAX_LINKS - 1,
                        description="index of the parent link; -1 for link 0, the root "
                                    "pivoting on the stance foot")
    com: Pair[Length] = Field(
        description="centre of mass in the link's frame [m]", json_schema_extra=_unit("m"))
    mass: float = Field(ge=0.0, le=1e5, description="[kg]", json_schema_extra=_unit("kg"))
    inertia: float = Field(ge=0.0, le=1e5, description="about the centre of mass [kg·m²]",
                           json_schema_extra=_unit("kg·m²"))
    joint: Pair[Length] = Field(
        [0.0, 0.0], description="joint position in the parent's frame [m] (ignored for "
                                "the root)", json_schema_extra=_unit("m"))
    joint_offset: Angle = Field(0.0, description="θ = θ_parent + joint_offset + q [rad]",
                                json_schema_extra=_unit("rad"))
    armature: float = Field(0.0, ge=0.0, le=1e4,
                            description="reflected rotor inertia on the joint [kg·m²]",
                            json_schema_extra=_unit("kg·m²"))
    actuated: bool = Field(False, description="a motor drives this joint (never the root)")
    torque_limit: float | None = Field(None, gt=0.0, le=1e6,
                                       description="motor torque bound [N·m]; null: none",
                                       json_schema_extra=_unit("N·m"))
    joint_name: str = Field("", max_length=64, description="the joint's name")


class PointSpec(Request):
    """A named point of a link, in the link's frame."""

    link: int = Field(ge=0, le=MAX_LINKS - 1, description="link index")
    x: float = Field(ge=-100.0, le=100.0, description="[m]")
    y: float = Field(ge=-100.0, le=100.0, description="[m]")


class LinksWalker(Request):
    """The general planar walker (``gaitcore.Walker``, docs/theory.md §4.1)."""

    kind: Literal["links"]
    name: Name = "walker"
    links: list[LinkSpec] = Field(min_length=1, max_length=MAX_LINKS,
                                  description="parents before children, link 0 the root")
    points: dict[Name, PointSpec] = Field(
        max_length=MAX_POINTS, description="named points; 'swing_foot' and 'hip' required")
    gravity: float = Field(9.81, ge=1e-2, le=100.0, description="[m/s²]",
                           json_schema_extra=_unit("m/s²"))
    mirror: list[int] | None = Field(None, max_length=MAX_LINKS,
                                     description="link i becomes link mirror[i] at a foot "
                                                 "strike; null: the walker cannot relabel")
    mirror_offset: list[Angle] | None = Field(None, max_length=MAX_LINKS,
                                              description="θ⁺[mirror[i]] = θ⁻[i] + "
                                                          "mirror_offset[i] [rad]")

    def build(self) -> Walker:
        links = tuple(Link(s.name, s.parent, com=(s.com[0], s.com[1]), mass=s.mass,
                           inertia=s.inertia, joint=(s.joint[0], s.joint[1]),
                           joint_offset=s.joint_offset, armature=s.armature,
                           actuated=s.actuated, torque_limit=s.torque_limit,
                           joint_name=s.joint_name) for s in self.links)
        points = {k: (p.link, p.x, p.y) for k, p in self.points.items()}
        return Walker(self.name, links, points, gravity=self.gravity,
                      mirror=None if self.mirror is None else tuple(self.mirror),
                      mirror_offset=None if self.mirror_offset is None
                      else tuple(self.mirror_offset))


class UrdfPoint(Request):
    """A point of a URDF link: its name and the position in the link's frame."""

    link: Name
    xyz: Triple[Length] = Field(
        description="[m]")


class UrdfWalker(Request):
    """A planar URDF robot (``gaitcore.load_urdf``): joints about one horizontal axis,
    ``fixed`` joints folded away. The optional ``<walker>`` element, or these fields, name
    the stance foot, the points and the mirror pairs."""

    kind: Literal["urdf"]
    urdf: str = Field(min_length=1, max_length=MAX_URDF_BYTES,
                      description=f"the URDF document, at most {MAX_URDF_BYTES} bytes; no "
                                  "DOCTYPE, entities or external references")
    stance_foot: UrdfPoint | None = None
    points: dict[Name, UrdfPoint] | None = Field(None, max_length=MAX_POINTS)
    mirror: list[Pair[Name]] | None = Field(
        None, max_length=MAX_LINKS, description="pairs of links that swap at a foot strike")
    rotor_inertia: bool = Field(False, description="add reduction² × motor inertia of the "
                                                   "<transmission> elements")
    gravity: float | None = Field(None, ge=1e-2, le=100.0, description="[m/s²]")
    name: Name | None = None

    @model_validator(mode="after")
    def _size_in_bytes(self) -> UrdfWalker:
        size = len(self.urdf.encode("utf-8"))
        if size > MAX_URDF_BYTES:
            raise ValueError(f"urdf must be at most {MAX_URDF_BYTES} bytes, got {size}")
        return self

    def build(self) -> Walker:
        # As bytes: a string not starting with '<' would be taken for a file path.
        return load_urdf(
            self.urdf.encode("utf-8"),
            stance_foot=None if self.stance_foot is None else (self.stance_foot.link,
                                                               self.stance_foot.xyz),
            points=None if self.points is None else {k: (p.link, p.xyz)
                                                     for k, p in self.points.items()},
            mirror=None if self.mirror is None else [(a, b) for a, b in self.mirror],
            rotor_inertia=self.rotor_inertia, gravity=self.gravity, name=self.name)


def _walker_tag(value: object) -> str | None:
    if isinstance(value, str):
        return "preset"
    if isinstance(value, dict):
        kind = value.get("kind", "compass")
        return kind if isinstance(kind, str) else None
    return getattr(value, "kind", None)


#: Any walker: a preset's name, or an object told apart by ``kind``.
WalkerSpec = Annotated[
    Annotated[WalkerPresetName, Tag("preset")] | Annotated[CompassWalker, Tag("compass")]
    | Annotated[LinksWalker, Tag("links")] | Annotated[UrdfWalker, Tag("urdf")],
    Discriminator(_walker_tag, custom_error_type="walker_kind",
                  custom_error_message="model must be a preset name or an object whose kind "
                                       "is 'compass' (the default), 'links' or 'urdf'"),
    Field(description="a preset name ('seed', 'goswami', 'heavy_hip', 'three_link', "
                      "'rabbit'), compass parameters ({kind: 'compass', leg_mass, …}), "
                      "links ({kind: 'links', links, points, …}) or a URDF document "
                      "({kind: 'urdf', urdf})"),
]


def build_walker(spec: str | CompassWalker | LinksWalker | UrdfWalker) -> Walker:
    """The ``gaitcore.Walker`` of a spec; gaitcore's ``ValueError`` for what it rejects."""
    if isinstance(spec, str):
        return walker_preset(spec)
    if isinstance(spec, CompassWalker):
        return as_walker(spec.build())
    return spec.build()


def walker_form(walker: Walker) -> LinksWalker:
    """The ``links`` form of any walker: building it gives the same walker.

    Not validated against the form's bounds: a walker gaitcore accepted (from a URDF, or
    compass parameters whose lumped link is heavier than one link may be) is described
    as it is; sent back as input, the form's bounds apply.
    """
    links = [LinkSpec.model_construct(
        name=k.name, parent=k.parent, com=list(k.com), mass=k.mass, inertia=k.inertia,
        joint=list(k.joint), joint_offset=k.joint_offset, armature=k.armature,
        actuated=bool(k.actuated), torque_limit=k.torque_limit, joint_name=k.joint_name)
        for k in walker.links]
    points = {name: PointSpec.model_construct(link=k, x=x, y=y)
              for name, (k, x, y) in walker.points.items() if name != "stance_foot"}
    return LinksWalker.model_construct(
        kind="links", name=walker.name, links=links, points=points, gravity=walker.gravity,
        mirror=None if walker.mirror is None else list(walker.mirror),
        mirror_offset=None if walker.mirror_offset is None else list(walker.mirror_offset))


class DescribeRequest(Request):
    """A walker and, optionally, the posture to draw it in."""

    model: WalkerSpec = "rabbit"
    q: list[Angle] | None = Field(None, max_length=MAX_LINKS,
                                  description="configuration to draw [rad]; default the "
                                              "standing posture")
