"""``gait-explorer optimize``: the route's request model, gaitcore's answer, exit codes."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitcore import GaitLimits, optimize_gait, walker_preset
from gaitcore.model.presets import rabbit_urdf_path
from server.api.routes.gaits import EXAMPLES
from server.api.schemas.gaits import OptimizeRequest
from server.cli.main import parser
from server.cli.optimize import load_request

ROOT = Path(__file__).resolve().parents[2]
COMPASS = ["--model", "goswami", "--speed", "0.3", "--step-length", "0.3", "--straight-legs"]


def cli(*args: object) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "server.cli.main", "optimize",
                           *map(str, args)], capture_output=True, text=True, timeout=300,
                          cwd=ROOT)


def _load(*argv: str) -> OptimizeRequest:
    return load_request(parser().parse_args(["optimize", *argv]))


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_the_routes_examples_load_into_the_same_request(tmp_path, name):
    """A body POST /api/gaits/optimize takes is a --request file the command line takes,
    giving the same pydantic request."""
    body = EXAMPLES[name]["value"]
    path = tmp_path / "request.json"
    path.write_text(json.dumps(body))
    assert _load("--request", str(path)) == OptimizeRequest.model_validate_json(
        json.dumps(body))


def test_flags_override_the_file(tmp_path):
    path = tmp_path / "request.json"
    path.write_text(json.dumps({"model": "rabbit", "speed": 0.5, "limits": {"mu": 0.4}}))
    req = _load("--request", str(path), "--speed", "0.6", "--torque-limit", "150")
    assert req.speed == 0.6 and req.limits.mu == 0.4 and req.limits.torque_limit == 150.0
    req = _load("--urdf", rabbit_urdf_path())
    assert req.model.kind == "urdf" and "<walker" in req.model.urdf


def test_the_json_is_gaitcores_gait():
    """The command's gait is gaitcore's (another process: its BLAS may sum in another
    order, so 1e-9 relative on the cost and 1e-6 rad on the coefficients, as in
    test_api_gaits)."""
    out = cli(*COMPASS)
    assert out.returncode == 0, out.stderr
    body = json.loads(out.stdout)
    direct = optimize_gait(walker_preset("goswami"), speed=0.3, step_length=0.3,
                           limits=GaitLimits(min_clearance=None))
    assert body["status"] == "optimal" and "result_id" not in body
    assert abs(body["cost"] - direct.cost) <= 1e-9 * direct.cost
    assert np.allclose(body["constraint"]["coefficients"], direct.constraint.coefficients,
                       rtol=0, atol=1e-6)
    assert "iterations" in out.stderr and "optimal" in out.stderr


def test_csv_and_exit_codes(tmp_path):
    target = tmp_path / "gait.csv"
    out = cli(*COMPASS, "-o", target)
    assert out.returncode == 0, out.stderr
    header, row = target.read_text().splitlines()
    assert header.startswith("output,alpha_0,") and len(row.split(",")) == 7
    out = cli("--model", "goswami", "--speed", "5", "--straight-legs", "--max-iter", "15",
              "--quiet")
    assert out.returncode == 1 and json.loads(out.stdout)["status"] == "infeasible"
    out = cli("--model", "goswami", "--speed", "-1")
    assert out.returncode == 2 and "speed: Input should be greater than 0" in out.stderr
    bad = tmp_path / "bad.urdf"
    bad.write_text("<!DOCTYPE robot [<!ENTITY a 'x'>]><robot name='&a;'/>")
    out = cli("--urdf", bad)
    assert out.returncode == 2 and "DOCTYPE" in out.stderr
