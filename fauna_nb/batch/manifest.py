"""Batch manifests: one CSV row per clip, validated before anything runs.

A manifest is a CSV file with a header row. Each data row is one *item*:

* ``project``: a project file (contours and key frames, e.g. saved from the
  studio) -- the item tracks its contours, anchors them where needed, pulls the
  model and analyses the gait; or
* ``keypoints`` + ``model`` (and optionally ``video``): a DeepLabCut keypoint
  file (CSV/H5) and a BVH model whose first frame (or ``anchor_frame``) is the
  pose in the anchor frame -- the item pulls the model through the keypoints
  seen by the camera given in the settings columns.

Paths are relative to the manifest's folder unless absolute. Settings columns
(all optional, see :data:`SETTINGS`) have fixed types; every other column
(``horse``, ``gait``, ``side`` ...) is carried, as text, into the cohort table.
Blank lines and lines starting with ``#`` are ignored. Row numbers in error
messages are line numbers of the file (the header is line 1).
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

__all__ = [
    "INPUT_COLUMNS",
    "SETTINGS",
    "BatchItem",
    "ManifestError",
    "parse_shard",
    "read_manifest",
    "shard_items",
]

#: Columns naming input files.
INPUT_COLUMNS = ("project", "video", "keypoints", "model")

_METHODS = ("torque", "lsq")
_CAMERAS = ("ortho", "perspective")
_PREDICT = ("flow", "copy", "extrapolate")


def _positive_int(text: str) -> int:
    v = int(text)
    if v < 1:
        raise ValueError
    return v


def _nonneg_int(text: str) -> int:
    v = int(text)
    if v < 0:
        raise ValueError
    return v


def _positive_float(text: str) -> float:
    v = float(text)
    if not (math.isfinite(v) and v > 0):
        raise ValueError
    return v


def _nonneg_float(text: str) -> float:
    v = float(text)
    if not (math.isfinite(v) and v >= 0):
        raise ValueError
    return v


def _finite_float(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise ValueError
    return v


def _unit_float(text: str) -> float:
    v = float(text)
    if not 0.0 <= v <= 1.0:
        raise ValueError
    return v


def _mapping(text: str) -> dict:
    out = {}
    for pair in text.split(";"):
        if not pair.strip():
            continue
        if pair.count("=") != 1:
            raise ValueError
        a, b = (x.strip() for x in pair.split("="))
        if not a or not b or a in out:
            raise ValueError
        out[a] = b
    return out


def _choice(options):
    def parse(text: str) -> str:
        if text not in options:
            raise ValueError
        return text

    parse.expected = "one of " + ", ".join(options)  # type: ignore[attr-defined]
    return parse


#: Settings columns: name -> (parser, what is expected, meaning).
SETTINGS: dict[str, tuple] = {
    "method": (_choice(_METHODS), "'torque' or 'lsq'",
               "pull method (default lsq for keypoints, torque for projects)"),
    "iterations": (_positive_int, "a positive integer",
                   "pull iterations (torque sweeps or LM iterations; default the pull's)"),
    "frames": (_positive_int, "a positive integer (>= 2)",
               "frames to work on from first_frame (default: all)"),
    "first_frame": (_nonneg_int, "a non-negative integer",
                    "first frame worked on (default 0)"),
    "anchor_frame": (_nonneg_int, "a non-negative integer",
                     "keypoint items: frame of the anchors (default first_frame)"),
    "map": (_mapping, "'PART=SEGMENT;PART=SEGMENT...'",
            "keypoint items: anchor bodypart PART to SEGMENT (default: the segment of the "
            "same name)"),
    "likelihood": (_unit_float, "a number in 0..1",
                   "keypoint items: keypoints below this likelihood are missing (default 0.6)"),
    "camera": (_choice(_CAMERAS), "'ortho' or 'perspective'",
               "keypoint items: camera model (default ortho)"),
    "scale": (_positive_float, "a positive number", "ortho camera: pixels per model unit"),
    "center_x": (_finite_float, "a number", "camera: pixel x of the world origin"),
    "center_y": (_finite_float, "a number", "camera: pixel y of the world origin"),
    "focal": (_positive_float, "a positive number", "perspective camera: focal length, px"),
    "distance": (_positive_float, "a positive number", "perspective camera: distance"),
    "bvh_scale": (_positive_float, "a positive number",
                  "model units per BVH file unit (default 1)"),
    "fps": (_positive_float, "a positive number", "frame rate (default: video, tracks, model)"),
    "stiffness": (_nonneg_float, "a number >= 0",
                  "project items: weight of the contours' length force (default 1)"),
    "predict": (_choice(_PREDICT), "'flow', 'copy' or 'extrapolate'",
                "project items: contour prediction when tracking (default flow)"),
}
_RESERVED = ("id",)
_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")


class ManifestError(ValueError):
    """A manifest is malformed; the message names the file, line and column."""


@dataclass(frozen=True)
class BatchItem:
    """One row of a manifest, validated.

    Attributes
    ----------
    id : str
        Folder name of the item's outputs (``id`` column, else derived from
        the input file's name; unique in the manifest).
    kind : {"project", "keypoints"}
    row : int
        Line number in the manifest (1 = header).
    inputs : dict
        Column name -> absolute path (str) of each input file given.
    settings : dict
        Typed settings (only the columns that were filled in).
    meta : dict
        Every other column -> its text (carried into the cohort table).
    manifest : str
        Path of the manifest file.
    """

    id: str
    kind: str
    row: int
    inputs: dict
    settings: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    manifest: str = ""

    @property
    def location(self) -> str:
        """``"<manifest>, line <row>"``: where the item is written (for messages)."""
        return _where(Path(self.manifest), self.row) if self.manifest else f"line {self.row}"

    def settings_hash(self) -> str:
        """SHA-256 of what decides the item's outputs besides its input files."""
        doc = {"kind": self.kind, "settings": self.settings, "pipeline": PIPELINE_VERSION}
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


#: Bumped when the item pipeline changes what it writes (outputs are recomputed).
PIPELINE_VERSION = 1


def _where(path: Path, row: int, column: str | None = None) -> str:
    s = f"{path}, line {row}"
    return s + (f", column {column!r}" if column else "")


def _resolve(base: Path, text: str) -> Path:
    p = Path(text).expanduser()
    return p if p.is_absolute() else (base / p)


def read_manifest(path, *, check_files: bool = True) -> list[BatchItem]:
    """Read and validate a manifest CSV.

    Parameters
    ----------
    path : str or os.PathLike
        The manifest (CSV with a header row).
    check_files : bool
        Check that every named input file exists.

    Returns
    -------
    list of BatchItem
        In file order.

    Raises
    ------
    ManifestError
        Every problem found (one per line of the message), each naming the
        file, the row (line number) and the column.
    FileNotFoundError
        The manifest itself does not exist.
    """
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no manifest file at {p}")
    base = p.resolve().parent
    with open(p, newline="", encoding="utf-8-sig") as f:
        lines = list(enumerate(csv.reader(f), start=1))
    rows = [(n, r) for n, r in lines if r and any(c.strip() for c in r)
            and not r[0].lstrip().startswith("#")]
    if not rows:
        raise ManifestError(f"{p}: the manifest is empty (expected a header row and data rows)")
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    errors: list[str] = []
    seen = set()
    for h in header:
        if not h:
            errors.append(f"{_where(p, header_line)}: empty column name in the header")
        elif h in seen:
            errors.append(f"{_where(p, header_line, h)}: duplicate column")
        seen.add(h)
    if not ({"project", "keypoints"} & seen):
        errors.append(
            f"{_where(p, header_line)}: the header needs a 'project' column or 'keypoints' and "
            f"'model' columns, got {header}"
        )
    if errors:
        raise ManifestError("\n".join(errors))
    items: list[BatchItem] = []
    for line, cells in rows[1:]:
        if len(cells) > len(header):
            errors.append(f"{_where(p, line)}: {len(cells)} cells, the header has {len(header)}")
            continue
        rec = {h: (cells[k].strip() if k < len(cells) else "") for k, h in enumerate(header)}
        row_errors: list[str] = []
        inputs: dict[str, str] = {}
        for col in INPUT_COLUMNS:
            text = rec.get(col, "")
            if not text:
                continue
            fp = _resolve(base, text)
            if check_files and not fp.exists():
                row_errors.append(f"{_where(p, line, col)}: no such file {text!r} "
                                  f"(looked for {fp})")
            inputs[col] = str(fp)
        if "project" in inputs:
            kind = "project"
            extra = [c for c in ("keypoints", "model", "video") if c in inputs]
            if extra:
                row_errors.append(f"{_where(p, line, extra[0])}: a 'project' row takes no "
                                  f"{extra} (the project file names its video and model)")
        elif "keypoints" in inputs or "model" in inputs or "video" in inputs:
            kind = "keypoints"
            for col in ("keypoints", "model"):
                if col not in inputs:
                    row_errors.append(f"{_where(p, line, col)}: expected a file (a keypoints "
                                      "row needs both 'keypoints' and 'model')")
        else:
            kind = "?"
            row_errors.append(f"{_where(p, line, 'project')}: expected a project file, or "
                              "'keypoints' and 'model' files; the row names no input")
        settings: dict = {}
        for col, (parse, expected, _) in SETTINGS.items():
            text = rec.get(col, "")
            if not text:
                continue
            try:
                settings[col] = parse(text)
            except ValueError:
                row_errors.append(f"{_where(p, line, col)}: expected {expected}, got {text!r}")
        if kind == "keypoints" and not any(e.startswith(_where(p, line, 'camera')) for e in
                                           row_errors):
            cam = settings.get("camera", "ortho")
            need = ["scale"] if cam == "ortho" else ["focal", "distance"]
            if "video" not in inputs:
                need += ["center_x", "center_y"]
            for col in need:
                if col not in settings and not any(col in e for e in row_errors):
                    row_errors.append(
                        f"{_where(p, line, col)}: expected a value (a keypoints row with a "
                        f"{cam} camera needs {need}; center_x/center_y default to the video's "
                        "centre when a video is given)"
                    )
        if kind == "project":
            for col in ("camera", "scale", "center_x", "center_y", "focal", "distance",
                        "anchor_frame", "likelihood", "bvh_scale", "map"):
                if col in settings:
                    row_errors.append(f"{_where(p, line, col)}: not a setting of project rows "
                                      "(the project file holds its camera and model)")
        if "frames" in settings and settings["frames"] < 2:
            row_errors.append(f"{_where(p, line, 'frames')}: expected at least 2, "
                              f"got {settings['frames']}")
        item_id = rec.get("id", "")
        if item_id and not _ID_RE.match(item_id):
            row_errors.append(f"{_where(p, line, 'id')}: expected letters, digits, '.', '_' or "
                              f"'-' (a folder name, not starting with '.'), got {item_id!r}")
        meta = {h: rec[h] for h in header
                if h not in INPUT_COLUMNS and h not in SETTINGS and h not in _RESERVED}
        if row_errors:
            errors.extend(row_errors)
            continue
        items.append(BatchItem(item_id, kind, line, inputs, settings, meta, str(p)))
    if errors:
        raise ManifestError("\n".join(errors))
    if not items:
        raise ManifestError(f"{p}: the manifest has a header but no data rows")
    return _assign_ids(items, p)


def _stem(item: BatchItem) -> str:
    main = item.inputs.get("project") or item.inputs.get("keypoints") or "item"
    s = re.sub(r"[^A-Za-z0-9._-]", "_", Path(main).stem).lstrip(".") or "item"
    return s[:80]


def _assign_ids(items: list[BatchItem], path: Path) -> list[BatchItem]:
    import dataclasses

    stems = [_stem(it) for it in items]
    out, seen = [], {}
    for it, s in zip(items, stems, strict=True):
        if it.id:
            new = it
        elif stems.count(s) == 1:
            new = dataclasses.replace(it, id=s)
        else:
            new = dataclasses.replace(it, id=f"{s}-r{it.row}")
        if new.id in seen:
            raise ManifestError(
                f"{_where(path, new.row, 'id')}: duplicate item id {new.id!r} "
                f"(line {seen[new.id]} has it too)"
            )
        seen[new.id] = new.row
        out.append(new)
    return out


def parse_shard(text) -> tuple[int, int]:
    """``"I/N"`` -> ``(I, N)`` with ``0 <= I < N``; ``"slurm"`` reads the array task's
    ``SLURM_ARRAY_TASK_ID`` (minus ``SLURM_ARRAY_TASK_MIN``) and ``SLURM_ARRAY_TASK_COUNT``."""
    import os

    if isinstance(text, tuple):
        i, n = text
    elif str(text).strip().lower() == "slurm":
        try:
            tid = int(os.environ["SLURM_ARRAY_TASK_ID"])
            n = int(os.environ["SLURM_ARRAY_TASK_COUNT"])
            i = tid - int(os.environ.get("SLURM_ARRAY_TASK_MIN", "0"))
        except (KeyError, ValueError):
            raise ValueError(
                "--shard slurm needs SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT "
                "(run it inside a Slurm job array)"
            ) from None
    else:
        m = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", str(text))
        if not m:
            raise ValueError(f"shard must be 'I/N' (e.g. 0/4), got {text!r}")
        i, n = int(m.group(1)), int(m.group(2))
    if not (n >= 1 and 0 <= i < n):
        raise ValueError(f"shard I/N needs N >= 1 and 0 <= I < N, got {i}/{n}")
    return int(i), int(n)


def shard_items(items, shard) -> list:
    """The items of one shard: every ``N``-th item from the ``I``-th (round robin), so
    that shards of a sorted manifest get a mix of long and short clips.

    Parameters
    ----------
    items : sequence of BatchItem
    shard : str or tuple
        ``"I/N"`` or ``(I, N)`` (see :func:`parse_shard`).
    """
    i, n = parse_shard(shard)
    return list(items)[i::n]


def settings_table(items) -> list[Mapping]:
    """Rows describing items (id, kind, row, settings), for printing."""
    return [{"id": it.id, "kind": it.kind, "row": it.row, **it.settings} for it in items]
