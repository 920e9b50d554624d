"""The Project: one video's work, tied together.

A :class:`Project` holds the video, its preprocessing pipeline, the contours
(one :class:`~fauna_nb.contours.ContourTrack` each), the skeleton and camera,
the anchors, the model key frames, the pulled motion and its residuals. It
orchestrates the pure functions of the other modules; it does no maths of its
own.

Every action of the widgets is a method here, so everything done with the
mouse can also be done from a notebook cell. Widgets subscribe with
:meth:`Project.observe` and are told which parts changed (a set of words of
:class:`~fauna_nb.view.Event`, such as ``{"frame"}`` or ``{"contours"}``).

The Project holds no view state. What the widgets share (current frame,
selected contour and joint, editing mode, displayed layer, the contour being
drawn, the errors raised in callbacks) is a :class:`~fauna_nb.view.ViewState`
(:func:`fauna_nb.view.shared_view`); the methods take their frame explicitly.
``frame=None`` still means "the frame the studio shows" (0 when no view is
open), and :attr:`Project.view`, :meth:`set_frame`, :meth:`select`,
:meth:`select_joint`, :meth:`set_mode`, :meth:`set_layer`, :meth:`add_point`
without a contour and :meth:`reporting_errors` still work through that shared
view, with a ``DeprecationWarning``.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

from .capture.camera import Camera, OrthographicCamera
from .contours import ContourTrack
from .contours.contour_track import FrameStatus
from .io.project_file import file_checksum
from .model.kinematics import forward_kinematics, rest_world
from .model.motion import Motion, Pose
from .model.skeleton import Skeleton
from .model.validation import check_skeleton
from .video.base import check_frame_index
from .view import LAYERS, MODES, Event, Layer, ViewState, shared_view

__all__ = ["Project", "ViewState", "MODES", "LAYERS"]
#: colours given to new contours in turn
PALETTE = (
    "#ff8800",
    "#00c060",
    "#ff3090",
    "#3090ff",
    "#c0c000",
    "#a040ff",
    "#00c0c0",
    "#ff5030",
    "#80ff40",
    "#ffffff",
)


def _free_name(prefix: str, taken) -> str:
    """``prefix<k>`` for the first ``k >= len(taken) + 1`` not in ``taken``."""
    k = len(taken) + 1
    while f"{prefix}{k}" in taken:
        k += 1
    return f"{prefix}{k}"


def _deprecated(old: str, new: str) -> None:
    warnings.warn(f"Project.{old} is deprecated (the Project holds no view state): use {new}",
                  DeprecationWarning, stacklevel=3)


class Project:
    """One video's motion-capture work.

    Parameters
    ----------
    video : VideoSource, path or array
        The footage (anything :func:`fauna_nb.open_video` accepts).
    skeleton : Skeleton, optional
        The model; defaults to :func:`fauna_nb.horse`.
    camera : Camera, optional
        World-to-pixel map; defaults to an orthographic side camera that puts
        the rest model in the middle of the frame, standing near the bottom.
    pipeline : fauna_nb.image.Pipeline, optional
        Preprocessing for tracking; defaults to
        :func:`fauna_nb.image.edge_pipeline`.
    fps : float, optional
        Overrides the video's frame rate.
    name : str
        A name for the project.
    """

    def __init__(
        self,
        video,
        *,
        skeleton: Skeleton | None = None,
        camera: Camera | None = None,
        pipeline=None,
        fps: float | None = None,
        name: str = "project",
    ):
        from .image import edge_pipeline
        from .video import open_video
        from .video.base import VideoSource

        self.video = video if isinstance(video, VideoSource) else open_video(video, fps=fps)
        if skeleton is None:
            from .model.presets import horse

            skeleton = horse()
        check_skeleton(skeleton)
        self.name = str(name)
        self.skeleton = skeleton
        self.pipeline = pipeline if pipeline is not None else edge_pipeline()
        self._processed = self.pipeline.on(self.video)
        self.camera = camera if camera is not None else self.default_camera()
        self.tracks: dict[str, ContourTrack] = {}
        self.anchors: dict = {}  # name -> Anchors
        self.keyframes = None  # KeyFrames or None
        self.motion: Motion | None = None  # the pulled motion
        self.residuals: np.ndarray | None = None  # (n_frames,) px
        self.hidden: dict[str, np.ndarray] = {}  # name -> (n_frames, n_points) bool
        self.pull_settings = None
        self.provenance: list[dict] = []
        self._view: ViewState | None = None  # the widgets' shared view, see fauna_nb.view
        self._observers: list[Callable[[set[str]], None]] = []
        self._edit_marks: dict[str, int] = {}
        self.keypoints: dict = {}  # name -> KeypointTrack
        self.distinct = None  # DistinctFrames or None: work on distinct pictures only
        self._between_done: dict = {}  # name -> span signatures of the last between-keys run

    # ------------------------------------------------------------------ events
    def observe(self, callback: Callable[[set[str]], None]) -> None:
        """Call ``callback(what)`` after every change; ``what`` is a set of words."""
        if not callable(callback):
            raise TypeError("callback must be callable")
        self._observers.append(callback)

    def unobserve(self, callback) -> None:
        """Stop calling ``callback``."""
        self._observers = [c for c in self._observers if c is not callback]

    def _notify(self, *what: str | Event) -> None:
        words = {str(w) for w in what}
        for cb in list(self._observers):
            cb(words)

    # ------------------------------------------------------------------ view (deprecated)
    @property
    def view(self) -> ViewState:
        """Deprecated: the widgets' shared view (:func:`fauna_nb.view.shared_view`)."""
        _deprecated("view", "fauna_nb.view.shared_view(project) or studio.session.view")
        return shared_view(self)

    def reporting_errors(self):
        """Deprecated: :meth:`fauna_nb.view.ViewState.reporting_errors` of the shared view."""
        _deprecated("reporting_errors", "shared_view(project).reporting_errors()")
        return shared_view(self).reporting_errors()

    # ------------------------------------------------------------------ geometry
    @property
    def n_frames(self) -> int:
        """Number of frames of the video."""
        return len(self.video)

    def default_camera(self) -> OrthographicCamera:
        """An orthographic camera showing the rest model centred, feet near the bottom."""
        w, h = self.video.width, self.video.height
        world = rest_world(self.skeleton)
        pts = world[:, :3, 3]
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        size = np.maximum(hi - lo, 1e-6)
        scale = 0.8 * min(w / size[0], h / size[1])
        cx = w / 2 - scale * (lo[0] + hi[0]) / 2
        cy = h * 0.9 + scale * lo[1]
        return OrthographicCamera(scale=float(scale), cx=float(cx), cy=float(cy))

    def set_camera(self, camera: Camera) -> None:
        """Replace the camera."""
        if not isinstance(camera, Camera):
            raise TypeError(f"camera must be a Camera, got {type(camera).__name__}")
        self.camera = camera
        self._notify("camera")

    def check_frame(self, frame: int) -> int:
        """``frame`` as an ``int`` in ``0..n_frames-1``; TypeError/IndexError otherwise."""
        return check_frame_index(frame, self.n_frames, negative=False)

    def _check_frame(self, frame: int | None) -> int:
        """A frame argument: None is the shared view's frame (0 without a view)."""
        if frame is None:
            return self._view.frame if self._view is not None else 0
        return self.check_frame(frame)

    def initial_motion(self) -> Motion:
        """The motion from the key frames alone (rest pose when there are none)."""
        if self.keyframes is None:
            return Motion.rest(self.skeleton, self.n_frames, self.video.fps)
        return self.keyframes.interpolate(self.n_frames, fps=self.video.fps)

    def current_motion(self) -> Motion:
        """The pulled motion when there is one, else the key-frame interpolation."""
        return self.motion if self.motion is not None else self.initial_motion()

    def pose(self, frame: int | None = None) -> Pose:
        """The model's pose in a frame (pulled, else interpolated from key frames)."""
        f = self._check_frame(frame)
        if self.motion is not None:
            return self.motion.pose(f)
        if self.keyframes is None:
            return Pose.rest(self.skeleton)
        keys = self.keyframes
        if f in set(keys.frames.tolist()):
            k = int(np.flatnonzero(keys.frames == f)[0])
            return Pose(keys.rotations[k].copy(), keys.root_translation[k].copy())
        return self.initial_motion().pose(f)

    def world_transforms(self, frame: int | None = None) -> np.ndarray:
        """World transforms ``(n_segments, 4, 4)`` of the model in a frame."""
        return forward_kinematics(self.skeleton, self.pose(frame))

    def projected_skeleton(self, frame: int | None = None):
        """Pixel start and end of every segment axis in a frame: two ``(n_segments, 2)`` arrays."""
        w = self.world_transforms(frame)
        start = w[:, :3, 3]
        end = start + w[:, :3, 2] * self.skeleton.lengths[:, None]
        return self.camera.project(start), self.camera.project(end)

    def projected_anchors(self, frame: int | None = None) -> np.ndarray | None:
        """Pixels ``(n, 2)`` of every anchor (all contours) in the model's pose of a frame."""
        if not self.anchors:
            return None
        w = self.world_transforms(frame)
        pts = [a.world_points(w) for a in self.anchors.values()]
        return self.camera.project(np.concatenate(pts))

    # ------------------------------------------------------------------ images
    def display_image(self, frame: int | None = None, *, layer: Layer | str | None = None
                      ) -> np.ndarray:
        """The image of a frame: RGB ``uint8 (h, w, 3)`` or processed ``uint8 (h, w)``.

        ``layer`` is one of :data:`LAYERS`; by default the shared view's layer.
        """
        f = self._check_frame(frame)
        if layer is None:
            layer = self._view.layer if self._view is not None else Layer.ORIGINAL
        if Layer(layer) is Layer.PROCESSED:
            img = self._processed[f]
            if img.dtype != np.uint8:
                img = np.clip(np.asarray(img, np.float32) * 255.0, 0, 255).astype(np.uint8)
            return img
        return self.video[f]

    def set_pipeline(self, pipeline) -> None:
        """Replace the preprocessing pipeline (its cache starts empty)."""
        from .image import Pipeline

        if not isinstance(pipeline, Pipeline):
            raise TypeError(f"pipeline must be a fauna_nb.image.Pipeline, got {type(pipeline)}")
        self.pipeline = pipeline
        self._processed = pipeline.on(self.video)
        self._notify("pipeline")

    # ------------------------------------------------------------------ view (deprecated)
    def set_frame(self, frame: int) -> None:
        """Deprecated: :meth:`fauna_nb.view.ViewState.set_frame` of the shared view."""
        _deprecated("set_frame", "shared_view(project).set_frame(frame)")
        shared_view(self).set_frame(frame)

    def select(self, name: str | None) -> None:
        """Deprecated: :meth:`fauna_nb.view.ViewState.select` of the shared view."""
        _deprecated("select", "shared_view(project).select(name)")
        shared_view(self).select(name)

    def select_joint(self, name: str | None) -> None:
        """Deprecated: :meth:`fauna_nb.view.ViewState.select_joint` of the shared view."""
        _deprecated("select_joint", "shared_view(project).select_joint(name)")
        shared_view(self).select_joint(name)

    def set_mode(self, mode: str) -> None:
        """Deprecated: :meth:`fauna_nb.view.ViewState.set_mode` (one of :data:`MODES`)."""
        _deprecated("set_mode", "shared_view(project).set_mode(mode)")
        shared_view(self).set_mode(mode)

    def set_layer(self, layer: str) -> None:
        """Deprecated: :meth:`fauna_nb.view.ViewState.set_layer` (one of :data:`LAYERS`)."""
        _deprecated("set_layer", "shared_view(project).set_layer(layer)")
        shared_view(self).set_layer(layer)

    # ------------------------------------------------------------------ contours
    def _track(self, name: str) -> ContourTrack:
        try:
            return self.tracks[name]
        except KeyError:
            raise KeyError(f"no contour named {name!r}; contours: {list(self.tracks)}") from None

    def new_contour(
        self,
        points,
        *,
        name: str | None = None,
        frame: int | None = None,
        closed: bool = False,
        color: str | None = None,
    ) -> ContourTrack:
        """Add a contour drawn in one frame (selected in the shared view, if any).

        Parameters
        ----------
        points : array_like, shape (n, 2)
            Control points in pixels (n >= 2, or 3 when closed).
        name : str, optional
            Unique name; ``"contour1"``, ``"contour2"`` ... by default.
        frame : int, optional
            Frame where it is drawn; the shared view's frame by default.
        """
        f = self._check_frame(frame)
        if name is None:
            name = _free_name("contour", self.tracks)
        if name in self.tracks:
            raise ValueError(f"a contour named {name!r} exists already")
        color = color or PALETTE[len(self.tracks) % len(PALETTE)]
        track = ContourTrack.from_points(name, self.n_frames, f, points, closed=closed, color=color)
        self.tracks[name] = track
        if self._view is not None:
            self._view.contour_added(name)
        self._notify(Event.CONTOURS, Event.SELECTION)
        return track

    def remove_contour(self, name: str) -> ContourTrack:
        """Remove a contour (returned, so it can be put back) and its anchors."""
        track = self.tracks.pop(self._track(name).name)
        self.anchors.pop(name, None)
        self.hidden.pop(name, None)
        if self._view is not None:
            self._view.contour_removed(name)
        self._notify(Event.CONTOURS, Event.ANCHORS, Event.SELECTION)
        return track

    def append_point(self, name: str, xy, *, frame: int | None = None) -> None:
        """Append a control point ``(x, y)`` (pixels) to a contour after its last point."""
        xy = np.asarray(xy, dtype=float)
        if xy.shape != (2,) or not np.all(np.isfinite(xy)):
            raise ValueError(f"a point must be finite (x, y) pixels, got {xy!r}")
        self._edit(name, True, lambda t, fr: t.insert_point(fr, t.n_points - 1, xy), frame)

    def add_point(self, xy, *, name: str | None = None, frame: int | None = None) -> None:
        """Add a point where the user clicked.

        With ``name`` a contour that exists in the frame, the point is appended
        to it (:meth:`append_point`). Otherwise (deprecated: the draft is view
        state) the click goes to the shared view's
        :meth:`~fauna_nb.view.ViewState.add_point`.
        """
        f = self._check_frame(frame)
        if name is not None and self._track(name).has_frame(f):
            self.append_point(name, xy, frame=f)
            return
        _deprecated("add_point without a contour present in the frame",
                    "shared_view(project).add_point(xy) (the draft is view state)")
        view = shared_view(self)
        if view.frame != f:
            view.set_frame(f)
        view.add_point(xy, name=name)

    def move_point(
        self, name: str, index: int, xy, *, frame: int | None = None, record: bool = True
    ) -> None:
        """Move one control point. ``record=False`` during a drag: see :meth:`commit_edit`."""
        self._edit(name, record, lambda t, f: t.move_point(f, index, xy), frame)

    def delete_point(self, name: str, index: int, *, frame: int | None = None) -> None:
        """Delete one control point (from every frame of the contour)."""
        self._edit(name, True, lambda t, f: t.delete_point(f, index), frame)

    def translate_contour(
        self, name: str, dxy, *, frame: int | None = None, record: bool = True
    ) -> None:
        """Move a whole contour rigidly by ``(dx, dy)`` pixels in one frame."""
        self._edit(name, record, lambda t, f: t.translate(f, dxy), frame)

    def rotate_contour(
        self, name: str, angle: float, *, center=None, frame: int | None = None, record: bool = True
    ) -> None:
        """Rotate a whole contour rigidly by ``angle`` radians (about its centroid by default)."""
        self._edit(name, record, lambda t, f: t.rotate(f, angle, center), frame)

    def _edit(self, name: str, record: bool, action, frame) -> None:
        track = self._track(name)
        f = self._check_frame(frame)
        if not record and name not in self._edit_marks:
            self._edit_marks[name] = track.undo_depth
        n_before = track.n_points
        action(track, f)
        if record:
            self._edit_marks.pop(name, None)
        if track.n_points != n_before:
            self._reanchor(name)
        self._notify("contours")

    def _reanchor(self, name: str) -> None:
        """After points were inserted or deleted, anchor the contour again in its
        anchor frame with the same candidates (or drop its anchors when the
        contour is absent there)."""
        self.hidden.pop(name, None)
        old = self.anchors.pop(name, None)
        if old is None or old.n_points == 0:
            return
        frame, candidates = int(old.frame[0]), old.candidates[0]
        if self.tracks[name].has_frame(frame):
            self.anchor(name, frame=frame, candidates=candidates)
        else:
            self._notify("anchors")

    def commit_edit(self, name: str) -> None:
        """Close a drag: the moves since its start become one undo step."""
        mark = self._edit_marks.pop(name, None)
        if mark is not None:
            self._track(name).squash_undo(mark)

    def undo(self, name: str | None = None) -> str | None:
        """Undo the last edit of a contour (by default the one selected in the shared view)."""
        if name is None:
            name = self._view.selected if self._view is not None else None
        if name is None:
            return None
        label = self._track(name).undo()
        self._notify(Event.CONTOURS)
        return label

    def frame_status(self, name: str, frame: int | None = None) -> str:
        """Status name of a contour in a frame (``"USER"``, ``"TRACKED"`` ...)."""
        f = self._check_frame(frame)
        return FrameStatus(int(self._track(name).status[f])).name

    def hidden_points(self, name: str, frame: int | None = None) -> np.ndarray | None:
        """Occlusion mask ``(n_points,)`` of a contour in a frame, when known."""
        f = self._check_frame(frame)
        track = self._track(name)
        if track.occluded.shape[1] and track.occluded[f].any():
            return track.occluded[f]
        return None

    # ------------------------------------------------------------------ tracking
    def track(
        self,
        names: Iterable[str] | None = None,
        *,
        start: int | None = None,
        stop: int | None = None,
        direction: str = "forward",
        predict: str | None = None,
        progress: bool = True,
        should_stop: Callable[[], bool] | None = None,
        between_keys: bool = False,
        keypoints: Iterable[str] | None = None,
        distinct: bool | None = None,
        warn: bool = True,
        **kwargs,
    ):
        """Track contours (and keypoints) through frames (see :func:`fauna_nb.contours.track`).

        Parameters
        ----------
        names : iterable of str, optional
            Contours to track; all by default.
        start, stop : int, optional
            Frame range; ``start`` defaults to the current frame, ``stop`` to
            the end (forward) or the beginning (backward) of the clip.
        direction : {"forward", "backward"}
        predict : {"flow", "copy", "extrapolate", "dense", "model"}, optional
            Default ``"flow"``.
            ``"model"`` places each frame's contours from the pulled model's
            pose extrapolated in time (see :meth:`predict_from_model`).
        between_keys : bool
            Fill every frame between (and beyond) the user's key frames, tracking
            forward from each key frame and backward from the next and blending
            the two (see :func:`fauna_nb.contours.keyframes.track_between_keys`).
            Only spans whose key frames changed since the last such run are
            tracked again. ``start``/``stop``/``direction`` are then ignored.
        keypoints : iterable of str, optional
            Keypoints to track too; default all of :attr:`keypoints` (none when
            there are none). Pass ``[]`` to track contours only.
        distinct : bool, optional
            Step between distinct pictures only (repeated frames get their
            picture's result); default: when :meth:`set_distinct_frames` was called.
        warn : bool
            After tracking, warn (``TrackingQualityWarning``) naming the
            contour- and keypoint-frames that need the user.
        **kwargs
            Contour tracker settings; with ``between_keys`` also
            ``keypoint_options``, ``refine_legs`` (True or options: re-place
            the leg keypoints from the image and the silhouette, see
            :func:`fauna_nb.contours.legs.refine_chains`) and ``masks``
            (the silhouette per frame, for ``refine_legs``).

        Returns
        -------
        TrackResult or BetweenKeysResult
            With ``between_keys`` a :class:`~fauna_nb.contours.keyframes.BetweenKeysResult`.
        """
        from .contours import track as track_contours
        from .contours.quality import warn_attention

        kp_names = list(self.keypoints) if keypoints is None else list(keypoints)
        kps = [self._keypoint(n) for n in kp_names]
        names = (list(self.tracks) if names is None else list(names))
        tracks = [self._track(n) for n in names]
        if not tracks and not kps:
            raise ValueError("there are no contours to track: draw one first")
        use_distinct = (self.distinct is not None) if distinct is None else bool(distinct)
        if use_distinct and self.distinct is None:
            self.set_distinct_frames()
        if between_keys:
            from .contours.keyframes import track_between_keys

            kp_opt = kwargs.pop("keypoint_options", None)
            leg_opt = kwargs.pop("refine_legs", None)  # see contours.legs.refine_chains
            leg_masks = kwargs.pop("masks", None)
            if predict == "model":
                raise ValueError("predict='model' is for forward/backward runs, not "
                                 "between_keys (the key frames already fix both ends)")
            opts = dict(kwargs, predict=predict or "flow")
            done = {n: self._between_done.get(n, set()) for n in names + kp_names}
            result = track_between_keys(
                self.video, tracks + kps, distinct=self.distinct if use_distinct else None,
                edges=self._processed, done=done, contour_options=opts,
                keypoint_options=kp_opt, progress=progress, refine_legs=leg_opt,
                masks=leg_masks)
            self._between_done.update(result.signatures)
            self.provenance.append({"step": "track_between_keys", "contours": names,
                                    "keypoints": kp_names, "distinct": use_distinct,
                                    "skipped_spans": result.skipped})
            self._notify("contours", "keypoints")
            if warn:
                warn_attention(tracks + kps, stacklevel=2)
            return result
        predict = predict or "flow"
        if use_distinct or predict == "model" or not tracks:
            return self._track_stepwise(tracks, kps, start, stop, direction, predict,
                                        use_distinct, progress, warn, kwargs)
        start = self._check_frame(start)
        if stop is None:
            stop = self.n_frames - 1 if direction == "forward" else 0
        frames = range(start, stop + 1) if direction == "forward" else range(start, stop - 1, -1)
        kp_opt = kwargs.pop("keypoint_options", None)
        result = track_contours(
            self.video,
            tracks,
            frames,
            pipeline=self.pipeline,
            predict=predict,
            progress=progress,
            should_stop=should_stop,
            **kwargs,
        )
        self.provenance.append(
            {
                "step": "track",
                "contours": names,
                "start": int(start),
                "stop": int(stop),
                "predict": predict,
            }
        )
        if kps:
            self._track_keypoints_range(kps, frames, kp_opt)
        self._notify("contours", "keypoints")
        if warn:
            warn_attention(tracks + kps, stacklevel=2)
        return result

    def _track_keypoints_range(self, kps, frames, options=None) -> None:
        from .contours.keypoints import track_keypoints

        frames = list(frames)
        for k in kps:
            users = k.user_frames()
            d = 1 if len(frames) < 2 or frames[1] > frames[0] else -1
            if k.has_frame(frames[0]):
                track_keypoints(self.video, k, frames, **(options or {}))
                continue
            before = users[users < frames[0]] if d == 1 else users[users > frames[0]]
            if before.size:
                f0 = int(before[-1] if d == 1 else before[0])
                track_keypoints(self.video, k, range(f0, frames[-1] + d, d), **(options or {}))

    def _track_stepwise(self, tracks, kps, start, stop, direction, predict, use_distinct,
                        progress, warn, kwargs):
        """Forward/backward run over distinct pictures and/or with model prediction."""
        from .contours import Tracker
        from .contours.keyframes import FrameSubset
        from .contours.keypoints import track_keypoints
        from .contours.quality import warn_attention

        n = self.n_frames
        start = self._check_frame(start)
        if stop is None:
            stop = n - 1 if direction == "forward" else 0
        d = 1 if direction == "forward" else -1
        if use_distinct:
            idx, group = self.distinct.first, self.distinct.group
        else:
            idx, group = np.arange(n), np.arange(n)
        g0, g1 = int(group[start]), int(group[stop])
        kp_opt = kwargs.pop("keypoint_options", None)
        if predict == "model":
            self._track_with_model(tracks, range(start, stop + d, d), kwargs, progress)
            result = None
        else:
            sub_v = FrameSubset(self.video, idx)
            sub_e = FrameSubset(self._processed, idx)
            result = None
            if tracks:
                subs = []
                for t in tracks:
                    sub = ContourTrack(t.name, len(idx), closed=t.closed, color=t.color)
                    sub.points = t.points[idx].copy()
                    sub.status = t.status[idx].copy()
                    sub.occluded = t.occluded[idx].copy()
                    for f in t.user_frames():  # a key set on a repeated frame: its picture
                        sub.points[group[f]] = t.points[f]
                        sub.status[group[f]] = FrameStatus.USER
                    subs.append(sub)
                tracker = Tracker(sub_v, edges=sub_e, predict=predict, progress=progress,
                                  **kwargs)
                result = tracker.track(subs, range(g0, g1 + d, d))
                for t, sub in zip(tracks, subs, strict=True):
                    self._write_from_groups(t, sub, group, g0, g1, d)
        for k in kps:
            sub = k.__class__(k.name, len(idx), color=k.color)
            sub.points, sub.status = k.points[idx].copy(), k.status[idx].copy()
            if sub.has_frame(g0):
                track_keypoints(FrameSubset(self.video, idx), sub, range(g0, g1 + d, d),
                                **(kp_opt or {}))
                fr = [j for j in range(n) if (group[j] - g0) * d > 0 and (g1 - group[j]) * d
                      >= 0 and k.status[j] != FrameStatus.USER]
                if fr:
                    gs = group[fr]
                    k._write_frames(fr, sub.points[gs], FrameStatus.TRACKED, "track",
                                    confidence=sub.confidence[gs], fb_error=sub.fb_error[gs],
                                    ncc=sub.ncc[gs])
        self.provenance.append({"step": "track", "contours": [t.name for t in tracks],
                                "keypoints": [k.name for k in kps], "start": int(start),
                                "stop": int(stop), "predict": predict,
                                "distinct": bool(use_distinct)})
        self._notify("contours", "keypoints")
        if warn:
            warn_attention(tracks + kps, stacklevel=3)
        return result

    def _track_with_model(self, tracks, frames, kwargs, progress) -> None:
        """``predict="model"``: the loop track -> pull -> predict, frame by frame.

        For each frame ``f`` of the walk the model's pose is extrapolated in
        time from the two previous frames (constant joint-angle and root
        velocity; the previous pose alone at the start), every anchored vertex
        is projected in that pose and in the previous frame's pose, and each
        contour is predicted as its previous points moved by those projected
        displacements. The contours relax on frame ``f``'s edges, then the
        model is pulled in frame ``f`` alone, which gives the pose the next
        prediction extrapolates from. The pulled poses are kept in
        :attr:`motion`.
        """
        from .capture import pull as pull_model
        from .contours import Tracker

        missing = [t.name for t in tracks if t.name not in self.anchors]
        if missing:
            raise ValueError(f"predict='model' needs anchored contours; not anchored: "
                             f"{missing} (anchor them in a frame first)")
        frames = list(frames)
        if len(frames) < 2:
            return
        d = 1 if frames[1] > frames[0] else -1
        motion = self.current_motion()
        rot = np.array(motion.rotations, dtype=float)
        root = np.array(motion.root_translation, dtype=float)
        names = [n for n in self.tracks if n in self.anchors]
        anchors = self.anchors[names[0]]
        for n in names[1:]:
            anchors = anchors.concat(self.anchors[n])
        sizes = {n: self.tracks[n].n_points for n in names}
        offsets = dict(zip(names, np.cumsum([0] + [sizes[n] for n in names])[:-1], strict=True))

        def project(r, t):
            w = forward_kinematics(self.skeleton, Pose(r, t))
            return self.camera.project(anchors.world_points(w))

        state = {}

        def predictor(f, direction, pred_names, previous):
            proj_f, proj_p = state["pred"], state["prev"]
            out = []
            for name, prev in zip(pred_names, previous, strict=True):
                k = offsets[name]
                disp = proj_f[k:k + sizes[name]] - proj_p[k:k + sizes[name]]
                disp = np.where(np.isfinite(disp), disp, 0.0)
                out.append(prev + disp)
            return out

        opts = dict(kwargs)
        opts.setdefault("progress", False)
        tracker = Tracker(self.video, edges=self._processed, predict=predictor, **opts)
        settings = self.pull_settings
        walked = {frames[0]}
        marks = [t.undo_depth for t in tracks]
        for f in frames[1:]:
            p, p2 = f - d, f - 2 * d
            if p2 in walked and 0 <= p2 < self.n_frames:
                r_pred, t_pred = 2 * rot[p] - rot[p2], 2 * root[p] - root[p2]
            else:
                r_pred, t_pred = rot[p].copy(), root[p].copy()
            state["pred"], state["prev"] = project(r_pred, t_pred), project(rot[p], root[p])
            tracker.track(tracks, [p, f])
            rot[f], root[f] = r_pred, t_pred
            pts = np.concatenate([self.tracks[n].points for n in names], axis=1)
            kw = {"method": "torque", "frames": [f]}
            if settings is not None:
                kw["settings"] = settings
            res = pull_model(self.skeleton, Motion(rot, root, self.video.fps), pts, anchors,
                             self.camera, **kw)
            rot[f] = res.motion.rotations[f]
            root[f] = res.motion.root_translation[f]
            walked.add(f)
        for t, m in zip(tracks, marks, strict=True):  # the whole run is one undo step
            t.squash_undo(m)
        self.motion = Motion(rot, root, self.video.fps)
        self._notify("motion")

    @staticmethod
    def _write_from_groups(t, sub, group, g0, g1, d) -> None:
        """Copy a distinct-picture sub-track's tracked frames to every video frame."""
        fr = [j for j in range(len(group)) if (group[j] - g0) * d > 0
              and (g1 - group[j]) * d >= 0 and t.status[j] != FrameStatus.USER
              and sub.status[group[j]] == FrameStatus.TRACKED]
        # repeats of the starting picture get its contour (COPIED)
        copies = [j for j in np.flatnonzero(group == g0) if t.status[j] == FrameStatus.ABSENT
                  and sub.status[g0] != FrameStatus.ABSENT]
        if not fr and not copies:
            return
        allf = np.array(fr + copies, dtype=int)
        gs = group[allf]
        t._write_frames(allf, sub.points[gs], FrameStatus.TRACKED, sub.occluded[gs], "track")
        t.status[copies] = FrameStatus.COPIED
        for name in ("converged", "iterations", "residual", "edge", "fb_error", "confidence"):
            getattr(t.quality, name)[allf] = getattr(sub.quality, name)[gs]

    # ------------------------------------------------------------------ keypoints
    def _keypoint(self, name: str):
        try:
            return self.keypoints[name]
        except KeyError:
            raise KeyError(f"no keypoint named {name!r}; keypoints: {list(self.keypoints)}"
                           ) from None

    def new_keypoint(self, xy, *, name: str | None = None, frame: int | None = None,
                     color: str | None = None):
        """Add a keypoint placed by the user at ``xy`` (pixels) in ``frame`` (a key frame).

        Returns the new :class:`~fauna_nb.contours.keypoints.KeypointTrack`.
        """
        from .contours.keypoints import KeypointTrack

        f = self._check_frame(frame)
        if name is None:
            name = _free_name("keypoint", self.keypoints)
        if name in self.keypoints or name in self.tracks:
            raise ValueError(f"a contour or keypoint named {name!r} exists already")
        color = color or PALETTE[(len(self.keypoints) + 4) % len(PALETTE)]
        kp = KeypointTrack.from_points(name, self.n_frames, f, xy, color=color)
        self.keypoints[name] = kp
        self._notify("keypoints")
        return kp

    def import_keypoints(self, points, names, *, frames=None) -> list:
        """Key frames of keypoints from labels (e.g. a DeepLabCut file's ``points``).

        Parameters
        ----------
        points : array_like, shape (n_frames, n_keypoints, 2)
            Pixels; NaN where a label is missing.
        names : sequence of str, length n_keypoints
            Keypoint names (existing keypoints get the new key frames).
        frames : iterable of int, optional
            Only these frames become key frames (e.g. every 20th); default every
            labelled frame.

        Returns
        -------
        list of KeypointTrack
        """
        from .contours.keypoints import KeypointTrack

        pts = np.asarray(points, dtype=float)
        names = list(names)
        if pts.ndim != 3 or pts.shape[2] != 2 or pts.shape[1] != len(names):
            raise ValueError(f"points must have shape (n_frames, {len(names)}, 2); "
                             f"got {pts.shape}")
        if pts.shape[0] != self.n_frames:
            raise ValueError(f"points cover {pts.shape[0]} frames; the video has "
                             f"{self.n_frames}")
        fr = range(self.n_frames) if frames is None else [self._check_frame(int(f))
                                                          for f in frames]
        out = []
        for j, name in enumerate(names):
            if name in self.tracks:
                raise ValueError(f"{name!r} is a contour's name")
            kp = self.keypoints.get(name)
            if kp is None:
                kp = KeypointTrack(name, self.n_frames,
                                   color=PALETTE[(len(self.keypoints) + 4) % len(PALETTE)])
                self.keypoints[name] = kp
            for f in fr:
                if np.isfinite(pts[f, j]).all():
                    kp.set_frame(f, pts[f, j])
            out.append(kp)
        self._notify("keypoints")
        return out

    def move_keypoint(self, name: str, xy, *, frame: int | None = None) -> None:
        """Set or correct a keypoint in a frame; the frame becomes a key (``USER``) frame."""
        self._keypoint(name).move_point(self._check_frame(frame), xy)
        self._notify("keypoints")

    def remove_keypoint(self, name: str):
        """Remove a keypoint (returned, so it can be put back)."""
        kp = self.keypoints.pop(self._keypoint(name).name)
        self._between_done.pop(name, None)
        self._notify("keypoints")
        return kp

    def undo_keypoint(self, name: str) -> str | None:
        """Undo the last edit or tracking run of a keypoint."""
        label = self._keypoint(name).undo()
        self._notify("keypoints")
        return label

    def key_frames(self, name: str) -> np.ndarray:
        """The frames where the user set or corrected a contour or keypoint (its key frames)."""
        t = self.keypoints[name] if name in self.keypoints else self._track(name)
        return t.user_frames()

    # ------------------------------------------------------------------ attention
    def needs_attention(self, names: Iterable[str] | None = None, *,
                        min_confidence: float = 0.5):
        """Tracked contour- and keypoint-frames that need the user (a DataFrame).

        See :func:`fauna_nb.contours.quality.needs_attention`: one row per
        (name, frame) with ``kind``, ``reason`` and ``confidence``.
        """
        from .contours.quality import needs_attention

        return needs_attention(self._attention_tracks(names), min_confidence=min_confidence)

    def next_attention_frame(self, frame: int | None = None, *,
                             names: Iterable[str] | None = None,
                             min_confidence: float = 0.5) -> int | None:
        """The next frame after ``frame`` (default: the current one) that needs the user.

        Wraps around to the start; None when no frame needs attention.
        """
        from .contours.quality import next_attention_frame

        f = self._check_frame(frame)
        return next_attention_frame(self._attention_tracks(names), f,
                                    min_confidence=min_confidence)

    def _attention_tracks(self, names):
        if names is None:
            return list(self.tracks.values()) + list(self.keypoints.values())
        return [self.keypoints[n] if n in self.keypoints else self._track(n) for n in names]

    # ------------------------------------------------------------------ repeated frames
    def set_distinct_frames(self, threshold: float | None = 10.0):
        """Work on distinct pictures only (track, pull, tabulate); None switches it off.

        Returns the :class:`~fauna_nb.video.distinct.DistinctFrames` (or None).
        """
        if threshold is None:
            self.distinct = None
        else:
            from .video.distinct import distinct_frames

            self.distinct = distinct_frames(self.video, threshold)
        self._notify("frames")
        return self.distinct

    # ------------------------------------------------------------------ model
    def set_skeleton(self, skeleton: Skeleton) -> None:
        """Replace the model (e.g. after rescaling). Key frames and motion are kept
        when the new skeleton has the same segments; anchors are kept (re-anchor
        to follow the new geometry)."""
        check_skeleton(skeleton)
        if skeleton.names != self.skeleton.names:
            self.keyframes = None
            self.motion = None
            self.anchors.clear()
        self.skeleton = skeleton
        self._notify("skeleton", "motion", "anchors")

    def rescale(
        self,
        *,
        withers_height: float | None = None,
        unit: str = "m",
        conformation: str | None = None,
    ) -> Skeleton:
        """Rescale the model to the subject (conformation preset and/or withers height)."""
        from .model import geometry

        sk = self.skeleton
        if conformation is not None:
            sk = geometry.apply_conformation(sk, conformation)
        if withers_height is not None:
            sk = geometry.scale_to_withers(sk, withers_height, unit=unit)
        self.set_skeleton(sk)
        return sk

    def set_keyframe(self, frame: int | None = None, pose: Pose | None = None) -> None:
        """Make the model's pose in a frame a key frame (the current pose by default)."""
        from .capture.keyframes import KeyFrames

        f = self._check_frame(frame)
        pose = pose if pose is not None else self.pose(f)
        if pose.n_segments != self.skeleton.n_segments:
            raise ValueError(
                f"pose has {pose.n_segments} segments, the model has {self.skeleton.n_segments}"
            )
        if self.keyframes is None:
            self.keyframes = KeyFrames(
                [f], pose.rotations[None], pose.root_translation[None], self.skeleton.euler_sequence
            )
        else:
            self.keyframes = self.keyframes.with_pose(f, pose)
        self.motion = None
        self._notify("keyframes", "motion")

    def set_joint_angle(
        self, segment: str, axis: int, value: float, *, frame: int | None = None
    ) -> None:
        """Set one joint angle (radians) in a frame and make that frame a key frame.

        The value is clipped to the joint's limits when the segment has any.
        """
        f = self._check_frame(frame)
        if axis not in (0, 1, 2):
            raise ValueError(f"axis must be 0, 1 or 2 (Euler component), got {axis!r}")
        pose = self.pose(f).copy()
        i = self.skeleton.index(segment)
        pose.rotations[i, axis] = float(value)
        limits = self.skeleton.segments[i].limits
        if limits is not None:
            pose.rotations[i] = limits.project(pose.rotations[i], self.skeleton.euler_sequence)
        self.set_keyframe(f, pose)

    def set_root(self, translation=None, rotation=None, *, frame: int | None = None) -> None:
        """Set the root translation (m) and/or rotation (Euler, rad) in a frame (a key frame)."""
        f = self._check_frame(frame)
        pose = self.pose(f).copy()
        if translation is not None:
            pose.root_translation[:] = np.asarray(translation, dtype=float)
        if rotation is not None:
            pose.rotations[0] = np.asarray(rotation, dtype=float)
        self.set_keyframe(f, pose)

    def fit_keyframe(self, targets: dict, *, frame: int | None = None,
                     fit_camera: bool = False, limits: bool = True) -> Pose:
        """Set a key frame by fitting the model to pixel positions the user clicked.

        Parameters
        ----------
        targets : dict
            Landmark or segment name (its joint) -> ``(x, y)`` pixels, e.g.
            ``{"withers": (455, 190), "RF_fetlock": (612, 395)}``.
        frame : int, optional
            The frame (current by default).
        fit_camera : bool
            Also fit the orthographic camera's scale and offset to the targets
            first (see :func:`fauna_nb.capture.fit.fit_camera`).
        limits : bool
            Keep joints within their limits.

        Returns
        -------
        Pose
            The fitted pose, now a key frame.
        """
        from .capture.fit import fit_camera as fit_camera_to
        from .capture.fit import fit_pose

        f = self._check_frame(frame)
        pose = self.pose(f)
        if fit_camera:
            self.set_camera(fit_camera_to(self.skeleton, pose, targets))
        pose = fit_pose(self.skeleton, pose, self.camera, targets, limits=limits)
        self.set_keyframe(f, pose)
        return pose

    def fit_keyframe_multistart(self, targets: dict, *, frame: int | None = None,
                                fit_camera: bool = True, proportions=False,
                                limits: bool = True, warn_px: float | None = 5.0, **kwargs):
        """Set a key frame with :func:`fauna_nb.capture.fit.fit_keyframe` (several starts).

        Camera and pose are fitted together from the gait library's poses;
        with ``proportions`` the supersegment lengths too, and the project's
        skeleton becomes the fitted one. The camera is replaced when
        ``fit_camera``.

        Returns
        -------
        KeyframeFit
            With per-landmark ``residuals`` (pixels); a
            :class:`~fauna_nb.capture.fit.FitWarning` names landmarks further
            than ``warn_px``.
        """
        from .capture.fit import fit_keyframe

        f = self._check_frame(frame)
        given = self.pose(f) if self.keyframes is not None else None
        fit = fit_keyframe(self.skeleton, targets, camera=self.camera if not fit_camera
                           else None, pose=given, fit_camera=fit_camera,
                           proportions=proportions, limits=limits, warn_px=warn_px, **kwargs)
        if proportions:
            self.set_skeleton(fit.skeleton)
        if fit_camera:
            self.set_camera(fit.camera)
        self.set_keyframe(f, fit.pose)
        return fit

    def overlay(self, frames=None, *, truth=None, path=None, ncols: int = 4,
                contours: bool = True, panel_width: float = 3.2, suptitle=None):
        """Frames with the tracked contours and the projected skeleton (a contact sheet).

        Parameters
        ----------
        frames : int or sequence of int, optional
            Frames to draw (default: the current frame).
        truth : mapping frame -> (mapping name -> (x, y)), optional
            Landmark annotations to mark per frame, each joined to the model's
            point of that name.
        path : str or os.PathLike, optional
            Write a PNG there (the figure is closed) and return the path.
        ncols : int
        contours : bool
            Draw the contours present in each frame.
        panel_width : float
        suptitle : str, optional

        Returns
        -------
        matplotlib.figure.Figure or pathlib.Path
        """
        from .capture.overlay import contact_sheet

        if frames is None:
            frames = [self._check_frame(None)]
        elif np.isscalar(frames):
            frames = [int(frames)]
        frames = [self._check_frame(int(f)) for f in frames]
        images = [np.asarray(self.video[f]) for f in frames]
        poses = [self.pose(f) for f in frames]
        conts = None
        if contours:
            conts = [{n: t.points[f] for n, t in self.tracks.items() if t.has_frame(f)}
                     for f in frames]
        tr = None if truth is None else [truth.get(f) for f in frames]
        return contact_sheet(images, skeleton=self.skeleton, poses=poses, camera=self.camera,
                             contours=conts, truth=tr, titles=[f"frame {f}" for f in frames],
                             ncols=ncols, panel_width=panel_width, path=path,
                             suptitle=suptitle)

    def keyframe_frames(self) -> list[int]:
        """Frames that are model key frames."""
        return [] if self.keyframes is None else self.keyframes.frames.tolist()

    def anchor_frames(self) -> list[int]:
        """Frames in which some contour was anchored."""
        frames: set[int] = set()
        for a in self.anchors.values():
            frames.update(int(f) for f in np.unique(a.frame))
        return sorted(frames)

    # ------------------------------------------------------------------ capture
    def anchor(self, name: str, *, frame: int | None = None, candidates="all") -> None:
        """Anchor a contour's vertices to the model in a frame.

        Parameters
        ----------
        name : str
            The contour.
        frame : int, optional
            Anchor frame (current frame by default); the contour must exist
            there and the model should be aligned with the image there
            (usually a key frame).
        candidates : str or sequence of str
            ``"all"``, ``"supersegment:NAME"``, ``"segment:NAME"`` or
            ``"world"`` (see :func:`fauna_nb.capture.anchors.anchor_points`).
        """
        from .capture.anchors import anchor_points

        f = self._check_frame(frame)
        track = self._track(name)
        if not track.has_frame(f):
            raise ValueError(f"contour {name!r} is absent in frame {f}: draw or track it there")
        self.anchors[name] = anchor_points(
            self.skeleton,
            self.pose(f),
            track.points[f],
            self.camera,
            candidates=candidates,
            supersegments=self._supersegment_map(),
            frame=f,
        )
        self._notify("anchors")

    def _supersegment_map(self) -> dict:
        from .model.supersegments import auto_supersegments

        return {s.name: s.segments for s in auto_supersegments(self.skeleton)}

    def pull(self, *, method: str = "torque", frames=None, settings=None,
             distinct: bool | None = None):
        """Pull the model to the anchored contours in every frame.

        Returns the :class:`fauna_nb.capture.PullResult`; the project's
        :attr:`motion`, :attr:`residuals` and :attr:`hidden` are updated.

        With ``distinct`` (default: when :meth:`set_distinct_frames` was
        called) and no ``frames``, only the first frame of each distinct
        picture is pulled (outward from the anchor frame) and its pose is
        copied to the picture's repeated frames.
        """
        use_distinct = (self.distinct is not None) if distinct is None else bool(distinct)
        if use_distinct and frames is None:
            if self.distinct is None:
                self.set_distinct_frames()
            first = np.asarray(self.distinct.first)
            af = self.anchor_frames()
            fa = af[0] if af else 0
            frames = np.concatenate([first[first > fa], first[first < fa][::-1]])
            result = self.pull(method=method, frames=frames, settings=settings,
                               distinct=False)
            rep = first[np.asarray(self.distinct.group)]
            m = self.motion
            self.motion = Motion(m.rotations[rep], m.root_translation[rep], m.fps)
            if self.residuals is not None and len(self.residuals) == self.n_frames:
                self.residuals = self.residuals[rep]
            self._notify("motion")
            return result
        from .capture import pull as pull_model

        names = [n for n in self.tracks if n in self.anchors]
        if not names:
            raise ValueError("no contour is anchored: anchor at least one contour first")
        tracks = np.concatenate([self.tracks[n].points for n in names], axis=1)
        anchors = self.anchors[names[0]]
        for n in names[1:]:
            anchors = anchors.concat(self.anchors[n])
        settings = settings if settings is not None else self.pull_settings
        kwargs = {"method": method, "frames": frames}
        if settings is not None:
            kwargs["settings"] = settings
        result = pull_model(
            self.skeleton, self.initial_motion(), tracks, anchors, self.camera, **kwargs
        )
        self.motion = result.motion
        self.residuals = np.asarray(result.residuals)
        k = 0
        for n in names:
            m = self.tracks[n].n_points
            self.hidden[n] = np.asarray(result.hidden)[:, k : k + m]
            k += m
        self.provenance.append({"step": "pull", "method": method, "contours": names})
        self._notify("motion")
        return result

    def motion_table(self, *, frames=None, distinct: bool | None = None, times: str = "uniform",
                     **kwargs):
        """The motion as a DataFrame (see :func:`fauna_nb.motion.motion_to_dataframe`).

        Parameters
        ----------
        frames : slice, range or sequence of int, optional
            Rows to keep (all frames by default).
        distinct : bool, optional
            One row per distinct picture (its first frame), with the picture's
            true time in the ``time`` column (see
            :meth:`~fauna_nb.video.distinct.DistinctFrames.times` and ``times``);
            default: when :meth:`set_distinct_frames` was called.
        times : {"uniform", "first", "centre"}
            How a distinct picture's time is taken.
        **kwargs
            Passed to :func:`~fauna_nb.motion.motion_to_dataframe`.
        """
        from .motion import motion_to_dataframe

        kf = np.zeros(self.n_frames, bool)
        kf[self.keyframe_frames()] = True
        af = np.zeros(self.n_frames, bool)
        af[self.anchor_frames()] = True
        flags = {"key_frame": kf, "anchor_frame": af}
        df = motion_to_dataframe(
            self.skeleton, self.current_motion(), residuals=self.residuals, flags=flags, **kwargs
        )
        df.attrs.setdefault("provenance", [])
        df.attrs["provenance"] = list(self.provenance) + list(df.attrs["provenance"])
        use_distinct = (self.distinct is not None) if distinct is None else bool(distinct)
        if use_distinct:
            if self.distinct is None:
                self.set_distinct_frames()
            first = np.asarray(self.distinct.first)
            t = self.distinct.times(times)
            df = df.loc[first].copy()
            if ("time", "", "") in df.columns:
                df[("time", "", "")] = t
            df.attrs["distinct_frames"] = {"threshold": self.distinct.threshold,
                                           "times": times}
        if frames is not None:
            keep = np.arange(self.n_frames)[frames] if isinstance(frames, slice) else frames
            df = df.loc[[f for f in keep if f in df.index]] if use_distinct else df.loc[list(keep)]
        return df

    # ------------------------------------------------------------------ files
    def video_reference(self) -> dict:
        """Path, checksum, frame count, fps and size of the video (for project files)."""
        v = self.video
        ref = {
            "n_frames": len(v),
            "fps": float(v.fps),
            "width": v.width,
            "height": v.height,
            "path": None,
            "checksum": None,
        }
        if v.path is not None:
            p = Path(v.path)
            ref["path"] = str(p)
            ref["checksum"] = file_checksum(p)
        return ref

    def save(self, path, *, overwrite: bool = False) -> Path:
        """Save the whole project to one file (see :mod:`fauna_nb.project_io`)."""
        from .project_io import save_project

        return save_project(self, path, overwrite=overwrite)

    @classmethod
    def load(cls, path, *, video=None) -> Project:
        """Load a project file; ``video`` overrides the recorded video path."""
        from .project_io import load_project

        return load_project(path, video=video, project_class=cls)

    def autosave(self, path, *, interval_s: float = 60.0):
        """Start saving to ``path`` every ``interval_s`` seconds; returns the autosaver
        (call ``.stop()``). Each save replaces the previous autosave atomically."""
        from .io.project_file import Autosaver

        saver = Autosaver(lambda: self.save(path, overwrite=True), interval_s)
        saver.start()
        return saver

    def __repr__(self) -> str:
        return (
            f"Project({self.name!r}, {self.n_frames} frames, {len(self.tracks)} contours, "
            f"{len(self.anchors)} anchored, skeleton={self.skeleton.name!r})"
        )
