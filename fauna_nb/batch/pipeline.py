"""What one item does: track -> pull -> motion table -> gait events and strides.

:func:`process_item` writes the item's outputs into a folder it is given (the
temporary folder of :class:`~fauna_nb.batch.store.ItemFolder`) and returns
the report. Two kinds of item (see :mod:`fauna_nb.batch.manifest`):

* **project**: the project file is loaded (its video must be found, see
  :func:`fauna_nb.project_io.load_project`); its contours are tracked from
  the first key frame of the window forward to the window's end and back to
  its start, contours without anchors are anchored in that key frame to the
  whole model, and the model is pulled in every other frame of the window.
* **keypoints**: the DeepLabCut tracks are the tracking; each bodypart is
  anchored, in the anchor frame, to the model segment of the same name or the
  one the ``map`` setting gives (the rule of ``fauna-nb pull``), and the
  model is pulled frame by frame, each frame starting from its pulled
  neighbour. The keypoint pull below is a
  private adapter of the command line's ``pull`` for use without the CLI.

Gait: hoof trajectories are the skeleton's ``<limb>_toe`` landmarks when it
has them, else the distal end of the ``<limb>_coffin`` segment (or its BVH end
site); :func:`fauna_nb.motion.detect_hoof_events` and
:func:`fauna_nb.motion.compute_stride_table` do the rest, in the image plane
(world X-Y: the depth of a monocular pull is poorly determined, and its drift
would break stances into pieces; ``z`` of the events is 0). Skeletons without
equine limbs get empty event and stride tables and a warning.
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["OUTPUTS", "hoof_trajectories", "process_item"]

#: Files every item writes (project items also write ``project.fauna``).
OUTPUTS = ("motion.parquet", "events.parquet", "strides.parquet", "motion.bvh", "report.json")

_LIMBS = ("LF", "RF", "LH", "RH")


class _Clock:
    def __init__(self):
        self.t = time.perf_counter()
        self.timings: dict[str, float] = {}

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.timings[name] = round(now - self.t, 6)
        self.t = now


def _call(hook, item, stage: str, attempt: int, folder: Path) -> None:
    if hook is not None:
        hook(item, stage, attempt, folder)


def hoof_trajectories(skeleton, motion) -> dict:
    """World hoof trajectories ``limb -> (n_frames, 3)`` (metres) of an equine skeleton.

    The ``<limb>_toe`` landmark when the skeleton has it, else the distal end
    of ``<limb>_coffin``, else the joint of ``<limb>_coffin_end`` (a BVH end
    site). Limbs without any of these are left out.
    """
    from fauna_nb.model.kinematics import forward_kinematics
    from fauna_nb.motion.table import compute_landmark_positions

    marks = skeleton.metadata.get("landmarks") if isinstance(skeleton.metadata, dict) else None
    marks = marks or {}
    world = None
    out = {}
    for limb in _LIMBS:
        if f"{limb}_toe" in marks:
            _, pos = compute_landmark_positions(skeleton, motion, names=[f"{limb}_toe"])
            out[limb] = pos[:, 0]
            continue
        if world is None:
            world = forward_kinematics(skeleton, motion)
        name = f"{limb}_coffin"
        if name in skeleton:
            i = skeleton.index(name)
            length = skeleton.segments[i].length
            out[limb] = world[:, i, :3, 3] + world[:, i, :3, 2] * length
        elif f"{name}_end" in skeleton:
            out[limb] = world[:, skeleton.index(f"{name}_end"), :3, 3]
    return out


def _gait_tables(skeleton, motion, first_frame: int, fps: float, warn: list):
    from fauna_nb.motion import compute_stride_table, detect_hoof_events

    # a monocular pull leaves the depth (world Z) poorly determined: its drift would break
    # stances into pieces, so events and strides are measured in the image plane (X-Y)
    traj = {k: v * np.array([1.0, 1.0, 0.0]) for k, v in
            hoof_trajectories(skeleton, motion).items()}
    if len(traj) < 4:
        warn.append(f"the skeleton {skeleton.name!r} has hooves for {sorted(traj)} only "
                    "(expected LF, RF, LH, RH): no gait events")
        traj = {}
    if traj:
        ev = detect_hoof_events(traj, fs=fps)
    else:
        ev = pd.DataFrame({"limb": pd.Series(dtype=str), "event": pd.Series(dtype=str),
                           **{c: pd.Series(dtype=float) for c in ("frame", "time", "x", "y",
                                                                   "z")}})
        ev.attrs = {"fps": fps}
    ev["frame"] = ev["frame"] + first_frame
    ev["time"] = ev["frame"] / fps
    strides = compute_stride_table(ev, fs=fps)
    if traj and strides.empty:
        warn.append("no complete stride (two hoof-on events of one limb) in the window")
    return ev, strides


def _write_tables(folder: Path, df, events, strides) -> None:
    from fauna_nb.io.tables import write_table

    write_table(df, folder / "motion.parquet")
    ev = events.copy()
    ev.attrs = {"fps": float(events.attrs.get("fps", np.nan))}
    ev.to_parquet(folder / "events.parquet", index=False)
    st = strides.reset_index()
    st.attrs = {"fps": float(strides.attrs.get("fps", np.nan)),
                "units": dict(strides.attrs.get("units", {}))}
    st.to_parquet(folder / "strides.parquet", index=False)


def _stride_summary(strides) -> dict:
    out = {"n_strides": int(len(strides))}
    for col in ("duty_factor", "stride_length", "duration", "speed"):
        v = strides[col].to_numpy(dtype=float) if len(strides) else np.array([])
        v = v[np.isfinite(v)]
        out[f"mean_{col}"] = float(v.mean()) if v.size else None
    return out


def _residual_summary(residuals, frames) -> dict:
    r = np.asarray(residuals, dtype=float)[np.asarray(frames, dtype=np.intp)]
    r = r[np.isfinite(r)]
    return {"mean_px": float(r.mean()) if r.size else None,
            "max_px": float(r.max()) if r.size else None, "frames": int(r.size)}


def _window(settings: dict, n_total: int, what: str) -> tuple[int, int]:
    first = int(settings.get("first_frame", 0))
    n = int(settings.get("frames", n_total - first))
    if not (0 <= first and n >= 2 and first + n <= n_total):
        raise ValueError(
            f"frames {first}..{first + n - 1} (first_frame={first}, frames={n}) are outside "
            f"the {what}'s 0..{n_total - 1}"
        )
    return first, n


def _pull_settings(settings: dict, base=None, **fields):
    from fauna_nb.capture import PullSettings

    ps = base if base is not None else PullSettings(**fields)
    if base is not None and fields:
        ps = ps.replace(**fields)
    if "iterations" in settings:
        ps = ps.replace(n_iterations=int(settings["iterations"]),
                        lsq_iterations=int(settings["iterations"]))
    return ps


# ---------------------------------------------------------------- keypoint items
def _camera(settings: dict, video):
    from fauna_nb.capture import OrthographicCamera, PerspectiveCamera

    cx = settings.get("center_x", video.width / 2 if video is not None else None)
    cy = settings.get("center_y", video.height / 2 if video is not None else None)
    if settings.get("camera", "ortho") == "ortho":
        return OrthographicCamera(float(settings["scale"]), float(cx), float(cy))
    return PerspectiveCamera(float(settings["focal"]), float(cx), float(cy),
                             float(settings["distance"]))


def _keypoint_item(item, folder: Path, clock: _Clock, warn: list, hook, attempt) -> dict:
    from fauna_nb.capture import pull_keypoints
    from fauna_nb.io.bvh import read_bvh, write_bvh
    from fauna_nb.io.dlc import read_dlc
    from fauna_nb.motion import motion_to_dataframe

    s = item.settings
    bvh_scale = float(s.get("bvh_scale", 1.0))
    skeleton, model_motion = read_bvh(item.inputs["model"], scale=bvh_scale)
    tracks = read_dlc(item.inputs["keypoints"], likelihood_threshold=s.get("likelihood", 0.6))
    video = None
    if "video" in item.inputs:
        from fauna_nb.video import open_video

        video = open_video(item.inputs["video"])
        if len(video) != tracks.n_frames:
            warn.append(f"the video has {len(video)} frames, the keypoints {tracks.n_frames}")
    camera = _camera(s, video)
    fps = float(s.get("fps") or (video.fps if video is not None else None) or tracks.fps
                or model_motion.fps)
    first, n = _window(s, tracks.n_frames, "keypoint file")
    a = int(s.get("anchor_frame", first))
    if not first <= a < first + n:
        raise ValueError(f"anchor_frame {a} is outside the frames worked on "
                         f"{first}..{first + n - 1}")
    mapping = dict(s.get("map", {}))
    bad = [f"{p}={g}" for p, g in mapping.items() if g not in skeleton]
    if bad:
        raise ValueError(f"map {bad}: no such segment in {Path(item.inputs['model']).name}")
    ia = a - first
    pose = model_motion.pose(a if a < model_motion.n_frames else 0)
    clock.lap("track")
    _call(hook, item, "tracked", attempt, folder)
    method = s.get("method", "lsq")
    iterations = int(s["iterations"]) if "iterations" in s else None
    try:
        pulled = pull_keypoints(skeleton, pose, tracks.points[first:first + n], camera,
                                bodyparts=tracks.bodyparts, anchor_frame=ia, mapping=mapping,
                                method=method, fps=fps, iterations=iterations)
    except ValueError as exc:
        raise ValueError(f"{Path(item.inputs['keypoints']).name} with "
                         f"{Path(item.inputs['model']).name}: {exc}") from None
    if pulled.skipped:
        warn.append(f"bodyparts without a segment are ignored: {pulled.skipped}")
    if pulled.missing:
        warn.append(f"bodyparts missing in the anchor frame do not pull: {pulled.missing}")
    names = pulled.bodyparts
    result = pulled.result
    clock.lap("pull")
    _call(hook, item, "pulled", attempt, folder)
    positions = "all" if skeleton.metadata.get("landmarks") else "joints"
    df = motion_to_dataframe(
        skeleton, result.motion, residuals=np.asarray(result.residuals, float),
        positions=positions, first_frame=first,
        provenance=[{"step": "batch pull", "item": item.id, "method": method,
                     "keypoints": Path(item.inputs["keypoints"]).name,
                     "model": Path(item.inputs["model"]).name}],
    )
    clock.lap("table")
    events, strides = _gait_tables(skeleton, result.motion, first, fps, warn)
    clock.lap("gait")
    _write_tables(folder, df, events, strides)
    write_bvh(folder / "motion.bvh", skeleton, result.motion, scale=bvh_scale)
    clock.lap("write")
    return {"n_frames": n, "first_frame": first, "fps": fps,
            "residual": _residual_summary(result.residuals, result.frames),
            "gait": _stride_summary(strides), "n_keypoints": len(names)}


# ---------------------------------------------------------------- project items
def _project_item(item, folder: Path, clock: _Clock, warn: list, hook, attempt) -> dict:
    from fauna_nb.contours.forces import Forces
    from fauna_nb.io.bvh import write_bvh
    from fauna_nb.model import Motion
    from fauna_nb.project import Project

    s = item.settings
    project = Project.load(item.inputs["project"])
    first, n = _window(s, project.n_frames, "project's video")
    stop = first + n - 1
    if not project.tracks:
        raise ValueError(f"{Path(item.inputs['project']).name} has no contours to track")
    keys = [k for k in project.keyframe_frames() if first <= k <= stop]
    if not keys:
        raise ValueError(f"{Path(item.inputs['project']).name} has no key frame in the frames "
                         f"worked on {first}..{stop} (key frames: {project.keyframe_frames()})")
    key = keys[0]
    missing = [nm for nm, t in project.tracks.items() if not t.has_frame(key)]
    if missing:
        raise ValueError(f"contours {missing} are not drawn in the key frame {key}")
    forces = Forces(length=float(s.get("stiffness", 1.0)), length_mode="absolute")
    predict = s.get("predict", "flow")
    if key < stop:
        project.track(start=key, stop=stop, predict=predict, forces=forces, progress=False)
    if key > first:
        project.track(start=key, stop=first, direction="backward", predict=predict,
                      forces=forces, progress=False)
    for nm in project.tracks:
        if nm not in project.anchors:
            project.anchor(nm, frame=key, candidates="all")
            warn.append(f"contour {nm!r} had no anchors: anchored to the whole model in "
                        f"frame {key}")
    clock.lap("track")
    _call(hook, item, "tracked", attempt, folder)
    anchor_frames = set(project.anchor_frames())
    frames = np.array([f for f in range(first, stop + 1) if f not in anchor_frames], np.int64)
    ps = _pull_settings(s, base=project.pull_settings) if "iterations" in s else None
    result = project.pull(method=s.get("method", "torque"), frames=frames, settings=ps)
    clock.lap("pull")
    _call(hook, item, "pulled", attempt, folder)
    fps = float(s.get("fps") or project.video.fps)
    df = project.motion_table(frames=range(first, stop + 1))
    m = project.current_motion()
    window = Motion(m.rotations[first:stop + 1], m.root_translation[first:stop + 1], fps)
    clock.lap("table")
    events, strides = _gait_tables(project.skeleton, window, first, fps, warn)
    clock.lap("gait")
    _write_tables(folder, df, events, strides)
    write_bvh(folder / "motion.bvh", project.skeleton, window)
    project.save(folder / "project.fauna")
    clock.lap("write")
    return {"n_frames": n, "first_frame": first, "fps": fps,
            "residual": _residual_summary(result.residuals, frames),
            "gait": _stride_summary(strides), "n_contours": len(project.tracks)}


def process_item(item, folder, *, hook=None, attempt: int = 1) -> dict:
    """Run one item and write its outputs (all but the report) into ``folder``.

    Parameters
    ----------
    item : BatchItem
    folder : path
        An empty folder (the item's temporary folder).
    hook : callable, optional
        ``hook(item, stage, attempt, folder)`` called at ``"start"``,
        ``"tracked"``, ``"pulled"`` and ``"written"`` (for tests and progress).
    attempt : int
        1 for the first attempt, 2 for the first retry ...

    Returns
    -------
    dict
        The report: ``n_frames``, ``first_frame``, ``fps``, ``residual``
        (``mean_px``, ``max_px``, ``frames``), ``gait`` (number of strides and
        mean duty factor, stride length, duration, speed), ``timings_s`` per
        stage, ``warnings``.
    """
    folder = Path(folder)
    clock = _Clock()
    warn: list[str] = []
    _call(hook, item, "start", attempt, folder)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if item.kind == "project":
            report = _project_item(item, folder, clock, warn, hook, attempt)
        elif item.kind == "keypoints":
            report = _keypoint_item(item, folder, clock, warn, hook, attempt)
        else:  # pragma: no cover - read_manifest never makes one
            raise ValueError(f"unknown item kind {item.kind!r}")
    seen = set()
    for w in caught:
        text = f"{w.category.__name__}: {w.message}"
        if text not in seen and w.category is not pd.errors.PerformanceWarning:
            seen.add(text)
            warn.append(text)
    _call(hook, item, "written", attempt, folder)
    report["timings_s"] = clock.timings
    report["warnings"] = warn
    return report
