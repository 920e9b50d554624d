"""Timeline: play/pause, frame slider, step buttons, key-frame and anchor-frame marks.

Playback runs in a :class:`~fauna_nb.widgets.player.Player` at the video's
frame rate (not a Play widget's interval); while it plays the slider and the
labels follow at a few updates per second, and everything is brought in line
when it pauses.

With a frame canvas attached (:meth:`Timeline.attach_canvas`), the play
button is linked in the page to the canvas's front (``jslink``): the page
stops drawing at the pause click without waiting for the kernel, the player
counts the frames in flight from the front's acknowledgements, and at a
pause the project goes to the frame the page showed last, so the picture does
not jump.
"""

from __future__ import annotations

import time

import ipywidgets as W

from .player import Player
from .session import StudioSession

#: seconds between slider/label updates while playing (each update costs the page a
#: layout; the status line and marks wait for the pause)
PLAY_REFRESH_S = 0.5
#: the page acknowledges every ACK_EVERY-th frame (an acknowledgement is a comm round
#: trip, which costs the page as much as a frame); playback waits when more than
#: MAX_IN_FLIGHT frames are unacknowledged
ACK_EVERY = 2
MAX_IN_FLIGHT = 3
#: frames ahead while streaming through the canvas's front (which plays them on its own
#: clock and acknowledges every canvas_front.ACK_EVERY-th frame once shown): up to a second
#: of video buffered in the page (each acknowledgement costs JupyterLab a kernel status
#: update: busy, idle, favicon)
STREAM_MAX_IN_FLIGHT = 24
#: frames to a message while streaming (a message costs the page more than a frame)
STREAM_BATCH = 4

__all__ = ["Timeline", "marks_svg"]


def marks_svg(n_frames: int, keyframes, anchor_frames, current: int, width: int = 600) -> str:
    """An SVG strip with a tick per key frame (blue), anchor frame (yellow) and the current frame.

    Parameters
    ----------
    n_frames : int
    keyframes, anchor_frames : iterable of int
    current : int
    width : int
        Strip width in pixels.
    """
    if n_frames < 1:
        raise ValueError(f"n_frames must be >= 1, got {n_frames}")

    def x(f: int) -> float:
        return 4 + (width - 8) * (f / max(1, n_frames - 1))

    parts = [
        f'<svg viewBox="0 0 {width} 18" preserveAspectRatio="none" '
        f'style="width:100%;max-width:{width}px;height:18px" class="fauna-timeline-marks">',
        f'<rect x="0" y="7" width="{width}" height="4" fill="#ccc"/>',
    ]
    for f in sorted(set(int(k) for k in keyframes)):
        parts.append(
            f'<rect x="{x(f) - 2:.1f}" y="2" width="4" height="14" fill="#2060ff">'
            f"<title>key frame {f}</title></rect>"
        )
    for f in sorted(set(int(a) for a in anchor_frames)):
        parts.append(
            f'<circle cx="{x(f):.1f}" cy="9" r="4" fill="#f0c000">'
            f"<title>anchor frame {f}</title></circle>"
        )
    parts.append(f'<rect x="{x(current) - 1:.1f}" y="0" width="2" height="18" fill="#e02020"/>')
    parts.append("</svg>")
    return "".join(parts)


class Timeline:
    """Frame navigation for a project.

    The slider's value is the shared view's frame: moving it calls
    ``view.set_frame``, and frame changes of the view move it back.

    Parameters
    ----------
    project : fauna_nb.Project
    width : int
        Largest width of the slider and marks in pixels (they shrink with the output).
    session : StudioSession, optional
    """

    def __init__(self, project, *, width: int = 600, session: StudioSession | None = None):
        self.project = project
        self.session = session if session is not None else StudioSession(project)
        self.view = self.session.view  # the shared frame
        self.width = width
        n = len(project.video)
        fps = project.video.fps
        self.slider = W.IntSlider(
            value=self.view.frame,
            min=0,
            max=n - 1,
            description="frame",
            readout=False,
            continuous_update=True,
            tooltip="current frame",
            layout=W.Layout(flex="1 1 200px", min_width="120px", max_width=f"{width}px"),
        )
        self.play_button = W.ToggleButton(
            value=False,
            icon="play",
            tooltip=f"play / pause at the video's {fps:.3g} frames/s (space)",
            layout=W.Layout(width="40px"),
        )
        self.play_button.add_class("fauna-play")
        self.play = self.play_button  # the old name of the play control
        self.loop = W.ToggleButton(
            value=False, icon="repeat", tooltip="loop playback", layout=W.Layout(width="40px")
        )
        # flow control: the kernel sets _sent after each frame; a jslink copies it into _ack
        # in the page, which sends it back, so the player knows what the page has received
        self._sent = W.IntText(value=0)
        self._ack = W.IntText(value=0)
        self._link = W.jslink((self._sent, "value"), (self._ack, "value"))
        self._seq = 0
        self._ack_seq: int | None = None
        self._ack.observe(self._on_ack, names="value")
        self.front = None  # the frame canvas's CanvasFront (attach_canvas)
        self.canvas = None
        self._front_link = None
        self._user_pause = False
        self.player = Player(
            n, fps, self._show_playing, on_stop=self._on_player_stop,
            prepare=self._prepare, lag=self._lag, max_in_flight=MAX_IN_FLIGHT,
            flush=self._flush,
        )
        self.play_button.observe(self._on_play_toggle, names="value")
        self.loop.observe(lambda c: setattr(self.player, "loop", bool(c["new"])), names="value")
        self.prev_button = W.Button(
            icon="step-backward",
            tooltip="previous frame (s or left arrow)",
            layout=W.Layout(width="40px"),
        )
        self.next_button = W.Button(
            icon="step-forward",
            tooltip="next frame (d or right arrow)",
            layout=W.Layout(width="40px"),
        )
        self.marks = W.HTML(layout=W.Layout(width="100%"))
        self.label = W.HTML(layout=W.Layout(width="11em", min_width="11em"))
        self.label.add_class("fauna-frame-label")
        self.prev_button.on_click(lambda _b: self.step(-1))
        self.next_button.on_click(lambda _b: self.step(+1))
        self.slider.observe(self._on_slider, names="value")
        self._last_refresh = 0.0
        row = W.HBox(
            [self.play_button, self.loop, self.prev_button, self.next_button, self.slider,
             self.label],
            layout=W.Layout(width="100%", flex_flow="row nowrap", align_items="center"),
        )
        self.widget = W.VBox([row, self.marks], layout=W.Layout(width="100%"))
        self.widget.add_class("fauna-timeline")
        project.observe(self._on_project_change)
        self.refresh()

    # ------------------------------------------------------------------ playback
    def attach_canvas(self, canvas) -> None:
        """Play through ``canvas``'s front (a :class:`~fauna_nb.widgets.FrameCanvas`).

        Links the play button to the front's ``playing`` in the page and takes
        the frames in flight from the front's acknowledgements.
        """
        front = getattr(canvas, "front", None)
        if front is None:
            raise TypeError(f"expected a FrameCanvas with a front, got {type(canvas).__name__}")
        if self._front_link is not None:
            self._front_link.unlink()
        self.front = front
        self.canvas = canvas
        front.on_shown = self._on_page_shown
        front.playing = bool(self.play_button.value)
        self._front_link = W.jslink((self.play_button, "value"), (front, "playing"))

    def _on_play_toggle(self, change) -> None:
        if change["new"]:
            start = self.view.frame
            if start >= len(self.project.video) - 1 and not self.player.loop:
                start = -1  # at the end: play from the start
            self.play_button.icon = "pause"
            if self.front is not None:
                self.front.drawn_frame = None
            streaming = self._streaming()
            # streamed, the page plays the frames on its own clock: the kernel sends ahead
            self.player.pace = not streaming
            self.player.max_in_flight = STREAM_MAX_IN_FLIGHT if streaming else MAX_IN_FLIGHT
            if streaming:
                self.front.start_run(self.project.video.fps)
            self.session.set_playing(True)
            self.player.play(start)
        else:
            self._user_pause = True
            self.player.pause()
            self._user_pause = False
            self.play_button.icon = "play"

    def _on_ack(self, change) -> None:
        self._ack_seq = int(change["new"])

    def _streaming(self) -> bool:
        return self.front is not None and self.front.streaming

    def _lag(self) -> int:
        """Frames sent but not yet acknowledged by a page (0 when no page answers)."""
        if self._streaming():
            return self.front.lag
        return 0 if self._ack_seq is None else self._seq - self._ack_seq

    def _prepare(self, frame: int) -> None:
        encode = self.session.prepare_frame
        if encode is not None:
            with self.view.reporting_errors():
                encode(frame)

    def _show_playing(self, frame: int) -> None:
        if not self.player.pace:  # streamed: sent ahead; the view follows the page (_on_page_shown)
            with self.view.reporting_errors():
                self.canvas.stream_frame(frame, batch=STREAM_BATCH)
            return
        with self.view.reporting_errors():
            self.view.set_frame(frame)
        if self._streaming():
            return  # the front acknowledges every frame itself
        self._seq += 1
        if self._seq % ACK_EVERY == 0:
            self._sent.value = self._seq

    def _flush(self) -> None:
        if self.front is not None and not self.player.pace:
            self.front.flush()

    def _on_page_shown(self, frame: int) -> None:
        """The page showed ``frame`` (an acknowledgement while streaming): the view follows."""
        if self.session.playing and not self.player.pace and frame != self.view.frame:
            with self.view.reporting_errors():
                self.view.set_frame(frame)

    def _on_player_stop(self, frame: int) -> None:
        streamed = not self.player.pace
        shown = self.front.drawn_frame if self._streaming() else None
        if streamed and not self._user_pause and shown is None:
            shown = frame  # the clip's end: the page showed it
        if (self._user_pause or streamed) and shown is not None and shown != self.view.frame:
            # the page stopped drawing at the click: stay on the frame it shows
            with self.view.reporting_errors():
                self.view.set_frame(shown)
        self.session.set_playing(False)
        if self.play_button.value:
            self.play_button.value = False
        self.play_button.icon = "play"
        self.refresh()

    def toggle_play(self) -> None:
        """Play, or pause when playing."""
        self.play_button.value = not self.play_button.value

    # ------------------------------------------------------------------ navigation
    def _on_slider(self, change) -> None:
        if self.session.playing:
            return
        if change["new"] != self.view.frame:
            with self.view.reporting_errors():
                self.view.set_frame(change["new"])

    def step(self, delta: int) -> None:
        """Go ``delta`` frames forward (clipped to the clip)."""
        with self.view.reporting_errors():
            self.session.step(delta)

    def _on_project_change(self, what: set[str]) -> None:
        if what & {"frame", "keyframes", "anchors", "contours"}:
            if self.session.playing:
                now = time.perf_counter()
                if now - self._last_refresh < PLAY_REFRESH_S:
                    return
                self._last_refresh = now
            self.refresh()

    def refresh(self) -> None:
        """Show the project's current frame and marks."""
        p = self.project
        f = self.view.frame
        if self.slider.value != f:
            self.slider.value = f
        t = f / p.video.fps
        self.label.value = (
            f"<code style='white-space:nowrap'>{f} / {len(p.video) - 1} &middot; {t:.2f} s</code>"
        )
        if not self.session.playing:
            self.marks.value = marks_svg(
                len(p.video), p.keyframe_frames(), p.anchor_frames(), f, self.width
            )
