"""Per-client playback: each browser has its own scene, controls, clock and thread.

A :class:`ClientView` lives as long as its websocket connection. Its thread renders at
most ``fps`` frames a second while the walk plays (or once after a scrub) and sleeps on
an event otherwise, so a paused view costs nothing. A frame is one ``client.atomic()``
batch: three node poses, any impact or trail chunk newly passed, and the follow camera.
The camera is re-aimed at :data:`CAMERA_PERIOD`, readouts refreshed at :data:`GUI_PERIOD`,
plots at :data:`PLOT_PERIOD`.
"""

from __future__ import annotations

import threading
import time
import warnings

import numpy as np
import viser

from server.viz.panel import Panel
from server.viz.poses import camera_offset, camera_target
from server.viz.scene import WalkScene, build_scene
from server.viz.track import State, Track

# viser marks a connection's buffer closed a moment before it runs the disconnect
# callbacks; a frame already being queued in that window draws a one-off "Queued a … on a
# closed connection" warning. Those messages are dropped, which is what we want, and the
# window cannot be closed from outside viser, so the diagnostic is silenced for viser only.
warnings.filterwarnings("ignore", message=r"Queued a \w+ on a closed connection",
                        category=UserWarning, module=r"viser\.")

#: Readouts at 10 Hz and plots at 4 Hz: each update re-renders the viewer's GUI.
GUI_PERIOD = 1.0 / 10.0
#: The follow camera is re-aimed at 30 Hz: it is the costliest part of a frame (viser
#: recomputes the camera orientation), and half-rate aiming does not visibly judder.
CAMERA_PERIOD = 1.0 / 30.0
PLOT_PERIOD = 1.0 / 4.0
MAX_FPS = 60.0
#: A viewer narrower than this [px] (a phone's) shows its controls as viser's bottom
#: sheet: there the panel's folders start closed (one tap opens one) and the camera
#: raises the walker by :data:`NARROW_DROP` leg lengths, so the sheet does not cover it.
NARROW_VIEWER = 576
NARROW_DROP = 0.5
#: What a viewer with no walk yet says.
EMPTY_HINT = ("**Nothing to show yet.** Run a simulation in the Simulate tab, or execute a "
              "plan in the Plan tab, and the walk plays here.")


class ClientView:
    """One client's view of the walk last shown to it."""

    def __init__(self, client: viser.ClientHandle, fps: float = MAX_FPS):
        if not 0.0 < fps <= MAX_FPS:
            raise ValueError(f"fps must lie in (0, {MAX_FPS:g}], got {fps!r}")
        self.client = client
        self.period = 1.0 / fps
        self.frames = 0
        self._lock = threading.RLock()
        self._wake = threading.Event()
        self._stop = threading.Event()
        self._scene: WalkScene | None = None
        self._panel: Panel | None = None
        self._t = 0.0
        self._playing = False
        self._dirty = False
        self._last_gui = self._last_plot = self._last_camera = -np.inf
        self._offset: np.ndarray | None = None
        self._held = False
        self._hint = client.gui.add_markdown(EMPTY_HINT)
        # The width is known: a client connects with its first camera report.
        self.narrow = 0 < client.camera.image_width < NARROW_VIEWER
        self._thread = threading.Thread(target=self._run, daemon=True,
                                        name=f"viz-playback-{client.client_id}")
        self._thread.start()

    # -- control -------------------------------------------------------------------------
    def show(self, track: Track) -> None:
        """Replace whatever this client shows by ``track``, playing from its start."""
        with self._lock:
            if self._stop.is_set():
                return
            if self._scene is not None:
                self._scene.remove()
            with self.client.atomic():
                self._scene = build_scene(self.client.scene, track)
            if self._panel is None:  # built once, then loaded with each walk (panel.py)
                self._panel = Panel(self.client.gui, track, on_play=self.toggle,
                                    on_seek=self.seek, on_follow=self.adopt_camera,
                                    folded=self.narrow)
                self._hint.visible = False
            else:
                self._panel.load(track)
            self._t, self._playing, self._dirty = track.t0, True, True
            self._aim_camera(track.state(track.t0), reset=True)
        self._wake.set()

    def hold(self, held: bool) -> None:
        """While held (the page is hidden or the view off-screen) no frame is sent and the
        clock stands still; released, playback goes on from where it stood."""
        with self._lock:
            self._held = held
            self._dirty = self._dirty or not held
        self._wake.set()

    @property
    def held(self) -> bool:
        return self._held

    def toggle(self) -> None:
        """Pause, or play (from the start if playback had reached the end)."""
        with self._lock:
            if self._scene is None:
                return
            track = self._scene.track
            if not self._playing and self._t >= track.t1:
                self._t = track.t0
            self._playing = not self._playing
            self._dirty = True
        self._wake.set()

    def seek(self, t: float) -> None:
        """Jump to time ``t`` and pause there (like dragging a video's scrub bar)."""
        with self._lock:
            if self._scene is None:
                return
            self._t = self._scene.track.clamp(t)
            self._playing, self._dirty = False, True
        self._wake.set()

    @property
    def playing(self) -> bool:
        return self._playing

    @property
    def time(self) -> float:
        return self._t

    @property
    def track(self) -> Track | None:
        return None if self._scene is None else self._scene.track

    def request_stop(self) -> None:
        """Ask the playback thread to stop after the current frame (never blocks)."""
        self._stop.set()
        self._wake.set()

    def close(self) -> None:
        """Stop the playback thread; the client's scene and GUI go with its connection."""
        self.request_stop()
        if threading.current_thread() is not self._thread:
            self._thread.join(timeout=5.0)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    # -- frames --------------------------------------------------------------------------
    def tick(self, dt: float) -> State | None:
        """Advance the clock by ``dt`` wall seconds and send one frame."""
        with self._lock:
            if (self._scene is None or self._panel is None or self._stop.is_set()
                    or self._disconnected()):
                return None
            track, panel = self._scene.track, self._panel
            if self._playing:
                self._t += dt * panel.speed_value
                if self._t >= track.t1:
                    if panel.loop.value and track.duration > 0.0:
                        self._t = track.t0 + (self._t - track.t1) % track.duration
                    else:
                        self._t, self._playing = track.t1, False
            state = track.state(self._t)
            now = time.perf_counter()
            with self.client.atomic():
                self._scene.apply(state)
                if panel.follow.value and (self._dirty
                                           or now - self._last_camera >= CAMERA_PERIOD):
                    self._aim_camera(state)
                    self._last_camera = now
            if self._dirty or now - self._last_gui >= GUI_PERIOD:
                plots = self._dirty or now - self._last_plot >= PLOT_PERIOD
                panel.update(state, self._playing, plots)
                self._last_gui = now
                self._last_plot = now if plots else self._last_plot
            self._dirty = False
            self.frames += 1
            return state

    def _disconnected(self) -> bool:
        # The socket closes (and its buffer is marked done) a moment before viser runs the
        # disconnect callbacks; checking here keeps frames from being queued in between.
        return self.client._websock_connection.get_message_buffer().done

    def _aim_camera(self, state: State, reset: bool = False) -> None:
        """Side-on camera on the walker: ``target + offset``, looking at the target.

        While following, the camera is placed every frame (a browser's own camera reports
        lag behind and would fight a relative update); the offset is the default side view
        until the user turns following off, orbits or zooms, and turns it back on.
        """
        track = self._scene.track if self._scene is not None else None
        cam = self.client.camera
        if track is None or cam.update_timestamp == 0.0:  # no camera report yet
            return
        l = track.leg_length
        if reset or self._offset is None:
            self._offset = camera_offset(l)
        target = camera_target(state.transforms["hip"].position[:2], l,
                               NARROW_DROP if self.narrow else 0.0)
        cam.up_direction = (0.0, 1.0, 0.0)
        cam.position = target + self._offset
        cam.look_at = target

    def adopt_camera(self) -> None:
        """Keep following with the user's present view direction and distance."""
        with self._lock:
            cam = self.client.camera
            if cam.update_timestamp != 0.0:
                offset = np.asarray(cam.position) - np.asarray(cam.look_at)
                if np.linalg.norm(offset) > 1e-6:
                    self._offset = offset
            self._dirty = True
        self._wake.set()

    def _run(self) -> None:
        last = deadline = time.perf_counter()
        while not self._stop.is_set():
            with self._lock:
                busy = (self._scene is not None and not self._held
                        and (self._playing or self._dirty))
            if not busy:
                self._wake.wait(timeout=1.0)
                self._wake.clear()
                last = deadline = time.perf_counter()
                continue
            start = time.perf_counter()
            self.tick(start - last)
            last = start
            # Absolute deadlines, so oversleeping does not lower the frame rate; after a
            # stall, start afresh rather than rushing to catch up.
            deadline = max(deadline + self.period, time.perf_counter())
            self._stop.wait(deadline - time.perf_counter())
