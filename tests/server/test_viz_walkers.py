"""The 3D view draws any walker: one capsule per link segment and one sphere per link
mass, posed by the walker's own kinematics, with the compass gait's playback."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from gaitcore import Flat, walker_drawing, walker_preset
from gaitcore.vhc.gait_design import feet_apart, standing_configuration
from server.viz.geometry import SIDE_DEPTH, mass_name, segment_lengths, segment_name
from server.viz.poses import quaternion_matrix
from server.viz.track import Track, walk_from
from tests.viz_helpers import decode_recording, free_port


def kinematic_walk(name: str, samples: int = 21):
    """Two steps of a walker moving from standing into a stride, the second from a
    foothold 0.3 m ahead (kinematics only: the view draws what it is given)."""
    w = walker_preset(name)
    stand = standing_configuration(w)
    stride = feet_apart(w, 0.3, stand)
    s = np.linspace(0.0, 1.0, samples)[:, None]
    q = np.concatenate([stand + s * (stride - stand)] * 2)
    t = np.concatenate([s[:, 0], 1.0 + 1e-9 + s[:, 0]])
    foot = np.repeat([[0.0, 0.0], [0.3, 0.0]], samples, axis=0)
    sim = SimpleNamespace(t=t, q=q, dq=np.zeros_like(q), step=np.repeat([0, 1], samples),
                          stance_foot=foot, energy=np.zeros(t.size), status="steps_done",
                          message="")
    return w, sim


@pytest.mark.parametrize("name", ["rabbit", "three_link"])
def test_capsules_and_masses_sit_where_gaitcore_draws_them(name):
    """Each capsule's frame is at its segment's start and its +z, times the segment's
    length, reaches the segment's end; each mass sphere is at its link's centre of mass —
    against gaitcore.walker_drawing at the same sample (quaternion rotation vs the
    rigid-body chain, 1e-12 m)."""
    w, sim = kinematic_walk(name)
    track = Track(walk_from(sim, Flat(), w))
    lengths = segment_lengths(track.layout)
    for t in (0.0, 0.5, 1.0, 1.5, 2.0):
        st = track.state(t)
        d = walker_drawing(w, st.q, st.stance_foot)
        for j, side in enumerate(track.layout.segment_side):
            tf = st.transforms[segment_name(j)]
            axis = quaternion_matrix(tf.wxyz)[:, 2]
            assert np.allclose(tf.position[:2], d.segment_start[j], atol=1e-12)
            assert np.allclose((tf.position + lengths[j] * axis)[:2], d.segment_end[j],
                               atol=1e-12)
            assert abs(axis[2]) < 1e-12  # the capsule stays in the walker's plane
            assert tf.position[2] == SIDE_DEPTH[side] * track.leg_length
        for j in range(track.layout.mass_link.size):
            assert np.allclose(st.transforms[mass_name(j)].position[:2], d.masses[j],
                               atol=1e-12)


def test_the_scale_is_the_walkers_reach():
    """RABBIT standing: stance foot to hip, tibia + femur = 0.8 m."""
    w, sim = kinematic_walk("rabbit")
    assert Track(walk_from(sim, Flat(), w)).leg_length == pytest.approx(0.8, abs=1e-6)


def test_a_walk_of_the_wrong_width_is_refused():
    w, sim = kinematic_walk("rabbit")
    sim.q = sim.q[:, :2]
    with pytest.raises(ValueError, match=r"q must have shape \(n, 5\)"):
        walk_from(sim, Flat(), w)


def test_a_recording_moves_every_link():
    """The exported recording has a node per segment and per mass (no compass legs), and
    each segment's pose changes frame by frame as the walker strides."""
    pytest.importorskip("viser")
    from server.viz.service import VizService

    w, sim = kinematic_walk("rabbit")
    svc = VizService(port=free_port())
    try:
        rec = decode_recording(svc.export_viser(sim, terrain=Flat(), model=w, fps=20.0))
    finally:
        svc.stop()
    msgs = [m for _, m in rec["messages"]]
    names = {m.get("name") for m in msgs}
    segments = {f"/world/walker/{segment_name(j)}" for j in range(5)}
    masses = {f"/world/walker/{mass_name(j)}" for j in range(5)}
    assert segments | masses <= names and "/world/walker/stance_leg" not in names
    swing = [m["wxyz"] for m in msgs if m["type"] == "SetOrientationMessage"
             and m["name"] == "/world/walker/segment_04"]
    assert len(swing) >= 20 and np.ptp(np.array(swing), axis=0).max() > 0.05
