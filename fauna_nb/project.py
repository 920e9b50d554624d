"""The Project: one video's work, tied together.

A :class:`Project` holds the video, its preprocessing pipeline, the contours
(one :class:`~fauna_nb.contours.ContourTrack` each), the skeleton and camera,
the anchors, the model key frames, the pulled motion and its residuals. It
orchestrates the pure functions of the other modules; it does no maths of its
own.

Every action of the widgets is a method here, so everything done with the
mouse can also be done from a notebook cell. Widgets subscribe with
:meth:`Project.observe` and are told which parts changed (a set of words such
as ``{"frame"}`` or ``{"contours"}``); they hold no state of their own. The
view state they share (current frame, selected contour and joint, editing
mode, displayed layer, the contour being drawn, the errors raised in
callbacks) lives in :attr:`Project.view`.
"""

from __future__ import annotations

import contextlib
import hashlib
import traceback
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .capture.camera import Camera, OrthographicCamera
from .contours import ContourTrack
from .contours.track import FrameStatus
from .model.kinematics import forward_kinematics
from .model.motion import Motion, Pose
from .model.skeleton import Skeleton
from .model.validation import check_skeleton

__all__ = ["Project", "ViewState", "MODES", "LAYERS"]

#: editing modes of the frame canvas
MODES = ("add", "edit", "rotate", "delete", "pan")
#: displayed image layers
LAYERS = ("original", "processed")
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
SCHEMA_VERSION = 1


@dataclass
class ViewState:
    """What the widgets share: current frame, selection, mode, layer, draft, errors."""

    frame: int = 0
    selected: str | None = None
    joint: str | None = None
    mode: str = "add"
    layer: str = "original"
    draft: list = field(default_factory=list)
    errors: list = field(default_factory=list)


def _file_checksum(path: Path, chunk: int = 1 << 20) -> str:
    """SHA-256 of the first and last MiB of a file plus its size (fast for large videos).

    For a folder (an image sequence) it hashes the sorted names and sizes of
    its files instead.
    """
    path = Path(path)
    if path.is_dir():
        h = hashlib.sha256()
        for f in sorted(p for p in path.iterdir() if p.is_file()):
            h.update(f"{f.name}:{f.stat().st_size};".encode())
        return "sha256-listing:" + h.hexdigest()
    size = path.stat().st_size
    h = hashlib.sha256(str(size).encode())
    with open(path, "rb") as f:
        h.update(f.read(chunk))
        if size > 2 * chunk:
            f.seek(size - chunk)
            h.update(f.read(chunk))
    return "sha256-ends:" + h.hexdigest()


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
        self.view = ViewState()
        self._observers: list[Callable[[set[str]], None]] = []
        self._edit_marks: dict[str, int] = {}

    # ------------------------------------------------------------------ events
    def observe(self, callback: Callable[[set[str]], None]) -> None:
        """Call ``callback(what)`` after every change; ``what`` is a set of words."""
        if not callable(callback):
            raise TypeError("callback must be callable")
        self._observers.append(callback)

    def unobserve(self, callback) -> None:
        """Stop calling ``callback``."""
        self._observers = [c for c in self._observers if c is not callback]

    def _notify(self, *what: str) -> None:
        words = set(what)
        for cb in list(self._observers):
            cb(words)

    @contextlib.contextmanager
    def reporting_errors(self):
        """Run a widget callback; an exception is recorded in ``view.errors`` and shown.

        Widgets wrap every callback in this, so a mistake (a bad click, a
        failed tracking run) appears in the app instead of vanishing in the
        kernel log. The error is also kept, with its traceback, in
        ``view.errors``.
        """
        try:
            yield
        except Exception as exc:  # noqa: BLE001 - shown to the user, not swallowed
            self.view.errors.append(f"{type(exc).__name__}: {exc}")
            self.view.errors[:] = self.view.errors[-20:]
            self._last_traceback = traceback.format_exc()
            self._notify("errors")

    # ------------------------------------------------------------------ geometry
    @property
    def n_frames(self) -> int:
        """Number of frames of the video."""
        return len(self.video)

    def default_camera(self) -> OrthographicCamera:
        """An orthographic camera showing the rest model centred, feet near the bottom."""
        w, h = self.video.width, self.video.height
        world = forward_kinematics(self.skeleton, Pose.rest(self.skeleton))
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

    def _check_frame(self, frame: int | None) -> int:
        if frame is None:
            return self.view.frame
        if isinstance(frame, bool) or not isinstance(frame, (int, np.integer)):
            raise TypeError(f"frame must be an integer, got {type(frame).__name__}")
        if not 0 <= frame < self.n_frames:
            raise IndexError(f"frame {frame} is out of range 0..{self.n_frames - 1}")
        return int(frame)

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
    def display_image(self, frame: int | None = None) -> np.ndarray:
        """The image shown for a frame: RGB ``uint8 (h, w, 3)`` or processed ``uint8 (h, w)``."""
        f = self._check_frame(frame)
        if self.view.layer == "processed":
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

    # ------------------------------------------------------------------ view
    def set_frame(self, frame: int) -> None:
        """Make ``frame`` the current frame."""
        f = self._check_frame(frame)
        if f != self.view.frame:
            self.view.frame = f
            self.view.draft.clear()
            self._notify("frame")

    def select(self, name: str | None) -> None:
        """Select a contour by name (None: nothing selected, the next click starts a new one)."""
        if name is not None:
            self._track(name)
        self.view.selected = name
        self.view.draft.clear()
        self._notify("selection")

    def select_joint(self, name: str | None) -> None:
        """Select a model segment (for posing)."""
        if name is not None:
            self.skeleton.index(name)
        self.view.joint = name
        self._notify("selection_joint")

    def set_mode(self, mode: str) -> None:
        """Editing mode of the canvas: one of :data:`MODES`."""
        if mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
        self.view.mode = mode
        self.view.draft.clear()
        self._notify("mode")

    def set_layer(self, layer: str) -> None:
        """Show the original frames or the preprocessed ones: one of :data:`LAYERS`."""
        if layer not in LAYERS:
            raise ValueError(f"layer must be one of {LAYERS}, got {layer!r}")
        self.view.layer = layer
        self._notify("layer")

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
        """Add a contour drawn in one frame and select it.

        Parameters
        ----------
        points : array_like, shape (n, 2)
            Control points in pixels (n >= 2, or 3 when closed).
        name : str, optional
            Unique name; ``"contour1"``, ``"contour2"`` ... by default.
        frame : int, optional
            Frame where it is drawn; the current frame by default.
        """
        f = self._check_frame(frame)
        if name is None:
            k = len(self.tracks) + 1
            while f"contour{k}" in self.tracks:
                k += 1
            name = f"contour{k}"
        if name in self.tracks:
            raise ValueError(f"a contour named {name!r} exists already")
        color = color or PALETTE[len(self.tracks) % len(PALETTE)]
        track = ContourTrack.from_points(name, self.n_frames, f, points, closed=closed, color=color)
        self.tracks[name] = track
        self.view.selected = name
        self.view.draft.clear()
        self._notify("contours", "selection")
        return track

    def remove_contour(self, name: str) -> ContourTrack:
        """Remove a contour (returned, so it can be put back) and its anchors."""
        track = self.tracks.pop(self._track(name).name)
        self.anchors.pop(name, None)
        self.hidden.pop(name, None)
        if self.view.selected == name:
            self.view.selected = None
        self._notify("contours", "anchors", "selection")
        return track

    def add_point(self, xy, *, name: str | None = None, frame: int | None = None) -> None:
        """Add a point where the user clicked.

        With a contour selected that exists in the frame, the point is
        appended to it (after its last point). Otherwise the point starts a
        draft; the second draft point creates a new contour.
        """
        f = self._check_frame(frame)
        xy = np.asarray(xy, dtype=float)
        if xy.shape != (2,) or not np.all(np.isfinite(xy)):
            raise ValueError(f"a point must be finite (x, y) pixels, got {xy!r}")
        name = name if name is not None else self.view.selected
        if name is not None and self._track(name).has_frame(f):
            self._edit(name, True, lambda t, fr: t.insert_point(fr, t.n_points - 1, xy), f)
            return
        self.view.draft.append(xy.tolist())
        if len(self.view.draft) >= 2:
            self.new_contour(np.array(self.view.draft), frame=f)
        else:
            self._notify("draft")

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
        """Undo the last edit of a contour (the selected one by default)."""
        name = name if name is not None else self.view.selected
        if name is None:
            return None
        label = self._track(name).undo()
        self._notify("contours")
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
        predict: str = "flow",
        progress: bool = True,
        should_stop: Callable[[], bool] | None = None,
        **kwargs,
    ):
        """Track contours through frames (see :func:`fauna_nb.contours.track`).

        Parameters
        ----------
        names : iterable of str, optional
            Contours to track; all by default.
        start, stop : int, optional
            Frame range; ``start`` defaults to the current frame, ``stop`` to
            the end (forward) or the beginning (backward) of the clip.
        direction : {"forward", "backward"}
        predict : {"flow", "copy", "extrapolate"}
        """
        from .contours import track as track_contours

        names = list(self.tracks) if names is None else list(names)
        tracks = [self._track(n) for n in names]
        if not tracks:
            raise ValueError("there are no contours to track: draw one first")
        start = self.view.frame if start is None else self._check_frame(start)
        if stop is None:
            stop = self.n_frames - 1 if direction == "forward" else 0
        frames = range(start, stop + 1) if direction == "forward" else range(start, stop - 1, -1)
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
        self._notify("contours")
        return result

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
            frames = [self.view.frame]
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

    def pull(self, *, method: str = "torque", frames=None, settings=None):
        """Pull the model to the anchored contours in every frame.

        Returns the :class:`fauna_nb.capture.PullResult`; the project's
        :attr:`motion`, :attr:`residuals` and :attr:`hidden` are updated.
        """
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
        hidden = getattr(result, "hidden", None)
        if hidden is not None:
            k = 0
            for n in names:
                m = self.tracks[n].n_points
                self.hidden[n] = np.asarray(hidden)[:, k : k + m]
                k += m
        self.provenance.append({"step": "pull", "method": method, "contours": names})
        self._notify("motion")
        return result

    def motion_table(self, *, frames=None, **kwargs):
        """The motion as a DataFrame (see :func:`fauna_nb.motion.motion_to_dataframe`).

        Parameters
        ----------
        frames : slice, range or sequence of int, optional
            Rows to keep (all frames by default).
        **kwargs
            Passed to :func:`~fauna_nb.motion.motion_to_dataframe`.
        """
        from .motion import motion_to_dataframe

        flags = None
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
        if frames is not None:
            keep = np.arange(self.n_frames)[frames] if isinstance(frames, slice) else frames
            df = df.loc[list(keep)]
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
            ref["checksum"] = _file_checksum(p)
        return ref

    def save(self, path, *, overwrite: bool = False) -> Path:
        """Save the whole project to one file (see :mod:`fauna_nb.project_io`)."""
        from .project_io import save_project

        return save_project(self, path, overwrite=overwrite)

    @classmethod
    def load(cls, path, *, video=None) -> Project:
        """Load a project file; ``video`` overrides the recorded video path."""
        from .project_io import load_project

        return load_project(path, video=video)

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
