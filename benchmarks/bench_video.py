"""Benchmark: decoding, the frame cache and backward stepping.

Run with ``python benchmarks/bench_video.py``. Prints one table; every baseline
is measured in the same run on the same file.

Files:

* ``H.264 960x540``: the bundled Muybridge clip (H.264, key frames 36-80
  frames apart), the codec the targets are about.
* ``MPEG-4 640x480``: the first 300 frames of that clip resized to 640x480 and
  encoded into a temporary folder with ``cv2.VideoWriter`` (fourcc ``mp4v``,
  GOP 120 frames). This OpenCV build has no H.264 *encoder* (``avc1``, ``H264``
  and ``X264`` fail: only ``h264_v4l2m2m``, which needs hardware), so the
  640x480 rows use MPEG-4 Part 2 with a long GOP instead.

Rows:

* sequential decode + edge pipeline (frames/s): ``edge_pipeline().run(video)``
  vs a bare ``cap.read()`` loop doing the same OpenCV calls;
* cached random access (ms/frame): random indices into frames already in the cache;
* backward stepping, uncached (ms/frame): from a cold start, frames ``n-1, n-2,
  ...`` vs a plain ``cap.set(CAP_PROP_POS_FRAMES, i); cap.read()`` per frame;
* random jumps, uncached (ms/frame): for information; both must seek.

Second table, "back ends": the default PyAV reader (``backend="pyav"``) beside
today's OpenCV seek path (``backend="opencv"``, the reader fauna_nb used before),
both through ``open_video`` with the same cache, on the bundled clip and on a
catalogue-style H.264 file with B-frames (``fauna_nb.video.catalogue`` settings:
x264, 3 B-frames, key frame every 12 frames; 240 frames of the clip resized to
640x360): random jumps (ms/frame, cache emptied before each jump), backward
stepping from the end (ms/frame, read-ahead allowed: that is what it is for),
sequential reading (frames/s, decode + RGB), opening (ms: PyAV builds its frame
index, OpenCV probes the length; PyAV's in-memory index cache is emptied first).
Rounds alternate between the back
ends; medians are printed. ``--only backends`` runs just this table.

Threads: BLAS pinned to 1 (threadpoolctl); OpenCV image functions to 1
(``cv2.setNumThreads(1)``); the FFmpeg decoder keeps its default threads, for
both fauna_nb and the baselines. Times are wall clock (decoding is
multi-threaded), so a loaded machine slows every column alike; the load
average is printed.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
from _common import raw_edge_buffers, raw_edges, single_threaded_blas

from fauna_nb.data import race_horse_path
from fauna_nb.image import edge_pipeline
from fauna_nb.video import open_video

GOP = 120


def synthesise(path: Path, n_frames: int = 300, size=(640, 480)) -> Path:
    """Resize the sample clip's first frames into an MPEG-4 file with a long GOP."""
    src = cv2.VideoCapture(str(race_horse_path()))
    writer = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"mp4v"), 24.0,
                             size, [cv2.VIDEOWRITER_PROP_GOP_SIZE, GOP])
    if not writer.isOpened():
        raise RuntimeError("cv2.VideoWriter cannot write mp4v here")
    for _ in range(n_frames):
        ok, bgr = src.read()
        if not ok:
            break
        writer.write(cv2.resize(bgr, size, interpolation=cv2.INTER_AREA))
    writer.release()
    src.release()
    return path


def _ours_fps(path: Path) -> float:
    pipeline = edge_pipeline()
    with open_video(path, cache_mb=64) as video:
        n = len(video)
        out = np.empty((video.height, video.width), np.float32)
        t0 = time.perf_counter()
        for i in range(n):  # what run() does, without holding n maps in memory
            pipeline.apply(video[i], out=out)
        return n / (time.perf_counter() - t0)


def _raw_fps(path: Path) -> float:
    cap = cv2.VideoCapture(str(path))
    w = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
    h = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    bufs = raw_edge_buffers(h, w)
    t0 = time.perf_counter()
    count = 0
    while True:
        ok, bgr = cap.read()
        if not ok:
            break
        cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB, dst=bgr)  # the RGB frames fauna_nb hands out
        raw_edges(bgr, bufs)
        count += 1
    fps = count / (time.perf_counter() - t0)
    cap.release()
    return fps


def sequential(path: Path, rounds: int = 3) -> tuple[float, float, int]:
    """Frames per second, (fauna_nb decode + pipeline, raw OpenCV loop), median of rounds.

    The two are run alternately so that changes in machine load hit both alike.
    Opening the file is not timed.
    """
    ours, raw = [], []
    for _ in range(rounds):
        ours.append(_ours_fps(path))
        raw.append(_raw_fps(path))
    with open_video(path, cache_mb=8) as video:
        n = len(video)
    return float(np.median(ours)), float(np.median(raw)), n


def cached_random(path: Path, rng) -> tuple[float, float]:
    """ms per access: (VideoSource cache hit, ProcessedVideo cache hit)."""
    with open_video(path, cache_mb=1024) as video:
        n = min(len(video), 150)
        for i in range(n):
            video[i]
        pv = edge_pipeline().on(video, cache_mb=1024)
        for i in range(n):
            pv[i]
        idx = rng.integers(0, n, 2000)
        t0 = time.perf_counter()
        for i in idx:
            video[int(i)]
        frame_ms = 1e3 * (time.perf_counter() - t0) / len(idx)
        t0 = time.perf_counter()
        for i in idx:
            pv[int(i)]
        edge_ms = 1e3 * (time.perf_counter() - t0) / len(idx)
    return frame_ms, edge_ms


def plain_seek_read(path: Path, indices) -> float:
    """ms per frame for ``cap.set(POS_FRAMES, i); cap.read()``."""
    cap = cv2.VideoCapture(str(path))
    cap.read()
    t0 = time.perf_counter()
    for i in indices:
        cap.set(cv2.CAP_PROP_POS_FRAMES, int(i))
        ok, bgr = cap.read()
        assert ok
        cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB, dst=bgr)
    ms = 1e3 * (time.perf_counter() - t0) / len(indices)
    cap.release()
    return ms


def ours_uncached(path: Path, indices) -> float:
    """ms per frame through a fresh VideoSource (only what it caches itself helps)."""
    with open_video(path) as video:
        video.cache.clear()
        t0 = time.perf_counter()
        for i in indices:
            video[int(i)]
        return 1e3 * (time.perf_counter() - t0) / len(indices)


def catalogue_h264(path: Path, n_frames: int = 240, size=(640, 360)) -> Path:
    """The clip's first frames, resized, as a catalogue-style H.264 MP4 with B-frames."""
    from fauna_nb.video.catalogue import KINDS, write_entry

    src = cv2.VideoCapture(str(race_horse_path()))
    frames = []
    while len(frames) < n_frames:
        ok, bgr = src.read()
        if not ok:
            break
        frames.append(cv2.cvtColor(cv2.resize(bgr, size, interpolation=cv2.INTER_AREA),
                                   cv2.COLOR_BGR2RGB))
    src.release()
    entry = next(k for k in KINDS if k.name == "h264_bframes")
    return write_entry(entry, path, np.stack(frames))


def _jumps_ms(path, backend, indices) -> float:
    with open_video(path, backend=backend) as video:
        video[0]
        t0 = time.perf_counter()
        for i in indices:
            video.cache.clear()
            video[int(i)]
        return 1e3 * (time.perf_counter() - t0) / len(indices)


def _backward_ms(path, backend, steps) -> float:
    with open_video(path, backend=backend) as video:
        n = len(video)
        video[0]
        t0 = time.perf_counter()
        for i in range(n - 1, max(-1, n - 1 - steps), -1):
            video[i]
        return 1e3 * (time.perf_counter() - t0) / min(steps, n)


def _open_ms(path, backend) -> float:
    """Opening a file (index or length probe) and reading frame 0, a fresh index each time."""
    from fauna_nb.video import frame_index

    frame_index._index_cache.clear()
    t0 = time.perf_counter()
    with open_video(path, backend=backend) as video:
        video[0]
    return 1e3 * (time.perf_counter() - t0)


def _sequential_fps(path, backend) -> float:
    with open_video(path, backend=backend, cache_mb=64) as video:
        n = len(video)
        t0 = time.perf_counter()
        for _ in video:
            pass
        return n / (time.perf_counter() - t0)


def backend_table(files: dict, rng, steps: int, rounds: int = 3) -> list:
    """Rows (file, measure, pyav, opencv, opencv/pyav or pyav/opencv, met)."""
    rows = []
    for label, path in files.items():
        with open_video(path, cache_mb=1) as a, open_video(path, backend="opencv",
                                                           cache_mb=1) as b:
            n_av, n_cv = len(a), len(b)
        jumps = rng.integers(0, min(n_av, n_cv), 30)
        res = {k: {"pyav": [], "opencv": []} for k in ("open", "jump", "back", "seq")}
        for _ in range(rounds):
            for backend in ("pyav", "opencv"):
                res["open"][backend].append(_open_ms(path, backend))
                res["jump"][backend].append(_jumps_ms(path, backend, jumps))
                res["back"][backend].append(_backward_ms(path, backend, steps))
                res["seq"][backend].append(_sequential_fps(path, backend))
        med = {k: {b: float(np.median(v)) for b, v in d.items()} for k, d in res.items()}
        rows.append((label, f"frames (len): pyav {n_av}, opencv {n_cv}", None, None, None, None))
        for key, what in (("jump", "random jump, uncached (ms)"),
                          ("back", "backward step (ms)"), ("open", "open + frame 0 (ms)")):
            av_, cv_ = med[key]["pyav"], med[key]["opencv"]
            rows.append((label, what, av_, cv_, cv_ / av_, av_ <= cv_ if key != "open" else None))
        av_, cv_ = med["seq"]["pyav"], med["seq"]["opencv"]
        rows.append((label, "sequential read (frames/s)", av_, cv_, av_ / cv_, None))
    return rows


def print_backend_table(rows) -> None:
    header = (f"{'file':<17} | {'measure':<34} | {'pyav':>8} | {'opencv':>8} | "
              f"{'speed-up':>8} | result")
    print("\nback ends: PyAV (default) vs OpenCV seek path (before), same run")
    print(header)
    print("-" * len(header))
    for label, what, av_, cv_, ratio, met in rows:
        if av_ is None:
            print(f"{label:<17} | {what}")
            continue
        result = "" if met is None else ("met: pyav <= opencv" if met else "MISSED")
        print(f"{label:<17} | {what:<34} | {av_:8.2f} | {cv_:8.2f} | {ratio:7.2f}x | {result}")
    print("speed-up: opencv time / pyav time (ms rows), pyav / opencv rate (frames/s row)")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=150, help="backward steps per run")
    parser.add_argument("--only", choices=["all", "backends"], default="all",
                        help="'backends': only the PyAV-vs-OpenCV table")
    args = parser.parse_args(argv)
    cv2.setNumThreads(1)
    rng = np.random.default_rng(0)
    import av

    print(f"fauna_nb video benchmark | OpenCV {cv2.__version__} | PyAV {av.__version__} | "
          f"{os.cpu_count()} CPUs | load {os.getloadavg()[0]:.1f}")
    print("threads: BLAS 1, OpenCV functions 1, FFmpeg decoder default; wall-clock times")
    with single_threaded_blas(), tempfile.TemporaryDirectory() as tmp:
        files = {"H.264 960x540": race_horse_path(),
                 "H.264 B 640x360": catalogue_h264(Path(tmp) / "catalogue_h264.mp4")}
        print_backend_table(backend_table(files, rng, args.steps))
    if args.only == "backends":
        return 0
    rows = []
    with single_threaded_blas(), tempfile.TemporaryDirectory() as tmp:
        files = {"MPEG-4 640x480": synthesise(Path(tmp) / "synthetic_640x480.mp4"),
                 "H.264 960x540": race_horse_path()}
        for label, path in files.items():
            ours, raw, n = sequential(path)
            rows.append((label, "sequential decode+edges (frames/s)", ours, raw,
                         ours / raw, ">= 150 fps" if "640" in label else "", ours >= 150
                         if "640" in label else None))
            frame_ms, edge_ms = cached_random(path, rng)
            rows.append((label, "cached random access, frame (ms)", frame_ms, None, None,
                         "<= 1 ms", frame_ms <= 1.0))
            rows.append((label, "cached random access, edges (ms)", edge_ms, None, None,
                         "<= 1 ms", edge_ms <= 1.0))
            start = n - 1
            backward = list(range(start, start - args.steps, -1))
            ms_ours = ours_uncached(path, backward)
            ms_seek = plain_seek_read(path, backward)
            rows.append((label, "backward step, uncached (ms)", ms_ours, ms_seek,
                         ms_seek / ms_ours, ">= 5x faster", ms_seek / ms_ours >= 5))
            jumps = rng.integers(0, n, 30)
            ms_ours = ours_uncached(path, jumps)
            ms_seek = plain_seek_read(path, jumps)
            rows.append((label, "random jump, uncached (ms)", ms_ours, ms_seek,
                         ms_seek / ms_ours, "(info)", None))
    header = (f"{'file':<15} | {'measure':<36} | {'fauna_nb':>9} | {'baseline':>9} | "
              f"{'speed-up':>8} | {'target':<12} | result")
    print(header)
    print("-" * len(header))
    for label, what, ours, base, ratio, target, met in rows:
        base_s = f"{base:9.2f}" if base is not None else f"{'':9}"
        if "frames/s" in what and ratio is not None:
            ratio_s = f"{ratio:7.2f}x"  # fauna_nb / raw throughput
        else:
            ratio_s = f"{ratio:7.1f}x" if ratio is not None else f"{'':8}"
        result = "" if met is None else ("met" if met else "MISSED")
        print(f"{label:<15} | {what:<36} | {ours:9.3f} | {base_s} | {ratio_s} | {target:<12} | "
              f"{result}")
    print("baselines: frames/s rows: bare cv2 read loop + the same OpenCV calls (speed-up = "
          "fauna_nb/raw throughput); ms rows: cap.set(POS_FRAMES, i) + cap.read() per frame")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
