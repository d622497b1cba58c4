"""Scenario files of the command line: the REST API's request bodies.

A scenario is the JSON body of a request, read into the routes' own pydantic models
(:mod:`server.api.schemas`), so the command line accepts what the API accepts, with the
same defaults and the same message naming the field of a malformed one
(``controller.vhc.constraint.gait.name: Input should be 'flat' or 'slope'``):

- ``simulate`` and ``export``: the body of ``POST /api/jobs/simulate`` (``POST
  /api/simulate`` with up to 10 000 steps);
- ``limit-cycle``: the body of ``POST /api/jobs/limit-cycle``, or a simulate scenario,
  whose ``state`` is the guess (its walk-only fields are left out).

A scenario may name its request with a top-level ``"kind"`` (:data:`KINDS`): the
browser's "Export scenario" writes ``{"kind": "simulate", …}``, the very body the page
posts. Units SI, angles in rad; ``python -m pydoc server.api.schemas.simulate`` and the
API documentation (``/docs``) list every field.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from server.api.schemas.jobs import LimitCycleJobRequest, SimulateJobRequest

#: The request models of the scenario kinds.
KINDS: dict[str, type[BaseModel]] = {"simulate": SimulateJobRequest,
                                     "limit_cycle": LimitCycleJobRequest}
#: Every scenario kind: those above and ``plan`` (:mod:`server.cli.plan`).
TAGS = (*KINDS, "plan")
#: Fields of a simulate scenario that a limit-cycle search keeps (``state`` → ``guess``).
CYCLE_FIELDS = ("model", "terrain", "controller", "rule", "rtol", "atol")
#: Validation errors named in one message.
MAX_REPORTED = 5


class ScenarioError(ValueError):
    """A malformed scenario; the message names the field."""


def fail(path: str, message: str) -> ScenarioError:
    return ScenarioError(f"{path}: {message}")


def load(path: str | Path | None) -> dict[str, Any]:
    """The scenario object in ``path`` ({} for None)."""
    if path is None:
        return {}
    raw = read_json(path, "--scenario")
    if not isinstance(raw, dict):
        raise fail("scenario", f"must be a JSON object, got {type(raw).__name__}")
    return raw


#: Largest scenario file read [bytes]: a scenario is a few kB; ``/dev/zero`` is endless.
MAX_SCENARIO_BYTES = 16 << 20


def read_json(path: str | Path, flag: str) -> Any:
    """The JSON value in the file ``path`` (NaN and Infinity refused; at most
    :data:`MAX_SCENARIO_BYTES`; nesting deeper than Python's recursion limit refused)."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_SCENARIO_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"{flag}: cannot read {path}: {exc.strerror}") from exc
    if len(data) > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"{flag}: {path} is larger than {MAX_SCENARIO_BYTES >> 20} MiB; "
                            "a scenario is a small JSON file")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{flag}: {path} is not UTF-8 text (byte {exc.start})") from exc

    def no_constant(name: str) -> None:
        raise ScenarioError(f"{flag}: {path}: {name} is not a number (only finite numbers)")

    try:
        return json.loads(text, parse_constant=no_constant)
    except RecursionError as exc:
        raise ScenarioError(f"{flag}: {path} is nested too deeply to be a scenario") from exc
    except json.JSONDecodeError as exc:
        raise ScenarioError(f"{flag}: {path} is not valid JSON: {exc.msg} at line "
                            f"{exc.lineno}, column {exc.colno}") from exc


def tagged_kind(raw: dict[str, Any]) -> str | None:
    """The scenario's ``kind`` tag (None when untagged); an unknown one is an error."""
    kind = raw.get("kind")
    if kind is not None and kind not in TAGS:
        raise fail("kind", f"must be one of {', '.join(map(repr, TAGS))}, got {kind!r}")
    return kind


def as_limit_cycle(raw: dict[str, Any]) -> dict[str, Any]:
    """A limit-cycle body from a scenario: itself, or a simulate scenario's ``state`` as
    the guess with the fields a search shares (:data:`CYCLE_FIELDS`)."""
    kind = tagged_kind(raw)
    if kind == "plan":
        raise fail("kind", "this command takes a 'limit_cycle' (or 'simulate') scenario, got "
                           "'plan'")
    if kind == "limit_cycle" or (kind is None and "state" not in raw and "start" not in raw):
        return raw
    if "state" not in raw:
        raise fail("state", "a limit-cycle search starts from a guess state: give state "
                            "(or --q/--dq, --drake), not a start on the constraint")
    body = {k: raw[k] for k in CYCLE_FIELDS if k in raw}
    return {"kind": "limit_cycle", **body, "guess": raw["state"]}


def request(raw: dict[str, Any], kind: str) -> Any:
    """The scenario ``raw`` as the request model of ``kind``, validated as the API
    validates a body (the same strict JSON rules); ScenarioError naming the field."""
    tag = tagged_kind(raw)
    if tag is not None and tag != kind:
        raise fail("kind", f"this command takes a {kind!r} scenario, got {tag!r}")
    body = {k: v for k, v in raw.items() if k != "kind"}
    try:
        req = KINDS[kind].model_validate_json(json.dumps(body, allow_nan=False))
    except ValidationError as exc:
        raise ScenarioError(validation_message(exc)) from None
    if getattr(req, "time_limit", None) is not None:
        raise fail("time_limit", "a job's wall-clock limit on the server; the command line "
                                 "runs to the end (Ctrl-C stops it)")
    return req


def validation_message(exc: ValidationError) -> str:
    """The errors as the API's 422 message says them, without its ``body.`` prefix."""
    errors = exc.errors()
    parts = [f"{'.'.join(map(str, e['loc'])) or 'scenario'}: "
             f"{str(e['msg']).removeprefix('Value error, ')}" for e in errors[:MAX_REPORTED]]
    more = f"; and {len(errors) - MAX_REPORTED} more" if len(errors) > MAX_REPORTED else ""
    return "; ".join(parts) + more
