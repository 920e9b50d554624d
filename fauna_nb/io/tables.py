"""Motion tables as CSV or Parquet, with MultiIndex columns and attrs kept.

CSV
    Three header rows (``segment``, ``quantity``, ``component``, as written by
    pandas for 3-level columns) and a fourth naming the index (``frame``);
    floats in shortest round-trip form; ``df.attrs`` in a JSON sidecar
    ``<file>.csv.json``. Empty level names (the ``time`` column) come back
    as ``""``.
Parquet (pyarrow)
    Flat column names ``segment|quantity|component`` (readable by any Parquet
    tool) plus key ``b"fauna_nb"`` in the schema metadata holding JSON with
    the exact column tuples, the index name and ``df.attrs``.

Both round trips give back the same values, dtypes (float, bool, int),
columns, index and attrs. ``attrs`` must be JSON-serialisable.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["TableFormatError", "read_table", "write_table"]

_SEP = "|"
_META_KEY = b"fauna_nb"


def _check_path(path) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    p = Path(path)
    if p.suffix.lower() not in (".csv", ".parquet", ".pq"):
        raise ValueError(f"table files end in .csv or .parquet, got {p.name!r}")
    return p


def _sidecar(p: Path) -> Path:
    return p.with_name(p.name + ".json")


def _attrs_json(df: pd.DataFrame) -> str:
    try:
        return json.dumps(df.attrs, allow_nan=True)
    except TypeError as exc:
        raise TypeError(f"df.attrs must be JSON-serialisable to be saved: {exc}") from exc


def write_table(df: pd.DataFrame, path) -> Path:
    """Save a motion table as CSV (+ JSON sidecar) or Parquet.

    Parameters
    ----------
    df : pandas.DataFrame
        Columns: a MultiIndex (any number of levels) or flat str names.
    path : str or os.PathLike
        ``.csv`` or ``.parquet``/``.pq``.

    Returns
    -------
    pathlib.Path
    """
    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"df must be a DataFrame, got {type(df).__name__}")
    p = _check_path(path)
    attrs = _attrs_json(df)
    p.parent.mkdir(parents=True, exist_ok=True)
    multi = isinstance(df.columns, pd.MultiIndex)
    cols = [list(c) if multi else [c] for c in df.columns]
    if any(not isinstance(x, str) for c in cols for x in c):
        raise TypeError("column names (every level) must be str")
    from .json_format import _atomic_write_text

    if p.suffix.lower() == ".csv":
        import io

        buf = io.StringIO()
        df.to_csv(buf, index=True)
        meta = {"attrs": json.loads(attrs), "nlevels": df.columns.nlevels,
                "index_name": df.index.name, "dtypes": [str(df[c].dtype) for c in df.columns]}
        _atomic_write_text(p, buf.getvalue())
        _atomic_write_text(_sidecar(p), json.dumps(meta, indent=1))
        return p
    import pyarrow as pa
    import pyarrow.parquet as pq

    flat = [_SEP.join(c) for c in cols]
    if len(set(flat)) != len(flat):
        raise ValueError(f"column names collide when joined with {_SEP!r}")
    index_name = df.index.name if df.index.name is not None else "index"
    arrays = [pa.array(df.index.to_numpy())] + [pa.array(df[c].to_numpy()) for c in df.columns]
    meta = {"columns": cols, "multi": multi, "names": list(df.columns.names),
            "index_name": df.index.name, "attrs": json.loads(attrs)}
    table = pa.Table.from_arrays(arrays, names=[index_name] + flat)
    table = table.replace_schema_metadata({_META_KEY: json.dumps(meta).encode("utf-8")})
    from ._tempfiles import locked_temp, remove_stale_temps

    remove_stale_temps(p)
    fd, tmp = locked_temp(p.parent, p.name)
    try:
        with os.fdopen(os.dup(fd), "wb") as fh:
            pq.write_table(table, fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        os.close(fd)
    return p


class TableFormatError(ValueError):
    """A motion-table file (CSV, its sidecar, or Parquet) is malformed; the message names it."""


def read_table(path) -> pd.DataFrame:
    """Load a table written by :func:`write_table` (columns, index and attrs restored).

    A CSV without the sidecar is read with three header rows and no attrs.

    Raises
    ------
    TableFormatError
        (a ``ValueError``) The file or its sidecar is malformed, not UTF-8,
        or does not match the recorded layout.
    FileNotFoundError
        No file at ``path``.
    """
    p = _check_path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no table at {p}")
    try:
        return _read_table(p)
    except TableFormatError:
        raise
    except (ValueError, KeyError, TypeError, IndexError, AttributeError, RecursionError,
            OSError) as exc:
        if isinstance(exc, (FileNotFoundError, PermissionError)):
            raise
        raise TableFormatError(
            f"{p.name}: not a readable motion table ({type(exc).__name__}: {exc})"
        ) from None


def _read_table(p: Path) -> pd.DataFrame:
    if p.suffix.lower() == ".csv":
        side = _sidecar(p)
        from .json_format import loads_limited

        meta = (loads_limited(side.read_text(encoding="utf-8"), side.name,
                              error=TableFormatError) if side.is_file() else {})
        if not isinstance(meta, dict):
            raise TableFormatError(f"{side.name}: expected a JSON object")
        nlev = int(meta.get("nlevels", 3))
        extra = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}
        df = pd.read_csv(p, header=list(range(nlev)) if nlev > 1 else 0, index_col=0, **extra)
        if nlev > 1:
            tuples = [tuple("" if str(x).startswith("Unnamed:") else x for x in c)
                      for c in df.columns]
            df.columns = pd.MultiIndex.from_tuples(tuples, names=["segment", "quantity",
                                                                  "component"][:nlev]
                                                   if nlev == 3 else None)
        dtypes = meta.get("dtypes")
        if dtypes and len(dtypes) == df.shape[1]:
            for c, dt in zip(df.columns, dtypes, strict=True):
                if str(df[c].dtype) != dt:
                    df[c] = df[c].astype(dt)
        df.index.name = meta.get("index_name", df.index.name)
        df.attrs = meta.get("attrs", {})
        return df
    import pyarrow.parquet as pq

    table = pq.read_table(p)
    raw = (table.schema.metadata or {}).get(_META_KEY)
    if raw is None:
        return table.to_pandas()
    meta = json.loads(raw.decode("utf-8"))
    data = {i: table.column(i).to_numpy() for i in range(table.num_columns)}
    index = pd.Index(data[0], name=meta["index_name"])
    values = {k: np.asarray(data[k + 1]) for k in range(len(meta["columns"]))}
    df = pd.DataFrame({k: v for k, v in values.items()}, index=index)
    if meta["multi"]:
        df.columns = pd.MultiIndex.from_tuples([tuple(c) for c in meta["columns"]],
                                               names=meta["names"])
    else:
        df.columns = pd.Index([c[0] for c in meta["columns"]], name=meta["names"][0])
    df.attrs = meta["attrs"]
    return df
