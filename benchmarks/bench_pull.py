"""Benchmark: pull time per frame on the full 83-segment horse with ~10 contours.

Scene: the synthetic horse walk (fauna_nb.capture.synthetic.horse_walk), an
orthographic side camera (300 px/m). Ten contours follow body outlines (back,
belly, neck crest, throat, head, the four legs' front edges, tail): vertices
on the surface of the bone volumes, 30 per contour (300 in all), rigid with
their segments. They are projected into 2D tracks (exact), anchored in frame
0 the way the tool does it (nearest projected axis among the contour's
segments), the initial motion interpolates the true pose every 10 frames,
and frames 1..N are pulled by:

* the torque pull (the paper's method, numba), with its sagittal-first
  steps (default) and with the image-normal steps it had before,
* the optimisation pull (Levenberg-Marquardt, numba),
* ``scipy.optimize.least_squares`` (trf, analytic Jacobian from the same
  kernel) on the *same* objective as the optimisation pull.

A second table pulls from ONE anchor frame the way ``fauna-nb pull`` does
(:func:`~fauna_nb.capture.keypoint_pull.pull_keypoints` with its defaults: temporal
prediction, polish, depth branches): the 83-segment horse trotting with forward
travel at 30 fps (``bench_accuracy.Case``: through a BVH file, its keypoints, side
view), exact and with 1 px noise;
torque (sweeps stopping at 1 % of the residual) against the same pull with the
absolute stop alone (the torque pull before, the named baseline), and lsq.

BLAS is limited to one thread (threadpoolctl). Besides the wall-clock time per
frame (mean and median, which the targets use) the table gives the process CPU
time per frame, which is less sensitive to other jobs on shared cores. Run::

    python benchmarks/bench_pull.py [--frames 5] [--anchor-frames 12]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from scipy.optimize import least_squares
from threadpoolctl import threadpool_limits

from fauna_nb.capture import OrthographicCamera, PullSettings, anchor_tracks, prepare_problem
from fauna_nb.capture.keyframes import KeyFrames
from fauna_nb.capture.pull_lsq import lsq_pull_frame, lsq_residuals_and_jacobian
from fauna_nb.capture.pull_torque import torque_pull_frame
from fauna_nb.capture.synthetic import horse_walk
from fauna_nb.model import forward_kinematics

CONTOURS = {
    "back": ["T10", "T12", "T14", "T16", "T18", "L1", "L2", "L3", "L4", "L5", "L6", "pelvis"],
    "belly": ["T4", "T6", "T8", "T10", "T12", "T14", "T16", "T18"],
    "crest": ["C7", "C6", "C5", "C4", "C3", "C2", "C1"],
    "throat": ["C6", "C5", "C4", "C3", "C2"],
    "head": ["skull", "nose", "jaw"],
    "LF": ["LF_shoulder", "LF_elbow", "LF_carpus", "LF_fetlock", "LF_pastern", "LF_coffin"],
    "RF": ["RF_shoulder", "RF_elbow", "RF_carpus", "RF_fetlock", "RF_pastern", "RF_coffin"],
    "LH": ["LH_hip", "LH_stifle", "LH_hock", "LH_fetlock", "LH_pastern", "LH_coffin"],
    "RH": ["RH_hip", "RH_stifle", "RH_hock", "RH_fetlock", "RH_pastern", "RH_coffin"],
    "tail": [f"Cd{i}" for i in range(1, 13)],
}
SIDE = {"belly": -1.0, "throat": -1.0}  # below the axis; the others above / in front


def contour_scene(skeleton, n_per_contour=30):
    """Surface points rigid with segments: (segment index, local point) per vertex."""
    seg, loc, spec = [], [], []
    for name, names in CONTOURS.items():
        idx = [skeleton.index(n) for n in names]
        u = (np.arange(n_per_contour) + 0.5) / n_per_contour * len(idx)
        for v in u:
            i = idx[min(int(v), len(idx) - 1)]
            s = skeleton.segments[i]
            frac = v - int(v)
            vol = s.volume
            r = 0.9 * (vol.radius_y if vol is not None else 0.02)
            seg.append(i)
            loc.append((0.0, SIDE.get(name, 1.0) * r, frac * s.length))
            spec.append("segments:" + ",".join(names))
    return np.array(seg), np.array(loc), spec


def one_anchor_rows(n_frames, noise):
    """Rows of the one-anchor-frame table: name -> (ms/frame, cpu ms/frame, 3D error % height).

    The scene is ``bench_accuracy.Case("horse-trot")`` (side view, travel along the image)."""
    from bench_accuracy import Case  # the accuracy benchmark's scene, in this folder

    from fauna_nb.capture import pull_torque

    case = Case("horse-trot", noise=noise, n_frames=n_frames)

    def one(method, rel=None):
        saved = pull_torque.REL_TOLERANCE
        if rel is not None:
            pull_torque.REL_TOLERANCE = rel
        try:
            c0 = time.process_time()
            motion, wall = case.pull(method)
            cpu = (time.process_time() - c0) / (case.n_frames - 1)
        finally:
            pull_torque.REL_TOLERANCE = saved
        return 1000 * wall, 1000 * cpu, case.error(motion)

    return {
        "torque (stop at 1 % of residual)": one("torque"),
        "torque, absolute stop (before)": one("torque", 0.0),
        "lsq": one("lsq"),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=5, help="frames to pull (default 5)")
    ap.add_argument("--skip-scipy", action="store_true",
                    help="leave out scipy least_squares (slow on a loaded machine)")
    ap.add_argument("--anchor-frames", type=int, default=12,
                    help="frames of the one-anchor-frame table (0: leave it out)")
    args = ap.parse_args(argv)
    n = args.frames + 1
    skeleton, truth = horse_walk(n_frames=max(n, 11), fps=50.0, gait="walk")
    truth = truth.slice(0, n)
    cam = OrthographicCamera(300.0, 200.0, 700.0)
    seg, loc, spec = contour_scene(skeleton)
    w = forward_kinematics(skeleton, truth)
    ws = w[:, seg]
    tracks = cam.project(np.einsum("fnij,nj->fni", ws[..., :3, :3], loc) + ws[..., :3, 3])
    keys = KeyFrames.from_motion(truth, np.unique(np.r_[np.arange(0, n, 10), n - 1]))
    init = keys.interpolate(n, fps=truth.fps)
    anchors = anchor_tracks(skeleton, truth, tracks, cam, anchor_frame=0, candidates=spec)
    settings = PullSettings()
    prob = prepare_problem(skeleton, anchors, cam, settings=settings)
    # torque pull: influence mode 2 (supersegments), the paper's advice when contours
    # cover chains; the automatic choice (mode 1 where a segment has own vertices)
    # oscillates on this scene (see docs/pull.md)
    torque_settings = PullSettings(influence=2)
    tprob = prepare_problem(skeleton, anchors, cam, settings=torque_settings)
    weight = np.ones(anchors.n_points)
    frames = np.arange(1, n)
    height = np.ptp(w[0, :, 1, 3])

    def mean_px(rot, trans, f):
        wf = forward_kinematics(skeleton, (rot, trans))
        return float(np.linalg.norm(cam.project(anchors.world_points(wf)) - tracks[f],
                                    axis=1).mean())

    def joint_err(rot, trans, f):
        wf = forward_kinematics(skeleton, (rot, trans))
        return 100 * float(np.linalg.norm(wf[:, :3, 3] - w[f, :, :3, 3], axis=1).mean()) / height

    def cost_of(rot, trans, f, key):
        r, _ = lsq_residuals_and_jacobian(prob, rot, trans, tracks[f], weight, key, key,
                                          smoothness=settings.smoothness, prior=settings.prior)
        return float(r @ r)

    rows = {}
    with threadpool_limits(limits=1, user_api="blas"):
        # warm up the compiled kernels
        for f in frames[:1]:
            a, t = init.rotations[f].copy(), init.root_translation[f].copy()
            torque_pull_frame(tprob, a, t, tracks[f], weight, n_iterations=2, tolerance=0.0,
                              max_step=0.5)
            key = prob.params_of(a, t)
            lsq_pull_frame(prob, a, t, tracks[f], weight, key, key, n_iterations=2,
                           damping=1e-3, smoothness=0.0, prior=0.1)

        def run(name, solve):
            times, cpu, px, cost, err = [], [], [], [], []
            for f in frames:
                a, t = init.rotations[f].copy(), init.root_translation[f].copy()
                key = prob.params_of(a, t)
                t0, c0 = time.perf_counter(), time.process_time()
                a, t = solve(f, a, t, key)
                times.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
                px.append(mean_px(a, t, f))
                cost.append(cost_of(a, t, f, key))
                err.append(joint_err(a, t, f))
            rows[name] = (1000 * np.mean(times), 1000 * np.median(times), 1000 * np.mean(cpu),
                          np.mean(px), np.mean(cost), np.mean(err))

        def torque(f, a, t, key):
            torque_pull_frame(tprob, a, t, tracks[f], weight,
                              n_iterations=torque_settings.n_iterations,
                              tolerance=torque_settings.tolerance,
                              max_step=torque_settings.max_step)
            return a, t

        def torque_image(f, a, t, key):
            torque_pull_frame(tprob, a, t, tracks[f], weight,
                              n_iterations=torque_settings.n_iterations,
                              tolerance=torque_settings.tolerance,
                              max_step=torque_settings.max_step, sagittal=False)
            return a, t

        def lsq(f, a, t, key):
            lsq_pull_frame(prob, a, t, tracks[f], weight, key, key,
                           n_iterations=settings.lsq_iterations, damping=settings.damping,
                           smoothness=settings.smoothness, prior=settings.prior,
                           tolerance=settings.lsq_tolerance)
            return a, t

        def scipy_lsq(f, a, t, key):
            def both(theta):
                aa, tt = a.copy(), t.copy()
                prob.set_params(theta, aa, tt)
                return lsq_residuals_and_jacobian(prob, aa, tt, tracks[f], weight, key, key,
                                                  smoothness=settings.smoothness,
                                                  prior=settings.prior)

            sol = least_squares(lambda th: both(th)[0], key, jac=lambda th: both(th)[1],
                                method="trf")
            prob.set_params(sol.x, a, t)
            return a, t

        def initial(f, a, t, key):
            return a, t

        run("initial (key-frame interpolation)", initial)
        run("torque pull (paper, influence 2)", torque)
        run("torque, image-normal steps (before)", torque_image)
        run("lsq pull (LM, numba)", lsq)
        if not args.skip_scipy:
            run("scipy least_squares (trf)", scipy_lsq)

    print(f"horse: {skeleton.n_segments} segments, {len(CONTOURS)} contours, "
          f"{anchors.n_points} vertices, {prob.n_params} lsq parameters, "
          f"{len(frames)} frames, BLAS threads = 1, load average {os.getloadavg()[0]:.1f}")
    head = (f"{'method':36s} {'ms/frame':>9s} {'median':>8s} {'cpu ms':>8s} {'resid px':>9s} "
            f"{'cost px^2':>11s} {'3D err %h':>9s}")
    print(head)
    print("-" * len(head))
    for name, (mean, med, cpu, px, cost, err) in rows.items():
        print(f"{name:36s} {mean:9.2f} {med:8.2f} {cpu:8.2f} {px:9.4f} {cost:11.4f} {err:9.3f}")
    t_ms = rows["torque pull (paper, influence 2)"][0]
    l_ms = rows["lsq pull (LM, numba)"][0]
    sc = rows.get("scipy least_squares (trf)")
    better = sc is None or rows["lsq pull (LM, numba)"][4] <= sc[4] * (1 + 1e-6)
    print(f"targets: torque <= 5 ms/frame: {'met' if t_ms <= 5 else 'MISSED'} ({t_ms:.2f}); "
          f"lsq <= 25 ms/frame: {'met' if l_ms <= 25 else 'MISSED'} ({l_ms:.2f}); "
          f"lsq cost <= scipy cost: {'met' if better else 'MISSED'}")
    if args.anchor_frames > 1:
        # warm up the compiled kernels of the whole pull (prediction, branches, polish)
        with threadpool_limits(limits=1, user_api="blas"):
            one_anchor_rows(4, 0.0)
            print(f"\none anchor frame (pull_keypoints defaults), horse trot with travel, "
                  f"through a BVH file, {args.anchor_frames} frames at 30 fps, "
                  f"load average {os.getloadavg()[0]:.1f}")
            head = f"{'case':8s} {'method':36s} {'ms/frame':>9s} {'cpu ms':>8s} {'3D err %h':>9s}"
            print(head)
            print("-" * len(head))
            for noise in (0.0, 1.0):
                for name, (ms, cpu, err) in one_anchor_rows(args.anchor_frames, noise).items():
                    case = "exact" if noise == 0 else f"{noise:g} px"
                    print(f"{case:8s} {name:36s} {ms:9.1f} {cpu:8.1f} {err:9.2f}")
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    return rows


if __name__ == "__main__":
    main()
