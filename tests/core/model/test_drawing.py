"""The drawing of a walker (gaitcore.model.drawing): rigid, connected and exact."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gaitcore import WALKERS, CompassGait, as_walker, walker_preset
from gaitcore.model.drawing import drawing_layout, walker_drawing
from tests.core.model.conftest import random_tree_walker

RNG = np.random.default_rng(7)


@pytest.mark.parametrize("name", sorted(WALKERS))
def test_segments_are_rigid_and_connected(name):
    """Each segment keeps its length at every configuration (a rigid link), starts at its
    link's joint, and every joint but the stance foot is the end of, or lies on, a segment
    of its parent link. Tolerance 1e-12 m: a few roundings of metre-sized sums."""
    w = walker_preset(name)
    q = RNG.uniform(-math.pi, math.pi, (20, w.n))
    d = walker_drawing(w, q)
    lengths = np.linalg.norm(d.segment_end - d.segment_start, axis=-1)
    assert np.allclose(lengths, lengths[0], atol=1e-12, rtol=0)
    assert np.all(lengths > 0.0)
    links = d.layout.segment_link
    assert np.allclose(d.segment_start, d.joints[:, links], atol=1e-12)
    for i in range(1, w.n):
        p = w.links[i].parent
        a, b = d.segment_start[:, links == p], d.segment_end[:, links == p]
        j = d.joints[:, i][:, None, :]
        t = np.sum((j - a) * (b - a), -1) / np.sum((b - a) ** 2, -1)
        gap = np.linalg.norm(a + np.clip(t, 0, 1)[..., None] * (b - a) - j, axis=-1)
        assert np.all(gap.min(axis=-1) < 1e-12), f"joint of {w.links[i].name} is off its parent"


@pytest.mark.parametrize("name", sorted(WALKERS))
def test_masses_add_up_to_the_centre_of_mass(name):
    """The drawn masses sum to the total mass and their weighted mean is Walker.com."""
    w = walker_preset(name)
    q = RNG.uniform(-math.pi, math.pi, (10, w.n))
    d = walker_drawing(w, q)
    m = d.layout.mass
    assert math.isclose(m.sum(), w.total_mass, rel_tol=1e-14)
    com = np.einsum("k,nka->na", m, d.masses) / m.sum()
    assert np.allclose(com, w.com(q), atol=1e-12)


def test_compass_drawing_matches_the_closed_form():
    """The compass gait's two legs against CompassGait.points (its own closed-form
    kinematics, independent of the rigid-body tree)."""
    model = CompassGait.goswami()
    w = as_walker(model)
    q = RNG.uniform(-math.pi, math.pi, (10, 2))
    d = walker_drawing(w, q, stance_foot=(0.3, -0.1))
    pts = model.points(q, stance_foot=np.array([0.3, -0.1]))
    assert d.layout.segment_label == ("hip", "swing_foot")
    assert np.allclose(d.segment_end[:, 0], pts["hip"], atol=1e-12)
    assert np.allclose(d.segment_end[:, 1], pts["swing_foot"], atol=1e-12)
    assert np.allclose(d.segment_start[:, 0], pts["stance_foot"], atol=1e-12)


def test_rabbit_standing_height_is_the_published_sum():
    """RABBIT standing straight: tibia 0.4 + femur 0.4 + torso 0.625 = 1.425 m, both feet
    at the origin (the published link lengths)."""
    w = walker_preset("rabbit")
    d = walker_drawing(w, np.array([math.pi / 2, 0.0, -math.pi, math.pi, 0.0]))
    assert math.isclose(d.segment_end[:, 1].max(), 1.425, abs_tol=1e-12)
    assert np.allclose(d.points["swing_foot"], 0.0, atol=1e-12)
    lengths = sorted(np.round(np.linalg.norm(d.segment_end - d.segment_start, axis=-1), 12))
    assert lengths == [0.4, 0.4, 0.4, 0.4, 0.625]


def test_sides_follow_the_mirror():
    """RABBIT: tibia and femur on each side, the torso its own image; the compass gait's
    two legs; no mirror data, every link the body."""
    assert drawing_layout(walker_preset("rabbit")).segment_side == (
        "stance", "stance", "body", "swing", "swing")
    assert drawing_layout(walker_preset("goswami")).segment_side == ("stance", "swing")
    assert set(drawing_layout(random_tree_walker(3)).segment_side) == {"body"}


def test_any_tree_is_drawn():
    """A branched random tree: one or more segments a link, each link's origin a joint."""
    w = random_tree_walker(3)
    layout = drawing_layout(w)
    assert set(layout.segment_link.tolist()) == set(range(w.n))
    assert layout.mass_link.size == w.n


def test_bad_configuration_is_a_value_error():
    w = walker_preset("rabbit")
    with pytest.raises(ValueError, match="q must be finite with 5 entries"):
        walker_drawing(w, np.zeros(3))
    with pytest.raises(ValueError, match="q must be finite"):
        walker_drawing(w, np.full(5, np.nan))
