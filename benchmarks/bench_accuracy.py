"""Benchmark: 3D accuracy of the keypoint pull from ONE anchor frame, against generic IK.

The protocol of issue 10, on the data in the repository: real CMU motion
capture (``benchmarks/data/``, see its README) and the synthetic horse walk,
trot and gallop at their natural speeds with forward travel. For each take:

1. ~3 s at 30 fps (90 frames), the window with the straightest long root
   travel (the walking part);
2. turned so that the travel runs along the image X axis (a side view), or
   30 degrees further (oblique);
3. every joint (and bone end) projected through an orthographic camera
   (400 px per body height) to 2D keypoints, optionally with 1 px Gaussian
   noise (the anchor frame kept exact);
4. the model holds the true pose of frame 0 only; it is pulled through the
   keypoints by :func:`fauna_nb.capture.pull_keypoints` (torque and lsq);
5. the 3D error: mean joint distance to the truth after aligning each
   frame's mean depth (an orthographic view cannot observe depth), over
   frames 1.., in % of body height.

The baseline is generic inverse kinematics measured in the same run:
``scipy.optimize.least_squares`` over every rotation channel and the root
translation, warm-started from the previous frame (a small step penalty),
numeric Jacobian, on the first ``--baseline-frames`` frames (it is slow);
the pull's error on those same frames is printed next to it. This file has
its own evaluation code (nothing from the project's eval scripts). Run::

    OMP_NUM_THREADS=1 python benchmarks/bench_accuracy.py [--takes cmu12,horse-gallop]
        [--frames 90] [--baseline-frames 30] [--no-baseline]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from scipy.optimize import least_squares

from fauna_nb.capture import OrthographicCamera
from fauna_nb.capture.groundtruth import rotate_motion
from fauna_nb.capture.keypoint_pull import pull_keypoints
from fauna_nb.model import Motion, forward_kinematics
from fauna_nb.model.rotations import matrix_from_euler

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")
TAKES = {
    "cmu12": "cmu_12_01_walk.bvh",
    "cmu02": "cmu_02_01_walk.bvh",
    "cmu16": "cmu_16_15_walk.bvh",
    "run02": "cmu_02_03_run.bvh",
    "horse-walk": "synthetic:walk",
    "horse-trot": "synthetic:trot",
    "horse-gallop": "synthetic:gallop",
}
CASES = {"exact": (0.0, 0.0), "noise1px": (1.0, 0.0), "oblique30": (0.0, 30.0)}


def load_take(name: str):
    """(skeleton, motion) of a take: a BVH file in ``DATA`` or a synthetic horse gait."""
    spec = TAKES[name]
    if spec.startswith("synthetic:"):
        import tempfile

        from fauna_nb.capture.synthetic import horse_gait
        from fauna_nb.io.bvh import read_bvh, write_bvh

        g = horse_gait(spec.split(":", 1)[1], n_frames=120, fps=30.0, seed=1)
        # through a BVH file, as a user's model arrives (end sites, BVH joint frames)
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, f"{name}.bvh")
            write_bvh(path, g.skeleton, g.motion)
            return read_bvh(path)
    from fauna_nb.io.bvh import read_bvh

    return read_bvh(os.path.join(DATA, spec))


def joints(skeleton, motion_or_pose) -> np.ndarray:
    """World joint positions (segment starts and bone ends), ``(F, n + leaves, 3)``."""
    w = forward_kinematics(skeleton, motion_or_pose)
    start = w[..., :3, 3]
    leaf = [i for i in range(skeleton.n_segments)
            if not np.any(skeleton.parents == i) and skeleton.lengths[i] > 0]
    end = start[..., leaf, :] + w[..., leaf, :3, :][..., 2] * skeleton.lengths[leaf, None]
    return np.concatenate([start, end], axis=-2)


def keypoints(skeleton, motion):
    """2D keypoints as a labelled video would give them: the root's origin and, for every
    bone with exactly one child, its distal end (the child's joint), named by the bone;
    branching joints (pelvis, chest) and zero-length end-site segments get none.

    Returns (names, points (F, k, 3), segment index of each point's joint).
    """
    w = forward_kinematics(skeleton, motion)
    start = w[..., :3, 3]
    names, idx = [skeleton.names[0]], [0]
    for i in range(1, skeleton.n_segments):
        kids = np.flatnonzero(skeleton.parents == i)
        if len(kids) == 1 and skeleton.lengths[i] > 0:
            names.append(skeleton.names[i])
            idx.append(int(kids[0]))
    return names, start[..., idx, :], idx


def straight_window(skeleton, motion, n: int = 90, fps: float = 30.0):
    """Frame indices of the straightest long root travel, sampled at ``fps``."""
    step = max(1, int(round(motion.fps / fps)))
    span = n * step
    root = forward_kinematics(skeleton, motion)[:, 0, :3, 3][:, [0, 2]]
    if motion.n_frames <= span:
        return np.arange(0, motion.n_frames, step), step
    best, start = -np.inf, 0
    for s in range(0, motion.n_frames - span + 1):
        r = root[s:s + span:step]
        net = np.linalg.norm(r[-1] - r[0])
        path = np.linalg.norm(np.diff(r, axis=0), axis=1).sum()
        if 2 * net - path > best:
            best, start = 2 * net - path, s
    return np.arange(start, start + span, step), step


class Case:
    """One take in one view with its keypoints, ready for any method."""

    def __init__(self, name, *, noise=0.0, yaw=0.0, n_frames=90, seed=0):
        sk, mo = load_take(name)
        idx, step = straight_window(sk, mo, n_frames)
        m = Motion(mo.rotations[idx], mo.root_translation[idx], mo.fps / step)
        root = forward_kinematics(sk, m)[:, 0, :3, 3]
        d = root[-1] - root[0]
        # turn about the vertical: travel along +X, then `yaw` degrees more
        phi = np.arctan2(-d[2], d[0]) - np.radians(yaw)
        R = matrix_from_euler([0.0, phi, 0.0])
        m = rotate_motion(sk, m, R)
        self.name, self.skeleton, self.truth = name, sk, m
        self.label = f"{name:12s} {['exact', f'noise {noise:g}px'][bool(noise)]:>10s} yaw {yaw:>3g}"
        self.P = joints(sk, m)
        self.height = float(np.ptp(self.P[0, :, 1]))
        scale = 400.0 / self.height
        c = self.P[0].mean(axis=0)
        self.camera = OrthographicCamera(scale, 480.0 - scale * c[0], 300.0 + scale * c[1])
        self.bodyparts, kp, self.kp_idx = keypoints(sk, m)
        self.xy = self.camera.project(kp)
        if noise:
            rng = np.random.default_rng(seed)
            self.xy = self.xy + rng.normal(0.0, noise, self.xy.shape)
            self.xy[0] = self.camera.project(kp[0])
        self.n_frames = m.n_frames
        self.travel_px = float(np.linalg.norm(np.diff(self.xy[:, 0], axis=0), axis=1).mean())

    def error(self, motion, frames=None) -> float:
        """Mean 3D joint error, % of height, depth aligned per frame, frames 1.. (or given)."""
        est = joints(self.skeleton, motion)
        sel = np.arange(1, self.n_frames) if frames is None else np.asarray(frames)
        est = est[sel].copy()
        tru = self.P[sel]
        est[..., 2] += (tru[..., 2].mean(axis=1) - est[..., 2].mean(axis=1))[:, None]
        return float(np.linalg.norm(est - tru, axis=-1).mean() / self.height * 100)

    def pull(self, method, **kw):
        t0 = time.perf_counter()
        res = pull_keypoints(self.skeleton, self.truth.pose(0), self.xy, self.camera,
                             bodyparts=self.bodyparts, method=method,
                             fps=self.truth.fps, **kw)
        dt = (time.perf_counter() - t0) / max(1, self.n_frames - 1)
        return res.motion, dt


def generic_ik(case: Case, n: int, smooth: float = 0.05):
    """Baseline: scipy least_squares over all rotation channels + root translation,
    warm-started from the previous frame, numeric Jacobian. Returns (motion, s/frame)."""
    sk = case.skeleton
    free = np.array([not (sk.lengths[i] == 0 and not np.any(sk.parents == i) and i != 0)
                     for i in range(sk.n_segments)])
    rot = np.repeat(case.truth.rotations[:1], n, axis=0)
    trans = np.repeat(case.truth.root_translation[:1], n, axis=0)
    cam = case.camera

    def unpack(x, base):
        r = base.copy()
        r[free] = x[3:].reshape(-1, 3)
        return r, x[:3]

    def resid(x, target, x_prev, base):
        r, t = unpack(x, base)
        w = forward_kinematics(sk, (r, t))
        return np.concatenate([(cam.project(w[case.kp_idx, :3, 3]) - target).ravel(),
                               smooth * (x - x_prev)])

    t0 = time.perf_counter()
    for f in range(1, n):
        x0 = np.r_[trans[f - 1], rot[f - 1][free].ravel()]
        r = least_squares(resid, x0, args=(case.xy[f], x0, rot[f - 1]), method="trf",
                          max_nfev=200)
        rot[f], trans[f] = unpack(r.x, rot[f - 1])
    dt = (time.perf_counter() - t0) / max(1, n - 1)
    return Motion(rot, trans, case.truth.fps), dt


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--takes", default=",".join(TAKES))
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--frames", type=int, default=90)
    ap.add_argument("--baseline-frames", type=int, default=30)
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--methods", default="torque,lsq")
    a = ap.parse_args(argv)
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # pragma: no cover
        pass
    print(f"{'take / case':32s} {'px/frame':>8s} {'torque %':>9s} {'lsq %':>7s} "
          f"{'torque ms':>9s} {'lsq ms':>7s} | {'IK %':>6s} {'torque %':>8s} {'lsq %':>6s} "
          f"(first N frames) {'IK s/frame':>10s}")
    worst = {}
    for take in a.takes.split(","):
        for case_name in a.cases.split(","):
            noise, yaw = CASES[case_name]
            c = Case(take, noise=noise, yaw=yaw, n_frames=a.frames)
            methods = a.methods.split(",")
            mt, tt = c.pull("torque") if "torque" in methods else (None, np.nan)
            ml, tl = c.pull("lsq") if "lsq" in methods else (None, np.nan)
            et = c.error(mt) if mt is not None else np.nan
            el = c.error(ml) if ml is not None else np.nan
            worst[case_name] = max(worst.get(case_name, 0.0), et, el)
            line = (f"{c.label:32s} {c.travel_px:8.1f} {et:9.2f} {el:7.2f} {tt * 1e3:9.1f} "
                    f"{tl * 1e3:7.1f}")
            if not a.no_baseline:
                N = min(a.baseline_frames, c.n_frames)
                mb, tb = generic_ik(c, N)
                sub = np.arange(1, N)
                line += (f" | {c.error(mb, sub):6.2f} {c.error(mt, sub):8.2f} "
                         f"{c.error(ml, sub):6.2f} (N={N:2d})         {tb:10.2f}")
            print(line, flush=True)
    print("worst 3D error per case: " + ", ".join(f"{k} {v:.2f}%" for k, v in worst.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
