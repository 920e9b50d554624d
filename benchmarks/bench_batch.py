"""Benchmark: batch throughput on 1 vs 2 Dask workers, and Dask's overhead per item.

Items: 16 synthetic trot clips (:func:`fauna_nb.batch.examples.synthetic_cohort`:
keypoints of the joints of the full 83-segment horse through an orthographic
side camera, a BVH model posed as in the first frame), ``--frames`` frames
each at 50 fps. Each item reads its files, pulls the model, tabulates the
motion, detects hoof events and strides and writes its outputs atomically
(``force=True``: every round recomputes every item).

Measured in the same run, each ``--rounds`` times, interleaved (the table
gives the median):

* **plain loop** (the baseline): ``run_batch(..., dask=False)``, the items one
  after another in this process;
* **Dask, 1 worker** and **Dask, 2 workers**: ``run_batch`` on a
  :func:`fauna_nb.batch.local_cluster` (processes, one thread each, BLAS and
  numba pinned).

What "overhead per item" means here: the **steady state** of a cluster that
is started and warmed (:class:`fauna_nb.batch.warmup.WarmUpPlugin`: imports
and numba caches loaded once per worker) before the timer starts, as the
plain loop's process is warmed (:func:`fauna_nb.batch.warmup.warm_up`) before
its timer; both timers cover the whole ``run_batch`` call (manifest items in,
outputs, cohort table and summary written). The one-off costs (cluster
start-up, warm-up) are printed apart, and also spread over the 16 items.

Both wall time and CPU time are measured. CPU seconds are those of this
process (client, scheduler, nannies; the items of the plain loop) plus the
worker processes of the cluster used; they do not depend on what else the
machine runs, while wall times on a shared machine do. Breakdown lines: the
items' own time inside the worker vs in the loop (``run_item``'s wall and
thread CPU seconds), the time outside the items, a no-op task's round trip,
the pickled sizes of an item and of a result.

Targets: 2 workers >= 1.7x the items per second of 1 worker on 2 cores; the
Dask 1-worker time at most 10 % above the plain loop's. The load average is
printed before, after and at every round: with other jobs on the machine, the
second worker does not get a free core (and Linux's autogroup scheduler gives
this whole process tree one session's share), so the 2-worker ratio measured
under load is a floor. Run::

    OMP_NUM_THREADS=1 python benchmarks/bench_batch.py [--frames 150] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import pickle
import statistics
import tempfile
import time
from pathlib import Path

try:
    from _common import print_table
except ImportError:  # run from elsewhere
    from benchmarks._common import print_table

import psutil
from distributed import Client

from fauna_nb.batch import local_cluster, read_manifest, run_batch
from fauna_nb.batch.examples import synthetic_cohort
from fauna_nb.batch.warmup import WarmUpPlugin, warm_up

N_ITEMS = 16


def _load() -> str:
    return "/".join(f"{v:.2f}" for v in os.getloadavg())


def _cpu(pids) -> float:
    """User + system CPU seconds of these processes (ended ones count 0)."""
    total = 0.0
    for pid in pids:
        try:
            t = psutil.Process(pid).cpu_times()
        except psutil.NoSuchProcess:
            continue
        total += t.user + t.system
    return total


def _noop(x):
    return x


def _round_trip_ms(client, n: int = 20) -> float:
    """Median milliseconds from submitting a no-op task to holding its result."""
    times = []
    for i in range(n):
        t0 = time.perf_counter()
        client.submit(_noop, i, pure=False).result()
        times.append(time.perf_counter() - t0)
    return 1000 * statistics.median(times)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=150, help="frames per item (default 150)")
    ap.add_argument("--rounds", type=int, default=3, help="timed rounds per mode (default 3)")
    ap.add_argument("--skeleton", choices=("horse", "toy"), default="horse")
    ap.add_argument("--idle-seconds", type=float, default=5.0,
                    help="seconds of idle cluster measured for its background CPU (default 5)")
    ap.add_argument("--defaults-rounds", type=int, default=1,
                    help="rounds of the 1-worker cluster with Dask's default settings "
                         "(quiet=False) and its own loop baseline (default 1; 0: skip)")
    args = ap.parse_args(argv)
    load_before = _load()
    me = os.getpid()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        manifest = synthetic_cohort(tmp / "cohort", gaits=("trot",), clips=N_ITEMS,
                                    n_frames=args.frames, shift=4, skeleton=args.skeleton)
        t_gen = time.perf_counter() - t0
        items = read_manifest(manifest)
        assert len(items) == N_ITEMS
        t0 = time.perf_counter()
        warm_up()  # the loop's process: imports, numba caches
        t_warm_loop = time.perf_counter() - t0

        clusters, clients, pids, startup, warm, trip, idle = {}, {}, {}, {}, {}, {}, {}

        def start(mode, n, **kw):
            t0 = time.perf_counter()
            clusters[mode] = local_cluster(n, **kw)
            clients[mode] = Client(clusters[mode], set_as_default=False)
            clients[mode].wait_for_workers(n)
            startup[mode] = time.perf_counter() - t0
            t0 = time.perf_counter()
            clients[mode].register_plugin(WarmUpPlugin())
            warm[mode] = time.perf_counter() - t0
            pids[mode] = list(clients[mode].run(os.getpid).values())
            trip[mode] = _round_trip_ms(clients[mode])
            # background work of the idle cluster: CPU ms per second of this process (its
            # scheduler, nannies, client) and its workers
            procs = [me] + pids[mode]
            c0, t0 = _cpu(procs), time.perf_counter()
            time.sleep(args.idle_seconds)
            idle[mode] = 1000 * (_cpu(procs) - c0) / (time.perf_counter() - t0)

        def stop(mode):
            clients.pop(mode).close()
            clusters.pop(mode).close()

        wall, cpu, item_wall, item_cpu = {}, {}, {}, {}
        loads, result_bytes = [], 0

        def measure(mode, r):
            nonlocal result_bytes
            out = tmp / f"out-{mode}-{r}"
            procs = [me] + pids.get(mode, [])
            c0, t0 = _cpu(procs), time.perf_counter()
            if mode in ("loop", "loop*"):
                res = run_batch(items, out, dask=False, progress=False, force=True)
            else:
                res = run_batch(items, out, scheduler=clients[mode], progress=False, force=True)
            wall.setdefault(mode, []).append(time.perf_counter() - t0)
            cpu.setdefault(mode, []).append(_cpu(procs) - c0)
            assert res.counts["done"] == N_ITEMS, res.table()
            item_wall.setdefault(mode, []).append(sum(x["seconds"] for x in res.results))
            item_cpu.setdefault(mode, []).append(sum(x["cpu_seconds"] for x in res.results))
            result_bytes = max(result_bytes, *(len(pickle.dumps(x)) for x in res.results))

        try:
            start(1, 1)
            start(2, 2)
            for r in range(args.rounds):
                loads.append(_load())
                for mode in ("loop", 1, 2):  # interleaved: load changes hit every mode
                    measure(mode, r)
            stop(1)
            stop(2)
            # Dask's own settings (profiler, 20 ms ticks ...): alone, beside a loop of its own
            start("defaults", 1, quiet=False)
            for r in range(args.defaults_rounds):
                loads.append(_load())
                for mode in ("loop*", "defaults"):
                    measure(mode, r)
            loads.append(_load())
        finally:
            for mode in list(clusters):
                stop(mode)
    load_after = _load()
    _report(args, wall, cpu, item_wall, item_cpu, startup, warm, trip, idle, t_gen,
            t_warm_loop, len(pickle.dumps(items[0])), result_bytes, load_before, load_after,
            loads)


def _report(args, wall, cpu, item_wall, item_cpu, startup, warm, trip, idle, t_gen,
            t_warm_loop, item_bytes, result_bytes, load_before, load_after, loads) -> None:
    med = {k: statistics.median(v) for k, v in wall.items()}
    mcpu = {k: statistics.median(v) for k, v in cpu.items()}
    rows = []
    for mode, label in (("loop", "plain loop (baseline)"), (1, "Dask, 1 worker"),
                        (2, "Dask, 2 workers")):
        t, c = med[mode], mcpu[mode]
        rows.append([label, f"{t:.2f}", f"{t / N_ITEMS:.3f}", f"{N_ITEMS / t:.2f}",
                     f"{med[1] / t:.2f}x", f"{100 * (t - med['loop']) / med['loop']:+.1f} %",
                     f"{c:.2f}", f"{100 * (c - mcpu['loop']) / mcpu['loop']:+.1f} %",
                     " ".join(f"{v:.2f}" for v in wall[mode])])
    print_table(
        f"batch: {N_ITEMS} items x {args.frames} frames ({args.skeleton} skeleton), median of "
        f"{args.rounds} interleaved rounds, steady state (clusters started and warmed before "
        f"the timer); cpus {os.cpu_count()}",
        ["mode", "wall s", "s/item", "items/s", "vs 1 worker", "wall vs loop", "CPU s",
         "CPU vs loop", "rounds wall (s)"],
        rows,
    )
    over = med[1] - med["loop"]
    print(f"\nthroughput 2 vs 1 workers: {med[1] / med[2]:.2f}x (target >= 1.7x)")
    print(f"Dask overhead per item, steady state (1 worker vs plain loop): wall "
          f"{1000 * over / N_ITEMS:+.1f} ms = {100 * over / med['loop']:+.1f} % (target <= 10 %); "
          f"CPU {1000 * (mcpu[1] - mcpu['loop']) / N_ITEMS:+.1f} ms = "
          f"{100 * (mcpu[1] - mcpu['loop']) / mcpu['loop']:+.1f} %")
    once = startup[1] + warm[1] - t_warm_loop
    print(f"including the one-off costs spread over {N_ITEMS} items (1-worker cluster start-up "
          f"{startup[1]:.1f} s + warm-up {warm[1]:.1f} s, minus the loop's warm-up "
          f"{t_warm_loop:.1f} s): {100 * (over + once) / med['loop']:+.1f} %")
    print("\nbreakdown (medians per item; in-item = run_item's own wall / thread-CPU time):")
    for mode, label in (("loop", "plain loop"), (1, "Dask, 1 worker"), (2, "Dask, 2 workers")):
        iw = statistics.median(item_wall[mode]) / N_ITEMS
        ic = statistics.median(item_cpu[mode]) / N_ITEMS
        outside = med[mode] - statistics.median(item_wall[mode]) / (1 if mode != 2 else 2)
        print(f"  {label:16s} in-item wall {1000 * iw:7.1f} ms, in-item CPU {1000 * ic:7.1f} ms, "
              f"outside the items {1000 * outside / N_ITEMS:+7.1f} ms/item")
    if "defaults" in wall:
        d, lp = statistics.median(wall["defaults"]), statistics.median(wall["loop*"])
        dc, lc = statistics.median(cpu["defaults"]), statistics.median(cpu["loop*"])
        print(f"  Dask's default settings (quiet=False: profiler on, 20 ms ticks), 1 worker, "
              f"{len(wall['defaults'])} round(s) after the others, beside a loop of their own: "
              f"wall {d:.2f} s vs loop {lp:.2f} s = {100 * (d - lp) / lp:+.1f} %, CPU {dc:.2f} s "
              f"vs {lc:.2f} s = {100 * (dc - lc) / lc:+.1f} % (quiet, above: "
              f"{100 * (mcpu[1] - mcpu['loop']) / mcpu['loop']:+.1f} % CPU)")
    print("  idle cluster background CPU (this process + its workers): " + ", ".join(
        f"{ {1: '1 worker', 2: '2 workers', 'defaults': '1 worker, Dask defaults'}[k]} "
        f"{v:.1f} ms/s" for k, v in idle.items()) + " (2 workers: beside the idle 1-worker one)")
    print(f"  no-op task round trip: 1 worker {trip[1]:.1f} ms, 2 workers {trip[2]:.1f} ms; "
          f"pickled item {item_bytes} B, largest result {result_bytes} B")
    print(f"  cluster start-up: 1 worker {startup[1]:.1f} s, 2 workers {startup[2]:.1f} s; "
          f"warm-up (all workers at once): 1 worker {warm[1]:.1f} s, 2 workers {warm[2]:.1f} s, "
          f"this process {t_warm_loop:.1f} s; making the items {t_gen:.1f} s")
    print(f"load average (1/5/15 min) before {load_before}, per round {', '.join(loads)}, "
          f"after {load_after}")


if __name__ == "__main__":
    main()
