"""The optimal gaits' cache: a hit returns the very gaits the optimiser found, a changed
input misses, and an entry that is corrupt, stale or tampered with is recomputed.

The walker is the three-link torso walker with one step length (one optimiser search);
a recorder around the optimiser counts how often it really runs.
"""

import dataclasses
import json
import zipfile

import numpy as np
import pytest

from gaitcore.model.presets import walker_preset
from gaitcore.planning import gait_cache, walker_library
from gaitcore.planning.gait_cache import entry_path, gait_inputs, gait_key, load_gaits
from gaitcore.planning.walker_library import GaitLibrarySpec, optimal_gaits
from gaitcore.vhc.optimize import GaitLimits
from gaitcore.vhc.outputs import VirtualConstraint

WALKER = walker_preset("three_link")
SPEC = GaitLibrarySpec(step_lengths=(0.35,), speed=0.5, limits=GaitLimits(swing_path=False))


@pytest.fixture(scope="module")
def found():
    """The optimiser's gaits, uncached."""
    return optimal_gaits(WALKER, SPEC)


@pytest.fixture
def searches(monkeypatch, found):
    """The optimiser's runs: a list with one entry per search for a whole spec (set up
    after ``found``, whose search is not counted)."""
    runs = []
    real = walker_library._optimal_gaits

    def recorder(walker, spec, progress):
        runs.append(spec)
        return real(walker, spec, progress)

    monkeypatch.setattr(walker_library, "_optimal_gaits", recorder)
    return runs


def assert_identical(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        for name in ("H0", "c", "coefficients"):
            u, v = np.asarray(getattr(x, name)), np.asarray(getattr(y, name))
            assert u.dtype == v.dtype and u.shape == v.shape
            assert u.tobytes() == v.tobytes(), name   # bit for bit, not within a tolerance
        assert x.theta_plus == y.theta_plus and x.theta_minus == y.theta_minus
        assert x.linear == y.linear


def test_a_hit_returns_the_optimisers_gaits_bit_for_bit(tmp_path, searches, found):
    first = optimal_gaits(WALKER, SPEC, cache=tmp_path)
    assert len(searches) == 1
    assert_identical(first, found)          # the optimiser is deterministic: same gaits
    second = optimal_gaits(WALKER, SPEC, cache=tmp_path)
    assert len(searches) == 1, "the second build searched again"
    assert_identical(second, first)
    assert entry_path(tmp_path, gait_key(WALKER, SPEC)).is_file()


def test_a_library_built_twice_reuses_its_gaits(tmp_path, searches, monkeypatch):
    """build_walker_library with gait_cache: the second build reads the gaits back, and
    its primitives are the first build's exactly."""
    spec = dataclasses.replace(SPEC, height_changes=(0.0,), shapes=(1.0,), grid=101)
    one = walker_library.build_walker_library(WALKER, spec, workers=1, gait_cache=tmp_path)
    two = walker_library.build_walker_library(WALKER, spec, workers=1, gait_cache=tmp_path)
    assert len(searches) == 1
    assert one.coefficients.tobytes() == two.coefficients.tobytes()
    assert one.z_lo.tobytes() == two.z_lo.tobytes()


@pytest.mark.parametrize("change", [
    {"step_lengths": (0.3,)}, {"speed": 0.55}, {"degree": 6},
    {"limits": GaitLimits(swing_path=False, mu=0.7)},
    {"limits": GaitLimits(swing_path=False, margin=0.1)},
])
def test_a_changed_optimiser_input_misses(tmp_path, found, change):
    _entry(tmp_path, found)
    assert load_gaits(tmp_path, gait_key(WALKER, SPEC)) is not None
    changed = dataclasses.replace(SPEC, **change)
    assert gait_key(WALKER, changed) != gait_key(WALKER, SPEC)
    assert load_gaits(tmp_path, gait_key(WALKER, changed)) is None


def test_a_changed_input_is_searched_and_stored_under_its_own_key(tmp_path, searches):
    optimal_gaits(WALKER, SPEC, cache=tmp_path)
    faster = dataclasses.replace(SPEC, speed=0.55)
    gaits = optimal_gaits(WALKER, faster, cache=tmp_path)
    assert len(searches) == 2 and searches[1] is faster
    assert len(list(tmp_path.glob("gaits-*.npz"))) == 2
    assert_identical(optimal_gaits(WALKER, SPEC, cache=tmp_path), optimal_gaits(WALKER, SPEC))
    assert not np.array_equal(gaits[0].coefficients, optimal_gaits(WALKER, SPEC)[0].coefficients)


def test_another_walker_misses():
    heavier = walker_preset("three_link")
    links = list(heavier.links)
    links[1] = dataclasses.replace(links[1], mass=links[1].mass * 1.01)
    heavier = dataclasses.replace(heavier, links=tuple(links))
    assert gait_key(heavier, SPEC) != gait_key(WALKER, SPEC)
    assert gait_key(walker_preset("rabbit"), SPEC) != gait_key(WALKER, SPEC)


def test_what_the_optimiser_does_not_read_shares_the_entry():
    """Height changes, shapes, lean, elevation, smoothing and the intervals' limits do not
    enter the optimiser: libraries differing only there share their gaits."""
    other = dataclasses.replace(SPEC, height_changes=(-0.05, 0.0), shapes=((1.0, 0.15),),
                                elevation=4, smooth_ends=("start",), hip_drop=1.0,
                                stance_rate=0.05, mu=0.8, torque_limit=150.0, grid=201)
    assert gait_key(WALKER, other) == gait_key(WALKER, SPEC)


def test_the_key_holds_the_format_and_the_sources(monkeypatch):
    key = gait_key(WALKER, SPEC)
    assert gait_inputs(WALKER, SPEC)["format"] == gait_cache.FORMAT
    monkeypatch.setattr(gait_cache, "FORMAT", gait_cache.FORMAT + 1)
    assert gait_key(WALKER, SPEC) != key
    monkeypatch.undo()
    monkeypatch.setattr(gait_cache, "_source_digest", lambda: "an edited optimiser")
    assert gait_key(WALKER, SPEC) != key


def _entry(tmp_path, found):
    """The entry the first build stores (written here: the search is ``found``'s)."""
    return gait_cache.store_gaits(tmp_path, gait_key(WALKER, SPEC), found)


def _rewrite(path, **changes):
    """The entry with some of its members replaced (a valid archive)."""
    with np.load(path) as f:
        members = {k: np.array(f[k]) for k in f.files}
    members.update(changes)
    with open(path, "wb") as out:
        np.savez(out, **members)


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty", "member"])
def test_a_corrupt_entry_is_recomputed_and_replaced(tmp_path, searches, found, damage):
    path = _entry(tmp_path, found)
    data = path.read_bytes()
    if damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "garbage":
        path.write_bytes(b"not a gait cache entry" * 10)
    elif damage == "empty":
        path.write_bytes(b"")
    else:  # one byte flipped inside a member: the archive's CRC catches it
        with zipfile.ZipFile(path) as z:
            info = z.getinfo("coefficients.npy")
        at = info.header_offset + 30 + len(info.filename) + len(info.extra) + 200
        path.write_bytes(data[:at] + bytes([data[at] ^ 0xFF]) + data[at + 1:])
    assert load_gaits(tmp_path, gait_key(WALKER, SPEC)) is None
    again = optimal_gaits(WALKER, SPEC, cache=tmp_path)
    assert len(searches) == 1, "a corrupt entry was trusted"
    assert_identical(again, found)
    assert_identical(load_gaits(tmp_path, gait_key(WALKER, SPEC)), found)


def test_changed_arrays_fail_their_checksum(tmp_path, searches, found):
    """A readable entry whose gaits were altered (not what was stored) is recomputed."""
    path = _entry(tmp_path, found)
    with np.load(path) as f:
        coefficients = np.array(f["coefficients"])
    coefficients[0, 0, 3] += 1e-12
    _rewrite(path, coefficients=coefficients)
    assert load_gaits(tmp_path, gait_key(WALKER, SPEC)) is None
    assert_identical(optimal_gaits(WALKER, SPEC, cache=tmp_path), found)
    assert len(searches) == 1


@pytest.mark.parametrize("meta", [
    {"format": gait_cache.FORMAT + 1}, {"key": "0" * 64}, {"checksum": None}, None])
def test_a_stale_entry_is_recomputed(tmp_path, searches, found, meta):
    """An entry of another format or key (a file renamed or copied in), or with its
    header gone, is a miss."""
    path = _entry(tmp_path, found)
    with np.load(path) as f:
        old = json.loads(str(f["meta"]))
    header = "not json" if meta is None else json.dumps(old | meta)
    _rewrite(path, meta=np.array(header))
    assert load_gaits(tmp_path, gait_key(WALKER, SPEC)) is None
    assert_identical(optimal_gaits(WALKER, SPEC, cache=tmp_path), found)
    assert len(searches) == 1


def test_an_entry_of_the_wrong_length_is_recomputed(tmp_path, searches, found, monkeypatch):
    """Two step lengths asked, one gait stored under the same key: searched again."""
    two = dataclasses.replace(SPEC, step_lengths=(0.3, 0.35))
    monkeypatch.setattr(gait_cache, "gait_key", lambda walker, spec: "same")
    monkeypatch.setattr(walker_library, "gait_key", lambda walker, spec: "same")
    gait_cache.store_gaits(tmp_path, "same", found)
    assert len(optimal_gaits(WALKER, two, cache=tmp_path)) == 2
    assert len(searches) == 1


def test_store_refuses_what_it_cannot_restore(tmp_path, found):
    with pytest.raises(ValueError, match="no gaits"):
        gait_cache.store_gaits(tmp_path, "k", [])
    g = found[0]
    line = VirtualConstraint(g.H0, g.c, g.theta_plus, g.theta_minus,
                             np.asarray(g.coefficients)[:, [0, -1]], linear=True)
    with pytest.raises(ValueError, match="Bézier"):
        gait_cache.store_gaits(tmp_path, "k", [g, line])
    assert not list(tmp_path.iterdir())
