"""A results cache for long computations (JSON files only, never pickle).

Binder builds its image once and then starts many sessions from it; a
quickstart cell that fits and pulls the race horse's stride (about a minute)
would run again in every session. :func:`cached` wraps such a function: when a
cache folder is configured (``cache_dir=`` or the ``FAUNA_NB_RESULTS_CACHE``
environment variable; ``binder/postBuild`` and ``binder/start`` set it), a
call whose key is in the folder is read back instead of computed, and a call
that is not is computed and stored. Without a folder the wrapper just calls
the function: a local run always computes.

The key is a SHA-256 digest of

* the function's module and name and its bound arguments (defaults applied;
  each must be ``None``, bool, int, float, str or lists / tuples / dicts of
  them, otherwise the call is not cached),
* every file of the installed ``fauna_nb`` package (source and bundled data,
  not ``__pycache__``): any change of the code, by anyone, misses,
* the versions of Python and of the numerical libraries (numpy, scipy,
  pandas, numba, OpenCV).

The output folder argument (``out=``, e.g. ``out_dir``) is not part of the
key, only whether it is given: files the function wrote there and returned as
paths are kept in the entry and copied into the new output folder on a hit.

What can be stored: ``None``, bool, int, float (also NaN), str, tuples,
lists, dicts with string keys, numeric or boolean numpy arrays (all as in
:mod:`fauna_nb.io.json_format`), pandas DataFrames of numeric, boolean or
string columns, skeletons and motions (``fauna_nb.io.json_format``) and
cameras (``Camera.to_dict``). A result with anything else is returned but not
stored (with a warning). Nothing read from the cache is executed: the JSON
is decoded by fixed code for these types only; a malformed entry is ignored
(warned) and computed again.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import json
import os
import shutil
import sys
import tempfile
import warnings
from collections.abc import Callable, Mapping
from importlib import metadata
from pathlib import Path

import numpy as np

__all__ = ["ENV_VAR", "cache_key", "cached", "last_use", "source_hash"]

#: environment variable naming the cache folder (unset: no cache)
ENV_VAR = "FAUNA_NB_RESULTS_CACHE"
FORMAT = "fauna_nb.results_cache"
VERSION = 1
_LIBRARIES = ("numpy", "scipy", "pandas", "numba", "opencv-contrib-python-headless",
              "opencv-python-headless", "opencv-python")
_TYPE_TAGS = ("__dataframe__", "__skeleton__", "__motion__", "__camera__", "__file__")
_last: dict = {}


class _NotStorable(TypeError):
    """A value of a type the cache does not store."""


# ---------------------------------------------------------------------- key
@functools.lru_cache(maxsize=1)
def source_hash() -> str:
    """SHA-256 of every file of the installed ``fauna_nb`` package (not ``__pycache__``)."""
    import fauna_nb

    root = Path(fauna_nb.__file__).resolve().parent
    h = hashlib.sha256()
    for p in sorted(root.rglob("*")):
        if not p.is_file() or "__pycache__" in p.parts or p.suffix in (".pyc", ".nbi", ".nbc"):
            continue
        h.update(p.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def _versions() -> dict:
    out = {"python": sys.version.split()[0]}
    for name in _LIBRARIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            continue
    return out


def _plain(value, where: str):
    """A key argument as JSON (tuples as lists); TypeError for anything else."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return repr(float(value))  # exact, and NaN / inf too
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, Mapping) and all(isinstance(k, str) for k in value):
        return {k: _plain(v, f"{where}[{k!r}]") for k, v in value.items()}
    raise TypeError(f"{where}: a {type(value).__name__} cannot be part of a cache key")


def cache_key(fn: Callable, arguments: Mapping) -> str:
    """The key of ``fn(**arguments)`` (see the module docstring); TypeError when an
    argument cannot be part of a key."""
    doc = {"format": FORMAT, "version": VERSION,
           "function": f"{fn.__module__}.{fn.__qualname__}",
           "arguments": _plain(dict(arguments), "arguments"),
           "source": source_hash(), "versions": _versions()}
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


# ---------------------------------------------------------------------- values
def _inside(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder.resolve())
    except ValueError:
        return False
    return True


def _to_json(value, where: str, out_dir: Path | None, files: list):
    """Result -> JSON-compatible value; files in ``out_dir`` are listed in ``files``."""
    from fauna_nb.model._jsonsafe import encode as _encode

    if isinstance(value, (str, Path)) and out_dir is not None and Path(value).is_file() \
            and _inside(Path(value), out_dir):
        rel = Path(value).resolve().relative_to(out_dir.resolve()).as_posix()
        files.append(rel)
        return {"__file__": rel, "type": "path" if isinstance(value, Path) else "str"}
    if isinstance(value, Mapping):
        if not all(isinstance(k, str) for k in value):
            raise _NotStorable(f"{where}: dict keys must be strings")
        return {k: _to_json(v, f"{where}[{k!r}]", out_dir, files) for k, v in value.items()}
    if isinstance(value, tuple):
        return {"__tuple__": [_to_json(v, f"{where}[{i}]", out_dir, files)
                              for i, v in enumerate(value)]}
    if isinstance(value, list):
        return [_to_json(v, f"{where}[{i}]", out_dir, files) for i, v in enumerate(value)]
    special = _special_to_json(value, where)
    if special is not None:
        return special
    try:
        return _encode(value, where)
    except (TypeError, ValueError) as exc:
        raise _NotStorable(str(exc)) from None


def _special_to_json(value, where: str):
    from fauna_nb.capture.camera import Camera
    from fauna_nb.io.json_format import motion_to_dict, skeleton_to_dict
    from fauna_nb.model._jsonsafe import encode as _encode
    from fauna_nb.model.motion import Motion
    from fauna_nb.model.skeleton import Skeleton

    if isinstance(value, Skeleton):
        return {"__skeleton__": skeleton_to_dict(value)}
    if isinstance(value, Motion):
        return {"__motion__": motion_to_dict(value)}
    if isinstance(value, Camera):
        return {"__camera__": value.to_dict()}
    if type(value).__name__ == "DataFrame" and type(value).__module__.startswith("pandas"):
        cols = []
        for j, name in enumerate(value.columns):
            col = value.iloc[:, j].to_numpy()
            if col.dtype.kind not in "biuf":
                if not all(isinstance(v, str) for v in col):
                    raise _NotStorable(f"{where}: column {name!r} is neither numeric nor text")
                col = list(col)
            cols.append(_encode(col, f"{where}[{name!r}]"))
        index = value.index
        multi = index.nlevels > 1
        return {"__dataframe__": {
            "columns": _encode([tuple(c) if isinstance(c, tuple) else c for c in value.columns],
                               f"{where}.columns"),
            "data": cols,
            "index": _encode([tuple(i) for i in index] if multi else list(index),
                             f"{where}.index"),
            "index_names": list(index.names), "multi": multi,
            "attrs": _encode(dict(value.attrs), f"{where}.attrs")}}
    return None


def _from_json(value, entry: Path, out_dir: Path | None):
    """Inverse of :func:`_to_json`."""
    from fauna_nb.model._jsonsafe import decode as _decode

    if isinstance(value, list):
        return [_from_json(v, entry, out_dir) for v in value]
    if not isinstance(value, dict):
        return value
    tags = [t for t in _TYPE_TAGS if t in value]
    if not tags:
        if "__tuple__" in value:
            return tuple(_from_json(v, entry, out_dir) for v in value["__tuple__"])
        if "__float__" in value or "__ndarray__" in value:
            return _decode(value)
        return {k: _from_json(v, entry, out_dir) for k, v in value.items()}
    tag, body = tags[0], value[tags[0]]
    if tag == "__file__":
        if out_dir is None:
            raise ValueError(f"{entry}: a file in the entry but no output folder")
        rel = Path(body)
        if rel.is_absolute() or ".." in rel.parts:
            raise ValueError(f"{entry}: file name {body!r} leaves the output folder")
        dest = out_dir / rel
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(entry / "files" / rel, dest)
        return dest if value.get("type") == "path" else str(dest)
    if tag == "__skeleton__":
        from fauna_nb.io.json_format import skeleton_from_dict

        return skeleton_from_dict(body)
    if tag == "__motion__":
        from fauna_nb.io.json_format import motion_from_dict

        return motion_from_dict(body)
    if tag == "__camera__":
        from fauna_nb.capture.camera import camera_from_dict

        return camera_from_dict(body)
    import pandas as pd

    body = _decode(body)
    columns = body["columns"]
    if body["multi"]:
        index = pd.MultiIndex.from_tuples(body["index"], names=body["index_names"])
    else:
        index = pd.Index(body["index"], name=body["index_names"][0])
    frame = pd.DataFrame({i: col for i, col in enumerate(body["data"])}, index=index)
    frame.columns = (pd.MultiIndex.from_tuples(columns)
                     if columns and isinstance(columns[0], tuple) else columns)
    frame.attrs.update(body["attrs"])
    return frame


def _write_entry(folder: Path, key: str, doc: dict, out_dir: Path | None,
                 files: list) -> Path:
    """Write an entry atomically (a temporary folder renamed into place)."""
    folder.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{key[:16]}-", dir=folder))
    try:
        for rel in files:
            dest = tmp / "files" / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(out_dir / rel, dest)
        (tmp / "result.json").write_text(json.dumps(doc, allow_nan=False), encoding="utf-8")
        tmp.chmod(0o755)  # mkdtemp's folder is private; an entry is readable like its files
        final = folder / key
        if final.exists():
            shutil.rmtree(final, ignore_errors=True)
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return final


def _read_entry(entry: Path, key: str, out_dir: Path | None):
    from fauna_nb.io.json_format import loads_limited

    path = entry / "result.json"
    doc = loads_limited(path.read_text(encoding="utf-8"), str(path))
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or doc.get("key") != key:
        raise ValueError(f"{path}: not a results-cache entry for key {key[:16]}")
    return _from_json(doc["result"], entry, out_dir), doc


# ---------------------------------------------------------------------- wrapper
def last_use() -> dict:
    """What the last call of a :func:`cached` function did: ``{"function", "status"
    ("read", "computed and stored", "computed, not stored" or "no cache"), "key",
    "entry", "seconds", "stored_at"}`` (empty before any call)."""
    return dict(_last)


def cached(fn: Callable, *, out: str | None = "out_dir", cache_dir=None) -> Callable:
    """``fn`` with its results kept in a cache folder (see the module docstring).

    Parameters
    ----------
    fn : callable
        A function of JSON-like arguments whose result is storable.
    out : str, optional
        Name of ``fn``'s output-folder parameter (not part of the key; files
        written there and returned as paths are kept). None: no such parameter.
    cache_dir : str or os.PathLike, optional
        The cache folder; default: the ``FAUNA_NB_RESULTS_CACHE`` environment
        variable at call time (unset or empty: no cache, ``fn`` is called).

    Returns
    -------
    callable
        Same signature and result as ``fn``.
    """
    import time

    signature = inspect.signature(fn)
    if out is not None and out not in signature.parameters:
        raise ValueError(f"{fn.__qualname__} has no parameter {out!r}")

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        folder = cache_dir if cache_dir is not None else os.environ.get(ENV_VAR, "")
        name = f"{fn.__module__}.{fn.__qualname__}"
        _last.clear()
        _last.update(function=name, status="no cache", key=None, entry=None)
        t0 = time.perf_counter()
        if not folder:
            result = fn(*args, **kwargs)
            _last["seconds"] = time.perf_counter() - t0
            return result
        bound = signature.bind(*args, **kwargs)
        bound.apply_defaults()
        arguments = dict(bound.arguments)
        out_dir = None
        if out is not None:
            out_dir = arguments.pop(out)
            arguments[out] = out_dir is not None  # only whether files are written
            out_dir = None if out_dir is None else Path(out_dir)
        try:
            key = cache_key(fn, arguments)
        except TypeError as exc:
            warnings.warn(f"{name}: not cached ({exc})", stacklevel=2)
            return fn(*args, **kwargs)
        entry = Path(folder) / key
        _last.update(key=key, entry=str(entry))
        if (entry / "result.json").is_file():
            try:
                result, doc = _read_entry(entry, key, out_dir)
            except (OSError, ValueError, TypeError, KeyError, IndexError) as exc:
                warnings.warn(f"{name}: the cache entry {entry} is unreadable ({exc}); "
                              "computing it again", stacklevel=2)
            else:
                _last.update(status="read", seconds=time.perf_counter() - t0,
                             stored_at=doc.get("stored_at"))
                return result
        result = fn(*args, **kwargs)
        seconds = time.perf_counter() - t0
        files: list = []
        try:
            encoded = _to_json(result, "result", out_dir, files)
        except _NotStorable as exc:
            warnings.warn(f"{name}: result not stored in the cache ({exc})", stacklevel=2)
            _last.update(status="computed, not stored", seconds=seconds)
            return result
        stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        doc = {"format": FORMAT, "version": VERSION, "key": key, "function": name,
               "stored_at": stamp, "compute_seconds": round(seconds, 2), "result": encoded}
        try:
            _write_entry(Path(folder), key, doc, out_dir, files)
        except OSError as exc:
            warnings.warn(f"{name}: could not write the cache entry ({exc})", stacklevel=2)
            _last.update(status="computed, not stored", seconds=seconds)
            return result
        _last.update(status="computed and stored", seconds=seconds, stored_at=stamp)
        return result

    return wrapper
