"""Errors as JSON: every failure the API reports has a ``message`` a person can read.

- Bad input is 422: pydantic's validation errors (the field and its bound), and the
  ``ValueError`` sentences gaitcore raises for inputs only it can judge (an infeasible
  start, a malformed terrain), which :func:`core_input` turns into :class:`InputError`.
- HTTP errors keep their status (404 unknown id, 413 body too large, 429/503 busy).
- Anything else is a bug: a 500 with a JSON body, the last resort (the tests show none).
"""

from __future__ import annotations

import asyncio
import json
import logging
import re
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse, Response
from pydantic import BaseModel, Field, ValidationError
from starlette.exceptions import HTTPException

log = logging.getLogger("server")

#: Validation errors listed in a 422 body; the message counts the rest.
MAX_REPORTED = 20


class ErrorItem(BaseModel):
    loc: list[str | int] = Field(description="where: 'body', then field names and indices")
    msg: str = Field(description="what is wrong, with the bound that was broken")
    type: str = Field(description="machine-readable kind, e.g. 'greater_than', 'value_error'")


class ErrorResponse(BaseModel):
    """The body of every error response."""

    message: str = Field(description="one readable sentence (several errors joined by '; ')",
                         examples=["body.model.leg_mass: Input should be greater than 0"])
    detail: list[ErrorItem] | str = Field(
        description="the individual validation errors, or the HTTP error's text")


class InputError(Exception):
    """Input that gaitcore rejected (its ``ValueError`` sentence), reported as 422."""

    def __init__(self, message: str, loc: Sequence[str | int] = ("body",)):
        super().__init__(message)
        self.message, self.loc = message, list(loc)


@contextmanager
def core_input(loc: Sequence[str | int] = ("body",)) -> Iterator[None]:
    """Turn gaitcore's ``ValueError`` (bad input, by its contract) into :class:`InputError`.

    A pydantic ``ValidationError`` is a ``ValueError`` too, but one raised here is the
    server's own bug, so it is left alone.
    """
    try:
        yield
    except ValidationError:
        raise
    except ValueError as exc:
        raise InputError(str(exc), loc) from exc


def _loc_text(loc: Sequence[Any]) -> str:
    return ".".join(str(p) for p in loc)


def _items(errors: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    # Only loc, msg and type: "input" may hold NaN (not JSON) or a megabyte of body, and
    # "ctx" may hold exception objects.
    return [{"loc": [p if isinstance(p, int) else str(p) for p in e.get("loc", ())],
             "msg": str(e.get("msg", "")).removeprefix("Value error, "),
             "type": str(e.get("type", ""))} for e in errors[:MAX_REPORTED]]


def error_body(message: str, detail: list[dict[str, Any]] | str) -> dict[str, Any]:
    return {"message": message, "detail": detail}


async def _validation_error(request: Request, exc: RequestValidationError) -> JSONResponse:
    errors = exc.errors()
    items = _items(errors)  # at most MAX_REPORTED: 90 000 unknown keys make no 8 MB body
    message = "; ".join(f"{_loc_text(i['loc'])}: {i['msg']}" for i in items[:5])
    if len(errors) > 5:
        message += f"; and {len(errors) - 5} more"
        if len(errors) > MAX_REPORTED:
            message += f" (the first {MAX_REPORTED} are listed)"
    return JSONResponse(error_body(message or "invalid request", items), status_code=422)


async def _input_error(request: Request, exc: InputError) -> JSONResponse:
    item = {"loc": exc.loc, "msg": exc.message, "type": "value_error"}
    return JSONResponse(error_body(f"{_loc_text(exc.loc)}: {exc.message}", [item]),
                        status_code=422)


async def _http_error(request: Request, exc: HTTPException) -> JSONResponse:
    text = str(exc.detail)
    headers = dict(getattr(exc, "headers", None) or {})
    if exc.status_code == 400 and text.startswith("There was an error parsing the body"):
        # Bytes that are not JSON text (not UTF-8): bad input like any other.
        text = "body: the request body is not valid JSON text (UTF-8)"
        item = {"loc": ["body"], "msg": text, "type": "json_invalid"}
        return JSONResponse(error_body(text, [item]), status_code=422)
    if exc.status_code == 405:
        # Starlette names only the first route that matched the path; a path served by
        # several routes (GET and DELETE /api/jobs/{id}) allows all of their methods.
        # Paths outside the schema (the UI's files) keep the Allow they were given.
        allowed = _allowed_methods(request)
        if allowed or "Allow" not in headers:
            headers["Allow"] = ", ".join(sorted(allowed))
        text = f"method {request.method} not allowed here; allowed: {headers['Allow']}"
    return JSONResponse(error_body(text, text), status_code=exc.status_code,
                        headers=headers or None)


def _allowed_methods(request: Request) -> set[str]:
    """Methods the OpenAPI schema documents for the request's path."""
    path = request.url.path
    paths = request.app.openapi()["paths"]
    if path in paths:  # a literal path is its own operation (/api/jobs/limits)
        return {m.upper() for m in paths[path]}
    methods: set[str] = set()
    for template, item in paths.items():
        pattern = re.sub(r"\\\{[^/]+?\\\}", "[^/]+", re.escape(template))
        if re.fullmatch(pattern, path):
            methods |= {m.upper() for m in item}
    return methods


async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unexpected error in %s %s", request.method, request.url.path)
    text = "internal server error: an unexpected failure, please report it"
    return JSONResponse(error_body(text, f"{type(exc).__name__}"), status_code=500)


async def _client_gone(request: Request, exc: Exception) -> Response:
    # Nobody reads this: the client closed the connection (the computation was stopped).
    return Response(status_code=499)


def install_error_handlers(app: FastAPI) -> None:
    from server.compute.workers import ClientGoneError

    app.add_exception_handler(ClientGoneError, _client_gone)
    # Starlette types every handler as taking Exception; each of these gets its own class.
    app.add_exception_handler(RequestValidationError, _validation_error)  # type: ignore[arg-type]
    app.add_exception_handler(InputError, _input_error)  # type: ignore[arg-type]
    app.add_exception_handler(HTTPException, _http_error)  # type: ignore[arg-type]
    app.add_exception_handler(Exception, _unexpected)


_TEXT = {401: "Authentication required", 404: "Unknown id", 408: "Request body too slow",
         409: "The 3D view is not running", 413: "Request body too large", 422: "Invalid input",
         429: "Too many active jobs", 503: "Server busy"}


def error_responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """``responses=`` entries documenting the error bodies in the OpenAPI schema."""
    return {code: {"model": ErrorResponse, "description": _TEXT.get(code, "Error")}
            for code in codes}


def json_error_responses(*codes: int) -> dict[int | str, dict[str, Any]]:
    """The same, spelled out as JSON for a route whose success is not JSON."""
    schema = {"$ref": "#/components/schemas/ErrorResponse"}
    return {code: {"description": _TEXT.get(code, "Error"),
                   "content": {"application/json": {"schema": schema}}} for code in codes}


class BodyLimit:
    """Reject request bodies over ``max_body_bytes`` with a JSON 413.

    A ``Content-Length`` over the limit is answered before the body is read; a streamed
    body is counted as it arrives and stopped with an ``HTTPException`` once it passes
    the limit, which the handler above turns into the same JSON. (FastAPI's own
    ``max_body_size`` answers the first case in plain text, outside the error handlers.)
    """

    def __init__(self, app: Any, max_body_bytes: int, timeout: float = 30.0):
        self.app, self.limit, self.timeout = app, max_body_bytes, timeout

    def _too_large(self, size: int | None = None) -> str:
        has = f"has {size} bytes," if size is not None else "has"
        return f"Content Too Large: the request body {has} more than the limit of {self.limit}"

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        for name, value in scope.get("headers", ()):
            if name == b"content-length" and value.isdigit() and int(value) > self.limit:
                text = self._too_large(int(value))
                await JSONResponse(error_body(text, text), status_code=413)(scope, receive, send)
                return
        seen, deadline, complete = 0, None, False

        async def counted() -> dict[str, Any]:
            nonlocal seen, deadline, complete
            if complete:  # the body is in: what is left to receive is the disconnect
                return await receive()
            loop = asyncio.get_running_loop()
            deadline = loop.time() + self.timeout if deadline is None else deadline
            try:
                async with asyncio.timeout_at(deadline):
                    message = await receive()
            except TimeoutError:
                raise HTTPException(408, f"Request Timeout: the body did not arrive within "
                                         f"{self.timeout:g} s") from None
            complete = message["type"] != "http.request" or not message.get("more_body")
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    raise HTTPException(413, self._too_large())
            return message

        if not _json_body(scope):
            await self.app(scope, counted, send)
            return
        # A JSON body is read whole first (it is bounded), so that a body of 90 000 unknown
        # keys is refused before validation makes 90 000 errors on the event loop.
        chunks: list[bytes] = []
        try:
            while True:
                message = await counted()
                if message["type"] != "http.request":
                    return  # the client went away mid-body: nobody to answer
                chunks.append(message.get("body", b""))
                if not message.get("more_body"):
                    break
        except HTTPException as exc:
            text = str(exc.detail)
            await JSONResponse(error_body(text, text), status_code=exc.status_code,
                               headers={"connection": "close"})(scope, receive, send)
            return
        body = b"".join(chunks)
        crowded = _crowded_object(body)
        if crowded is not None:
            item = {"loc": ["body"], "msg": crowded, "type": "too_many_members"}
            await JSONResponse(error_body(f"body: {crowded}", [item]),
                               status_code=422)(scope, receive, send)
            return
        replayed = False

        async def replay() -> dict[str, Any]:
            nonlocal replayed
            if replayed:
                return await receive()
            replayed = True
            return {"type": "http.request", "body": body, "more_body": False}

        await self.app(scope, replay, send)


#: Most members of one JSON object in a request body: every schema has a few dozen fields.
MAX_MEMBERS = 1000


def _json_body(scope: dict[str, Any]) -> bool:
    if scope.get("method") not in ("POST", "PUT", "PATCH"):
        return False
    for name, value in scope.get("headers", ()):
        if name == b"content-type":
            return b"json" in value.lower()
    return False


def _crowded_object(body: bytes) -> str | None:
    """Why the body's JSON is refused before validation (an object with more than
    :data:`MAX_MEMBERS` members), or None (also for text that is not JSON: validation
    reports that)."""
    most = 0

    def count(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
        nonlocal most
        most = max(most, len(pairs))
        return dict(pairs)

    try:
        json.loads(body, object_pairs_hook=count)
    except (ValueError, RecursionError):
        return None
    if most > MAX_MEMBERS:
        return (f"an object in the body has {most} members, more than the {MAX_MEMBERS} "
                "any request takes (unknown fields are errors)")
    return None
