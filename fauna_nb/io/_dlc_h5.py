"""DeepLabCut ``.h5`` files read with h5py: numbers and labels only, nothing unpickled.

pandas writes a DataFrame to HDF5 (through PyTables) in one of two layouts,
both read here without pandas or PyTables:

* ``"fixed"`` (``pandas_type = "frame"``): the columns' MultiIndex as
  ``axis0_level<k>`` (the labels, strings) and ``axis0_label<k>`` (integer
  codes) datasets, the row index as ``axis1`` (or ``axis1_level<k>`` /
  ``axis1_label<k>``), the values as ``block<b>_values`` with their column
  labels in ``block<b>_items*``.
* ``"table"`` (``pandas_type = "frame_table"``, what DeepLabCut writes): one
  compound dataset ``table`` with an ``index`` field and ``values_block_<b>``
  fields; the column labels sit in attributes that PyTables pickled
  (``non_index_axes``, ``values_block_<b>_kind``, ``info``). They are decoded
  by :func:`fauna_nb.io._pickle_data.plain_data`, which builds lists, tuples
  and strings from the opcodes and refuses anything else.

Object columns (which PyTables stores as pickles in a ``VLARRAY``), object
attributes and any non-numeric value block are refused with
:class:`~fauna_nb.io.dlc.DLCFormatError`; so is anything that is not HDF5.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._pickle_data import PickledObjectError, plain_data

_DEFAULT_KEY = "df_with_missing"


def _error(path: Path, msg: str):
    from .dlc import DLCFormatError

    return DLCFormatError(f"{path.name}: {msg}")


def _text(v) -> str:
    if isinstance(v, np.ndarray) and v.shape == ():
        v = v[()]
    if isinstance(v, (bytes, np.bytes_)):
        return bytes(v).decode("utf-8")
    if isinstance(v, str):
        return v
    raise TypeError(f"expected a string attribute, got {type(v).__name__}")


def _attr(node, name: str, path: Path, default=None):
    if name not in node.attrs:
        if default is not None:
            return default
        raise _error(path, f"HDF5 node {node.name!r} lacks the pandas attribute {name!r}")
    return node.attrs[name]


def _pickled_attr(node, name: str, path: Path):
    raw = _attr(node, name, path)
    if isinstance(raw, np.ndarray) and raw.shape == ():
        raw = raw[()]
    if not isinstance(raw, (bytes, np.bytes_)):
        raise _error(path, f"attribute {name!r} of {node.name!r} is not a pandas label list")
    try:
        return plain_data(bytes(raw))
    except PickledObjectError as exc:
        raise _error(path, f"attribute {name!r} of {node.name!r}: {exc}") from None


def _refuse_objects(group, path: Path) -> None:
    """Refuse any pickled-object payload in the group (PyTables VLARRAY/ObjectAtom)."""
    import h5py

    bad = []

    def visit(name, obj):
        if isinstance(obj, h5py.Dataset):
            cls = obj.attrs.get("CLASS", b"")
            pseudo = obj.attrs.get("PSEUDOATOM", b"")
            dt = obj.dtype
            vlen = h5py.check_vlen_dtype(dt)
            if (
                _safe_text(cls) == "VLARRAY"
                or _safe_text(pseudo) == "object"
                or dt.kind in "OV" and dt.names is None
                or (vlen is not None and vlen not in (str, bytes))
            ):
                bad.append(name)

    group.visititems(visit)
    if bad:
        raise _error(
            path,
            f"holds Python objects (pickled data) in {sorted(bad)}; fauna_nb reads only "
            "numeric tables with string labels and never unpickles a file. Re-save the "
            "keypoints from DeepLabCut (numbers only), or as CSV",
        )


def _safe_text(v) -> str:
    try:
        return _text(v)
    except (TypeError, UnicodeDecodeError):
        return ""


def _labels(group, prefix: str, path: Path) -> tuple[list, list]:
    """Labels of an index stored as ``<prefix>`` (regular) or ``<prefix>_level<k>`` (multi)."""
    variety = _safe_text(_attr(group, f"{prefix}_variety", path, default=b"regular"))
    if variety == "regular":
        if prefix not in group:
            raise _error(path, f"missing dataset {prefix!r}")
        ds = group[prefix]
        return [_scalar(v) for v in _read(ds, path)], [None]
    if variety != "multi":
        raise _error(path, f"unknown index variety {variety!r} for {prefix!r}")
    n = int(_attr(group, f"{prefix}_nlevels", path))
    if not 1 <= n <= 16:
        raise _error(path, f"{prefix} has {n} levels")
    cols, names = [], []
    for k in range(n):
        lev_name, lab_name = f"{prefix}_level{k}", f"{prefix}_label{k}"
        if lev_name not in group or lab_name not in group:
            raise _error(path, f"missing datasets {lev_name!r} / {lab_name!r}")
        level = [_scalar(v) for v in _read(group[lev_name], path)]
        codes = _read(group[lab_name], path)
        if codes.dtype.kind not in "iu" or codes.ndim != 1:
            raise _error(path, f"{lab_name!r} must hold integer codes")
        if len(codes) and (codes.max() >= len(level) or codes.min() < -1):
            raise _error(path, f"{lab_name!r} has codes outside its {len(level)} labels")
        cols.append(["nan" if c < 0 else level[c] for c in codes])
        nm = _safe_text(group[lev_name].attrs.get("name", b"N."))
        names.append(None if nm == "N." else nm)
    lengths = {len(c) for c in cols}
    if len(lengths) != 1:
        raise _error(path, f"the levels of {prefix!r} have different lengths {sorted(lengths)}")
    return [tuple(t) for t in zip(*cols, strict=True)], names


def _read(ds, path: Path) -> np.ndarray:
    import h5py

    if not isinstance(ds, h5py.Dataset):
        raise _error(path, f"{ds.name!r} is not a dataset")
    if ds.size > 2**31:
        raise _error(path, f"{ds.name!r} is too large ({ds.size} values)")
    try:
        a = ds[()]
    except (OSError, TypeError, ValueError) as exc:
        raise _error(path, f"cannot read {ds.name!r} ({exc})") from None
    a = np.asarray(a)
    if a.dtype.kind == "O":
        raise _error(path, f"{ds.name!r} holds Python objects; fauna_nb never unpickles files")
    return a


def _scalar(v):
    if isinstance(v, (bytes, np.bytes_)):
        return bytes(v).decode("utf-8")
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and float(v).is_integer():
        return int(v)
    return v


def _numeric(a: np.ndarray, what: str, path: Path) -> np.ndarray:
    if a.dtype.kind not in "fiub" or a.dtype.names is not None:
        raise _error(path, f"{what} has dtype {a.dtype}; expected numbers")
    return a.astype(float)


def _gather(columns, where: dict, blocks, n_rows: int, path: Path, found_in: str) -> np.ndarray:
    """The ``(n_rows, len(columns))`` values, column ``c`` from ``blocks[b][:, j]`` with
    ``(b, j) = where[columns[c]]``; a column without values is an error."""
    values = np.full((n_rows, len(columns)), np.nan)
    for c, col in enumerate(columns):
        if col not in where:
            raise _error(path, f"column {col} has no values in {found_in}")
        b, j = where[col]
        values[:, c] = blocks[b][:, j]
    return values


def _read_fixed(g, path: Path):
    columns, names = _labels(g, "axis0", path)
    columns = [c if isinstance(c, tuple) else (c,) for c in columns]
    index, _ = _labels(g, "axis1", path)
    index = [tuple(str(x) for x in v) if isinstance(v, tuple) else v for v in index]
    nblocks = int(_attr(g, "nblocks", path))
    if not 0 <= nblocks <= 1024:
        raise _error(path, f"nblocks {nblocks} is not plausible")
    where = {}
    blocks = []
    for b in range(nblocks):
        items, _ = _labels(g, f"block{b}_items", path)
        items = [c if isinstance(c, tuple) else (c,) for c in items]
        vals_name = f"block{b}_values"
        if vals_name not in g:
            raise _error(path, f"missing dataset {vals_name!r}")
        vals = _numeric(_read(g[vals_name], path), vals_name, path)
        if vals.ndim != 2 or vals.shape != (len(index), len(items)):
            raise _error(
                path,
                f"{vals_name!r} has shape {vals.shape}, expected ({len(index)}, {len(items)})",
            )
        for j, it in enumerate(items):
            where[it] = (b, j)
        blocks.append(vals)
    values = _gather(columns, where, blocks, len(index), path, "any block")
    return columns, names, values, index


def _read_table(g, path: Path):
    import h5py

    t = g.get("table")
    if not isinstance(t, h5py.Dataset) or t.dtype.names is None:
        raise _error(path, f"{g.name!r} has no pandas 'table' dataset")
    axes = _pickled_attr(g, "non_index_axes", path)
    try:
        ((_axis, columns),) = axes
        columns = [tuple(c) if isinstance(c, (list, tuple)) else (c,) for c in columns]
    except (TypeError, ValueError):
        raise _error(path, "attribute 'non_index_axes' is not one list of column labels") from None
    names = [None] * (len(columns[0]) if columns else 0)
    if "info" in g.attrs:
        info = _pickled_attr(g, "info", path)
        entry = info.get(1) if isinstance(info, dict) else None
        if isinstance(entry, dict) and isinstance(entry.get("names"), list):
            names = list(entry["names"])
    block_names = _pickled_attr(g, "values_cols", path)
    if not isinstance(block_names, list):
        raise _error(path, "attribute 'values_cols' is not a list")
    data = _read(t, path)
    where = {}
    blocks = {}
    for bname in block_names:
        if not isinstance(bname, str) or bname not in data.dtype.names:
            raise _error(path, f"table has no field {bname!r}")
        kind = _pickled_attr(t, f"{bname}_kind", path)
        if not isinstance(kind, list):
            raise _error(path, f"attribute '{bname}_kind' is not a list")
        vals = _numeric(np.asarray(data[bname]), bname, path)
        vals = vals.reshape(len(data), -1)
        if vals.shape[1] != len(kind):
            raise _error(path, f"field {bname!r} has {vals.shape[1]} columns, labels {len(kind)}")
        for j, it in enumerate(kind):
            it = tuple(it) if isinstance(it, (list, tuple)) else (it,)
            where[it] = (bname, j)
        blocks[bname] = vals
    values = _gather(columns, where, blocks, len(data), path, "the table")
    if "index" not in data.dtype.names:
        raise _error(path, "table has no 'index' field")
    idx = np.asarray(data["index"])
    if idx.dtype.kind not in "iuSU":
        raise _error(path, f"index has dtype {idx.dtype}; expected integers or strings")
    index = [_scalar(v) for v in idx]
    return columns, names, values, index


def read_dlc_h5(path: Path, key: str | None):
    """``(header levels, values, row labels)`` of a DLC ``.h5`` file, as :func:`_read_csv`."""
    import h5py

    try:
        f = h5py.File(path, "r")
    except OSError as exc:
        raise _error(path, f"not a readable HDF5 file ({exc}); expected a DeepLabCut .h5") from None
    try:
        with f:
            groups = [k for k in f.keys() if isinstance(f.get(k), h5py.Group)]
            if key is None:
                if _DEFAULT_KEY in groups:
                    key = _DEFAULT_KEY
                elif len(groups) == 1:
                    key = groups[0]
                else:
                    raise _error(path, f"expected one pandas key (DLC: {_DEFAULT_KEY!r}), "
                                       f"found {groups}; pass key=")
            g = f.get(key.strip("/"))
            if not isinstance(g, h5py.Group):
                raise _error(path, f"no pandas key {key!r} (keys: {groups})")
            _refuse_objects(g, path)
            ptype = _safe_text(g.attrs.get("pandas_type", b""))
            if ptype == "frame":
                columns, names, values, index = _read_fixed(g, path)
            elif ptype == "frame_table":
                columns, names, values, index = _read_table(g, path)
            else:
                raise _error(path, f"key {key!r} is not a pandas DataFrame (pandas_type "
                                   f"{ptype!r})")
    except (KeyError, TypeError, ValueError, OSError, RuntimeError, UnicodeDecodeError) as exc:
        from .dlc import DLCFormatError

        if isinstance(exc, DLCFormatError):
            raise
        raise _error(path, f"malformed DeepLabCut .h5 ({type(exc).__name__}: {exc})") from None
    return _levels(columns, names, path), values, index


def _levels(columns: list[tuple], names: list, path: Path) -> dict[str, list]:
    n = len(columns[0]) if columns else 0
    if any(len(c) != n for c in columns):
        raise _error(path, "column labels have different numbers of levels")
    if n not in (3, 4):
        raise _error(path, f"columns have {n} levels; DLC uses scorer/[individuals/]bodyparts/"
                           "coords")
    default = (["scorer", "bodyparts", "coords"] if n == 3
               else ["scorer", "individuals", "bodyparts", "coords"])
    names = [str(x) if x is not None else None for x in names]
    if names[-1:] != ["coords"] or "bodyparts" not in names or names[0] != "scorer":
        names = default
    return {nm: [str(c[k]) for c in columns] for k, nm in enumerate(names)}
