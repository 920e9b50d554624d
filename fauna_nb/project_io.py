"""Saving and loading a whole :class:`~fauna_nb.project.Project` as one file.

The file is the container of :mod:`fauna_nb.io.project_file` (a zip of
``manifest.json`` and ``arrays.npz``, checksummed, versioned, written
atomically, no pickle). This module maps a project to and from that
manifest and those arrays:

=====================  ==========================================  ==========================
part                   manifest key                                arrays
=====================  ==========================================  ==========================
video reference        ``video`` (path, checksum, n_frames, fps)   -
preprocessing          ``pipeline`` (``Pipeline.to_state``)        -
skeleton               ``skeleton`` (``Skeleton.to_state``)        -
camera                 ``camera`` (``Camera.to_state``)            -
contours               ``tracks`` (list of states, in order)       ``tracks/<i>/<name>``
keypoints              ``keypoints`` (list of states, in order)    ``keypoints/<i>/<name>``
anchors                ``anchors`` (list of {contour, state})      ``anchors/<i>/<name>``
key frames             ``keyframes``                               ``keyframes/<name>``
pulled motion          ``motion`` or null                          ``motion/rotations`` ...
occlusion masks        ``hidden`` (contour names, in order)        ``hidden/<i>``
pull settings          ``pull_settings`` or null                   ``pull_settings/<name>``
studio view            ``view`` (when a view is open)              -
residuals              -                                           ``residuals``
provenance, name       ``provenance``, ``name``                    -
=====================  ==========================================  ==========================

The skeleton, camera and pipeline (:data:`BUILD_PARTS`) are read first (the
Project is built from them); every other part is an entry of :data:`PARTS`, saved
and loaded by one loop. Each saved type has ``to_state() -> (meta, arrays)`` and
``from_state(meta, arrays)``; versions (of the manifest and of every part) are
checked in one place, :func:`fauna_nb.io.project_file.check_project_versions`.
To save a new part, give its type that protocol and add it to :data:`PARTS`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .capture.anchors import Anchors
from .capture.camera import Camera
from .capture.keyframes import KeyFrames
from .capture.pull_settings import PullSettings
from .contours.contour_track import ContourTrack
from .contours.keypoints import KeypointTrack
from .image import Pipeline
from .io.project_file import PROJECT_SCHEMA_VERSION as SCHEMA_VERSION
from .io.project_file import (
    ProjectFileError,
    check_project_versions,
    load_project_file,
    save_project_file,
)
from .model.motion import Motion
from .model.skeleton import Skeleton

__all__ = ["PARTS", "load_project", "project_from_state", "project_to_state", "save_project",
           "SCHEMA_VERSION"]

_NUMBER = (int, float)
_OPT = type(None)
# key -> allowed types of the manifest's top-level values (checked before anything is built)
_SCHEMA: dict[str, tuple] = {
    "project_schema": (int,),
    "name": (str,),
    "video": (dict,),
    "pipeline": (dict,),
    "skeleton": (dict,),
    "camera": (dict,),
    "tracks": (list,),
    "keypoints": (list,),
    "anchors": (list,),
    "keyframes": (dict, _OPT),
    "motion": (dict, _OPT),
    "pull_settings": (dict, _OPT),
    "hidden": (list,),
    "provenance": (list,),
    "view": (dict,),
}
_OPTIONAL = {"name", "keypoints", "pull_settings", "hidden", "provenance", "view"}
_VIDEO = {"n_frames": (int,), "fps": (*_NUMBER, _OPT), "path": (str, _OPT),
          "checksum": (str, _OPT)}
_TRACK = {"name": (str,), "closed": (bool,), "n_frames": (int,), "n_points": (int,)}
_VIEW = {"frame": (int,), "selected": (str, _OPT), "joint": (str, _OPT), "mode": (str,),
         "layer": (str,)}


def _kind(types: tuple) -> str:
    names = {dict: "an object", list: "a list", str: "a string", int: "an integer",
             float: "a number", _OPT: "null"}
    return " or ".join(dict.fromkeys(names.get(t, t.__name__) for t in types))


def _is(value, types: tuple) -> bool:
    if isinstance(value, bool):
        return bool in types
    return isinstance(value, types)


def _check_fields(d: dict, spec: dict, where: str, name: str, optional=()) -> None:
    for key, types in spec.items():
        if key not in d:
            if key in optional:
                continue
            raise ProjectFileError(f"{name}: manifest {where} lacks the key {key!r}")
        if not _is(d[key], types):
            got = "null" if d[key] is None else type(d[key]).__name__
            raise ProjectFileError(
                f"{name}: manifest {where}[{key!r}] must be {_kind(types)}, got {got}"
            )


def _check_manifest(manifest: dict, arrays: dict, name: str) -> None:
    """Schema check of a project manifest before anything is built from it.

    Raises
    ------
    ProjectFileError
        A missing key, a null or a wrong type where the loader needs a value,
        or an array the manifest refers to that is not in the file.
    """
    if not isinstance(manifest, dict):
        raise ProjectFileError(f"{name}: the project manifest must be an object")
    check_project_versions(manifest, name)
    _check_fields(manifest, _SCHEMA, "", name, optional=_OPTIONAL)
    _check_fields(manifest["video"], _VIDEO, "['video']", name, optional={"path", "checksum",
                                                                           "fps"})
    if "view" in manifest:
        _check_fields(manifest["view"], _VIEW, "['view']", name, optional=set(_VIEW))
    for i, t in enumerate(manifest["tracks"]):
        if not isinstance(t, dict):
            raise ProjectFileError(f"{name}: manifest ['tracks'][{i}] must be an object")
        _check_fields(t, _TRACK, f"['tracks'][{i}]", name, optional={"closed"})
    for i, k in enumerate(manifest.get("keypoints", [])):
        if not isinstance(k, dict):
            raise ProjectFileError(f"{name}: manifest ['keypoints'][{i}] must be an object")
    for i, a in enumerate(manifest["anchors"]):
        if not isinstance(a, dict):
            raise ProjectFileError(f"{name}: manifest ['anchors'][{i}] must be an object")
        _check_fields(a, {"contour": (str,), "state": (dict,)}, f"['anchors'][{i}]", name)
    hidden = manifest.get("hidden", [])
    for i, h in enumerate(hidden):
        if not isinstance(h, str):
            raise ProjectFileError(f"{name}: manifest ['hidden'][{i}] must be a string")
        if f"hidden/{i}" not in arrays:
            raise ProjectFileError(f"{name}: array 'hidden/{i}' (mask of {h!r}) is missing")
    if manifest["motion"] is not None:
        _check_fields(manifest["motion"], {"fps": _NUMBER}, "['motion']", name)
        for k in ("motion/rotations", "motion/root_translation"):
            if k not in arrays:
                raise ProjectFileError(f"{name}: the manifest lists a motion but {k!r} is missing")


class _part:
    """Context manager: a malformed part of a project becomes a ProjectFileError naming it."""

    def __init__(self, name: str, what: str):
        self.name, self.what = name, what

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc is None or isinstance(exc, (ProjectFileError, OSError)):
            return False
        if isinstance(exc, (KeyError, TypeError, AttributeError, ValueError, IndexError,
                            RecursionError)):
            raise ProjectFileError(
                f"{self.name}: {self.what} in the project file is malformed "
                f"({type(exc).__name__}: {exc})"
            ) from exc
        return False


def _prefixed(prefix: str, arrays: dict) -> dict:
    return {f"{prefix}/{k}": np.asarray(v) for k, v in arrays.items()}


def _unprefixed(prefix: str, arrays: dict) -> dict:
    p = prefix + "/"
    return {k[len(p) :]: v for k, v in arrays.items() if k.startswith(p)}


class _Part(NamedTuple):
    """One saved part of a project: its manifest key (also its arrays' prefix) and codec.

    ``dump(project)`` gives ``(meta, arrays)`` (``meta`` None: the part is empty);
    ``load(project, meta, arrays, name)`` puts the part back into a built project
    (``arrays`` without the prefix; ``name`` is the file's, for messages).
    """

    key: str
    dump: Callable
    load: Callable


def _named(attr: str, cls: type, what: str) -> _Part:
    """A dict ``project.<attr>`` of named objects with ``to_state``, saved as a list."""

    def dump(project):
        metas, arrays = [], {}
        for i, obj in enumerate(getattr(project, attr).values()):
            meta, arr = obj.to_state()
            metas.append(meta)
            arrays.update(_prefixed(str(i), arr))
        return metas, arrays

    def load(project, metas, arrays, name):
        for i, meta in enumerate(metas or []):
            with _part(name, f"{what} {i}"):
                obj = cls.from_state(meta, _unprefixed(str(i), arrays))
            getattr(project, attr)[obj.name] = obj

    return _Part(attr, dump, load)


def _single(attr: str, cls: type, what: str) -> _Part:
    """One object ``project.<attr>`` (or None) with ``to_state``."""

    def dump(project):
        obj = getattr(project, attr)
        return (None, {}) if obj is None else obj.to_state()

    def load(project, meta, arrays, name):
        if meta is not None:
            with _part(name, what):
                setattr(project, attr, cls.from_state(meta, arrays))

    return _Part(attr, dump, load)


def _dump_anchors(project):
    metas, arrays = [], {}
    for i, (contour, anchors) in enumerate(project.anchors.items()):
        meta, arr = anchors.to_state()
        metas.append({"contour": contour, "state": meta})
        arrays.update(_prefixed(str(i), arr))
    return metas, arrays


def _load_anchors(project, entries, arrays, name):
    for i, entry in enumerate(entries):
        with _part(name, f"anchors {i} ({entry['contour']!r})"):
            project.anchors[entry["contour"]] = Anchors.from_state(
                entry["state"], _unprefixed(str(i), arrays))


def _dump_hidden(project):
    names = list(project.hidden)
    return names, {str(i): np.asarray(project.hidden[n], bool) for i, n in enumerate(names)}


def _load_hidden(project, names, arrays, name):
    project.hidden = {h: arrays[str(i)] for i, h in enumerate(names or [])}


def _dump_view(project):
    view = getattr(project, "_view", None)  # the widgets' shared view, when one is open
    return (None, {}) if view is None else view.to_state()


def _load_view(project, meta, arrays, name):
    if meta is not None:  # where the studio was: restored into the shared view
        from .view import shared_view

        with _part(name, "the view state"):
            shared_view(project).restore(meta, arrays)


#: the parts the project is built from: (manifest key and ``Project`` argument, type, what)
BUILD_PARTS = (
    ("skeleton", Skeleton, "the skeleton"),
    ("camera", Camera, "the camera"),
    ("pipeline", Pipeline, "the preprocessing pipeline"),
)

#: the parts saved after the project is built, in order (see the module's table)
PARTS = (
    _named("tracks", ContourTrack, "contour track"),
    _named("keypoints", KeypointTrack, "keypoint track"),
    _Part("anchors", _dump_anchors, _load_anchors),
    _single("keyframes", KeyFrames, "the key frames"),
    _single("motion", Motion, "the motion"),
    _Part("hidden", _dump_hidden, _load_hidden),
    _single("pull_settings", PullSettings, "the pull settings"),
    _Part("view", _dump_view, _load_view),
)


def project_to_state(project) -> tuple[dict, dict]:
    """A project as a JSON-safe manifest and a dict of numpy arrays."""
    manifest = {
        "project_schema": SCHEMA_VERSION,
        "name": project.name,
        "video": project.video_reference(),
        "provenance": list(project.provenance),
    }
    arrays: dict[str, np.ndarray] = {}
    for key, _, _ in BUILD_PARTS:
        manifest[key], arr = getattr(project, key).to_state()
        arrays.update(_prefixed(key, arr))
    for part in PARTS:
        meta, arr = part.dump(project)
        if meta is None and part.key == "view":
            continue  # no view was open: none is saved
        manifest[part.key] = meta
        arrays.update(_prefixed(part.key, arr))
    if project.residuals is not None:
        arrays["residuals"] = np.asarray(project.residuals, float)
    return manifest, arrays


def save_project(project, path, *, overwrite: bool = False) -> Path:
    """Write ``project`` to ``path`` atomically (``fauna_nb.io.project_file`` container).

    Raises
    ------
    FileExistsError
        When ``path`` exists and ``overwrite`` is False.
    """
    manifest, arrays = project_to_state(project)
    return save_project_file(path, manifest, arrays, overwrite=overwrite)


def load_project(path, *, video=None, project_class):
    """Read a project file.

    Parameters
    ----------
    path : str or Path
    video : VideoSource, path or array, optional
        The footage, when it moved since the file was written. By default the
        recorded path is opened (relative paths are tried next to the file
        too) and its checksum compared with the recorded one.
    project_class : type
        The class to build (:class:`fauna_nb.project.Project` or a subclass;
        ``Project.load`` passes itself: this module sits below ``project.py``
        and never imports it).

    Raises
    ------
    ProjectFileError
        (a ``ValueError``) Corrupt, truncated or newer-schema files, and
        manifests with a missing key, a null or a wrong type, or a malformed
        part (the message names the file and the part); nothing is changed.
    ValueError
        The video differs from the recorded one (checksum, frame count).
    FileNotFoundError
        The recorded video cannot be found and ``video`` was not given.
    """

    path = Path(path)
    manifest, arrays = load_project_file(path)
    return project_from_state(manifest, arrays, path=path, video=video,
                              project_class=project_class)


def project_from_state(manifest: dict, arrays: dict, *, path, video=None, project_class):
    """Build a project from a loaded manifest and its arrays (the second half of loading).

    Parameters
    ----------
    manifest, arrays
        As returned by :func:`fauna_nb.io.project_file.load_project_file`.
    path : str or Path
        The project file (for messages and to find a video recorded with a
        relative path).
    video, project_class
        As for :func:`load_project`.

    Raises
    ------
    ProjectFileError
        The manifest fails its schema check or a part is malformed.
    """
    from .io.project_file import file_checksum

    path = Path(path)
    name = path.name
    _check_manifest(manifest, arrays, name)
    ref = manifest["video"]
    if video is None:
        if not ref.get("path"):
            raise FileNotFoundError(
                f"{path} records no video path (it was made from an in-memory array): pass "
                "video=... to load_project"
            )
        candidates = [Path(ref["path"]), path.parent / Path(ref["path"]).name]
        found = next((c for c in candidates if c.exists()), None)
        if found is None:
            raise FileNotFoundError(
                f"the project's video {ref['path']!r} was not found (also looked next to "
                f"{path.name}): pass video=... to load_project"
            )
        if ref.get("checksum") and file_checksum(found) != ref["checksum"]:
            raise ValueError(
                f"the video at {found} differs from the one the project was made with "
                "(checksum mismatch): pass video=... explicitly to use it anyway"
            )
        video = found
    built = {}
    for key, cls, what in BUILD_PARTS:
        with _part(name, what):
            built[key] = cls.from_state(manifest[key], _unprefixed(key, arrays))
    with _part(name, "the project (pipeline, skeleton, camera and video settings)"):
        project = project_class(video, **built, fps=ref.get("fps"),
                                name=manifest.get("name", "project"))
    if len(project.video) != ref["n_frames"]:
        raise ProjectFileError(
            f"{name}: the video has {len(project.video)} frames, the project expects "
            f"{ref['n_frames']}"
        )
    for part in PARTS:
        if part.key in manifest:
            part.load(project, manifest[part.key], _unprefixed(part.key, arrays), name)
    if "residuals" in arrays:
        project.residuals = arrays["residuals"]
    project.provenance = list(manifest.get("provenance", []))
    return project
