"""The project-file container: one zip of JSON and npz, versioned, atomic, no pickle.

Layout of a ``.fauna`` (any name) file::

    manifest.json   {"format": "fauna_nb.project",
                     "schema_version": 1,
                     "fauna_nb_version": "0.1.0",
                     "members": {"arrays.npz": {"sha256": "...", "size": n}},
                     "arrays": {name: {"dtype": "<f8", "shape": [..]}, ...},
                     "content": {... the caller's manifest, unchanged ...}}
    arrays.npz      numpy ``.npz`` of the caller's arrays (loaded with
                    ``allow_pickle=False``; object arrays are refused on save)

The caller's manifest is stored under ``"content"`` so that its keys never
collide with the container's own. It must be strict JSON: str keys, None,
bool, int, finite float, str, lists and dicts (tuples are written as lists).

Writing is atomic: the file is assembled in a temporary file in the target's
folder, flushed and fsynced, re-read and verified, and only then moved over
the target with :func:`os.replace` (the folder is fsynced too on POSIX). A
failure at any point leaves the previous file untouched and removes the
temporary file. With ``overwrite=True`` the previous file is kept as
``<name>.bak``. A save killed outright (SIGKILL, power loss) can leave its
temporary file ``.<name>.XXXXXXXX.tmp`` behind; the next save of the same file
removes it (see :mod:`fauna_nb.io._tempfiles`: only files of that exact
pattern whose writer is gone).

Loading checks, before returning anything: the zip's structure and CRCs, the
container format and schema version (a newer schema gives
:class:`ProjectFileVersionError`, "written by a newer fauna_nb"), that every
member is present with its recorded SHA-256, and that the arrays are those
listed, with their dtypes and shapes. Loading never writes.

:class:`Autosaver` calls a save function on a timer thread and records every
error it raises.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import shutil
import tempfile
import threading
import time
import zipfile
import zlib
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from ._tempfiles import fsync_dir, lock_file, locked_temp, remove_stale_temps

__all__ = [
    "FORMAT",
    "PROJECT_SCHEMA_VERSION",
    "SCHEMA_VERSION",
    "STATE_VERSIONS",
    "Autosaver",
    "check_project_versions",
    "file_checksum",
    "ProjectFileError",
    "ProjectFileVersionError",
    "inspect_project_file",
    "load_project_file",
    "save_project_file",
]

#: Value of ``manifest.json["format"]``.
FORMAT = "fauna_nb.project"
#: Schema version written by this fauna_nb (readers accept 1 .. SCHEMA_VERSION).
SCHEMA_VERSION = 1

#: Version of a project's manifest (``content["project_schema"]``) written by this fauna_nb.
PROJECT_SCHEMA_VERSION = 1
#: part of a project manifest -> newest version of its ``to_state()`` this fauna_nb reads
#: (a part's state dict carries ``"version"``; older files without one are version 1)
STATE_VERSIONS = {
    "skeleton": 1,
    "camera": 1,
    "pipeline": 1,
    "tracks": 1,
    "keypoints": 1,
    "anchors": 1,
    "keyframes": 1,
    "motion": 1,
    "pull_settings": 1,
}

_MANIFEST = "manifest.json"
_ARRAYS = "arrays.npz"


class ProjectFileError(ValueError):
    """A project file is missing, corrupt, truncated or not a fauna_nb project."""


class ProjectFileVersionError(ProjectFileError):
    """A project file uses a schema version this fauna_nb cannot read."""


# ---------------------------------------------------------------------- validation
def _check_json(value, where: str, depth: int = 0):
    """Validate strict-JSON content; return it with tuples as lists."""
    from .json_format import MAX_JSON_DEPTH

    if depth > MAX_JSON_DEPTH - 5:  # the container wraps the content in a few levels
        raise ValueError(
            f"manifest value at {where[:80]}... is nested deeper than {MAX_JSON_DEPTH - 5} "
            "levels; such a file could not be loaded again"
        )
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, int):
        return int(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(
                f"manifest value at {where} is {value!r}; JSON allows finite numbers only"
            )
        return value
    if isinstance(value, (list, tuple)):
        return [_check_json(v, f"{where}[{i}]", depth + 1) for i, v in enumerate(value)]
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"manifest keys must be str, got {k!r} at {where}")
            out[k] = _check_json(v, f"{where}.{k}", depth + 1)
        return out
    if isinstance(value, np.generic):
        return _check_json(value.item(), where, depth)
    raise TypeError(
        f"manifest value at {where} has type {type(value).__name__}; use None, bool, int, "
        "float, str, list or dict (put arrays in `arrays`)"
    )


def _check_arrays(arrays) -> dict[str, np.ndarray]:
    if not isinstance(arrays, Mapping):
        raise TypeError(f"arrays must be a dict of name -> ndarray, got {type(arrays).__name__}")
    out = {}
    for name, a in arrays.items():
        if not isinstance(name, str) or not name:
            raise TypeError(f"array names must be non-empty str, got {name!r}")
        if name.startswith("/") or "\\" in name or ".." in name.split("/") or "\x00" in name:
            raise ValueError(f"array name {name!r} is not a safe relative name")
        arr = np.asarray(a)
        if arr.dtype.hasobject:
            raise TypeError(
                f"array {name!r} has dtype {arr.dtype} (Python objects); only numeric, bool, "
                "string or structured non-object arrays can be saved without pickle"
            )
        out[name] = arr
    return out


def _check_path(path) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, got {type(path).__name__}")
    return Path(path)


def _sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


# ---------------------------------------------------------------------- save
def _encode(manifest: dict, arrays: dict[str, np.ndarray]) -> tuple[bytes, bytes]:
    from fauna_nb import __version__

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    npz = buf.getvalue()
    doc = {
        "format": FORMAT,
        "schema_version": SCHEMA_VERSION,
        "fauna_nb_version": __version__,
        "members": {_ARRAYS: {"sha256": _sha256(npz), "size": len(npz)}},
        "arrays": {k: {"dtype": v.dtype.str if v.dtype.names is None else v.dtype.descr,
                       "shape": list(v.shape)} for k, v in arrays.items()},
        "content": manifest,
    }
    text = json.dumps(doc, indent=1, sort_keys=False, allow_nan=False, ensure_ascii=False)
    return text.encode("utf-8"), npz


def _write_zip(fh, manifest_bytes: bytes, npz: bytes) -> None:
    with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        zf.writestr(_MANIFEST, manifest_bytes)
        zf.writestr(_ARRAYS, npz)


def save_project_file(path, manifest: dict, arrays: dict[str, np.ndarray], *,
                      overwrite: bool = False) -> Path:
    """Write a project file atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Destination file. Its folder must exist.
    manifest : dict
        Strict-JSON description of the project (see the module docstring).
        Returned unchanged by :func:`load_project_file` (tuples as lists).
    arrays : dict of str -> ndarray
        Bulk data; dtype, shape and values come back exactly.
    overwrite : bool
        Replace an existing file (keeping it as ``<name>.bak``); when False
        an existing file raises :class:`FileExistsError`.

    Returns
    -------
    pathlib.Path
        The written path.

    Raises
    ------
    FileExistsError, TypeError, ValueError
        Before anything is written. An ``OSError`` while writing leaves the
        previous file as it was.
    """
    p = _check_path(path)
    if not isinstance(manifest, Mapping):
        raise TypeError(f"manifest must be a dict, got {type(manifest).__name__}")
    content = _check_json(manifest, "manifest")
    arrs = _check_arrays(arrays)
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"folder {folder} does not exist")
    if p.exists() and not overwrite:
        raise FileExistsError(f"{p} exists; pass overwrite=True to replace it (a .bak is kept)")
    if p.exists() and not p.is_file():
        raise IsADirectoryError(f"{p} exists and is not a file")
    manifest_bytes, npz = _encode(content, arrs)
    remove_stale_temps(p)  # orphans of earlier saves that were killed
    fd, tmp = locked_temp(folder, p.name)
    fh = os.fdopen(fd, "wb")
    try:
        _write_zip(fh, manifest_bytes, npz)
        fh.flush()
        os.fsync(fh.fileno())
        _verify(tmp, manifest_bytes, npz)
        if p.exists():
            _keep_backup(p)
        os.replace(tmp, p)
        fsync_dir(folder)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        fh.close()  # releases the lock that marks the temporary file as in use
    return p


def _verify(tmp: Path, manifest_bytes: bytes, npz: bytes) -> None:
    with zipfile.ZipFile(tmp) as zf:
        bad = zf.testzip()
        if bad is not None or zf.read(_MANIFEST) != manifest_bytes or zf.read(_ARRAYS) != npz:
            raise OSError(f"verification of the freshly written {tmp.name} failed")


def _keep_backup(p: Path) -> None:
    bak = p.with_name(p.name + ".bak")
    fd, tmp_name = tempfile.mkstemp(prefix=f".{bak.name}.", suffix=".tmp", dir=p.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    # lock the current file's inode first: the staging link shares it, so a concurrent
    # save's clean-up sees the staging file as in use (see fauna_nb.io._tempfiles)
    lock_fd = lock_file(p)
    try:
        tmp.unlink()
        try:
            os.link(p, tmp)  # cheap and exact; falls back to a copy where links are unsupported
        except OSError:
            shutil.copy2(p, tmp)
            os.close(lock_fd)
            lock_fd = lock_file(tmp)
        os.replace(tmp, bak)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    finally:
        if lock_fd is not None:
            os.close(lock_fd)


# ---------------------------------------------------------------------- load
def _read_members(p: Path) -> tuple[dict, bytes]:
    try:
        return _read_members_unchecked(p)
    except ProjectFileError:
        raise
    except (zipfile.BadZipFile, zlib.error, EOFError, ValueError, KeyError, OSError) as exc:
        if isinstance(exc, (FileNotFoundError, PermissionError)):
            raise
        raise ProjectFileError(f"{p.name} is corrupt or truncated ({exc})") from exc


def _read_members_unchecked(p: Path) -> tuple[dict, bytes]:
    try:
        zf = zipfile.ZipFile(p)
    except zipfile.BadZipFile as exc:
        raise ProjectFileError(
            f"{p.name} is not a valid project file (truncated or corrupt zip: {exc})"
        ) from exc
    with zf:
        names = set(zf.namelist())
        missing = [m for m in (_MANIFEST, _ARRAYS) if m not in names]
        if _MANIFEST in missing:
            raise ProjectFileError(f"{p.name} has no {_MANIFEST}: not a fauna_nb project file")
        try:
            bad = zf.testzip()
        except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
            raise ProjectFileError(f"{p.name} is corrupt or truncated ({exc})") from exc
        if bad is not None:
            raise ProjectFileError(f"{p.name} is corrupt: member {bad!r} fails its CRC check")
        try:
            text = zf.read(_MANIFEST).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ProjectFileError(f"{p.name}: {_MANIFEST} is not UTF-8 ({exc})") from None
        from .json_format import loads_limited

        doc = loads_limited(text, f"{p.name}: {_MANIFEST}", error=ProjectFileError)
        if not isinstance(doc, dict) or doc.get("format") != FORMAT:
            got = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
            raise ProjectFileError(f"{p.name} is not a fauna_nb project file (format {got!r})")
        _check_version(doc, p)
        members = doc.get("members")
        if not isinstance(members, dict) or _ARRAYS not in members:
            raise ProjectFileError(f"{p.name}: manifest lists no members")
        absent = sorted(m for m in members if m not in names)
        if missing or absent:
            raise ProjectFileError(f"{p.name} is missing members {sorted(set(missing + absent))}")
        for m, info in members.items():
            data = zf.read(m)
            if not isinstance(info, dict) or info.get("sha256") != _sha256(data):
                raise ProjectFileError(f"{p.name}: member {m!r} fails its SHA-256 check (corrupt)")
        npz = zf.read(_ARRAYS)
    return doc, npz


def _checked_version(v, newest: int, invalid: str, newer: str) -> int:
    """``v`` if it is an integer version in ``1..newest``; else ``invalid``/``newer`` is raised."""
    if not isinstance(v, int) or isinstance(v, bool) or v < 1:
        raise ProjectFileError(invalid)
    if v > newest:
        raise ProjectFileVersionError(newer)
    return v


def _check_version(doc: dict, p: Path) -> None:
    v = doc.get("schema_version")
    _checked_version(
        v, SCHEMA_VERSION, f"{p.name}: invalid schema_version {v!r}",
        f"{p.name} was written by a newer fauna_nb (schema version {v}, written by fauna_nb "
        f"{doc.get('fauna_nb_version', '?')}); this fauna_nb reads up to version "
        f"{SCHEMA_VERSION}. Upgrade fauna_nb to open it.")


def _part_states(manifest: dict, key: str) -> list:
    value = manifest.get(key)
    entries = value if isinstance(value, list) else [value]
    if key == "anchors":
        entries = [e.get("state") if isinstance(e, dict) else e for e in entries]
    return [e for e in entries if isinstance(e, dict)]


def check_project_versions(manifest: dict, name: str) -> int:
    """The one place where the versions of a project manifest and of its parts are checked.

    Parameters
    ----------
    manifest : dict
        A project manifest (``content`` of the file, see :mod:`fauna_nb.project_io`).
    name : str
        The file's name, for messages.

    Returns
    -------
    int
        The manifest's ``project_schema``.

    Raises
    ------
    ProjectFileError
        Not a project manifest (no ``project_schema``) or a version that is not an integer.
    ProjectFileVersionError
        The manifest or one of its parts (:data:`STATE_VERSIONS`) was written by a
        newer fauna_nb.
    """
    schema = manifest.get("project_schema")
    _checked_version(
        schema, PROJECT_SCHEMA_VERSION,
        f"{name} is not a fauna_nb project file (no project_schema)",
        f"{name} was written by a newer fauna_nb (project schema {schema}; this version "
        f"reads up to {PROJECT_SCHEMA_VERSION}): upgrade fauna_nb to open it")
    for key, newest in STATE_VERSIONS.items():
        for state in _part_states(manifest, key):
            v = state.get("version", 1)
            _checked_version(
                v, newest, f"{name}: manifest [{key!r}] has an invalid version {v!r}",
                f"{name}: its {key} were written by a newer fauna_nb (version {v}; this "
                f"version reads up to {newest}): upgrade fauna_nb to open it")
    return schema


def load_project_file(path) -> tuple[dict, dict[str, np.ndarray]]:
    """Read and validate a project file.

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    manifest : dict
        The caller's manifest as saved (``"content"``).
    arrays : dict of str -> ndarray
        The saved arrays.

    Raises
    ------
    FileNotFoundError
        No file at ``path``.
    ProjectFileVersionError
        Written by a newer fauna_nb (schema version above :data:`SCHEMA_VERSION`).
    ProjectFileError
        Truncated, corrupt (CRC or SHA-256 mismatch), missing members, not a
        project file, or arrays that differ from the manifest's list.
    """
    p = _check_path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no project file at {p}")
    doc, npz = _read_members(p)
    listed = doc.get("arrays")
    if not isinstance(listed, dict):
        raise ProjectFileError(f"{p.name}: manifest has no 'arrays' listing")
    try:
        with np.load(io.BytesIO(npz), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as exc:
        raise ProjectFileError(f"{p.name}: {_ARRAYS} cannot be read ({exc})") from exc
    if set(arrays) != set(listed):
        raise ProjectFileError(
            f"{p.name}: arrays {sorted(arrays)} differ from the manifest's {sorted(listed)}"
        )
    for k, info in listed.items():
        a = arrays[k]
        want = info.get("dtype") if isinstance(info, dict) else None
        got = a.dtype.str if a.dtype.names is None else json.loads(json.dumps(a.dtype.descr))
        if want != got or list(a.shape) != info.get("shape"):
            raise ProjectFileError(
                f"{p.name}: array {k!r} is {got} {list(a.shape)}, manifest says "
                f"{want} {info.get('shape')}"
            )
    content = doc.get("content")
    if not isinstance(content, dict):
        raise ProjectFileError(f"{p.name}: manifest has no 'content' dict")
    return content, arrays


def inspect_project_file(path) -> dict:
    """The container header of a project file, validated, without decoding the arrays.

    Returns
    -------
    dict
        ``format``, ``schema_version``, ``fauna_nb_version``, ``members``
        (SHA-256 and size) and ``arrays`` (dtype and shape per name), e.g. for
        a list of recent projects. Same checks and errors as
        :func:`load_project_file` except the array decoding.
    """
    p = _check_path(path)
    if not p.is_file():
        raise FileNotFoundError(f"no project file at {p}")
    doc, _ = _read_members(p)
    return {k: doc.get(k) for k in ("format", "schema_version", "fauna_nb_version",
                                    "members", "arrays")}


# ---------------------------------------------------------------------- autosave
class Autosaver:
    """Call a save function every ``interval_s`` seconds on a daemon thread.

    Nothing is swallowed: every exception raised by ``save_callable`` is
    recorded in :attr:`errors` (with its time) and :attr:`last_error`, passed
    to ``on_error`` if given, and re-raised by :meth:`check`. Saving goes on
    at the next interval.

    Parameters
    ----------
    save_callable : callable
        Called with no arguments, e.g. ``lambda: project.save(path, overwrite=True)``.
    interval_s : float
        Seconds between saves (> 0).
    on_error : callable, optional
        ``on_error(exc)`` is called from the timer thread after each failure.
    start : bool
        Start the timer now (default); otherwise call :meth:`start`.

    Examples
    --------
    >>> saver = Autosaver(lambda: None, 60.0)   # doctest: +SKIP
    >>> saver.stop()                             # doctest: +SKIP
    """

    def __init__(self, save_callable: Callable[[], object], interval_s: float, *,
                 on_error: Callable[[BaseException], object] | None = None,
                 start: bool = True):
        if not callable(save_callable):
            raise TypeError(f"save_callable must be callable, got {type(save_callable).__name__}")
        if not (isinstance(interval_s, (int, float)) and math.isfinite(interval_s)
                and interval_s > 0):
            raise ValueError(f"interval_s must be a positive number of seconds, got {interval_s!r}")
        if on_error is not None and not callable(on_error):
            raise TypeError("on_error must be callable or None")
        self._save = save_callable
        self.interval_s = float(interval_s)
        self._on_error = on_error
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self.errors: list[tuple[float, BaseException]] = []
        self.n_saves = 0
        self.last_saved: float | None = None
        if start:
            self.start()

    # state ------------------------------------------------------------------
    @property
    def running(self) -> bool:
        """True while the timer thread is alive."""
        return self._thread is not None and self._thread.is_alive()

    @property
    def last_error(self) -> BaseException | None:
        """The most recent exception raised by the save function, or None."""
        return self.errors[-1][1] if self.errors else None

    def check(self) -> None:
        """Re-raise the most recent save error, if any (errors stay recorded)."""
        if self.errors:
            raise RuntimeError(
                f"autosave failed {len(self.errors)} time(s); last error: {self.last_error!r}"
            ) from self.last_error

    # control ----------------------------------------------------------------
    def start(self) -> None:
        """Start the timer thread (no-op if already running)."""
        if self.running:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._loop, name="fauna_nb-autosave", daemon=True)
        self._thread.start()

    def save_now(self) -> bool:
        """Save immediately in the calling thread; returns True on success."""
        with self._lock:
            try:
                self._save()
            except Exception as exc:  # recorded, exposed, reported: not swallowed
                self.errors.append((time.time(), exc))
                if self._on_error is not None:
                    try:
                        self._on_error(exc)
                    except Exception as cb_exc:  # a failing callback is recorded too
                        self.errors.append((time.time(), cb_exc))
                return False
            self.n_saves += 1
            self.last_saved = time.time()
            return True

    def stop(self, *, final_save: bool = False, timeout: float | None = 5.0) -> None:
        """Stop the timer (waiting for a save in progress); optionally save once more."""
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)
        self._thread = None
        if final_save:
            self.save_now()

    def _loop(self) -> None:
        while not self._stop.wait(self.interval_s):
            self.save_now()

    def __enter__(self) -> Autosaver:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def __repr__(self) -> str:
        return (f"Autosaver(interval_s={self.interval_s}, running={self.running}, "
                f"saves={self.n_saves}, errors={len(self.errors)})")


def file_checksum(path: Path, chunk: int = 1 << 20) -> str:
    """SHA-256 of the first and last MiB of a file plus its size (fast for large videos).

    A project records it for its video, to notice when the footage at the recorded path
    is not the one the work was done on.

    For a folder (an image sequence) it hashes the sorted names and sizes of
    its files instead.
    """
    path = Path(path)
    if path.is_dir():
        h = hashlib.sha256()
        for f in sorted(p for p in path.iterdir() if p.is_file()):
            h.update(f"{f.name}:{f.stat().st_size};".encode())
        return "sha256-listing:" + h.hexdigest()
    size = path.stat().st_size
    h = hashlib.sha256(str(size).encode())
    with open(path, "rb") as f:
        h.update(f.read(chunk))
        if size > 2 * chunk:
            f.seek(size - chunk)
            h.update(f.read(chunk))
    return "sha256-ends:" + h.hexdigest()
