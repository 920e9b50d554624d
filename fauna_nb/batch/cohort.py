"""The cohort table: every item's strides with the item's manifest columns."""

from __future__ import annotations

import os
import uuid
from pathlib import Path

import pandas as pd

from .store import ItemFolder, input_checksums

__all__ = ["gather_cohort", "write_cohort"]

_FIRST = ["item", "kind"]


def _typed(col: pd.Series) -> pd.Series:
    """Text columns that hold only numbers (or blanks) become numbers."""
    if col.dtype != object and not pd.api.types.is_string_dtype(col):
        return col
    text = col.astype(str).str.strip()
    filled = text[text != ""]
    try:
        pd.to_numeric(filled)
    except (ValueError, TypeError):
        return col
    return pd.to_numeric(text.where(text != ""), errors="coerce")


def gather_cohort(items, out, *, check_inputs: bool = False) -> pd.DataFrame:
    """Gather the stride tables of the complete items.

    Parameters
    ----------
    items : sequence of BatchItem
        The manifest's items (their order is the table's).
    out : path
        The batch output folder.
    check_inputs : bool
        Keep only items whose outputs are current: made from the input files
        as they are now (checksums) and the same settings. Without it every
        item with complete outputs counts.

    Returns
    -------
    pandas.DataFrame
        One row per stride: ``item`` (the item's id), ``kind``, the manifest's
        other columns (``horse``, ``gait``, ...; numbers where a column holds
        only numbers; a column whose name clashes with a stride column gets
        the prefix ``manifest_``), then ``limb, stride, on_frame ... speed``
        of :func:`fauna_nb.motion.compute_stride_table`. ``attrs["items"]``
        lists the items included and ``attrs["missing"]`` those without
        complete outputs.
    """
    frames, included, missing = [], [], []
    for it in items:
        folder = ItemFolder(out, it.id)
        ok = (folder.is_current(input_checksums(it), it.settings_hash()) if check_inputs
              else folder.marker() is not None)
        if not ok:
            missing.append(it.id)
            continue
        st = pd.read_parquet(folder.path / "strides.parquet")
        meta = {}
        for k, v in it.meta.items():
            meta[f"manifest_{k}" if k in st.columns or k in _FIRST else k] = v
        head = pd.DataFrame({"item": [it.id] * len(st), "kind": [it.kind] * len(st),
                             **{k: [v] * len(st) for k, v in meta.items()}})
        frames.append(pd.concat([head, st.reset_index(drop=True)], axis=1))
        included.append(it.id)
    if frames:
        df = pd.concat(frames, ignore_index=True)
    else:
        df = pd.DataFrame(columns=_FIRST + ["limb", "stride"])
    stride_cols = set(frames[0].columns[-len(st.columns):]) if frames else set()
    for c in df.columns:
        if c not in _FIRST and c not in stride_cols:
            df[c] = _typed(df[c])
    df.attrs = {"items": included, "missing": missing}
    return df


def write_cohort(df: pd.DataFrame, path) -> Path:
    """Write the cohort table as Parquet, atomically (a temporary file, then a rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:8]}")
    try:
        df.to_parquet(tmp, index=False)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path
