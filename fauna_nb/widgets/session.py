"""The studio's own state, between the widgets and a :class:`fauna_nb.Project`.

A :class:`StudioSession` holds what the studio needs while it is used but the
project does not save: the playback state, the pointer and drag in progress
(its undo merging), whether the canvas is active (it takes the wheel), a short
log of messages in the app's words and the error shown in the error bar, the
keyboard shortcuts and the defaults of the track panel. It imports no widget
library, so it is tested headless.

The current frame, selection, mode, layer and draft contour are the
session's :attr:`StudioSession.view`, a :class:`fauna_nb.view.ViewState` shared
by every widget on the project (:func:`fauna_nb.view.shared_view`); the session
calls the Project's methods with explicit frames.

The helpers :func:`track_between_keys`, :func:`attention_frames` and
:func:`next_attention_frame` are a small guarded adapter: they call
``Project.track(..., between_keys=True)``, ``Project.needs_attention`` and
``Project.next_attention_frame`` where the Project has them, and fall back to
a plain ``Project.track`` over the key-frame span and to the frames whose
contours were neither drawn nor tracked otherwise.
"""

from __future__ import annotations

import inspect
import re
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..view import Mode, ViewState, shared_view

__all__ = [
    "FORCE_PRESETS",
    "Message",
    "SHORTCUTS",
    "StudioSession",
    "attention_frames",
    "key_span",
    "segment_group",
    "next_attention_frame",
    "track_between_keys",
]

#: keyboard shortcuts of the frame canvas: key -> (action, help text). One-handed:
#: the left hand's home row and its neighbours, arrows as alternatives.
SHORTCUTS = {
    "d": ("next_frame", "next frame"),
    "ArrowRight": ("next_frame", "next frame"),
    "s": ("previous_frame", "previous frame"),
    "ArrowLeft": ("previous_frame", "previous frame"),
    "f": ("next_keyframe", "next key frame"),
    "F": ("previous_keyframe", "previous key frame (shift+f)"),
    "g": ("next_attention", "next frame that needs attention"),
    "G": ("previous_attention", "previous frame that needs attention (shift+g)"),
    " ": ("toggle_play", "play / pause (space)"),
    "w": ("save", "save the project"),
    "z": ("undo", "undo the last edit of the selected contour"),
    "a": ("mode:add", "mode: add points"),
    "e": ("mode:edit", "mode: edit (drag points or contours)"),
    "r": ("mode:rotate", "mode: rotate a contour"),
    "x": ("mode:delete", "mode: delete points"),
    "p": ("mode:pan", "mode: pan the view"),
    "q": ("zoom_in", "zoom in"),
    "Q": ("zoom_out", "zoom out (shift+q)"),
    "0": ("zoom_reset", "whole frame"),
    "?": ("help", "show / hide this help"),
    "h": ("help", "show / hide this help"),
}

#: force presets of the track panel: name -> keyword arguments of Forces
FORCE_PRESETS = {
    "outline": {"length": 0.3, "length_mode": "relative", "angle": 0.2, "edge": 3.0},
    "leg": {"length": 1.0, "length_mode": "absolute", "angle": 0.6, "edge": 2.0},
    "stiff": {"length": 2.0, "length_mode": "absolute", "angle": 1.5, "edge": 1.5},
}

# API wording -> the app's words (first match wins)
_APP_WORDS = (
    (r"overwrite=True", "The file exists already: tick 'overwrite' to replace it."),
    (r"no contour is anchored", "Anchor a contour first (Anchor tab), then pull."),
    (r"there are no contours to track", "Draw a contour first: click points on the frame."),
    (r"is absent in frame (\d+)",
     "The selected contour is not in frame {0}: draw or track it here first."),
    (r"select a contour", "Select a contour first (the 'contour' list or click on one)."),
    (r"out of range", "That frame is outside the clip."),
)


@dataclass(frozen=True)
class Message:
    """One line of the studio's log."""

    kind: str  # "info" or "error"
    text: str
    time: float


def key_span(project, frame: int, name: str | None = None) -> tuple[int, int]:
    """The key frames around ``frame``: ``(previous, next)``.

    Key frames are the model key frames and the frames where the contour
    ``name`` (every contour when None) was drawn or edited by the user. Without
    a key frame before (after) ``frame``, the span starts at ``frame`` (ends at
    the last frame).
    """
    from ..contours.contour_track import FrameStatus

    keys = set(project.keyframe_frames())
    tracks = [project.tracks[name]] if name in project.tracks else list(project.tracks.values())
    for t in tracks:
        keys.update(np.flatnonzero(np.asarray(t.status) == FrameStatus.USER).tolist())
    before = [k for k in keys if k <= frame]
    after = [k for k in keys if k > frame]
    start = max(before) if before else frame
    stop = min(after) if after else project.n_frames - 1
    if stop == start:
        stop = min(project.n_frames - 1, start + 1)
    return int(start), int(stop)


def _accepts(fn, keyword: str) -> bool:
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False
    return keyword in params


def track_between_keys(project, names=None, *, start, stop, direction, between=True,
                       **kwargs):
    """Track between key frames: ``Project.track(..., between_keys=True)`` when the
    Project offers it and ``between`` is true (every span between the user's key
    frames, both ways, blended: ``start``/``stop``/``direction`` do not apply), else
    a plain ``Project.track`` from ``start`` to ``stop`` (``direction="backward"``
    runs from ``stop`` down to ``start``).

    Returns ``(result, used_between_keys)``.
    """
    if start > stop:
        raise ValueError(f"'from' frame {start} is after 'to' frame {stop}")
    if direction not in ("forward", "backward"):
        raise ValueError(f"direction must be 'forward' or 'backward', got {direction!r}")
    if between and _accepts(project.track, "between_keys"):
        kwargs.pop("should_stop", None)  # a between-keys run covers all spans at once
        result = project.track(names, start=start, stop=stop, between_keys=True, **kwargs)
        return result, True
    if direction == "forward":
        result = project.track(names, start=start, stop=stop, direction="forward", **kwargs)
    else:
        result = project.track(names, start=stop, stop=start, direction="backward", **kwargs)
    return result, False


def attention_frames(project) -> np.ndarray:
    """Frames that need attention, ascending.

    The union of the tracked frames that ``Project.needs_attention()`` flags
    (not converged, low confidence: a DataFrame with a ``frame`` column, or
    frames, or a boolean mask) and the frames where a contour that exists in
    other frames is absent, between its first and last frame.
    """
    from ..contours.contour_track import FrameStatus

    need = np.zeros(project.n_frames, bool)
    fn = getattr(project, "needs_attention", None)
    if callable(fn):
        out = fn()
        if hasattr(out, "columns") and "frame" in out.columns:
            arr = out["frame"].to_numpy()
        else:
            arr = np.asarray(out if not isinstance(out, dict) else sorted(out))
        if arr.dtype == bool:
            need[: arr.size] |= arr[: project.n_frames]
        elif arr.size:
            arr = arr.astype(int)
            need[arr[(arr >= 0) & (arr < project.n_frames)]] = True
    for t in project.tracks.values():
        present = np.asarray(t.status) != FrameStatus.ABSENT
        idx = np.flatnonzero(present)
        if len(idx):
            gap = np.zeros_like(present)
            gap[idx[0] : idx[-1] + 1] = True
            need |= gap & ~present
    return np.flatnonzero(need)


def next_attention_frame(project, frame: int, direction: int = +1) -> int | None:
    """The next (``direction=+1``) or previous (-1) frame that needs attention, or None
    (see :func:`attention_frames`)."""
    frames = attention_frames(project)
    ahead = frames[frames > frame] if direction > 0 else frames[frames < frame][::-1]
    return int(ahead[0]) if len(ahead) else None


class StudioSession:
    """What the studio holds while it is used (nothing of it is saved).

    Parameters
    ----------
    project : fauna_nb.Project
    log_size : int
        Number of messages kept in the log.

    Attributes
    ----------
    messages : deque of Message
        The last ``log_size`` messages, oldest first.
    error : str or None
        The error shown in the error bar; cleared by the next success.
    playing : bool
        Playback is running.
    canvas_active : bool
        The frame canvas has been clicked and the pointer has not left it
        since: only then does the wheel zoom.
    """

    def __init__(self, project, *, log_size: int = 6):
        self.project = project
        #: the view the widgets share: frame, selection, mode, layer, draft, errors
        self.view: ViewState = shared_view(project)
        self.messages: deque[Message] = deque(maxlen=int(log_size))
        self.error: str | None = None
        self.playing = False
        self.canvas_active = False
        self.pointer: tuple[float, float] | None = None
        self.drag: dict | None = None
        self.show_help = False
        self.running = 0  # depth of run() calls (their errors are logged by run itself)
        #: ``prepare_frame(frame)`` encodes a frame ahead of its time (set by the frame canvas)
        self.prepare_frame: Callable[[int], None] | None = None
        self._observers: list[Callable[[set[str]], None]] = []

    # ------------------------------------------------------------------ events
    def observe(self, callback: Callable[[set[str]], None]) -> None:
        """Call ``callback(what)`` after a session change (``{"messages"}``, ``{"play"}`` ...)."""
        if not callable(callback):
            raise TypeError("callback must be callable")
        self._observers.append(callback)

    def _emit(self, *what: str) -> None:
        words = set(what)
        for cb in list(self._observers):
            cb(words)

    # ------------------------------------------------------------------ view state (self.view)
    @property
    def frame(self) -> int:
        return self.view.frame

    @property
    def selected(self) -> str | None:
        return self.view.selected

    @property
    def mode(self) -> str:
        return self.view.mode

    @property
    def layer(self) -> str:
        return self.view.layer

    @property
    def draft(self) -> list:
        return self.view.draft

    # ------------------------------------------------------------------ messages
    def say(self, text: str) -> None:
        """Log a success message; the error bar clears."""
        self.messages.append(Message("info", str(text), time.time()))
        self.error = None
        self._emit("messages")

    def fail(self, text: str) -> None:
        """Log an error and show it in the error bar."""
        self.messages.append(Message("error", str(text), time.time()))
        self.error = str(text)
        self._emit("messages")

    @staticmethod
    def app_words(error: str, action: str | None = None) -> str:
        """An exception message (``"ValueError: ..."``) in the studio's words."""
        text = re.sub(r"^\w+(Error|Exception): ", "", error)
        for pattern, words in _APP_WORDS:
            m = re.search(pattern, text)
            if m:
                return words.format(*m.groups())
        text = text[:1].upper() + text[1:]
        return f"Could not {action}: {text}" if action else text

    def run(self, fn, *args, action: str | None = None, done=None, **kwargs):
        """Call ``fn(*args, **kwargs)`` for a user action.

        On success ``done`` (a string, or a function of the result giving one)
        is logged and the error bar clears; a failure is recorded in
        ``view.errors`` (:meth:`fauna_nb.view.ViewState.reporting_errors`) and
        shown in the app's words. Returns the result, or None after a failure.
        """
        n_errors = len(self.view.errors)
        ok, result = False, None
        self.running += 1
        try:
            with self.view.reporting_errors():
                result = fn(*args, **kwargs)
                ok = True
        finally:
            self.running -= 1
        if ok:
            text = done(result) if callable(done) else done
            if text:
                self.say(text)
            elif self.error is not None:
                self.error = None
                self._emit("messages")
            return result
        errors = self.view.errors
        raw = errors[-1] if len(errors) > n_errors or errors else "unknown error"
        self.fail(self.app_words(raw, action))
        return None

    # ------------------------------------------------------------------ navigation
    def step(self, delta: int) -> None:
        """Go ``delta`` frames forward (clipped to the clip)."""
        f = min(max(self.frame + int(delta), 0), self.project.n_frames - 1)
        self.view.set_frame(f)

    def keyframes(self) -> list[int]:
        """Model key frames and frames drawn or edited by the user, ascending."""
        from ..contours.contour_track import FrameStatus

        keys = set(self.project.keyframe_frames())
        for t in self.project.tracks.values():
            keys.update(np.flatnonzero(np.asarray(t.status) == FrameStatus.USER).tolist())
        return sorted(int(k) for k in keys)

    def go_keyframe(self, direction: int = +1) -> int | None:
        """Go to the next (previous) key frame; returns it, or None when there is none."""
        keys = self.keyframes()
        f = self.frame
        cand = [k for k in keys if k > f] if direction > 0 else [k for k in keys if k < f][::-1]
        if not cand:
            return None
        self.view.set_frame(cand[0])
        return cand[0]

    def go_attention(self, direction: int = +1) -> int | None:
        """Go to the next (previous) frame that needs attention; returns it or None."""
        f = next_attention_frame(self.project, self.frame, direction)
        if f is not None:
            self.view.set_frame(f)
        return f

    def track_span(self) -> tuple[int, int]:
        """Default ``(from, to)`` of the track panel: the key frames around the current frame."""
        return key_span(self.project, self.frame, self.selected)

    # ------------------------------------------------------------------ mouse
    def press(self, xy_image, hit, contour_hit=None) -> dict | None:
        """Start what a mouse press does in the current mode.

        Parameters
        ----------
        xy_image : (2,) array
            The press in image pixels.
        hit : (name, index) or None
            The control point under the pointer. Grabbing a point drags it in
            every mode but delete (so no stray point is added in add mode).
        contour_hit : str or None
            The contour whose line is under the pointer.

        Returns
        -------
        dict or None
            The drag started (also kept in :attr:`drag`).
        """
        p = self.project
        mode = self.mode
        self.canvas_active = True
        xy = np.asarray(xy_image, float)
        self.drag = None
        if mode == Mode.DELETE:
            if hit:
                self.view.select(hit[0])
                p.delete_point(hit[0], hit[1], frame=self.frame)
            return None
        if hit and mode != Mode.PAN:
            self.view.select(hit[0])
            point = p.tracks[hit[0]].points[self.frame, hit[1]]
            self.drag = {"kind": "point", "name": hit[0], "index": hit[1], "offset": point - xy}
        elif mode == Mode.ADD:
            self.view.add_point(xy)
        elif mode in (Mode.EDIT, Mode.ROTATE) and contour_hit:
            self.view.select(contour_hit)
            centre = np.nanmean(p.tracks[contour_hit].points[self.frame], axis=0)
            self.drag = {"kind": "contour" if mode == Mode.EDIT else "rotate",
                         "name": contour_hit, "centre": centre}
        elif mode == Mode.PAN:
            self.drag = {"kind": "pan"}
        return self.drag

    def release(self) -> dict | None:
        """End a drag: the moves since the press become one undo step."""
        drag, self.drag = self.drag, None
        if drag and drag.get("moved") and drag["kind"] in ("point", "contour", "rotate"):
            self.project.commit_edit(drag["name"])
        return drag

    def leave(self) -> None:
        """The pointer left the canvas: the wheel scrolls the page again."""
        self.canvas_active = False

    # ------------------------------------------------------------------ keys
    def action_for_key(self, key: str, shift: bool = False) -> str | None:
        """The shortcut action of a key (see :data:`SHORTCUTS`), or None."""
        if shift and len(key) == 1 and key.isalpha():
            key = key.upper()
        entry = SHORTCUTS.get(key)
        return entry[0] if entry else None

    def set_playing(self, playing: bool) -> None:
        if bool(playing) != self.playing:
            self.playing = bool(playing)
            self._emit("play")

    def help_html(self) -> str:
        """The keyboard-shortcut help as an HTML table."""
        rows = []
        seen = set()
        for key, (action, text) in SHORTCUTS.items():
            label = {" ": "space", "ArrowRight": "&rarr;", "ArrowLeft": "&larr;"}.get(key, key)
            rows.append((action, label, text))
            seen.add(action)
        merged: dict[str, list] = {}
        for action, label, text in rows:
            merged.setdefault(action, [[], text])[0].append(label)
        body = "".join(
            f"<tr><td><kbd>{' / '.join(labels)}</kbd></td><td>{text}</td></tr>"
            for labels, text in merged.values()
        )
        return (
            "<div class='fauna-help'><b>Keyboard shortcuts</b> (click the frame first)"
            f"<table>{body}</table>Wheel over the frame (after a click on it): zoom about "
            "the pointer. Grab a point to drag it in any mode.</div>"
        )


_GROUP_PREFIX = (
    ("LF_", "left fore limb"),
    ("RF_", "right fore limb"),
    ("LH_", "left hind limb"),
    ("RH_", "right hind limb"),
)


def segment_group(name: str) -> str:
    """The group of a segment in the anchor list: limb and side, or body part.

    Horse names (``LF_fetlock``, ``C3``, ``T12``, ``L2``, ``Cd4``) and side
    prefixes (``L_``/``R_``, ``l_``/``r_``, ``left``/``right``) are recognised;
    everything else is ``"head & trunk"``.
    """
    for prefix, group in _GROUP_PREFIX:
        if name.startswith(prefix):
            return group
    if re.fullmatch(r"C\d+", name):
        return "neck"
    if re.fullmatch(r"[TL]\d+", name):
        return "back"
    if re.fullmatch(r"Cd\d+", name):
        return "tail"
    low = name.lower()
    if low.startswith(("l_", "left")):
        return "left side"
    if low.startswith(("r_", "right")):
        return "right side"
    return "head & trunk"
