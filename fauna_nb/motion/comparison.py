"""Compare a motion with a reference: alignment, per-joint errors, Bland-Altman.

This is the validation step of markerless-versus-marker studies: a motion
estimated by fauna_nb (a pulled :class:`~fauna_nb.model.Motion` or its
DataFrame) is compared with a reference (the true motion of a synthetic
scene, a BVH take, or marker trajectories read from a C3D file) after
aligning the two in time (an integer lag search) and in space
(translation, rigid or similarity Procrustes, or the per-frame mean-depth
shift that an orthographic view cannot observe).

Both sides are reduced to named 3D points over frames (``(n_frames,
n_points, 3)`` metres, world frame); only the names present in both enter
the comparison. Angles are compared column by column where both sides are
motion DataFrames with ``angle`` columns.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

__all__ = [
    "ALIGNMENTS",
    "CompareResult",
    "PointSeries",
    "bland_altman",
    "compare",
    "plot_bland_altman",
    "point_series",
    "umeyama",
]

#: Spatial alignments :func:`compare` knows.
ALIGNMENTS = ("none", "depth", "translation", "rigid", "similarity", "rigid_per_frame")


@dataclass(frozen=True)
class PointSeries:
    """Named 3D points over frames.

    Parameters
    ----------
    names : list of str
        Point names (joints, landmarks or markers), in column order.
    positions : ndarray, shape (n_frames, n_points, 3)
        World positions, metres; NaN where a point is missing.
    fps : float or None
        Frame rate, when known.
    frames : ndarray of int, shape (n_frames,)
        Frame numbers of the rows.
    """

    names: list
    positions: np.ndarray
    fps: float | None = None
    frames: np.ndarray = field(default=None)

    def __post_init__(self):
        pos = np.asarray(self.positions, dtype=float)
        names = [str(n) for n in self.names]
        if pos.ndim != 3 or pos.shape[1:] != (len(names), 3):
            raise ValueError(
                f"positions must have shape (n_frames, {len(names)}, 3), got {pos.shape}"
            )
        if len(set(names)) != len(names):
            raise ValueError(f"point names must be unique, got {names}")
        frames = np.arange(pos.shape[0]) if self.frames is None else np.asarray(self.frames)
        if frames.shape != (pos.shape[0],):
            raise ValueError(f"frames must have shape ({pos.shape[0]},), got {frames.shape}")
        object.__setattr__(self, "names", names)
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "frames", frames.astype(np.int64))

    @property
    def n_frames(self) -> int:
        return self.positions.shape[0]


def point_series(data, skeleton=None, *, points: str = "joints") -> PointSeries:
    """Reduce a motion, a table or arrays to a :class:`PointSeries`.

    Parameters
    ----------
    data : PointSeries, Motion, DataFrame, or (names, positions) pair
        * a :class:`fauna_nb.model.Motion` with ``skeleton``: joint centres
          (``points="joints"``), segment ends (``"ends"``: every joint and
          the distal end of each leaf segment of non-zero length, named
          ``<segment>_end``; a BVH end site is already a zero-length leaf
          whose joint is the end site) or the
          skeleton's landmarks (``"landmarks"``);
        * a motion DataFrame (``(name, "position", x/y/z)`` columns, as
          :func:`~fauna_nb.motion.motion_to_dataframe` and
          :func:`~fauna_nb.io.c3d.read_c3d` give);
        * ``(names, positions)`` with positions ``(n_frames, n_points, 3)``.
    skeleton : fauna_nb.model.Skeleton, optional
        Needed for a Motion.
    points : {"joints", "ends", "landmarks"}
        Which points of a Motion.

    Returns
    -------
    PointSeries
    """
    if isinstance(data, PointSeries):
        return data
    if isinstance(data, pd.DataFrame):
        return _from_table(data)
    if isinstance(data, tuple) and len(data) == 2:
        return PointSeries(list(data[0]), np.asarray(data[1], dtype=float))
    from fauna_nb.model import Motion

    if isinstance(data, Motion):
        if skeleton is None:
            raise ValueError("a Motion needs its skeleton: point_series(motion, skeleton)")
        return _from_motion(skeleton, data, points)
    raise TypeError(
        "expected a PointSeries, Motion (with skeleton), motion DataFrame or "
        f"(names, positions) pair, got {type(data).__name__}"
    )


def _from_motion(skeleton, motion, points: str) -> PointSeries:
    from fauna_nb.model import joint_positions, segment_endpoints

    if points == "joints":
        return PointSeries(skeleton.names, joint_positions(skeleton, motion), motion.fps)
    if points == "ends":
        start, end = segment_endpoints(skeleton, motion)
        leaves = [i for i, s in enumerate(skeleton.names)
                  if not skeleton.children(s) and skeleton.lengths[i] > 0]
        names = list(skeleton.names) + [f"{skeleton.names[i]}_end" for i in leaves]
        pos = np.concatenate([start, end[:, leaves]], axis=1)
        return PointSeries(names, pos, motion.fps)
    if points == "landmarks":
        from .table import compute_landmark_positions

        names, pos = compute_landmark_positions(skeleton, motion)
        return PointSeries(names, pos, motion.fps)
    raise ValueError(f"points must be 'joints', 'ends' or 'landmarks', got {points!r}")


def _from_table(df: pd.DataFrame) -> PointSeries:
    if not (isinstance(df.columns, pd.MultiIndex) and df.columns.nlevels == 3):
        raise ValueError(
            "expected a table with (name, quantity, component) columns, got "
            f"{df.columns.nlevels} column level(s)"
        )
    cols = [c for c in df.columns if c[1] == "position"]
    names = list(dict.fromkeys(c[0] for c in cols))
    if not names:
        raise ValueError("the table has no 'position' columns to compare")
    pos = np.full((len(df), len(names), 3), np.nan)
    for j, n in enumerate(names):
        for k, comp in enumerate("xyz"):
            if (n, "position", comp) not in df.columns:
                raise ValueError(f"table lacks column ({n!r}, 'position', {comp!r})")
            pos[:, j, k] = df[(n, "position", comp)].to_numpy(dtype=float)
    unit = df.attrs.get("units", {}).get("position", "m") if isinstance(df.attrs, dict) else "m"
    scale = {"m": 1.0, "mm": 1e-3, "cm": 1e-2}.get(unit)
    if scale is None:
        raise ValueError(f"unknown position unit {unit!r} in the table's attrs")
    fps = df.attrs.get("fps") if isinstance(df.attrs, dict) else None
    frames = df.index.to_numpy() if np.issubdtype(df.index.dtype, np.integer) else None
    return PointSeries(names, pos * scale, fps, frames)


# ------------------------------------------------------------------ alignment
def umeyama(source: np.ndarray, target: np.ndarray, *, scale: bool = False):
    """Least-squares similarity (or rigid) transform taking ``source`` to ``target``.

    Umeyama (1991), "Least-squares estimation of transformation parameters
    between two point patterns": minimises ``sum |s R x_i + t - y_i|^2``
    with ``R`` a proper rotation (no reflection).

    Parameters
    ----------
    source, target : ndarray, shape (n, 3)
        Corresponding points (rows with NaN in either are ignored).
    scale : bool
        Estimate the scale ``s`` too (otherwise ``s = 1``).

    Returns
    -------
    R : ndarray (3, 3)
    t : ndarray (3,)
    s : float
    """
    x = np.asarray(source, dtype=float).reshape(-1, 3)
    y = np.asarray(target, dtype=float).reshape(-1, 3)
    if x.shape != y.shape:
        raise ValueError(f"source and target must match, got {x.shape} and {y.shape}")
    ok = np.isfinite(x).all(axis=1) & np.isfinite(y).all(axis=1)
    x, y = x[ok], y[ok]
    if len(x) < 3:
        raise ValueError(f"need at least 3 valid point pairs to align, got {len(x)}")
    mx, my = x.mean(axis=0), y.mean(axis=0)
    xc, yc = x - mx, y - my
    cov = yc.T @ xc / len(x)
    u, d, vt = np.linalg.svd(cov)
    sign = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        sign[2, 2] = -1.0
    r = u @ sign @ vt
    s = 1.0
    if scale:
        var = (xc**2).sum() / len(x)
        if var <= 0:
            raise ValueError("source points are all equal: scale is undefined")
        s = float(np.trace(np.diag(d) @ sign) / var)
    t = my - s * r @ mx
    return r, t, s


def _apply(pos: np.ndarray, r, t, s) -> np.ndarray:
    return s * pos @ r.T + t


def _align(est: np.ndarray, ref: np.ndarray, how: str):
    """Aligned copy of est (n_frames, n_points, 3) and the transform used."""
    if how == "none":
        return est.copy(), {"alignment": "none"}
    if how == "depth":
        shift = np.nanmean(ref[..., 2], axis=1) - np.nanmean(est[..., 2], axis=1)
        out = est.copy()
        out[..., 2] += shift[:, None]
        return out, {"alignment": "depth", "depth_shift_m": shift}
    if how == "translation":
        t = np.nanmean((ref - est).reshape(-1, 3), axis=0)
        return est + t, {"alignment": "translation", "t": t}
    if how in ("rigid", "similarity"):
        r, t, s = umeyama(est.reshape(-1, 3), ref.reshape(-1, 3), scale=how == "similarity")
        return _apply(est, r, t, s), {"alignment": how, "R": r, "t": t, "s": s}
    if how == "rigid_per_frame":
        out = np.full_like(est, np.nan)
        for f in range(est.shape[0]):
            try:
                r, t, s = umeyama(est[f], ref[f])
            except ValueError:
                continue
            out[f] = _apply(est[f], r, t, s)
        return out, {"alignment": how}
    raise ValueError(f"align must be one of {ALIGNMENTS}, got {how!r}")


def _overlap(n_est: int, n_ref: int, lag: int):
    """Row slices pairing est[i] with ref[i + lag]."""
    e0 = max(0, -lag)
    r0 = max(0, lag)
    n = min(n_est - e0, n_ref - r0)
    return slice(e0, e0 + max(n, 0)), slice(r0, r0 + max(n, 0))


# ------------------------------------------------------------------ results
@dataclass
class CompareResult:
    """What :func:`compare` measured.

    Attributes
    ----------
    per_point : DataFrame
        Index = point name; columns ``rmse``, ``mean``, ``median``, ``max``
        (metres, Euclidean 3D distance after alignment), ``n`` (frames used)
        and, where a body height was given, ``mean_pct`` (% of height).
    errors : DataFrame
        Euclidean error per frame (rows: estimate frames) and point, metres.
    angles : DataFrame
        Per angle column present in both (index ``segment/component``):
        ``rmse``, ``bias`` (estimate - reference), ``sd``, ``loa_low``,
        ``loa_high`` (Bland-Altman 95 % limits), ``n``; degrees. Empty when
        either side has no angle columns.
    lag : int
        Frames added to an estimate frame index to get its reference frame.
    transform : dict
        The spatial alignment applied to the estimate.
    mean_error : float
        Mean Euclidean error over all points and frames, metres.
    mean_error_pct : float or None
        The same in % of ``height``.
    """

    per_point: pd.DataFrame
    errors: pd.DataFrame
    angles: pd.DataFrame
    lag: int
    transform: dict
    mean_error: float
    mean_error_pct: float | None
    points: list

    def summary(self) -> str:
        pct = f" ({self.mean_error_pct:.2f} % of height)" if self.mean_error_pct is not None else ""
        ang = ""
        if len(self.angles):
            med = self.angles["rmse"].median()
            ang = f"; angle RMSE median {med:.2f} deg over {len(self.angles)} angles"
        return (
            f"{len(self.points)} points, lag {self.lag} frames, {self.transform['alignment']} "
            f"alignment: mean 3D error {self.mean_error * 1000:.1f} mm{pct}{ang}"
        )


def bland_altman(estimate, reference) -> dict:
    """Bland-Altman agreement of two paired measurements.

    Parameters
    ----------
    estimate, reference : array_like, shape (n,)
        Paired values (NaN pairs ignored), same unit.

    Returns
    -------
    dict
        ``mean`` (n,) pair means, ``diff`` (n,) estimate - reference,
        ``bias``, ``sd`` (sample SD of the differences), ``loa_low``,
        ``loa_high`` (bias -/+ 1.96 SD), ``n``.
    """
    a = np.asarray(estimate, dtype=float).ravel()
    b = np.asarray(reference, dtype=float).ravel()
    if a.shape != b.shape:
        raise ValueError(
            f"estimate and reference must have the same length, got {a.shape}, {b.shape}"
        )
    ok = np.isfinite(a) & np.isfinite(b)
    a, b = a[ok], b[ok]
    d = a - b
    n = int(d.size)
    bias = float(d.mean()) if n else float("nan")
    sd = float(d.std(ddof=1)) if n > 1 else float("nan")
    return {
        "mean": (a + b) / 2,
        "diff": d,
        "bias": bias,
        "sd": sd,
        "loa_low": bias - 1.96 * sd,
        "loa_high": bias + 1.96 * sd,
        "n": n,
    }


def _angle_table(est: pd.DataFrame, ref: pd.DataFrame, lag: int) -> pd.DataFrame:
    rows = {}
    if not (isinstance(est, pd.DataFrame) and isinstance(ref, pd.DataFrame)):
        return pd.DataFrame(columns=["rmse", "bias", "sd", "loa_low", "loa_high", "n"])
    units = [d.attrs.get("units", {}).get("angle", "deg") for d in (est, ref)]
    conv = [1.0 if u == "deg" else np.rad2deg(1.0) for u in units]
    cols = [c for c in est.columns if c[1] == "angle" and c in ref.columns]
    se, sr = _overlap(len(est), len(ref), lag)
    for c in cols:
        a = est[c].to_numpy(dtype=float)[se] * conv[0]
        b = ref[c].to_numpy(dtype=float)[sr] * conv[1]
        d = (a - b + 180.0) % 360.0 - 180.0  # wrapped difference
        ba = bland_altman(b + d, b)
        rows[f"{c[0]}/{c[2]}"] = {
            "rmse": float(np.sqrt(np.mean(ba["diff"] ** 2))) if ba["n"] else np.nan,
            "bias": ba["bias"],
            "sd": ba["sd"],
            "loa_low": ba["loa_low"],
            "loa_high": ba["loa_high"],
            "n": ba["n"],
        }
    return pd.DataFrame.from_dict(
        rows, orient="index", columns=["rmse", "bias", "sd", "loa_low", "loa_high", "n"]
    )


def compare(
    estimate,
    reference,
    *,
    skeleton=None,
    reference_skeleton=None,
    points: str = "joints",
    names: Sequence[str] | None = None,
    rename: Mapping[str, str] | None = None,
    align: str = "rigid",
    max_lag: int = 0,
    height: float | None = None,
    frames=None,
) -> CompareResult:
    """Per-point errors of a motion against a reference, after alignment.

    Parameters
    ----------
    estimate, reference
        Anything :func:`point_series` takes: a Motion (with ``skeleton`` /
        ``reference_skeleton``), a motion or marker DataFrame, a
        :class:`PointSeries` or ``(names, positions)``.
    skeleton, reference_skeleton : Skeleton, optional
        Skeletons of Motion inputs (``reference_skeleton`` defaults to
        ``skeleton``).
    points : {"joints", "ends", "landmarks"}
        Which points of Motion inputs.
    names : sequence of str, optional
        Points to compare (after ``rename``); default every name in both.
    rename : mapping, optional
        Estimate name -> reference name (e.g. model landmark -> C3D marker).
    align : str
        ``"none"``; ``"depth"``: per-frame shift of the mean depth (z), what
        an orthographic camera cannot see (the accuracy benchmark's rule);
        ``"translation"``: one offset for the clip; ``"rigid"`` /
        ``"similarity"``: one Umeyama transform for the clip (similarity
        also fits a scale); ``"rigid_per_frame"``: one per frame.
    max_lag : int
        Search integer lags in ``[-max_lag, max_lag]`` frames (estimate frame
        ``i`` against reference frame ``i + lag``) and keep the one with the
        lowest mean error after alignment.
    height : float, optional
        Body height in metres; errors are also reported in % of it.
    frames : array_like of int, optional
        Estimate rows to score (positions within the estimate, after the
        lag pairing); default all paired rows.

    Returns
    -------
    CompareResult
    """
    if align not in ALIGNMENTS:
        raise ValueError(f"align must be one of {ALIGNMENTS}, got {align!r}")
    if not isinstance(max_lag, (int, np.integer)) or max_lag < 0:
        raise ValueError(f"max_lag must be a non-negative int, got {max_lag!r}")
    if height is not None and not (np.isfinite(height) and height > 0):
        raise ValueError(f"height must be a positive number, got {height!r}")
    est = point_series(estimate, skeleton, points=points)
    ref = point_series(reference, reference_skeleton or skeleton, points=points)
    est_names = [(rename or {}).get(n, n) for n in est.names]
    common = [n for n in est_names if n in ref.names]
    if names is not None:
        missing = [n for n in names if n not in common]
        if missing:
            raise ValueError(f"points {missing} are not in both estimate and reference")
        common = list(names)
    if not common:
        raise ValueError(
            f"estimate and reference share no point names (estimate: {est_names[:6]}..., "
            f"reference: {ref.names[:6]}...); pass rename={{...}}"
        )
    ie = [est_names.index(n) for n in common]
    ir = [ref.names.index(n) for n in common]
    pe, pr = est.positions[:, ie], ref.positions[:, ir]

    best = None
    for lag in range(-max_lag, max_lag + 1):
        se, sr = _overlap(est.n_frames, ref.n_frames, lag)
        if se.stop - se.start < 1:
            continue
        a, b = pe[se], pr[sr]
        if frames is not None:
            sel = np.asarray(frames, dtype=np.intp) - se.start
            sel = sel[(sel >= 0) & (sel < len(a))]
            a, b = a[sel], b[sel]
            rows = np.arange(se.start, se.stop)[sel]
        else:
            rows = np.arange(se.start, se.stop)
        aligned, transform = _align(a, b, align)
        err = np.linalg.norm(aligned - b, axis=-1)
        m = float(np.nanmean(err)) if np.isfinite(err).any() else np.inf
        if best is None or m < best[0] - 1e-15:
            best = (m, lag, err, transform, rows)
    if best is None:
        raise ValueError("estimate and reference do not overlap at any lag")
    mean, lag, err, transform, rows = best
    frame_labels = est.frames[rows]
    errors = pd.DataFrame(err, index=pd.Index(frame_labels, name="frame"), columns=common)
    with np.errstate(invalid="ignore"):
        per = pd.DataFrame(
            {
                "rmse": np.sqrt(np.nanmean(err**2, axis=0)),
                "mean": np.nanmean(err, axis=0),
                "median": np.nanmedian(err, axis=0),
                "max": np.nanmax(err, axis=0),
                "n": np.isfinite(err).sum(axis=0),
            },
            index=pd.Index(common, name="point"),
        )
    pct = None
    if height is not None:
        per["mean_pct"] = per["mean"] / height * 100.0
        pct = mean / height * 100.0
    angles = _angle_table(estimate, reference, lag)
    return CompareResult(per, errors, angles, int(lag), transform, mean, pct, common)


def plot_bland_altman(estimate, reference, *, ax=None, label: str = "", unit: str = "deg"):
    """Bland-Altman plot: difference against mean, bias and 95 % limits.

    Parameters
    ----------
    estimate, reference : array_like (n,)
        Paired measurements.
    ax : matplotlib Axes, optional
    label, unit : str
        Axis wording.

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt

    ba = bland_altman(estimate, reference)
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 3.5))
    ax.scatter(ba["mean"], ba["diff"], s=8, alpha=0.6)
    for v, ls in ((ba["bias"], "-"), (ba["loa_low"], "--"), (ba["loa_high"], "--")):
        ax.axhline(v, color="k", lw=1, ls=ls)
    ax.set_xlabel(f"mean of the two {label} ({unit})".replace("  ", " "))
    ax.set_ylabel(f"estimate - reference ({unit})")
    ax.set_title(
        f"bias {ba['bias']:.2f}, 95 % limits [{ba['loa_low']:.2f}, {ba['loa_high']:.2f}] {unit}"
    )
    return ax
