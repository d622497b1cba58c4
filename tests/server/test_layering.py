"""The layering's other direction: no server or browser module re-derives a quantity the
core computes (mass matrices, impacts, forces in the terrain frame, the step map, bounds);
the core returns what the layers above show, and their bounds come from the core's own
dataclass metadata."""

from __future__ import annotations

import ast
import dataclasses
import re
from pathlib import Path

import pytest

from gaitcore import CompassGait
from server.api.schemas.common import ModelParameters

ROOT = Path(__file__).resolve().parents[2]
SERVER = sorted((ROOT / "server").rglob("*.py"))
SCRIPTS = [*sorted((ROOT / "static").glob("js/*.js")), ROOT / "static" / "app.js"]

#: gaitcore methods that compute dynamics: called only where an endpoint reports them.
CORE_DYNAMICS = {"mass_matrix", "coriolis", "gravity_vector", "accelerations",
                 "impact_matrix", "impact_map", "kinetic_energy", "potential_energy"}
#: module → the gaitcore entry points it may call, and why.
ALLOWED_CALLS = {
    # POST /api/dynamics reports M, C, G and q̈ at one state: gaitcore's values, as is.
    "server/api/convert.py": {"mass_matrix", "coriolis", "gravity_vector", "accelerations",
                              "kinetic_energy", "potential_energy"},
}
#: Attributes whose arithmetic is a core formula (Γ, Ψ, δ of the step map, force frames).
CORE_TERMS = {"Gamma", "Psi", "Gamma_f", "Psi_f", "delta", "force_z", "force_0", "normal"}
#: np.linalg in the server: only the 3D view's drawing geometry (a marker's offset length).
ALLOWED_LINALG = {"server/viz/playback.py"}


def _tree(path: Path) -> ast.Module:
    return ast.parse(path.read_text(encoding="utf-8"), filename=str(path))


def _rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


def test_the_scan_sees_the_server():
    assert len(SERVER) > 50 and any(p.name == "zero_dynamics.py" for p in SERVER)


@pytest.mark.parametrize("path", SERVER, ids=_rel)
def test_no_server_module_calls_the_core_dynamics_outside_its_endpoint(path):
    allowed = ALLOWED_CALLS.get(_rel(path), set())
    calls = {node.func.attr for node in ast.walk(_tree(path))
             if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)}
    assert not (calls & CORE_DYNAMICS) - allowed


@pytest.mark.parametrize("path", SERVER, ids=_rel)
def test_no_server_module_does_linear_algebra_or_scipy(path):
    text = path.read_text(encoding="utf-8")
    if _rel(path) not in ALLOWED_LINALG:
        assert "linalg" not in text
    for node in ast.walk(_tree(path)):
        if isinstance(node, ast.ImportFrom | ast.Import):
            names = [node.module or ""] if isinstance(node, ast.ImportFrom) else [
                a.name for a in node.names]
            assert not any(n.split(".")[0] == "scipy" for n in names)


@pytest.mark.parametrize("path", SERVER, ids=_rel)
def test_no_server_module_writes_a_core_formula(path):
    """Arithmetic on Γ, Ψ, δ or the raw reaction (the step map δ²(ΓZ+Ψ), a force frame) is
    the core's: the server passes such values on, it does not combine them."""
    for node in ast.walk(_tree(path)):
        sequence = isinstance(node, ast.BinOp) and any(  # [x] * n repeats, it computes nothing
            isinstance(side, ast.List | ast.Tuple) for side in (node.left, node.right))
        if isinstance(node, ast.BinOp) and not sequence:
            terms = {n.attr for n in ast.walk(node) if isinstance(n, ast.Attribute)}
            assert not terms & CORE_TERMS, f"{_rel(path)}:{node.lineno}: {terms & CORE_TERMS}"


#: Formulas the browser once wrote itself, now answered by the API (POST /api/zero-dynamics:
#: feasible_band, return_map, step_iterates).
JS_FORMULAS = {
    "the step map δ²(ΓZ+Ψ)": re.compile(r"delta\s*\*\s*delta|\bd2\s*\*|Gamma_f\s*\*"
                                        r"|\*\s*\w*\.?Gamma_f"),
    "the friction cone |F_t| ≤ μ F_n": re.compile(r"\bmu\s*\*\s*\w*(nz|n0|normal)"),
    "the torque limit cut": re.compile(r"torque_0\[i\]\s*-\s*d\.u_max"),
}


def test_the_browser_writes_no_physics_formula():
    found = [f"{_rel(p)}: {name}" for p in SCRIPTS for name, pattern in JS_FORMULAS.items()
             if pattern.search(p.read_text(encoding="utf-8"))]
    assert not found, found


def test_the_browser_scan_sees_the_scripts():
    assert any(p.name == "designer.js" for p in SCRIPTS) and all(p.exists() for p in SCRIPTS)


def test_the_walker_bounds_over_http_are_gaitcores():
    schema = ModelParameters.model_json_schema()["properties"]
    for f in dataclasses.fields(CompassGait):
        meta, prop = f.metadata, schema[f.name]
        if "gt" in meta:  # the core's bound, or a stricter server floor above it
            assert prop.get("exclusiveMinimum") == meta["gt"], f.name
        if "ge" in meta:
            assert prop["minimum"] >= meta["ge"], f.name
        assert f"[{meta['unit']}]" in prop["description"], f.name


def test_http_accepts_what_gaitcore_accepts_and_says_why_not():
    # Near the old server-side cut: gaitcore's own conditioning check decides.
    ok = {"leg_mass": 5.0, "leg_length": 1.0, "leg_com_from_foot": 0.5, "leg_inertia": 0.0,
          "hip_mass": 0.0, "gravity": 9.81}
    assert ModelParameters.model_validate(ok).build() == CompassGait(**ok)
    bad = {**ok, "leg_com_from_foot": 1e-300}
    with pytest.raises(ValueError, match="mass matrix") as core:
        CompassGait(**bad)
    with pytest.raises(ValueError) as http:
        ModelParameters.model_validate(bad)
    assert str(core.value) in str(http.value)
