"""Many clips: a manifest of items run on Dask (or in-process), outputs written atomically.

A manifest CSV names one clip per row (:mod:`~fauna_nb.batch.manifest`); each
item is tracked, pulled, tabulated and analysed for gait
(:mod:`~fauna_nb.batch.pipeline`) and writes its own folder atomically
(:mod:`~fauna_nb.batch.store`); :func:`run_batch` runs the items on a Dask
cluster (local by default, a scheduler's address, or Slurm through
dask-jobqueue) or in this process (``dask=False``, ``shard="I/N"`` for plain
job arrays), and gathers the cohort table (:mod:`~fauna_nb.batch.cohort`).
See ``docs/batch.md``. Nothing below this layer knows about Dask.
"""

from .cohort import gather_cohort, write_cohort
from .execute import (
    QUIET_CONFIG,
    WORKER_ENV,
    BatchResult,
    collect,
    local_cluster,
    run_batch,
    slurm_cluster,
)
from .manifest import SETTINGS, BatchItem, ManifestError, parse_shard, read_manifest, shard_items
from .pipeline import OUTPUTS, hoof_trajectories, process_item
from .runner import run_item
from .store import MARKER, ItemFolder, content_digest

__all__ = [
    "MARKER",
    "OUTPUTS",
    "QUIET_CONFIG",
    "SETTINGS",
    "WORKER_ENV",
    "BatchItem",
    "BatchResult",
    "ItemFolder",
    "ManifestError",
    "collect",
    "content_digest",
    "gather_cohort",
    "hoof_trajectories",
    "local_cluster",
    "parse_shard",
    "process_item",
    "read_manifest",
    "run_batch",
    "run_item",
    "shard_items",
    "slurm_cluster",
    "write_cohort",
]
