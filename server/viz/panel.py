"""One client's GUI for a shown walk: playback controls, readouts and two live plots.

The panel only builds widgets and displays state; :mod:`server.viz.playback` owns the
playback clock and wires the callbacks. Plots are viser's uPlot charts: θ̇ against θ
(the phase portrait, θ = q1 the stance angle, the last few steps overlaid) and the total
energy against time, both growing as the walk plays.
"""

from __future__ import annotations

from collections.abc import Callable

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


class Panel:
    """Widgets in ``gui`` for ``track``; call :meth:`update` to show a state."""

    def __init__(self, gui: viser.GuiApi, track: Track, *, on_play: Callable[[], None],
                 on_seek: Callable[[float], None], on_follow: Callable[[], None]):
        w = track.walk
        self.track = track
        self.folders: list[viser.GuiFolderHandle] = []
        with self._folder(gui, "Walk"):
            result = f"`{w.status}` — {w.message}" if w.status else ""
            gui.add_markdown(f"**{w.title}**, {track.steps} impacts, "
                             f"{track.duration:.2f} s  \n{result}")
            self.play = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
            self.time = gui.add_slider("Time [s]", min=track.t0,
                                       max=max(track.t1, track.t0 + 0.01), step=0.01,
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
            (th_lo, th_hi), (dth_lo, dth_hi) = track.phase_limits()
            self.phase = gui.add_uplot(
                track.phase_series(track.t0), _phase_series(),
                title="Phase portrait: θ̇ against θ",
                scales={"x": up.Scale(time=False, range=(th_lo, th_hi)),
                        "y": up.Scale(range=(dth_lo, dth_hi))},
                axes=(up.Axis(label="θ = q1 [rad]"), up.Axis(label="θ̇ [rad/s]")),
                legend=up.Legend(show=False), aspect=1.4)
            e_lo, e_hi = track.energy_limits()
            self.energy_plot = gui.add_uplot(
                track.energy_series(track.t0),
                (up.Series(label="t [s]"),
                 up.Series(label="energy [J]", stroke="rgb(140,60,190)", width=2.0)),
                title="Energy against time",
                scales={"x": up.Scale(time=False, range=(track.t0, max(track.t1,
                                                                         track.t0 + 0.01))),
                        "y": up.Scale(range=(e_lo, e_hi))},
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

    def _folder(self, gui: viser.GuiApi, label: str) -> viser.GuiFolderHandle:
        folder = gui.add_folder(label)
        self.folders.append(folder)
        return folder

    def update(self, state: State, playing: bool, plots: bool) -> None:
        """Show ``state`` in the readouts (and the plots when ``plots``)."""
        self.play.label = "Pause" if playing else "Play"
        self.play.icon = viser.Icon.PLAYER_PAUSE if playing else viser.Icon.PLAYER_PLAY
        # viser declares the value setter apart from its getter: mypy sees it read-only.
        self.time.value = round(state.t, 2)  # type: ignore[misc]
        self.t.value = round(state.t, 3)  # type: ignore[misc]
        self.step.value = int(state.step)  # type: ignore[misc]
        self.dtheta.value = round(float(state.dq[0]), 4)  # type: ignore[misc]
        self.energy.value = round(state.energy, 4)  # type: ignore[misc]
        if plots:
            self.phase.data = self.track.phase_series(state.t)
            self.energy_plot.data = self.track.energy_series(state.t)

    @property
    def speed_value(self) -> float:
        return speed_factor(self.speed.value)

    def remove(self) -> None:
        for folder in self.folders:
            folder.remove()


__all__ = ["SPEEDS", "Panel", "speed_factor"]
