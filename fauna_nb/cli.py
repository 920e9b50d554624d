"""The ``fauna-nb`` command line.

Subcommands:

* ``pull``: pull a BVH model through 2D keypoint tracks (DeepLabCut CSV/H5)
  and write the motion as BVH::

      fauna-nb pull --model MODEL.bvh --keypoints TRACKS.csv --anchor-frame 0 \\
          --camera ortho --scale S --center CX,CY [--method lsq|torque] --out OUT.bvh \\
          [--limits human|horse|none|auto|FILE.json] [--keyframes 0,30,60]
          [--iterations N] [--tolerance T]

  A negative centre coordinate needs the ``=`` form: ``--center=-120,300``.

* ``demo``: the quickstart pipeline on the bundled Muybridge clip (fit the
  horse to frame 0, track the bundled contours, anchor, pull) writing
  ``motion.csv``, ``motion.png``, ``project.fauna`` and ``motion.bvh``::

      fauna-nb demo [--out DIR] [--frames N] [--method torque|lsq]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

__all__ = ["main"]


def _pair(text: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected two numbers 'X,Y', got {text!r}") from None
    return a, b


def _mapping(text: str) -> list[tuple[str, str]]:
    """``PART=SEGMENT``, or a preset name of :mod:`fauna_nb.io.keypoint_maps` (all its pairs)."""
    if "=" not in text:
        from fauna_nb.io.keypoint_maps import PRESETS, segment_map

        try:
            return list(segment_map(text).items())
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected BODYPART=SEGMENT or a preset ({', '.join(sorted(PRESETS))}), "
                f"got {text!r}"
            ) from None
    a, b = text.split("=", 1)
    return [(a.strip(), b.strip())]


class _ExtendMap(argparse.Action):
    """``--map`` values in order: a preset's pairs, then explicit pairs that override them."""

    def __call__(self, parser, namespace, values, option_string=None):
        setattr(namespace, self.dest, [*(getattr(namespace, self.dest) or []), *values])


_COMMANDS = {
    "pull": (
        "pull a BVH model through DeepLabCut keypoint tracks and write BVH",
        "Anchor every bodypart to the segment of the same name in the anchor frame "
        "(pose from MODEL.bvh), pull the model in every other frame, write the motion.",
    ),
    "demo": (
        "run the quickstart pipeline on the bundled Muybridge clip",
        "Fit the horse to frame 0 of Muybridge's race horse, track the bundled "
        "contours, anchor them, pull the model and write motion.csv, motion.png, project.fauna "
        "and motion.bvh.",
    ),
    "batch": (
        "run every clip of a manifest on Dask (or in-process shards)",
        "Each manifest row is a clip (a project file, or keypoints + model "
        "[+ video]); each is tracked, pulled and analysed for gait into DIR/items/<id>/, "
        "written atomically; the strides of all clips go to DIR/cohort.parquet. Items whose "
        "outputs are complete and whose inputs and settings are unchanged are skipped.",
    ),
}
"""``name: (help, description)`` of every sub-command."""


def _subcommand(sub, name: str, run) -> argparse.ArgumentParser:
    """Add the sub-command ``name`` (help from :data:`_COMMANDS`), which calls ``run(args)``."""
    help_line, description = _COMMANDS[name]
    p = sub.add_parser(name, help=help_line, description=description)
    p.set_defaults(func=run)
    return p


def _add_pull(sub) -> None:
    p = _subcommand(sub, "pull", _run_pull)
    p.add_argument("--model", required=True, help="BVH file: skeleton and its anchor-frame pose")
    p.add_argument("--keypoints", required=True, help="DeepLabCut .csv or .h5 tracks (pixels)")
    p.add_argument("--anchor-frame", type=int, default=0, help="frame of the anchors (default 0)")
    p.add_argument("--camera", choices=("ortho", "perspective"), default="ortho")
    p.add_argument("--scale", type=float,
                   help="ortho: pixels per model length unit (see --bvh-scale)")
    p.add_argument("--center", type=_pair, required=True,
                   help="pixel position CX,CY of the world origin (principal point); a "
                        "negative CX needs the = form: --center=-120,300")
    p.add_argument("--focal", type=float, help="perspective: focal length, pixels")
    p.add_argument("--distance", type=float, help="perspective: camera distance, model units")
    p.add_argument("--method", choices=("torque", "lsq"), default="lsq",
                   help="lsq (default: Levenberg-Marquardt with a temporal regulariser, the "
                        "more accurate in depth) or torque (the paper's pull, faster)")
    p.add_argument("--likelihood", type=float, default=0.6,
                   help="keypoints below this likelihood are missing (default 0.6)")
    p.add_argument("--map", type=_mapping, action=_ExtendMap, default=[], metavar="PART=SEGMENT",
                   help="anchor bodypart PART to SEGMENT (repeatable); or a preset name, "
                        "horse10 or superanimal_quadruped, mapping those keypoint sets to the "
                        "horse model's segments; default: same name")
    p.add_argument("--bvh-scale", type=float, default=1.0,
                   help="model length units per BVH file unit, for reading and writing "
                        "(default 1: file units; e.g. 0.05644 for CMU files in metres)")
    p.add_argument("--fps", type=float, help="frame rate of the output (default: the model's)")
    p.add_argument("--keyframes", type=_keyframe_list, metavar="F1,F2,...",
                   help="further key frames: their poses are taken from MODEL.bvh's frames "
                        "(or --keyframes-bvh) and held; the pull starts from them")
    p.add_argument("--keyframes-bvh", metavar="FILE",
                   help="BVH with the key-frame poses (same joints as the model)")
    p.add_argument("--limits", metavar="human|horse|none|auto|FILE.json",
                   help="joint limits: the human or horse defaults by segment name, none, "
                        "auto (inferred from joint names: CMU, Mixamo, Bandai-style...), or a "
                        "JSON file {segment: {min_deg: [x,y,z], max_deg: [x,y,z]}}; default: "
                        "the model's own (a BVH has none)")
    p.add_argument("--iterations", type=int,
                   help="iteration cap per frame (torque: sweeps, default 300; lsq: "
                        "Levenberg-Marquardt iterations, default 100)")
    p.add_argument("--tolerance", type=float,
                   help="convergence tolerance (torque: mean residual change in px, default "
                        "1e-4; lsq: relative cost decrease, default 1e-7)")
    p.add_argument("--no-branches", dest="branches", action="store_false",
                   help="no depth-branch disambiguation (by default a bone whose depth "
                        "turns against the motion of the previous frames is mirrored and "
                        "the frame re-solved, kept when it fits as well)")
    p.add_argument("--smooth-passes", type=int, default=0, metavar="N",
                   help="two-sided refinement after the sequential pull: N sweeps re-solving "
                        "every frame toward the mean of its neighbours, weighted by the "
                        "keypoints' noise level estimated from the residuals (default 0: "
                        "off; no effect on exact keypoints)")
    p.add_argument("--out", required=True, help="output BVH file")


def _camera(args):
    from fauna_nb.capture import OrthographicCamera, PerspectiveCamera

    cx, cy = args.center
    if args.camera == "ortho":
        if args.scale is None:
            raise SystemExit("fauna-nb pull: --camera ortho needs --scale")
        return OrthographicCamera(args.scale, cx, cy)
    if args.focal is None or args.distance is None:
        raise SystemExit("fauna-nb pull: --camera perspective needs --focal and --distance")
    return PerspectiveCamera(args.focal, cx, cy, args.distance)


def _keyframe_list(text: str) -> list[int]:
    try:
        out = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected frames 'F1,F2,...', got {text!r}") from None
    if not out or min(out) < 0:
        raise argparse.ArgumentTypeError(f"expected non-negative frames 'F1,F2,...', got {text!r}")
    return out


def _apply_limits(skeleton, choice, pose_rotations):
    """The skeleton with the joint limits chosen by ``--limits``."""
    from fauna_nb.model.limits import default_horse_limits, default_human_limits, with_limits
    from fauna_nb.model.limits_by_name import limits_by_name, load_limits_json

    if choice is None or choice == "none":
        return with_limits(skeleton, {s.name: None for s in skeleton.segments})
    if choice == "human":
        return with_limits(skeleton, default_human_limits(), strict=False)
    if choice == "horse":
        return with_limits(skeleton, default_horse_limits(), strict=False)
    if choice == "auto":
        return with_limits(skeleton, limits_by_name(skeleton, pose_rotations))
    try:
        lim = load_limits_json(choice, skeleton)
    except ValueError as exc:
        raise SystemExit(f"fauna-nb pull: --limits: {exc}") from None
    return with_limits(skeleton, lim)


def _run_pull(args) -> int:
    from fauna_nb.capture.keypoint_pull import pull_keypoints
    from fauna_nb.io.bvh import read_bvh, write_bvh
    from fauna_nb.io.dlc import read_dlc

    camera = _camera(args)
    if not (np.isfinite(args.bvh_scale) and args.bvh_scale > 0):
        raise SystemExit(f"fauna-nb pull: --bvh-scale must be positive, got {args.bvh_scale}")
    skeleton, model_motion = read_bvh(args.model, scale=args.bvh_scale)
    tracks = read_dlc(args.keypoints, likelihood_threshold=args.likelihood)
    n_frames = tracks.n_frames
    a = args.anchor_frame
    if not 0 <= a < n_frames:
        raise SystemExit(f"fauna-nb pull: --anchor-frame {a} outside the tracks' 0..{n_frames - 1}")
    pose_frame = a if a < model_motion.n_frames else 0
    pose = model_motion.pose(pose_frame)
    keyframes = {}
    if args.keyframes:
        src_name = args.keyframes_bvh or args.model
        if args.keyframes_bvh:
            ksk, kmo = read_bvh(args.keyframes_bvh, scale=args.bvh_scale)
            if ksk.names != skeleton.names:
                raise SystemExit(f"fauna-nb pull: --keyframes-bvh {args.keyframes_bvh}: its "
                                 "joints differ from the model's")
        else:
            kmo = model_motion
        for f in args.keyframes:
            if f >= n_frames or f >= kmo.n_frames:
                raise SystemExit(f"fauna-nb pull: --keyframes {f}: {src_name} has "
                                 f"{kmo.n_frames} frames, the tracks {n_frames}")
            if f != a:
                keyframes[f] = kmo.pose(f)
    elif args.keyframes_bvh:
        raise SystemExit("fauna-nb pull: --keyframes-bvh needs --keyframes F1,F2,...")
    if args.limits is not None:
        skeleton = _apply_limits(skeleton, args.limits, pose.rotations)
    fps = args.fps or tracks.fps or model_motion.fps
    t0 = time.perf_counter()
    try:
        out = pull_keypoints(skeleton, pose, tracks.points, camera, bodyparts=tracks.bodyparts,
                             anchor_frame=a, mapping=dict(args.map), method=args.method, fps=fps,
                             keyframes=keyframes, iterations=args.iterations,
                             tolerance=args.tolerance, branches=args.branches,
                             smooth_passes=args.smooth_passes)
    except ValueError as exc:
        raise SystemExit(f"fauna-nb pull: {exc}") from None
    dt = time.perf_counter() - t0
    if out.skipped:
        print(f"fauna-nb pull: ignoring bodyparts without a segment: {out.skipped}",
              file=sys.stderr)
    if out.missing:
        print(f"fauna-nb pull: bodyparts missing in the anchor frame do not pull: {out.missing}",
              file=sys.stderr)
    result = out.result
    write_bvh(args.out, skeleton, result.motion, scale=args.bvh_scale)
    res = result.residuals[result.frames] if len(result.frames) else result.residuals
    print(
        f"pulled {len(result.frames)} frames with {len(out.bodyparts)} keypoints ({args.method}) "
        f"in {dt:.2f} s; mean residual {np.nanmean(res):.3f} px (max {np.nanmax(res):.3f}); "
        f"wrote {args.out}"
    )
    return 0


def _add_demo(sub) -> None:
    p = _subcommand(sub, "demo", _run_demo)
    p.add_argument("--out", default="fauna_demo", help="output folder (default: fauna_demo)")
    p.add_argument("--frames", type=int, default=24,
                   help="frames to track and pull from frame 0 (default 24, at least 2)")
    p.add_argument("--method", choices=("torque", "lsq"), default="torque",
                   help="pull method (default torque)")
    _add_quiet(p)


def _add_quiet(p) -> None:
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")


def _run_demo(args) -> int:
    from fauna_nb.demo import run_demo

    if args.frames < 2:
        print(f"fauna-nb demo: --frames must be at least 2, got {args.frames}", file=sys.stderr)
        return 2
    run_demo(args.out, n_frames=args.frames, method=args.method, progress=not args.quiet)
    return 0


def _add_batch(sub) -> None:
    p = _subcommand(sub, "batch", _run_batch)
    p.add_argument("manifest", help="manifest CSV (see docs/batch.md)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--workers", type=int,
                   help="local cluster: worker processes (default: the cores available)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="an existing Dask scheduler, e.g. tcp://HOST:8786 (default: start a "
                        "local cluster)")
    p.add_argument("--shard", metavar="I/N",
                   help="run only shard I of N (0 <= I < N; 'slurm' reads the job array's "
                        "task id and count), in this process: for plain job arrays")
    p.add_argument("--no-dask", action="store_true", help="run the items in this process")
    p.add_argument("--retries", type=int, default=1,
                   help="further attempts for a failing item (default 1)")
    p.add_argument("--worker-deaths", type=int, default=3,
                   help="local cluster: workers that may die under one item (default 3)")
    p.add_argument("--force", action="store_true", help="recompute items that are current")
    p.add_argument("--collect", action="store_true",
                   help="only gather the cohort table from finished items (after shards)")
    _add_quiet(p)


def _run_batch(args) -> int:
    from fauna_nb.batch import ManifestError, collect, read_manifest, run_batch

    try:
        items = read_manifest(args.manifest)
    except (ManifestError, FileNotFoundError) as exc:
        print(f"fauna-nb batch: {exc}", file=sys.stderr)
        return 2
    if args.collect:
        cohort = collect(items, args.out)
        missing = cohort.attrs.get("missing", [])
        print(f"cohort of {len(items) - len(missing)} items ({len(cohort)} strides) in "
              f"{args.out}/cohort.parquet" + (f"; not finished: {missing}" if missing else ""))
        return 1 if missing else 0
    try:
        result = run_batch(items, args.out, scheduler=args.scheduler, workers=args.workers,
                           dask=not args.no_dask, shard=args.shard, retries=args.retries,
                           worker_deaths=args.worker_deaths, force=args.force,
                           progress=not args.quiet)
    except ValueError as exc:
        print(f"fauna-nb batch: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fauna-nb batch: interrupted; finished items are kept, run the same command "
              "again to do the rest", file=sys.stderr)
        return 130
    c = result.counts
    if not args.quiet:
        print(f"fauna-nb batch: {c['done']} done, {c['skipped']} skipped (current), "
              f"{c['failed']} failed in {result.seconds:.1f} s; outputs in {args.out}")
    for r in result.failed:
        print(f"  FAILED {r['id']} ({r.get('where') or 'row ' + str(r['row'])}, "
              f"{r.get('attempts')} attempts): "
              f"{r['error']}", file=sys.stderr)
    return 1 if result.failed else 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``fauna-nb``."""
    parser = argparse.ArgumentParser(
        prog="fauna-nb",
        description="3D articulated motion of horses and people from monocular video.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_pull(sub)
    _add_demo(sub)
    _add_batch(sub)
    return parser


def main(argv=None) -> int:
    """Run the command line; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    return int(args.func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
