"""Gait analysis from kinematics: footfalls, strides, limb phase, gait class, cycles.

Events
------
Quadrupeds (:func:`detect_hoof_events`) — rules, applied per limb to the
trajectory of a hoof point (by default the toe landmark, which is the pivot
of breakover, so it stays put until the hoof leaves the ground):

1. *Contact by speed.* A frame is a stance candidate when the hoof's 3D speed
   (central differences) is below ``speed_threshold`` (m/s) and its height is
   within ``max_contact_height`` of the lowest hoof height in the clip.
   Candidate runs closer than 50 ms whose positions agree (within 2 cm) are
   joined (speed noise fragments a stance); runs with at least ``min_stance_s``
   of candidate frames are stances, each with a *stance position*, the median
   hoof position over its candidate frames.
2. *Boundaries by distance from the stance position.* The stance is grown or
   trimmed so that it holds exactly the frames where the hoof is within
   ``contact_tolerance`` of its stance position (on noisy data the tolerance
   widens to three times the median distance of the stance samples from the
   stance position, and the lift-off thresholds below with it).
3. *Hoof-on, sub-frame.* The hoof arrives moving (impact), so its distance to
   the stance position falls roughly linearly: the line through the last two
   frames before the stance is extrapolated to zero distance, and the time is
   kept within the two frames bracketing the touchdown.
4. *Hoof-off: height-versus-distance rule, sub-frame.* The hoof leaves from
   rest (breakover), so its distance grows roughly quadratically. Lift-off is
   the first frame after the stance where the hoof is higher than
   ``lift_height`` above its stance height *or* farther than ``lift_distance``
   from its stance position; its time is found by fitting
   ``sqrt(distance)`` (linear for a departure at constant acceleration) over
   the first two moving frames and extrapolating to zero, kept within
   ``max_backtrack`` frames before the detected frame.

Stances that touch the start or end of the clip have no hoof-on (or hoof-off)
event: only events bracketed by data are reported.

People (:func:`detect_zeni_events`): Zeni, Richards & Higginson (2008),
*Gait Posture* 27, 710-714. Along the walking direction, heel strike is a
maximum of the heel's position relative to the pelvis and toe-off a minimum
of the toe's position relative to the pelvis; peaks are refined to sub-frame
by a parabola through the peak sample and its neighbours.

Strides, phase, classification
------------------------------
A stride of a limb runs from one foot-on to the next foot-on of the same limb.
Duty factor = stance / stride duration. Limb phase (Hildebrand 1965, 1976) is
the time by which the same-side fore footfall follows the hind footfall, as a
fraction of the hind stride (walk ~0.25, trot ~0.5, pace ~0 or 1).

:func:`classify_gait` (per stride of the reference hind limb), rules written
for this package after Hildebrand's gait graphs (Hildebrand 1976, 1977):

* *Symmetrical* when both the hind pair and the fore pair land half a stride
  apart (within ``symmetry_tolerance``, default 0.1):

  - limb phase within 0.125 of 0.5 -> ``"trot"`` (diagonal couplets);
  - limb phase within 0.125 of 0 (or 1) -> ``"pace"`` (lateral couplets);
  - otherwise (single-foot timing) -> ``"walk"`` if the hind duty factor is
    >= 0.5, else ``"amble"`` (running walk, tölt).
* *Asymmetrical* otherwise. The lead limb of a pair is the one that lands
  second. When the lead hind and the opposite (non-lead) fore land within
  ``diagonal_tolerance`` (default 0.1 stride) of each other the gait is
  ``"canter"`` (three beats); otherwise ``"gallop"`` (four beats; transverse
  when the fore and hind leads are on the same side, rotary otherwise).

Cycles
------
:func:`normalize_cycles` resamples any signal over each stride to 0-100 % of
the cycle, with a ``(stride, percent)`` row index.
:func:`compute_range_of_motion` gives min, max, range and the cycle percent of
each peak per stride.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd
from scipy import signal as _signal

__all__ = [
    "QUADRUPED_LIMBS",
    "StrideWarning",
    "classify_gait",
    "compute_footfall_sequence",
    "compute_limb_phases",
    "compute_range_of_motion",
    "compute_stride_table",
    "detect_hoof_events",
    "detect_zeni_events",
    "normalize_cycles",
]

#: Limb names used for quadrupeds.
QUADRUPED_LIMBS = ("LF", "RF", "LH", "RH")
_EVENT_COLUMNS = ["limb", "event", "frame", "time", "x", "y", "z"]


# ---------------------------------------------------------------------- inputs
def _fs_from(obj, fs) -> float:
    if fs is None:
        attrs = getattr(obj, "attrs", {}) or {}
        fs = attrs.get("fps")
        if fs is None:
            raise ValueError(
                "fs (frames per second) is required unless the table's attrs has 'fps'"
            )
    if not (isinstance(fs, (int, float, np.number)) and np.isfinite(fs) and fs > 0):
        raise ValueError(f"fs must be a positive number of frames per second, got {fs!r}")
    return float(fs)


def _trajectories(points, limbs, point: str) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Limb -> (F, 3) trajectories, and the frame numbers of the rows."""
    if isinstance(points, pd.DataFrame):
        limbs = list(QUADRUPED_LIMBS if limbs is None else limbs)
        out = {}
        for limb in limbs:
            name = f"{limb}_{point}" if point else limb
            keys = [(name, "position", c) for c in "xyz"]
            missing = [k for k in keys if k not in points.columns]
            if missing:
                raise KeyError(
                    f"motion table has no columns {missing[0][:2]} for limb {limb!r}; "
                    f"tabulate with positions='landmarks' or pass point=..."
                )
            out[limb] = points[keys].to_numpy(dtype=float)
        frames = np.asarray(points.index, dtype=float)
        return out, frames
    if not isinstance(points, Mapping):
        raise TypeError(
            "points must be a motion DataFrame or a mapping limb -> (n_frames, 3) array, "
            f"got {type(points).__name__}"
        )
    out = {}
    n = None
    for limb, traj in points.items():
        if limbs is not None and limb not in limbs:
            continue
        a = np.asarray(traj, dtype=float)
        if a.ndim != 2 or a.shape[1] != 3:
            raise ValueError(f"trajectory of {limb!r} must have shape (n_frames, 3), got {a.shape}")
        if n is not None and a.shape[0] != n:
            raise ValueError("all trajectories must have the same number of frames")
        n = a.shape[0]
        out[str(limb)] = a
    if not out:
        raise ValueError("no trajectories given")
    return out, np.arange(n, dtype=float)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    d = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist(),
                    strict=True))


# ---------------------------------------------------------------------- hoof events
def _limb_events(p: np.ndarray, fs: float, *, speed_threshold, max_contact_height,
                 min_stance, contact_tolerance, lift_height, lift_distance, max_backtrack,
                 vertical_axis):
    n = len(p)
    finite = np.isfinite(p).all(axis=1)
    if finite.sum() < 3:
        return []
    vel = np.gradient(p, 1.0 / fs, axis=0)
    speed = np.linalg.norm(vel, axis=1)
    h = p[:, vertical_axis]
    floor = np.nanpercentile(h, 2)
    cand = finite & (speed < speed_threshold) & (h <= floor + max_contact_height)
    # speed noise fragments a stance: join candidate runs separated by a few frames whose
    # positions agree (a moving hoof never has a slow run at the same place)
    merge_gap = max(2, int(round(0.05 * fs)))
    runs: list[list[int]] = []
    for a, b in _runs(cand):
        if runs and a - runs[-1][1] <= merge_gap and np.linalg.norm(
            np.median(p[a:b], axis=0) - np.median(p[runs[-1][0]:runs[-1][1]], axis=0)
        ) <= max(2 * contact_tolerance, 0.02):
            runs[-1][1] = b
        else:
            runs.append([a, b])
    out = []
    for a, b in runs:
        if int(cand[a:b].sum()) < min_stance:
            continue
        s = np.median(p[a:b][cand[a:b]], axis=0)
        dist = np.linalg.norm(p - s, axis=1)
        # noisy data: widen the tolerances to 3x the median scatter of the stance samples
        scatter = 3.0 * float(np.median(dist[a:b][cand[a:b]]))
        tol = max(contact_tolerance, scatter)
        lift_h, lift_d = max(lift_height, scatter), max(lift_distance, 1.5 * tol)
        near = dist <= tol
        # grow/trim the run to the frames near the stance position, around its core
        core = a + int(np.argmin(dist[a:b]))
        if not near[core]:
            continue
        # an isolated noisy frame (within 2 tol, with a near frame just beyond) does not
        # split a stance
        bridge = dist <= 2 * tol
        i0 = core
        while i0 - 1 >= 0 and (near[i0 - 1] or (
                i0 - 2 >= 0 and bridge[i0 - 1] and near[i0 - 2])):
            i0 -= 1
        i1 = core
        while i1 + 1 < n and (near[i1 + 1] or (
                i1 + 2 < n and bridge[i1 + 1] and near[i1 + 2])):
            i1 += 1
        stance_h = s[vertical_axis]
        on = off = None
        # hoof-on: linear approach, frames i0-2, i0-1 moving; i0 the first stance frame
        # (needs two approach frames, so a stance open at the clip start has no hoof-on)
        if i0 >= 2 and np.isfinite(dist[i0 - 1]) and np.isfinite(dist[i0 - 2]):
            d1, d2 = dist[i0 - 1], dist[i0 - 2]
            t = (i0 - 1) + d1 / (d2 - d1) if d2 > d1 else i0 - 0.5
            on = float(np.clip(t, i0 - 1, i0))
        # hoof-off: height-vs-distance rule, then quadratic departure back-extrapolation
        j = i1 + 1
        while j < n and np.isfinite(p[j]).all() and not (
            p[j, vertical_axis] - stance_h > lift_h or dist[j] > lift_d
        ):
            j += 1
        if j < n and np.isfinite(p[j]).all() and i1 + 1 < n:
            r1 = np.sqrt(dist[j])
            r2 = np.sqrt(dist[j + 1]) if j + 1 < n and np.isfinite(dist[j + 1]) else np.nan
            if np.isfinite(r2) and r2 > r1:
                t = j - r1 / (r2 - r1)
            else:
                t = j - 0.5
            off = float(np.clip(t, max(i0, j - max_backtrack), j))
        out.append((on, off, s, i0, i1))
    # merge duplicates (two candidate runs mapping to the same stance)
    uniq = []
    for ev in out:
        if uniq and ev[3] <= uniq[-1][4]:
            continue
        uniq.append(ev)
    return uniq


def detect_hoof_events(
    points,
    fs: float | None = None,
    *,
    limbs: Sequence[str] | None = None,
    point: str = "toe",
    speed_threshold: float = 0.25,
    max_contact_height: float = 0.05,
    min_stance_s: float = 0.03,
    contact_tolerance: float = 0.005,
    lift_height: float = 0.01,
    lift_distance: float = 0.01,
    max_backtrack: int = 3,
    vertical_axis: int = 1,
) -> pd.DataFrame:
    """Hoof-on and hoof-off events of each limb, with sub-frame timing.

    See the module docstring for the rules.

    Parameters
    ----------
    points : DataFrame or mapping of str -> ndarray (n_frames, 3)
        A motion table with ``(f"{limb}_{point}", "position", x|y|z)`` columns
        (metres), or hoof trajectories per limb.
    fs : float, optional
        Frames per second; default ``points.attrs["fps"]``.
    limbs : sequence of str, optional
        Limbs to analyse; default ``("LF", "RF", "LH", "RH")`` for tables and
        every key of a mapping.
    point : str
        Landmark suffix for tables (``"toe"`` -> ``"LF_toe"``); ``""`` uses
        the limb name itself.
    speed_threshold : float
        Hoof speed below which a frame may be stance, m/s.
    max_contact_height : float
        A stance hoof is within this height (m) of the clip's lowest hoof height.
    min_stance_s : float
        Shortest stance, seconds.
    contact_tolerance : float
        Stance frames are within this distance (m) of the stance position.
    lift_height, lift_distance : float
        Lift-off when the hoof is this much higher than in stance, or this
        far from its stance position (m).
    max_backtrack : int
        The sub-frame lift-off lies at most this many frames before the
        frame where the rule fired.
    vertical_axis : int
        Index of the vertical world axis (1: Y up).

    Returns
    -------
    pandas.DataFrame
        One row per event, sorted by time: ``limb``, ``event`` (``"on"`` or
        ``"off"``), ``frame`` (float, sub-frame, in the table's frame numbers),
        ``time`` (s), and ``x, y, z``: the stance position (m) of the stance
        the event begins or ends. ``attrs`` hold fps and the settings.
    """
    fs = _fs_from(points, fs)
    for name, v in [("speed_threshold", speed_threshold), ("contact_tolerance", contact_tolerance),
                    ("lift_height", lift_height), ("lift_distance", lift_distance),
                    ("max_contact_height", max_contact_height), ("min_stance_s", min_stance_s)]:
        if not (np.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a positive number, got {v!r}")
    if vertical_axis not in (0, 1, 2):
        raise ValueError(f"vertical_axis must be 0, 1 or 2, got {vertical_axis!r}")
    traj, frames = _trajectories(points, limbs, point)
    if len(frames) > 1 and not np.allclose(np.diff(frames), 1):
        raise ValueError("table frames must be consecutive (no dropped rows)")
    f0 = frames[0] if len(frames) else 0.0
    rows = []
    settings = dict(speed_threshold=speed_threshold, max_contact_height=max_contact_height,
                    min_stance_s=min_stance_s, contact_tolerance=contact_tolerance,
                    lift_height=lift_height, lift_distance=lift_distance,
                    max_backtrack=max_backtrack, point=point)
    for limb, p in traj.items():
        evs = _limb_events(
            p, fs, speed_threshold=speed_threshold, max_contact_height=max_contact_height,
            min_stance=max(2, int(round(min_stance_s * fs))), contact_tolerance=contact_tolerance,
            lift_height=lift_height, lift_distance=lift_distance, max_backtrack=max_backtrack,
            vertical_axis=vertical_axis,
        )
        for on, off, s, _, _ in evs:
            for kind, t in (("on", on), ("off", off)):
                if t is not None:
                    fr = f0 + t
                    rows.append((limb, kind, fr, fr / fs, *s))
    ev = pd.DataFrame(rows, columns=_EVENT_COLUMNS)
    ev = ev.sort_values(["time", "limb"], kind="stable").reset_index(drop=True)
    ev.attrs = {"fps": fs, "method": "hoof speed / height-vs-distance", "settings": settings}
    return ev


# ---------------------------------------------------------------------- Zeni
def _parabolic_peak(y: np.ndarray, k: int) -> float:
    if 0 < k < len(y) - 1 and np.all(np.isfinite(y[k - 1:k + 2])):
        a, b, c = y[k - 1], y[k], y[k + 1]
        den = a - 2 * b + c
        if den != 0:
            return k + float(np.clip(0.5 * (a - c) / den, -0.5, 0.5))
    return float(k)


def detect_zeni_events(
    heel,
    toe,
    pelvis,
    fs: float,
    *,
    direction=None,
    min_step_s: float = 0.4,
    limb: str = "",
    first_frame: int = 0,
) -> pd.DataFrame:
    """Heel strike and toe-off of one leg by Zeni's coordinate method.

    Parameters
    ----------
    heel, toe, pelvis : array_like, shape (n_frames, 3)
        World positions, metres (pelvis: e.g. the sacrum or hip centre).
    fs : float
        Frames per second.
    direction : array_like (3,), optional
        Walking direction; default the horizontal (X-Z) direction of the
        pelvis displacement from first to last frame.
    min_step_s : float
        Minimum time between two heel strikes (and two toe-offs), s.
    limb : str
        Label written into the ``limb`` column (e.g. ``"L"``).
    first_frame : int
        Frame number of the first row.

    Returns
    -------
    pandas.DataFrame
        ``limb, event ("on" = heel strike, "off" = toe-off), frame (float), time,
        x, y, z`` (x, y, z: heel position at heel strike, toe position at toe-off).
    """
    fs = _fs_from(None, fs)
    arrs = []
    for name, a in (("heel", heel), ("toe", toe), ("pelvis", pelvis)):
        a = np.asarray(a, dtype=float)
        if a.ndim != 2 or a.shape[1] != 3:
            raise ValueError(f"{name} must have shape (n_frames, 3), got {a.shape}")
        arrs.append(a)
    heel, toe, pelvis = arrs
    if not heel.shape == toe.shape == pelvis.shape:
        raise ValueError("heel, toe and pelvis must have the same shape")
    if direction is None:
        ok = np.flatnonzero(np.isfinite(pelvis).all(axis=1))
        if ok.size < 2:
            raise ValueError("pelvis trajectory has fewer than 2 finite frames")
        d = pelvis[ok[-1]] - pelvis[ok[0]]
        d[1] = 0.0
    else:
        d = np.asarray(direction, dtype=float).reshape(3)
    norm = np.linalg.norm(d)
    if not norm > 0:
        raise ValueError("walking direction is zero: pass direction= explicitly")
    d = d / norm
    rel_heel = (heel - pelvis) @ d
    rel_toe = (toe - pelvis) @ d
    dist = max(1, int(round(min_step_s * fs)))
    rows = []
    for kind, y, src in (("on", rel_heel, heel), ("off", -rel_toe, toe)):
        yy = np.where(np.isfinite(y), y, -np.inf)
        prom = 0.1 * (np.nanmax(y) - np.nanmin(y)) if np.isfinite(y).any() else 0
        peaks, _ = _signal.find_peaks(yy, distance=dist, prominence=prom)
        for k in peaks:
            if k == 0 or k == len(y) - 1:
                continue
            t = _parabolic_peak(y, int(k))
            fr = first_frame + t
            rows.append((limb, kind, fr, fr / fs, *src[int(k)]))
    ev = pd.DataFrame(rows, columns=_EVENT_COLUMNS)
    ev = ev.sort_values(["time"], kind="stable").reset_index(drop=True)
    ev.attrs = {"fps": fs, "method": "Zeni 2008", "direction": d.tolist()}
    return ev


# ---------------------------------------------------------------------- strides
def _check_events(events) -> pd.DataFrame:
    if not isinstance(events, pd.DataFrame):
        raise TypeError(
            f"events must be a DataFrame from detect_*_events, got {type(events).__name__}"
        )
    missing = [c for c in ("limb", "event", "frame", "time") if c not in events.columns]
    if missing:
        raise ValueError(f"events table lacks columns {missing}")
    return events


class StrideWarning(UserWarning):
    """A stride table is empty or lacks limbs, and why."""


def _warn_if_no_strides(ev: pd.DataFrame) -> None:
    """Say why limbs will have no stride (a stride needs two hoof-on events)."""
    import warnings

    if len(ev) == 0:
        warnings.warn("compute_stride_table: no hoof events at all, so the table is empty. "
                      "Check that the hooves come near the ground (detect_hoof_events's "
                      "max_contact_height, the ground level) and that the clip holds at "
                      "least one full stride.", StrideWarning, stacklevel=3)
        return
    ons = ev[ev["event"] == "on"].groupby("limb").size()
    short = sorted(str(lb) for lb in ev["limb"].unique() if int(ons.get(lb, 0)) < 2)
    if short:
        counts = {lb: int(ons.get(lb, 0)) for lb in short}
        warnings.warn(f"compute_stride_table: limbs {short} have fewer than two hoof-on events "
                      f"({counts}), so they have no stride: a stride runs from one touchdown "
                      "to the next; track a longer clip (or loop a periodic one).",
                      StrideWarning, stacklevel=3)


def compute_stride_table(events: pd.DataFrame, fs: float | None = None, *,
                         direction=None) -> pd.DataFrame:
    """One row per stride of each limb.

    Parameters
    ----------
    events : DataFrame
        From :func:`detect_hoof_events` or :func:`detect_zeni_events`.
    fs : float, optional
        Frames per second (default ``events.attrs["fps"]``).
    direction : array_like (3,), optional
        Direction in which stride length is measured; default the horizontal
        (X-Z) distance between consecutive stance positions.

    Returns
    -------
    pandas.DataFrame
        Index ``(limb, stride)``; columns ``on_frame, off_frame, next_on_frame``
        (sub-frame), ``start`` (s), ``duration`` (s), ``frequency`` (Hz),
        ``stance`` (s), ``swing`` (s), ``duty_factor``, ``stride_length`` (m),
        ``speed`` (m/s). ``off_frame`` and what depends on it are NaN when
        no foot-off falls inside the stride.

    Warns
    -----
    StrideWarning
        When there are no events, or limbs with fewer than two hoof-on
        events (which then have no row), saying which and why.
    """
    ev = _check_events(events)
    fs = _fs_from(ev, fs)
    _warn_if_no_strides(ev)
    u = None if direction is None else np.asarray(direction, dtype=float).reshape(3)
    if u is not None:
        u = u / np.linalg.norm(u)
    rows, index = [], []
    for limb in sorted(ev["limb"].unique(), key=str):
        e = ev[ev["limb"] == limb]
        ons = e[e["event"] == "on"].sort_values("frame")
        offs = e[e["event"] == "off"]["frame"].to_numpy()
        on_f = ons["frame"].to_numpy()
        has_pos = all(c in ons.columns for c in "xyz")
        pos = ons[list("xyz")].to_numpy(dtype=float) if has_pos else np.full((len(on_f), 3), np.nan)
        for i in range(len(on_f) - 1):
            a, b = on_f[i], on_f[i + 1]
            inside = offs[(offs > a) & (offs < b)]
            off = float(inside.min()) if inside.size else np.nan
            dur = (b - a) / fs
            st = (off - a) / fs
            dp = pos[i + 1] - pos[i]
            if u is None:
                length = float(np.hypot(dp[0], dp[2]))
            else:
                length = float(abs(dp @ u))
            rows.append(dict(on_frame=a, off_frame=off, next_on_frame=b, start=a / fs,
                             duration=dur, frequency=1.0 / dur, stance=st, swing=dur - st,
                             duty_factor=st / dur, stride_length=length, speed=length / dur))
            index.append((limb, i))
    cols = ["on_frame", "off_frame", "next_on_frame", "start", "duration", "frequency",
            "stance", "swing", "duty_factor", "stride_length", "speed"]
    out = pd.DataFrame(rows, columns=cols,
                       index=pd.MultiIndex.from_tuples(index, names=["limb", "stride"])
                       if index else pd.MultiIndex.from_arrays([[], []], names=["limb", "stride"]))
    out.attrs = {"fps": fs, "units": {"duration": "s", "stance": "s", "swing": "s",
                                      "frequency": "Hz", "stride_length": "m", "speed": "m/s",
                                      "start": "s"}}
    return out


def _first_on_after(on_frames: np.ndarray, t0: float, t1: float, early: float = 0.0) -> float:
    """First footfall in ``[t0 - early, t1 - early)``."""
    sel = on_frames[(on_frames >= t0 - early - 1e-9) & (on_frames < t1 - early - 1e-9)]
    return float(sel.min()) if sel.size else np.nan


def compute_limb_phases(events: pd.DataFrame, *, reference: str = "LH",
                        limbs: Sequence[str] = QUADRUPED_LIMBS,
                        early: float = 0.05) -> pd.DataFrame:
    """Footfall timing of every limb within each stride of a reference limb.

    Parameters
    ----------
    events : DataFrame
        Foot-on events (``event == "on"``) of the limbs.
    reference : str
        Limb whose strides define the cycles (default left hind).
    limbs : sequence of str
        Limbs to time.
    early : float
        A footfall up to this fraction of a stride *before* the reference
        footfall still belongs to the stride (phase slightly below 0), so that
        near-synchronous footfalls (a trot's diagonal) do not wrap to ~1.

    Returns
    -------
    pandas.DataFrame
        Index ``stride`` (of the reference limb); columns ``start_frame``,
        ``end_frame``, one column per limb with its footfall phase in
        ``[0, 1)`` (fraction of the reference stride after the reference
        footfall, in ``[-early, 1 - early)``; NaN if none), and ``limb_phase_L``/``limb_phase_R``:
        Hildebrand's limb phase (hind to same-side fore, fraction of the hind
        stride) for each side, when those limbs are present.
    """
    ev = _check_events(events)
    on = ev[ev["event"] == "on"]
    ons = {limb: np.sort(on[on["limb"] == limb]["frame"].to_numpy()) for limb in limbs}
    if reference not in ons or len(ons[reference]) < 2:
        raise ValueError(f"reference limb {reference!r} needs at least two foot-on events")
    ref = ons[reference]
    rows = []
    for i in range(len(ref) - 1):
        a, b = ref[i], ref[i + 1]
        row = {"start_frame": a, "end_frame": b}
        for limb in limbs:
            row[limb] = 0.0 if limb == reference else (
                _first_on_after(ons[limb], a, b, early * (b - a)) - a) / (b - a)
        for side in ("L", "R"):
            hind, fore = f"{side}H", f"{side}F"
            if hind in ons and fore in ons and len(ons[hind]):
                h = ons[hind]
                hs = h[(h >= a - 1e-9) & (h < b - 1e-9)]
                if hs.size:
                    h0 = hs[0]
                    later = h[h > h0 + 1e-9]
                    T = (later[0] - h0) if later.size else (b - a)
                    f = _first_on_after(ons[fore], h0, h0 + T, early * T)
                    row[f"limb_phase_{side}"] = (f - h0) / T
                else:
                    row[f"limb_phase_{side}"] = np.nan
        rows.append(row)
    out = pd.DataFrame(rows)
    out.index.name = "stride"
    out.attrs = {"reference": reference, "fps": ev.attrs.get("fps")}
    return out


def compute_footfall_sequence(phases: pd.DataFrame, limbs: Sequence[str] = QUADRUPED_LIMBS,
                              *, together: float = 0.05) -> pd.Series:
    """Order of footfalls within each reference stride, e.g. ``"LH LF RH RF"``.

    Limbs landing within ``together`` (fraction of stride) of each other are
    joined with ``+`` (``"LH+RF LF+RH"`` for a trot).

    Parameters
    ----------
    phases : DataFrame
        From :func:`compute_limb_phases`.

    Returns
    -------
    pandas.Series of str, index ``stride``
    """
    present = [limb for limb in limbs if limb in phases.columns]
    out = []
    for _, row in phases.iterrows():
        items = sorted((row[limb], limb) for limb in present if np.isfinite(row[limb]))
        groups: list[list] = []
        for ph, limb in items:
            if groups and ph - groups[-1][-1][0] <= together:
                groups[-1].append((ph, limb))
            else:
                groups.append([(ph, limb)])
        out.append(" ".join("+".join(limb for _, limb in g) for g in groups))
    return pd.Series(out, index=phases.index, name="sequence")


def _circ_dist(a: float, b: float) -> float:
    d = (a - b) % 1.0
    return min(d, 1.0 - d)


def classify_gait(
    events: pd.DataFrame,
    *,
    reference: str = "LH",
    symmetry_tolerance: float = 0.1,
    diagonal_tolerance: float = 0.1,
) -> pd.DataFrame:
    """Classify each stride of a quadruped as walk, amble, trot, pace, canter or gallop.

    Parameters
    ----------
    events : DataFrame
        From :func:`detect_hoof_events` (all four limbs).
    reference : str
        Limb whose strides are classified.
    symmetry_tolerance : float
        Largest departure from 0.5 of the left-right phase of a pair for a
        symmetrical gait, fraction of stride.
    diagonal_tolerance : float
        Largest gap between the lead hind and non-lead fore footfalls for a
        canter, fraction of stride.

    Returns
    -------
    pandas.DataFrame
        Index ``stride``: phases of each limb, ``limb_phase`` (mean of the
        two sides), ``duty_factor`` (mean of the four limbs' strides that
        start in this stride), ``hind_pair_phase``, ``fore_pair_phase``,
        ``symmetrical`` (bool), ``lead`` (``"L"``/``"R"`` fore lead for
        asymmetrical gaits), ``sequence`` and ``gait``. The rules are in the
        module docstring.
    """
    ev = _check_events(events)
    ph = compute_limb_phases(ev, reference=reference)
    strides = compute_stride_table(ev)
    seq = compute_footfall_sequence(ph)
    rows = []
    for k, row in ph.iterrows():
        a, b = row["start_frame"], row["end_frame"]
        T = b - a
        abs_t = {limb: a + row[limb] * T for limb in QUADRUPED_LIMBS}
        hind = (abs_t["RH"] - abs_t["LH"]) / T % 1.0
        fore = (abs_t["RF"] - abs_t["LF"]) / T % 1.0
        lp = np.nanmean([row.get("limb_phase_L", np.nan), row.get("limb_phase_R", np.nan)])
        sel = strides[(strides["on_frame"] >= a - 1e-9) & (strides["on_frame"] < b - 1e-9)]
        df_mean = float(sel["duty_factor"].mean()) if len(sel) else np.nan
        hind_df = sel[sel.index.get_level_values("limb").isin(["LH", "RH"])]["duty_factor"].mean()
        sym = (abs(hind - 0.5) <= symmetry_tolerance and abs(fore - 0.5) <= symmetry_tolerance)
        lead = None
        if not np.all(np.isfinite([hind, fore, lp])):
            gait = "unknown"
        elif sym:
            if _circ_dist(lp, 0.5) <= 0.125:
                gait = "trot"
            elif _circ_dist(lp, 0.0) <= 0.125:
                gait = "pace"
            else:
                gait = "walk" if hind_df >= 0.5 else "amble"
        else:
            # the lead of a pair lands second: RH leads if it follows LH by less than half
            hind_lead = "R" if hind < 0.5 else "L"
            lead = "R" if fore < 0.5 else "L"
            non_lead_fore = "LF" if lead == "R" else "RF"
            gap = _circ_dist((abs_t[f"{hind_lead}H"] - abs_t[non_lead_fore]) / T, 0.0)
            if gap <= diagonal_tolerance:
                gait = "canter"
            else:
                gait = "gallop" if hind_lead == lead else "gallop (rotary)"
        rows.append(dict(row, limb_phase=lp, duty_factor=df_mean, hind_duty_factor=hind_df,
                         hind_pair_phase=hind, fore_pair_phase=fore, symmetrical=sym,
                         lead=lead, sequence=seq.loc[k], gait=gait))
    out = pd.DataFrame(rows, index=ph.index)
    out.attrs = {"reference": reference,
                 "rules": "Hildebrand gait graph (see fauna_nb.motion.gait)",
                 "symmetry_tolerance": symmetry_tolerance, "diagonal_tolerance": diagonal_tolerance}
    return out


# ---------------------------------------------------------------------- cycles
def normalize_cycles(data, on_frames, *, n_points: int = 101, columns=None,
                     method: str = "linear") -> pd.DataFrame:
    """Resample signals over each cycle to 0-100 % of the cycle.

    Parameters
    ----------
    data : DataFrame or array_like (n_frames,) / (n_frames, k)
        Signals over frames; a DataFrame's index gives the frame numbers
        (otherwise ``0 .. n_frames-1``).
    on_frames : array_like of float
        Cycle boundaries (e.g. a limb's sub-frame foot-on frames); cycle ``i``
        runs from ``on_frames[i]`` to ``on_frames[i + 1]``.
    n_points : int
        Samples per cycle, including both ends (101 gives 0, 1, ..., 100 %).
    columns : list, optional
        DataFrame columns to resample; default every float column except time.
    method : {"linear", "cubic"}
        Interpolation between frames.

    Returns
    -------
    pandas.DataFrame
        Index MultiIndex ``(stride, percent)``; the columns of ``data``.
        Cycles crossing NaN samples give NaN there.
    """
    on = np.sort(np.asarray(on_frames, dtype=float).ravel())
    if on.size < 2:
        raise ValueError("normalize_cycles needs at least two cycle boundaries")
    if not isinstance(n_points, (int, np.integer)) or n_points < 2:
        raise ValueError(f"n_points must be an int >= 2, got {n_points!r}")
    if method not in ("linear", "cubic"):
        raise ValueError(f"method must be 'linear' or 'cubic', got {method!r}")
    if isinstance(data, pd.DataFrame):
        if columns is None:
            columns = [c for c in data.columns
                       if pd.api.types.is_float_dtype(data[c].dtype)
                       and not (c == "time" or (isinstance(c, tuple) and c[0] == "time"))]
        values = data[columns].to_numpy(dtype=float)
        x = np.asarray(data.index, dtype=float)
        col_index = (pd.MultiIndex.from_tuples(columns, names=data.columns.names)
                     if isinstance(data.columns, pd.MultiIndex) else pd.Index(columns))
        attrs = dict(data.attrs)
    else:
        values = np.asarray(data, dtype=float)
        if values.ndim == 1:
            values = values[:, None]
        if values.ndim != 2:
            raise ValueError(f"data must be 1-D or 2-D, got shape {values.shape}")
        x = np.arange(values.shape[0], dtype=float)
        col_index = pd.RangeIndex(values.shape[1])
        attrs = {}
    pct = np.linspace(0.0, 100.0, n_points)
    blocks, idx = [], []
    for i in range(len(on) - 1):
        a, b = on[i], on[i + 1]
        if a < x[0] or b > x[-1]:
            continue
        q = a + (b - a) * pct / 100.0
        if method == "linear":
            res = np.column_stack([np.interp(q, x, values[:, k]) for k in range(values.shape[1])])
            # np.interp ignores NaN neighbours incorrectly: mark cycles touching NaN
            lo = np.clip(np.floor(q - x[0]).astype(int), 0, len(x) - 1)
            hi = np.clip(lo + 1, 0, len(x) - 1)
            bad = ~np.isfinite(values[lo]) | ~np.isfinite(values[hi])
            res[bad] = np.nan
        else:
            from scipy.interpolate import CubicSpline

            res = np.full((n_points, values.shape[1]), np.nan)
            m0 = max(0, int(np.floor(a - x[0])) - 2)
            m1 = min(len(x), int(np.ceil(b - x[0])) + 3)
            for k in range(values.shape[1]):
                seg = values[m0:m1, k]
                if np.isfinite(seg).all():
                    res[:, k] = CubicSpline(x[m0:m1], seg)(q)
        blocks.append(res)
        idx += [(i, p) for p in pct]
    if not blocks:
        raise ValueError("no complete cycle lies inside the data")
    out = pd.DataFrame(np.vstack(blocks), columns=col_index,
                       index=pd.MultiIndex.from_tuples(idx, names=["stride", "percent"]))
    attrs["cycle_boundaries"] = on.tolist()
    out.attrs = attrs
    return out


def compute_range_of_motion(cycles: pd.DataFrame, columns=None) -> pd.DataFrame:
    """Range of motion and timing of the peaks per stride and signal.

    Parameters
    ----------
    cycles : DataFrame
        From :func:`normalize_cycles` (index ``(stride, percent)``).
    columns : list, optional
        Columns to summarise; default all.

    Returns
    -------
    pandas.DataFrame
        Index: the signal's column key levels plus ``stride``; columns ``min``,
        ``max``, ``range``, ``percent_at_min``, ``percent_at_max`` (percent of
        the cycle), ``mean``.
    """
    if not (isinstance(cycles.index, pd.MultiIndex)
            and list(cycles.index.names) == ["stride", "percent"]):
        raise ValueError("cycles must be indexed by (stride, percent), as from normalize_cycles")
    cols = list(cycles.columns) if columns is None else list(columns)
    rows, idx = [], []
    for col in cols:
        for stride, grp in cycles[col].groupby(level="stride"):
            v = grp.to_numpy(dtype=float)
            pct = grp.index.get_level_values("percent").to_numpy()
            if not np.isfinite(v).any():
                rows.append([np.nan] * 6)
            else:
                i_min, i_max = int(np.nanargmin(v)), int(np.nanargmax(v))
                rows.append([v[i_min], v[i_max], v[i_max] - v[i_min], pct[i_min], pct[i_max],
                             float(np.nanmean(v))])
            key = col if isinstance(col, tuple) else (col,)
            idx.append((*key, stride))
    names = (list(cycles.columns.names) if isinstance(cycles.columns, pd.MultiIndex)
             else [cycles.columns.name or "signal"]) + ["stride"]
    return pd.DataFrame(rows, columns=["min", "max", "range", "percent_at_min",
                                       "percent_at_max", "mean"],
                        index=pd.MultiIndex.from_tuples(idx, names=names))
