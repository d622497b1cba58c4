"""One client's GUI for a shown walk: playback controls, readouts and two live plots.

The panel only builds widgets and displays state; :mod:`server.viz.playback` owns the
playback clock and wires the callbacks. A client's panel is built once and *loaded* with
each new walk (:meth:`Panel.load`), never removed and added again: viser 1.1.1's browser
client applies a batch's GUI updates after the batch's removals, and a slow
(software-rendered) viewer takes seconds of messages as one batch, so the old panel's
readouts sent before its removal landed after it, each a "Tried to update non-existent
component" console error. Plots are viser's uPlot charts: θ̇ against θ
(the phase portrait, θ = q1 the stance angle, the last few steps overlaid) and the total
energy against time, both growing as the walk plays.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import viser
import viser.uplot as up

from server.viz.track import PHASE_STEPS, State, Track

#: Playback speeds offered, as labels; :func:`speed_factor` reads them.
SPEEDS = ("0.1×", "0.25×", "0.5×", "1×", "2×", "4×")


def speed_factor(label: str) -> float:
    """``"0.25×"`` → 0.25."""
    return float(label.rstrip("×"))


def _phase_series() -> tuple[up.Series, ...]:
    old = [up.Series(label=f"step −{PHASE_STEPS - 1 - k}", stroke=f"rgba(31,84,200,"
                     f"{0.15 + 0.6 * k / (PHASE_STEPS - 1):.2f})", width=1.5)
           for k in range(PHASE_STEPS - 1)]
    return (up.Series(label="θ [rad]"), *old,
            up.Series(label="current step", stroke="rgb(245,133,24)", width=2.5))


def _set(handle: Any, value: object) -> None:
    """``handle.value = value``: viser 1.1.1 declares the setter apart from the getter,
    so type checkers take ``value`` for read-only."""
    handle.value = value


def _summary(track: Track) -> str:
    w = track.walk
    result = f"`{w.status}` — {w.message}" if w.status else ""
    return f"**{w.title}**, {track.steps} impacts, {track.duration:.2f} s  \n{result}"


def _t_end(track: Track) -> float:
    return max(track.t1, track.t0 + 0.01)


def _phase_scales(track: Track) -> dict[str, up.Scale]:
    (th_lo, th_hi), (dth_lo, dth_hi) = track.phase_limits()
    return {"x": up.Scale(time=False, range=(th_lo, th_hi)),
            "y": up.Scale(range=(dth_lo, dth_hi))}


def _energy_scales(track: Track) -> dict[str, up.Scale]:
    e_lo, e_hi = track.energy_limits()
    return {"x": up.Scale(time=False, range=(track.t0, _t_end(track))),
            "y": up.Scale(range=(e_lo, e_hi))}


class Panel:
    """Widgets in ``gui`` for ``track``; call :meth:`update` to show a state, :meth:`load`
    for the next walk. ``folded``: the folders start closed (a phone's viewer)."""

    def __init__(self, gui: viser.GuiApi, track: Track, *, on_play: Callable[[], None],
                 on_seek: Callable[[float], None], on_follow: Callable[[], None],
                 folded: bool = False):
        self.track = track
        self.folded = folded
        self.folders: list[viser.GuiFolderHandle] = []
        with self._folder(gui, "Walk"):
            self.summary = gui.add_markdown(_summary(track))
            self.play = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.time = gui.add_slider("Time [s]", min=track.t0, max=_t_end(track), step=0.01,
                                       initial_value=track.t0)
            self.speed = gui.add_dropdown("Speed", SPEEDS, initial_value="1×")
            self.loop = gui.add_checkbox("Loop", True)
            self.follow = gui.add_checkbox("Camera follows", True)
        with self._folder(gui, "State"):
            self.t = gui.add_number("t [s]", round(track.t0, 3), step=0.001, disabled=True)
            self.step = gui.add_number("Step", 0, step=1, disabled=True)
            self.dtheta = gui.add_number("θ̇ [rad/s]", 0.0, step=0.001, disabled=True)
            self.energy = gui.add_number("Energy [J]", 0.0, step=0.01, disabled=True)
        with self._folder(gui, "Plots"):
            self.phase = gui.add_uplot(
                track.phase_series(track.t0), _phase_series(),
                title="Phase portrait: θ̇ against θ", scales=_phase_scales(track),
                axes=(up.Axis(label="θ = q1 [rad]"), up.Axis(label="θ̇ [rad/s]")),
                legend=up.Legend(show=False), aspect=1.4)
            self.energy_plot = gui.add_uplot(
                track.energy_series(track.t0),
                (up.Series(label="t [s]"),
                 up.Series(label="energy [J]", stroke="rgb(140,60,190)", width=2.0)),
                title="Energy against time", scales=_energy_scales(track),
                axes=(up.Axis(label="t [s]"), up.Axis(label="E [J]")),
                legend=up.Legend(show=False), aspect=1.8)
        self.play.on_click(lambda _event: on_play())

        @self.follow.on_update
        def _(event: viser.GuiEvent) -> None:
            if self.follow.value:
                on_follow()

        @self.time.on_update
        def _(event: viser.GuiEvent) -> None:
            if event.client_id is not None:  # the user scrubbed; our own updates have None
                on_seek(float(self.time.value))

    def load(self, track: Track) -> None:
        """Show ``track`` in the same widgets (summary, time range, plot ranges), from its
        start; the speed, loop and follow choices stay as the user left them."""
        self.track = track
        self.summary.content = _summary(track)
        slider = self.time
        slider.min, slider.max = min(slider.min, track.t0), max(slider.max, _t_end(track))
        _set(slider, track.t0)
        slider.min, slider.max = track.t0, _t_end(track)
        self.phase.scales = _phase_scales(track)
        self.phase.data = track.phase_series(track.t0)
        self.energy_plot.scales = _energy_scales(track)
        self.energy_plot.data = track.energy_series(track.t0)

    def _folder(self, gui: viser.GuiApi, label: str) -> viser.GuiFolderHandle:
        folder = gui.add_folder(label, expand_by_default=not self.folded)
        self.folders.append(folder)
        return folder

    def update(self, state: State, playing: bool, plots: bool) -> None:
        """Show ``state`` in the readouts (and the plots when ``plots``)."""
        self.play.label = "Pause" if playing else "Play"
        self.play.icon = viser.Icon.PLAYER_PAUSE if playing else viser.Icon.PLAYER_PLAY
        _set(self.time, round(state.t, 2))
        _set(self.t, round(state.t, 3))
        _set(self.step, int(state.step))
        _set(self.dtheta, round(float(state.dq[0]), 4))
        _set(self.energy, round(state.energy, 4))
        if plots:
            self.phase.data = self.track.phase_series(state.t)
            self.energy_plot.data = self.track.energy_series(state.t)

    @property
    def speed_value(self) -> float:
        return speed_factor(self.speed.value)


__all__ = ["SPEEDS", "Panel", "speed_factor"]
