"""The frame canvas: the current frame with contours, anchors and the projected skeleton.

An ipycanvas ``MultiCanvas`` with three layers:

0. the frame (original or preprocessed), redrawn on frame, layer or zoom changes;
1. contours, anchors and the projected skeleton, redrawn when they change;
2. the selection and the point under the mouse, redrawn on every interaction.

The canvas draws ``project`` and forwards mouse actions to the project's
methods (``add_point``, ``move_point``, ...) through a
:class:`~fauna_nb.widgets.session.StudioSession`, which holds the drag in
progress and whether the canvas is active (it takes the wheel only then).

The canvas keeps its resolution (``max_width`` pixels wide) but is shown at
the width of the output area (CSS ``width: 100%`` up to that width, aspect
kept); ipycanvas maps pointer positions back to canvas pixels, so clicks land
exactly where they are drawn at any displayed size. Drawing is
batched in ``hold_canvas`` with ndarray point batches, and everything is
redrawn when a page connects (``on_client_ready``), so Voila and page reloads
show a complete canvas.

Beside the canvas, a :class:`~fauna_nb.widgets.canvas_front.CanvasFront` in
the page (``front``) decides about the wheel (zoom only when the canvas is
active or with Ctrl / Cmd, page scrolling otherwise) and, while playing, draws
the streamed frames with their overlay (:meth:`FrameCanvas.overlay_items`)
itself, dropping those that arrive after the pause click.
"""

from __future__ import annotations

import math
import threading
import uuid
from collections import OrderedDict

import cv2
import numpy as np
from ipycanvas import MultiCanvas, hold_canvas
from ipycanvas.canvas import COMMANDS

from .canvas_front import CanvasFront
from .session import StudioSession
from .viewport import Viewport

__all__ = ["FrameCanvas", "STATUS_DASH"]

HANDLE_RADIUS = 4.0
PICK_RADIUS = 10.0  # canvas pixels within which a press grabs a point
WHEEL_STEP = 1.25  # zoom factor per wheel notch
JPEG_QUALITY = 80  # frames go to the page as JPEG (3-channel), as ipycanvas does
PLAY_JPEG_QUALITY = 70  # while playing: a smaller message, faster to decode
JPEG_CACHE = 2000  # encoded frames kept (a replay or a loop reads them from here) ...
JPEG_CACHE_BYTES = 64 << 20  # ... up to this many bytes (a 960x540 frame is ~30 kB)
#: ipycanvas batches drawing through one module-level manager: one lock for all canvases
_DRAW_LOCK = threading.RLock()
#: line dash per frame status name of a contour (user frames solid)
STATUS_DASH = {
    "USER": [],
    "TRACKED": [],
    "COPIED": [6, 4],
    "EXTRAPOLATED": [6, 4],
    "INTERPOLATED": [2, 3],
}


class FrameCanvas:
    """Canvas view of a :class:`fauna_nb.Project`.

    Parameters
    ----------
    project : fauna_nb.Project
    max_width : int
        Canvas resolution (width in pixels); the frame is scaled to fit (never
        enlarged). The canvas is displayed at the output area's width up to this.
    session : StudioSession, optional
        The studio's session (a new one by default).

    Attributes
    ----------
    widget : ipycanvas.MultiCanvas
        The widget to display.
    """

    def __init__(self, project, *, max_width: int = 960, session: StudioSession | None = None):
        self.project = project
        self.session = session if session is not None else StudioSession(project)
        self.view = self.session.view  # frame, selection, mode, layer, draft (shared)
        w, h = project.video.width, project.video.height
        self._viewport = Viewport.fit((w, h), max_width)
        cw, ch = self._viewport.canvas_size
        self.widget = MultiCanvas(3, width=cw, height=ch)
        self.widget.add_class("fauna-frame-canvas")
        self.css_class = f"fauna-fc-{uuid.uuid4().hex[:12]}"  # this canvas, for its front
        self.widget.add_class(self.css_class)
        #: the page-side piece: wheel routing and streamed playback (see canvas_front)
        self.front = CanvasFront(self.css_class, on_wheel=self.on_front_wheel)
        # shown at the output's width (never wider than its resolution), aspect kept
        self.widget.layout.width = "100%"
        self.widget.layout.max_width = f"{cw}px"
        self.widget.layout.height = "auto"
        self._frame_buffer = np.empty((ch, cw, 3), np.uint8)
        self._jpeg: OrderedDict = OrderedDict()  # (frame, layer, viewport) -> bytes
        self._jpeg_lock = threading.Lock()
        self._jpeg_bytes = 0
        self.session.prepare_frame = self.encode_play_frame
        self.redraw_count = 0
        self.wheel_events = 0
        self._layers_cleared = False
        self.widget.on_mouse_down(self.on_mouse_down)
        self.widget.on_mouse_move(self.on_mouse_move)
        self.widget.on_mouse_up(self.on_mouse_up)
        self.widget.on_mouse_out(self.on_mouse_out)
        self.widget.on_mouse_wheel(self.on_mouse_wheel)
        self.widget.on_client_ready(self.redraw)
        project.observe(self._on_project_change)
        self.session.observe(self._on_session_change)
        self.redraw()

    def _on_session_change(self, what: set[str]) -> None:
        if "play" in what and not self.session.playing:
            self.redraw()  # back to the layers

    @property
    def _drag(self):  # kept for code that looked at the drag in progress
        return self.session.drag

    # ------------------------------------------------------------------ geometry
    @property
    def viewport(self) -> Viewport:
        """Current zoom and pan."""
        return self._viewport

    def zoom(self, factor: float, at_canvas=None) -> None:
        """Zoom about a canvas point and redraw."""
        self._viewport = self._viewport.zoomed(factor, at_canvas)
        self.redraw()

    def pan(self, d_canvas) -> None:
        """Pan by a canvas drag and redraw."""
        self._viewport = self._viewport.panned(d_canvas)
        self.redraw()

    def reset_view(self) -> None:
        """Show the whole frame again."""
        self._viewport = Viewport.fit(self._viewport.image_size, self._viewport.canvas_size[0])
        self.redraw()

    # ------------------------------------------------------------------ drawing
    def _on_project_change(self, what: set[str]) -> None:
        if "pipeline" in what:
            self.clear_jpeg_cache()
        if what & {"frame", "layer", "pipeline"}:
            self.redraw()
        elif self.session.playing:
            return  # the next frame draws them
        elif what & {"contours", "selection", "anchors", "motion", "skeleton", "camera", "draft"}:
            with _DRAW_LOCK, hold_canvas():
                self.draw_overlay()
                self.draw_interaction()

    def redraw(self, *_args) -> None:
        """Redraw every layer (also called when a page connects).

        While the studio plays, the frame and its overlay go on layer 0 alone
        (layers 1 and 2 are cleared once): every layer drawn makes the page
        composite all layers again, so one layer per frame is the cheapest
        picture for the browser.
        """
        playing = self.session.playing
        if playing and self.front.streaming:  # the player streams the frames (stream_frame)
            return
        with _DRAW_LOCK, hold_canvas():
            if playing:
                if not self._layers_cleared:
                    self.widget[1].clear()
                    self.widget[2].clear()
                    self._layers_cleared = True
                self.draw_frame()
                self.draw_overlay(self.widget[0])
            else:
                self._layers_cleared = False
                self.draw_frame()
                self.draw_overlay()
                self.draw_interaction()
        self.redraw_count += 1

    def clear_jpeg_cache(self) -> None:
        """Forget the encoded frames (they are made again when needed)."""
        with self._jpeg_lock:
            self._jpeg.clear()
            self._jpeg_bytes = 0

    def stream_frame(self, frame: int, batch: int = 1) -> int:
        """Send ``frame`` (JPEG at the playback quality and its overlay items) to the page's
        front, which plays it on its own clock, ``batch`` frames to a message (see
        :meth:`CanvasFront.send_frame`); returns its sequence number."""
        seq = self.front.send_frame(frame, self.encode_play_frame(frame),
                                    self.overlay_items(frame, json=True), batch=batch)
        self.redraw_count += 1
        return seq

    def _jpeg_key(self, frame: int, quality: int):
        vp = self._viewport
        return (int(frame), self.view.layer, vp.zoom, vp.x0, vp.y0, vp.canvas_size,
                int(quality))

    def encode_play_frame(self, frame: int | None = None) -> bytes:
        """:meth:`encode_frame` at the playback quality (``PLAY_JPEG_QUALITY``)."""
        return self.encode_frame(frame, quality=PLAY_JPEG_QUALITY)

    def encode_frame(self, frame: int | None = None, quality: int = JPEG_QUALITY) -> bytes:
        """The frame as shown (layer, zoom and pan) encoded as JPEG, cached.

        The player calls this (at ``PLAY_JPEG_QUALITY``) for the next frame
        while it waits for that frame's time, so showing it costs only the send.
        """
        f = self.view.frame if frame is None else int(frame)
        key = self._jpeg_key(f, quality)
        with self._jpeg_lock:
            data = self._jpeg.get(key)
            if data is not None:
                self._jpeg.move_to_end(key)
                return data
        image = self.project.display_image(f, layer=self.view.layer)
        view = self._viewport.render(image, share=True)  # no copy when shown as it is
        ok, buf = cv2.imencode(
            ".jpg", cv2.cvtColor(view, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(quality)]
        )
        if not ok:  # pragma: no cover - OpenCV always encodes uint8 RGB
            raise RuntimeError("JPEG encoding of the frame failed")
        data = buf.tobytes()
        with self._jpeg_lock:
            if key not in self._jpeg:
                self._jpeg[key] = data
                self._jpeg_bytes += len(data)
            while len(self._jpeg) > JPEG_CACHE or self._jpeg_bytes > JPEG_CACHE_BYTES:
                self._jpeg_bytes -= len(self._jpeg.popitem(last=False)[1])
        return data

    def draw_frame(self) -> None:
        """Draw the current frame (original or preprocessed) on layer 0.

        The frame goes as a JPEG made by OpenCV (a third of PIL's time, what
        ``put_image_data`` would use) through the same ipycanvas command.
        """
        layer = self.widget[0]
        manager = getattr(layer, "_canvas_manager", None)
        if manager is None:  # pragma: no cover - another ipycanvas version
            image = self.project.display_image(self.view.frame, layer=self.view.layer)
            layer.put_image_data(self._viewport.render(image, out=self._frame_buffer), 0, 0)
            return
        quality = PLAY_JPEG_QUALITY if self.session.playing else JPEG_QUALITY
        manager.send_draw_command(
            layer, COMMANDS["putImageData"], [0, 0], [self.encode_frame(quality=quality)]
        )

    def overlay_items(self, frame: int | None = None, *, json: bool = False) -> list[dict]:
        """What the overlay layer shows for a frame, as drawing items (canvas pixels).

        Each item is a dict with ``op`` (``"segments"``: points ``(n, 2, 2)``;
        ``"lines"``: a polyline ``(n, 2)``, ``closed``; ``"circles"``: centres
        ``(n, 2)`` of radius ``size``; ``"squares"``: centres ``(n, 2)`` of
        side ``size``), ``color``, ``fill`` (else stroked), ``width`` and
        ``dash``. In draw order: the projected skeleton, the contours with
        their handles (hidden points ringed), the anchors. With ``json=True``
        points are flat lists rounded to 0.1 px (for the page).
        """
        vp = self._viewport
        frame = self.view.frame if frame is None else int(frame)
        items: list[dict] = []

        def add(op, points, color, *, fill=False, width=1.0, size=0.0, dash=(), closed=False):
            items.append({"op": op, "points": points, "color": color, "fill": fill,
                          "width": width, "size": size, "dash": list(dash), "closed": closed})

        skel = self.project.projected_skeleton(frame)
        if skel is not None:
            starts, ends = (vp.to_canvas(a) for a in skel)
            segs = np.stack([starts, ends], axis=1)
            ok = np.isfinite(segs).all(axis=(1, 2))
            if ok.any():
                add("segments", segs[ok], "#00d0ff", width=2)
            pts = starts[np.isfinite(starts).all(axis=1)]
            if len(pts):
                add("circles", pts, "#00d0ff", fill=True, size=2.5)
        for name, track in self.project.tracks.items():
            pts = track.points[frame]
            ok = np.isfinite(pts).all(axis=1)
            if ok.sum() == 0:
                continue
            c = vp.to_canvas(pts[ok])
            width = 3 if name == self.view.selected else 2
            if len(c) > 1:
                add("lines", c, track.color, width=width, closed=bool(track.closed),
                    dash=STATUS_DASH.get(self.project.frame_status(name, frame), []))
            add("circles", c, track.color, fill=True, size=HANDLE_RADIUS)
            hidden = self.project.hidden_points(name, frame)
            if hidden is not None and hidden[ok].any():
                add("circles", c[hidden[ok]], "#ffffff", width=width, size=HANDLE_RADIUS + 2)
        anchors = self.project.projected_anchors(frame)
        if anchors is not None and len(anchors):
            a = vp.to_canvas(anchors)
            a = a[np.isfinite(a).all(axis=1)]
            if len(a):
                add("squares", a, "#ffe000", fill=True, size=4)
        if json:
            for it in items:
                it["points"] = np.round(np.asarray(it["points"], float), 1).ravel().tolist()
        return items

    def draw_overlay(self, layer=None) -> None:
        """Draw contours, anchors and the projected skeleton on layer 1 (or on ``layer``)."""
        if layer is None:
            layer = self.widget[1]
            layer.clear()
        for it in self.overlay_items():
            p, size = it["points"], it["size"]
            layer.line_width = it["width"]
            layer.set_line_dash(it["dash"])
            if it["fill"]:
                layer.fill_style = it["color"]
            else:
                layer.stroke_style = it["color"]
            if it["op"] == "segments":
                layer.stroke_line_segments(p)
            elif it["op"] == "lines":
                layer.stroke_lines(np.vstack([p, p[:1]]) if it["closed"] else p)
            elif it["op"] == "circles":
                draw = layer.fill_circles if it["fill"] else layer.stroke_circles
                draw(p[:, 0], p[:, 1], size)
            elif it["op"] == "squares":
                layer.fill_rects(p[:, 0] - size / 2, p[:, 1] - size / 2, size, size)
        layer.set_line_dash([])

    def draw_interaction(self) -> None:
        """Draw the draft contour and the grabbed point on layer 2."""
        layer = self.widget[2]
        layer.clear()
        draft = self.view.draft
        if draft:
            c = self._viewport.to_canvas(np.asarray(draft, float))
            layer.fill_style = "#ff3030"
            layer.fill_circles(c[:, 0], c[:, 1], HANDLE_RADIUS)
        drag = self.session.drag
        if drag and drag.get("kind") == "point" and "last" in drag:
            x, y = drag["last"]
            layer.stroke_style = "#ffffff"
            layer.line_width = 2
            layer.stroke_circle(x, y, HANDLE_RADIUS + 3)

    # ------------------------------------------------------------------ picking
    def pick_point(self, x: float, y: float):
        """Nearest control point to a canvas position, as ``(name, index)`` or None.

        The selected contour wins a tie, so its points can be grabbed where
        contours cross.
        """
        frame = self.view.frame
        best, best_d = None, PICK_RADIUS
        names = sorted(self.project.tracks, key=lambda n: n != self.view.selected)
        for name in names:
            pts = self.project.tracks[name].points[frame]
            ok = np.isfinite(pts).all(axis=1)
            if not ok.any():
                continue
            c = self._viewport.to_canvas(pts)
            d = np.hypot(c[:, 0] - x, c[:, 1] - y)
            d[~ok] = np.inf
            i = int(np.argmin(d))
            if d[i] < best_d or (best is None and d[i] <= best_d):
                best, best_d = (name, i), float(d[i])
        return best

    def pick_contour(self, x: float, y: float):
        """Name of the contour whose polyline passes within the pick radius, or None."""
        frame = self.view.frame
        p = np.array([x, y], float)
        for name, track in self.project.tracks.items():
            pts = track.points[frame]
            ok = np.isfinite(pts).all(axis=1)
            if ok.sum() < 2:
                continue
            c = self._viewport.to_canvas(pts[ok])
            a, b = c[:-1], c[1:]
            ab = b - a
            t = np.clip(
                np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-12),
                0,
                1,
            )
            d = np.hypot(*(a + t[:, None] * ab - p).T)
            if d.min() <= PICK_RADIUS:
                return name
        return None

    # ------------------------------------------------------------------ mouse
    def on_mouse_down(self, x: float, y: float) -> None:
        """Mouse press (canvas pixels); what it does depends on ``self.view.mode``.

        In every mode but delete, a press near an existing point grabs it and
        a drag moves it. Otherwise ``"add"`` adds a point to the selected
        contour (or starts a new one); ``"edit"`` drags the contour whose line
        is under the pointer; ``"rotate"`` rotates it about its centroid;
        ``"delete"`` deletes the point under the pointer; ``"pan"`` drags the
        view. The press also makes the canvas active (it takes the wheel).
        """
        session = self.session
        xy = self._viewport.to_image([x, y])
        hit = self.pick_point(x, y)
        contour = None
        if hit is None and session.mode in ("edit", "rotate"):
            contour = self.pick_contour(x, y)
        session.pointer = (x, y)
        with self.view.reporting_errors():
            drag = session.press(xy, hit, contour)
            if drag is not None:
                drag["last"] = (x, y)
                if "centre" in drag:
                    drag["centre"] = self._viewport.to_canvas(drag["centre"])
        with _DRAW_LOCK, hold_canvas():
            self.draw_interaction()

    def on_mouse_move(self, x: float, y: float) -> None:
        """Mouse move: remember the pointer (the wheel zooms about it), continue a drag."""
        session = self.session
        session.pointer = (x, y)
        drag = session.drag
        if not drag:
            return
        project = self.project
        lx, ly = drag["last"]
        frame = self.view.frame
        with self.view.reporting_errors():
            if drag["kind"] == "point":
                target = self._viewport.to_image([x, y]) + drag["offset"]
                project.move_point(drag["name"], drag["index"], target, frame=frame,
                                   record=False)
            elif drag["kind"] == "contour":
                d = (np.array([x, y]) - (lx, ly)) / self._viewport.zoom
                project.translate_contour(drag["name"], d, frame=frame, record=False)
            elif drag["kind"] == "rotate":
                cx, cy = drag["centre"]
                a0 = math.atan2(ly - cy, lx - cx)
                a1 = math.atan2(y - cy, x - cx)
                project.rotate_contour(
                    drag["name"],
                    a1 - a0,
                    center=self._viewport.to_image(drag["centre"]),
                    frame=frame,
                    record=False,
                )
            elif drag["kind"] == "pan":
                self._viewport = self._viewport.panned((x - lx, y - ly))
                self.redraw()
        drag["last"] = (x, y)
        drag["moved"] = True

    def on_mouse_up(self, x: float, y: float) -> None:
        """Mouse release: finish a drag (one undo step for the whole drag)."""
        with self.view.reporting_errors():
            self.session.release()
        with _DRAW_LOCK, hold_canvas():
            self.draw_interaction()

    def on_mouse_out(self, x: float, y: float) -> None:
        """The pointer left the canvas: it no longer takes the wheel; a drag ends."""
        self.session.leave()
        if self.session.drag is not None:
            self.on_mouse_up(x, y)

    def on_front_wheel(self, delta_y: float, x: float, y: float) -> None:
        """A wheel step the page let through (the canvas is active, or Ctrl / Cmd was held):
        zoom in (``delta_y < 0``) or out about the pointer at canvas ``(x, y)``.

        A mouse wheel's notch (``|delta_y|`` ~100 px) zooms by ``WHEEL_STEP``;
        a touchpad's small steps zoom by as much less (at most two notches per
        event).
        """
        self.wheel_events += 1
        self.session.pointer = (x, y)
        if not delta_y:
            return
        notches = float(np.clip(-delta_y / 100.0, -2.0, 2.0))
        with self.view.reporting_errors():
            self.zoom(WHEEL_STEP**notches, (x, y))

    def on_mouse_wheel(self, delta_x: float, delta_y: float) -> None:
        """Wheel (ipycanvas 0.14 sends the wheel's ``deltaX, deltaY``, no position).

        Only in a page without the canvas's front (which keeps wheel events
        from ipycanvas and sends them to :meth:`on_front_wheel`).

        When the canvas is active (clicked, and the pointer has not left it
        since), zoom in (``delta_y < 0``) or out about the last pointer
        position; otherwise do nothing.
        """
        self.wheel_events += 1
        if not self.session.canvas_active or not delta_y:
            return
        with self.view.reporting_errors():
            self.zoom(WHEEL_STEP if delta_y < 0 else 1 / WHEEL_STEP, self.session.pointer)
