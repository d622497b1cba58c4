"""A walker's state in a request: its own coordinates, or Drake's angles for the compass.

``{"convention": "seed", "q": [...], "dq": [...]}`` holds the walker's ``n`` coordinates
and rates (the compass gait's are the seed's ``(q1, q2)``). The count is the walker's, so
it is checked against the walker where the request is turned into a simulation
(:meth:`server.api.schemas.simulate.SimulateRequest.task_args`), naming ``state.q``.
``{"convention": "drake", "x": [...]}`` is the compass gait's only (Drake's absolute leg
angles have no meaning for another walker).
"""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Discriminator, Field, Tag, model_validator

from server.api.schemas.common import Angle, DrakeState, Rate, Request

#: Most coordinates of a walker (the walker schema's link cap).
MAX_COORDINATES = 64


class JointState(Request):
    """The walker's own coordinates ``q`` [rad] and rates ``dq`` [rad/s], ``n`` each; for
    the compass gait the seed's ``(q1, q2)``: stance angle from the ground and swing
    angle relative to the stance leg."""

    convention: Literal["seed"] = "seed"
    q: list[Angle] = Field(min_length=1, max_length=MAX_COORDINATES,
                           description="the n coordinates [rad]")
    dq: list[Rate] = Field(min_length=1, max_length=MAX_COORDINATES,
                           description="their n rates [rad/s]")

    @model_validator(mode="after")
    def _same_length(self) -> JointState:
        if len(self.dq) != len(self.q):
            raise ValueError(f"state.dq must have as many numbers as state.q ({len(self.q)}), "
                             f"got {len(self.dq)}")
        return self

    def seed(self) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.q, dtype=float), np.array(self.dq, dtype=float)


def _state_tag(value: object) -> str | None:
    if isinstance(value, dict):
        tag = value.get("convention", "seed")
        return tag if isinstance(tag, str) else None
    return getattr(value, "convention", None)


#: Any walker's state, told apart by ``convention`` (default "seed").
WalkerState = Annotated[
    Annotated[JointState, Tag("seed")] | Annotated[DrakeState, Tag("drake")],
    Discriminator(_state_tag),
    Field(description="the walker's own (q, dq), n numbers each; or, for a compass gait, "
                      "Drake's [θ_st, θ_sw, θ̇_st, θ̇_sw]"),
]


def check_length(q: np.ndarray, n: int, walker: str) -> None:
    """ValueError naming ``state.q`` unless ``q`` has the walker's ``n`` coordinates."""
    if q.size != n:
        raise ValueError(f"state.q must have {n} numbers, walker {walker!r}'s n = {n} "
                         f"coordinates, got {q.size}")


__all__ = ["JointState", "WalkerState", "check_length"]
