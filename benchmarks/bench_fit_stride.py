"""The race horse's first stride from key frames: landmarks on every distinct pose, contacts.

Truth: the by-eye Horse-10 annotations of the 15 distinct poses
(``fauna_nb/data/race_horse_landmarks.csv``) and the hoof contacts
(``race_horse_contacts.csv``). Key frames: every 4th distinct pose (0, 4, 8,
12) fitted by :func:`fauna_nb.capture.fit.fit_keyframe` (the first with the
horse's proportions); the loop closes on pose 0 (the clip repeats it after 36
frames). Every row is measured in this run:

* ``interpolated`` (baseline, what ``landmark_stride`` in the demo does): the
  poses between key frames interpolated;
* ``pull, annotated keypoints``: the between poses pulled by
  :func:`fauna_nb.capture.pull_keypoints` through the annotated keypoints of
  the between frames (an upper bound: tracking without tracking errors);
* ``pull, interpolated keypoints``: the same pull through keypoints
  interpolated linearly between the key frames' annotations (no information
  the key frames do not have);
* ``calibrated``: the key frames fitted by
  :func:`fauna_nb.capture.subject_fit.fit_subject` (shared proportions and
  landmark offsets), then the two pulls; ``+ refit``: every between pose then
  refitted to the same keypoints by ``fit_keyframe`` starting from the pull
  (one start, the stride's camera);
* ``skin``: the same calibration, pull and refit with ``fit_keyframe(skin=True)``:
  the skin and outline landmarks slide against their bone points in every fitted
  frame (each frame's skeleton carries its slides when it is measured).

Muybridge's photographs come from a row of cameras, so each key frame has its
own orthographic camera; between key frames the camera is interpolated. The
pull runs in the first key frame's camera: every frame's pixels are mapped
into it (exact for orthographic cameras: a scale and an offset).

Columns: mean landmark distance over all 15 distinct poses, over the key and
the between poses; the share of leg joints at a flexion bound in > 20 % of the
poses; the largest hoof touchdown / lift-off offset against the annotated
contacts (distinct poses) per hoof.

Run: ``OMP_NUM_THREADS=1 python benchmarks/bench_fit_stride.py [--sheet out.png]``
(about two minutes).
"""

from __future__ import annotations

import argparse
import json
import time
import warnings

import numpy as np

EVERY = 4
HOOVES = {"LF": "Nearfrontfoot", "RF": "Offfrontfoot", "LH": "Nearhindfoot",
          "RH": "Offhindfoot"}


def _load():
    from fauna_nb import data

    tr = data.race_horse_landmarks()
    labels = [int(f) for f in tr.frame_labels]
    with open(data.data_dir() / "race_horse_distinct_poses.json", encoding="utf-8") as fh:
        period = int(json.load(fh)["loop_period_frames"])
    pts = np.asarray(tr.points, dtype=float)  # (15, 22, 2)
    return tr, labels, period, pts


def _targets(tr, pts, k):
    return {n: pts[k, j] for j, n in enumerate(tr.bodyparts) if np.all(np.isfinite(pts[k, j]))}


def _evaluate(name, sk, poses, cams, tr, pts, labels, keys, seconds, skeletons=None):
    from fauna_nb import data
    from fauna_nb.capture.fit import _x_box, target_residuals
    from fauna_nb.demo import _cyclic_events, _cyclic_gap, _drop_short_stances
    from fauna_nb.model.geometry import landmark_positions

    n = len(labels)
    sks = [sk] * n if skeletons is None else skeletons
    per = np.array([np.mean(list(target_residuals(sks[i], poses[i], cams[i],
                                                  _targets(tr, pts, i)).values()))
                    for i in range(n)])
    is_key = np.isin(np.arange(n), keys)
    limb = [i for i, s in enumerate(sk.segments) if s.group in ("LF", "RF", "LH", "RH")]
    at, names = 0, []
    for i in limb:
        lo, hi = _x_box(sk, i)
        x = np.array([p.rotations[i][0] for p in poses[:n]])
        frac = float(((np.abs(x - lo) < np.radians(1)) | (np.abs(x - hi) < np.radians(1))).mean())
        at += frac > 0.2
        if frac > 0.2:
            names.append(f"{sk.segments[i].name} {frac:.0%}")
    truth = data.race_horse_contacts()
    ground = float(data.RACE_HORSE_GROUND_Y)
    err = {}
    for leg, hoof in HOOVES.items():
        low = []
        for p, c in zip(poses[:n], cams[:n], strict=True):
            d = landmark_positions(sk, p, [f"{leg}_toe", f"{leg}_heel"])
            low.append(max(c.project(np.asarray(d[f"{leg}_toe"])[None])[0, 1],
                           c.project(np.asarray(d[f"{leg}_heel"])[None])[0, 1]))
        model = _drop_short_stances(np.array(low) >= ground - 12.0, 2)
        ann = truth.loc[labels, hoof].to_numpy().astype(bool)
        a_on, a_off = _cyclic_events(ann)
        m_on, m_off = _cyclic_events(model)
        err[leg] = max(_cyclic_gap(a_on, m_on, n), _cyclic_gap(a_off, m_off, n))
    row = dict(name=name, mean=per.mean(), key=per[is_key].mean(), between=per[~is_key].mean(),
               at_limit=f"{at}/{len(limb)}", contacts=err, seconds=seconds, per=per)
    print(f"{name:34s} all {row['mean']:6.2f}  key {row['key']:6.2f}  between "
          f"{row['between']:6.2f} px  joints >20% at a bound {row['at_limit']}  contact offsets "
          + " ".join(f"{k} {v:g}" for k, v in err.items()) + f"  ({seconds:.1f} s)"
          + (f"\n    at a bound: {', '.join(names)}" if names else ""), flush=True)
    return row


def _pull(sk, key_fits, keys, cam, tr, pts, n, mode):
    """Poses of every distinct pose: key frames held, the others pulled through keypoints."""
    from fauna_nb.capture import pull_keypoints
    from fauna_nb.model.motion import Pose

    names = list(tr.bodyparts)
    lms = sk.metadata["landmarks"]
    mapping = {nm: lms[nm][0] for nm in names if nm in lms}
    track = np.stack([pts[i % n] for i in range(n + 1)])
    if mode == "interpolated":
        kk = keys + [n]
        for j in range(track.shape[1]):
            for c in range(2):
                track[:, j, c] = np.interp(np.arange(n + 1), kk, track[kk, j, c])
    kposes = {i: key_fits[i % n].pose for i in keys + [n]}
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        kp = pull_keypoints(sk, kposes[0], track, cam, bodyparts=names, anchor_frame=0,
                            mapping=mapping, method="lsq", fps=10.0,
                            keyframes={i: kposes[i] for i in keys[1:] + [n]})
    m = kp.motion
    poses = [kposes[i] if i in kposes else Pose(np.array(m.rotations[i]),
                                                 np.array(m.root_translation[i]))
             for i in range(n + 1)]
    return poses, time.perf_counter() - t0


def _refit(sk, poses, keys, cam, tr, pts, n, mode, skin=None):
    """Every between pose refitted to its frame's keypoints by fit_keyframe from ``poses``.

    Returns the poses, every frame's skeleton (``sk``, or with the frame's skin slides
    when ``skin``) and the seconds.
    """
    from fauna_nb.capture.fit import fit_keyframe

    track = np.array(pts, dtype=float)
    if mode == "interpolated":
        kk = keys + [n]
        full = np.concatenate([track, track[:1]])
        for j in range(track.shape[1]):
            for c in range(2):
                full[:, j, c] = np.interp(np.arange(n + 1), kk, full[kk, j, c])
        track = full[:n]
    out = list(poses)
    sks = [sk] * n
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for i in range(n):
            if i in keys:
                continue
            f = fit_keyframe(sk, _targets(tr, track, i), pose=poses[i], starts={},
                             camera=cam, fit_camera=False, warn_px=None, skin=skin)
            out[i], sks[i] = f.pose, f.skeleton
    return out, sks, time.perf_counter() - t0


def main(argv=None):
    from fauna_nb.capture.fit import fit_keyframe, starting_poses
    from fauna_nb.capture.keyframes import KeyFrames
    from fauna_nb.capture.landmark_maps import with_keypoint_landmarks
    from fauna_nb.capture.subject_fit import fit_subject
    from fauna_nb.demo import build_skeleton
    from fauna_nb.model.motion import Pose

    ap = argparse.ArgumentParser()
    ap.add_argument("--sheet", default=None, help="PNG contact sheet of the best row")
    args = ap.parse_args(argv)
    tr, labels, period, pts = _load()
    n = len(labels)
    keys = list(range(0, n, EVERY))
    sk = with_keypoint_landmarks(build_skeleton())
    starts = starting_poses(sk, gaits=("canter", "gallop"))
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        first = fit_keyframe(sk, _targets(tr, pts, 0), starts=starts, proportions=True,
                             warn_px=None)
        skf = first.skeleton
        fits = {0: first}
        for k in keys[1:]:
            # one camera for the stride (the pull needs one): the root takes the offsets
            fits[k] = fit_keyframe(skf, _targets(tr, pts, k), starts=starts, warn_px=None,
                                   camera=first.camera, fit_camera=False)
    t_key = time.perf_counter() - t0
    cam = first.camera
    cams = [cam] * (n + 1)
    rows = []
    # baseline: interpolated poses
    kidx = keys + [n]
    rot = np.stack([fits[k % n].pose.rotations for k in kidx])
    trn = np.stack([fits[k % n].pose.root_translation for k in kidx])
    motion = KeyFrames(np.array(kidx), rot, trn, skf.euler_sequence).interpolate(n + 1, fps=10.0)
    poses = [Pose(motion.rotations[i], motion.root_translation[i]) for i in range(n + 1)]
    rows.append(_evaluate("interpolated poses (baseline)", skf, poses, cams, tr, pts, labels,
                          keys, t_key))
    best = (rows[-1], skf, poses)
    for mode in ("annotated", "interpolated"):
        poses, sec = _pull(skf, fits, keys, cam, tr, pts, n, mode)
        rows.append(_evaluate(f"pull, {mode} keypoints", skf, poses, cams, tr, pts, labels,
                              keys, sec))
        if mode == "annotated":
            best = (rows[-1], skf, poses)
    def calibrate(what, **kw):
        t0 = time.perf_counter()
        sub = fit_subject(skf, [_targets(tr, pts, k) for k in keys], rounds=2,
                          fits=[fits[k] for k in keys], camera=cam, **kw)
        sec = time.perf_counter() - t0
        print(f"subject calibration{what}: key-frame mean {sub.history[0]:.2f} -> "
              f"{sub.mean_px:.2f} px ({sec:.0f} s)")
        return sub, dict(zip(keys, sub.fits, strict=True)), sec

    # subject calibration on the key frames, then the same pulls
    sub, sfits, t_sub = calibrate("")
    for mode in ("annotated", "interpolated"):
        poses, sec = _pull(sub.skeleton, sfits, keys, cam, tr, pts, n, mode)
        rows.append(_evaluate(f"calibrated + pull, {mode} kp", sub.skeleton, poses, cams, tr,
                              pts, labels, keys, sec + t_sub))
        if mode == "annotated" and rows[-1]["mean"] < best[0]["mean"]:
            best = (rows[-1], sub.skeleton, poses)
        poses, _, sec2 = _refit(sub.skeleton, poses, keys, cam, tr, pts, n, mode)
        rows.append(_evaluate(f"calibrated + pull + refit, {mode} kp", sub.skeleton, poses, cams,
                              tr, pts, labels, keys, sec + sec2 + t_sub))
        if mode == "annotated" and rows[-1]["mean"] < best[0]["mean"]:
            best = (rows[-1], sub.skeleton, poses)
    # the same with skin markers (fit_keyframe(skin=True)): the skin and outline landmarks
    # slide against their bone points in every fitted frame (key frames and refits)
    subs, sfits, t_subs = calibrate(", skin markers", skin=True)
    for mode in ("annotated", "interpolated"):
        poses, sec = _pull(subs.skeleton, sfits, keys, cam, tr, pts, n, mode)
        poses, sks, sec2 = _refit(subs.skeleton, poses, keys, cam, tr, pts, n, mode, skin=True)
        sks = [sfits[i].skeleton if i in sfits else sks[i] for i in range(n)]
        rows.append(_evaluate(f"calibrated + pull + refit, skin, {mode} kp", subs.skeleton,
                              poses, cams, tr, pts, labels, keys, sec + sec2 + t_subs,
                              skeletons=sks))
        if mode == "annotated" and rows[-1]["mean"] < best[0]["mean"]:
            best = (rows[-1], sks, poses)
    print()
    print("| run | all poses (px) | key (px) | between (px) | leg joints > 20 % at a bound | "
          "hoof event offset LF/RF/LH/RH (distinct poses) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        c = r["contacts"]
        print(f"| {r['name']} | {r['mean']:.2f} | {r['key']:.2f} | {r['between']:.2f} | "
              f"{r['at_limit']} | {' / '.join(f'{c[k]:g}' for k in HOOVES)} |")
    if args.sheet:
        from fauna_nb import data
        from fauna_nb.capture.overlay import contact_sheet

        row, skb, pb = best[0], best[1], best[2]
        cb = cams
        video = data.race_horse()
        titles = [f"{'KEY ' if i in keys else ''}frame {labels[i]}: {row['per'][i]:.1f} px"
                  for i in range(n)]
        skb = skb if not isinstance(skb, list) else skb[:n]
        contact_sheet([np.asarray(video[f]) for f in labels], skeleton=skb, poses=pb[:n],
                      camera=cb[:n], truth=[_targets(tr, pts, i) for i in range(n)],
                      titles=titles, ncols=5, panel_width=3.6, path=args.sheet,
                      suptitle=f"race horse, first stride: {row['name']}, "
                               f"{row['mean']:.1f} px mean")
        print("wrote", args.sheet)


if __name__ == "__main__":
    main()
