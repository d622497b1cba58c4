"""The 3D scene of one shown walk, built once; each frame only moves three nodes.

Scene tree (stable names; everything under ``/world`` so one removal clears a walk)::

    /world/terrain/block_000 …   boxes, stones or the extruded ramp (green; pit brown)
    /world/plan/foothold_000 …   planned footholds (cyan pads)
    /world/impacts/impact_000 …  foot strikes, shown as playback passes them (red)
    /world/trail/chunk_000 …     the hip's path so far (purple line segments)
    /world/walker/stance_leg     frame at the stance foot, +z along the leg (blue leg)
    /world/walker/swing_leg      frame at the swing foot (orange leg)
    /world/walker/hip            the hip mass

Any other walker has, instead of the three walker nodes, one capsule per link segment and
one sphere per link mass (:func:`server.viz.geometry.walker_poses`)::

    /world/walker/segment_00 …   frame at the segment's start, +z along it (a capsule)
    /world/walker/mass_00 …      a link's mass at its centre of mass

Colours follow the *role*, not the physical leg: at each impact the blue leg becomes the
one that just landed (a walker's stance-side links blue, swing-side orange, the body
slate). Mass spheres have radius ∝ mass^(1/3) (:func:`poses.mass_radius`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import viser

from gaitcore.model.compass import CompassGait
from server.viz.geometry import (
    Box,
    Prism,
    mass_name,
    segment_lengths,
    segment_name,
    terrain_solids,
    trail_chunks,
    view_extent,
)
from server.viz.poses import SCENE_UP, mass_radius
from server.viz.track import State, Track

STANCE_COLOR = (31, 84, 200)
SWING_COLOR = (245, 133, 24)
MASS_COLOR = (45, 45, 55)
TERRAIN_COLOR = (104, 159, 56)
PIT_COLOR = (92, 76, 60)
PLAN_COLOR = (0, 190, 200)
IMPACT_COLOR = (220, 30, 40)
TRAIL_COLOR = (140, 60, 190)
BODY_COLOR = (95, 95, 110)
SIDE_COLOR = {"stance": STANCE_COLOR, "swing": SWING_COLOR, "body": BODY_COLOR}

ROOT = "/world"
#: The nodes a frame update moves for the compass gait (any other walker: its segments and masses).
MOVING = ("stance_leg", "swing_leg", "hip")


def _darker(rgb: tuple[int, int, int], f: float = 0.6) -> tuple[int, int, int]:
    r, g, b = (round(c * f) for c in rgb)
    return r, g, b


@dataclass
class WalkScene:
    """Handles of one walk's scene and the bookkeeping that keeps updates incremental."""

    track: Track
    root: viser.FrameHandle
    walker: Mapping[str, viser.SceneNodeHandle]
    impacts: Sequence[viser.SceneNodeHandle]
    trail: Sequence[tuple[float, viser.SceneNodeHandle]]
    _impacts_shown: int = 0
    _trail_shown: int = 0

    def apply(self, state: State) -> None:
        """Move the walker to ``state`` and reveal the impacts and trail passed so far.

        Call inside ``client.atomic()``; only changed poses and visibilities are sent.
        """
        for name, handle in self.walker.items():
            tf = state.transforms[name]
            handle.position = tf.position
            if name != "hip" and not name.startswith("mass_"):
                handle.wxyz = tf.wxyz
        n_imp = self.track.impacts_before(state.t)
        if n_imp != self._impacts_shown:
            for k, h in enumerate(self.impacts):
                h.visible = k < n_imp
            self._impacts_shown = n_imp
        n_trail = int(np.searchsorted([te for te, _ in self.trail], state.t, side="right"))
        if n_trail != self._trail_shown:
            lo, hi = sorted((n_trail, self._trail_shown))
            for k in range(lo, hi):
                self.trail[k][1].visible = k < n_trail
            self._trail_shown = n_trail

    def remove(self) -> None:
        self.root.remove()


def _add_solid(scene: viser.SceneApi, name: str, solid: Box | Prism) -> None:
    color = PIT_COLOR if solid.kind == "pit" else TERRAIN_COLOR
    if isinstance(solid, Box):
        scene.add_box(name, color=color, dimensions=tuple(solid.dimensions),
                      position=tuple(solid.center), cast_shadow=False)
    else:
        scene.add_mesh_simple(name, solid.vertices, solid.faces, color=color,
                              flat_shading=True, cast_shadow=False)


def _add_leg(scene: viser.SceneApi, name: str, track: Track, color: tuple[int, int, int]
             ) -> viser.FrameHandle:
    m = track.walk.model
    assert isinstance(m, CompassGait)
    l, r = m.leg_length, 0.025 * m.leg_length
    frame = scene.add_frame(name, show_axes=False)
    scene.add_cylinder(f"{name}/rod", radius=r, height=l, color=color,
                       position=(0.0, 0.0, l / 2))
    scene.add_icosphere(f"{name}/foot", radius=r, color=color)
    scene.add_icosphere(f"{name}/mass", radius=max(mass_radius(m.leg_mass, l), r),
                        color=_darker(color), position=(0.0, 0.0, m.leg_com_from_foot))
    return frame


def _add_links(scene: viser.SceneApi, track: Track) -> dict[str, viser.SceneNodeHandle]:
    """Capsules for a walker's segments and spheres for its masses (module docstring)."""
    layout, l = track.layout, track.leg_length
    assert layout is not None
    r = 0.025 * l
    nodes: dict[str, viser.SceneNodeHandle] = {}
    for j, (side, length) in enumerate(zip(layout.segment_side, segment_lengths(layout),
                                           strict=True)):
        name, color = f"{ROOT}/walker/{segment_name(j)}", SIDE_COLOR[side]
        nodes[segment_name(j)] = scene.add_frame(name, show_axes=False)
        scene.add_cylinder(f"{name}/rod", radius=r, height=float(length), color=color,
                           position=(0.0, 0.0, float(length) / 2))
        scene.add_icosphere(f"{name}/start", radius=r, color=color)
        scene.add_icosphere(f"{name}/end", radius=r, color=color,
                            position=(0.0, 0.0, float(length)))
    for j, mass in enumerate(layout.mass):
        nodes[mass_name(j)] = scene.add_icosphere(
            f"{ROOT}/walker/{mass_name(j)}", radius=max(mass_radius(float(mass), l), r),
            color=MASS_COLOR)
    return nodes


def build_scene(scene: viser.SceneApi, track: Track) -> WalkScene:
    """Add a walk's nodes to ``scene`` (a client's or a server's) and pose them at t0."""
    w, m = track.walk, track.walk.model
    l = track.leg_length
    scene.set_up_direction(SCENE_UP)
    root = scene.add_frame(ROOT, show_axes=False)
    xs = np.concatenate([w.stance_foot[:, 0], track.hip[:, 0], w.planned_footholds[:, 0]])
    x_min, x_max = view_extent(xs, l)
    for k, solid in enumerate(terrain_solids(w.terrain, x_min, x_max, 0.6 * l, 0.3 * l)):
        _add_solid(scene, f"{ROOT}/terrain/{solid.kind}_{k:03d}", solid)
    pad = (0.12 * l, 0.012 * l, 0.16 * l)
    for k, (x, y) in enumerate(w.planned_footholds):
        scene.add_box(f"{ROOT}/plan/foothold_{k:03d}", color=PLAN_COLOR, dimensions=pad,
                      position=(x, y + pad[1] / 2, 0.0), cast_shadow=False)
    impacts = [scene.add_icosphere(f"{ROOT}/impacts/impact_{k:03d}", radius=0.035 * l,
                                   color=IMPACT_COLOR, position=(x, y, 0.0), visible=False)
               for k, (x, y) in enumerate(track.impact_foothold)]
    chunk = max(0.1, track.duration / 240.0)
    trail = [(c.t_end, scene.add_line_segments(f"{ROOT}/trail/chunk_{k:03d}", c.segments,
                                               TRAIL_COLOR, thickness=0.012 * l,
                                               visible=False))
             for k, c in enumerate(trail_chunks(w.t, track.hip, chunk))]
    walker: Mapping[str, viser.SceneNodeHandle]
    if track.layout is not None:
        walker = _add_links(scene, track)
    else:
        assert isinstance(m, CompassGait)
        hip_r = mass_radius(m.hip_mass, l)
        walker = {
            "stance_leg": _add_leg(scene, f"{ROOT}/walker/stance_leg", track, STANCE_COLOR),
            "swing_leg": _add_leg(scene, f"{ROOT}/walker/swing_leg", track, SWING_COLOR),
            "hip": scene.add_icosphere(f"{ROOT}/walker/hip", radius=max(hip_r, 0.035 * l),
                                       color=MASS_COLOR if hip_r > 0 else (150, 150, 150)),
        }
    out = WalkScene(track=track, root=root, walker=walker, impacts=impacts, trail=trail)
    out.apply(track.state(track.t0))
    return out
