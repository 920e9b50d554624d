"""The motion table: a :class:`~fauna_nb.model.Motion` as a pandas DataFrame.

Layout (see ``docs/motion_tables.md``)
--------------------------------------
* Rows: one per frame, index named ``"frame"`` (int, 0-based video frame).
* Columns: a 3-level MultiIndex named ``("segment", "quantity", "component")``:

  ================================  ==========================================
  column                            meaning
  ================================  ==========================================
  ``("time", "", "")``              seconds, ``frame / fps`` (``df["time"]`` is
                                    a Series)
  ``("root", "translation", x|y|z)``  root translation, metres, world frame
  ``(<segment>, "angle", <comp>)``  joint rotation about the segment's local
                                    axes, in ``attrs["units"]["angle"]``;
                                    ``comp`` is ``flexion`` (local x),
                                    ``abduction`` (local y) or ``rotation``
                                    (local z, the long axis), in the order of
                                    the skeleton's Euler sequence. The root
                                    segment's angles are the body orientation.
  ``(<joint>, "anatomical", <c>)``  anatomical joint angle, degrees
                                    (:mod:`fauna_nb.motion.angles`): horse
                                    ``included`` / ``flexion`` per limb joint,
                                    human ``angle`` per OpenSim coordinate
  ``(<point>, "position", x|y|z)``  world position, metres: joint centres
                                    (``<point>`` = segment name) and/or
                                    landmarks (``<point>`` = landmark name)
  ``("frame", "residual", <name>)``  per-frame fit residual (``"px"`` default)
  ``("frame", "flag", <name>)``     per-frame booleans, e.g. ``key_frame``,
                                    ``anchor_frame``, ``interpolated``
  ================================  ==========================================

* ``df.attrs`` (JSON-serialisable): ``fps``, ``units`` (per quantity),
  ``euler_sequence``, ``angle_components`` (component name per sequence
  position), ``axis_components`` (local axis -> component name),
  ``skeleton``, ``root_segment``, ``schema`` and ``provenance`` (a list of
  dicts, one per step that produced or changed the table).
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

__all__ = [
    "AXIS_COMPONENTS",
    "COLUMN_LEVELS",
    "TABLE_SCHEMA",
    "angles_from_dataframe",
    "append_provenance",
    "compute_landmark_positions",
    "motion_from_dataframe",
    "motion_to_dataframe",
    "signal_columns",
    "to_long",
]

#: Names of the three column levels.
COLUMN_LEVELS = ("segment", "quantity", "component")
#: Component name of a rotation about each local axis (fauna_nb convention).
AXIS_COMPONENTS = {"X": "flexion", "Y": "abduction", "Z": "rotation"}
#: Identifier written to ``attrs["schema"]``.
TABLE_SCHEMA = "fauna_nb.motion_table/1"

_POSITION_MODES = ("landmarks", "joints", "all", "none")
_ANGLE_UNITS = ("deg", "rad")
_NON_SIGNAL_QUANTITIES = ("flag",)


def compute_landmark_positions(skeleton, state, names: Sequence[str] | None = None):
    """World positions of the skeleton's named landmarks.

    Parameters
    ----------
    skeleton : fauna_nb.model.Skeleton
        With ``metadata["landmarks"] = {name: [segment, [x, y, z]]}`` (local
        coordinates in metres).
    state : Motion, Pose, tuple or ndarray
        Anything :func:`fauna_nb.model.forward_kinematics` accepts, or its
        output ``(n_frames, n_segments, 4, 4)`` already computed.
    names : sequence of str, optional
        Which landmarks, in this order; default all, in metadata order.

    Returns
    -------
    names : list of str
    positions : ndarray, shape (n_frames, n_landmarks, 3)
        Metres, world frame.
    """
    from fauna_nb.model import forward_kinematics

    marks = skeleton.metadata.get("landmarks") if isinstance(skeleton.metadata, Mapping) else None
    if not marks:
        raise ValueError(f"skeleton {skeleton.name!r} has no metadata['landmarks']")
    if names is None:
        names = list(marks)
    else:
        names = list(names)
        unknown = [n for n in names if n not in marks]
        if unknown:
            raise KeyError(f"unknown landmarks {unknown}; skeleton has {sorted(marks)}")
    seg_idx, local = [], []
    for n in names:
        entry = marks[n]
        if not (isinstance(entry, (list, tuple)) and len(entry) == 2):
            raise ValueError(f"landmark {n!r} must be [segment, [x, y, z]], got {entry!r}")
        seg_idx.append(skeleton.index(entry[0]))
        local.append(np.asarray(entry[1], dtype=float).reshape(3))
    if isinstance(state, np.ndarray) and state.ndim == 4 and state.shape[-2:] == (4, 4):
        world = state
    else:
        world = forward_kinematics(skeleton, state)
        if world.ndim == 3:
            world = world[None]
    from fauna_nb.model import points_to_world

    pos = points_to_world(world, np.array(seg_idx, dtype=np.intp), np.array(local))
    return names, pos


def _per_frame(values, n_frames: int, what: str, dtype) -> np.ndarray:
    a = np.asarray(values)
    if a.shape != (n_frames,):
        raise ValueError(f"{what} must have shape ({n_frames},), got {a.shape}")
    return a.astype(dtype)


def motion_to_dataframe(
    skeleton,
    motion,
    *,
    residuals=None,
    flags: Mapping[str, np.ndarray] | None = None,
    positions: str = "landmarks",
    angle_unit: str = "deg",
    segments: Sequence[str] | None = None,
    first_frame: int = 0,
    provenance: Sequence[Mapping] | None = None,
    anatomical: bool = True,
) -> pd.DataFrame:
    """Tabulate a motion: angles, root translation, positions, residuals, flags.

    Parameters
    ----------
    skeleton : fauna_nb.model.Skeleton
    motion : fauna_nb.model.Motion
        ``rotations`` ``(n_frames, n_segments, 3)`` radians and
        ``root_translation`` ``(n_frames, 3)`` metres.
    residuals : array_like (n_frames,) or mapping of name -> (n_frames,), optional
        Per-frame fit residuals in pixels; an array becomes
        ``("frame", "residual", "px")``.
    flags : mapping of name -> bool array (n_frames,), optional
        Per-frame flags, e.g. ``{"key_frame": ..., "interpolated": ...}``;
        columns ``("frame", "flag", name)`` of dtype bool.
    positions : {"landmarks", "joints", "all", "none"}
        World positions to include: the skeleton's landmarks (hooves,
        withers, ...; falls back to joints with a warning when the skeleton
        has none), every joint centre, both, or none.
    angle_unit : {"deg", "rad"}
        Unit of the angle columns.
    segments : sequence of str, optional
        Segments whose angles (and joint positions) to include; default all.
    first_frame : int
        Video frame number of the motion's first frame (the index starts here;
        time is ``frame / fps``).
    provenance : sequence of dict, optional
        Earlier steps (e.g. the pull settings) to record before this one.
    anatomical : bool
        Add the anatomical joint angles of :mod:`fauna_nb.motion.angles`
        (horse: ``(<segment>, "anatomical", "included" | "flexion")`` for
        every limb joint; human: ``(<opensim name>, "anatomical", "angle")``
        for ``hip_flexion_l`` ... ``ankle_angle_r``), always in degrees.

    Returns
    -------
    pandas.DataFrame
        Index ``frame``; columns as described in the module docstring;
        ``attrs`` with fps, units, convention and provenance.
    """
    from fauna_nb.model.validation import check_motion

    check_motion(skeleton, motion)
    if positions not in _POSITION_MODES:
        raise ValueError(f"positions must be one of {_POSITION_MODES}, got {positions!r}")
    if angle_unit not in _ANGLE_UNITS:
        raise ValueError(f"angle_unit must be 'deg' or 'rad', got {angle_unit!r}")
    if not isinstance(first_frame, (int, np.integer)) or first_frame < 0:
        raise ValueError(f"first_frame must be a non-negative int, got {first_frame!r}")
    n = motion.n_frames
    seq = skeleton.euler_sequence
    comps = [AXIS_COMPONENTS[c] for c in seq]
    seg_names = skeleton.names if segments is None else list(segments)
    seg_idx = skeleton.indices(seg_names)

    blocks: list[tuple[list[tuple], np.ndarray]] = []
    frames = np.arange(first_frame, first_frame + n)
    blocks.append(([("time", "", "")], (frames / motion.fps)[:, None]))
    blocks.append(
        ([("root", "translation", c) for c in "xyz"], motion.root_translation.copy())
    )
    ang = motion.rotations[:, seg_idx, :]
    if angle_unit == "deg":
        ang = np.rad2deg(ang)
    blocks.append(
        ([(s, "angle", c) for s in seg_names for c in comps], ang.reshape(n, -1))
    )
    mode = positions
    has_marks = bool(
        isinstance(skeleton.metadata, Mapping) and skeleton.metadata.get("landmarks")
    )
    if mode in ("landmarks", "all") and not has_marks:
        warnings.warn(
            f"skeleton {skeleton.name!r} has no landmarks; tabulating joint positions instead",
            UserWarning,
            stacklevel=2,
        )
        mode = "joints"
    pos_names: list[str] = []
    if mode in ("joints", "all"):
        from fauna_nb.model import joint_positions

        jp = joint_positions(skeleton, motion)[:, seg_idx]
        pos_names += seg_names
        blocks.append(
            ([(s, "position", c) for s in seg_names for c in "xyz"], jp.reshape(n, -1))
        )
    if mode in ("landmarks", "all"):
        names, lp = compute_landmark_positions(skeleton, motion)
        clash = sorted(set(names) & set(pos_names))
        if clash:
            raise ValueError(f"landmark names clash with segment names: {clash}")
        pos_names += names
        blocks.append(([(s, "position", c) for s in names for c in "xyz"], lp.reshape(n, -1)))

    if anatomical:
        from .angles import joint_angles

        keep = set(seg_names)
        anat = {k: v for k, v in joint_angles(skeleton, motion).items()
                if k[0] in keep or k[0] not in skeleton}
        if anat:
            blocks.append(([(k[0], "anatomical", k[1]) for k in anat],
                           np.stack(list(anat.values()), axis=1)))
    float_cols = [c for cols, _ in blocks for c in cols]
    data = np.concatenate([b for _, b in blocks], axis=1)
    index = pd.Index(frames, name="frame")
    df = pd.DataFrame(
        data, index=index, columns=pd.MultiIndex.from_tuples(float_cols, names=COLUMN_LEVELS)
    )
    extra: dict[tuple, np.ndarray] = {}
    residual_names: list[str] = []
    if residuals is not None:
        items = residuals.items() if isinstance(residuals, Mapping) else [("px", residuals)]
        for name, values in items:
            extra[("frame", "residual", str(name))] = _per_frame(
                values, n, f"residuals[{name!r}]", float
            )
            residual_names.append(str(name))
    if flags is not None:
        if not isinstance(flags, Mapping):
            raise TypeError(
                f"flags must be a mapping name -> bool array, got {type(flags).__name__}"
            )
        for name, values in flags.items():
            a = np.asarray(values)
            if a.dtype != bool and not np.isin(a, (0, 1)).all():
                raise ValueError(f"flags[{name!r}] must be booleans (or 0/1)")
            extra[("frame", "flag", str(name))] = _per_frame(a, n, f"flags[{name!r}]", bool)
    if extra:
        ext = pd.DataFrame(extra, index=index)
        ext.columns = pd.MultiIndex.from_tuples(list(extra), names=COLUMN_LEVELS)
        df = pd.concat([df, ext], axis=1)
    units = {
        "time": "s",
        "translation": "m",
        "position": "m",
        "angle": angle_unit,
        "anatomical": "deg",
        "residual": "px",
        "flag": "bool",
    }
    steps = [dict(p) for p in provenance] if provenance is not None else []
    steps.append(
        {
            "step": "motion_to_dataframe",
            "positions": positions if mode == positions else f"{positions}->{mode}",
            "angle_unit": angle_unit,
            "n_frames": int(n),
        }
    )
    df.attrs = {
        "schema": TABLE_SCHEMA,
        "fps": float(motion.fps),
        "units": units,
        "euler_sequence": seq,
        "angle_components": comps,
        "axis_components": {k.lower(): v for k, v in AXIS_COMPONENTS.items()},
        "skeleton": skeleton.name,
        "root_segment": skeleton.root.name,
        "provenance": steps,
    }
    return df


def _check_table(df) -> None:
    if not isinstance(df, pd.DataFrame):
        raise TypeError(f"expected a motion DataFrame, got {type(df).__name__}")
    if not (isinstance(df.columns, pd.MultiIndex) and df.columns.nlevels == 3):
        raise ValueError(
            "expected columns as a 3-level MultiIndex (segment, quantity, component), "
            f"got {df.columns.nlevels} level(s)"
        )


def signal_columns(df: pd.DataFrame) -> list[tuple]:
    """Columns that hold continuous signals (everything but time and flags).

    Parameters
    ----------
    df : pandas.DataFrame
        A motion table.

    Returns
    -------
    list of tuple
        Column keys to filter, differentiate or export.
    """
    _check_table(df)
    out = []
    for col in df.columns:
        if col[0] == "time" or col[1] in _NON_SIGNAL_QUANTITIES:
            continue
        if not pd.api.types.is_float_dtype(df[col].dtype):
            continue
        out.append(col)
    return out


def append_provenance(df: pd.DataFrame, step: Mapping) -> pd.DataFrame:
    """Record a processing step in ``df.attrs["provenance"]`` (in place; returns ``df``).

    The attrs are deep-copied first, so frames that shared them (pandas
    copies attrs on most operations) are not changed.
    """
    attrs = copy.deepcopy(dict(df.attrs))
    attrs.setdefault("provenance", [])
    attrs["provenance"] = list(attrs["provenance"]) + [dict(step)]
    df.attrs = attrs
    return df


def to_long(df: pd.DataFrame, *, include_flags: bool = True) -> pd.DataFrame:
    """The motion table in long (tidy) form: one row per frame and column.

    Parameters
    ----------
    df : pandas.DataFrame
        A motion table from :func:`motion_to_dataframe`.
    include_flags : bool
        Keep ``("frame", "flag", ...)`` columns (as 0.0/1.0 values).

    Returns
    -------
    pandas.DataFrame
        Columns ``frame, time, segment, quantity, component, value, unit``;
        ``attrs`` copied from ``df``.
    """
    _check_table(df)
    cols = [c for c in df.columns if c[0] != "time"]
    if not include_flags:
        cols = [c for c in cols if c[1] != "flag"]
    vals = df[cols].to_numpy(dtype=float)
    n_frames, n_cols = vals.shape
    has_time = ("time", "", "") in df.columns
    time = df[("time", "", "")].to_numpy(dtype=float) if has_time else (
        df.index.to_numpy() / float(df.attrs.get("fps", np.nan))
    )
    units = df.attrs.get("units", {})
    seg = np.array([c[0] for c in cols], dtype=object)
    qty = np.array([c[1] for c in cols], dtype=object)
    comp = np.array([c[2] for c in cols], dtype=object)
    unit = np.array([units.get(q, "") for q in qty], dtype=object)
    out = pd.DataFrame(
        {
            "frame": np.repeat(df.index.to_numpy(), n_cols),
            "time": np.repeat(time, n_cols),
            "segment": np.tile(seg, n_frames),
            "quantity": np.tile(qty, n_frames),
            "component": np.tile(comp, n_frames),
            "value": vals.reshape(-1),
            "unit": np.tile(unit, n_frames),
        }
    )
    out.attrs = copy.deepcopy(dict(df.attrs))
    return out


def angles_from_dataframe(df: pd.DataFrame, skeleton, *, missing: str = "raise") -> np.ndarray:
    """Joint rotations back from a motion table (the inverse of the angle columns).

    Parameters
    ----------
    df : pandas.DataFrame
        A motion table; ``attrs["units"]["angle"]`` says deg or rad (deg if absent).
    skeleton : fauna_nb.model.Skeleton
        Gives the segment order and the Euler sequence, which must match
        ``attrs["euler_sequence"]`` when present.
    missing : {"raise", "zero"}
        What to do for segments without angle columns.

    Returns
    -------
    ndarray, shape (n_frames, n_segments, 3)
        Radians, in the skeleton's Euler sequence.
    """
    _check_table(df)
    if missing not in ("raise", "zero"):
        raise ValueError(f"missing must be 'raise' or 'zero', got {missing!r}")
    seq = df.attrs.get("euler_sequence", skeleton.euler_sequence)
    if seq != skeleton.euler_sequence:
        raise ValueError(
            f"table angles use Euler sequence {seq!r}, skeleton uses {skeleton.euler_sequence!r}"
        )
    comps = [AXIS_COMPONENTS[c] for c in skeleton.euler_sequence]
    unit = df.attrs.get("units", {}).get("angle", "deg")
    if unit not in _ANGLE_UNITS:
        raise ValueError(f"attrs['units']['angle'] must be 'deg' or 'rad', got {unit!r}")
    out = np.zeros((len(df), skeleton.n_segments, 3))
    absent = []
    for i, name in enumerate(skeleton.names):
        keys = [(name, "angle", c) for c in comps]
        if all(k in df.columns for k in keys):
            out[:, i, :] = df[keys].to_numpy(dtype=float)
        else:
            absent.append(name)
    if absent and missing == "raise":
        more = "..." if len(absent) > 8 else ""
        raise ValueError(f"no angle columns for segments {absent[:8]}{more}")
    return np.deg2rad(out) if unit == "deg" else out


def motion_from_dataframe(df: pd.DataFrame, skeleton, *, missing: str = "raise"):
    """Rebuild a :class:`~fauna_nb.model.Motion` from a motion table.

    Uses the angle columns, ``("root", "translation", x|y|z)`` and
    ``attrs["fps"]``. Positions, residuals and flags are ignored (they are
    derived data). See :func:`angles_from_dataframe` for ``missing``.
    """
    from fauna_nb.model import Motion

    rot = angles_from_dataframe(df, skeleton, missing=missing)
    keys = [("root", "translation", c) for c in "xyz"]
    if not all(k in df.columns for k in keys):
        raise ValueError("table has no ('root', 'translation', x/y/z) columns")
    if "fps" not in df.attrs:
        raise ValueError("table attrs have no 'fps'")
    return Motion(rot, df[keys].to_numpy(dtype=float), float(df.attrs["fps"]))
