"""A 2-worker LocalCluster on 12 items: one fails on purpose, one's worker is killed mid-item,
one kills every worker that runs it.

The killed item's worker process is ended with SIGKILL from inside the item,
on its first attempt only (a marker file says it happened), after all its
outputs were written into its temporary folder and before the completion
marker: Dask runs it again on a live worker, and its outputs come out complete
and identical (content digests, reports without timings) to those of a clean
in-process run. The item that kills every worker is reported as failed
(``KilledWorker``) once it has used up the dead workers it is allowed, and the
others still finish.
"""

from __future__ import annotations

import json
import os
import signal
import sys
from pathlib import Path

import cloudpickle
import dask
import pytest

from fauna_nb.batch import MARKER, OUTPUTS, local_cluster, read_manifest, run_batch

pytest.importorskip("distributed")
from distributed import Client  # noqa: E402

# the hook runs on the workers, which cannot import this test module: send it by value
cloudpickle.register_pickle_by_value(sys.modules[__name__])

KILLED = "trot-3"  # its worker is killed on the first attempt only
DOOMED = "doomed"  # kills every worker that runs it


def _kill_once(item, stage, attempt, folder, *, marker):
    if item.id == KILLED and stage == "written" and not Path(marker).exists():
        Path(marker).write_text(json.dumps({"pid": os.getpid(), "tmp": str(folder)}))
        os.kill(os.getpid(), signal.SIGKILL)
    if item.id == DOOMED and stage == "pulled":
        os.kill(os.getpid(), signal.SIGKILL)


class KillOnce:
    def __init__(self, marker):
        self.marker = str(marker)

    def __call__(self, item, stage, attempt, folder):
        _kill_once(item, stage, attempt, folder, marker=self.marker)


def _add_bad_rows(cohort: Path) -> None:
    """A keypoint file whose bodyparts are no segment of the model (fails every attempt),
    and a copy of the first clip that kills its worker every time."""
    (cohort / "clips" / "broken.csv").write_text(
        "scorer,s,s,s\nbodyparts,nose,nose,nose\ncoords,x,y,likelihood\n0,1,2,1\n1,1,2,1\n")
    text = (cohort / "manifest.csv").read_text().splitlines()
    header = text[0].split(",")
    row = dict.fromkeys(header, "")
    row.update(id="broken", keypoints="clips/broken.csv", model="clips/trot-0_model.bvh",
               camera="ortho", scale="150", center_x="0", center_y="0", gait="trot")
    text.insert(3, ",".join(row[h] for h in header))
    doomed = text[1].split(",")
    doomed[header.index("id")] = DOOMED
    text.insert(6, ",".join(doomed))
    (cohort / "manifest.csv").write_text("\n".join(text) + "\n")


def _outputs(out: Path, item_id: str) -> dict:
    """Size and content digest of every output but the report (which holds timings)."""
    outputs = json.loads((out / "items" / item_id / MARKER).read_text())["outputs"]
    assert set(outputs) >= set(OUTPUTS)
    outputs.pop("report.json")
    return outputs


def _report(out: Path, item_id: str) -> dict:
    doc = json.loads((out / "items" / item_id / "report.json").read_text())
    for k in ("timings_s", "seconds", "attempt"):
        doc.pop(k)
    return doc


def test_two_worker_cluster_failure_and_killed_worker(cohort, tmp_path):
    _add_bad_rows(cohort)
    items = read_manifest(cohort / "manifest.csv")
    assert len(items) == 12
    marker = tmp_path / "killed.json"
    out = tmp_path / "dask"
    cluster = local_cluster(2, worker_deaths=2)
    try:
        # the workers do less background work (QUIET_CONFIG), and no profiling
        with Client(cluster, set_as_default=False) as client:
            seen = client.run(dask.config.get, "distributed.worker.profile.enabled")
            assert list(seen.values()) == [False, False]
            # glibc's adaptive malloc (no MALLOC_TRIM_THRESHOLD_), threads pinned
            env = client.run(lambda: (os.environ.get("MALLOC_TRIM_THRESHOLD_"),
                                      os.environ.get("OMP_NUM_THREADS")))
            assert list(env.values()) == [(None, "1"), (None, "1")]
        result = run_batch(items, out, scheduler=cluster, retries=1, hook=KillOnce(marker),
                           progress=False)
        _check_first_run(result, items, out, marker)
        # a rerun (without the killing hook) recomputes only the items that failed
        again = run_batch(items, out, scheduler=cluster, retries=0, progress=False)
    finally:
        cluster.close()
    assert again.counts == {"done": 1, "skipped": 10, "failed": 1}
    assert [r["id"] for r in again.results if r["status"] == "done"] == [DOOMED]
    assert [r["cleaned"] for r in again.results if r["id"] == DOOMED][0] != []
    assert [p.name for p in (out / "items").iterdir() if p.name.startswith(".")] == []

    # a clean in-process run gives the same outputs, byte for byte (project files: content)
    clean = tmp_path / "clean"
    ref = run_batch(items, clean, dask=False, retries=0, progress=False)
    assert ref.counts == {"done": 11, "skipped": 0, "failed": 1}
    for it in items:
        if it.id == "broken":
            continue
        assert _outputs(out, it.id) == _outputs(clean, it.id), it.id
        assert _report(out, it.id) == _report(clean, it.id), it.id


def _check_first_run(result, items, out, marker):
    assert result.info["workers"] == 2
    assert result.info["warm_up_s"] > 0  # every worker was warmed before the items
    by_id = {r["id"]: r for r in result.results}
    # the broken item is reported with its error after 1 + 1 attempts; the others finish
    assert by_id["broken"]["status"] == "failed"
    assert by_id["broken"]["attempts"] == 2
    assert "no bodypart" in by_id["broken"]["error"]
    assert len(by_id["broken"]["errors"]) == 2
    assert "Traceback" in by_id["broken"]["errors"][0]["traceback"]
    assert result.counts == {"done": 10, "skipped": 0, "failed": 2}
    # the item that kills every worker is reported once the workers it may kill (2) are used
    assert by_id[DOOMED]["status"] == "failed"
    assert "KilledWorker" in by_id[DOOMED]["error"]
    # the killed item: its worker died on the first attempt, and it ran again elsewhere
    killed = json.loads(marker.read_text())
    assert by_id[KILLED]["status"] == "done"
    assert by_id[KILLED]["worker"].split(":")[1] != str(killed["pid"])
    assert not Path(killed["tmp"]).exists()  # its temporary folder was cleaned
    # only temporary folders of items whose worker died under them are left (the doomed
    # item's last one at least: nobody lived to remove it); the rerun removes them
    leftovers = [p.name for p in (out / "items").iterdir() if p.name.startswith(".")]
    assert any(n.startswith(f".{DOOMED}.tmp-") for n in leftovers), leftovers
    assert all(".tmp-" in n for n in leftovers), leftovers
    assert sorted(p.name for p in (out / "items").iterdir() if p.name[0] != ".") == sorted(
        it.id for it in items if it.id not in ("broken", DOOMED))
    # the cohort holds the strides of the 10 finished items, with their manifest columns
    cohort_table = result.cohort
    assert sorted(cohort_table["item"].unique()) == sorted(by_id.keys() - {"broken", DOOMED})
    assert set(cohort_table["gait"]) == {"trot"}
    assert cohort_table["clip"].dtype.kind in "if"
    assert (out / "cohort.parquet").is_file()
    summary = json.loads((out / "batch_summary.json").read_text())
    assert summary["counts"]["failed"] == 2


def test_slurm_cluster_job_script_pins_threads():
    pytest.importorskip("dask_jobqueue")
    from fauna_nb.batch import WORKER_ENV, slurm_cluster

    cluster = slurm_cluster(queue="gait", walltime="01:00:00", worker_deaths=5,
                            setup=["source ~/fauna/bin/activate"])
    try:
        script = cluster.job_script()
        assert cluster.scheduler.allowed_failures == 5
    finally:
        cluster.close()
    assert "#SBATCH -p gait" in script and "#SBATCH --cpus-per-task=1" in script
    assert "--nthreads 1" in script
    assert script.index("source ~/fauna/bin/activate") < script.index("export OMP_NUM_THREADS=1")
    for k, v in WORKER_ENV.items():
        assert f"export {k}={v}" in script
    # less background work on the workers (QUIET_CONFIG, as Dask environment variables)
    assert "export DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False" in script
    assert "export DASK_DISTRIBUTED__ADMIN__TICK__INTERVAL=1s" in script
