"""The motion-primitive library: continuity, impact invariance, closed forms, persistence."""

import numpy as np
import pytest

from gaitcore import CompassGait, admissible_interval, impact_factor, relabel, zero_dynamics
from gaitcore.planning.library import LibrarySpec, PrimitiveLibrary, build_library
from gaitcore.vhc.constraints import feet_configuration

MODEL = CompassGait.goswami()
SPEC = LibrarySpec(step_lengths=(0.25, 0.35), height_changes=(-0.025, 0.0, 0.025),
                   shapes=((-0.6, -0.45), (-0.9, -0.15)), grid=301)


@pytest.fixture(scope="module")
def library():
    return build_library(MODEL, SPEC, workers=1)


def test_library_has_every_pair_and_shape(library):
    n = len(SPEC.configurations)
    assert len(library) == n * n * len(SPEC.shapes)
    assert set(zip(library.start, library.end, library.shape, strict=True)) == {
        (a, b, s) for a in range(n) for b in range(n) for s in range(2)}
    assert library.feasible.sum() > 0.8 * len(library)


def test_primitives_start_where_their_predecessors_land(library):
    """Configuration continuity: (a → b) starts at the relabelled configuration a and
    ends in configuration b, so (b → c) may follow it."""
    for k in range(len(library)):
        c = library.constraint(k)
        q_a = feet_configuration(MODEL, *library.configurations[library.start[k]])
        np.testing.assert_allclose(c.configuration(c.theta0), relabel(q_a, np.zeros(2))[0],
                                   atol=1e-12)
        q_b = feet_configuration(MODEL, *library.configurations[library.end[k]])
        np.testing.assert_allclose(c.configuration(c.thetaf), q_b, atol=1e-12)


def test_every_compatible_pair_is_impact_invariant_with_the_stored_delta(library):
    rng = np.random.default_rng(3)
    for k in rng.choice(len(library), 12, replace=False):
        b = library.end[k]
        for j in library.successors(b)[:: 3]:
            f = impact_factor(MODEL, library.constraint(k), library.constraint(j))
            assert f.configuration_gap < 1e-12
            assert f.invariance_defect < 1e-9  # the start slope is tangent to q̇⁺
            assert abs(f.delta - library.delta[b]) < 1e-12


def test_stored_closed_forms_equal_a_direct_analysis(library):
    for k in np.flatnonzero(library.feasible)[:: 7]:
        zd = zero_dynamics(MODEL, library.constraint(k), num=SPEC.grid)
        iv = admissible_interval(zd, min_normal_force=0.0)
        assert library.gamma_f[k] == pytest.approx(zd.Gamma_f, rel=1e-13)
        assert library.psi_f[k] == pytest.approx(zd.Psi_f, rel=1e-12, abs=1e-14)
        assert (library.z_lo[k], library.z_hi[k]) == pytest.approx((iv.z_lo, iv.z_hi), rel=1e-12)
        assert library.lower_limit[k] == iv.lower_limit.value
        # The 61-point Simpson table against the full-grid step time: 1e-3 is the
        # table's resolution, far below the spread between primitives.
        z0 = 0.5 * (iv.z_lo + min(iv.z_hi, 3.0))
        assert library.step_time(k, z0) == pytest.approx(float(zd.step_time(z0)), rel=1e-3)


def test_stabbing_query_on_the_library_is_the_brute_force_set(library):
    rng = np.random.default_rng(5)
    for a in range(len(SPEC.configurations)):
        for z in rng.uniform(0.0, 3.0, 40):
            ids = library.successors(a)
            brute = ids[library.feasible[ids] & (library.z_lo[ids] <= z) & (z <= library.z_hi[ids])]
            np.testing.assert_array_equal(library.feasible_from(a, z), brute)


def test_parallel_build_equals_serial_and_reports_progress(library):
    calls = []
    par = build_library(MODEL, SPEC, workers=2, progress=lambda d, t: calls.append((d, t)))
    assert calls[-1] == (len(library), len(library)) and len(calls) == len(library)
    for name in PrimitiveLibrary._ARRAYS:
        np.testing.assert_array_equal(getattr(par, name), getattr(library, name))


def test_save_and_load_round_trip(library, tmp_path):
    path = library.save(tmp_path / "lib.npz")
    back = PrimitiveLibrary.load(path)
    assert back.spec == library.spec and back.model == library.model
    for name in PrimitiveLibrary._ARRAYS:
        np.testing.assert_array_equal(getattr(back, name), getattr(library, name))
    np.savez(tmp_path / "other.npz", x=np.zeros(3))
    with pytest.raises(ValueError, match="not a primitive library"):
        PrimitiveLibrary.load(tmp_path / "other.npz")


@pytest.mark.parametrize("kwargs,words", [
    (dict(step_lengths=(0.3, 0.2)), "strictly increasing"),
    (dict(step_lengths=()), "non-empty"),
    (dict(height_changes=(0.0, float("nan"))), "finite"),
    (dict(shapes=((0.0,),)), "shapes must be"),
    (dict(grid=10), "grid must be"),
    (dict(step_lengths=tuple(np.linspace(0.2, 0.5, 20)), height_changes=(-0.01, 0.0, 0.01, 0.02)),
     "at most 64 configurations"),
])
def test_bad_specs_raise(kwargs, words):
    with pytest.raises(ValueError, match=words):
        LibrarySpec(**kwargs)


def test_unreachable_configurations_are_rejected():
    with pytest.raises(ValueError, match="beyond the reach"):
        build_library(MODEL, LibrarySpec(step_lengths=(2.5,), height_changes=(0.0,)), workers=1)


def test_step_times_at_once_are_step_time_bit_for_bit(library):
    """The plan's step times come from one call over all its steps: the same Simpson sums
    in the same order as one step at a time, so equal floats, and ∞ where the speed
    would not be real on the way (Γ Z + Ψ ≤ 0 somewhere: here Z < 0, so at the start,
    where Γ = 1 and Ψ = 0)."""
    rng = np.random.default_rng(7)
    ks = np.flatnonzero(library.feasible & np.isfinite(library.z_hi))
    ks = rng.choice(ks, 300)
    zs = library.z_lo[ks] + rng.random(ks.size) * (library.z_hi[ks] - library.z_lo[ks])
    zs[:5] = -1.0
    one = np.array([library.step_time(int(k), float(z)) for k, z in zip(ks, zs, strict=True)])
    np.testing.assert_array_equal(library.step_times(ks, zs), one)
    assert np.isinf(one[:5]).all() and np.isfinite(one[5:]).all()
