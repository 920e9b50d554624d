"""Key-frame fit from clicked landmarks on real footage: today's fit vs fit_keyframe.

Truth: the by-eye Horse-10 annotations bundled in ``fauna_nb/data`` (the 15
distinct poses of the race horse's first stride and the 12 photographs of the
gallop plate). Baseline, measured in the same run: the two-stage fit the demo
used before (``fit_camera`` on the trunk points, then ``fit_pose``, alternated
three times). New: :func:`fauna_nb.capture.fit.fit_keyframe` (several starts,
camera and pose together), without and with fitted proportions. Held-out:
the same fit with the elbow, stifle, near knee and off hind hock withheld; the
withheld points' distance to their labels in % of the body length (label
distance Shoulder to Ischium), and again with every third Horse-10 landmark
withheld (with proportions). "seen only": the mean over the landmarks
annotated as seen (likelihood 1; the others were estimated, 5-15 px by the
data README). "calibrated on the clip": :func:`fauna_nb.capture.subject_fit.fit_subject`
(proportions and landmark offsets shared by all the clip's frames, then every
frame refitted). "on a calibrated horse": two-fold, the horse calibrated on half
of the clip's frames (all their labels), the landmarks withheld on the other half.
"skin": the same fits with ``skin=True``: the skin and outline landmarks of
:data:`fauna_nb.capture.fit.HORSE10_SKIN_SLIDE` slide against their bone points
in each frame (a prior of 3 px per standard deviation); withheld landmarks get
no slide.

Run: ``python benchmarks/bench_keyframe_fit.py [--sheets DIR]`` (a few minutes).
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

WITHHELD = ("Elbow", "Stifle", "Nearknee", "Offhindhock")


def _clips():
    from fauna_nb import data

    rh = data.race_horse_landmarks()
    video = data.race_horse()
    yield ("race horse", [video[int(f)] for f in rh.frame_labels], rh, [int(f) for f in
                                                                         rh.frame_labels])
    gp = data.gallop_plate_landmarks()
    frames = data.gallop_plate_frames()
    yield ("gallop plate", [frames[k] for k in range(len(frames))], gp,
           list(range(len(frames))))


def _targets(tr, k):
    return {n: tr.points[k, j] for j, n in enumerate(tr.bodyparts)
            if np.all(np.isfinite(tr.points[k, j]))}


def _baseline(sk, t):
    from fauna_nb.capture.fit import fit_camera, fit_pose, target_residuals
    from fauna_nb.model.motion import Pose

    cam_names = [n for n in ("Wither", "Hip", "Ischium", "Shoulder", "Girth") if n in t]
    pose = Pose.rest(sk)
    cam = fit_camera(sk, pose, {n: t[n] for n in cam_names})
    for _ in range(2):
        pose = fit_pose(sk, pose, cam, t)
        cam = fit_camera(sk, pose, {n: t[n] for n in cam_names})
    pose = fit_pose(sk, pose, cam, t)
    return float(np.mean(list(target_residuals(sk, pose, cam, t).values())))


def main(argv=None):
    from fauna_nb.capture.fit import fit_keyframe, target_residuals
    from fauna_nb.capture.landmark_maps import with_keypoint_landmarks
    from fauna_nb.demo import build_skeleton

    ap = argparse.ArgumentParser()
    ap.add_argument("--sheets", default=None, help="folder for PNG contact sheets")
    ap.add_argument("--frames", type=int, default=None, help="first N frames of each clip")
    ap.add_argument("--clip", choices=["race horse", "gallop plate"], default=None,
                    help="only this clip (default both)")
    args = ap.parse_args(argv)
    from fauna_nb.capture.landmark_maps import HORSE10_NAMES
    from fauna_nb.capture.subject_fit import fit_subject

    third = HORSE10_NAMES[2::3]
    sk = with_keypoint_landmarks(build_skeleton())
    rows = []
    calib = []
    for clip, images, tr, labels in _clips():
        if args.clip is not None and clip != args.clip:
            continue
        n = len(labels) if args.frames is None else min(args.frames, len(labels))
        fits = []
        plain, tlist = [], []
        for k in range(n):
            t = _targets(tr, k)
            t0 = time.perf_counter()
            base = _baseline(sk, t)
            t1 = time.perf_counter()
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                new = fit_keyframe(sk, t, warn_px=None)
                t2 = time.perf_counter()
                prop = fit_keyframe(sk, t, proportions=True, warn_px=None)
                skin = fit_keyframe(sk, t, proportions=True, warn_px=None, skin=True)
                given = {n: xy for n, xy in t.items() if n not in WITHHELD}
                held = fit_keyframe(sk, given, warn_px=None)
                held_s = fit_keyframe(sk, given, proportions=True, warn_px=None, skin=True)
                g3 = {n: xy for n, xy in t.items() if n not in third}
                held3 = fit_keyframe(sk, g3, proportions=True, warn_px=None)
            body = float(np.linalg.norm(np.subtract(t["Shoulder"], t["Ischium"])))
            hres = target_residuals(held.skeleton, held.pose, held.camera,
                                    {n: t[n] for n in WITHHELD if n in t})
            h3 = target_residuals(held3.skeleton, held3.pose, held3.camera,
                                  {n: t[n] for n in third if n in t})
            worst = max(hres.values()) / body * 100.0
            hs = target_residuals(held_s.skeleton, held_s.pose, held_s.camera,
                                  {n: t[n] for n in WITHHELD if n in t})
            seen = [prop.residuals[nm] for j, nm in enumerate(tr.bodyparts)
                    if nm in prop.residuals and tr.likelihood[k, j] >= 0.99]
            rows.append((clip, labels[k], len(t), base, new.mean_px, prop.mean_px,
                         np.mean(list(hres.values())) / body * 100.0, worst,
                         np.mean(list(h3.values())) / body * 100.0, float(np.mean(seen)),
                         t1 - t0, t2 - t1, skin.mean_px,
                         np.mean(list(hs.values())) / body * 100.0))
            plain.append(new)
            tlist.append(t)
            fits.append((images[k], prop, t))
            print(f"{clip:12s} {labels[k]:3d} {len(t):2d} lm  today {base:6.2f}  "
                  f"fit_keyframe {new.mean_px:6.2f}  +proportions {prop.mean_px:6.2f}  "
                  f"held-out mean {rows[-1][6]:5.1f} % worst {worst:5.1f} % body, every 3rd "
                  f"{rows[-1][8]:5.1f} %  seen only {rows[-1][9]:5.2f} px  skin "
                  f"{skin.mean_px:5.2f} px, held-out {rows[-1][13]:4.1f} %  "
                  f"({t1 - t0:4.1f} s / {t2 - t1:4.1f} s)", flush=True)
        # the individual: proportions and landmark offsets shared by all the clip's frames
        t0 = time.perf_counter()
        sub = fit_subject(sk, tlist, rounds=2, fits=plain)
        sec = time.perf_counter() - t0
        # held-out on a calibrated horse, two-fold: calibrate on the even frames (all their
        # labels), withhold every third landmark on the odd frames, and the other way round
        h3c, h4c, h4s = [], [], []
        for part in (0, 1):
            train = [i for i in range(n) if i % 2 == part]
            test = [i for i in range(n) if i % 2 != part]
            cal = fit_subject(sk, [tlist[i] for i in train], rounds=2,
                              fits=[plain[i] for i in train])
            cal_s = fit_subject(sk, [tlist[i] for i in train], rounds=2,
                                fits=[plain[i] for i in train], skin=True)
            for i in test:
                t = tlist[i]
                body = float(np.linalg.norm(np.subtract(t["Shoulder"], t["Ischium"])))
                for hidden, acc, c, kw in ((third, h3c, cal, {}), (WITHHELD, h4c, cal, {}),
                                           (WITHHELD, h4s, cal_s, {"skin": True})):
                    with warnings.catch_warnings():
                        warnings.simplefilter("ignore")
                        f = fit_keyframe(c.skeleton, {m: xy for m, xy in t.items()
                                                      if m not in hidden}, warn_px=None, **kw)
                    r = target_residuals(f.skeleton, f.pose, f.camera,
                                         {m: t[m] for m in hidden if m in t})
                    acc.append(np.mean(list(r.values())) / body * 100.0)
        print(f"{clip}: held out on a horse calibrated on the other half of the frames: "
              f"every 3rd {np.mean(h3c):.1f} %, the 4 joints {np.mean(h4c):.1f} % body "
              f"(skin markers {np.mean(h4s):.1f} %)",
              flush=True)
        sub_s = fit_subject(sk, tlist, rounds=2, fits=plain, skin=True)
        calib.append((clip, sub.history[0], sub.mean_px, sec, np.mean(h4c), np.mean(h3c),
                      sub_s.mean_px, np.mean(h4s)))
        print(f"{clip}: subject calibration on its {n} frames {sub.history[0]:.2f} -> "
              f"{sub.mean_px:.2f} px ({sec:.0f} s)", flush=True)
        if args.sheets:
            path = f"{args.sheets}/keyframe_fit_{clip.replace(' ', '_')}.png"
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot as plt

            from fauna_nb.capture.overlay import draw_overlay

            ncols = 4
            nrows = (len(fits) + ncols - 1) // ncols
            h, w = fits[0][0].shape[:2]
            fig, axes = plt.subplots(nrows, ncols, figsize=(4 * ncols, 4 * h / w * nrows),
                                     squeeze=False)
            for ax, (img, f, t), lab in zip(axes.ravel(), fits, labels, strict=False):
                draw_overlay(ax, img, skeleton=f.skeleton, pose=f.pose, camera=f.camera,
                             truth=t, title=f"{lab}: {f.mean_px:.1f} px")
            for ax in axes.ravel()[len(fits):]:
                ax.axis("off")
            fig.tight_layout()
            fig.savefig(path, dpi=90)
            plt.close(fig)
            print("wrote", path)
    print()
    print("| clip | frames | today (px) | fit_keyframe (px) | + proportions (px) | "
          "+ proportions, seen landmarks only (px) | calibrated on the clip (px) | "
          "held-out 4 joints mean / worst (% body) | held-out every 3rd, mean (% body) | "
          "held-out 4 joints / every 3rd on a calibrated horse (% body) | "
          "skin: + proportions (px) | skin: calibrated on the clip (px) | "
          "skin: held-out 4 joints, + proportions / on a calibrated horse (% body) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    cal = {c[0]: c for c in calib}
    for clip in dict.fromkeys(r[0] for r in rows):
        r = np.array([x[3:10] + x[12:14] for x in rows if x[0] == clip], dtype=float)
        print(f"| {clip} | {len(r)} | {r[:, 0].mean():.2f} | {r[:, 1].mean():.2f} | "
              f"{r[:, 2].mean():.2f} | {r[:, 6].mean():.2f} | {cal[clip][2]:.2f} | "
              f"{r[:, 3].mean():.1f} / {r[:, 4].max():.1f} | {r[:, 5].mean():.1f} | "
              f"{cal[clip][4]:.1f} / {cal[clip][5]:.1f} | {r[:, 7].mean():.2f} | "
              f"{cal[clip][6]:.2f} | {r[:, 8].mean():.1f} / {cal[clip][7]:.1f} |")


if __name__ == "__main__":
    main()
