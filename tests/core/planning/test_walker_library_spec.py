"""The general walker's library specification: its shapes (bend, and bend with a torso
lean), the step-down posture option, validation and the round trip through plain data
(as a saved library stores it)."""

import pytest

from gaitcore.planning.walker_library import GaitLibrarySpec


def test_shapes_take_bends_and_bend_lean_pairs_and_survive_the_round_trip():
    spec = GaitLibrarySpec(shapes=(1.0, (1.0, 0.15), [0.5, -0.1]), hip_drop=0.5)
    assert spec.shapes == (1.0, (1.0, 0.15), (0.5, -0.1))
    back = GaitLibrarySpec.from_dict(spec.to_dict())
    assert back == spec
    assert GaitLibrarySpec.from_dict(GaitLibrarySpec().to_dict()) == GaitLibrarySpec()


def test_a_saved_spec_from_before_the_posture_option_reads_as_before():
    d = GaitLibrarySpec().to_dict()
    del d["hip_drop"]
    assert GaitLibrarySpec.from_dict(d).hip_drop == 0.0


@pytest.mark.parametrize(("kwargs", "words"), [
    ({"shapes": ()}, "shapes"),
    ({"shapes": ((1.0, 0.1, 2.0),)}, "shapes"),
    ({"shapes": (float("nan"),)}, "shapes"),
    ({"shapes": ("bent",)}, "shapes"),
    ({"hip_drop": 1.5}, "hip_drop"),
    ({"hip_drop": -0.1}, "hip_drop"),
])
def test_bad_shapes_and_postures_raise(kwargs, words):
    with pytest.raises(ValueError, match=words):
        GaitLibrarySpec(**kwargs)
