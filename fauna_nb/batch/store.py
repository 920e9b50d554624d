"""An item's output folder: written in a temporary folder, renamed into place when whole.

Layout under the batch output folder ``OUT``::

    OUT/items/<id>/               the item's outputs (only ever complete)
        motion.parquet, events.parquet, strides.parquet, motion.bvh,
        project.fauna (project items), report.json,
        COMPLETE.json             written last: input checksums, settings hash,
                                  and the size and content digest of every output
    OUT/items/.<id>.tmp-<token>/  an item being written (never read)
    OUT/items/.<id>.old-<token>/  the previous outputs during the swap (removed after)

A worker killed mid-item leaves only a ``.tmp-`` folder, which the item's
next run removes before it starts. An item is *complete and current* when its
folder holds ``COMPLETE.json``, every output it lists has the recorded size,
and the recorded input checksums and settings hash equal the current ones.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import shutil
import uuid
from pathlib import Path

from fauna_nb.io._tempfiles import fsync_dir

__all__ = [
    "MARKER",
    "ItemFolder",
    "content_digest",
    "file_sha256",
    "input_checksums",
]

MARKER = "COMPLETE.json"
_CHUNK = 1 << 20


def file_sha256(path) -> str:
    """SHA-256 of a file's bytes, or for a folder (an image sequence) of its files'
    names and bytes in name order."""
    p = Path(path)
    h = hashlib.sha256()
    files = sorted(f for f in p.rglob("*") if f.is_file()) if p.is_dir() else [p]
    for f in files:
        if p.is_dir():
            h.update(str(f.relative_to(p)).encode() + b"\0")
        with open(f, "rb") as fh:
            while chunk := fh.read(_CHUNK):
                h.update(chunk)
    return h.hexdigest()


def input_checksums(item) -> dict:
    """Column -> SHA-256 of every input file of an item."""
    return {col: file_sha256(path) for col, path in sorted(item.inputs.items())}


def content_digest(path) -> str:
    """Digest of what a file holds, independent of when it was written.

    Project files are zips whose members carry their write time: their digest
    is that of the stored manifest content and arrays. Every other file is
    hashed byte for byte.
    """
    p = Path(path)
    if p.suffix == ".fauna":
        import numpy as np

        from fauna_nb.io.project_file import load_project_file

        manifest, arrays = load_project_file(p)
        h = hashlib.sha256(json.dumps(manifest, sort_keys=True).encode())
        for name in sorted(arrays):
            a = np.ascontiguousarray(arrays[name])
            h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
            h.update(a.tobytes())
        return "content:" + h.hexdigest()
    return "sha256:" + file_sha256(p)


def _write_json(path: Path, doc) -> None:
    with open(path, "w", encoding="utf-8") as f:
        json.dump(doc, f, indent=1, sort_keys=True, allow_nan=True)
        f.flush()
        os.fsync(f.fileno())


class ItemFolder:
    """The output folder of one item: completeness check and atomic commit.

    Parameters
    ----------
    out : path
        The batch's output folder.
    item_id : str
    """

    def __init__(self, out, item_id: str):
        self.root = Path(out) / "items"
        self.id = item_id
        self.path = self.root / item_id

    # ------------------------------------------------------------ reading
    def marker(self) -> dict | None:
        """The completion marker, or None when the folder is absent or incomplete."""
        m = self.path / MARKER
        if not m.is_file():
            return None
        try:
            doc = json.loads(m.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return None
        for name, rec in doc.get("outputs", {}).items():
            f = self.path / name
            if not f.is_file() or f.stat().st_size != rec.get("size"):
                return None
        return doc

    def is_current(self, checksums: dict, settings_hash: str) -> bool:
        """Outputs complete, made from these input checksums and settings."""
        doc = self.marker()
        return bool(doc) and doc.get("inputs") == checksums and \
            doc.get("settings_hash") == settings_hash

    def stale(self) -> list[Path]:
        """Temporary and old folders of this item left by an interrupted run."""
        if not self.root.is_dir():
            return []
        prefix = f".{self.id}."
        return [p for p in self.root.iterdir()
                if p.name.startswith(prefix) and (".tmp-" in p.name or ".old-" in p.name)]

    def clean_stale(self) -> list[str]:
        """Remove what :meth:`stale` lists; returns the names removed."""
        gone = []
        for p in self.stale():
            shutil.rmtree(p, ignore_errors=True)
            gone.append(p.name)
        return gone

    # ------------------------------------------------------------ writing
    @contextlib.contextmanager
    def writing(self):
        """A fresh temporary folder beside the item's; removed if the block raises."""
        self.root.mkdir(parents=True, exist_ok=True)
        tmp = self.root / f".{self.id}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        tmp.mkdir()
        try:
            yield tmp
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise

    def commit(self, tmp: Path, *, inputs: dict, settings_hash: str, extra=None) -> dict:
        """Write the marker into ``tmp`` (last), then move ``tmp`` into place.

        Returns the marker. An existing folder of the item is replaced: it is
        renamed aside, the new one renamed in, the old one removed.
        """
        outputs = {}
        for f in sorted(tmp.iterdir()):
            if f.is_file() and f.name != MARKER:
                with open(f, "rb") as fh:
                    os.fsync(fh.fileno())
                outputs[f.name] = {"size": f.stat().st_size, "digest": content_digest(f)}
        doc = {"id": self.id, "inputs": inputs, "settings_hash": settings_hash,
               "outputs": outputs, **(extra or {})}
        _write_json(tmp / MARKER, doc)
        fsync_dir(tmp)
        old = None
        if self.path.exists():
            old = self.root / f".{self.id}.old-{uuid.uuid4().hex[:8]}"
            os.rename(self.path, old)
        os.rename(tmp, self.path)
        fsync_dir(self.root)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
        return doc
