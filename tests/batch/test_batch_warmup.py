"""Worker warm-up: the tiny item runs the whole pipeline and leaves nothing behind; a
failing warm-up never takes a worker down."""

from __future__ import annotations

import logging
import tempfile
from pathlib import Path

import pytest

pytest.importorskip("distributed")

from fauna_nb.batch import warmup  # noqa: E402


def _leftovers() -> set:
    return {p.name for p in Path(tempfile.gettempdir()).glob("fauna-nb-warm-up-*")}


def test_warm_up_runs_the_pipeline_and_removes_its_files(monkeypatch):
    from fauna_nb.batch import pipeline

    seen = []
    real = pipeline.process_item

    def spy(item, folder, **kw):
        report = real(item, folder, **kw)
        seen.append((item.kind, sorted(p.name for p in Path(folder).iterdir()), report))
        return report

    monkeypatch.setattr(pipeline, "process_item", spy)
    before = _leftovers()
    res = warmup.warm_up()
    assert res["seconds"] > 0 and isinstance(res["pid"], int)
    assert _leftovers() == before
    # one keypoint item through pull, table, gait and the writers
    (kind, files, report), = seen
    assert kind == "keypoints"
    assert files == ["events.parquet", "motion.bvh", "motion.parquet", "strides.parquet"]
    assert report["n_frames"] == warmup._N_FRAMES and report["n_keypoints"] > 30
    assert report["residual"]["mean_px"] < 1.0  # the keypoints are the model's own joints


def test_failing_warm_up_is_logged_not_raised(monkeypatch, caplog):
    def broken():
        raise OSError("no space left on device")

    monkeypatch.setattr(warmup, "warm_up", broken)
    plugin = warmup.WarmUpPlugin()
    with caplog.at_level(logging.ERROR, logger=warmup.__name__):
        plugin.setup(worker=None)
    assert plugin.result is None
    assert "warm-up failed" in caplog.text and "no space left" in caplog.text
    assert plugin.idempotent and plugin.name == "fauna-nb-warm-up"
