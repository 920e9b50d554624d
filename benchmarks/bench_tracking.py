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
points to the outline of the frame in between; "to true stretch": to the
stretch of that outline between the two annotated landmarks in that frame
(which also sees a contour that lies on the outline in the wrong place); and
the share of self-crossing contour-frames.

Methods, in the same run:

* ``fauna_nb between keys``: :func:`fauna_nb.contours.keyframes.track_between_keys`
  on the distinct pictures (forward from each key, backward from the next,
  drift removed, blended by time);
* ``fauna_nb + silhouette force``: the same with the Otsu silhouette's
  boundary as the edge image (:class:`fauna_nb.contours.silhouette.SilhouetteEdges`);
  note that the truth outline is an Otsu outline too, so this row is
  favoured by construction;
* ``fauna_nb + leg refinement``: the same, then
  :func:`fauna_nb.contours.legs.refine_chains` re-places the four leg chains
  (elbow/stifle anchor, knee/hock, fetlock, hoof) in every frame between key
  frames where the tracker is unsure (NCC with both key frames' patches,
  depth in the Otsu silhouette, bone lengths; a Viterbi pass per leg; on the
  stand-in the silhouette is :func:`fauna_nb.contours.silhouette.foreground_mask`);
* ``fauna_nb carried by refined legs + snapped``: each key frame's contour
  moved by the similarity that takes its two landmarks to the refined
  keypoints (:func:`fauna_nb.contours.legs.carry_contour`), blended by time,
  then put on the Otsu outline where it is within 10 px
  (:func:`fauna_nb.contours.legs.snap_to_outline`); the outline snapped to
  is the one measured against, so "legs mean" favours this row by
  construction: read "to true stretch";
* ``linear interpolation``: of the key frames, in distinct-pose index;
* ``OpenCV LK``: plain ``cv2.calcOpticalFlowPyrLK`` (its defaults: 21 px
  window, 3 levels) forward from each key frame through the distinct pictures.

Walking-horse stand-in (SYNTHETIC, for the held-out check "a modern side-view
video of a walking horse, key frames every 20 frames"): the preset horse's
walk (:func:`fauna_nb.capture.synthetic.horse_gait`) rendered by the CPU
renderer (:func:`fauna_nb.capture.render.render_frames`: bay body, near-black
lower legs, the far legs 20 % darker) at 30 fps, 640x360, 101 frames, the
camera panning with 75 % of the horse's travel over a procedural sky-and-turf
background (so the background moves behind the legs), Gaussian blur 0.7 px,
pixel noise sigma 3, JPEG quality 85; a second clip pans with all of the
travel (the horse stays put, the background slides) with noise 5 and another
texture. Truth: 21 Horse-10-style landmarks
(joint centres, hoof tips, eye, nose, poll, withers, hip, tail base) projected
exactly; far-side landmarks are labelled also where a near leg hides them, as
an expert would. Key frames every 20 frames; errors on the frames between.
The render is cached in the system's temporary folder.

Run: ``python benchmarks/bench_tracking.py [--skip-muybridge] [--skip-walk]``
"""

from __future__ import annotations

import argparse
import hashlib
import os
import tempfile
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
from fauna_nb.contours.legs import carry_contour, refine_chains, snap_to_outline  # noqa: E402
from fauna_nb.contours.quality import TrackingQualityWarning  # noqa: E402
from fauna_nb.contours.silhouette import SilhouetteEdges, foreground_mask  # noqa: E402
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
    between, methods = methods_every(frames, truth, spacing)
    rows = []
    for label, (e, secs) in methods.items():
        err = np.linalg.norm(e - truth[between], axis=-1)
        rows.append([f"every {spacing} frames", label, f"{err.mean():.2f}",
                     f"{np.median(err):.2f}", f"{err.max():.1f}",
                     f"{secs:.1f}" if label.startswith("fauna") else "-"])
    return rows


def methods_every(frames, truth, spacing, names=None):
    """Key frames every ``spacing`` frames of a clip with full truth ``(F, m, 2)``.

    Returns ``(between, {method: (estimates (len(between), m, 2), seconds)})`` for
    fauna_nb between keys, linear interpolation and plain OpenCV LK.
    """
    n = len(frames)
    keys = np.arange(0, n, spacing)
    between = np.array([k for k in range(keys[-1]) if k not in set(keys)])
    names = names or [f"p{j}" for j in range(truth.shape[1])]
    kps = []
    for j, nm in enumerate(names):
        kp = KeypointTrack(nm, n)
        for k in keys:
            kp.set_frame(int(k), truth[k, j])
        kps.append(kp)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", TrackingQualityWarning)
        track_between_keys(frames, kps)
    t_ours = time.perf_counter() - t0
    est = np.array([k.points for k in kps]).transpose(1, 0, 2)
    t0 = time.perf_counter()
    refine_chains(frames, kps, masks=lambda f: foreground_mask(frames[f]),
                  frames=between)
    t_ref = time.perf_counter() - t0 + t_ours
    est_ref = np.array([k.points for k in kps]).transpose(1, 0, 2)
    lin = np.array([linear(keys, truth[keys], k) for k in between])
    lk = np.full_like(truth, np.nan)
    t0 = time.perf_counter()
    for a, b in zip(keys[:-1], keys[1:], strict=True):
        lk[a + 1:b + 1] = lk_forward(frames, np.arange(n), truth[a], a, b)
    t_lk = time.perf_counter() - t0
    return between, {"fauna_nb between keys": (est[between], t_ours),
                     "fauna_nb + leg refinement": (est_ref[between], t_ref),
                     "linear interpolation": (lin, 0.0), "OpenCV LK (forward)": (lk[between], t_lk)}


WALK = {"n_frames": 101, "fps": 30.0, "size": (640, 360), "scale": 100.0, "follow": 0.75,
        "blur": 0.7, "noise": 3.0, "jpeg": 85, "seed": 3}
WALK_LANDMARKS = {"Nose": "nose@1.00", "Eye": "R_eye", "Poll": "skull", "Wither": "T1",
                  "Hip": "pelvis", "Tailbase": "Cd1", "Shoulder": "RF_shoulder",
                  "Elbow": "RF_elbow", "Stifle": "RH_stifle"}
for _side, _s in (("Near", "R"), ("Off", "L")):  # the camera sees the horse's right side
    WALK_LANDMARKS.update({
        f"{_side}knee": f"{_s}F_carpus", f"{_side}frontfetlock": f"{_s}F_fetlock",
        f"{_side}frontfoot": f"{_s}F_coffin@1.00", f"{_side}hindhock": f"{_s}H_hock",
        f"{_side}hindfetlock": f"{_s}H_fetlock", f"{_side}hindfoot": f"{_s}H_coffin@1.00"})


def _walk_background(width, height, pan_px, ground_y, rng) -> np.ndarray:
    """Per-frame background ``(F, h, w, 3)``: a wide sky-and-turf texture panned by ``pan_px``."""
    wide = width + int(np.ceil(pan_px.max())) + 8
    noise = np.zeros((height, wide))
    for step, amp in ((24, 1.0), (6, 0.6), (2, 0.3)):
        coarse = cv2.GaussianBlur(rng.standard_normal((height // step + 2, wide // step + 2)),
                                  (0, 0), 1.0)
        noise += amp * cv2.resize(coarse, (wide, height), interpolation=cv2.INTER_CUBIC)
    rows = np.arange(height)[:, None]
    turf = (rows >= ground_y)[..., None]
    base = np.where(turf, [118.0, 132.0, 84.0], [178.0, 192.0, 206.0])
    img = base + np.where(turf, 26.0, 14.0) * (noise / noise.std())[..., None]
    img = np.clip(img, 0, 255).astype(np.uint8)
    return np.stack([cv2.warpAffine(img, np.float32([[1, 0, -p], [0, 1, 0]]), (width, height),
                                    flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
                     for p in pan_px])


def walk_standin(**overrides):
    """The synthetic walking-horse video and its truth (see the module docstring).

    Returns ``(frames (F, h, w, 3) uint8, truth (F, 21, 2) px, landmark names)``.
    """
    from fauna_nb.capture.camera import OrthographicCamera
    from fauna_nb.capture.groundtruth import bone_point_tracks
    from fauna_nb.capture.render import render_frames
    from fauna_nb.capture.synthetic import horse_gait
    from fauna_nb.model.motion import Motion

    p = dict(WALK, **overrides)
    key = hashlib.sha1(repr(sorted(p.items())).encode()).hexdigest()[:12]
    cache = os.path.join(tempfile.gettempdir(), f"fauna_nb_bench_walk_{key}.npz")
    names = list(WALK_LANDMARKS)
    if os.path.exists(cache):
        with np.load(cache) as z:
            return z["frames"], z["truth"], names
    g = horse_gait("walk", n_frames=p["n_frames"], fps=p["fps"])
    x = g.motion.root_translation[:, 0]
    pan = (x - x[0]) * p["follow"]  # metres the camera has panned
    root = g.motion.root_translation.copy()
    root[:, 0] -= pan
    motion = Motion(g.motion.rotations, root, g.motion.fps)
    w, h = p["size"]
    cam = OrthographicCamera(scale=p["scale"], cx=170.0, cy=310.0)
    rng = np.random.default_rng(p["seed"])
    bg = _walk_background(w, h, pan * p["scale"], cam.project(np.zeros(3))[1], rng)
    frames, _, _ = render_frames(g.skeleton, motion, cam, size=(w, h), background=bg)
    tracks, _, _, point_names = bone_point_tracks(g.skeleton, motion, cam, fractions=(1.0,))
    truth = tracks[:, [point_names.index(v) for v in WALK_LANDMARKS.values()]]
    out = []
    for f in frames:
        f = cv2.GaussianBlur(f, (0, 0), p["blur"]).astype(np.float64)
        f = np.clip(f + rng.normal(0, p["noise"], f.shape), 0, 255).astype(np.uint8)
        ok, buf = cv2.imencode(".jpg", f, [cv2.IMWRITE_JPEG_QUALITY, p["jpeg"]])
        out.append(cv2.imdecode(buf, cv2.IMREAD_UNCHANGED))
    frames = np.stack(out)
    np.savez_compressed(cache, frames=frames, truth=truth)
    return frames, truth, names


WALK_VARIANTS = {"pan 75 %": {}, "pan 100 %, noise 5, seed 7": {"follow": 1.0, "noise": 5.0,
                                                                 "seed": 7}}


def walk_table(spacing=20, sheet=None, variant="pan 75 %"):
    """Keypoints on the walking-horse stand-in, key frames every ``spacing`` frames."""
    frames, truth, names = walk_standin(**WALK_VARIANTS[variant])
    leg = np.array([any(w in nm for w in ("knee", "fetlock", "foot", "hock")) for nm in names])
    between, methods = methods_every(frames, truth, spacing, names)
    rows, lin_mean = [], None
    for label, (e, secs) in methods.items():
        err = np.linalg.norm(e - truth[between], axis=-1)
        lin_mean = err.mean() if label.startswith("linear") else lin_mean
        rows.append([variant, f"every {spacing} frames", label, f"{err.mean():.2f}",
                     f"{np.median(err):.2f}", f"{err[:, leg].mean():.2f}",
                     f"{err[:, ~leg].mean():.2f}", f"{secs:.1f}"])
    for r in rows:
        r.insert(5, f"{100 * (1 - float(r[3]) / lin_mean):+.0f} %")
    if sheet:
        est = np.full_like(truth, np.nan)
        est[between] = methods["fauna_nb between keys"][0]
        contact_sheet(frames, truth, est, between[::3][:8], sheet)
    return rows


def contact_sheet(frames, truth, est, show, path):
    """PNG of some frames: truth green dots, tracked red rings, joined by a red line."""
    tiles = []
    for f in show:
        im = cv2.cvtColor(frames[f], cv2.COLOR_RGB2BGR).copy()
        for t, e in zip(truth[f], est[f], strict=True):
            cv2.circle(im, tuple(int(v) for v in t), 3, (0, 255, 0), -1)
            if np.isfinite(e).all():
                cv2.circle(im, tuple(int(v) for v in e), 3, (0, 0, 255), 1)
                cv2.line(im, tuple(int(v) for v in t), tuple(int(v) for v in e), (0, 0, 255), 1)
        cv2.putText(im, str(int(f)), (10, 30), 0, 1, (0, 0, 0), 2)
        tiles.append(im)
    while len(tiles) % 4:
        tiles.append(np.zeros_like(tiles[0]))
    cv2.imwrite(path, np.vstack([np.hstack(tiles[i:i + 4]) for i in range(0, len(tiles), 4)]))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-muybridge", action="store_true", help="only the walk stand-in")
    ap.add_argument("--skip-walk", action="store_true", help="no walking-horse stand-in")
    ap.add_argument("--sheet", default=None, help="write a PNG contact sheet of the stand-in")
    args = ap.parse_args(argv)
    if not args.skip_walk:
        rows = []
        for variant in WALK_VARIANTS:
            rows += walk_table(sheet=args.sheet if not rows else None, variant=variant)
        print_table("Walking-horse stand-in (SYNTHETIC render, 30 fps, panning camera; truth "
                    "exact), 21 landmarks, error between key frames (px)",
                    ["clip", "key frames", "method", "mean", "median", "lower than linear",
                     "legs", "body", "seconds"], rows)
    if args.skip_muybridge:
        return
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
        t0 = time.perf_counter()
        refine_chains(video, kps, masks=lambda f: masks[list(labels).index(f)],
                      frames=labels[between], distinct=distinct)
        t_ref = time.perf_counter() - t0 + t_kp
        est_ref = np.array([k.points[labels] for k in kps]).transpose(1, 0, 2)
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
        secs = {"fauna_nb between keys": t_kp, "fauna_nb + leg refinement": t_ref,
                "linear interpolation": 0.0, "OpenCV LK (forward)": t_lk}
        for label, e in (("fauna_nb between keys", est[between]),
                         ("fauna_nb + leg refinement", est_ref[between]),
                         ("linear interpolation", lin),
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
        missed = sum(int(((t.quality.converged[labels[between]] == 0)
                          & ~np.isin(labels[between],
                                     flagged.loc[flagged["name"] == t.name, "frame"])).sum())
                     for t in tracks)
        flag_rows.append([f"every {spacing}", len(between) * len(tracks), nc, missed,
                          int(flagged["frame"].isin(labels[between]).sum()),
                          len(between) * len(names),
                          int(flagged_kp["frame"].isin(labels[between]).sum())])
        key_pts = {t.name: np.array([t.points[labels[k]] for k in keys]) for t in tracks}
        methods = {"fauna_nb between keys": {}, "fauna_nb + silhouette force": {},
                   "fauna_nb carried by refined legs + snapped": {},
                   "linear interpolation": {}, "OpenCV LK (forward)": {}}
        truth_piece = {}
        for cname, (a_name, b_name) in CONTOURS.items():
            ja, jb = names.index(a_name), names.index(b_name)
            carried = np.full((n_poses, N_CONTOUR_POINTS, 2), np.nan)
            for k in between:
                j = np.searchsorted(keys, k) - 1
                ka, kb = keys[j], keys[j + 1]
                c = carry_contour(key_pts[cname][j], key_pts[cname][j + 1],
                                  gt.points[ka, [ja, jb]], gt.points[kb, [ja, jb]],
                                  est_ref[k, [ja, jb]], (k - ka) / (kb - ka))
                carried[k] = snap_to_outline(c, masks[k])
                truth_piece[cname, k] = resample(outline_piece(loops[k], gt.points[k, ja],
                                                               gt.points[k, jb]), 200)
            methods["fauna_nb carried by refined legs + snapped"][cname] = carried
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
            legs, top, crossing, n_cf, stretch = [], [], 0, 0, []
            for t in tracks:
                for k in between:
                    d = sample(dists[k], per[t.name][k])
                    (top if t.name == "topline" else legs).append(d)
                    if t.name != "topline":
                        stretch.append(np.linalg.norm(per[t.name][k][:, None]
                                                      - truth_piece[t.name, k][None],
                                                      axis=-1).min(1))
                    crossing += bool(self_crossings(per[t.name][k]).size)
                    n_cf += 1
            ct_rows.append([f"every {spacing}", label, f"{np.mean(legs):.2f}",
                            f"{np.median(np.concatenate(legs)):.2f}", f"{np.mean(stretch):.2f}",
                            f"{np.mean(top):.2f}",
                            f"{crossing}/{n_cf}",
                            f"{ct_secs[label]:.1f}" if label in ct_secs else "-"])
        del res
    print_table("Keypoints: error on the distinct poses between key frames (px)",
                ["key frames", "method", "mean", "median", "mean (seen)", "legs", "body",
                 "seconds"], kp_rows)
    print_table("Contours: distance of contour points to the Otsu outline between key "
                "frames (px)", ["key frames", "method", "legs mean", "legs median",
                                "legs to true stretch", "topline mean", "self-crossing",
                                "seconds"], ct_rows)
    print_table("Ordinary-video proxy: frame 0 of the clip warped slowly and non-rigidly "
                "(61 frames, truth exact), keypoints error between key frames (px)",
                ["key frames", "method", "mean", "median", "max", "seconds"],
                proxy_table(np.ascontiguousarray(video[0]), gt.points[0]))
    print_table("Flagged frames between key frames (needs_attention, after the run)",
                ["key frames", "contour-frames", "not converged", "not converged, not flagged",
                 "contour-frames flagged",
                 "keypoint-frames", "keypoint-frames flagged"], flag_rows)


if __name__ == "__main__":
    main()
