"""Nothing lost, nothing done twice: resume after an interruption, reruns after changes,
atomic item folders, stale temporary folders."""

from __future__ import annotations

import json

import pytest

from fauna_nb.batch import MARKER, ItemFolder, read_manifest, run_batch, run_item

N_RESUME = 6


class Interrupt:
    """Raise KeyboardInterrupt (Ctrl-C) in the middle of one item."""

    def __init__(self, item_id):
        self.item_id = item_id
        self.folders = []

    def __call__(self, item, stage, attempt, folder):
        if item.id == self.item_id and stage == "pulled":
            self.folders.append(folder)
            raise KeyboardInterrupt


def _mtimes(out, ids):
    return {i: (out / "items" / i / MARKER).stat().st_mtime_ns for i in ids}


def test_resume_recomputes_only_unfinished_items(cohort, tmp_path):
    items = read_manifest(cohort / "manifest.csv")[:N_RESUME]
    out = tmp_path / "out"
    stop = Interrupt(items[3].id)
    with pytest.raises(KeyboardInterrupt):
        run_batch(items, out, dask=False, progress=False, hook=stop)
    done = [it.id for it in items[:3]]
    assert sorted(p.name for p in (out / "items").iterdir()) == done  # no partial folder
    assert not stop.folders[0].exists()
    before = _mtimes(out, done)
    # a worker killed by the OS would leave its temporary folder: fake one
    stale = out / "items" / f".{items[4].id}.tmp-999-deadbeef"
    stale.mkdir()
    (stale / "motion.parquet").write_bytes(b"partial")
    result = run_batch(items, out, dask=False, progress=False)
    status = {r["id"]: r["status"] for r in result.results}
    assert status == {**dict.fromkeys(done, "skipped"),
                      **{it.id: "done" for it in items[3:]}}
    assert _mtimes(out, done) == before  # untouched
    assert not stale.exists()
    assert [r["cleaned"] for r in result.results if r["id"] == items[4].id] == [[stale.name]]
    assert sorted(result.cohort["item"].unique()) == sorted(it.id for it in items)


def test_changed_inputs_or_settings_are_recomputed(cohort, tmp_path):
    manifest = cohort / "manifest.csv"
    items = read_manifest(manifest)[:3]
    out = tmp_path / "out"
    assert run_batch(items, out, dask=False, progress=False).counts["done"] == 3
    # an input file changes (same size and name, other content)
    kp = cohort / "clips" / f"{items[1].id}_keypoints.csv"
    text = kp.read_text()
    kp.write_text(text.replace("1.0", "1.1", 1) if "1.0" in text else text + "\n")
    again = run_batch(read_manifest(manifest)[:3], out, dask=False, progress=False)
    assert {r["id"]: r["status"] for r in again.results} == {
        items[0].id: "skipped", items[1].id: "done", items[2].id: "skipped"}
    # a setting changes
    lines = manifest.read_text().splitlines()
    header = lines[0].split(",")
    assert "iterations" not in header
    lines = [lines[0] + ",iterations"] + [ln + "," for ln in lines[1:]]
    lines[3] += "5"
    manifest.write_text("\n".join(lines) + "\n")
    changed = read_manifest(manifest)[:3]
    assert changed[2].settings.get("iterations") == 5
    third = run_batch(changed, out, dask=False, progress=False)
    assert [r["status"] for r in third.results] == ["skipped", "skipped", "done"]
    # --force recomputes everything
    forced = run_batch(changed, out, dask=False, progress=False, force=True)
    assert [r["status"] for r in forced.results] == ["done"] * 3


def test_incomplete_folder_is_not_complete(cohort, tmp_path):
    item = read_manifest(cohort / "manifest.csv")[0]
    out = tmp_path / "out"
    assert run_item(item, out)["status"] == "done"
    folder = ItemFolder(out, item.id)
    assert folder.marker() is not None
    (folder.path / "strides.parquet").write_bytes(b"truncated")  # size differs now
    assert folder.marker() is None
    assert run_item(item, out)["status"] == "done"
    (folder.path / MARKER).unlink()
    assert run_item(item, out)["status"] == "done"
    doc = json.loads((folder.path / MARKER).read_text())
    assert set(doc["inputs"]) == {"keypoints", "model"}


def test_failing_item_leaves_previous_outputs_and_no_temp(cohort, tmp_path):
    item = read_manifest(cohort / "manifest.csv")[0]
    out = tmp_path / "out"
    assert run_item(item, out)["status"] == "done"
    marker = (out / "items" / item.id / MARKER).read_text()
    calls = []

    def boom(it, stage, attempt, folder):
        if stage == "written":
            calls.append(attempt)
            raise RuntimeError("disk full")

    res = run_item(item, out, retries=2, force=True, hook=boom)
    assert res["status"] == "failed" and res["attempts"] == 3 and calls == [1, 2, 3]
    assert "RuntimeError: disk full" in res["error"]
    # where it is: the manifest file and the item's line (the header is line 1)
    assert res["where"] == f"{cohort / 'manifest.csv'}, line 2" == item.location
    assert (out / "items" / item.id / MARKER).read_text() == marker  # old outputs kept
    assert [p.name for p in (out / "items").iterdir()] == [item.id]


def test_missing_input_is_reported(cohort, tmp_path):
    item = read_manifest(cohort / "manifest.csv")[0]
    (cohort / "clips" / f"{item.id}_model.bvh").unlink()
    res = run_item(item, tmp_path / "out")
    assert res["status"] == "failed" and "FileNotFoundError" in res["error"]
    with pytest.raises(ValueError, match="retries"):
        run_item(item, tmp_path / "out", retries=-1)
