"""Benchmark: batch throughput on 1 vs 2 Dask workers, and Dask's overhead per item.

Items: 16 synthetic trot clips (:func:`fauna_nb.batch.examples.synthetic_cohort`:
keypoints of the joints of the full 83-segment horse through an orthographic
side camera, a BVH model posed as in the first frame), ``--frames`` frames
each at 50 fps. Each item reads its files, pulls the model (torque pull),
tabulates the motion, detects hoof events and strides and writes its outputs
atomically (``force=True``: every round recomputes every item).

Measured in the same run, each ``--rounds`` times (the table gives the
median), after a warm-up that compiles the numba kernels and imports fauna_nb
in every worker:

* **plain loop** (the baseline): ``run_batch(..., dask=False)``, the items one
  after another in this process;
* **Dask, 1 worker** and **Dask, 2 workers**: ``run_batch`` on a
  :func:`fauna_nb.batch.local_cluster` (processes, one thread each, BLAS and
  numba pinned), started once per size (its start-up time is printed apart).

Targets: 2 workers >= 1.7x the items per second of 1 worker on 2 cores; the
Dask 1-worker time per item at most 10 % above the plain loop's. The machine
load (``os.getloadavg``) before and after is printed: on a shared machine the
ratio is bounded by the cores other jobs leave free. Run::

    OMP_NUM_THREADS=1 python benchmarks/bench_batch.py [--frames 150] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

try:
    from _common import print_table
except ImportError:  # run from elsewhere
    from benchmarks._common import print_table

from fauna_nb.batch import local_cluster, read_manifest, run_batch
from fauna_nb.batch.examples import synthetic_cohort

N_ITEMS = 16


def _load() -> str:
    return "/".join(f"{v:.2f}" for v in os.getloadavg())


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=150, help="frames per item (default 150)")
    ap.add_argument("--rounds", type=int, default=3, help="timed rounds per mode (default 3)")
    ap.add_argument("--skeleton", choices=("horse", "toy"), default="horse")
    args = ap.parse_args(argv)
    load_before = _load()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        manifest = synthetic_cohort(tmp / "cohort", gaits=("trot",), clips=N_ITEMS,
                                    n_frames=args.frames, shift=4, skeleton=args.skeleton)
        t_gen = time.perf_counter() - t0
        items = read_manifest(manifest)
        assert len(items) == N_ITEMS
        run_batch(items[:1], tmp / "warm", dask=False, progress=False)  # compile / cache

        times = {"loop": [], 1: [], 2: []}
        startup = {}
        clusters = {}
        for n in (1, 2):
            t0 = time.perf_counter()
            clusters[n] = local_cluster(n)
            run_batch(items[:n], tmp / f"warm{n}", scheduler=clusters[n], progress=False)
            startup[n] = time.perf_counter() - t0
        try:
            for r in range(args.rounds):
                for mode in ("loop", 1, 2):  # interleaved: load changes hit every mode
                    out = tmp / f"out-{mode}-{r}"
                    t0 = time.perf_counter()
                    if mode == "loop":
                        res = run_batch(items, out, dask=False, progress=False, force=True)
                    else:
                        res = run_batch(items, out, scheduler=clusters[mode], progress=False,
                                        force=True)
                    times[mode].append(time.perf_counter() - t0)
                    assert res.counts["done"] == N_ITEMS, res.table()
        finally:
            for c in clusters.values():
                c.close()
    load_after = _load()
    med = {k: statistics.median(v) for k, v in times.items()}
    rows = []
    for mode, label in (("loop", "plain loop (baseline)"), (1, "Dask, 1 worker"),
                        (2, "Dask, 2 workers")):
        t = med[mode]
        rows.append([label, f"{t:.2f}", f"{t / N_ITEMS:.3f}", f"{N_ITEMS / t:.2f}",
                     f"{med[1] / t:.2f}x", f"{100 * (t - med['loop']) / med['loop']:+.1f} %",
                     " ".join(f"{v:.2f}" for v in times[mode])])
    print_table(
        f"batch: {N_ITEMS} items x {args.frames} frames ({args.skeleton} skeleton), median of "
        f"{args.rounds} rounds; cpus {os.cpu_count()}",
        ["mode", "wall s", "s/item", "items/s", "vs 1 worker", "vs loop", "rounds (s)"],
        rows,
    )
    print(f"\nthroughput 2 vs 1 workers: {med[1] / med[2]:.2f}x (target >= 1.7x)")
    print(f"Dask overhead per item (1 worker vs plain loop): "
          f"{1000 * (med[1] - med['loop']) / N_ITEMS:+.1f} ms = "
          f"{100 * (med[1] - med['loop']) / med['loop']:+.1f} % (target <= 10 %)")
    print(f"cluster start-up incl. first item: 1 worker {startup[1]:.1f} s, "
          f"2 workers {startup[2]:.1f} s; making the items {t_gen:.1f} s")
    print(f"load average (1/5/15 min) before {load_before}, after {load_after}")


if __name__ == "__main__":
    main()
