"""Run a manifest: on Dask (a local cluster, a scheduler's address, a Slurm cluster) or
in this process (``dask=False``, and every ``shard`` of a plain Slurm job array).

The items are independent tasks. Each runs :func:`fauna_nb.batch.runner.run_item`,
which retries a failing item and reports it, so one bad clip never stops the
others; a worker that dies mid-item leaves only a temporary folder, and Dask
runs the item again on another worker (``worker_deaths`` times at most on a
cluster started here; on an existing scheduler its
``distributed.scheduler.allowed-failures`` setting decides).
"""

from __future__ import annotations

import json
import logging
import os
import shlex
import sys
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from .cohort import gather_cohort, write_cohort
from .manifest import BatchItem, read_manifest, shard_items
from .runner import run_item

__all__ = ["QUIET_CONFIG", "WORKER_ENV", "BatchResult", "collect", "local_cluster", "run_batch",
           "slurm_cluster"]

#: Environment of workers started here: one BLAS / OpenMP / numba thread each.
WORKER_ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "NUMBA_NUM_THREADS": "1",
    "VECLIB_MAXIMUM_THREADS": "1",
}


# A worker holds only the task it runs: when it dies, no queued task is counted as
# "suspicious" (distributed counts every task a dead worker held toward allowed-failures).
_SCHEDULER_CONFIG = {"distributed.scheduler.worker-saturation": 1.0}

#: Dask settings of the clusters started here (scheduler, nannies and workers): less
#: background work. Distributed's defaults (a statistical profiler sampling every worker
#: thread every 10 ms, an event-loop tick every 20 ms, system and memory monitors every
#: 0.1-0.5 s) cost an idle 1-worker cluster about 94 ms of CPU per second on a 2-core
#: machine, which the items pay whenever the cores are shared; these cut it to about
#: 10 ms/s (benchmarks/bench_batch.py prints both). Items run for seconds: a profile, a
#: 20 ms event-loop check or a 0.1 s memory check buys nothing for them. ``quiet=False``
#: keeps Dask's settings (e.g. to see the dashboard's profile).
#: Also: Dask's nannies start workers with ``MALLOC_TRIM_THRESHOLD_=65536``, which turns
#: off glibc's adaptive mmap threshold, so every array above 128 kB is mmapped and its
#: pages faulted in again on each allocation (20x slower allocation-heavy numpy code in a
#: test loop of 0.7 MB arrays); the items' own CPU time was 11-13 % above the plain loop's
#: with it. The workers made here keep glibc's default (only the thread pins).
QUIET_CONFIG = {
    "distributed.nanny.pre-spawn-environ": {"OMP_NUM_THREADS": 1, "MKL_NUM_THREADS": 1,
                                            "OPENBLAS_NUM_THREADS": 1},
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def _cluster_config(quiet: bool) -> dict:
    return {**(QUIET_CONFIG if quiet else {}), **_SCHEDULER_CONFIG}


@dataclass
class BatchResult:
    """What a batch run did.

    Attributes
    ----------
    results : list of dict
        One per item run, in manifest order (see :func:`~fauna_nb.batch.run_item`).
    cohort : pandas.DataFrame or None
        The cohort table (None for shard runs).
    out : pathlib.Path
    seconds : float
        Wall time of the run.
    """

    results: list
    cohort: pd.DataFrame | None
    out: Path
    seconds: float
    info: dict = field(default_factory=dict)

    def by_status(self, status: str) -> list[dict]:
        return [r for r in self.results if r["status"] == status]

    @property
    def failed(self) -> list[dict]:
        """Results of the items that failed."""
        return self.by_status("failed")

    @property
    def counts(self) -> dict:
        """Number of items per status."""
        out = {"done": 0, "skipped": 0, "failed": 0}
        for r in self.results:
            out[r["status"]] = out.get(r["status"], 0) + 1
        return out

    def table(self) -> pd.DataFrame:
        """One row per item: id, status, attempts, seconds, residual, strides, error."""
        rows = []
        for r in self.results:
            res, gait = r.get("residual") or {}, r.get("gait") or {}
            rows.append({"id": r["id"], "status": r["status"], "attempts": r.get("attempts"),
                         "seconds": r.get("seconds"), "residual_px": res.get("mean_px"),
                         "strides": gait.get("n_strides"),
                         "duty_factor": gait.get("mean_duty_factor"),
                         "error": r.get("error", "")})
        return pd.DataFrame(rows).set_index("id")


def _n_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def local_cluster(n_workers: int | None = None, *, worker_deaths: int = 3, quiet: bool = True,
                  **kwargs):
    """A :class:`distributed.LocalCluster` for batch items.

    ``n_workers`` worker processes (default: the cores this process may use),
    one thread each, their BLAS, OpenMP and numba pools pinned to one thread
    (:data:`WORKER_ENV`), the dashboard (if bokeh is installed) on a free port,
    and a task may be on ``worker_deaths`` workers that die before it is
    reported as failed. Each worker is given only the task it runs
    (``worker-saturation`` 1), so a worker's death counts against that task
    alone. The scheduler, nannies and workers do less background work
    (:data:`QUIET_CONFIG`: no statistical profiler, slower event-loop and
    monitor ticks) unless ``quiet`` is False.
    """
    import dask
    from distributed import LocalCluster

    n = int(n_workers) if n_workers else _n_cores()
    if n < 1:
        raise ValueError(f"n_workers must be >= 1, got {n_workers!r}")
    opts = dict(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                silence_logs=logging.ERROR, env=dict(WORKER_ENV),
                scheduler_kwargs={"allowed_failures": int(worker_deaths)})
    opts.update(kwargs)
    with dask.config.set(_cluster_config(quiet)):
        return LocalCluster(**opts)


def slurm_cluster(*, worker_deaths: int = 3, setup=(), quiet: bool = True, **kwargs):
    """A ``dask_jobqueue.SLURMCluster`` of one-thread workers for batch items.

    Each Slurm job is one worker process with one thread (``cores=1,
    processes=1``), its BLAS, OpenMP and numba pools pinned (:data:`WORKER_ENV`
    exported in the job script, after the ``setup`` lines, e.g. activating the
    environment), and with ``quiet`` less background work
    (:data:`QUIET_CONFIG` but the nanny's environment, exported as ``DASK_...``
    variables). Its scheduler
    (in this process) lets a task outlive ``worker_deaths`` dead workers (e.g.
    jobs pre-empted or killed for memory).
    Scale it with ``cluster.scale(jobs=N)`` or ``cluster.adapt(maximum_jobs=N)``
    and pass it as ``run_batch(..., scheduler=cluster)``.

    Parameters
    ----------
    worker_deaths : int
    setup : sequence of str
        Shell lines run before the worker starts.
    quiet : bool
        Apply :data:`QUIET_CONFIG` to the scheduler and the workers.
    **kwargs
        Passed to ``SLURMCluster`` (``queue``, ``account``, ``memory``,
        ``walltime``, ``job_extra_directives`` ...; ``memory`` defaults to
        ``"4GB"``).
    """
    import dask
    from dask_jobqueue import SLURMCluster

    opts = dict(cores=1, processes=1, memory="4GB")
    opts.update(kwargs)
    env = dict(WORKER_ENV)
    if quiet:
        # (not the nanny's pre-spawn environment: Dask merges a dict from the environment
        # into its default, so MALLOC_TRIM_THRESHOLD_ cannot be removed this way)
        env.update({_env_name(k): str(v) for k, v in QUIET_CONFIG.items()
                    if not isinstance(v, dict)})
    prologue = list(setup) + [f"export {k}={shlex.quote(v)}" for k, v in env.items()]
    opts["job_script_prologue"] = list(opts.get("job_script_prologue") or []) + prologue
    config = {**_cluster_config(quiet),
              "distributed.scheduler.allowed-failures": int(worker_deaths)}
    with dask.config.set(config):
        return SLURMCluster(**opts)


def _env_name(key: str) -> str:
    """Dask's environment variable of a config key (``DASK_A__B_C``)."""
    return "DASK_" + "__".join(part.upper().replace("-", "_") for part in key.split("."))


def _connect(scheduler, workers, worker_deaths):
    """``(client, owned)``: a Client for ``scheduler`` and what to close afterwards."""
    from distributed import Client

    if scheduler is None or scheduler == "local":
        cluster = local_cluster(workers, worker_deaths=worker_deaths)
        return Client(cluster, set_as_default=False), [cluster]
    if isinstance(scheduler, Client):
        return scheduler, []
    if isinstance(scheduler, str):
        return Client(scheduler, set_as_default=False), []
    if hasattr(scheduler, "scheduler_address"):  # a Cluster (LocalCluster, SLURMCluster ...)
        return Client(scheduler, set_as_default=False), []
    raise TypeError(
        "scheduler must be None/'local', an address 'tcp://HOST:PORT', a distributed.Client "
        f"or a Cluster, got {type(scheduler).__name__}"
    )


def _in_notebook() -> bool:
    try:
        from IPython import get_ipython
    except ImportError:  # pragma: no cover
        return False
    ip = get_ipython()
    return ip is not None and "IPKernelApp" in getattr(ip, "config", {})


def _lost(item: BatchItem, exc: BaseException) -> dict:
    return {"id": item.id, "kind": item.kind, "row": item.row, "where": item.location,
            "status": "failed",
            "attempts": None, "error": f"{type(exc).__name__}: {exc}",
            "errors": [{"error": f"{type(exc).__name__}: {exc}"}], "seconds": None}


def _bar(total: int, progress: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, disable=not progress, desc=desc, unit="item", file=sys.stderr)


def _run_local(items, out, *, retries, force, hook, progress) -> list[dict]:
    results = []
    with _bar(len(items), progress, "fauna-nb batch") as bar:
        for it in items:
            results.append(run_item(it, out, retries=retries, force=force, hook=hook))
            bar.update(1)
            bar.set_postfix_str(f"{it.id}: {results[-1]['status']}")
    return results


def _run_dask(items, out, *, scheduler, workers, worker_deaths, retries, force, hook,
              progress, warm) -> tuple[list[dict], dict]:
    from distributed import as_completed

    client, owned = _connect(scheduler, workers, worker_deaths)
    # one task group (tuple keys): many items are "root-ish" and wait in the scheduler's
    # queue until a worker is free, instead of queueing on workers that might die
    token = uuid.uuid4().hex[:8]
    try:
        info = {"scheduler": client.scheduler.address,
                "workers": len(client.scheduler_info().get("workers", {}))}
        if warm:
            from .warmup import WarmUpPlugin

            t0 = time.perf_counter()
            client.register_plugin(WarmUpPlugin())
            info["warm_up_s"] = time.perf_counter() - t0
        futures = {
            client.submit(run_item, it, str(out), retries=retries, force=force, hook=hook,
                          key=(f"fauna-nb-item-{token}", k), pure=False): k
            for k, it in enumerate(items)
        }
        notebook = progress and _in_notebook()
        if notebook:
            from distributed import progress as dask_progress
            from IPython.display import display

            display(dask_progress(list(futures), notebook=True, multi=False,
                                  scheduler=client.scheduler.address))
        results: list = [None] * len(items)
        with _bar(len(items), progress and not notebook, "fauna-nb batch") as bar:
            for fut in as_completed(list(futures), loop=client.loop):
                k = futures[fut]
                try:
                    results[k] = fut.result()
                except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: reported
                    results[k] = _lost(items[k], exc)
                bar.update(1)
                bar.set_postfix_str(f"{items[k].id}: {results[k]['status']}")
        return results, info
    finally:
        if owned:
            client.close()
            for c in owned:
                c.close()


def run_batch(
    manifest,
    out,
    *,
    scheduler=None,
    workers: int | None = None,
    dask: bool = True,
    shard=None,
    retries: int = 1,
    worker_deaths: int = 3,
    force: bool = False,
    progress: bool = True,
    hook=None,
    warm_up: bool = True,
) -> BatchResult:
    """Run every item of a manifest and gather the cohort table.

    Parameters
    ----------
    manifest : path or sequence of BatchItem
        A manifest CSV (see :mod:`fauna_nb.batch.manifest`) or its items.
    out : path
        Output folder: ``items/<id>/`` per item, ``cohort.parquet`` and
        ``batch_summary.json`` (``batch_summary.shard-I-of-N.json`` for shards).
    scheduler : None, "local", str, distributed.Client or Cluster
        None or ``"local"``: a :func:`local_cluster` of ``workers`` processes,
        closed afterwards; ``"tcp://HOST:PORT"``: an existing scheduler; a
        Client or a Cluster (e.g. ``dask_jobqueue.SLURMCluster``) to use.
    workers : int, optional
        Workers of the local cluster (default: the cores available).
    dask : bool
        False runs the items one after another in this process.
    shard : str or (int, int), optional
        ``"I/N"`` (or ``"slurm"``): run only every N-th item from the I-th, in
        this process (unless a ``scheduler`` is given), for plain job arrays.
        Shard runs do not write the cohort table: gather it afterwards with
        :func:`fauna_nb.batch.collect` (``fauna-nb batch --collect``).
    retries : int
        Further attempts for an item that raised an error.
    worker_deaths : int
        Local cluster: workers that may die under one item before it fails.
    force : bool
        Recompute items whose outputs are current.
    progress : bool
        A tqdm bar (in a notebook, Dask's progress widget).
    hook : callable, optional
        ``hook(item, stage, attempt, folder)`` run inside each item (tests).
    warm_up : bool
        Dask: first warm every worker once (imports, numba caches: see
        :mod:`fauna_nb.batch.warmup`), also workers that join or restart later;
        ``info["warm_up_s"]`` is the time it took.

    Returns
    -------
    BatchResult
    """
    t0 = time.perf_counter()
    items = list(manifest) if not isinstance(manifest, (str, os.PathLike)) \
        else read_manifest(manifest)
    if not all(isinstance(it, BatchItem) for it in items):
        raise TypeError("manifest must be a path or a sequence of BatchItem")
    all_items = items
    tag = ""
    if shard is not None:
        from .manifest import parse_shard

        i, n = parse_shard(shard)
        items = shard_items(items, (i, n))
        tag = f".shard-{i}-of-{n}"
        if scheduler is None:
            dask = False
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    info: dict = {"mode": "dask" if dask else "in-process"}
    if not items:
        results = []
    elif dask:
        results, more = _run_dask(items, out, scheduler=scheduler, workers=workers,
                                  worker_deaths=worker_deaths, retries=retries, force=force,
                                  hook=hook, progress=progress, warm=warm_up)
        info.update(more)
    else:
        results = _run_local(items, out, retries=retries, force=force, hook=hook,
                             progress=progress)
    cohort = None
    if shard is None:
        cohort = gather_cohort(all_items, out)
        write_cohort(cohort, out / "cohort.parquet")
    seconds = time.perf_counter() - t0
    result = BatchResult(results, cohort, out, seconds, info)
    _write_summary(out / f"batch_summary{tag}.json", result)
    return result


def collect(manifest, out, *, check_inputs: bool = True) -> pd.DataFrame:
    """Gather and write ``out/cohort.parquet`` from the items' outputs (after shard runs).

    Items whose outputs are missing, incomplete or (with ``check_inputs``)
    made from other inputs or settings are left out and listed in
    ``attrs["missing"]``.
    """
    items = list(manifest) if not isinstance(manifest, (str, os.PathLike)) \
        else read_manifest(manifest)
    cohort = gather_cohort(items, out, check_inputs=check_inputs)
    write_cohort(cohort, Path(out) / "cohort.parquet")
    return cohort


def _write_summary(path: Path, result: BatchResult) -> None:
    doc = {"counts": result.counts, "seconds": result.seconds, "info": result.info,
           "items": result.results}
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:8]}")
    tmp.write_text(json.dumps(doc, indent=1, default=str), encoding="utf-8")
    os.replace(tmp, path)
