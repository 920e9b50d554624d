"""The studio: one app with the frame canvas, 3D view, timeline and work panels.

Every button calls a :class:`fauna_nb.Project` method through the studio's
:class:`~fauna_nb.widgets.session.StudioSession` (``session.run``), so
successes and failures are logged in the app's words, and the error bar
clears on the next success. The session holds the studio's own state
(playback, drag, canvas focus, messages); the Project holds the work.

Layout: the frame canvas takes the output's width (up to its resolution);
the 3D view sits beside it when there is room and wraps below otherwise
(the "3D" toggle: auto, below or hidden), so nothing scrolls sideways.
"""

from __future__ import annotations

import html
import threading
import time

import ipywidgets as W
import numpy as np

from ..model.geometry import CONFORMATIONS
from ..view import LAYERS, MODES
from ..view import Event as E
from .curves import MotionCurves
from .frame_canvas import FrameCanvas
from .session import FORCE_PRESETS, StudioSession, key_span, segment_group, track_between_keys
from .skeleton_view import SkeletonView
from .timeline import Timeline

__all__ = ["Studio"]

AXIS_NAMES = ("flexion", "abduction", "rotation")
VIEW3D_PLACES = ("auto", "below", "hidden")


class Studio:
    """The composed notebook app for a project.

    Parameters
    ----------
    project : fauna_nb.Project
    canvas_width : int
        Resolution (width) of the frame canvas in pixels; it is displayed at
        the output's width up to this.
    show_3d : bool
        Include the pythreejs skeleton view.

    Attributes
    ----------
    session : StudioSession
        The studio's own state: playback, drag, canvas focus, message log.

    Examples
    --------
    >>> studio = fauna_nb.Studio(project)   # doctest: +SKIP
    >>> studio                               # displays the app in a notebook
    """

    def __init__(self, project, *, canvas_width: int = 960, show_3d: bool = True):
        self.project = project
        self.session = StudioSession(project)
        #: the view the widgets share (frame, selection, mode, layer, draft, errors)
        self.view = self.session.view
        self.canvas = FrameCanvas(project, max_width=canvas_width, session=self.session)
        self.view3d = (
            SkeletonView(project, show_volumes=True, session=self.session) if show_3d else None
        )
        self.timeline = Timeline(project, width=canvas_width, session=self.session)
        self.timeline.attach_canvas(self.canvas)  # pause and frames in flight via the page
        self._stop_event = threading.Event()
        self._syncing = False
        self._worker: threading.Thread | None = None
        self._n_errors = len(self.view.errors)
        self.errors = W.HTML(layout=W.Layout(min_height="1.5em"))
        self.errors.add_class("fauna-errors")
        self.status = W.HTML(layout=W.Layout(width="100%"))
        self.status.add_class("fauna-status")
        self.log = W.HTML(layout=W.Layout(width="100%"))
        self.log.add_class("fauna-log")
        self.help = W.HTML(self.session.help_html(), layout=W.Layout(display="none"))
        self.help.add_class("fauna-help-overlay")
        self._build_toolbar()
        self._build_panels()
        self._build_views(canvas_width)
        self.widget = W.VBox(
            [
                self.toolbar,
                self.help,
                self.views,
                self.timeline.widget,
                self.status,
                self.errors,
                self.panels,
                self.log,
            ],
            layout=W.Layout(width="100%", max_width="100%", overflow="hidden"),
        )
        self.widget.add_class("fauna-studio")
        project.observe(self._on_project_change)
        self.session.observe(self._on_session_change)
        self.canvas.widget.on_key_down(self.on_key_down)
        self.refresh()

    def _ipython_display_(self):  # pragma: no cover - needs a front end
        from IPython.display import display

        display(self.widget)

    # ------------------------------------------------------------------ building
    def _build_views(self, canvas_width: int) -> None:
        self.canvas_box = W.Box(
            [self.canvas.widget],
            layout=W.Layout(flex="1 1 640px", min_width="240px", max_width=f"{canvas_width}px"),
        )
        self.canvas_box.add_class("fauna-canvas-box")
        children = [self.canvas_box]
        if self.view3d is not None:
            self.reset_3d = W.Button(
                description="reset view", icon="home", tooltip="3D view: look from the front again",
                layout=W.Layout(width="auto"),
            )
            self.reset_3d.on_click(lambda _b: self._call(self.view3d.reset_camera))
            self.view3d_box = W.VBox(
                [self.view3d.widget, W.HBox([self.reset_3d, W.HTML(
                    "<small>drag: rotate &middot; right-drag: pan &middot; wheel: zoom</small>")])],
                layout=W.Layout(flex="0 0 auto"),
            )
            self.view3d_box.add_class("fauna-view3d-box")
            children.append(self.view3d_box)
        self.views = W.Box(
            children,
            layout=W.Layout(
                width="100%", display="flex", flex_flow="row wrap", align_items="flex-start",
                grid_gap="8px",
            ),
        )
        self.views.add_class("fauna-views")

    def set_view3d_place(self, place: str) -> None:
        """Where the 3D view goes: ``"auto"`` (beside when there is room, else below),
        ``"below"`` or ``"hidden"``."""
        if place not in VIEW3D_PLACES:
            raise ValueError(f"the 3D view's place must be one of {VIEW3D_PLACES}, got {place!r}")
        if self.view3d is None:
            return
        self.views.layout.flex_flow = "column" if place == "below" else "row wrap"
        self.view3d_box.layout.display = "none" if place == "hidden" else None
        if self.view3d_place.value != place:
            self.view3d_place.value = place

    def _build_toolbar(self) -> None:
        self.mode = W.ToggleButtons(
            options=list(MODES),
            value=self.view.mode,
            tooltips=[
                "click to add points (a); grab a point to drag it",
                "drag points or whole contours (e)",
                "drag to rotate a contour (r)",
                "click a point to delete it (x)",
                "drag to pan the view (p)",
            ],
            style={"button_width": "74px"},
        )
        self.mode.observe(lambda c: self._call(self.view.set_mode, c["new"]), names="value")
        self.layer = W.ToggleButtons(
            options=list(LAYERS),
            value=self.view.layer,
            tooltips=["the video frame", "the preprocessed (edge) image the contours follow"],
            style={"button_width": "92px"},
        )
        self.layer.observe(lambda c: self._call(self.view.set_layer, c["new"]), names="value")
        self.contour = W.Dropdown(
            options=[], description="contour", tooltip="the selected contour",
            layout=W.Layout(width="200px"), style={"description_width": "52px"},
        )
        self.contour.observe(self._on_contour_choice, names="value")
        self.new_button = W.Button(
            description="new contour", icon="plus", tooltip="the next clicks start a new contour",
            layout=W.Layout(width="auto"),
        )
        self.new_button.on_click(lambda _b: self._call(self.view.select, None))
        self.undo_button = W.Button(
            description="undo", icon="undo", tooltip="undo the last edit of the contour (z)",
            layout=W.Layout(width="auto"),
        )
        self.undo_button.on_click(
            lambda _b: self._run(self.view.undo, action="undo",
                                 done=lambda r: f"undone: {r}" if r else "")
        )
        self.remove_button = W.Button(
            description="remove", icon="trash", tooltip="remove the selected contour",
            layout=W.Layout(width="auto"),
        )
        self.remove_button.on_click(
            lambda _b: self._run(self._remove_selected, action="remove the contour",
                                 done=lambda n: f"removed contour {n}")
        )
        small = W.Layout(width="36px")
        self.zoom_in = W.Button(icon="search-plus", tooltip="zoom in (q)", layout=small)
        self.zoom_out = W.Button(icon="search-minus", tooltip="zoom out (shift+q)", layout=small)
        self.zoom_reset = W.Button(icon="expand", tooltip="whole frame (0)", layout=small)
        self.zoom_in.on_click(lambda _b: self._call(self.canvas.zoom, 1.5))
        self.zoom_out.on_click(lambda _b: self._call(self.canvas.zoom, 1 / 1.5))
        self.zoom_reset.on_click(lambda _b: self._call(self.canvas.reset_view))
        self.help_button = W.ToggleButton(
            icon="keyboard-o", tooltip="keyboard shortcuts (? or h)",
            layout=W.Layout(width="48px"),
        )
        self.help_button.observe(lambda c: self._show_help(c["new"]), names="value")
        self.view3d_place = W.Dropdown(
            options=list(VIEW3D_PLACES), value="auto", description="3D",
            tooltip="3D view: beside the frame when there is room, below it, or hidden",
            layout=W.Layout(width="130px"), style={"description_width": "24px"},
        )
        self.view3d_place.observe(
            lambda c: self._call(self.set_view3d_place, c["new"]), names="value"
        )
        self.toolbar = W.HBox(
            [
                self.mode,
                self.layer,
                self.contour,
                self.new_button,
                self.undo_button,
                self.remove_button,
                self.zoom_in,
                self.zoom_out,
                self.zoom_reset,
                self.help_button,
                self.view3d_place,
            ]
        )
        self.toolbar.layout.flex_flow = "row wrap"
        self.toolbar.add_class("fauna-toolbar")

    def _show_help(self, show: bool) -> None:
        self.session.show_help = bool(show)
        self.help.layout.display = None if show else "none"
        if self.help_button.value != bool(show):
            self.help_button.value = bool(show)

    def _build_panels(self) -> None:
        p = self.project
        n = p.n_frames
        wide = {"description_width": "initial"}
        # tracking
        start, stop = key_span(p, self.view.frame)
        self.track_from = W.BoundedIntText(
            value=start, min=0, max=n - 1, description="from frame", style=wide,
            tooltip="first frame of the span (defaults to the key frame before the current one)",
            layout=W.Layout(width="150px"),
        )
        self.track_to = W.BoundedIntText(
            value=stop, min=0, max=n - 1, description="to frame", style=wide,
            tooltip="last frame of the span (defaults to the next key frame)",
            layout=W.Layout(width="140px"),
        )
        self.track_direction = W.ToggleButtons(
            options=[("forward: from -> to", "forward"), ("backward: to -> from", "backward")],
            value="forward",
            tooltips=["start at 'from' and track toward 'to'",
                      "start at 'to' and track back toward 'from'"],
            style={"button_width": "150px"},
        )
        self.track_predict = W.Dropdown(
            options=["flow", "copy", "extrapolate"], value="flow", description="predict",
            tooltip="how each next frame is guessed before the contour relaxes to the edges",
            layout=W.Layout(width="170px"), style={"description_width": "50px"},
        )
        self.track_preset = W.ToggleButtons(
            options=list(FORCE_PRESETS), value="outline",
            tooltips=["free outline: relative lengths, strong edge pull",
                      "leg: keeps lengths and bends (absolute lengths)",
                      "stiff: shape kept, edges pull gently"],
            style={"button_width": "70px"},
        )
        self.force_length = W.BoundedFloatText(
            min=0, max=20, step=0.1, description="length", tooltip="length spring weight",
            layout=W.Layout(width="130px"), style={"description_width": "45px"},
        )
        self.force_angle = W.BoundedFloatText(
            min=0, max=20, step=0.1, description="angle", tooltip="bending stiffness weight",
            layout=W.Layout(width="130px"), style={"description_width": "45px"},
        )
        self.force_edge = W.BoundedFloatText(
            min=0, max=20, step=0.1, description="edge", tooltip="image edge pull weight",
            layout=W.Layout(width="130px"), style={"description_width": "45px"},
        )
        self.force_length_mode = W.Dropdown(
            options=["relative", "absolute"], description="lengths",
            tooltip="relative: the contour may grow or shrink; absolute: it keeps its lengths",
            layout=W.Layout(width="170px"), style={"description_width": "50px"},
        )
        self.track_preset.observe(lambda c: self._apply_preset(c["new"]), names="value")
        self._apply_preset("outline")
        self.track_run = W.Button(
            description="track between key frames", icon="play", button_style="primary",
            tooltip="track the selected contour (all when none) over the span",
            layout=W.Layout(width="auto"),
        )
        self.track_stop = W.Button(description="stop", icon="stop", disabled=True,
                                   tooltip="stop after the current frame")
        self.track_progress = W.IntProgress(min=0, max=1, value=0)
        self.track_span = W.Button(
            description="track span", icon="forward",
            tooltip="track only from 'from frame' to 'to frame' in the chosen direction",
            layout=W.Layout(width="auto"),
        )
        self.track_run.on_click(lambda _b: self._call(self.run_tracking))
        self.track_span.on_click(lambda _b: self._call(self.run_tracking, between=False))
        self.track_stop.on_click(lambda _b: self._stop_event.set())
        track_panel = W.VBox(
            [
                W.HBox([self.track_from, self.track_to, self.track_direction],
                       layout=W.Layout(flex_flow="row wrap")),
                W.HBox([self.track_predict, self.track_preset, self.force_length_mode],
                       layout=W.Layout(flex_flow="row wrap")),
                W.HBox([self.force_length, self.force_angle, self.force_edge],
                       layout=W.Layout(flex_flow="row wrap")),
                W.HBox([self.track_run, self.track_span, self.track_stop, self.track_progress],
                       layout=W.Layout(flex_flow="row wrap")),
            ]
        )
        # anchoring
        sk = p.skeleton
        self.anchor_group = W.Dropdown(
            description="part", tooltip="limb and side, or body part",
            layout=W.Layout(width="240px"), style={"description_width": "36px"},
        )
        self.anchor_candidates = W.Dropdown(
            description="anchor to", tooltip="the model segments the contour's points attach to",
            layout=W.Layout(width="300px"), style={"description_width": "64px"},
        )
        self.anchor_group.observe(lambda c: self._fill_candidates(c["new"]), names="value")
        self._fill_groups()
        self.anchor_button = W.Button(
            description="anchor contour", icon="anchor",
            tooltip="attach the selected contour's points to the model in this frame",
            layout=W.Layout(width="auto"),
        )
        self.anchor_button.on_click(lambda _b: self._call(self.anchor_selected))
        self.anchor_note = W.HTML()
        anchor_panel = W.VBox(
            [W.HBox([self.anchor_group, self.anchor_candidates, self.anchor_button],
                    layout=W.Layout(flex_flow="row wrap")),
             self.anchor_note]
        )
        # model
        self.withers = W.FloatSlider(
            value=15.2, min=5.0, max=22.0, step=0.1, description="withers (hh)", style=wide,
            tooltip="height at the withers in hands (1 hh = 4 in = 10.16 cm)",
        )
        self.conformation = W.Dropdown(
            options=["(keep)", *CONFORMATIONS],
            description="type", layout=W.Layout(width="220px"),
        )
        self.rescale_button = W.Button(description="rescale model", icon="arrows-alt",
                                       layout=W.Layout(width="auto"))
        self.rescale_button.on_click(lambda _b: self._call(self.rescale))
        self.show_volumes = W.Checkbox(
            value=self.view3d is not None, description="bone volumes in 3D", indent=False
        )
        if self.view3d is not None:
            self.show_volumes.observe(
                lambda c: self._call(self.view3d.set_show_volumes, c["new"]), names="value"
            )
        model_panel = W.HBox(
            [self.conformation, self.withers, self.rescale_button, self.show_volumes],
            layout=W.Layout(flex_flow="row wrap"),
        )
        # pose
        self.joint = W.Dropdown(options=sk.names, value=sk.names[0], description="segment")
        self.joint.observe(lambda c: self._call(self._on_joint, c["new"]), names="value")
        self.angle_sliders = [
            W.FloatSlider(
                value=0.0,
                min=-180,
                max=180,
                step=0.5,
                description=f"{a} (deg)",
                style=wide,
                continuous_update=False,
            )
            for a in AXIS_NAMES
        ]
        for axis, s in enumerate(self.angle_sliders):
            s.observe(lambda c, axis=axis: self._call(self._on_angle, axis, c), names="value")
        self.keyframe_button = W.Button(description="set key frame", icon="key",
                                        tooltip="make the model's pose here a key frame",
                                        layout=W.Layout(width="auto"))
        self.keyframe_button.on_click(
            lambda _b: self._run(lambda: p.set_keyframe(self.view.frame),
                                 action="set the key frame",
                                 done=lambda _r: f"frame {self.view.frame} is a key frame")
        )
        pose_panel = W.VBox(
            [W.HBox([self.joint, self.keyframe_button]),
             W.HBox(self.angle_sliders, layout=W.Layout(flex_flow="row wrap"))]
        )
        # pull
        self.pull_method = W.ToggleButtons(
            options=["torque", "lsq"], value="torque",
            tooltips=["virtual torques (the paper's pull)", "damped least squares"],
        )
        self.pull_button = W.Button(description="pull model", icon="magnet",
                                    button_style="primary", layout=W.Layout(width="auto"),
                                    tooltip="pull the model to the anchored contours")
        self.pull_button.on_click(lambda _b: self._call(self.run_pull))
        # clickable curves of the selected joint: the marker follows the frame, a click on a
        # sample goes to its frame (fauna_nb.widgets.curves)
        self.plot = MotionCurves(on_frame=lambda f: self._call(self.view.set_frame, f))
        self.plot.layout.max_width = "640px"
        pull_panel = W.VBox([W.HBox([self.pull_method, self.pull_button]), self.plot])
        # save
        self.save_path = W.Text(value=f"{p.name}.fauna", description="file",
                                tooltip="project file to write")
        self.save_overwrite = W.Checkbox(value=False, description="overwrite", indent=False)
        self.save_button = W.Button(description="save project", icon="save",
                                    tooltip="save the project (w)", layout=W.Layout(width="auto"))
        self.save_button.on_click(lambda _b: self._call(self.save))
        save_panel = W.HBox([self.save_path, self.save_overwrite, self.save_button],
                            layout=W.Layout(flex_flow="row wrap"))
        self.panels = W.Tab(
            children=[track_panel, anchor_panel, model_panel, pose_panel, pull_panel, save_panel],
            layout=W.Layout(width="100%"),
        )
        for i, t in enumerate(["Track", "Anchor", "Model", "Pose", "Pull & plot", "Save"]):
            self.panels.set_title(i, t)

    def _apply_preset(self, name: str) -> None:
        w = FORCE_PRESETS[name]
        self.force_length.value = w["length"]
        self.force_angle.value = w["angle"]
        self.force_edge.value = w["edge"]
        self.force_length_mode.value = w["length_mode"]

    def forces(self):
        """The :class:`~fauna_nb.contours.forces.Forces` of the track panel."""
        from ..contours.forces import Forces

        return Forces(
            length=float(self.force_length.value),
            length_mode=self.force_length_mode.value,
            angle=float(self.force_angle.value),
            edge=float(self.force_edge.value),
        )

    def _candidate_options(self) -> dict[str, list]:
        from ..model.supersegments import auto_supersegments

        sk = self.project.skeleton
        groups: dict[str, list] = {
            "whole model": [("all segments", "all")],
            "background": [("world (the background)", "world")],
        }
        sup = [(f"supersegment {s.name}", f"supersegment:{s.name}")
               for s in auto_supersegments(sk) if len(s.segments) > 1]
        if sup:
            groups["supersegments"] = sup
        for n in sk.names:
            groups.setdefault(segment_group(n), []).append((f"segment {n}", f"segment:{n}"))
        return groups

    def _fill_groups(self) -> None:
        self._groups = self._candidate_options()
        names = list(self._groups)
        self.anchor_group.options = [(f"{g} ({len(v)})", g) for g, v in self._groups.items()]
        self.anchor_group.value = names[0]
        self._fill_candidates(names[0])

    def _fill_candidates(self, group: str | None = None) -> None:
        """Fill the 'anchor to' list with the candidates of a group (limb, side, part)."""
        if group is None:
            self._fill_groups()
            return
        opts = self._groups.get(group, [])
        self.anchor_candidates.options = opts
        if opts:
            self.anchor_candidates.value = opts[0][1]

    # ------------------------------------------------------------------ actions
    def _call(self, fn, *args, **kwargs):
        """Call a user action; a failure is logged and shown in the app's words."""
        return self.session.run(fn, *args, **kwargs)

    def _run(self, fn, *args, action=None, done=None, **kwargs):
        return self.session.run(fn, *args, action=action, done=done, **kwargs)

    def _remove_selected(self) -> str:
        name = self.view.selected
        if name is None:
            raise ValueError("select a contour to remove")
        self.project.remove_contour(name)
        return name

    def _on_contour_choice(self, change) -> None:
        name = change["new"]
        if name != self.view.selected:
            self._call(self.view.select, name)

    def run_tracking(self, *, background: bool = True, between: bool = True) -> None:
        """Track the selected contour (all when none), in a worker thread.

        ``between=True`` (the main button) runs ``Project.track(...,
        between_keys=True)``: every span between the user's key frames, both
        ways, blended (see :func:`~fauna_nb.widgets.session.track_between_keys`).
        ``between=False`` ("track span") tracks 'from frame' to 'to frame' (by
        default the key frames around the current frame); forward starts at
        'from', backward at 'to'; the stop button ends it after the current
        frame. With ``background=False`` (tests, scripts) the call blocks.
        """
        p = self.project
        if self._worker is not None and self._worker.is_alive():
            raise RuntimeError("tracking is already running: stop it first")
        names = [self.view.selected] if self.view.selected else None
        start, stop = int(self.track_from.value), int(self.track_to.value)
        direction = self.track_direction.value
        if start > stop:
            raise ValueError(
                f"'from frame' ({start}) is after 'to frame' ({stop}): swap them, and pick "
                "'backward' to track toward the start of the clip"
            )
        forces = self.forces()
        self._stop_event.clear()
        total = stop - start + 1
        self.track_progress.max, self.track_progress.value = total, 0

        def should_stop() -> bool:
            self.track_progress.value = min(total, self.track_progress.value + 1)
            return self._stop_event.is_set()

        label = names[0] if names else "all contours"

        def work():
            try:
                self.session.run(
                    track_between_keys, p, names, start=start, stop=stop, direction=direction,
                    between=between, predict=self.track_predict.value, progress=False,
                    should_stop=should_stop, forces=forces, action="track",
                    done=lambda r: (f"tracked {label} between its key frames" if r[1] else
                                    f"tracked {label} {direction} over frames {start}-{stop}"),
                )
            finally:
                self.track_run.disabled = self.track_span.disabled = False
                self.track_stop.disabled = True
                self.track_progress.value = total

        self.track_run.disabled = self.track_span.disabled = True
        self.track_stop.disabled = False
        if background:
            self._worker = threading.Thread(target=work, daemon=True)
            self._worker.start()
        else:
            work()

    def wait(self, timeout: float | None = None) -> None:
        """Wait for a background tracking run to finish."""
        if self._worker is not None:
            self._worker.join(timeout)

    def anchor_selected(self) -> None:
        """Anchor the selected contour in the current frame."""
        p = self.project
        if self.view.selected is None:
            raise ValueError("select a contour to anchor")
        p.anchor(self.view.selected, frame=self.view.frame,
                 candidates=self.anchor_candidates.value)
        self.session.say(f"anchored {self.view.selected} in frame {self.view.frame} "
                         f"({self.anchor_candidates.label})")

    def rescale(self) -> None:
        """Apply the model panel: conformation preset, then withers height in hands."""
        conf = None if self.conformation.value == "(keep)" else self.conformation.value
        self.project.rescale(
            conformation=conf, withers_height=float(self.withers.value), unit="hands"
        )
        self._fill_groups()
        self.session.say(f"model rescaled to {self.withers.value:.1f} hands")

    def _on_joint(self, name: str) -> None:
        self.view.select_joint(name)
        self._show_joint_angles()
        if self.project.motion is not None:
            self.plot_motion()  # selecting a joint shows its curves

    def _show_joint_angles(self) -> None:
        p = self.project
        name = self.joint.value
        i = p.skeleton.index(name)
        angles = np.degrees(p.pose(self.view.frame).rotations[i])
        lo, hi = self._limit_range(i)
        self._syncing = True
        try:
            for axis, s in enumerate(self.angle_sliders):
                s.min, s.max = -180.0, 180.0
                s.value = float(np.clip(angles[axis], lo[axis], hi[axis]))
                s.min, s.max = float(lo[axis]), float(hi[axis])
        finally:
            self._syncing = False

    def _limit_range(self, i: int):
        lim = self.project.skeleton.segments[i].limits
        rng = getattr(lim, "range", None) if lim is not None else None
        if rng is not None:
            return np.degrees(rng.min), np.degrees(rng.max)
        return np.full(3, -180.0), np.full(3, 180.0)

    def _on_angle(self, axis: int, change) -> None:
        if self._syncing:
            return
        p = self.project
        i = p.skeleton.index(self.joint.value)
        current = np.degrees(p.pose(self.view.frame).rotations[i, axis])
        if abs(current - change["new"]) > 1e-9:
            p.set_joint_angle(self.joint.value, axis, np.radians(change["new"]),
                              frame=self.view.frame)

    def run_pull(self) -> None:
        """Pull the model with the chosen method, then plot the selected joint's angles."""
        result = self.project.pull(method=self.pull_method.value)
        res = np.asarray(result.residuals, float)
        ok = np.isfinite(res)
        self.session.say(
            f"model pulled in {int(ok.sum())} frames, mean distance to the contours "
            f"{np.nanmean(res) if ok.any() else float('nan'):.2f} px"
        )
        self.plot_motion()

    def plot_motion(self) -> None:
        """Show the selected joint's angles over the pulled frames in the pull panel.

        The x axis spans the frames that have a pulled pose (all frames when
        nothing was pulled), the y axis the angles plotted; the marker shows
        the current frame and a click on a curve goes to that frame.
        """
        p = self.project
        i = p.skeleton.index(self.joint.value)
        m = p.current_motion()
        times = np.asarray(m.times, float)
        keep = np.ones(len(times), bool)
        if p.residuals is not None and np.isfinite(p.residuals).any():
            res = np.asarray(p.residuals, float)
            keep = np.isfinite(res)
            keep[p.keyframe_frames()] = True
        idx = np.flatnonzero(keep)
        lo, hi = int(idx.min()), int(idx.max())
        span = slice(lo, hi + 1)
        self.plot.set_curves(
            times[span],
            {name: np.degrees(m.rotations[span, i, axis]) for axis, name in enumerate(AXIS_NAMES)},
            frames=np.arange(lo, hi + 1),
            unit=f"{self.joint.value} (deg)",
        )
        self.plot.set_frame(self.view.frame)

    def save(self):
        """Save the project to the path in the save panel."""
        path = self.project.save(self.save_path.value, overwrite=self.save_overwrite.value)
        self.session.say(f"saved the project to {path}")
        return path

    def on_key_down(self, key: str, shift: bool = False, *_flags) -> None:
        """Keyboard shortcuts on the canvas (see :data:`~fauna_nb.widgets.session.SHORTCUTS`)."""
        action = self.session.action_for_key(key, bool(shift))
        if action is None:
            return
        s = self.session
        if action.startswith("mode:"):
            self._call(self.view.set_mode, action[5:])
            return
        handlers = {
            "next_frame": lambda: self.timeline.step(+1),
            "previous_frame": lambda: self.timeline.step(-1),
            "next_keyframe": lambda: self._call(s.go_keyframe, +1),
            "previous_keyframe": lambda: self._call(s.go_keyframe, -1),
            "next_attention": lambda: self._goto_attention(+1),
            "previous_attention": lambda: self._goto_attention(-1),
            "toggle_play": self.timeline.toggle_play,
            "save": lambda: self._call(self.save, action="save"),
            "undo": lambda: self._call(self.view.undo),
            "zoom_in": lambda: self._call(self.canvas.zoom, 1.5, s.pointer),
            "zoom_out": lambda: self._call(self.canvas.zoom, 1 / 1.5, s.pointer),
            "zoom_reset": lambda: self._call(self.canvas.reset_view),
            "help": lambda: self._show_help(not s.show_help),
        }
        handlers[action]()

    def _goto_attention(self, direction: int) -> None:
        f = self._call(self.session.go_attention, direction)
        if f is None and not self.session.error:
            self.session.say("no other frame needs attention")

    # ------------------------------------------------------------------ refresh
    def _on_session_change(self, what: set[str]) -> None:
        if "messages" in what:
            self._show_messages()
        if "play" in what and self.view3d is not None:
            # while playing the 3D view waits; hidden (its space kept) the page does not
            # composite its WebGL canvas with every frame (costly without a GPU)
            self.view3d.widget.layout.visibility = "hidden" if self.session.playing else None
        if "play" in what and not self.session.playing:
            if self.view3d is not None:
                self.view3d.catch_up()
            self.refresh()

    def _on_project_change(self, what: set[str]) -> None:
        if E.ERRORS in what:
            errors = self.view.errors
            if errors and len(errors) != self._n_errors and not self.session.running:
                self.session.fail(self.session.app_words(errors[-1]))
            self._n_errors = len(errors)
        elif self.session.error is not None and what - {E.FRAME, E.DRAFT}:
            # the next successful change clears the error bar (the log keeps it)
            self.session.error = None
            self._show_messages()
        if E.FRAME in what:
            self.plot.set_frame(self.view.frame)  # cheap: also while playing
        if what & {E.FRAME, E.SELECTION} and not self.session.playing:
            p = self.project
            start, stop = key_span(p, self.view.frame, self.view.selected)
            self.track_from.value, self.track_to.value = start, stop
        if what & {
            E.CONTOURS,
            E.SELECTION,
            E.MODE,
            E.LAYER,
            E.FRAME,
            E.ANCHORS,
            E.KEYFRAMES,
            E.MOTION,
            E.DRAFT,
        }:
            if self.session.playing:
                return  # refreshed when playback stops
            self.refresh()

    def _show_messages(self) -> None:
        s = self.session
        self.errors.value = (
            f"<div style='color:#b00020'><b>Error:</b> {html.escape(s.error)}</div>"
            if s.error else ""
        )
        lines = [
            f"<div style='color:{'#b00020' if m.kind == 'error' else '#555'}'>"
            f"{time.strftime('%H:%M:%S', time.localtime(m.time))} &nbsp; "
            f"{html.escape(m.text)}</div>"
            for m in reversed(s.messages)
        ]
        self.log.value = (
            f"<div class='fauna-log-lines' style='font-size:90%'>{''.join(lines)}</div>"
        )

    def status_text(self) -> str:
        """The status line: the selected contour in this frame, contours, anchors, mode."""
        p = self.project
        f = self.view.frame
        sel = self.view.selected
        if sel in p.tracks:
            track = p.tracks[sel]
            if track.has_frame(f):
                n_here = int(np.isfinite(track.points[f]).all(axis=1).sum())
                what = f"{sel}: {n_here} points here ({p.frame_status(sel, f).lower()})"
            else:
                what = f"{sel}: not in this frame"
        else:
            what = f"(new contour): {len(self.view.draft)} points"
        present = sum(1 for t in p.tracks.values() if t.has_frame(f))
        key = "key frame" if f in p.keyframe_frames() else "not a key frame"
        return (
            f"{len(p.tracks)} contours ({present} in this frame) · {what}"
            f" · {len(p.anchors)} anchored · {key} · mode {self.view.mode}"
        )

    def refresh(self) -> None:
        """Bring the controls in line with the project."""
        p = self.project
        names = list(p.tracks)
        if list(self.contour.options) != names:
            self.contour.options = names
        if self.view.selected != self.contour.value and (
            self.view.selected in names or self.view.selected is None
        ):
            self.contour.value = self.view.selected
        if self.mode.value != self.view.mode:
            self.mode.value = self.view.mode
        if self.layer.value != self.view.layer:
            self.layer.value = self.view.layer
        self.status.value = (
            f"<span class='fauna-status-text'>{html.escape(self.status_text())}</span>"
        )
        f = self.view.frame
        self.anchor_note.value = (
            "" if f in p.keyframe_frames() or not p.keyframe_frames() else
            f"<span style='color:#a06000'>Frame {f} is not a key frame: anchor where the model "
            "matches the image (a key frame), or set one in the Pose tab.</span>"
        )
        self._show_messages()
