"""Offline exports of a walk: a ``.viser`` recording and a standalone HTML page.

Both come from viser's own scene serializer (``ViserServer.get_scene_serializer``): the
walk's scene is built in the *broadcast* scope of a private viser server that no browser
is told about, then stepped through time with ``insert_sleep`` between frames. The
``.viser`` bytes play in any viser 1.1.1 client (``?playbackPath=…``); the HTML page is
the client build shipped in the viser wheel (one self-contained file, no CDN) with the
recording embedded (``StateSerializer.as_html``), so it plays opened from disk.

A recording cannot move the viewer's camera, so the export keeps the camera still and
moves ``/world`` instead: the walker stays in view while terrain and trail slide past.
A recording holds scene messages only (viser does not record its GUI panel), so the live
view's readouts come along as a scene label above the walker: time, step, θ̇ and energy.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import TypeVar

import numpy as np
import viser
from viser.infra import StateSerializer

from server.viz.poses import camera_offset, camera_target
from server.viz.scene import build_scene
from server.viz.track import State, Track

T = TypeVar("T")

#: Default frame rate of recordings [frames per second of walk time].
EXPORT_FPS = 30.0


def frame_times(t0: float, t1: float, fps: float) -> np.ndarray:
    """``t0, t0 + 1/fps, …`` up to and including ``t1``."""
    if not 1.0 <= fps <= 120.0:
        raise ValueError(f"fps must lie in [1, 120], got {fps!r}")
    ts = t0 + np.arange(int(np.floor((t1 - t0) * fps)) + 1) / fps
    return ts if ts[-1] >= t1 else np.append(ts, t1)


def readout(state: State) -> str:
    """The live view's readouts of one state, as one line."""
    return (f"t = {state.t:.2f} s   step {int(state.step)}   "
            f"θ̇ = {float(state.dq[0]):.3f} rad/s   E = {state.energy:.2f} J")


class Exporter:
    """Records walks on a private viser server, one recording at a time."""

    def __init__(self) -> None:
        self._server: viser.ViserServer | None = None
        self._lock = threading.Lock()

    def _ensure(self) -> viser.ViserServer:
        if self._server is None:
            self._server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        return self._server

    def _record(self, track: Track, fps: float, finish: Callable[[StateSerializer], T]) -> T:
        """Record ``track`` and hand the serializer to ``finish`` before the scene is
        removed (a removal recorded at the end would blank the last frame)."""
        times = frame_times(track.t0, track.t1, fps)
        l = track.leg_length
        with self._lock:
            server = self._ensure()
            server.scene.reset()
            serializer = server.get_scene_serializer()
            server.initial_camera.up = (0.0, 1.0, 0.0)
            server.initial_camera.look_at = (0.0, 0.0, 0.0)
            server.initial_camera.position = tuple(camera_offset(l))
            scene = build_scene(server.scene, track)
            label = server.scene.add_label("/readout", readout(track.state(track.t0)),
                                           position=(0.0, 1.45 * l, 0.0))
            for k, t in enumerate(times):
                if k:
                    serializer.insert_sleep(float(t - times[k - 1]))
                state = track.state(float(t))
                with server.atomic():
                    scene.apply(state)
                    scene.root.position = -camera_target(
                        state.transforms["hip"].position[:2], l)
                    label.text = readout(state)
            try:
                return finish(serializer)
            finally:
                scene.remove()
                label.remove()

    def viser_bytes(self, track: Track, fps: float = EXPORT_FPS) -> bytes:
        """The walk as a ``.viser`` recording."""
        return self._record(track, fps, StateSerializer.serialize)

    def html_bytes(self, track: Track, fps: float = EXPORT_FPS, dark_mode: bool = False
                   ) -> bytes:
        """The walk as one HTML file that plays offline (UTF-8)."""
        return self._record(track, fps, lambda rec: rec.as_html(dark_mode=dark_mode)
                            ).encode("utf-8")

    def stop(self) -> None:
        with self._lock:
            if self._server is not None:
                self._server.stop()
                self._server = None
