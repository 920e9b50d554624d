"""Benchmark: key-frame tracking accuracy on the real Muybridge race-horse clip.

Ground truth: the by-eye Horse-10 landmarks (22 per pose) on the first video
frame of each of the 15 distinct poses of the clip's first stride
(``fauna_nb/data/race_horse_landmarks.csv``, DeepLabCut layout, read with
:func:`fauna_nb.io.dlc.read_dlc`), and the horse's outline in each of those
frames from Otsu's threshold (dark horse on a light ground; the ground line
below row 519 removed).

The user's key frames are every 2nd or every 4th distinct pose (0, s, 2s, ...);
errors are measured on the distinct poses strictly between two key frames.

Keypoints: mean distance (px) of the tracked landmark to the annotated one,
over all annotated landmarks, and over the leg landmarks alone (knee/hock,
fetlock, foot of the four legs).

Contours: at each key frame the "user" draws five contours along the outline
(front edge of each leg from knee/hock to hoof, and the topline from withers
to hip): the Otsu outline between the outline points nearest to the two
landmarks, resampled to 12 points. Error: mean distance (px) of the contour
points to the outline of the frame in between, and the share of
self-crossing contour-frames.

Methods, in the same run:

* ``fauna_nb between keys``: :func:`fauna_nb.contours.keyframes.track_between_keys`
  on the distinct pictures (forward from each key, backward from the next,
  drift removed, blended by time);
* ``fauna_nb + silhouette force``: the same with the Otsu silhouette's
  boundary as the edge image (:class:`fauna_nb.contours.silhouette.SilhouetteEdges`);
  note that the truth outline is an Otsu outline too, so this row is
  favoured by construction;
* ``linear interpolation``: of the key frames, in distinct-pose index;
* ``OpenCV LK``: plain ``cv2.calcOpticalFlowPyrLK`` (its defaults: 21 px
  window, 3 levels) forward from each key frame through the distinct pictures.

Run: ``python benchmarks/bench_tracking.py``
"""

from __future__ import annotations

import os
import time
import warnings

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

try:
    from _common import print_table
except ImportError:  # run from the repository root
    from benchmarks._common import print_table

import fauna_nb  # noqa: E402
from fauna_nb.contours import ContourTrack  # noqa: E402
from fauna_nb.contours.contour import resample, self_crossings  # noqa: E402
from fauna_nb.contours.keyframes import track_between_keys  # noqa: E402
from fauna_nb.contours.keypoints import KeypointTrack  # noqa: E402
from fauna_nb.contours.quality import TrackingQualityWarning  # noqa: E402
from fauna_nb.contours.silhouette import SilhouetteEdges  # noqa: E402
from fauna_nb.io.dlc import read_dlc  # noqa: E402
from fauna_nb.video.distinct import distinct_frames  # noqa: E402

GROUND_Y = 519
LEGS = ("Nearknee", "Nearfrontfetlock", "Nearfrontfoot", "Offknee", "Offfrontfetlock",
        "Offfrontfoot", "Nearhindhock", "Nearhindfetlock", "Nearhindfoot", "Offhindhock",
        "Offhindfetlock", "Offhindfoot")
CONTOURS = {"near_fore": ("Nearknee", "Nearfrontfoot"), "off_fore": ("Offknee", "Offfrontfoot"),
            "near_hind": ("Nearhindhock", "Nearhindfoot"),
            "off_hind": ("Offhindhock", "Offhindfoot"), "topline": ("Wither", "Hip")}
N_CONTOUR_POINTS = 12


def otsu_mask(rgb) -> np.ndarray:
    """The dark horse (and rider) as a bool mask: largest Otsu component above the ground."""
    g = cv2.GaussianBlur(cv2.cvtColor(np.ascontiguousarray(rgb), cv2.COLOR_RGB2GRAY), (3, 3), 0)
    _, m = cv2.threshold(g, 0, 255, cv2.THRESH_BINARY_INV + cv2.THRESH_OTSU)
    m[GROUND_Y:] = 0
    _, lab, stats, _ = cv2.connectedComponentsWithStats(m)
    return lab == 1 + np.argmax(stats[1:, cv2.CC_STAT_AREA])


def outline(mask) -> np.ndarray:
    """The mask's outer boundary, (n, 2) pixels (boundary pixel centres)."""
    cs, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    return max(cs, key=len)[:, 0, :].astype(float) + 0.5


def outline_distance(mask) -> np.ndarray:
    """Distance (px) of every pixel to the mask's boundary."""
    inner = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8))
    edge = (mask.astype(np.uint8) - inner) > 0
    return cv2.distanceTransform((~edge).astype(np.uint8), cv2.DIST_L2, 5)


def outline_piece(loop, a, b) -> np.ndarray:
    """The shorter stretch of the closed outline between the points nearest ``a`` and ``b``."""
    ia = int(np.argmin(np.linalg.norm(loop - a, axis=1)))
    ib = int(np.argmin(np.linalg.norm(loop - b, axis=1)))
    n = len(loop)
    fwd = (ib - ia) % n
    idx = (ia + np.arange(fwd + 1)) % n if fwd <= n - fwd else (ia - np.arange(n - fwd + 1)) % n
    return resample(loop[idx], N_CONTOUR_POINTS)


def sample(dist, pts) -> np.ndarray:
    h, w = dist.shape
    x = np.clip(pts[..., 0].astype(int), 0, w - 1)
    y = np.clip(pts[..., 1].astype(int), 0, h - 1)
    return dist[y, x]


def lk_forward(video, idx, start_pts, k0, k1):
    """Plain OpenCV LK (defaults) from distinct pose ``k0`` to ``k1``: (k1 - k0, m, 2)."""
    out = []
    p = start_pts.astype(np.float32).reshape(-1, 1, 2) - 0.5
    g_prev = cv2.cvtColor(np.ascontiguousarray(video[int(idx[k0])]), cv2.COLOR_RGB2GRAY)
    for k in range(k0 + 1, k1 + 1):
        g = cv2.cvtColor(np.ascontiguousarray(video[int(idx[k])]), cv2.COLOR_RGB2GRAY)
        q, st, _ = cv2.calcOpticalFlowPyrLK(g_prev, g, p, None)
        q = np.where(st.reshape(-1, 1, 1) == 1, q, p)
        out.append(q.reshape(-1, 2).astype(float) + 0.5)
        p, g_prev = q, g
    return np.array(out)


def linear(keys_idx, key_vals, k):
    """Linear interpolation in pose index between the key poses around ``k``."""
    j = np.searchsorted(keys_idx, k) - 1
    a, b = keys_idx[j], keys_idx[j + 1]
    u = (k - a) / (b - a)
    return (1 - u) * key_vals[j] + u * key_vals[j + 1]


def warped_clip(image, points, n_frames=61, seed=0):
    """A slow, non-rigid, non-linear-in-time motion of a real photograph (with its truth).

    Frame t shows ``image`` warped by ``x' = x + cx(t) + s(t) (y - 300)``,
    ``y' = y + cy(t)``: a drift with a wobble, and a shear that swings the legs
    (below row 300) against the body. Returns ``(frames (t, h, w, 3) uint8,
    truth (t, m, 2))``.
    """
    h, w = image.shape[:2]
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32) + 0.5
    frames, truth = [], []
    for t in range(n_frames):
        cx = 1.0 * t + 12 * np.sin(2 * np.pi * t / 45)
        cy = 6 * np.sin(2 * np.pi * t / 30)
        sh = 0.12 * np.sin(2 * np.pi * t / 40)
        ys = yy - cy
        xs = xx - cx - sh * (ys - 300)
        img = cv2.remap(image, (xs - 0.5).astype(np.float32), (ys - 0.5).astype(np.float32),
                        cv2.INTER_LINEAR,
                        borderMode=cv2.BORDER_REPLICATE)
        img = np.clip(img + rng.normal(0, 2, img.shape), 0, 255).astype(np.uint8)
        frames.append(img)
        p = points.copy()
        truth.append(np.column_stack([p[:, 0] + cx + sh * (p[:, 1] - 300), p[:, 1] + cy]))
    return np.stack(frames), np.array(truth)


def proxy_table(image, points, spacing=20):
    """Keypoints on the warped clip, key frames every ``spacing`` frames (rows for the table)."""
    frames, truth = warped_clip(image, points)
    n = len(frames)
    keys = np.arange(0, n, spacing)
    between = np.array([k for k in range(keys[-1]) if k not in set(keys)])
    kps = []
    for j in range(len(points)):
        kp = KeypointTrack(f"p{j}", n)
        for k in keys:
            kp.set_frame(int(k), truth[k, j])
        kps.append(kp)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TrackingQualityWarning)
        track_between_keys(frames, kps)
    t_ours = time.perf_counter() - t0
    est = np.array([k.points for k in kps]).transpose(1, 0, 2)
    lin = np.array([linear(keys, truth[keys], k) for k in between])
    lk = np.full_like(truth, np.nan)
    for a, b in zip(keys[:-1], keys[1:], strict=True):
        lk[a + 1:b + 1] = lk_forward(frames, np.arange(n), truth[a], a, b)
    rows = []
    for label, e in (("fauna_nb between keys", est[between]), ("linear interpolation", lin),
                     ("OpenCV LK (forward)", lk[between])):
        err = np.linalg.norm(e - truth[between], axis=-1)
        rows.append([f"every {spacing} frames", label, f"{err.mean():.2f}",
                     f"{np.median(err):.2f}", f"{err.max():.1f}",
                     f"{t_ours:.1f}" if label.startswith("fauna") else "-"])
    return rows


def main():
    video = fauna_nb.data.race_horse()
    gt = read_dlc(fauna_nb.data.data_dir() / "race_horse_landmarks.csv",
                  likelihood_threshold=None)
    labels = np.array([int(f) for f in gt.frame_labels])
    names = list(gt.bodyparts)
    t0 = time.perf_counter()
    distinct = distinct_frames(video, frames=range(0, 36))
    t_distinct = time.perf_counter() - t0
    first = distinct.first
    same = np.array_equal(first[: len(labels)], labels)
    print(f"distinct_frames on frames 0-35: {int((first < 36).sum())} pictures, first frames "
          f"{first[first < 36].tolist()} ({t_distinct:.1f} s); the annotated poses' frames: "
          f"{same}")
    n_poses = len(labels)
    masks = [otsu_mask(video[int(f)]) for f in labels]
    dists = [outline_distance(m) for m in masks]
    loops = [outline(m) for m in masks]
    leg_cols = np.array([names.index(n) for n in LEGS])

    kp_rows, ct_rows, flag_rows = [], [], []
    for spacing in (2, 4):
        keys = np.arange(0, n_poses, spacing)
        if keys[-1] != n_poses - 1 and spacing == 2:
            keys = keys  # 0..14 step 2 ends on 14 (the last pose)
        between = np.array([k for k in range(keys[0], keys[-1]) if k not in set(keys)])
        # ---------------- keypoints
        t0 = time.perf_counter()
        kps = []
        for j, n in enumerate(names):
            kp = KeypointTrack(n, len(video))
            for k in keys:
                if np.isfinite(gt.points[k, j]).all():
                    kp.set_frame(int(labels[k]), gt.points[k, j])
            kps.append(kp)
        with warnings.catch_warnings(record=True):
            warnings.simplefilter("always", TrackingQualityWarning)
            res = track_between_keys(video, [k for k in kps if k.user_frames().size],
                                     distinct=distinct, frames=range(0, 35))
            from fauna_nb.contours.quality import warn_attention

            flagged_kp = warn_attention(kps)
        t_kp = time.perf_counter() - t0
        est = np.array([k.points[labels] for k in kps]).transpose(1, 0, 2)  # (poses, 22, 2)
        lin = np.array([linear(keys, gt.points[keys], k) for k in between])
        lk = np.full((n_poses, len(names), 2), np.nan)
        t0 = time.perf_counter()
        for a, b in zip(keys[:-1], keys[1:], strict=True):
            lk[a + 1:b + 1] = lk_forward(video, labels, np.nan_to_num(gt.points[a]), a, b)
        t_lk = time.perf_counter() - t0
        truth = gt.points[between]
        ok = np.isfinite(truth).all(axis=-1)
        vis = ok & (gt.likelihood[between] >= 1.0)
        leg = np.zeros_like(ok)
        leg[:, leg_cols] = True
        secs = {"fauna_nb between keys": t_kp, "linear interpolation": 0.0,
                "OpenCV LK (forward)": t_lk}
        for label, e in (("fauna_nb between keys", est[between]), ("linear interpolation", lin),
                         ("OpenCV LK (forward)", lk[between])):
            err = np.linalg.norm(e - truth, axis=-1)
            kp_rows.append([f"every {spacing}", label, f"{err[ok].mean():.2f}",
                            f"{np.median(err[ok]):.2f}", f"{err[vis].mean():.2f}",
                            f"{err[ok & leg].mean():.2f}", f"{err[ok & ~leg].mean():.2f}",
                            f"{secs[label]:.1f}"])
        # ---------------- contours
        def user_contours(keys=keys):
            out = []
            for cname, (a_name, b_name) in CONTOURS.items():
                ja, jb = names.index(a_name), names.index(b_name)
                tr = ContourTrack(cname, len(video))
                for k in keys:
                    tr.set_frame(int(labels[k]), outline_piece(loops[k], gt.points[k, ja],
                                                               gt.points[k, jb]))
                out.append(tr)
            return out

        t0 = time.perf_counter()
        tracks = user_contours()
        with warnings.catch_warnings(record=True):
            warnings.simplefilter("always", TrackingQualityWarning)
            track_between_keys(video, tracks, distinct=distinct, frames=range(0, 35))
            from fauna_nb.contours.quality import needs_attention

            flagged = needs_attention(tracks)
        t_ct = time.perf_counter() - t0
        t0 = time.perf_counter()
        sil_tracks = user_contours()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", TrackingQualityWarning)
            track_between_keys(video, sil_tracks, distinct=distinct, frames=range(0, 35),
                               edges=SilhouetteEdges(video, ignore_below=GROUND_Y))
        t_sil = time.perf_counter() - t0
        nc = sum(int((t.quality.converged[labels[between]] == 0).sum()) for t in tracks)
        flag_rows.append([f"every {spacing}", len(between) * len(tracks), nc,
                          int(flagged["frame"].isin(labels[between]).sum()),
                          len(between) * len(names),
                          int(flagged_kp["frame"].isin(labels[between]).sum())])
        key_pts = {t.name: np.array([t.points[labels[k]] for k in keys]) for t in tracks}
        methods = {"fauna_nb between keys": {}, "fauna_nb + silhouette force": {},
                   "linear interpolation": {}, "OpenCV LK (forward)": {}}
        ct_secs = {"fauna_nb between keys": t_ct, "fauna_nb + silhouette force": t_sil}
        for t, ts in zip(tracks, sil_tracks, strict=True):
            methods["fauna_nb between keys"][t.name] = t.points[labels]
            methods["fauna_nb + silhouette force"][t.name] = ts.points[labels]
            full = np.full((n_poses, N_CONTOUR_POINTS, 2), np.nan)
            for k in between:
                full[k] = linear(keys, key_pts[t.name], k)
            methods["linear interpolation"][t.name] = full
            lkc = np.full((n_poses, N_CONTOUR_POINTS, 2), np.nan)
            for a, b in zip(keys[:-1], keys[1:], strict=True):
                lkc[a + 1:b + 1] = lk_forward(video, labels, t.points[labels[a]], a, b)
            methods["OpenCV LK (forward)"][t.name] = lkc
        for label, per in methods.items():
            legs, top, crossing, n_cf = [], [], 0, 0
            for t in tracks:
                for k in between:
                    d = sample(dists[k], per[t.name][k])
                    (top if t.name == "topline" else legs).append(d)
                    crossing += bool(self_crossings(per[t.name][k]).size)
                    n_cf += 1
            ct_rows.append([f"every {spacing}", label, f"{np.mean(legs):.2f}",
                            f"{np.median(np.concatenate(legs)):.2f}", f"{np.mean(top):.2f}",
                            f"{crossing}/{n_cf}",
                            f"{ct_secs[label]:.1f}" if label in ct_secs else "-"])
        del res
    print_table("Keypoints: error on the distinct poses between key frames (px)",
                ["key frames", "method", "mean", "median", "mean (seen)", "legs", "body",
                 "seconds"], kp_rows)
    print_table("Contours: distance of contour points to the Otsu outline between key "
                "frames (px)", ["key frames", "method", "legs mean", "legs median",
                                "topline mean", "self-crossing", "seconds"], ct_rows)
    print_table("Ordinary-video proxy: frame 0 of the clip warped slowly and non-rigidly "
                "(61 frames, truth exact), keypoints error between key frames (px)",
                ["key frames", "method", "mean", "median", "max", "seconds"],
                proxy_table(np.ascontiguousarray(video[0]), gt.points[0]))
    print_table("Flagged frames between key frames (needs_attention, after the run)",
                ["key frames", "contour-frames", "not converged", "contour-frames flagged",
                 "keypoint-frames", "keypoint-frames flagged"], flag_rows)


if __name__ == "__main__":
    main()
