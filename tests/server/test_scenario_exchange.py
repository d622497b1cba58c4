"""One request model: the scenario the browser exports is a REST request body, which the
API and the command line both accept and answer with the same walk.

The exported files are made by the page's own code (``static/js/state.js``, run in
Node); without Node those tests are skipped, the rest run.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from gaitcore import hzd_gait, on_constraint_state, walker_preset
from server.api.schemas.constraint import constraint_dict
from server.api.schemas.walker_description import posture
from server.cli.main import main as cli_main
from server.compute.recipes import OnConstraintStart
from tests.server.rabbit_gait import rabbit_gait

ROOT = Path(__file__).resolve().parents[2]
STATE_JS = ROOT / "static" / "js" / "state.js"

#: The page's scenario as a visitor leaves it: the "flat" gait under the VHC controller
#: (the designer holds the gait's constraint), or the passive walker from Drake's state.
PAGE_EDITS = {
    "vhc": "s.gait = { source: 'flat', constraint: CONSTRAINT }; s.simulate.steps = 6;",
    "passive": "s.simulate.controller.kind = 'passive'; s.simulate.steps = 4;"
               "s.simulate.terrain = { kind: 'slope', angle: 0.0525 };",
    "parameters": "s.gait = { source: 'custom', constraint: CONSTRAINT }; s.simulate.steps = 3;"
                  "s.model = { preset: null, parameters: PARAMETERS }; s.simulate.start.z0 = 1.1;",
    # A walker picked in the Walkers tab: RABBIT from its drawn posture under joint PD.
    "rabbit": "s.walker = 'rabbit'; s.simulate.steps = 2; s.simulate.terrain = { kind: 'flat' };"
              "Object.assign(s.simulate.general, { controller: 'joint_pd', q: RABBIT_Q,"
              " dq: RABBIT_Q.map(() => 0) });",
    # RABBIT's four outputs designed in Design (one Bézier row per motor, the 'outputs'
    # spec) and held by the HZD controller in Simulate (the same fields without the kind),
    # started on the gait at its fixed point.
    "rabbit_outputs": "s.walker = 'rabbit'; s.simulate.steps = 2;"
                      "s.simulate.terrain = { kind: 'flat' };"
                      "s.outputs = OUTPUTS; s.design = { slope: 0, u_max: 150, mu: 0.6,"
                      " min_normal_force: 0 };"
                      "Object.assign(s.simulate.general, { controller: 'hzd', gait: GAIT,"
                      " gaitSource: 'designed', start: 'gait' });",
}


def run_state_js(tmp_path: Path, script: str) -> object:
    """``script``'s last expression, evaluated in Node with state.js's exports in scope."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("Node.js is not installed: the page's export code cannot run here")
    module = tmp_path / "state.mjs"  # an ES module whatever Node's default module type
    module.write_text(STATE_JS.read_text(encoding="utf-8"), encoding="utf-8")
    main = tmp_path / "main.mjs"
    main.write_text(f"import * as st from {json.dumps(module.as_uri())};\n"
                    f"const out = (() => {{ {script} }})();\n"
                    "process.stdout.write(JSON.stringify(out));\n", encoding="utf-8")
    done = subprocess.run([node, str(main)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout)


def rabbit_outputs() -> dict:
    """RABBIT's optimal gait as the Design view holds it: the 'outputs' spec the API
    resolves it to (four outputs, Bézier degree 5)."""
    return {"kind": "outputs", **rabbit_gait()[1]}


def page_state(case: str) -> str:
    """Script lines that build the page state ``case`` as ``s``."""
    constraint = constraint_dict(hzd_gait("flat").constraint)
    parameters = {"leg_mass": 5.0, "leg_length": 1.0, "leg_com_from_foot": 0.5,
                  "leg_inertia": 0.01, "hip_mass": 10.0, "gravity": 9.81}
    rabbit_q = posture(walker_preset("rabbit"))[0].tolist()
    outputs = rabbit_outputs() if case == "rabbit_outputs" else None
    gait = rabbit_gait()[1] if case == "rabbit_outputs" else None
    return (f"const CONSTRAINT = {json.dumps(constraint)};"
            f"const PARAMETERS = {json.dumps(parameters)};"
            f"const RABBIT_Q = {json.dumps(rabbit_q)};"
            f"const OUTPUTS = {json.dumps(outputs)};"
            f"const GAIT = {json.dumps(gait)};"
            f"const s = st.defaultScenario(); {PAGE_EDITS[case]}")


def exported(tmp_path: Path, case: str) -> dict:
    """The file the page's "Export scenario" writes for the page state ``case``."""
    return run_state_js(tmp_path, page_state(case) + "return st.exportScenario(s);")


def cli_json(tmp_path: Path, scenario: dict, capsys) -> tuple[int, dict | str]:
    path = tmp_path / "scenario.json"
    path.write_text(json.dumps(scenario))
    with pytest.raises(SystemExit) as end:
        cli_main(["simulate", "--scenario", str(path)])
    out = capsys.readouterr()
    code = int(end.value.code or 0)
    return code, (json.loads(out.out) if code in (0, 1) else out.err)


@pytest.mark.parametrize("case", list(PAGE_EDITS))
def test_an_exported_scenario_is_a_request_the_api_and_the_cli_answer_alike(
        client, tmp_path, capsys, case):
    scenario = exported(tmp_path, case)
    assert scenario["kind"] == "simulate"
    body = {k: v for k, v in scenario.items() if k != "kind"}
    r = client.post("/api/simulate", json=body)
    assert r.status_code == 200, r.text
    rest = r.json()
    rest.pop("result_id")
    code, cli = cli_json(tmp_path, scenario, capsys)
    assert code == (0 if rest["ok"] else 1)
    # The same request model and task: the same walk to the bit (JSON floats round-trip).
    assert cli == rest
    assert rest["request"] == body  # the result reproduces itself
    if case == "vhc":
        assert rest["ok"] and len(rest["steps"]) == 6  # the gait walks the blocks
    if case == "rabbit":  # the picked walker is the request's, in its own five coordinates
        assert body["model"] == "rabbit" and body["state"]["convention"] == "seed"
        assert rest["walker"]["name"] == "rabbit" and len(rest["trajectory"]["q"][0]) == 5
    if case == "rabbit_outputs":  # the designed outputs, held as they were, walk
        assert body["controller"]["constraint"] == rabbit_gait()[1]
        assert rest["ok"] and len(rest["steps"]) == 2


def test_a_link_keeps_a_walkers_outputs_to_the_bit_and_stays_short(client, tmp_path):
    """RABBIT's 4 outputs of degree 5 in a link (the URL's #s= part): read back, the same
    scenario to the bit, so the Design view asks POST /api/zero-dynamics the same question
    and gets the same interval, δ and Z*. The link stays far below what browsers take
    (about 2 MB in Chromium, 64 k characters in Safari); 8000 characters is the bound kept
    for a link that is also pasted into mail and chat."""
    out = run_state_js(tmp_path, page_state("rabbit_outputs")
                       + "const hash = st.encodeHash(s);"
                       "return { hash, saved: s, back: st.decodeHash(hash) };")
    assert out["back"] == out["saved"]  # every double round-trips through JSON
    assert out["back"]["outputs"] == rabbit_outputs()
    assert len(out["hash"]) < 8000, len(out["hash"])
    design = out["back"]["design"]
    body = {"model": "rabbit", "constraint": out["back"]["outputs"], "u_max": design["u_max"],
            "mu": design["mu"], "min_normal_force": design["min_normal_force"]}
    a = client.post("/api/zero-dynamics", json=body)
    b = client.post("/api/zero-dynamics", json={**body, "constraint": rabbit_outputs()})
    assert a.status_code == 200, a.text
    assert a.json() == b.json()
    assert a.json()["fixed_point"]["z_star"] is not None


def test_an_imported_walker_walk_is_designed_in_design(tmp_path):
    """An exported HZD walk imports with its gait held in Simulate and designed in Design
    (the scenario's outputs), as a compass VHC walk's constraint is the designer's."""
    scenario = exported(tmp_path, "rabbit_outputs")
    back = run_state_js(tmp_path, f"return st.parseScenario({json.dumps(scenario)});")
    assert back["outputs"] == rabbit_outputs()
    assert back["simulate"]["general"]["gait"] == rabbit_gait()[1]


@pytest.mark.parametrize("case", list(PAGE_EDITS))
def test_an_exported_scenario_imports_back_to_the_same_request(tmp_path, case):
    scenario = exported(tmp_path, case)
    again = run_state_js(tmp_path, f"const e = {json.dumps(scenario)};"
                                   "return st.exportScenario(st.parseScenario(e));")
    assert again == scenario


def test_a_file_the_page_cannot_hold_is_refused_naming_the_field(tmp_path):
    message = run_state_js(tmp_path, "try { st.parseScenario({ kind: 'simulate', rtol: 1e-9,"
                                     " state: { convention: 'drake', x: [0, 0, 0, 0] } }); }"
                                     " catch (e) { return e.message; } return null;")
    assert message.startswith("rtol: the page does not set this field")


@pytest.mark.parametrize(("change", "field"), [
    ({"steps": 0}, "steps"),
    ({"model": {"leg_mass": -1.0}}, "model.compass.leg_mass"),
    ({"start": {"on_constraint": True, "z0": -1.0}}, "start.z0"),
    ({"terrain": {"kind": "slope", "angle": 3.0}}, "terrain.terrain.slope.angle"),
])
def test_a_malformed_scenario_is_refused_alike_naming_the_field(client, tmp_path, capsys,
                                                                  change, field):
    gait = constraint_dict(hzd_gait("flat").constraint)
    scenario = {"kind": "simulate", "model": "goswami", "steps": 3,
                "controller": {"kind": "vhc", "constraint": gait},
                "start": {"on_constraint": True}, **change}
    r = client.post("/api/simulate", json={k: v for k, v in scenario.items() if k != "kind"})
    assert r.status_code == 422
    assert any(".".join(map(str, e["loc"])) .startswith(f"body.{field}")
               for e in r.json()["detail"]), r.text
    code, err = cli_json(tmp_path, scenario, capsys)
    assert code == 2
    assert isinstance(err, str) and err.startswith(f"gait-explorer: error: {field}")
    assert "Traceback" not in err


def test_the_start_on_the_constraint_is_gaitcores_one_function():
    gait = hzd_gait("flat")
    recipe = OnConstraintStart(gait.constraint, gait.constraint, None)
    q, dq = recipe(gait.model)
    q_ref, dq_ref = on_constraint_state(gait.model, gait.constraint)
    # The same function on the same inputs: equal bits, and the gait's own initial state.
    assert q.tolist() == q_ref.tolist() and dq.tolist() == dq_ref.tolist()
    assert [a.tolist() for a in gait.initial_state()] == [q.tolist(), dq.tolist()]
    fp = gait.fixed_point()
    assert abs(dq_ref[0] ** 2 - fp.z_star) <= 1e-12 * fp.z_star  # θ̇0² = Z*, rounding only
