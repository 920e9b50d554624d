"""The view of a Project: what the studio shows, not what is saved as work.

A :class:`ViewState` is the view model the widgets share: the current frame,
the selected contour and model segment, the canvas's editing mode, the image
layer shown, the contour being drawn (its draft points) and the errors raised
in widget callbacks. It acts on its :class:`~fauna_nb.Project` only through the
Project's public methods, always passing the frame explicitly, so the Project
holds the work alone and every action stays callable from a notebook cell.

Changes are announced through the project's event bus (``project.observe``)
with the words of :class:`Event`, so one observer sees both the work's and the
view's changes.

:class:`Mode`, :class:`Layer` and :class:`Event` are ``str`` enums: users may
pass and compare plain strings (``view.set_mode("edit")``, ``"frame" in what``).
"""

from __future__ import annotations

import contextlib
from enum import Enum

import numpy as np

__all__ = ["Event", "LAYERS", "Layer", "MODES", "Mode", "ViewState", "shared_view"]


class _Words(str, Enum):
    """A ``str`` enum printed as its value."""

    def __str__(self) -> str:
        return self.value


class Mode(_Words):
    """Editing modes of the frame canvas."""

    ADD = "add"
    EDIT = "edit"
    ROTATE = "rotate"
    DELETE = "delete"
    PAN = "pan"


class Layer(_Words):
    """Image layers the canvas can show."""

    ORIGINAL = "original"
    PROCESSED = "processed"


class Event(_Words):
    """The words of the project's event bus (``project.observe(callback)``)."""

    # the work (Project)
    CONTOURS = "contours"
    KEYPOINTS = "keypoints"
    ANCHORS = "anchors"
    KEYFRAMES = "keyframes"
    MOTION = "motion"
    CAMERA = "camera"
    SKELETON = "skeleton"
    PIPELINE = "pipeline"
    FRAMES = "frames"
    # the view (ViewState)
    FRAME = "frame"
    SELECTION = "selection"
    SELECTION_JOINT = "selection_joint"
    MODE = "mode"
    LAYER = "layer"
    DRAFT = "draft"
    ERRORS = "errors"


#: editing modes of the frame canvas (their strings)
MODES = tuple(m.value for m in Mode)
#: displayed image layers (their strings)
LAYERS = tuple(layer.value for layer in Layer)


def _choice(enum, value, what: str):
    try:
        return enum(value)
    except ValueError:
        choices = tuple(m.value for m in enum)
        raise ValueError(f"{what} must be one of {choices}, got {value!r}") from None


class ViewState:
    """The view model of one project, shared by the widgets of a studio.

    Parameters
    ----------
    project : fauna_nb.Project, optional
        The project viewed (needed by the methods, not by the attributes).
    frame : int
    selected : str, optional
        Selected contour (None: the next click on the canvas starts a new one).
    joint : str, optional
        Selected model segment (for posing).
    mode : Mode or str
    layer : Layer or str

    Attributes
    ----------
    draft : list of [x, y]
        Points of the contour being drawn (pixels).
    errors : list of str
        The last 20 errors raised in widget callbacks, ``"TypeName: message"``.
    """

    def __init__(self, project=None, *, frame: int = 0, selected: str | None = None,
                 joint: str | None = None, mode: Mode | str = Mode.ADD,
                 layer: Layer | str = Layer.ORIGINAL):
        self.project = project
        self.frame = int(frame)
        self.selected = selected
        self.joint = joint
        self.mode = _choice(Mode, mode, "mode").value
        self.layer = _choice(Layer, layer, "layer").value
        self.draft: list = []
        self.errors: list = []

    def __repr__(self) -> str:
        return (f"ViewState(frame={self.frame}, selected={self.selected!r}, "
                f"joint={self.joint!r}, mode={self.mode!r}, layer={self.layer!r})")

    # ------------------------------------------------------------------ plumbing
    def _project(self):
        if self.project is None:
            raise ValueError("this view has no project: create it as ViewState(project)")
        return self.project

    def _notify(self, *what) -> None:
        if self.project is not None:
            self.project._notify(*what)

    def to_state(self) -> tuple[dict, dict]:
        """The view as a JSON-safe dict and no arrays (kept in project files for reopening)."""
        return ({"frame": self.frame, "selected": self.selected, "joint": self.joint,
                 "mode": self.mode, "layer": self.layer}, {})

    def restore(self, state: dict, arrays=None) -> None:
        """Set frame, selection, mode and layer from :meth:`to_state`'s dict (no event)."""
        self.frame = int(state.get("frame", 0))
        self.selected = state.get("selected")
        self.joint = state.get("joint")
        self.mode = _choice(Mode, state.get("mode", "add"), "mode").value
        self.layer = _choice(Layer, state.get("layer", "original"), "layer").value

    @contextlib.contextmanager
    def reporting_errors(self):
        """Run a widget callback; an exception is recorded in :attr:`errors` and shown.

        Widgets wrap every callback in this, so a mistake (a bad click, a
        failed tracking run) appears in the app instead of vanishing in the
        kernel log.
        """
        try:
            yield
        except Exception as exc:  # noqa: BLE001 - shown to the user, not swallowed
            self.errors.append(f"{type(exc).__name__}: {exc}")
            self.errors[:] = self.errors[-20:]
            self._notify(Event.ERRORS)

    # ------------------------------------------------------------------ view
    def set_frame(self, frame: int) -> None:
        """Make ``frame`` the current frame (the draft is dropped)."""
        f = self._project().check_frame(frame)
        if f != self.frame:
            self.frame = f
            self.draft.clear()
            self._notify(Event.FRAME)

    def select(self, name: str | None) -> None:
        """Select a contour by name (None: nothing selected)."""
        if name is not None:
            self._project()._track(name)
        self.selected = name
        self.draft.clear()
        self._notify(Event.SELECTION)

    def select_joint(self, name: str | None) -> None:
        """Select a model segment (for posing)."""
        if name is not None:
            self._project().skeleton.index(name)
        self.joint = name
        self._notify(Event.SELECTION_JOINT)

    def set_mode(self, mode: Mode | str) -> None:
        """Editing mode of the canvas: one of :data:`MODES`."""
        self.mode = _choice(Mode, mode, "mode").value
        self.draft.clear()
        self._notify(Event.MODE)

    def set_layer(self, layer: Layer | str) -> None:
        """Show the original frames or the preprocessed ones: one of :data:`LAYERS`."""
        self.layer = _choice(Layer, layer, "layer").value
        self._notify(Event.LAYER)

    def contour_added(self, name: str) -> None:
        """A contour was made: select it and drop the draft (no event; the project sends one)."""
        self.selected = name
        self.draft.clear()

    def contour_removed(self, name: str) -> None:
        """A contour was removed: it is no longer selected (no event)."""
        if self.selected == name:
            self.selected = None

    # ------------------------------------------------------------------ actions in this view
    def add_point(self, xy, *, name: str | None = None) -> None:
        """A click in add mode, in the current frame.

        With a contour selected (or ``name``) that exists in the frame, the
        point is appended to it. Otherwise it starts a draft; the second draft
        point creates a new contour, which becomes selected.
        """
        p = self._project()
        f = self.frame
        xy = np.asarray(xy, dtype=float)
        if xy.shape != (2,) or not np.all(np.isfinite(xy)):
            raise ValueError(f"a point must be finite (x, y) pixels, got {xy!r}")
        name = name if name is not None else self.selected
        if name is not None and p._track(name).has_frame(f):
            p.append_point(name, xy, frame=f)
            return
        self.draft.append(xy.tolist())
        if len(self.draft) >= 2:
            track = p.new_contour(np.array(self.draft), frame=f)
            self.contour_added(track.name)
            self._notify(Event.SELECTION)
        else:
            self._notify(Event.DRAFT)

    def undo(self, name: str | None = None) -> str | None:
        """Undo the last edit of a contour (the selected one by default)."""
        name = name if name is not None else self.selected
        if name is None:
            return None
        return self._project().undo(name)

    def display_image(self, frame: int | None = None) -> np.ndarray:
        """The image this view shows for a frame (the current one by default)."""
        f = self.frame if frame is None else frame
        return self._project().display_image(f, layer=self.layer)


def shared_view(project) -> ViewState:
    """The view shared by the widgets opened on ``project`` (made on first use).

    The project keeps a reference to it only so that its deprecated view API
    (``project.view``, ``project.set_frame`` ...) and the ``frame=None``
    default of its methods follow the studio.
    """
    view = getattr(project, "_view", None)
    if view is None:
        view = ViewState(project)
        project._view = view
    return view
