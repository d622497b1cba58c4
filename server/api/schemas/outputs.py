"""A walker's virtual constraint as JSON: the outputs ``y = H₀ q − h_d(θ)`` of
``gaitcore.VirtualConstraint`` (docs/theory.md §13.1).

:class:`ConstraintFields` declares the fields once; the optimiser's result
(``server.api.schemas.gaits.GaitConstraint``) and the request's :class:`OutputsSpec`
(the ``hzd`` controller's constraint) are both made of them, so the ``constraint`` of a
``POST /api/gaits/optimize`` result posts back unchanged. The request adds the bounds
that keep the work bounded; gaitcore judges the rest (an ``H = [H₀; c]`` that is not
invertible, ``θ⁺ ≥ θ⁻``, too few coefficients) and its sentence names the field.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, Field, model_validator

from gaitcore import VirtualConstraint
from server.api.schemas.common import Request

#: Most coordinates and outputs of one constraint (the walker schema's link cap).
MAX_COORDINATES = 64
#: Highest Bézier degree accepted in a request.
MAX_DEGREE = 20
#: Largest magnitude of any number of a constraint in a request.
MAX_ENTRY = 1e3


class ConstraintFields(BaseModel):
    """The gait's virtual constraint ``H₀ q = B(s)`` with phase ``θ = c q``,
    ``s = (θ − θ⁺)/(θ⁻ − θ⁺)`` (docs/theory.md §13)."""

    H0: list[list[float]] = Field(description="(m, n): the outputs, one row per motor")
    c: list[float] = Field(description="(n,): the phase row")
    theta_plus: float = Field(description="phase at the step's start [rad]")
    theta_minus: float = Field(description="phase at the foot strike [rad]")
    degree: int
    coefficients: list[list[float]] = Field(description="(m, degree + 1) Bézier "
                                                        "coefficients [rad]")


def _bounded(name: str, values: list[float]) -> None:
    if len(values) > MAX_COORDINATES:
        raise ValueError(f"{name} must have at most {MAX_COORDINATES} entries, got "
                         f"{len(values)}")
    for v in values:
        if not (math.isfinite(v) and abs(v) <= MAX_ENTRY):
            raise ValueError(f"{name} must hold finite numbers of magnitude ≤ {MAX_ENTRY:g}, "
                             f"got {v!r}")


class OutputsSpec(Request, ConstraintFields):
    """Bézier outputs for the ``hzd`` controller: exactly the fields of an optimised gait's
    ``constraint`` (gaitcore.VirtualConstraint; one row of ``H0`` and of
    ``coefficients`` per motor, ``n`` columns of ``H0`` and entries of ``c``)."""

    degree: int = Field(ge=3, le=MAX_DEGREE, description="Bézier degree M of every output")

    @model_validator(mode="after")
    def _sizes(self) -> OutputsSpec:
        rows = {"H0": self.H0, "coefficients": self.coefficients}
        for name, matrix in rows.items():
            if not 1 <= len(matrix) <= MAX_COORDINATES:
                raise ValueError(f"{name} must have 1 to {MAX_COORDINATES} rows, got "
                                 f"{len(matrix)}")
            for i, row in enumerate(matrix):
                _bounded(f"{name}[{i}]", row)
        _bounded("c", self.c)
        _bounded("theta_plus", [self.theta_plus])
        _bounded("theta_minus", [self.theta_minus])
        widths = {len(row) for row in self.H0}
        if widths != {len(self.c)}:
            raise ValueError(f"every row of H0 must have len(c) = {len(self.c)} entries (one "
                             f"per coordinate), got {sorted(widths)}")
        if len(self.coefficients) != len(self.H0):
            raise ValueError(f"coefficients must have one row per output (len(H0) = "
                             f"{len(self.H0)}), got {len(self.coefficients)}")
        if {len(row) for row in self.coefficients} != {self.degree + 1}:
            raise ValueError(f"every row of coefficients must have degree + 1 = "
                             f"{self.degree + 1} entries")
        return self

    def build(self) -> VirtualConstraint:
        """The constraint; gaitcore's ValueError for what only it can judge."""
        return VirtualConstraint(np.array(self.H0, dtype=float), np.array(self.c, dtype=float),
                                 self.theta_plus, self.theta_minus,
                                 np.array(self.coefficients, dtype=float))


__all__ = ["ConstraintFields", "OutputsSpec"]
