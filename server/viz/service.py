"""The live 3D view as a service the HTTP app starts, stops and sends walks to.

viser runs its own web server (HTTP page + websocket) on its own port and thread; it is
not mounted into the FastAPI app. The app creates one :class:`VizService`, calls
:meth:`VizService.start` in its lifespan start-up and :meth:`VizService.stop` at shutdown,
and includes :func:`server.viz.routes.make_router`.

Every browser that connects gets a :class:`~server.viz.playback.ClientView` of its own
(scene, controls, playback thread), so two users never fight over one view; it is
released when the browser disconnects. :meth:`VizService.show` sends a walk to one
client, to one *session*, or to every browser that opened the viewer directly.

A session is one page of the explorer: the page makes up an id, opens the viewer at
:meth:`VizService.session_url` (its websocket connects to ``/session/<id>``) and names the
id when it shows a walk or hides its view, so each page sees its own walks only and a
fresh page starts empty. A session's last walk is kept (for :data:`MAX_SESSIONS`
sessions) so a viewer that reconnects shows it again.
"""

from __future__ import annotations

import asyncio
import re
import threading
from collections import OrderedDict
from typing import Any, Protocol

import numpy as np
import viser

from gaitcore.hybrid.simulate import Simulation
from gaitcore.model.compass import CompassGait
from gaitcore.model.walker import Walker
from gaitcore.terrain.profiles import Terrain
from server.viz.export import EXPORT_FPS, Exporter
from server.viz.playback import MAX_FPS, ClientView
from server.viz.track import Track, walk_from

#: A session id: what the page makes up (letters, digits, ``-`` and ``_``).
SESSION_PATTERN = r"^[A-Za-z0-9_-]{8,64}$"
#: Sessions whose last walk is kept for a reconnecting viewer (oldest dropped first).
MAX_SESSIONS = 256
_SESSION_PATH = re.compile(r"^/session/([A-Za-z0-9_-]{8,64})/?$")


def session_of(client: viser.ClientHandle, server: viser.ViserServer) -> str | None:
    """The session a client's websocket named (``/session/<id>``), None for a direct one."""
    # viser 1.1.1 keeps each connection (with the handshake's path) by client id.
    connection = server._websock_server._live_connections.get(client.client_id)
    path = getattr(getattr(connection, "request", None), "path", "") or ""
    m = _SESSION_PATH.match(path.partition("?")[0])
    return m.group(1) if m else None


class VizSource(Protocol):
    """What a stored result must hold to be shown (see :mod:`server.viz.routes`)."""

    simulation: Simulation
    terrain: Terrain
    model: CompassGait | Walker


class VizService:
    """Owns the viser server, the per-client views and the exporter.

    Args:
        host, port: where viser listens (its own port, not the API's). If the port is
            taken viser moves to the next free one; :attr:`port` reports the bound port.
        fps: frame rate of live playback, at most 60.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, *, fps: float = MAX_FPS):
        if not 0.0 < fps <= MAX_FPS:
            raise ValueError(f"fps must lie in (0, {MAX_FPS:g}], got {fps!r}")
        self.host, self.requested_port, self.fps = host, port, fps
        self._server: viser.ViserServer | None = None
        self._views: dict[int, ClientView] = {}
        self._session: dict[int, str | None] = {}
        self._tracks: OrderedDict[str, Track] = OrderedDict()
        self._hidden: set[str] = set()
        self._current: Track | None = None
        self._lock = threading.RLock()
        self._exporter = Exporter()

    # -- lifecycle -----------------------------------------------------------------------
    def start(self) -> None:
        """Start the viser server (idempotent)."""
        with self._lock:
            if self._server is not None:
                return
            server = viser.ViserServer(host=self.host, port=self.requested_port,
                                       label="Gait explorer", verbose=False)
            # A side-on first view (refined per walk once it plays), not viser's oblique one.
            server.initial_camera.up = (0.0, 1.0, 0.0)
            server.initial_camera.look_at = (0.0, 0.6, 0.0)
            server.initial_camera.position = (0.0, 0.85, 3.2)
            server.on_client_connect(self._connect)
            server.on_client_disconnect(self._disconnect)
            self._server = server

    def stop(self) -> None:
        """Stop every playback thread and the servers (idempotent)."""
        with self._lock:
            server, self._server = self._server, None
            views, self._views = list(self._views.values()), {}
        for view in views:
            view.close()
        if server is not None:
            server.stop()
        self._exporter.stop()

    @property
    def running(self) -> bool:
        return self._server is not None

    @property
    def port(self) -> int | None:
        """The port viser is bound to, None when stopped."""
        server = self._server
        return None if server is None else server.get_port()

    @property
    def url(self) -> str | None:
        """Address of the viewer page, None when stopped."""
        port = self.port
        if port is None:
            return None
        host = "localhost" if self.host in ("0.0.0.0", "::") else self.host
        return f"http://{host}:{port}"

    def session_url(self, session: str) -> str | None:
        """Address of the viewer page for one session, None when stopped."""
        url = self.url
        if url is None:
            return None
        return f"{url}/?websocket={url.replace('http', 'ws', 1)}/session/{session}"

    def sessions(self) -> dict[str, list[int]]:
        """The connected clients of each session."""
        with self._lock:
            out: dict[str, list[int]] = {}
            for cid, session in sorted(self._session.items()):
                if session is not None:
                    out.setdefault(session, []).append(cid)
            return out

    def client_ids(self) -> list[int]:
        with self._lock:
            return sorted(self._views)

    def view(self, client_id: int) -> ClientView:
        """The view of one connected client (KeyError if not connected)."""
        with self._lock:
            return self._views[client_id]

    # -- showing -------------------------------------------------------------------------
    def show(self, result: Any, client_id: int | None = None, *, session: str | None = None,
             terrain: Terrain | None = None, model: CompassGait | Walker | None = None,
             footholds: np.ndarray | None = None, title: str | None = None) -> list[int]:
        """Show a walk to one client, to one ``session`` (its viewers now and later), or
        to every viewer opened directly (neither given; also to later ones).

        ``result`` is a ``Simulation`` (or anything with its sample arrays) with
        ``terrain`` and ``model`` given, or a :class:`VizSource` carrying them. Returns the
        ids of the clients it was sent to (none yet, for a session whose viewer has not
        connected). Raises KeyError for an unknown ``client_id``, RuntimeError when the
        service is not running and ValueError for a bad walk or session id.
        """
        if session is not None and not re.match(SESSION_PATTERN, session):
            raise ValueError(f"session must match {SESSION_PATTERN}, got {session!r}")
        track = Track(walk_from(result, terrain, model, footholds, title))
        with self._lock:
            if self._server is None:
                raise RuntimeError("the 3D view is not running: call VizService.start()")
            if client_id is not None:
                targets = [self._views[client_id]]
            elif session is not None:
                self._remember(session, track)
                targets = [v for c, v in self._views.items() if self._session[c] == session]
            else:
                self._current = track
                targets = [v for c, v in self._views.items() if self._session[c] is None]
        for view in targets:
            view.show(track)
        return [v.client.client_id for v in targets]

    def set_visible(self, session: str, visible: bool) -> list[int]:
        """Pause a session's playback while its page is hidden or its view off-screen
        (no frames are sent), and resume it when it is seen again. Returns the clients."""
        if not re.match(SESSION_PATTERN, session):
            raise ValueError(f"session must match {SESSION_PATTERN}, got {session!r}")
        with self._lock:
            (self._hidden.discard if visible else self._hidden.add)(session)
            targets = [v for c, v in self._views.items() if self._session[c] == session]
        for view in targets:
            view.hold(not visible)
        return [v.client.client_id for v in targets]

    def _remember(self, session: str, track: Track) -> None:
        self._tracks[session] = track
        self._tracks.move_to_end(session)
        while len(self._tracks) > MAX_SESSIONS:
            dropped, _ = self._tracks.popitem(last=False)
            self._hidden.discard(dropped)

    # -- exports -------------------------------------------------------------------------
    def export_viser(self, result: Any, *, terrain: Terrain | None = None,
                     model: CompassGait | Walker | None = None, footholds: np.ndarray | None = None,
                     title: str | None = None, fps: float = EXPORT_FPS) -> bytes:
        """A ``.viser`` recording of the walk (works whether or not the view is running)."""
        track = Track(walk_from(result, terrain, model, footholds, title))
        return self._exporter.viser_bytes(track, fps)

    def export_html(self, result: Any, *, terrain: Terrain | None = None,
                    model: CompassGait | Walker | None = None, footholds: np.ndarray | None = None,
                    title: str | None = None, fps: float = EXPORT_FPS) -> bytes:
        """A standalone HTML page that plays the walk offline."""
        track = Track(walk_from(result, terrain, model, footholds, title))
        return self._exporter.html_bytes(track, fps)

    # -- clients -------------------------------------------------------------------------
    def _connect(self, client: viser.ClientHandle) -> None:
        view = ClientView(client, self.fps)
        with self._lock:
            if self._server is None:
                view.close()
                return
            session = session_of(client, self._server)
            self._views[client.client_id] = view
            self._session[client.client_id] = session
            current = self._current if session is None else self._tracks.get(session)
            hidden = session in self._hidden
        if hidden:
            view.hold(True)
        if current is not None:
            view.show(current)

    async def _disconnect(self, client: viser.ClientHandle) -> None:
        # Async, so it runs on viser's event loop right after the socket closed: the
        # playback thread stops before it can queue frames for a dead connection.
        with self._lock:
            view = self._views.pop(client.client_id, None)
            self._session.pop(client.client_id, None)
        if view is not None:
            view.request_stop()
            await asyncio.to_thread(view.close)
