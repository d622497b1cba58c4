"""The ``gait-explorer`` command line, run as a user runs it (a subprocess), its results
checked against the same computation made directly with gaitcore."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from gaitcore import (
    CompassGait,
    Goal,
    LibrarySpec,
    PlanStart,
    PrimitiveLibrary,
    Slope,
    __version__,
    build_library,
    find_limit_cycle,
    from_drake,
    generate_terrain,
    hzd_gait,
    plan,
    simulate,
    to_drake,
)
from server.cli.main import parser
from tests.reference import PASSIVE_FIXED_POINT, PASSIVE_PERIOD

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "examples" / "scenarios"
PASSIVE, HZD, BLOCKS = (SCENARIOS / f"{n}.json" for n in ("passive_slope", "hzd_flat",
                                                           "blocks_plan"))


def cli(*args: object, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    # This checkout's code first, whatever the working directory (an installed copy of the
    # package would otherwise answer from elsewhere).
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])}
    return subprocess.run([sys.executable, "-m", "server.cli.main", *map(str, args)],
                          capture_output=True, text=True, timeout=300, cwd=cwd, env=env)


def cli_json(*args: object) -> dict:
    out = cli(*args)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def scenario(path: Path) -> dict:
    return json.loads(path.read_text())


# -- help, version, exit codes -----------------------------------------------------------
def test_version_is_gaitcores():
    out = cli("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"gait-explorer {__version__}"


def _commands(p: argparse.ArgumentParser, name: str = "gait-explorer"):
    yield name, p
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub_name, sub in action.choices.items():
                yield from _commands(sub, f"{name} {sub_name}")


def test_every_option_of_every_command_is_explained():
    for name, p in _commands(parser()):
        for action in p._actions:
            if isinstance(action, argparse._SubParsersAction):
                continue
            assert action.help, f"{name} {action.option_strings}: no help text"


@pytest.mark.parametrize("command", ["simulate", "limit-cycle", "export", "library build",
                                     "plan"])
def test_help_documents_exit_codes_and_units(command):
    out = cli(*command.split(), "--help")
    assert out.returncode == 0
    assert "exit status:" in out.stdout and "1  the run completed but" in out.stdout
    assert "2  bad input" in out.stdout and "[m]" in out.stdout


# -- simulate ----------------------------------------------------------------------------
def test_simulate_equals_gaitcore_simulate():
    body = cli_json("simulate", "--scenario", PASSIVE)
    s = scenario(PASSIVE)
    sim = simulate(CompassGait.goswami(), *from_drake(s["state"]["x"]),
                   terrain=Slope(s["terrain"]["angle"]), steps=s["steps"],
                   sample_dt=s["sample_dt"], rtol=s["rtol"], atol=s["atol"])
    assert body["status"] == "steps_done" and body["ok"] and len(body["steps"]) == 20
    # The same calls in the same order, and JSON floats round-trip exactly: equal bits.
    assert body["final"]["q"] == sim.q_final.tolist()
    assert body["final"]["dq"] == sim.dq_final.tolist()
    assert [st["t_impact"] for st in body["steps"]] == [r.t_impact for r in sim.steps]
    assert body["trajectory"]["t"] == sim.t.tolist()


def test_simulate_any_walker_equals_gaitcore_simulate(tmp_path):
    """RABBIT from the flags (its five coordinates) under a joint PD law from the scenario
    file, --kp overriding the file's gain: the API's request model, the same walk."""
    from gaitcore import JointPD, walker_preset
    from gaitcore.vhc.gait_design import feet_apart, standing_configuration

    rabbit = walker_preset("rabbit")
    q0 = feet_apart(rabbit, 0.3, standing_configuration(rabbit))
    path = tmp_path / "rabbit.json"
    path.write_text(json.dumps({"kind": "simulate", "steps": 2, "controller": {
        "kind": "joint_pd", "kp": 10.0, "kd": 20.0}}))
    out = cli("simulate", "--scenario", path, "--model", "rabbit", "--q", *q0.tolist(),
              "--dq", *[0.0] * 5, "--kp", 200.0)
    body = json.loads(out.stdout)
    assert out.returncode == (0 if body["ok"] else 1), out.stderr  # a fall is a result
    target = tuple(float(q0[j]) for j in rabbit.actuated)
    sim = simulate(rabbit, q0, np.zeros(5), steps=2, controller=JointPD(target, 200.0, 20.0))
    assert body["status"] == sim.status.value and body["trajectory"]["q"] == sim.q.tolist()
    assert body["walker"]["name"] == "rabbit" and "result_id" not in body
    out = cli("simulate", "--model", "rabbit", "--q", 1.8, -3.6, "--dq", 0.4, -2.4)
    assert out.returncode == 2 and "state.q must have 5 numbers" in out.stderr, out.stderr


def test_simulate_on_an_hzd_gait_equals_gaitcore():
    body = cli_json("simulate", "--scenario", HZD, "--impacts-only")
    gait = hzd_gait("flat")
    q0, dq0 = gait.initial_state()
    sim = simulate(gait.model, q0, dq0, terrain=gait.terrain,
                   controller=gait.controller(kp=2500.0, kd=100.0), steps=10, sample_dt=None)
    assert body["final"]["q"] == sim.q_final.tolist()
    assert body["final"]["dq"] == sim.dq_final.tolist()
    # Started on its periodic orbit, the gait repeats its designed step (tracking error
    # of the PD loop only: 1e-6 m).
    lengths = [st["step_dx"] for st in body["steps"]]
    np.testing.assert_allclose(lengths, gait.step_length, atol=1e-6)


def test_simulate_csv_is_the_trajectory_table(tmp_path):
    out = cli("simulate", "--scenario", PASSIVE, "--steps", "3", "-o", tmp_path / "walk.csv")
    assert out.returncode == 0, out.stderr
    assert out.stdout == ""  # data went to the file, the status line to stderr
    assert "steps_done" in out.stderr
    lines = (tmp_path / "walk.csv").read_text(encoding="utf-8").splitlines()
    assert lines[0].split(",")[:7] == ["t [s]", "step", "q1 [rad]", "q2 [rad]", "dq1 [rad/s]",
                                       "dq2 [rad/s]", "u [N·m]"]
    assert lines[0].split(",")[-4:] == ["θ_st [rad]", "θ_sw [rad]", "θ̇_st [rad/s]",
                                        "θ̇_sw [rad/s]"]
    table = np.loadtxt(tmp_path / "walk.csv", delimiter=",", skiprows=1, encoding="utf-8")
    s = scenario(PASSIVE)
    sim = simulate(CompassGait.goswami(), *from_drake(s["state"]["x"]),
                   terrain=Slope(0.0525), steps=3, sample_dt=0.01, rtol=s["rtol"],
                   atol=s["atol"])
    assert table.shape[0] == sim.t.size
    np.testing.assert_array_equal(table[:, 2:4], sim.q)
    np.testing.assert_array_equal(table[:, -4:], to_drake(sim.q, sim.dq))


def test_flags_override_the_scenario():
    body = cli_json("simulate", "--scenario", PASSIVE, "--steps", "2", "--slope", "0.06",
                    "--impacts-only")
    assert len(body["steps"]) == 2 and body["terrain"]["angle"] == 0.06
    q, dq = from_drake([-0.2, 0.3, 1.0, 0.4])
    sim = simulate(CompassGait.goswami(), q, dq, terrain=Slope(0.06), steps=2,
                   sample_dt=None, rtol=1e-10, atol=1e-12)
    assert body["final"]["dq"] == sim.dq_final.tolist()


def test_a_walker_that_fails_exits_1_with_its_status():
    out = cli("simulate", "--drake", 0, 0, 0.4, -2.0, "--steps", 5)
    assert out.returncode == 1
    body = json.loads(out.stdout)
    assert not body["ok"] and body["status"] in ("walked_backwards", "fell")
    assert f"gait-explorer simulate: {body['status']} — " in out.stderr


# -- limit cycle -------------------------------------------------------------------------
def test_limit_cycle_is_the_published_one_and_gaitcores():
    body = cli_json("limit-cycle", "--scenario", PASSIVE)
    # Drake's / Goswami's passive gait on the 0.0525 rad slope (README reference values).
    np.testing.assert_allclose(body["drake_state"],
                               PASSIVE_FIXED_POINT, atol=1e-6)
    assert abs(body["period"] - PASSIVE_PERIOD) < 1e-6 and body["stable"]
    cycle = find_limit_cycle(CompassGait.goswami(), *from_drake([-0.2, 0.3, 1.0, 0.4]),
                             terrain=Slope(0.0525), rtol=1e-10, atol=1e-12)
    assert body["q"] == cycle.q.tolist() and body["iterations"] == cycle.iterations


def test_limit_cycle_that_fails_exits_1():
    out = cli("limit-cycle", "--drake", 0, 0, 0.4, -2.0, "--max-iterations", 1)
    assert out.returncode == 1
    assert json.loads(out.stdout)["converged"] is False
    assert "gait-explorer limit-cycle: " in out.stderr


# -- bad input ---------------------------------------------------------------------------
# The messages are the REST API's (its 422 ``message`` without ``body.``): the scenario is
# validated by the same request models.
STATE = {"state": {"q": [1.5, -3.0], "dq": [1, 0]}}
BAD_SCENARIOS = [
    ({"modle": "goswami"}, "modle: Extra inputs are not permitted"),
    ({"model": "giant"}, "model.preset: Input should be 'seed', 'goswami', 'heavy_hip', "
                         "'three_link' or 'rabbit'"),
    ({"model": {"leg_mass": 5, "leg_length": 1, "leg_com_from_foot": 1.5, "leg_inertia": 0,
                "hip_mass": 10, "gravity": 9.81}, **STATE},
     "model.compass: leg_com_from_foot must lie in (0, leg_length)"),
    ({"state": {"convention": "drake", "x": [0, 0, 1]}},
     "state.drake.x: List should have at least 4 items"),
    ({"state": {"q": [1.5, -3.0]}}, "state.seed.dq: Field required"),
    ({"start": {"on_constraint": True}}, "start.on_constraint needs a controller of kind "
                                         "'vhc'"),
    ({"state": {"on_constraint": True}}, "state.seed.on_constraint: Extra inputs"),
    ({"start": {"on_constraint": True}, "controller": {
        "kind": "vhc", "constraint": {"kind": "gait", "name": "hill"}}},
     "controller.vhc.constraint.gait.name: Input should be 'flat' or 'slope'"),
    ({**STATE, "controller": {"kind": "pid"}},
     "controller: Input tag 'pid' found using 'kind' does not match"),
    ({**STATE, "terrain": {"kind": "slope", "angle": 2}},
     "terrain.terrain.slope.angle: Input should be less than"),
    ({**STATE, "terrain": {"generator": "volcano"}},
     "terrain.generated: Input tag 'volcano' found using 'generator'"),
    ({**STATE, "steps": 0}, "steps: Input should be greater than or equal to 1"),
    ({**STATE, "rtol": "tight"}, "rtol: Input should be a valid number"),
    ({**STATE, "kind": "plan"}, "kind: this command takes a 'simulate' scenario, got 'plan'"),
    ({**STATE, "kind": "walk"}, "kind: must be one of 'simulate', 'limit_cycle', 'plan'"),
    ({**STATE, "time_limit": 5}, "time_limit: a job's wall-clock limit on the server"),
    ({"start": {"on_constraint": True, "z0": 0}, "controller": {
        "kind": "vhc", "constraint": {"kind": "gait", "name": "flat"}}},
     "start.z0: Input should be greater than 0"),
]


@pytest.mark.parametrize(("content", "message"), BAD_SCENARIOS,
                         ids=[m.split(":")[0] for _, m in BAD_SCENARIOS])
def test_bad_scenarios_exit_2_naming_the_field(tmp_path, content, message):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(content))
    out = cli("simulate", "--scenario", path)
    assert out.returncode == 2 and out.stdout == ""
    assert out.stderr.startswith("gait-explorer: error: ") and message in out.stderr, out.stderr


@pytest.mark.parametrize(("args", "message"), [
    (["simulate", "--scenario", "missing.json"], "--scenario: cannot read missing.json"),
    (["simulate", "--drake", 0, 0, 0.4, -2, "--q", 1.5, -3], "give one initial state"),
    (["simulate", "--drake", 0, 0, 0.4, -2, "--kp", 100],
     "--kp: only with a vhc, hzd or joint_pd controller"),
    (["limit-cycle", "--drake", 0, 0, 0.4, -2, "--terrain",
      '{"kind": "blocks", "edges": [0, 1], "heights": [0]}'],
     "terrain: Input tag 'blocks' found using 'kind' does not match any of the expected "
     "tags: 'flat', 'slope'"),
    (["limit-cycle", "--scenario", HZD], "state: a limit-cycle search starts from a guess"),
    (["export", "--scenario", HZD, "--steps", 1, "-o", "w.html", "--fps", 500],
     "fps must lie in [1, 120]"),
    (["library", "build", "--step-lengths", 0.3, 0.2, "-o", "lib.npz"],
     "spec: step_lengths must be strictly increasing"),
    (["library", "build", "--grid", 3, "-o", "lib.npz"],
     "spec.grid: Input should be greater than or equal to"),
    (["library", "build", "-o", "lib.txt"], "--output: a library is a .npz file"),
    (["plan", "--scenario", BLOCKS, "--library", "x.npz", "--planner", "dijkstra"],
     "planner: Input should be 'greedy'"),
    (["plan", "--scenario", BLOCKS, "--library", "nope.npz"], "--library: cannot load"),
    (["plan", "--scenario", BLOCKS], "--library: give a library file"),
    (["plan", "--scenario", HZD, "--library", "x.npz"], "kind: this command takes a 'plan' "
                                                        "scenario, got 'simulate'"),
])
def test_bad_flags_exit_2_naming_the_field(tmp_path, args, message):
    out = cli(*args, cwd=tmp_path)  # relative outputs, if any were written, land there
    assert out.returncode == 2, out.stderr
    assert out.stderr.startswith("gait-explorer: error: ") and message in out.stderr, out.stderr


def test_invalid_json_is_reported_with_its_position(tmp_path):
    (tmp_path / "s.json").write_text('{"steps": NaN}')
    out = cli("simulate", "--scenario", tmp_path / "s.json")
    assert out.returncode == 2 and "NaN is not a number" in out.stderr
    (tmp_path / "s.json").write_text('{"steps": 3,\n "model" "goswami"}')
    out = cli("simulate", "--scenario", tmp_path / "s.json")
    assert out.returncode == 2 and "is not valid JSON" in out.stderr and "line 2" in out.stderr


# -- libraries and planning --------------------------------------------------------------
SMALL = LibrarySpec(step_lengths=(0.25, 0.3, 0.35, 0.4), height_changes=(-0.025, 0.0, 0.025))


@pytest.fixture(scope="module")
def library_file(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess[str]]:
    path = tmp_path_factory.mktemp("lib") / "small.npz"
    out = cli("library", "build", "--model", "heavy_hip", "--step-lengths", 0.25, 0.3, 0.35,
              0.4, "--height-changes", -0.025, 0, 0.025, "-o", path)
    return path, out


def test_library_build_writes_gaitcores_library_with_a_progress_bar(library_file):
    path, out = library_file
    assert out.returncode == 0, out.stderr
    n = 4 * 3 * 4 * 3 * len(SMALL.shapes)
    assert f"[{'#' * 30}] {n}/{n} primitives" in out.stderr
    assert f"{n} primitives" in out.stderr.splitlines()[-1]
    lib, ref = PrimitiveLibrary.load(path), build_library(CompassGait.heavy_hip(), SMALL)
    assert lib.spec == ref.spec and lib.model == ref.model
    np.testing.assert_array_equal(lib.feasible, ref.feasible)
    np.testing.assert_array_equal(lib.z_lo, ref.z_lo)
    np.testing.assert_array_equal(lib.coefficients, ref.coefficients)


def test_plan_equals_gaitcore_plan(library_file):
    path, _ = library_file
    body = cli_json("plan", "--scenario", BLOCKS, "--library", path)
    s = scenario(BLOCKS)
    lib = PrimitiveLibrary.load(path)
    course = generate_terrain(s["terrain"]["generator"],
                              **{k: v for k, v in s["terrain"].items() if k != "generator"})
    c = lib.configuration_of(0.3, 0.0)
    k = np.flatnonzero((lib.start == c) & (lib.end == c) & lib.feasible)
    start = PlanStart(-0.9, c, float(0.5 * (lib.z_lo[k].max() + lib.z_hi[k].min())))
    ref = plan(lib, course, start, Goal(x=3.0), planner="best_first_viability",
               time_limit=s["time_limit"])
    assert body["ok"] and body["status"] == "success"
    assert body["primitives"] == ref.primitives.tolist()
    assert body["footholds"] == ref.footholds.tolist()
    assert body["z_minus"] == ref.z_minus.tolist()
    assert body["footholds"][-1][0] >= 3.0 - 1e-9  # the goal test's tolerance


def test_plan_builds_its_library_from_a_request_and_executes_it(tmp_path):
    out = cli("plan", "--scenario", BLOCKS, "--build-library", SCENARIOS /
              "blocks_library.json", "--execute", "-o", tmp_path / "run.json")
    assert out.returncode == 0, out.stderr
    assert "gait-explorer plan --execute: success — " in out.stderr
    body = json.loads((tmp_path / "run.json").read_text())
    # The API's ExecutionResult: the walk reached the goal (1e-9: the goal test's tolerance,
    # footholds are sums of step lengths), every step simulated.
    assert body["ok"] and body["footholds"][-1][0] >= 3.0 - 1e-9
    assert [st["index"] for st in body["steps"]] == list(range(len(body["steps"])))
    csv = cli("plan", "--scenario", BLOCKS, "--build-library", SCENARIOS /
              "blocks_library.json", "--format", "csv", "-o", tmp_path / "plan.csv")
    assert csv.returncode == 0, csv.stderr
    header = (tmp_path / "plan.csv").read_text().splitlines()[0].split(",")
    table = np.loadtxt(tmp_path / "plan.csv", delimiter=",", skiprows=1, ndmin=2)
    assert header[:2] == ["step", "primitive"]
    assert table[-1, header.index("foothold_x")] >= 3.0 - 1e-9
    np.testing.assert_array_equal(table[:, 0], np.arange(table.shape[0]))


def test_no_plan_exits_1(tmp_path):
    lib = tmp_path / "flat_only.npz"
    built = cli("library", "build", "--model", "heavy_hip", "--step-lengths", 0.3, 0.35,
                "--height-changes", 0, "--grid", 101, "--no-progress", "-o", lib)
    assert built.returncode == 0 and "[" not in built.stderr  # no bar with --no-progress
    out = cli("plan", "--scenario", BLOCKS, "--library", lib)
    assert out.returncode == 1
    assert json.loads(out.stdout)["status"] == "no_plan"
    assert "gait-explorer plan: no_plan — " in out.stderr


# -- export ------------------------------------------------------------------------------
def test_export_writes_html_and_viser_recordings(tmp_path):
    html = cli("export", "--scenario", HZD, "--steps", 2, "-o", tmp_path / "walk.html")
    assert html.returncode == 0, html.stderr
    assert html.stdout == ""  # viser's banner kept off stdout
    page = (tmp_path / "walk.html").read_text(encoding="utf-8")
    assert page.lstrip().lower().startswith("<!doctype html") and len(page) > 10_000
    rec = cli("export", "--scenario", HZD, "--steps", 2, "-o", tmp_path / "walk.viser")
    assert rec.returncode == 0, rec.stderr
    assert "viser" in rec.stderr.splitlines()[-1]
    assert (tmp_path / "walk.viser").stat().st_size > 1000
    assert not (tmp_path / "walk.viser").read_bytes().lstrip().startswith(b"<")


def test_export_of_a_fall_still_writes_it_and_exits_1(tmp_path):
    out = cli("export", "--drake", 0, 0, 0.4, -2.0, "--steps", 3, "-o", tmp_path / "fall.html")
    assert out.returncode == 1 and (tmp_path / "fall.html").stat().st_size > 10_000


# -- hostile input: exit 2 with a sentence, never a traceback ----------------------------
def _refused(result: subprocess.CompletedProcess[str], text: str) -> None:
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr and text in result.stderr, result.stderr


def test_a_deeply_nested_scenario_is_refused(tmp_path):
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    _refused(cli("simulate", "--scenario", deep), "nested too deeply")


def test_an_endless_scenario_file_is_read_only_up_to_its_bound():
    # /dev/zero never ends: reading it whole ran until MemoryError.
    _refused(cli("simulate", "--scenario", "/dev/zero"), "larger than 16 MiB")


def test_a_file_that_is_not_a_library_is_refused(tmp_path, library_file):
    npy = tmp_path / "renamed.npz"
    with npy.open("wb") as f:
        np.save(f, np.zeros(3))  # a .npy file under a .npz name
    _refused(cli("plan", "--scenario", BLOCKS, "--library", npy), "not a primitive library")
    path, _ = library_file
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    extra = tmp_path / "extra.npz"
    np.savez(extra, **arrays, unexpected=np.zeros(2))
    result = cli("plan", "--scenario", BLOCKS, "--library", extra)
    assert result.returncode in (0, 1, 2) and "Traceback" not in result.stderr, result.stderr


def test_output_never_follows_a_symlink_nor_overwrites_the_scenario(tmp_path):
    mine = tmp_path / "scenario.json"
    mine.write_text(PASSIVE.read_text())
    _refused(cli("simulate", "--scenario", mine, "-o", mine), "the --scenario file itself")
    assert json.loads(mine.read_text()) == scenario(PASSIVE)
    target = tmp_path / "elsewhere.json"
    link = tmp_path / "link.json"
    link.symlink_to(target)
    _refused(cli("simulate", "--scenario", mine, "-o", link), "is a symbolic link")
    assert not target.exists()


def test_serving_a_public_address_wants_a_token():
    result = cli("serve", "--host", "0.0.0.0", "--port", "0", "--no-viz")
    _refused(result, "--auth-token")
