"""Skeletons and motions as JSON documents (no pickle), with an exact round trip.

Layouts
-------
Skeleton::

    {"format": "fauna_nb.skeleton", "version": 1,
     "name": str, "euler_sequence": "XYZ",
     "metadata": {...},                       # encoded, see below
     "segments": [{"name": str, "parent": str | null,
                   "rest_translation": [x, y, z],   # metres, parent frame
                   "rest_rotation": [a, b, c],      # radians, euler_sequence
                   "length": float, "group": str,
                   "volume": null | {"shape", "radius_x", "radius_y", "start", "end"},
                   "limits": null | {"class": "module.Class", "data": {...}}},
                  ...]}                       # topological order

Motion::

    {"format": "fauna_nb.motion", "version": 1, "fps": float,
     "n_frames": int, "n_segments": int,
     "segment_names": [str, ...] | null,
     "rotations": [[[a, b, c], ...], ...],    # (n_frames, n_segments, 3), radians
     "root_translation": [[x, y, z], ...]}    # (n_frames, 3), metres

Floats are written by :mod:`json` with ``repr``, which round-trips float64
exactly. The files are strict JSON: non-finite numbers are not written as
``NaN`` literals. In arrays (motions, ndarray metadata) a NaN becomes
``null``; infinities are refused. Metadata values may be ``None``, bool, int,
float, str, lists, tuples, dicts with string keys and numeric or boolean
numpy arrays; tuples, arrays and non-finite floats are tagged
(``{"__tuple__": [...]}``, ``{"__ndarray__": [...], "dtype": "float64"}``,
``{"__float__": "nan"}``) so that they come back as they went in. NumPy
scalars come back as Python scalars.

Joint limits are saved if the object has ``to_dict()``; they are restored with
``from_dict`` of the recorded class, which must live in a ``fauna_nb`` module
(nothing else is imported), or of a class passed in ``limit_classes``.

Files are written atomically: to a temporary file in the same folder, then
moved over the target with :func:`os.replace`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from fauna_nb.model import _jsonsafe as js
from fauna_nb.model.motion import Motion
from fauna_nb.model.skeleton import STATE_FORMAT, Skeleton
from fauna_nb.model.validation import check_motion, check_skeleton

from ._tempfiles import locked_temp, remove_stale_temps

__all__ = [
    "JSONFormatError",
    "MAX_JSON_DEPTH",
    "load_motion",
    "load_skeleton",
    "motion_from_dict",
    "motion_to_dict",
    "save_motion",
    "save_skeleton",
    "skeleton_from_dict",
    "skeleton_to_dict",
]

SKELETON_FORMAT = STATE_FORMAT
MOTION_FORMAT = "fauna_nb.motion"
VERSION = 1


# ---------------------------------------------------------------------------- files
def _atomic_write_text(path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` via a temporary file and :func:`os.replace`."""
    target = Path(os.fspath(path))
    folder = target.parent if str(target.parent) else Path(".")
    if not folder.is_dir():
        raise FileNotFoundError(f"folder {str(folder)!r} does not exist (writing {target.name!r})")
    if target.exists():
        mode = target.stat().st_mode & 0o777
    else:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    remove_stale_temps(target)  # orphans of earlier saves that were killed
    fd, tmp = locked_temp(folder, target.name)
    fh = os.fdopen(fd, "w", encoding="utf-8", newline="\n")
    try:
        os.chmod(tmp, mode)  # mkstemp makes 0600 files; keep the usual permissions
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    finally:
        fh.close()  # releases the lock that marks the temporary file as in use
    return target


#: Deepest nesting of lists/objects a loaded JSON document may have.
MAX_JSON_DEPTH = 100


class JSONFormatError(ValueError):
    """A fauna_nb JSON file is malformed: the message names the file and what was expected."""


def json_depth(text: str) -> int:
    """Deepest nesting of ``[`` / ``{`` in a JSON text (strings skipped), without parsing it."""
    import re

    stripped = re.sub(r'"(?:[^"\\]|\\.)*"', '""', text)
    raw = np.frombuffer(stripped.encode("utf-8", errors="replace"), dtype=np.uint8)
    step = np.zeros(len(raw), dtype=np.int64)
    step[(raw == ord("[")) | (raw == ord("{"))] = 1
    step[(raw == ord("]")) | (raw == ord("}"))] = -1
    return int(np.cumsum(step).max(initial=0))


def loads_limited(text: str, name: str, *, max_depth: int = MAX_JSON_DEPTH,
                  error: type = None):
    """``json.loads`` with a nesting limit; errors as ``error(f"{name}: ...")``."""
    error = JSONFormatError if error is None else error
    depth = json_depth(text)
    if depth > max_depth:
        raise error(f"{name}: JSON nested {depth} levels deep; at most {max_depth} allowed")
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError) as exc:
        raise error(f"{name}: not valid JSON ({exc})") from None


def read_utf8(p: Path, error=ValueError) -> str:
    """The text of file ``p``; not UTF-8 raises ``error`` naming the file and the byte."""
    raw = p.read_bytes()
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            f"{p.name}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})"
        ) from None


def _load_json(path) -> dict:
    p = Path(os.fspath(path))
    doc = loads_limited(read_utf8(p, JSONFormatError), p.name)
    if not isinstance(doc, dict):
        raise JSONFormatError(f"{p.name}: expected a JSON object, got {type(doc).__name__}")
    return doc


def _from_file(path, build):
    """Run ``build(doc)`` on a loaded document; malformed content -> JSONFormatError(file)."""
    p = Path(os.fspath(path))
    doc = _load_json(p)
    try:
        return build(doc)
    except JSONFormatError:
        raise
    except (ValueError, TypeError, KeyError, IndexError, AttributeError, RecursionError) as exc:
        raise JSONFormatError(f"{p.name}: {exc}") from None


def _check_header(d, fmt: str) -> None:
    if not isinstance(d, Mapping):
        raise TypeError(f"expected a dict for {fmt!r}, got {type(d).__name__}")
    got = d.get("format")
    if got != fmt:
        raise ValueError(f"expected format {fmt!r}, got {got!r}")
    version = d.get("version")
    if version != VERSION:
        raise ValueError(
            f"unsupported {fmt} version {version!r}; this fauna_nb reads version {VERSION}"
        )


# ---------------------------------------------------------------------------- skeleton
def skeleton_to_dict(skeleton: Skeleton) -> dict:
    """A JSON-compatible dict of a skeleton (layout in the module docstring).

    The same as ``skeleton.to_state()[0]`` (:meth:`Skeleton.to_state`), after the check.
    """
    check_skeleton(skeleton)
    return skeleton.to_state()[0]


def skeleton_from_dict(d: Mapping, *, limit_classes: Mapping[str, type] | None = None) -> Skeleton:
    """Rebuild a skeleton from :func:`skeleton_to_dict` output.

    Parameters
    ----------
    d : dict
        The document.
    limit_classes : mapping, optional
        Extra joint-limit classes by qualified or plain class name (for limits
        defined outside fauna_nb).

    Raises
    ------
    ValueError
        Wrong format or version, missing keys, wrong shapes, or an invalid
        skeleton (the model's own validation).
    """
    _check_header(d, SKELETON_FORMAT)
    return Skeleton.from_state(d, limit_classes=limit_classes)


# ---------------------------------------------------------------------------- motion
def motion_to_dict(motion: Motion, skeleton: Skeleton | None = None) -> dict:
    """A JSON-compatible dict of a motion.

    Parameters
    ----------
    motion : Motion
    skeleton : Skeleton, optional
        If given, its segment names are recorded (and the segment count is
        checked), so that loading can verify the motion belongs to a skeleton.
    """
    if not isinstance(motion, Motion):
        raise TypeError(f"expected a Motion, got {type(motion).__name__}")
    names = None
    if skeleton is not None:
        check_motion(skeleton, motion)
        names = skeleton.names
    return {
        "format": MOTION_FORMAT,
        "version": VERSION,
        "fps": motion.fps,
        "n_frames": motion.n_frames,
        "n_segments": motion.n_segments,
        "segment_names": names,
        "rotations": js.array_to_list(motion.rotations, "motion rotations"),
        "root_translation": js.array_to_list(motion.root_translation, "motion root_translation"),
    }


def motion_from_dict(d: Mapping, skeleton: Skeleton | None = None) -> Motion:
    """Rebuild a motion from :func:`motion_to_dict` output.

    Parameters
    ----------
    d : dict
    skeleton : Skeleton, optional
        Checked against the recorded segment count (and names, if recorded).
    """
    _check_header(d, MOTION_FORMAT)
    nf = js.require(d, "n_frames", "motion")
    ns = js.require(d, "n_segments", "motion")
    if not (isinstance(nf, int) and isinstance(ns, int) and nf >= 0 and ns >= 0):
        raise ValueError(
            f"motion: n_frames and n_segments must be integers >= 0, got {nf!r}, {ns!r}"
        )
    rot_raw = js.require(d, "rotations", "motion")
    rot = js.float_array(rot_raw, (nf, ns, 3), "motion rotations") if nf else np.zeros((0, ns, 3))
    trans_raw = js.require(d, "root_translation", "motion")
    trans = (js.float_array(trans_raw, (nf, 3), "motion root_translation") if nf
             else np.zeros((0, 3)))
    names = d.get("segment_names")
    if skeleton is not None:
        if skeleton.n_segments != ns:
            raise ValueError(
                f"motion has {ns} segments, skeleton {skeleton.name!r} has {skeleton.n_segments}"
            )
        if names is not None and list(names) != skeleton.names:
            raise ValueError(f"motion segment names do not match skeleton {skeleton.name!r}")
    return Motion(rot, trans, float(js.require(d, "fps", "motion")))


# ---------------------------------------------------------------------------- paths
def _dump(doc: dict) -> str:
    return json.dumps(doc, allow_nan=False, indent=1) + "\n"


def save_skeleton(path, skeleton: Skeleton) -> Path:
    """Save a skeleton as JSON (atomic; an existing file is replaced).

    Parameters
    ----------
    path : str or os.PathLike
        Destination file.
    skeleton : Skeleton

    Returns
    -------
    Path
        The written file.
    """
    return _atomic_write_text(path, _dump(skeleton_to_dict(skeleton)))


def load_skeleton(path, *, limit_classes: Mapping[str, type] | None = None) -> Skeleton:
    """Load a skeleton saved by :func:`save_skeleton`.

    Parameters
    ----------
    path : str or os.PathLike
    limit_classes : mapping str -> type, optional
        Extra joint-limit classes by qualified name, as for :func:`skeleton_from_dict`.

    Returns
    -------
    Skeleton
    """
    return _from_file(path, lambda d: skeleton_from_dict(d, limit_classes=limit_classes))


def save_motion(path, motion: Motion, skeleton: Skeleton | None = None) -> Path:
    """Save a motion as JSON (atomic; an existing file is replaced).

    Parameters
    ----------
    path : str or os.PathLike
        Destination file.
    motion : Motion
        Rotations ``(n_frames, n_segments, 3)`` radians, root translation
        ``(n_frames, 3)`` metres.
    skeleton : Skeleton, optional
        If given, checked against the motion and its segment names recorded.

    Returns
    -------
    Path
        The written file.
    """
    return _atomic_write_text(path, json.dumps(motion_to_dict(motion, skeleton), allow_nan=False))


def load_motion(path, skeleton: Skeleton | None = None) -> Motion:
    """Load a motion saved by :func:`save_motion`.

    Parameters
    ----------
    path : str or os.PathLike
    skeleton : Skeleton, optional
        Checked against the recorded segment count (and names, if recorded).

    Returns
    -------
    Motion
    """
    return _from_file(path, lambda d: motion_from_dict(d, skeleton))
