"""Small cohorts to try the batch layer on: synthetic gaits and the bundled clip.

:func:`synthetic_cohort` renders procedural horse gaits
(:func:`fauna_nb.capture.synthetic.horse_gait`) into what a lab would have:
per clip, a DeepLabCut keypoint file (the joints and the toes seen by an
orthographic side camera, optionally with pixel noise; the toes are mapped to
the BVH model's hoof end sites), a BVH model posed as in the clip's first
frame and, optionally, a rendered video; and writes the manifest. Each gait is
built once (its inverse kinematics is the slow part) and cut into clips that
start ``shift`` frames apart.

:func:`race_horse_project` writes a project file for the bundled Muybridge
clip: the horse fitted to frame 0, the annotated contours drawn and anchored
there (what ``fauna-nb demo`` does before it tracks).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = ["race_horse_project", "synthetic_cohort", "write_manifest"]


def _cell(v) -> str:
    if v is None or (isinstance(v, float) and v != v):  # None and NaN: an empty cell
        return ""
    return str(v)


def write_manifest(path, rows: list[dict]) -> Path:
    """Write manifest rows (dicts; the union of their keys is the header) as CSV.

    None and NaN values are written as empty cells (the setting's default).
    """
    path = Path(path)
    header: list[str] = []
    for r in rows:
        header += [k for k in r if k not in header]
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=header)
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(r.get(k)) for k in header})
    return path


def synthetic_cohort(
    folder,
    *,
    gaits=("walk", "trot"),
    clips: int = 2,
    n_frames: int = 80,
    fps: float = 50.0,
    shift: int = 25,
    noise_px: float = 0.0,
    skeleton: str = "toy",
    scale: float | None = None,
    video: bool = False,
    video_size=(480, 180),
    seed: int | None = 0,
    method: str | None = None,
    manifest: str = "manifest.csv",
) -> Path:
    """Write keypoints, models (and videos) of synthetic gait clips and their manifest.

    Parameters
    ----------
    folder : path
        Created if needed; the files go into ``folder/clips/``.
    gaits : sequence of str
        Gaits of :data:`fauna_nb.capture.synthetic.GAITS`.
    clips : int
        Clips per gait.
    n_frames : int
        Frames per clip.
    fps : float
        Frames per second.
    shift : int
        Frames between the starts of consecutive clips of one gait.
    noise_px : float
        Standard deviation of Gaussian pixel noise added to the keypoints.
    skeleton : {"toy", "horse"}
        :func:`~fauna_nb.capture.synthetic.toy_horse` (37 segments, fast) or
        the full :func:`~fauna_nb.model.presets.horse`.
    scale : float, optional
        Camera pixels per metre; default: the largest at which the horse stays
        within ``video_size`` over the whole clip (the camera does not pan).
    video : bool
        Also render each clip to ``.mp4`` (``video_size`` pixels).
    seed : int or None
        Seed of the gait variation and of the noise.
    method : {"torque", "lsq"}, optional
        Written as the ``method`` column (default: no column, the item's default pull).
    manifest : str
        File name of the manifest in ``folder``.

    Returns
    -------
    pathlib.Path
        The manifest. Columns: ``id, keypoints, model, [video], map, camera, scale,
        center_x, center_y, fps`` and the cohort columns ``horse, gait, clip,
        noise_px``.
    """
    from fauna_nb.capture import OrthographicCamera
    from fauna_nb.capture.synthetic import LIMBS, horse_gait, toy_horse
    from fauna_nb.io.bvh import write_bvh
    from fauna_nb.io.dlc import project_to_dlc, write_dlc
    from fauna_nb.model import Motion

    if skeleton not in ("toy", "horse"):
        raise ValueError(f"skeleton must be 'toy' or 'horse', got {skeleton!r}")
    if int(clips) < 1 or int(n_frames) < 2 or int(shift) < 0:
        raise ValueError("clips >= 1, n_frames >= 2 and shift >= 0 are expected")
    folder = Path(folder)
    clip_dir = folder / "clips"
    clip_dir.mkdir(parents=True, exist_ok=True)
    sk = toy_horse() if skeleton == "toy" else None
    rng = np.random.default_rng(seed)
    width, height = (int(v) for v in video_size)
    rows = []
    from fauna_nb.model import joint_positions

    for gait in gaits:
        total = int(n_frames) + (int(clips) - 1) * int(shift)
        g = horse_gait(gait, n_frames=total, fps=float(fps), skeleton=sk, seed=seed)
        rest = joint_positions(g.skeleton, Motion.rest(g.skeleton, 1))[0]
        body = float(np.ptp(rest[:, 1]))  # standing height, m
        for c in range(int(clips)):
            w = slice(c * int(shift), c * int(shift) + int(n_frames))
            m = Motion(g.motion.rotations[w], g.motion.root_translation[w], float(fps))
            x = m.root_translation[:, 0]
            x_mid = 0.5 * float(x.min() + x.max())
            if scale is None:  # the body reaches about 0.8 body heights fore and aft
                s = min(0.95 * width / (float(np.ptp(x)) + 1.6 * body),
                        0.85 * height / body)
            else:
                s = float(scale)
            cam = OrthographicCamera(s, width / 2 - s * x_mid, 0.92 * height)
            name = f"{gait}-{c}"
            model = write_bvh(clip_dir / f"{name}_model.bvh", g.skeleton,
                              Motion(m.rotations[:1], m.root_translation[:1], float(fps)))
            joints = project_to_dlc(g.skeleton, m, cam)
            toes = project_to_dlc(g.skeleton, m, cam, points="landmarks",
                                  names=[f"{limb}_toe" for limb in LIMBS])
            bodyparts = joints.bodyparts + toes.bodyparts
            pts = np.concatenate([joints.points, toes.points], axis=1)
            if noise_px > 0:
                pts = pts + rng.normal(0.0, float(noise_px), pts.shape)
            kp = write_dlc(clip_dir / f"{name}_keypoints.csv", pts, bodyparts)
            row = {"id": name, "keypoints": f"clips/{kp.name}", "model": f"clips/{model.name}"}
            if video:
                from fauna_nb.capture import render_frames, write_video

                frames, _, _ = render_frames(g.skeleton, m, cam, size=(width, height))
                write_video(clip_dir / f"{name}.mp4", frames, fps=float(fps))
                row["video"] = f"clips/{name}.mp4"
            # the toes are the tips of the hooves: the end sites of the BVH model
            row["map"] = ";".join(f"{limb}_toe={limb}_coffin_end" for limb in LIMBS)
            row.update(camera="ortho", scale=repr(float(cam.scale)), center_x=repr(cam.cx),
                       center_y=repr(cam.cy), fps=repr(float(fps)),
                       horse=f"{skeleton}-{seed}", gait=gait, clip=c, noise_px=noise_px)
            if method is not None:
                row["method"] = method
            rows.append(row)
    return write_manifest(folder / manifest, rows)


def race_horse_project(path) -> Path:
    """Write a project file of the bundled race-horse clip ready for a batch item.

    The horse model and orthographic camera are fitted to the landmarks of
    frame 0 (``fauna_nb/data/muybridge_frame0.json``), frame 0 is the key
    frame, and the annotated contours are drawn and anchored there (as in
    :func:`fauna_nb.demo.run_demo`, before tracking).

    Returns
    -------
    pathlib.Path
        The project file.
    """
    from fauna_nb.data import race_horse
    from fauna_nb.demo import fit_annotated_keyframe, load_annotations
    from fauna_nb.project import Project

    ann = load_annotations()
    key = int(ann["frame"])
    sk, camera, pose, _ = fit_annotated_keyframe(ann)
    project = Project(race_horse(), skeleton=sk, camera=camera, name="race horse (batch)")
    project.set_keyframe(key, pose)
    for name, c in ann["contours"].items():
        project.new_contour(np.asarray(c["points"], dtype=float), name=name, frame=key)
        project.anchor(name, frame=key, candidates=c["anchor"])
    return project.save(path, overwrite=True)
