"""Saving and loading a whole :class:`~fauna_nb.project.Project` as one file.

The file is the container of :mod:`fauna_nb.io.project_file` (a zip of
``manifest.json`` and ``arrays.npz``, checksummed, versioned, written
atomically, no pickle). This module maps a project to and from that
manifest and those arrays:

=====================  ==========================================  ==========================
part                   manifest key                                arrays
=====================  ==========================================  ==========================
video reference        ``video`` (path, checksum, n_frames, fps)   -
preprocessing          ``pipeline`` (its JSON dict)                -
skeleton               ``skeleton`` (fauna_nb.io.json_format)      -
camera                 ``camera``                                  -
contours               ``tracks`` (list of metadata, in order)     ``tracks/<i>/<name>``
anchors                ``anchors`` (list of {contour, state})      ``anchors/<i>/<name>``
occlusion masks        ``hidden`` (contour names, in order)        ``hidden/<i>``
key frames             ``keyframes``                               ``keyframes/<name>``
pulled motion          ``motion`` (fps) or null                    ``motion/rotations`` ...
residuals              -                                           ``residuals``
view and provenance    ``view``, ``provenance``, ``name``          -
=====================  ==========================================  ==========================
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .io.project_file import ProjectFileError, load_project_file, save_project_file

__all__ = ["load_project", "project_from_state", "project_to_state", "save_project",
           "SCHEMA_VERSION"]

SCHEMA_VERSION = 1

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
    schema = manifest.get("project_schema")
    if not isinstance(schema, int) or isinstance(schema, bool):
        raise ProjectFileError(f"{name} is not a fauna_nb project file (no project_schema)")
    if schema > SCHEMA_VERSION:
        raise ProjectFileError(
            f"{name} was written by a newer fauna_nb (project schema {schema}; this version "
            f"reads up to {SCHEMA_VERSION}): upgrade fauna_nb to open it"
        )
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


def project_to_state(project) -> tuple[dict, dict]:
    """A project as a JSON-safe manifest and a dict of numpy arrays."""
    from .io.json_format import skeleton_to_dict

    arrays: dict[str, np.ndarray] = {}
    tracks_meta = []
    for i, track in enumerate(project.tracks.values()):
        meta, arr = track.to_state()
        tracks_meta.append(meta)
        arrays.update(_prefixed(f"tracks/{i}", arr))
    keypoints_meta = []
    for i, kp in enumerate(getattr(project, "keypoints", {}).values()):
        meta, arr = kp.to_state()
        keypoints_meta.append(meta)
        arrays.update(_prefixed(f"keypoints/{i}", arr))
    anchors_meta = []
    for i, (name, anchors) in enumerate(project.anchors.items()):
        meta, arr = anchors.to_state()
        anchors_meta.append({"contour": name, "state": meta})
        arrays.update(_prefixed(f"anchors/{i}", arr))
    keyframes_meta = None
    if project.keyframes is not None:
        keyframes_meta, arr = project.keyframes.to_state()
        arrays.update(_prefixed("keyframes", arr))
    motion_meta = None
    if project.motion is not None:
        motion_meta = {"fps": project.motion.fps}
        arrays["motion/rotations"] = project.motion.rotations
        arrays["motion/root_translation"] = project.motion.root_translation
    if project.residuals is not None:
        arrays["residuals"] = np.asarray(project.residuals, float)
    hidden_names = list(project.hidden)
    for i, name in enumerate(hidden_names):
        arrays[f"hidden/{i}"] = np.asarray(project.hidden[name], bool)
    settings_meta = None
    if project.pull_settings is not None:
        settings_meta, arr = project.pull_settings.to_state()
        arrays.update(_prefixed("pull_settings", arr))
    manifest = {
        "project_schema": SCHEMA_VERSION,
        "name": project.name,
        "video": project.video_reference(),
        "pipeline": project.pipeline.to_dict(),
        "skeleton": skeleton_to_dict(project.skeleton),
        "camera": project.camera.to_dict(),
        "tracks": tracks_meta,
        "keypoints": keypoints_meta,
        "anchors": anchors_meta,
        "keyframes": keyframes_meta,
        "motion": motion_meta,
        "pull_settings": settings_meta,
        "hidden": hidden_names,
        "provenance": list(project.provenance),
    }
    view = getattr(project, "_view", None)  # the widgets' shared view, when one is open
    if view is not None:
        manifest["view"] = view.to_state()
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
    from .capture.anchors import Anchors
    from .capture.camera import camera_from_dict
    from .capture.keyframes import KeyFrames
    from .contours import ContourTrack
    from .image import Pipeline
    from .io.json_format import skeleton_from_dict
    from .io.project_file import file_checksum
    from .model.motion import Motion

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
    with _part(name, "the skeleton"):
        skeleton = skeleton_from_dict(manifest["skeleton"])
    with _part(name, "the camera"):
        camera = camera_from_dict(manifest["camera"])
    with _part(name, "the preprocessing pipeline"):
        pipeline = Pipeline.from_dict(manifest["pipeline"])
    with _part(name, "the project (pipeline, skeleton, camera and video settings)"):
        project = project_class(
            video,
            skeleton=skeleton,
            camera=camera,
            pipeline=pipeline,
            fps=ref.get("fps"),
            name=manifest.get("name", "project"),
        )
    if len(project.video) != ref["n_frames"]:
        raise ProjectFileError(
            f"{name}: the video has {len(project.video)} frames, the project expects "
            f"{ref['n_frames']}"
        )
    for i, meta in enumerate(manifest["tracks"]):
        with _part(name, f"contour track {i}"):
            track = ContourTrack.from_state(meta, _unprefixed(f"tracks/{i}", arrays))
        project.tracks[track.name] = track
    if manifest.get("keypoints"):
        from .contours.keypoints import KeypointTrack

        for i, meta in enumerate(manifest["keypoints"]):
            with _part(name, f"keypoint track {i}"):
                kp = KeypointTrack.from_state(meta, _unprefixed(f"keypoints/{i}", arrays))
            project.keypoints[kp.name] = kp
    for i, entry in enumerate(manifest["anchors"]):
        with _part(name, f"anchors {i} ({entry['contour']!r})"):
            project.anchors[entry["contour"]] = Anchors.from_state(
                entry["state"], _unprefixed(f"anchors/{i}", arrays)
            )
    if manifest["keyframes"] is not None:
        with _part(name, "the key frames"):
            project.keyframes = KeyFrames.from_state(
                manifest["keyframes"], _unprefixed("keyframes", arrays)
            )
    if manifest["motion"] is not None:
        with _part(name, "the motion"):
            project.motion = Motion(
                arrays["motion/rotations"], arrays["motion/root_translation"],
                manifest["motion"]["fps"],
            )
    if "residuals" in arrays:
        project.residuals = arrays["residuals"]
    project.hidden = {
        h: arrays[f"hidden/{i}"] for i, h in enumerate(manifest.get("hidden", []))
    }
    if manifest.get("pull_settings") is not None:
        from .capture.pull_settings import PullSettings

        with _part(name, "the pull settings"):
            project.pull_settings = PullSettings.from_state(
                manifest["pull_settings"], _unprefixed("pull_settings", arrays)
            )
    project.provenance = list(manifest.get("provenance", []))
    if "view" in manifest:  # where the studio was: restored into the shared view
        from .view import shared_view

        with _part(name, "the view state"):
            shared_view(project).restore(manifest["view"])
    return project
