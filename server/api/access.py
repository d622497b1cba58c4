"""Who may ask, and who is asking: the ASGI middleware in front of every route.

- **Host allow-list.** A request whose ``Host`` names a host outside
  ``Settings.allowed_hosts`` (the local names by default) gets 400: a page on another site
  that rebinds its DNS name to 127.0.0.1 still sends its own name, so it cannot drive the
  API.
- **Token.** With ``Settings.auth_token`` set, every request but the health check must
  carry it: ``Authorization: Bearer <token>`` (scripts), or the ``gait_token`` cookie a
  browser receives from opening ``/?token=<token>`` once. Compared in constant time.
- **Owner.** Every client has an identity its jobs, results and libraries belong to: the
  ``X-Client-Id`` header (a script picks a random string of 8–128 letters, digits, ``-``
  or ``_`` and keeps it secret), else the ``gait_client`` cookie the server sets on the
  first response (HttpOnly, SameSite=Strict). Only a hash of it is stored. The current
  request's owner is :func:`current_owner`.
- **The 3D view's websocket** (viser, its own port) accepts a page only from an allowed
  host (its ``Origin``): :func:`websocket_origins_checked`. Its page and websocket do not
  check the token (viser offers no hook): publish that port only where the API's token
  is not needed, or keep the view off (``--no-viz``).
- **Framing.** A request with both ``Content-Length`` and ``Transfer-Encoding`` is
  ambiguous (request smuggling): 400 and the connection is closed.
"""

from __future__ import annotations

import asyncio
import contextlib
import contextvars
import hashlib
import hmac
import re
import secrets
from collections.abc import Iterator
from http.cookies import SimpleCookie
from typing import Any
from urllib.parse import parse_qs

from fastapi.responses import JSONResponse

from server.api.errors import error_body
from server.settings import Settings

OWNER_COOKIE = "gait_client"
TOKEN_COOKIE = "gait_token"
CLIENT_HEADER = "x-client-id"
_CLIENT_ID = re.compile(r"[A-Za-z0-9_-]{8,128}")
#: Paths open without the token: the container's health check.
OPEN_PATHS = ("/api/health",)

_owner: contextvars.ContextVar[str | None] = contextvars.ContextVar("owner", default=None)
_receive: contextvars.ContextVar[Any] = contextvars.ContextVar("receive", default=None)


async def disconnected() -> None:
    """Return when the client of the current request disconnects (never outside a
    request). Call it only once the request's body has been read."""
    receive = _receive.get()
    if receive is None:
        await asyncio.Event().wait()
    while (await receive())["type"] != "http.disconnect":
        pass


def current_owner() -> str | None:
    """The owner of the request being handled (a hash of its client id), or None outside
    a request."""
    return _owner.get()


def owner_of(client_id: str) -> str:
    return hashlib.sha256(client_id.encode()).hexdigest()[:32]


def _headers(scope: dict[str, Any]) -> dict[bytes, list[bytes]]:
    out: dict[bytes, list[bytes]] = {}
    for name, value in scope.get("headers", ()):
        out.setdefault(name.lower(), []).append(value)
    return out


def _cookies(headers: dict[bytes, list[bytes]]) -> dict[str, str]:
    jar: SimpleCookie = SimpleCookie()
    for raw in headers.get(b"cookie", []):
        try:
            jar.load(raw.decode("latin-1"))
        except Exception:  # a malformed cookie header is ignored, not an error
            continue
    return {k: m.value for k, m in jar.items()}


def origin_patterns(settings: Settings) -> list[re.Pattern[str] | None] | None:
    """Acceptable ``Origin`` values of the 3D view's websocket: a page on an allowed host
    (any port: the view may move to the next free one), or none at all (a client that
    is not a browser); None (no check) when every host is allowed."""
    if "*" in settings.allowed_hosts:
        return None
    names = "|".join(re.escape(f"[{h}]" if ":" in h else h) for h in settings.allowed_hosts)
    return [re.compile(rf"https?://({names})(:\d+)?"), None]


@contextlib.contextmanager
def websocket_origins_checked(origins: list[re.Pattern[str] | None] | None) -> Iterator[None]:
    """While the block runs, websocket servers started with ``websockets.asyncio.server
    .serve`` without ``origins=`` get ``origins``: viser 1.1.1 offers no hook of its own
    to check the ``Origin`` of its websocket, and starts its server this way (in its
    thread, before ``ViserServer()`` returns). Other servers in the process start no
    websockets server meanwhile (uvicorn serves HTTP only here)."""
    import websockets.asyncio.server as ws_server

    original = ws_server.serve
    if origins is None:
        yield
        return

    def serve(*args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("origins", origins)
        return original(*args, **kwargs)

    # websockets' serve is a class; replacing it for the block is the point here.
    ws_server.serve = serve  # type: ignore[assignment, misc]
    try:
        yield
    finally:
        ws_server.serve = original  # type: ignore[misc]  # put back, as above


def _only_disconnects(exc: BaseException) -> bool:
    import anyio
    from starlette.requests import ClientDisconnect

    if isinstance(exc, BaseExceptionGroup):
        return all(_only_disconnects(e) for e in exc.exceptions)
    return isinstance(exc, (anyio.BrokenResourceError, anyio.ClosedResourceError,
                            ClientDisconnect, ConnectionError))


def host_name(value: str) -> str:
    """``Host`` header → host name: no port, no IPv6 brackets, lower case."""
    value = value.strip().lower()
    if value.startswith("["):
        return value[1:value.find("]")] if "]" in value else value
    return value.rsplit(":", 1)[0] if value.count(":") == 1 else value


def _reject(status: int, text: str, close: bool = False) -> JSONResponse:
    headers = {"connection": "close"} if close else None
    if status == 401:
        headers = {**(headers or {}), "www-authenticate": "Bearer"}
    return JSONResponse(error_body(text, text), status_code=status, headers=headers)


class Access:
    """The checks above, then the app with :func:`current_owner` set."""

    def __init__(self, app: Any, settings: Settings):
        self.app, self.settings = app, settings
        self.any_host = "*" in settings.allowed_hosts

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = _headers(scope)
        problem = self._problem(scope, headers)
        if problem is not None:
            if scope["type"] == "http":
                await problem(scope, receive, send)
            else:
                await send({"type": "websocket.close", "code": 1008})
            return
        cookies = _cookies(headers)
        client = headers.get(CLIENT_HEADER.encode(), [b""])[0].decode("latin-1")
        new_cookie = None
        if not _CLIENT_ID.fullmatch(client):
            client = cookies.get(OWNER_COOKIE, "")
            if not _CLIENT_ID.fullmatch(client):
                client = new_cookie = secrets.token_hex(16)
        set_token = self._token_from_query(scope)
        token = _owner.set(owner_of(client))
        receive_token = _receive.set(receive)

        async def send_with_cookies(message: dict[str, Any]) -> None:
            if message["type"] == "http.response.start":
                extra = []
                if new_cookie is not None:
                    extra.append(f"{OWNER_COOKIE}={new_cookie}; Path=/; HttpOnly; "
                                 "SameSite=Strict; Max-Age=31536000")
                if set_token:
                    extra.append(f"{TOKEN_COOKIE}={self.settings.auth_token}; Path=/; "
                                 "HttpOnly; SameSite=Strict")
                if extra:
                    message = {**message, "headers": [*message.get("headers", []),
                                                      *((b"set-cookie", c.encode())
                                                        for c in extra)]}
            await send(message)

        try:
            await self.app(scope, receive, send_with_cookies)
        except BaseExceptionGroup as group:
            # A streamed response (server-sent events) whose client went away: its producer
            # task meets the closed stream. The route has logged the disconnect (one line).
            if not _only_disconnects(group):
                raise
        finally:
            _owner.reset(token)
            _receive.reset(receive_token)

    def _problem(self, scope: dict[str, Any], headers: dict[bytes, list[bytes]]
                 ) -> JSONResponse | None:
        if b"transfer-encoding" in headers and b"content-length" in headers:
            return _reject(400, "a request may not carry both Content-Length and "
                                "Transfer-Encoding", close=True)
        host = headers.get(b"host", [b""])[0].decode("latin-1")
        if not self.any_host and host_name(host) not in self.settings.allowed_hosts:
            return _reject(400, f"host {host!r} is not served here (allowed: "
                                f"{', '.join(self.settings.allowed_hosts)}; "
                                "see --allowed-host)")
        if (self.settings.auth_token and scope.get("path") not in OPEN_PATHS
                and not self._authorised(scope, headers)):
            return _reject(401, "authentication required: send 'Authorization: Bearer "
                                    "<token>', or open /?token=<token> once in the browser")
        return None

    def _authorised(self, scope: dict[str, Any], headers: dict[bytes, list[bytes]]) -> bool:
        expected = str(self.settings.auth_token).encode()
        for value in headers.get(b"authorization", []):
            scheme, _, given = value.partition(b" ")
            if scheme.lower() == b"bearer" and hmac.compare_digest(given.strip(), expected):
                return True
        cookie = _cookies(headers).get(TOKEN_COOKIE, "")
        return (hmac.compare_digest(cookie.encode(), expected)
                or self._token_from_query(scope))

    def _token_from_query(self, scope: dict[str, Any]) -> bool:
        if not self.settings.auth_token or scope["type"] != "http":
            return False
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        given = query.get("token", [""])[0].encode()
        return bool(given) and hmac.compare_digest(given, self.settings.auth_token.encode())
