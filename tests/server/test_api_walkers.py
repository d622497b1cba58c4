"""GET /api/walkers and POST /api/walkers/describe against direct gaitcore calls, and every
walker form, including hostile URDF documents."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gaitcore import WALKERS, CompassGait, as_walker, load_urdf, walker_preset
from gaitcore.model.drawing import walker_drawing
from gaitcore.model.presets import rabbit_urdf_path
from gaitcore.vhc.gait_design import feet_apart, standing_configuration
from server.api.schemas.walker import MAX_URDF_BYTES, LinksWalker, build_walker

RABBIT_URDF = Path(rabbit_urdf_path()).read_text(encoding="utf-8")


def _same_drawing(body: dict, walker, q) -> None:
    """The response's drawing is gaitcore's at ``q`` (JSON round trip of doubles: exact
    up to the shortest repr, so 1e-12 m)."""
    d = walker_drawing(walker, np.asarray(q))
    assert np.allclose([s["start"] for s in body["segments"]], d.segment_start, atol=1e-12)
    assert np.allclose([s["end"] for s in body["segments"]], d.segment_end, atol=1e-12)
    assert np.allclose([j["position"] for j in body["joints"]], d.joints, atol=1e-12)
    assert np.allclose([m["position"] for m in body["masses"]], d.masses, atol=1e-12)
    assert [m["mass"] for m in body["masses"]] == d.layout.mass.tolist()


@pytest.fixture(scope="module")
def presets(client):
    r = client.get("/api/walkers")
    assert r.status_code == 200, r.text
    return {p["preset"]: p for p in r.json()}


def test_presets_are_gaitcores_walkers_in_mid_stride(presets):
    assert list(presets) == list(WALKERS)
    for name, body in presets.items():
        w = walker_preset(name)
        assert body["n"] == w.n and body["total_mass"] == w.total_mass
        assert body["actuated"] == [w.links[i].joint_name for i in w.actuated]
        assert body["posture_source"] == "stride" and body["can_walk"]
        stand = standing_configuration(w)
        hip = w.points_world(stand, ("hip",))[0, 1]
        q = feet_apart(w, 0.4 * hip, stand)
        assert np.allclose(body["posture"], q, atol=1e-12)
        _same_drawing(body, w, q)


def test_rabbit_description_has_its_published_numbers(presets):
    """Torso 12 kg, femurs 6.8 kg, tibias 3.2 kg; in mid-stride both feet on the ground
    0.4 × 0.8 m apart; the torso's mass bound is the links form's [0, 1e5] kg; tibias and
    femurs on the two sides, the torso the body."""
    r = presets["rabbit"]
    assert [m["mass"] for m in r["masses"]] == [3.2, 6.8, 12.0, 6.8, 3.2]
    # feet_apart weighs the foot's place against the distance from standing (10 : 0.1),
    # so the foot lands within a millimetre of its mark.
    assert np.allclose(r["points"]["swing_foot"], [0.32, 0.0], atol=1e-3)
    assert [s["side"] for s in r["segments"]] == ["stance", "stance", "body", "swing", "swing"]
    assert r["height"] < 1.425
    par = {p["path"]: p for p in r["parameters"]}
    assert par["links[2].mass"] == {"path": "links[2].mass", "value": 12.0, "unit": "kg",
                                    "minimum": 0.0, "maximum": 1e5,
                                    "exclusive_minimum": False, "description": "torso mass",
                                    "meaning": "[kg]"}
    assert par["links[1].com[1]"]["value"] == -0.29 and par["links[1].com[1]"]["unit"] == "m"
    assert par["gravity"]["value"] == 9.81
    assert par["links[1].torque_limit"]["exclusive_minimum"]


@pytest.mark.parametrize("name", sorted(WALKERS))
def test_the_links_form_is_the_same_walker(presets, client, name):
    """Each preset's ``form`` builds a walker with the same mass matrix, gravity vector and
    relabelling as the preset (bitwise: the same numbers in the same order), and describing
    the form draws it as the preset."""
    w = walker_preset(name)
    form = presets[name]["form"]
    again = build_walker(LinksWalker.model_validate(form))
    q = np.random.default_rng(1).uniform(-2, 2, (5, w.n))
    assert np.array_equal(again.mass_matrix(q), w.mass_matrix(q))
    assert np.array_equal(again.gravity_vector(q), w.gravity_vector(q))
    assert np.array_equal(again.relabel(q, q)[0], w.relabel(q, q)[0])
    r = client.post("/api/walkers/describe", json={"model": form})
    assert r.status_code == 200, r.text
    _same_drawing(r.json(), w, r.json()["posture"])


def test_compass_parameters_with_and_without_kind(client):
    params = CompassGait.goswami().to_dict()
    for body in (params, {**params, "kind": "compass"}):
        r = client.post("/api/walkers/describe", json={"model": body})
        assert r.status_code == 200, r.text
        assert r.json()["posture_source"] == "stride"
        _same_drawing(r.json(), as_walker(CompassGait.goswami()), r.json()["posture"])


def test_a_given_posture_is_drawn(client):
    q = [1.3, 0.2, -2.9, 2.7, 0.4]
    r = client.post("/api/walkers/describe", json={"model": "rabbit", "q": q})
    assert r.status_code == 200 and r.json()["posture_source"] == "given"
    _same_drawing(r.json(), walker_preset("rabbit"), q)
    r = client.post("/api/walkers/describe", json={"model": "rabbit", "q": [1.0, 2.0]})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "q"]


def test_the_shipped_urdf_is_rabbit(client):
    r = client.post("/api/walkers/describe", json={"model": {"kind": "urdf",
                                                             "urdf": RABBIT_URDF}})
    assert r.status_code == 200, r.text
    body = r.json()
    w = load_urdf(rabbit_urdf_path())
    assert body["n"] == 5 and body["total_mass"] == w.total_mass and body["can_walk"]
    _same_drawing(body, w, body["posture"])


def test_a_urdf_without_walker_data_takes_its_points_from_fields(client):
    text = RABBIT_URDF[:RABBIT_URDF.index("<walker")] + "</robot>"
    bare = {"kind": "urdf", "urdf": text}
    r = client.post("/api/walkers/describe", json={"model": bare})
    assert r.status_code == 422 and "stance" in r.json()["message"]
    full = {**bare, "stance_foot": {"link": "left_tibia", "xyz": [0, 0, 0.4]},
            "points": {"hip": {"link": "torso", "xyz": [0, 0, 0]},
                       "swing_foot": {"link": "right_tibia", "xyz": [0, 0, 0.4]}}}
    r = client.post("/api/walkers/describe", json={"model": full})
    assert r.status_code == 200, r.text
    assert r.json()["posture_source"] == "zero" and not r.json()["can_walk"]


LAUGHS = ('<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY a "ha">'
          '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;"><!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;">'
          ']><robot name="&c;"></robot>')
EXTERNAL = ('<?xml version="1.0"?><!DOCTYPE robot [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
            '<robot name="&x;"/>')


@pytest.mark.parametrize("text, words", [
    (LAUGHS, "DOCTYPE"),
    (EXTERNAL, "external entity"),
    ("<robot name='r'><link name='a'>", "not well-formed XML"),
    ("<model/>", "root element must be <robot>"),
    ("/etc/passwd", "not well-formed XML"),  # never read as a path
    (RABBIT_URDF.replace('<mass value="12"/>', '<mass value="nan"/>'),
     "link 'torso': <inertial> needs a finite mass"),
    (RABBIT_URDF.replace('type="continuous"', 'type="prismatic"', 1), "prismatic"),
])
def test_bad_urdfs_are_422_naming_the_element(client, text, words):
    r = client.post("/api/walkers/describe", json={"model": {"kind": "urdf", "urdf": text}})
    assert r.status_code == 422, r.text
    assert words in r.json()["message"]
    assert r.json()["detail"][0]["loc"] == ["body", "model"]
    assert "root:" not in r.text  # nothing of /etc/passwd comes back


def test_huge_urdf_is_422_before_parsing(client):
    text = "<robot>" + " " * MAX_URDF_BYTES + "</robot>"
    r = client.post("/api/walkers/describe", json={"model": {"kind": "urdf", "urdf": text}})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][:3] == ["body", "model", "urdf"]
    wide = "é" * (MAX_URDF_BYTES // 2 + 1)  # under the character cap, over the byte cap
    r = client.post("/api/walkers/describe", json={"model": {"kind": "urdf", "urdf": wide}})
    assert r.status_code == 422 and "bytes" in r.json()["message"]


def _links(**change):
    form = {"kind": "links", "name": "two", "links": [
        {"name": "stance", "parent": -1, "com": [0.5, 0.0], "mass": 10.0, "inertia": 0.5},
        {"name": "swing", "parent": 0, "com": [0.5, 0.0], "mass": 5.0, "inertia": 0.4,
         "joint": [1.0, 0.0], "actuated": True}],
        "points": {"hip": {"link": 0, "x": 1.0, "y": 0.0},
                   "swing_foot": {"link": 1, "x": 1.0, "y": 0.0}}}
    form.update(change)
    return form


@pytest.mark.parametrize("form, words", [
    (_links(points={"hip": {"link": 0, "x": 1.0, "y": 0.0}}), "swing_foot"),
    (_links(mirror=[1, 0]), "mirror and mirror_offset must be given together"),
    (_links(mirror=[1, 0], mirror_offset=[0.0, 0.0]), "mirror: relabelling does not map"),
    (_links(links=[{"name": "a", "parent": -1, "com": [0.0, 0.0], "mass": 1.0,
                    "inertia": 0.0}], points={"hip": {"link": 0, "x": 1.0, "y": 0.0},
                                              "swing_foot": {"link": 0, "x": 1.0, "y": 0.0}}),
     "singular"),
])
def test_bad_links_are_422_with_gaitcores_sentence(client, form, words):
    r = client.post("/api/walkers/describe", json={"model": form})
    assert r.status_code == 422, r.text
    assert words in r.json()["message"]


@pytest.mark.parametrize("model, loc", [
    ("robot", ["body", "model", "preset"]),
    ({"kind": "spring"}, ["body", "model"]),
    (_links(gravity=-1.0), ["body", "model", "links", "gravity"]),
    ({"kind": "links", "links": [], "points": {}}, ["body", "model", "links", "links"]),
])
def test_malformed_specs_are_422_naming_the_field(client, model, loc):
    r = client.post("/api/walkers/describe", json={"model": model})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.text(max_size=300))
def test_fuzzed_urdf_text_is_never_a_5xx(client, text):
    r = client.post("/api/walkers/describe", json={"model": {"kind": "urdf", "urdf": text}})
    assert r.status_code in (200, 422), r.text


URDF_TAGS = ("link", "joint", "inertial", "mass", "inertia", "origin", "axis", "parent",
             "child", "limit", "walker", "point", "mirror", "armature", "transmission")
URDF_ATTRS = ("name", "type", "link", "value", "xyz", "rpy", "ixx", "iyy", "izz", "effort",
              "image", "stance_link", "stance_xyz", "gravity", "offset", "joint")
ATTR_VALUES = st.one_of(st.sampled_from(["a", "b", "revolute", "continuous", "fixed",
                                         "0 0 1", "1 0 0", "0 0 0.4", "nan", "1e308", "-1",
                                         "", "0 1"]),
                        st.floats(allow_nan=True).map(str))


def _element(children):
    attrs = st.dictionaries(st.sampled_from(URDF_ATTRS), ATTR_VALUES, max_size=4)
    kids = st.just([]) if children is None else st.lists(children, max_size=4)
    return st.tuples(st.sampled_from(URDF_TAGS), attrs, kids)


def _xml(node) -> str:
    from xml.sax.saxutils import quoteattr

    tag, attrs, kids = node
    inner = "".join(_xml(k) for k in kids)
    text = " ".join(f"{k}={quoteattr(v)}" for k, v in attrs.items())
    return f"<{tag} {text}>{inner}</{tag}>"


ELEMENTS = st.recursive(_element(None), _element, max_leaves=12)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.lists(ELEMENTS, max_size=6))
def test_fuzzed_urdf_structure_is_200_or_422(client, elements):
    """Random robots from URDF's own vocabulary (names, types, numbers, nan, 1e308, missing
    parts): gaitcore's parser answers each with a walker or a sentence, never a crash."""
    text = "<robot name='r'>" + "".join(_xml(e) for e in elements) + "</robot>"
    r = client.post("/api/walkers/describe", json={"model": {"kind": "urdf", "urdf": text}})
    assert r.status_code in (200, 422), (r.status_code, r.text, text)


RABBIT_VALUES = list(re.finditer(r'="([^"]*)"', RABBIT_URDF))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                  HealthCheck.function_scoped_fixture])
@given(st.lists(st.tuples(st.integers(0, len(RABBIT_VALUES) - 1), ATTR_VALUES), min_size=1,
                max_size=4))
def test_mutated_rabbit_urdfs_are_200_or_422(client, edits):
    """RABBIT's URDF with a few attribute values replaced (a link's name, an axis, a mass,
    nan, 1e308, an empty string): still a walker, or a sentence, never a crash."""
    text = RABBIT_URDF
    for index, value in sorted(edits, reverse=True):
        m = RABBIT_VALUES[index]
        text = text[:m.start(1)] + value.replace('"', "") + text[m.end(1):]
    r = client.post("/api/walkers/describe", json={"model": {"kind": "urdf", "urdf": text}})
    assert r.status_code in (200, 422), (r.status_code, r.text, edits)


def test_walkers_beyond_the_forms_bounds_are_described_as_they_are(client):
    """What gaitcore accepts is described even where the links form's bounds are tighter
    (a URDF's 101 m/s² gravity; a compass stance link lumping a 1e4 kg leg and a 1e5 kg
    hip): the form holds the walker's numbers; sent back, its bounds apply (422)."""
    heavy = RABBIT_URDF.replace('gravity="9.81"', 'gravity="101"')
    r = client.post("/api/walkers/describe", json={"model": {"kind": "urdf", "urdf": heavy}})
    assert r.status_code == 200, r.text
    assert r.json()["gravity"] == 101.0 and r.json()["form"]["gravity"] == 101.0
    r = client.post("/api/walkers/describe", json={"model": r.json()["form"]})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][-1] == "gravity"
    params = {**CompassGait.goswami().to_dict(), "leg_mass": 1e4, "hip_mass": 1e5}
    r = client.post("/api/walkers/describe", json={"model": params})
    assert r.status_code == 200, r.text
    assert r.json()["masses"][0]["mass"] == 1.1e5


def test_a_description_beyond_the_forms_bounds_still_meets_its_own_schema(client):
    """The response's form carries the walker's numbers as they are, so the response
    model cannot hold the input spec's bounds (a 5 t hip and 70 m legs lump a 1.6e6 kg·m²
    stance link): the body validates against its own response model."""
    from server.api.schemas.walker_description import WalkerDescription

    params = {"kind": "compass", "gravity": 85.6, "hip_mass": 5488.8, "leg_mass": 711.6,
              "leg_com_from_foot": 19.35, "leg_inertia": 6.1e-05, "leg_length": 70.6}
    r = client.post("/api/walkers/describe", json={"model": params})
    assert r.status_code == 200, r.text
    WalkerDescription.model_validate(r.json())
    assert max(link["inertia"] for link in r.json()["form"]["links"]) > 1e5
