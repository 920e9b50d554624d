"""The quickstart pipeline, headless: Muybridge's race horse from first frame to motion table.

:func:`run_demo` does, without widgets, what ``notebooks/01_quickstart.ipynb``
does with code and the studio (``fauna-nb demo`` runs it):

1. open the bundled clip (:func:`fauna_nb.data.race_horse`);
2. build the horse model at about the size of the horse in the clip
   (:func:`build_skeleton`) and a :class:`fauna_nb.Project`;
3. fit the orthographic camera and the key-frame pose of frame 0 to the
   landmarks read off that frame (:func:`fauna_nb.capture.fit.fit_camera`,
   :func:`fauna_nb.capture.fit.fit_pose`; the annotations are
   ``fauna_nb/data/muybridge_frame0.json``, :func:`load_annotations`);
4. create the annotated contours in frame 0 and track them through the
   first ``n_frames`` frames with optical-flow prediction;
5. anchor them in frame 0 (the back and belly to the thoracolumbar spine,
   the neck to the cervical vertebrae, the head to the skull, leg contours
   to their limbs);
6. pull the model in every frame;
7. write the motion table (``motion.csv``), a plot (``motion.png``), the
   project file (``project.fauna``) and a BVH file (``motion.bvh``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

__all__ = ["anchor_residuals", "annotations_path", "build_skeleton", "fit_annotated_keyframe",
           "load_annotations", "run_demo"]

_METHODS = ("torque", "lsq")


def annotations_path() -> Path:
    """Path of the frame-0 annotations of the race-horse clip (JSON)."""
    from fauna_nb.data import data_dir

    return data_dir() / "muybridge_frame0.json"


def load_annotations(path=None) -> dict:
    """Read an annotation file (default: the bundled frame-0 annotations of the race horse).

    Returns
    -------
    dict
        ``landmarks`` (name -> ``[x, y]`` pixels), ``camera_landmarks`` (the
        names used to fit the camera), ``contours`` (name -> ``{"points":
        [[x, y], ...], "anchor": candidate spec, ...}``), ``frame``, ``model``
        and provenance fields.
    """
    p = annotations_path() if path is None else Path(path)
    with open(p, encoding="utf-8") as f:
        doc = json.load(f)
    if doc.get("format") != "fauna_nb.annotations":
        raise ValueError(
            f"{p.name} is not a fauna_nb annotation file (format {doc.get('format')!r})"
        )
    for key in ("landmarks", "camera_landmarks", "contours", "frame"):
        if key not in doc:
            raise ValueError(f"annotation file {p.name} lacks {key!r}")
    return doc


def build_skeleton(model: dict | None = None):
    """The horse model sized to the subject, with the default joint limits.

    Parameters
    ----------
    model : dict, optional
        ``withers_height`` and ``unit`` (passed to
        :func:`fauna_nb.model.geometry.scale_to_withers`) and
        ``body_factor``, a stretch of the thoracolumbar column (1 keeps the
        generic proportions). Default: the annotation file's ``model``
        entry (15 hands, body 1.1: a long-backed racehorse at full stretch).

    Returns
    -------
    Skeleton
    """
    from fauna_nb.model import geometry
    from fauna_nb.model.limits import default_horse_limits, with_limits
    from fauna_nb.model.presets import horse

    model = dict(load_annotations()["model"] if model is None else model)
    sk = geometry.scale_to_withers(
        horse(), float(model.get("withers_height", 15)), unit=model.get("unit", "hands")
    )
    factor = float(model.get("body_factor", 1.0))
    if factor != 1.0:
        sk = geometry.scale_supersegment(sk, sk.group("thoracic") + sk.group("lumbar"), factor)
    return with_limits(sk, default_horse_limits())


def fit_annotated_keyframe(ann: dict | None = None):
    """The model, camera and key-frame pose fitted to the annotated landmarks of frame 0.

    The camera is fitted to the ``camera_landmarks``, then pose and camera
    alternate twice (the pose moves the trunk, then the camera follows), and
    the pose is fitted once more.

    Parameters
    ----------
    ann : dict, optional
        :func:`load_annotations` (read by default).

    Returns
    -------
    skeleton : Skeleton
    camera : OrthographicCamera
    pose : Pose
    residuals : dict
        Landmark name -> pixel distance of the final pose fit.
    """
    from fauna_nb.capture.fit import fit_camera, fit_pose
    from fauna_nb.model.motion import Pose

    ann = load_annotations() if ann is None else ann
    sk = build_skeleton(ann["model"])
    landmarks = ann["landmarks"]
    cam_points = {n: landmarks[n] for n in ann["camera_landmarks"]}
    pose = Pose.rest(sk)
    camera = fit_camera(sk, pose, cam_points)
    for _ in range(2):
        pose = fit_pose(sk, pose, camera, landmarks)
        camera = fit_camera(sk, pose, cam_points)
    pose, residuals = fit_pose(sk, pose, camera, landmarks, return_residuals=True)
    return sk, camera, pose, residuals


def anchor_residuals(project, motion, frames) -> np.ndarray:
    """Mean pixel distance between tracked vertices and projected anchors, per frame.

    Parameters
    ----------
    project : Project
    motion : Motion
        Over the project's frames.
    frames : array_like of int, shape (k,)
        Frames to measure (every vertex must be present in them).

    Returns
    -------
    ndarray, shape (k,)
        Pixels.
    """
    from fauna_nb.model.kinematics import forward_kinematics

    frames = np.asarray(frames, dtype=np.intp)
    names = [n for n in project.tracks if n in project.anchors]
    tracks = np.concatenate([project.tracks[n].points[frames] for n in names], axis=1)
    world = forward_kinematics(project.skeleton, motion)[frames]
    pts = np.stack([np.concatenate([project.anchors[n].world_points(w) for n in names])
                    for w in world])
    return np.linalg.norm(project.camera.project(pts) - tracks, axis=2).mean(axis=1)


def _plot(df, residual_before, residual_after, path: Path, fps: float) -> None:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    frames = df.index.to_numpy()
    t = frames / fps
    fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), constrained_layout=True)
    ax = axes[0, 0]
    for comp, label in (("x", "X (forward)"), ("y", "Y (up)")):
        ax.plot(t, df[("root", "translation", comp)], label=label)
    ax.set(title="root (L1) translation", xlabel="time (s)", ylabel="m")
    ax.legend()
    ax = axes[0, 1]
    ax.plot(t, df[("L1", "angle", "flexion")], label="trunk pitch (L1)")
    for seg, label in (("C7", "neck base (C7)"), ("skull", "head (poll joint)")):
        ax.plot(t, df[(seg, "angle", "flexion")], label=label)
    ax.set(title="trunk, neck and head", xlabel="time (s)", ylabel="flexion (deg)")
    ax.legend(fontsize=8)
    ax = axes[1, 0]
    for seg in ("RF_elbow", "RF_carpus", "LH_stifle", "LH_hock"):
        ax.plot(t, df[(seg, "angle", "flexion")], label=seg)
    ax.set(title="limb joints", xlabel="time (s)", ylabel="flexion (deg)")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    ax.plot(t, residual_before, "--", color="grey", label="key-frame pose (no pull)")
    ax.plot(t, residual_after, color="C3", label="pulled")
    ax.set(title="2D residual: contour vertex to its anchor", xlabel="time (s)",
           ylabel="mean distance (px)")
    ax.set_ylim(bottom=0)
    ax.legend(fontsize=8)
    fig.suptitle("fauna_nb quickstart: Muybridge's race horse")
    fig.savefig(path, dpi=100)
    plt.close(fig)


def run_demo(out_dir, *, n_frames: int = 24, method: str = "torque",
             progress: bool = True, stride: bool = True) -> dict:
    """Run the quickstart pipeline on the bundled race-horse clip and write its results.

    Parameters
    ----------
    out_dir : str or os.PathLike
        Folder for the outputs (created if needed). Existing demo outputs in
        it are replaced.
    n_frames : int
        Frames to track and pull, from frame 0 (2 .. the clip's length).
    method : {"torque", "lsq"}
        The paper's virtual-torque pull or the damped least-squares pull.
    progress : bool
        Show progress bars and print a summary.
    stride : bool
        Also fit the first stride from landmark key frames and measure it
        against the annotations (:func:`landmark_stride`): writes
        ``stride.png`` (contact sheet of every distinct pose), ``stride.csv``
        and ``overlay.png`` (the tracked frames with contours and skeleton).

    Returns
    -------
    dict
        ``motion_csv``, ``motion_png``, ``project``, ``bvh`` (paths, as str),
        with ``stride`` also ``overlay_png``, ``stride_png``, ``stride_csv`` and
        ``stride`` (the :func:`landmark_stride` summary without the arrays), and
        ``n_frames``, ``residual_before_px`` and ``residual_px`` (mean over
        the pulled frames of the mean vertex-to-anchor distance, without and
        with the pull), ``residual_max_px``, ``fit_residual_px`` (mean
        residual of the key-frame fit to the landmarks), ``camera_scale``
        (pixels per metre), ``method`` and ``seconds`` (the pipeline up to
        the pull and its outputs; the stride stage's own ``stride_seconds``).

    Raises
    ------
    ValueError
        Bad ``n_frames`` or ``method``.
    """
    from fauna_nb.contours.forces import Forces
    from fauna_nb.data import race_horse
    from fauna_nb.io.bvh import write_bvh
    from fauna_nb.io.tables import write_table
    from fauna_nb.model.motion import Motion
    from fauna_nb.project import Project

    t0 = time.perf_counter()
    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}, got {method!r}")
    if isinstance(n_frames, bool) or not isinstance(n_frames, (int, np.integer)):
        raise TypeError(f"n_frames must be an integer, got {type(n_frames).__name__}")
    video = race_horse()
    if not 2 <= n_frames <= len(video):
        raise ValueError(f"n_frames must lie in 2..{len(video)}, got {n_frames}")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    # ---- model, camera and key frame from the annotations of frame 0
    ann = load_annotations()
    key = int(ann["frame"])
    sk, camera, pose, fit_res = fit_annotated_keyframe(ann)

    # ---- the project: only the first n_frames frames are tracked and pulled
    project = Project(video, skeleton=sk, camera=camera, name="muybridge quickstart")
    project.set_keyframe(key, pose)
    for name, c in ann["contours"].items():
        project.new_contour(np.asarray(c["points"], dtype=float), name=name, frame=key)
    # stiff contours: the outlines of a trunk and a head keep their length from frame to frame
    forces = Forces(length=1.0, length_mode="absolute")
    project.track(start=key, stop=n_frames - 1, predict="flow", forces=forces, progress=progress)
    for name, c in ann["contours"].items():
        project.anchor(name, frame=key, candidates=c["anchor"])

    frames = np.array([f for f in range(n_frames) if f != key], dtype=np.int64)
    initial = project.initial_motion()
    before = anchor_residuals(project, initial, np.arange(n_frames))
    result = project.pull(method=method, frames=frames)
    after = np.asarray(result.residuals)[:n_frames]

    # ---- outputs (the table and BVH cover the frames that were worked on)
    df = project.motion_table().iloc[:n_frames]
    paths = {
        "motion_csv": out / "motion.csv",
        "motion_png": out / "motion.png",
        "project": out / "project.fauna",
        "bvh": out / "motion.bvh",
    }
    write_table(df, paths["motion_csv"])
    _plot(df, before, after, paths["motion_png"], float(video.fps))
    project.save(paths["project"], overwrite=True)
    m = project.current_motion()
    write_bvh(paths["bvh"], sk, Motion(m.rotations[:n_frames], m.root_translation[:n_frames],
                                       m.fps))
    pulled = frames[frames < n_frames]
    extra = {}
    seconds = time.perf_counter() - t0  # the quickstart pipeline; the stride stage is extra
    if stride:
        t1 = time.perf_counter()
        step = max(1, n_frames // 8)
        extra["overlay_png"] = str(project.overlay(
            list(range(0, n_frames, step))[:8], path=out / "overlay.png",
            suptitle="tracked contours and the pulled model"))
        st = landmark_stride(out, progress=progress)
        extra["stride_png"] = st["contact_sheet"]
        extra["stride_csv"] = st["stride_csv"]
        extra["stride"] = {
            "mean_px": st["mean_px"], "key_mean_px": st["key_mean_px"],
            "between_mean_px": st["between_mean_px"], "key_frames": st["key_frames"],
            "landmark_px": [float(v) for v in st["landmark_px"]],
            "at_limit": st["at_limit"], "event_error": st["event_error"],
            "ranges": st["ranges"], "n_strides": int(len(st["stride_table"])),
        }
        extra["stride_seconds"] = float(time.perf_counter() - t1)
    summary = {
        **{k: str(v) for k, v in paths.items()},
        "n_frames": int(n_frames),
        "method": method,
        "residual_before_px": float(np.nanmean(before[pulled])),
        "residual_px": float(np.nanmean(after[pulled])),
        "residual_max_px": float(np.nanmax(after[pulled])),
        "fit_residual_px": float(np.mean(list(fit_res.values()))),
        "camera_scale": float(camera.scale),
        "seconds": float(seconds),
        **extra,
    }
    if progress:
        clip = Path(video.path).name if video.path else "the clip"
        print(
            f"fauna-nb demo: {n_frames} frames of {clip}, "
            f"{len(project.tracks)} contours ({sum(t.n_points for t in project.tracks.values())} "
            f"vertices), {method} pull\n"
            f"  key-frame fit to {len(fit_res)} landmarks: mean {summary['fit_residual_px']:.1f} px"
            f"\n  residual without pull {summary['residual_before_px']:.2f} px, after pull "
            f"{summary['residual_px']:.2f} px (max {summary['residual_max_px']:.2f} px)\n"
            f"  wrote {out}/motion.csv, motion.png, project.fauna, motion.bvh in {seconds:.1f} s"
        )
    return summary


# ------------------------------------------------------------------ the first stride, fitted
#: Horse-10 hoof names per model leg (Near = the horse's left).
_HOOVES = {"LF": "Nearfrontfoot", "RF": "Offfrontfoot", "LH": "Nearhindfoot",
           "RH": "Offhindfoot"}


def _cyclic_events(c: np.ndarray) -> tuple[list[int], list[int]]:
    """Indices of 0->1 (touchdown) and 1->0 (lift-off) transitions of a periodic sequence."""
    prev = np.roll(c, 1)
    return (np.flatnonzero(c & ~prev).tolist(), np.flatnonzero(~c & prev).tolist())


def _drop_short_stances(c: np.ndarray, min_len: int) -> np.ndarray:
    """A periodic contact sequence without stance runs shorter than ``min_len``."""
    c = np.asarray(c, dtype=bool).copy()
    n = len(c)
    if c.all() or not c.any():
        return c
    start = int(np.flatnonzero(~c)[0])  # rotate so that the sequence starts in swing
    r = np.roll(c, -start)
    i = 0
    while i < n:
        if r[i]:
            j = i
            while j < n and r[j]:
                j += 1
            if j - i < min_len:
                r[i:j] = False
            i = j
        else:
            i += 1
    return np.roll(r, start)


def _cyclic_gap(a: list[int], b: list[int], n: int) -> float:
    """Largest distance from an event in ``a`` to its nearest in ``b`` (cyclic), or inf."""
    if not a and not b:
        return 0.0
    if not a or not b:
        return float("inf")
    return float(max(min(min(abs(x - y), n - abs(x - y)) for y in b) for x in a))


def landmark_stride(out_dir=None, *, every: int = 4, proportions: bool = True,
                    contact_px: float = 8.0, progress: bool = True) -> dict:
    """The race horse's first stride from landmark key frames, measured against the annotations.

    Key frames are set on every ``every``-th distinct pose of the stride (the
    15 photographs of :func:`fauna_nb.data.race_horse_distinct_poses`) by
    :func:`fauna_nb.capture.fit.fit_keyframe` from the 22 Horse-10 landmarks
    (:func:`fauna_nb.data.race_horse_landmarks`; the first key frame also
    fits the camera and the horse's proportions, the others keep them). The
    loop closes the stride: the clip repeats its first photograph after 35
    frames, so the first key pose is also the last. Between key frames the
    poses are interpolated (:class:`fauna_nb.capture.keyframes.KeyFrames`,
    over the distinct-pose index). Everything is then compared with the
    annotations of every distinct pose: landmark distance, joints at their
    limits, hoof contacts (a hoof is down when its sole projects within
    ``contact_px`` of the ground line in at least two consecutive distinct
    poses) against the annotated ones, and a
    stride table (stride length and speed from the camera shift measured by
    the hooves in stance, :func:`fauna_nb.capture.camera_motion.camera_shift_from_stance`).

    Parameters
    ----------
    out_dir : str or os.PathLike, optional
        Where to write ``stride.png`` (contact sheet of every distinct pose:
        model, landmark targets and their residual lines) and ``stride.csv``.
    every : int
        Key-frame spacing in distinct poses (>= 1; 1 fits every pose).
    proportions : bool
        Fit the horse's supersegment lengths on the first key frame.
    contact_px : float
        Ground-contact tolerance, pixels.
    progress : bool
        Print a summary.

    Returns
    -------
    dict
        ``frames`` (video frame per distinct pose), ``key_frames``,
        ``landmark_px`` (mean per distinct pose), ``mean_px``, ``key_mean_px``,
        ``between_mean_px``, ``at_limit`` (joint -> fraction of distinct poses
        at a flexion bound), ``contacts`` / ``annotated_contacts`` (dict leg ->
        bool array), ``event_error`` (leg -> largest touchdown/lift-off offset
        in distinct poses), ``ranges`` (anatomical flexion range per joint,
        degrees), ``stride_table`` (DataFrame), ``motion`` (Motion over the
        distinct poses), ``skeleton``, ``camera`` and the written paths.
    """
    import json
    import warnings

    import pandas as pd

    from fauna_nb import data
    from fauna_nb.capture.camera import OrthographicCamera
    from fauna_nb.capture.camera_motion import camera_shift_from_stance
    from fauna_nb.capture.fit import _x_box, fit_keyframe, starting_poses, target_residuals
    from fauna_nb.capture.keyframes import KeyFrames
    from fauna_nb.capture.landmark_maps import with_keypoint_landmarks
    from fauna_nb.model.geometry import landmark_positions
    from fauna_nb.model.motion import Pose
    from fauna_nb.motion.angles import horse_joint_angles
    from fauna_nb.motion.gait import compute_stride_table

    if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
        raise ValueError(f"every must be an integer >= 1, got {every!r}")
    tr = data.race_horse_landmarks()
    labels = [int(f) for f in tr.frame_labels]
    truth_contacts = data.race_horse_contacts()
    with open(data.data_dir() / "race_horse_distinct_poses.json", encoding="utf-8") as fh:
        period = int(json.load(fh)["loop_period_frames"])
    n = len(labels)
    targets = [{name: tr.points[k, j] for j, name in enumerate(tr.bodyparts)
                if np.all(np.isfinite(tr.points[k, j]))} for k in range(n)]
    sk = with_keypoint_landmarks(build_skeleton())
    keys = list(range(0, n, int(every)))
    fits = {}
    starts = starting_poses(sk, gaits=("canter", "gallop"))  # the clip is a gallop
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        first = fit_keyframe(sk, targets[0], starts=starts, proportions=proportions,
                             warn_px=None)
        skf = first.skeleton
        fits[0] = first
        for k in keys[1:]:
            fits[k] = fit_keyframe(skf, targets[k], starts=starts, warn_px=None)
    # Muybridge's photographs come from a row of cameras: the scale (and the offset) of
    # each key frame's camera is interpolated between key frames like the pose
    kcam = np.array([[fits[k].camera.scale, fits[k].camera.cx, fits[k].camera.cy]
                     for k in keys] + [[first.camera.scale, first.camera.cx, first.camera.cy]])
    cams = [OrthographicCamera(*(float(np.interp(i, keys + [n], kcam[:, c])) for c in range(3)))
            for i in range(n)]
    cam = first.camera
    # the loop: distinct pose n (frame `period`) is pose 0 again
    kidx = keys + [n]
    rot = np.stack([fits[k % n if k < n else 0].pose.rotations for k in kidx])
    trn = np.stack([fits[k if k < n else 0].pose.root_translation for k in kidx])
    motion = KeyFrames(np.array(kidx), rot, trn, skf.euler_sequence).interpolate(
        n + 1, fps=float(n) / (period / float(data.race_horse().fps)))
    poses = [Pose(motion.rotations[i], motion.root_translation[i]) for i in range(n)]
    res = [target_residuals(skf, poses[i], cams[i], targets[i]) for i in range(n)]
    per = np.array([np.mean(list(r.values())) for r in res])
    is_key = np.isin(np.arange(n), keys)
    # joints at a flexion bound
    at_limit = {}
    limb = [i for i, s in enumerate(skf.segments) if s.group in ("LF", "RF", "LH", "RH")]
    for i in limb:
        lo, hi = _x_box(skf, i)
        x = motion.rotations[:n, i, 0]
        at = (np.abs(x - lo) < np.radians(1.0)) | (np.abs(x - hi) < np.radians(1.0))
        at_limit[skf.segments[i].name] = float(at.mean())
    # hoof contacts: the sole (toe or heel) on the ground line
    ground = float(data.RACE_HORSE_GROUND_Y)
    contacts, annotated, err, hoof_px = {}, {}, {}, []
    for leg, name in _HOOVES.items():
        lp = [landmark_positions(skf, p, [f"{leg}_toe", f"{leg}_heel", name]) for p in poses]
        low = np.array([max(c.project(np.asarray(d[f"{leg}_toe"])[None])[0, 1],
                            c.project(np.asarray(d[f"{leg}_heel"])[None])[0, 1])
                        for c, d in zip(cams, lp, strict=True)])
        # a stance shorter than two photographs is flicker of the interpolated hoof height
        contacts[leg] = _drop_short_stances(low >= ground - 4.0 - contact_px, 2)
        annotated[leg] = truth_contacts.loc[labels, name].to_numpy().astype(bool)
        a_on, a_off = _cyclic_events(annotated[leg])
        m_on, m_off = _cyclic_events(contacts[leg])
        err[leg] = max(_cyclic_gap(a_on, m_on, n), _cyclic_gap(a_off, m_off, n))
        hoof_px.append([c.project(np.asarray(d[name])[None])[0]
                        for c, d in zip(cams, lp, strict=True)])
    hoof_px = np.transpose(np.array(hoof_px), (1, 0, 2))
    cont = np.stack([contacts[leg] for leg in _HOOVES], axis=1)
    shift = camera_shift_from_stance(hoof_px, cont)
    # stride table over two loops (a stride runs from one touchdown to the next)
    fps = float(data.race_horse().fps)
    rows = []
    for leg in _HOOVES:
        on, off = _cyclic_events(contacts[leg])
        for loop in range(2):
            for kind, idx in (("on", on), ("off", off)):
                for i in idx:
                    frame = labels[i] + loop * period
                    # world X of the hoof: its image x minus the camera shift, in metres
                    step = (shift[i, 0] + loop * (shift[-1, 0] + (shift[-1, 0] / max(n - 1, 1))))
                    x = -step / cam.scale
                    rows.append(dict(limb=leg, event=kind, frame=float(frame), time=frame / fps,
                                     x=x, y=0.0, z=0.0))
    ev = pd.DataFrame(rows, columns=["limb", "event", "frame", "time", "x", "y", "z"])
    ev.attrs["fps"] = fps
    stride = compute_stride_table(ev, fps)
    ang = horse_joint_angles(skf, motion)
    ranges = {}
    for leg in _HOOVES:
        for j in ("carpus" if leg[1] == "F" else "hock", "fetlock"):
            v = ang[(f"{leg}_{j}", "flexion")][:n]
            ranges[f"{leg}_{j}"] = (float(v.min()), float(v.max()))
    out = {
        "frames": labels, "key_frames": [labels[k] for k in keys],
        "landmark_px": per, "mean_px": float(per.mean()),
        "key_mean_px": float(per[is_key].mean()),
        "between_mean_px": float(per[~is_key].mean()) if (~is_key).any() else float("nan"),
        "at_limit": at_limit, "contacts": contacts, "annotated_contacts": annotated,
        "event_error": err, "ranges": ranges, "stride_table": stride, "motion": motion,
        "skeleton": skf, "camera": cam, "cameras": cams, "proportions": first.proportions,
    }
    if out_dir is not None:
        from pathlib import Path

        from fauna_nb.capture.overlay import contact_sheet

        o = Path(out_dir)
        o.mkdir(parents=True, exist_ok=True)
        video = data.race_horse()
        titles = [f"{'KEY ' if is_key[i] else ''}frame {labels[i]}: {per[i]:.1f} px"
                  for i in range(n)]
        out["contact_sheet"] = str(contact_sheet(
            [np.asarray(video[f]) for f in labels], skeleton=skf, poses=poses, camera=cams,
            truth=targets, titles=titles, ncols=5, panel_width=3.6, path=o / "stride.png",
            suptitle=f"race horse, first stride: key frames every {every}th distinct pose, "
                     f"landmarks {out['mean_px']:.1f} px mean"))
        stride.to_csv(o / "stride.csv")
        out["stride_csv"] = str(o / "stride.csv")
    if progress:
        worst = sorted(at_limit.items(), key=lambda kv: -kv[1])[:3]
        print(f"  first stride from {len(keys)} landmark key frames: landmarks "
              f"{out['mean_px']:.1f} px mean (key frames {out['key_mean_px']:.1f}, between "
              f"{out['between_mean_px']:.1f}); most at a limit: "
              + ", ".join(f"{k} {v:.0%}" for k, v in worst)
              + "; contact events off by " + ", ".join(f"{k} {v:g}" for k, v in err.items())
              + f" distinct poses; {len(stride)} strides")
    return out
