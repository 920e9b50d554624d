"""Exchange with `movement <https://movement.neuroinformatics.dev>`_ poses datasets.

``movement`` keeps pose tracks in an :class:`xarray.Dataset` with a
``position`` variable of dims ``(time, space, keypoints, individuals)``, a
``confidence`` variable of dims ``(time, keypoints, individuals)``, and
attrs ``source_software``, ``ds_type = "poses"``, ``fps`` and ``time_unit``
(``"seconds"`` when the frame rate is known, else ``"frames"``).

:func:`to_movement` builds such a dataset from fauna_nb's 2D tracks
(DeepLabCut keypoints, contour vertices) or from the 3D joint and landmark
positions of a motion, so movement's kinematics and plots run on them;
:func:`from_movement` turns any 2D poses dataset movement can load back into
:class:`~fauna_nb.io.dlc.DLCTracks` for the pull, and
:func:`points_from_movement` a 3D one into a
:class:`~fauna_nb.motion.PointSeries` for :func:`fauna_nb.motion.compare`.

Only ``xarray`` is needed (the ``movement`` extra installs it, with
movement); movement itself is never imported here.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["from_movement", "points_from_movement", "to_movement"]

_DIMS = ("time", "space", "keypoints", "individuals")


def _xarray():
    try:
        import xarray as xr
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError(
            "movement datasets need xarray: pip install 'fauna_nb[movement]'"
        ) from exc
    return xr


def _one_source(obj, skeleton, points: str):
    """(names, positions (F, K, D), confidence (F, K), fps) of one individual."""
    from fauna_nb.contours import ContourTrack
    from fauna_nb.model import Motion

    from .dlc import DLCTracks

    if isinstance(obj, DLCTracks):
        conf = obj.likelihood.copy()
        return list(obj.bodyparts), obj.points.copy(), conf, obj.fps
    if isinstance(obj, ContourTrack):
        obj = [obj]
    if isinstance(obj, (list, tuple)) and obj and all(isinstance(t, ContourTrack) for t in obj):
        names, pts = [], []
        n = obj[0].points.shape[0]
        for t in obj:
            if t.points.shape[0] != n:
                raise ValueError("contour tracks must cover the same number of frames")
            names += [f"{t.name}_{i}" for i in range(t.points.shape[1])]
            pts.append(t.points)
        pos = np.concatenate(pts, axis=1) if pts else np.zeros((n, 0, 2))
        conf = np.where(np.isfinite(pos).all(axis=2), 1.0, np.nan)
        return names, pos, conf, None
    if isinstance(obj, Motion):
        if skeleton is None:
            raise ValueError("a Motion needs its skeleton: to_movement(motion, skeleton=...)")
        from fauna_nb.motion.comparison import point_series

        if points not in ("joints", "landmarks", "all"):
            raise ValueError(f"points must be 'joints', 'landmarks' or 'all', got {points!r}")
        meta = skeleton.metadata if isinstance(skeleton.metadata, Mapping) else {}
        if points == "all":
            kinds = ("joints", "landmarks") if meta.get("landmarks") else ("joints",)
        else:
            kinds = (points,)
        names, pos = [], []
        for k in kinds:
            ps = point_series(obj, skeleton, points=k)
            names += ps.names
            pos.append(ps.positions)
        pos = np.concatenate(pos, axis=1)
        conf = np.where(np.isfinite(pos).all(axis=2), 1.0, np.nan)
        return names, pos, conf, obj.fps
    if isinstance(obj, Mapping):
        names = [str(k) for k in obj]
        arrs = [np.asarray(v, dtype=float) for v in obj.values()]
        if not arrs or any(a.ndim != 2 or a.shape != arrs[0].shape for a in arrs):
            raise ValueError("a mapping must hold name -> (n_frames, 2 or 3) arrays of one shape")
        pos = np.stack(arrs, axis=1)
        conf = np.where(np.isfinite(pos).all(axis=2), 1.0, np.nan)
        return names, pos, conf, None
    raise TypeError(
        "expected DLCTracks, ContourTrack(s), a Motion (with skeleton) or a mapping "
        f"name -> (n_frames, 2|3) array, got {type(obj).__name__}"
    )


def to_movement(
    data,
    *,
    skeleton=None,
    points: str = "joints",
    individuals: Sequence[str] | None = None,
    fps: float | None = None,
    source_file: str | None = None,
):
    """A movement poses dataset from fauna_nb tracks or a motion.

    Parameters
    ----------
    data : DLCTracks, ContourTrack, list of ContourTrack, Motion, mapping, or list of these
        One individual, or a list (one entry per individual, same frames
        and keypoints). 2D sources give ``space = [x, y]`` in pixels (image
        convention: y down); a Motion gives ``space = [x, y, z]`` in metres
        (fauna_nb's world: Y up, Z toward the camera).
    skeleton : Skeleton, optional
        Needed for Motion inputs.
    points : {"joints", "landmarks", "all"}
        Which 3D points of a Motion: joint centres (named after segments),
        the skeleton's landmarks, or both (joints alone when the skeleton
        has no landmarks).
    individuals : sequence of str, optional
        Names of the individuals; default ``id_0``, ``id_1``, ... (movement's
        default) or the DLC individual's name.
    fps : float, optional
        Frame rate; default the source's. With a frame rate the ``time``
        coordinate is in seconds, without one in frames.
    source_file : str, optional
        Recorded as the ``source_file`` attribute.

    Returns
    -------
    xarray.Dataset
        ``position`` ``(time, space, keypoints, individuals)`` and
        ``confidence`` ``(time, keypoints, individuals)``; contour vertices
        are keypoints named ``<contour>_<index>``; confidence is the DLC
        likelihood, else 1 where present and NaN where absent.
    """
    xr = _xarray()
    from .dlc import DLCTracks

    many = isinstance(data, (list, tuple)) and data and not all(
        type(d).__name__ == "ContourTrack" for d in data
    )
    sources = list(data) if many else [data]
    parts = [_one_source(s, skeleton, points) for s in sources]
    names = parts[0][0]
    shape = parts[0][1].shape
    for p in parts[1:]:
        if p[0] != names or p[1].shape != shape:
            raise ValueError("every individual must have the same keypoints and frames")
    if shape[2] not in (2, 3):
        raise ValueError(f"positions must be 2D or 3D, got {shape[2]} coordinates")
    if individuals is None:
        dlc_names = [s.individual for s in sources if isinstance(s, DLCTracks)]
        if len(sources) == 1 and dlc_names and dlc_names[0]:
            individuals = [dlc_names[0]]
        else:
            individuals = [f"id_{i}" for i in range(len(sources))]
    individuals = [str(i) for i in individuals]
    if len(individuals) != len(sources) or len(set(individuals)) != len(individuals):
        raise ValueError(
            f"individuals must be {len(sources)} unique names, got {individuals}"
        )
    fps = fps if fps is not None else parts[0][3]
    if fps is not None and not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    pos = np.stack([p[1] for p in parts], axis=-1).transpose(0, 2, 1, 3)  # (F, D, K, I)
    conf = np.stack([p[2] for p in parts], axis=-1)  # (F, K, I)
    n = pos.shape[0]
    attrs = {"source_software": "fauna_nb", "ds_type": "poses"}
    if fps is not None:
        time = np.arange(n, dtype=np.float64) / float(fps)
        attrs["fps"] = float(fps)
        attrs["time_unit"] = "seconds"
    else:
        time = np.arange(n, dtype=np.int64)
        attrs["time_unit"] = "frames"
    if source_file is not None:
        attrs["source_file"] = str(source_file)
    return xr.Dataset(
        data_vars={
            "position": xr.DataArray(pos, dims=_DIMS),
            "confidence": xr.DataArray(conf, dims=(_DIMS[0],) + _DIMS[2:]),
        },
        coords={
            "time": time,
            "space": ["x", "y", "z"][: pos.shape[1]],
            "keypoints": list(names),
            "individuals": individuals,
        },
        attrs=attrs,
    )


def _check_dataset(ds, want_space: int):
    xr = _xarray()
    if not isinstance(ds, xr.Dataset):
        raise TypeError(f"expected a movement poses xarray.Dataset, got {type(ds).__name__}")
    if "position" not in ds.data_vars:
        raise ValueError("the dataset has no 'position' variable (not a movement poses dataset)")
    missing = [d for d in _DIMS if d not in ds["position"].dims]
    if missing:
        raise ValueError(f"'position' lacks dims {missing}; expected {_DIMS}")
    n_space = ds.sizes["space"]
    if n_space != want_space:
        other = "points_from_movement" if n_space == 3 else "from_movement"
        raise ValueError(
            f"the dataset is {n_space}D, this reader wants {want_space}D; use {other}()"
        )


def _pick(ds, individual):
    names = [str(v) for v in ds["individuals"].values]
    if individual is None:
        if len(names) != 1:
            raise ValueError(
                f"the dataset holds {len(names)} individuals {names}; pass individual="
            )
        individual = names[0]
    if str(individual) not in names:
        raise ValueError(f"no individual {individual!r}; the dataset has {names}")
    return str(individual)


def _fps(ds):
    fps = ds.attrs.get("fps")
    if fps is not None and np.isfinite(fps) and fps > 0:
        return float(fps)
    return None


def from_movement(ds, *, individual: str | None = None, likelihood_threshold: float | None = None):
    """2D keypoint tracks from a movement poses dataset, for the pull.

    Parameters
    ----------
    ds : xarray.Dataset
        A 2D movement poses dataset (any source movement loads: DeepLabCut,
        SLEAP, LightningPose, Anipose projections, NWB).
    individual : str, optional
        Which individual; required when the dataset holds several.
    likelihood_threshold : float, optional
        Points with a lower confidence become NaN (NaN confidence counts as
        present: movement writes NaN when a source has no scores).

    Returns
    -------
    DLCTracks
        ``points`` ``(n_frames, n_keypoints, 2)`` pixels, ``likelihood`` the
        dataset's confidence (1.0 where it is NaN and the point is present),
        ``fps`` from the dataset, ``scorer`` its source software.
    """
    from .dlc import DLCTracks

    _check_dataset(ds, 2)
    ind = _pick(ds, individual)
    sel = ds.sel(individuals=ind)
    pos = sel["position"].transpose("time", "keypoints", "space").sel(space=["x", "y"]).values
    pos = np.asarray(pos, dtype=float)
    if "confidence" in ds.data_vars:
        conf = np.asarray(sel["confidence"].transpose("time", "keypoints").values, dtype=float)
    else:
        conf = np.full(pos.shape[:2], np.nan)
    present = np.isfinite(pos).all(axis=2)
    conf = np.where(np.isnan(conf) & present, 1.0, conf)
    conf = np.where(present, conf, np.nan)
    if likelihood_threshold is not None:
        with np.errstate(invalid="ignore"):
            pos[~(conf >= likelihood_threshold)] = np.nan
    scorer = str(ds.attrs.get("source_software") or "movement")
    return DLCTracks(
        [str(k) for k in ds["keypoints"].values], pos, conf, scorer, _fps(ds),
        individual=ind if ds.sizes["individuals"] > 1 else None,
    )


def points_from_movement(ds, *, individual: str | None = None):
    """3D positions from a movement poses dataset, for :func:`fauna_nb.motion.compare`.

    Parameters
    ----------
    ds : xarray.Dataset
        A 3D movement poses dataset (e.g. Anipose triangulations, or
        :func:`to_movement` of a motion); positions in metres.
    individual : str, optional
        Which individual; required when the dataset holds several.

    Returns
    -------
    fauna_nb.motion.PointSeries
    """
    from fauna_nb.motion.comparison import PointSeries

    _check_dataset(ds, 3)
    ind = _pick(ds, individual)
    sel = ds.sel(individuals=ind)
    pos = np.asarray(
        sel["position"].transpose("time", "keypoints", "space").sel(space=["x", "y", "z"]).values,
        dtype=float,
    )
    return PointSeries([str(k) for k in ds["keypoints"].values], pos, _fps(ds))
