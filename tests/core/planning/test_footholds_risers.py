"""The riser tops of the compiled swing check, taken for all risers at once, equal the
per-riser definition the reference check uses, bit for bit (the map's sets depend on
them)."""

import numpy as np
import pytest

from gaitcore import SteppingStones, random_blocks
from gaitcore.planning.footholds import FootholdRules, Footholds


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_riser_tops_are_the_higher_side_of_each_riser(planning_library, seed):
    rng = np.random.default_rng(seed)
    lengths, gaps = rng.uniform(0.3, 0.8, 20), rng.uniform(0.05, 0.2, 20)
    starts = -3.0 + np.concatenate([[0.0], np.cumsum(lengths + gaps)[:-1]])
    for terrain in (random_blocks(seed=seed, length=20.0, height_change=(-0.05, 0.05),
                                  height_step=0.025, max_height=0.05),
                    SteppingStones(starts, starts + lengths,
                                   rng.choice([-0.025, 0.0, 0.025], 20))):
        f = Footholds(planning_library, terrain, FootholdRules())
        tops = f._step_function()[3]
        assert tops.size == f.steps.size > 5
        np.testing.assert_array_equal(tops, [f._riser_top(float(e)) for e in f.steps])
