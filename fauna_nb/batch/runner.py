"""Run one item: skip it when it is done, else process it with retries, atomically.

:func:`run_item` never raises for a failing item: it returns a result whose
``status`` is ``"done"``, ``"skipped"`` (complete outputs made from the same
input checksums and settings) or ``"failed"`` (with the error and traceback of
every attempt). Only :class:`BaseException`\\ s that are not errors
(``KeyboardInterrupt``, ``SystemExit``) go through, after the temporary
folder is removed.
"""

from __future__ import annotations

import json
import os
import platform
import time
import traceback
from pathlib import Path

from .pipeline import process_item
from .store import ItemFolder, _write_json, input_checksums

__all__ = ["run_item"]


def _base(item) -> dict:
    return {"id": item.id, "kind": item.kind, "row": item.row}


def run_item(item, out, *, retries: int = 1, force: bool = False, hook=None) -> dict:
    """Run one manifest item unless its outputs are complete and current.

    Parameters
    ----------
    item : BatchItem
    out : path
        The batch output folder; the item writes ``out/items/<id>/``.
    retries : int
        Further attempts after a failed one (0: a single attempt).
    force : bool
        Recompute even when the outputs are current.
    hook : callable, optional
        ``hook(item, stage, attempt, folder)``, see
        :func:`fauna_nb.batch.pipeline.process_item`.

    Returns
    -------
    dict
        ``id``, ``kind``, ``row``, ``where`` (manifest file and line),
        ``status`` (``"done"``, ``"skipped"`` or ``"failed"``), ``attempts``,
        ``seconds`` (wall time), ``worker`` (host:pid),
        ``path`` (the item's folder), ``cleaned`` (stale temporary folders
        removed), and for failures ``error`` and ``errors`` (one per attempt,
        with tracebacks); for done items ``residual`` and ``gait`` from the report
        and ``cpu_seconds`` (CPU time of the thread that ran the item).
    """
    if int(retries) < 0:
        raise ValueError(f"retries must be >= 0, got {retries!r}")
    t0, c0 = time.perf_counter(), time.thread_time()
    folder = ItemFolder(out, item.id)
    res = {**_base(item), "where": item.location}
    res.update(worker=f"{platform.node()}:{os.getpid()}", path=str(folder.path))
    res["cleaned"] = folder.clean_stale()
    errors = []
    try:
        checksums = input_checksums(item)
    except OSError as exc:
        errors.append({"attempt": 1, "error": f"{type(exc).__name__}: {exc}",
                       "traceback": traceback.format_exc()})
        return {**res, "status": "failed", "attempts": 1, "error": errors[-1]["error"],
                "errors": errors, "seconds": time.perf_counter() - t0}
    sh = item.settings_hash()
    if not force and folder.is_current(checksums, sh):
        report = _read_report(folder.path)
        return {**res, "status": "skipped", "attempts": 0, "seconds": time.perf_counter() - t0,
                "residual": report.get("residual"), "gait": report.get("gait")}
    for attempt in range(1, int(retries) + 2):
        try:
            with folder.writing() as tmp:
                t_item = time.perf_counter()
                report = process_item(item, tmp, hook=hook, attempt=attempt)
                report = {**_base(item), "inputs": dict(item.inputs), "checksums": checksums,
                          "settings": dict(item.settings), "settings_hash": sh,
                          "meta": dict(item.meta), "attempt": attempt,
                          "seconds": time.perf_counter() - t_item, **report}
                _write_json(tmp / "report.json", report)
                folder.commit(tmp, inputs=checksums, settings_hash=sh)
            return {**res, "status": "done", "attempts": attempt,
                    "seconds": time.perf_counter() - t0,
                    "cpu_seconds": time.thread_time() - c0, "residual": report["residual"],
                    "gait": report["gait"], "warnings": report["warnings"]}
        except Exception as exc:  # noqa: BLE001 - reported, never stops the other items
            errors.append({"attempt": attempt, "error": f"{type(exc).__name__}: {exc}",
                           "traceback": traceback.format_exc()})
    return {**res, "status": "failed", "attempts": len(errors), "error": errors[-1]["error"],
            "errors": errors, "seconds": time.perf_counter() - t0}


def _read_report(path: Path) -> dict:
    try:
        return json.loads((Path(path) / "report.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
