"""Small sample data shipped with fauna_nb (see ``README.md`` in this folder).

Functions return paths or opened objects; nothing is downloaded.
"""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "HORSE10_BODYPARTS", "cmu_walk", "cmu_walk_path", "data_dir", "gallop_plate",
    "gallop_plate_boxes", "gallop_plate_contacts", "gallop_plate_frames",
    "gallop_plate_landmarks", "gallop_plate_mask", "gallop_plate_offsets", "gallop_plate_outline",
    "gallop_plate_path", "ground_row", "otsu_mask", "otsu_outline", "race_horse",
    "race_horse_contacts", "race_horse_distinct_poses", "race_horse_landmarks",
    "outline_distance", "race_horse_landmarks_path", "race_horse_leg_outline",
    "race_horse_mask", "race_horse_outline", "race_horse_path",
]


def data_dir() -> Path:
    """Folder of the bundled sample files."""
    return Path(__file__).resolve().parent


def race_horse_path() -> Path:
    """Path of Muybridge's race-horse clip (960x540 H.264 mp4, public domain)."""
    return data_dir() / "muybridge_race_horse.mp4"


def race_horse(**kwargs):
    """Muybridge's race-horse clip opened as a video source (see :func:`fauna_nb.open_video`)."""
    from fauna_nb.video import open_video

    return open_video(race_horse_path(), **kwargs)


def cmu_walk_path() -> Path:
    """Path of the CMU motion-capture take 01_01 (BVH, 120 Hz, 2752 frames).

    The file is named "walk" after its source, but trial 01_01 of the CMU
    database is "playground - forward jumps, turn around": two-footed jumps,
    so use it as known 3D motion, not for gait statistics.
    """
    return data_dir() / "cmu_01_01_walk.bvh"


def cmu_walk():
    """The CMU take 01_01 read as ``(skeleton, motion)`` (see :func:`fauna_nb.read_bvh`)."""
    from fauna_nb.io.bvh import read_bvh

    return read_bvh(cmu_walk_path())


# ------------------------------------------------------------------ annotations (ground truth)
#: The 22 Horse-10 landmark names (Mathis et al. 2021), in the files' column order.
HORSE10_BODYPARTS = (
    "Nose", "Eye", "Nearknee", "Nearfrontfetlock", "Nearfrontfoot", "Offknee",
    "Offfrontfetlock", "Offfrontfoot", "Shoulder", "Midshoulder", "Elbow", "Girth", "Wither",
    "Nearhindhock", "Nearhindfetlock", "Nearhindfoot", "Hip", "Stifle", "Offhindhock",
    "Offhindfetlock", "Offhindfoot", "Ischium",
)
#: Likelihood codes of the by-eye annotations.
VISIBLE, ESTIMATED = 1.0, 0.5


def _landmarks(name: str):
    from fauna_nb.io.dlc import read_dlc

    return read_dlc(data_dir() / name, likelihood_threshold=None)


def _contacts(name: str):
    import pandas as pd

    path = data_dir() / name
    df = pd.read_csv(path, index_col=0)
    expected = ["Nearfrontfoot", "Offfrontfoot", "Nearhindfoot", "Offhindfoot"]
    if list(df.columns) != expected:
        raise ValueError(f"{path.name}: expected columns {expected}, got {list(df.columns)}")
    return df.astype(int)


def race_horse_landmarks_path() -> Path:
    """Path of the race-horse landmark annotations (DeepLabCut CSV)."""
    return data_dir() / "race_horse_landmarks.csv"


def race_horse_landmarks():
    """By-eye Horse-10 landmarks on the first video frame of every distinct pose of the clip.

    Returns
    -------
    fauna_nb.io.dlc.DLCTracks
        ``points`` (15, 22, 2) pixels (x right, y down, pixel-corner origin),
        ``likelihood`` (15, 22): 1.0 seen, 0.5 estimated (hidden by the other
        leg, the rider or the blur; placed from the outline and anatomy), NaN
        absent. ``frame_labels`` are the video frame numbers (0, 3, 5, ...).
        See ``README.md`` for the conventions (near = the horse's left = the
        far side here; the off = right legs are the leading legs).
    """
    return _landmarks("race_horse_landmarks.csv")


def race_horse_distinct_poses() -> list[list[int]]:
    """Video frames of the race-horse clip's first stride, grouped by photograph.

    Returns
    -------
    list of list of int
        One list per distinct pose (15 of them), the video frames that show it
        (exact or near-duplicate repeats: mean absolute grey difference < 2
        levels). Frame 36 starts the loop again (it repeats frame 0 to 1 grey
        level). The first frame of each group is the annotated one.
    """
    import json

    path = data_dir() / "race_horse_distinct_poses.json"
    with open(path, encoding="utf-8") as fh:
        doc = json.load(fh)
    groups = doc.get("groups")
    if not isinstance(groups, list) or not all(isinstance(g, list) for g in groups):
        raise ValueError(f"{path.name}: expected a 'groups' list of frame lists")
    return [[int(f) for f in g] for g in groups]


def race_horse_contacts():
    """Which hooves touch the ground line in each annotated race-horse frame.

    Returns
    -------
    pandas.DataFrame
        Index: video frame; columns ``Nearfrontfoot, Offfrontfoot,
        Nearhindfoot, Offhindfoot``; 1 = the hoof touches the ground line, 0 = in
        the air.
    """
    return _contacts("race_horse_contacts.csv")


def otsu_mask(image, *, blur: int = 3, ground_y: int | None = None, min_area: int = 2000,
              open_px: int = 0, largest_only: bool = False):
    """Mask of the dark animal (+ rider) on a light background by Otsu's threshold.

    Parameters
    ----------
    image : ndarray, shape (h, w, 3) or (h, w), uint8
        Frame (RGB or grey).
    blur : int
        Side of the Gaussian blur applied before thresholding (odd; 0 = none).
    ground_y : int, optional
        Rows from this one down are cleared before tracing (removes the dark
        ground line and shadow below the hooves).
    min_area : int
        Connected dark regions smaller than this (pixels) are dropped.
    open_px : int
        Side of a morphological opening (elliptical kernel) applied to the
        dark mask: removes dark lines thinner than about ``open_px`` pixels
        (posts, rails, reins) that touch the animal; 0 = none.
    largest_only : bool
        Keep only the largest dark region (the animal and rider), dropping
        other dark things in the picture.

    Returns
    -------
    ndarray, shape (h, w), bool
        True on the animal.
    """
    import cv2
    import numpy as np

    from fauna_nb.image.silhouette import otsu_silhouette

    mask = otsu_silhouette(image, blur=blur, dark=True, ground_y=ground_y).astype(np.uint8) * 255
    if open_px:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (int(open_px), int(open_px)))
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, kernel)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    area = stats[:, cv2.CC_STAT_AREA].copy()
    area[0] = 0
    big = np.flatnonzero(area >= min_area)
    if largest_only and big.size:
        big = big[np.argmax(area[big])][None]
    return np.isin(labels, big)


def otsu_outline(image, *, blur: int = 3, ground_y: int | None = None, min_area: int = 2000,
                 open_px: int = 0, min_hole: int = 30, hole_below: float = 0.55,
                 largest_only: bool = False):
    """Outline of the dark animal (+ rider) on a light background by Otsu's threshold.

    Parameters
    ----------
    image, blur, ground_y, min_area, open_px, largest_only
        See :func:`otsu_mask`.
    min_hole : int
        Light holes inside the silhouette (the gaps between crossing legs)
        of at least this many pixels get their own boundary ...
    hole_below : float
        ... if their centre lies in the lower part of the silhouette, below
        this fraction of its height (the legs); holes higher up are light
        patches of the coat or the rider's clothes, not outline.

    Returns
    -------
    list of ndarray, shape (n, 2)
        Closed boundary polylines in pixels ``(x, y)`` (centres of the boundary
        pixels, i.e. ``col + 0.5, row + 0.5``): the outer boundaries, largest
        first, then the boundaries of the holes.
    """
    import cv2
    import numpy as np

    mask = otsu_mask(image, blur=blur, ground_y=ground_y, min_area=min_area,
                     open_px=open_px, largest_only=largest_only).astype(np.uint8) * 255
    contours, hierarchy = cv2.findContours(mask, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    outer, holes = [], []
    ys = np.flatnonzero(mask.any(axis=1))
    level = ys[0] + hole_below * (ys[-1] - ys[0]) if ys.size else 0
    for c, h in zip(contours, hierarchy[0] if hierarchy is not None else [], strict=True):
        pts = c[:, 0, :].astype(float) + 0.5
        if h[3] < 0:
            outer.append(pts)
        elif cv2.contourArea(c) >= min_hole and pts[:, 1].mean() > level:
            holes.append(pts)
    return sorted(outer, key=len, reverse=True) + sorted(holes, key=len, reverse=True)


#: Rows of the race-horse frames from which down the ground line is cleared.
RACE_HORSE_GROUND_Y = 514


def race_horse_outline(frame: int):
    """Otsu outline of horse and rider in one race-horse video frame.

    Parameters
    ----------
    frame : int
        Video frame number.

    Returns
    -------
    list of ndarray, shape (n, 2)
        See :func:`otsu_outline` (``blur=3``, ``ground_y=RACE_HORSE_GROUND_Y``,
        ``open_px=3``: removes the thinnest lines, posts and reins, touching the horse).
        Reliable on the legs below the belly; see ``README.md`` for its faults
        (rider's white breeches cut out, tail hairs, hooves merged with the
        ground line at contact).
    """
    import numpy as np

    v = race_horse()
    return otsu_outline(np.asarray(v[int(frame)]), ground_y=RACE_HORSE_GROUND_Y, open_px=3)


def race_horse_mask(frame: int):
    """The silhouette of :func:`race_horse_outline` as a ``(540, 960)`` bool mask."""
    import numpy as np

    v = race_horse()
    return otsu_mask(np.asarray(v[int(frame)]), ground_y=RACE_HORSE_GROUND_Y, open_px=3)


# ------------------------------------------------------------------ the gallop plate
def gallop_plate_path() -> Path:
    """Path of Muybridge's plate of 12 photographs of a horse at a gallop (JPEG, 2872x1008)."""
    return data_dir() / "muybridge_horse_gallop_plate.jpg"


def _runs(mask):
    """(start, stop) index pairs of the True runs of a 1-D boolean array."""
    import numpy as np

    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.flatnonzero(np.diff(m.astype(np.int8)))
    return list(zip(d[::2], d[1::2], strict=True))


def _cuts(profile, n: int, end: int = 60):
    """Edges of ``n`` light spans separated by dark dips in a 1-D grey profile.

    The outer edges are the steepest rise (fall) of the profile within
    ``end`` samples of its start (stop); the ``n - 1`` inner gaps are the
    darkest dips near the evenly spaced positions, each side of a gap being
    the steepest fall (rise) of the profile toward the dip.
    """
    import numpy as np

    p = np.asarray(profile, float)
    if p.size < 4 * end:
        raise ValueError(f"profile of {p.size} samples is too short to cut")
    dp = np.diff(p)
    lo = int(np.argmax(dp[:end])) + 1
    hi = p.size - end + int(np.argmin(dp[-end:])) + 1
    step = (hi - lo) / n
    med = float(np.median(p[lo:hi]))
    edges = [lo]
    for k in range(1, n):
        c = lo + k * step
        a, b = int(c - step / 6), int(c + step / 6)
        m = a + int(np.argmin(p[a:b]))
        if p[m] > med - 40:
            raise ValueError(f"no gap between photographs found near pixel {int(c)}")
        # each side of the gap is the steepest fall (rise) of the profile toward the dip
        wl = int(min(80, step / 6))
        s0 = max(0, m - wl)
        left = s0 + int(np.argmin(dp[s0:m])) + 1 if m > s0 else m  # first gap pixel
        right = m + int(np.argmax(dp[m: m + wl])) + 1  # first photograph pixel
        edges += [left, right]
    edges.append(hi)
    return [(edges[2 * i], edges[2 * i + 1]) for i in range(n)]


def gallop_plate_boxes(image=None):
    """Boxes of the 12 photographs on the gallop plate, found from the dark gaps between them.

    The plate is two rows of six photographs separated by black borders (and a
    lighter fold between photographs 3 and 4). Along each axis the 75th
    percentile of the grey levels of every row (column) gives a profile that
    is light inside photographs and dips in the gaps: see :func:`_cuts`. The
    rows of photographs are cut first, then the columns inside each row, then
    the top and bottom edge of each photograph from the rows inside it.

    Parameters
    ----------
    image : ndarray, shape (h, w[, 3]) uint8, optional
        The plate; default the bundled JPEG.

    Returns
    -------
    ndarray, shape (12, 4) int
        ``(x0, y0, x1, y1)`` per photograph in reading order (photograph 1 is
        top-left, 7 bottom-left), half-open pixel ranges.
    """
    import cv2
    import numpy as np

    if image is None:
        image = cv2.imread(str(gallop_plate_path()), cv2.IMREAD_GRAYSCALE)
        if image is None:
            raise ValueError(f"cannot read {gallop_plate_path()}")
    g = np.asarray(image)
    if g.ndim == 3:
        g = cv2.cvtColor(g, cv2.COLOR_RGB2GRAY)
    g = g.astype(float)
    h, w = g.shape
    q = 75
    rows = _cuts(np.percentile(g[:, w // 8: 7 * w // 8], q, axis=1), 2)
    boxes = []
    for y0, y1 in rows:
        band = g[y0 + (y1 - y0) // 8: y1 - (y1 - y0) // 8]
        for x0, x1 in _cuts(np.percentile(band, q, axis=0), 6):
            inner = g[:, x0 + (x1 - x0) // 8: x1 - (x1 - x0) // 8]
            prof = np.percentile(inner, q, axis=1)
            pad = 30
            a, b = max(0, y0 - pad), min(h, y1 + pad)
            (ya, yb), = _cuts(prof[a:b], 1)
            boxes.append((x0, a + ya, x1, a + yb))
    return np.array(boxes, dtype=int)


def gallop_plate_frames(*, margin: int = 4):
    """The 12 photographs of the gallop plate cut to one frame size.

    Each photograph is its box from :func:`gallop_plate_boxes` shrunk by
    ``margin`` px on every side (the boxes' edges are blurred), then cut to the
    smallest width and height among the 12, keeping its top-left corner (so the
    pixel ``(x, y)`` of frame ``i`` is plate pixel ``(x + x0_i, y + y0_i)``, see
    :func:`gallop_plate_offsets`). The photograph numbers printed in the bottom-left
    corner of each photograph (in the ground strip) are left in.

    Returns
    -------
    ndarray, shape (12, h, w, 3) uint8
        RGB frames (about 462 x 448).
    """
    import cv2
    import numpy as np

    bgr = cv2.imread(str(gallop_plate_path()), cv2.IMREAD_COLOR)
    if bgr is None:
        raise ValueError(f"cannot read {gallop_plate_path()}")
    rgb = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
    boxes = gallop_plate_boxes(cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY))
    x0, y0 = boxes[:, 0] + margin, boxes[:, 1] + margin
    w = int((boxes[:, 2] - margin - x0).min())
    h = int((boxes[:, 3] - margin - y0).min())
    return np.stack([rgb[b: b + h, a: a + w] for a, b in zip(x0, y0, strict=True)])


def gallop_plate_offsets(*, margin: int = 4):
    """Plate pixel of each frame's top-left corner, ``(12, 2)`` int ``(x, y)``."""
    boxes = gallop_plate_boxes()
    return boxes[:, :2] + margin


def gallop_plate(**kwargs):
    """Muybridge's gallop plate as a 12-frame video source (see :func:`fauna_nb.open_video`).

    Frame ``i`` is photograph ``i + 1`` of the plate (reading order), all cut
    to one size by :func:`gallop_plate_frames`. ``kwargs`` go to ``open_video``
    (e.g. ``fps``: the plate's photographs were taken about 1/25 s apart;
    the default is open_video's 25 fps for arrays).
    """
    from fauna_nb.video import open_video

    return open_video(gallop_plate_frames(), **kwargs)


def gallop_plate_landmarks():
    """By-eye Horse-10 landmarks on the 12 frames of :func:`gallop_plate`.

    Returns
    -------
    fauna_nb.io.dlc.DLCTracks
        ``points`` (12, 22, 2) pixels of the cut frames (x right, y down),
        ``likelihood`` 1.0 seen, 0.5 estimated, NaN absent (photograph 12:
        the head and the off fore leg are lost in the dark right edge).
        ``frame_labels`` are the photograph indices 0-11 (photograph number
        minus one). See ``README.md`` for conventions (the off = right legs are
        the near-camera ones; here, as for the race horse, the leading legs of a
        right-lead gallop).
    """
    return _landmarks("gallop_plate_landmarks.csv")


def gallop_plate_contacts():
    """Which hooves touch the ground line in each photograph of the plate.

    Returns
    -------
    pandas.DataFrame
        Index: photograph index 0-11; columns ``Nearfrontfoot, Offfrontfoot,
        Nearhindfoot, Offhindfoot``; 1 = touching (including a toe at
        break-over), 0 = in the air.
    """
    return _contacts("gallop_plate_contacts.csv")


def ground_row(image, *, start: float = 0.6, drop: float = 0.85) -> int:
    """First image row of the dark ground strip below a light background.

    Scans down from ``start * height``; returns the first row whose 90th
    percentile grey level is below ``drop`` times the median of those
    percentiles over the rows above it (the light wall). Returns the image
    height when no such row exists.
    """
    import cv2
    import numpy as np

    g = np.asarray(image)
    if g.ndim == 3:
        g = cv2.cvtColor(g, cv2.COLOR_RGB2GRAY)
    p = np.percentile(g.astype(float), 90, axis=1)
    s = int(start * len(p))
    level = float(np.median(p[len(p) // 4: s]))
    below = np.flatnonzero(p[s:] < drop * level)
    return int(s + below[0]) if below.size else len(p)


def gallop_plate_outline(frame: int, *, below_ground: int = 6, open_px: int = 7):
    """Otsu outline of horse and rider in one frame of :func:`gallop_plate`.

    The rows from ``ground_row(frame) + below_ground`` down are cleared (the
    ground strip is darker than the wall and would join the hooves), an
    opening of ``open_px`` removes the posts and rails behind the horse, only
    the largest dark region is kept, and holes are traced only in the lower
    35 % of the silhouette (the rider makes it tall).

    Returns
    -------
    list of ndarray, shape (n, 2)
        See :func:`otsu_outline`.
    """
    frames = gallop_plate_frames()
    if not 0 <= int(frame) < len(frames):
        raise ValueError(f"gallop plate frame must be 0-{len(frames) - 1}, got {frame}")
    img = frames[int(frame)]
    return otsu_outline(img, ground_y=ground_row(img) + below_ground, min_area=1500,
                        open_px=open_px, largest_only=True, hole_below=0.65)


def gallop_plate_mask(frame: int, *, below_ground: int = 6, open_px: int = 7):
    """The silhouette of :func:`gallop_plate_outline` as a bool mask of the frame's size."""
    frames = gallop_plate_frames()
    if not 0 <= int(frame) < len(frames):
        raise ValueError(f"gallop plate frame must be 0-{len(frames) - 1}, got {frame}")
    img = frames[int(frame)]
    return otsu_mask(img, ground_y=ground_row(img) + below_ground, min_area=1500,
                     open_px=open_px, largest_only=True)


def outline_distance(points, outline):
    """Distance of each point to the nearest point of an outline.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Pixels ``(x, y)``; NaN rows give NaN.
    outline : list of ndarray (m_i, 2)
        Polylines, e.g. from :func:`race_horse_outline` (their points are one
        pixel apart, so the nearest vertex is within 0.5 px of the curve).

    Returns
    -------
    ndarray, shape (n,)
        Distances in pixels.
    """
    import numpy as np

    p = np.asarray(points, float).reshape(-1, 2)
    if not outline:
        raise ValueError("outline is empty")
    q = np.concatenate([np.asarray(c, float).reshape(-1, 2) for c in outline])
    out = np.full(len(p), np.nan)
    ok = np.isfinite(p).all(axis=1)
    for i in np.flatnonzero(ok):
        out[i] = np.sqrt(((q - p[i]) ** 2).sum(axis=1).min())
    return out


def race_horse_leg_outline(frame: int, *, margin: float = 8.0):
    """The part of the race-horse outline that belongs to the legs, in an annotated frame.

    The Otsu outline (:func:`race_horse_outline`) is reliable below the
    body; this keeps its points below the line through the annotated Stifle and
    Girth landmarks (extended flat beyond them) moved ``margin`` px down, so it
    has no rider, tail, head or topline in it.

    Parameters
    ----------
    frame : int
        An annotated video frame (one of ``race_horse_landmarks().frame_labels``).
    margin : float
        Pixels below the stifle-girth line where the legs start.

    Returns
    -------
    list of ndarray, shape (n, 2)
        The contiguous runs of outline points on the legs (open polylines).
    """
    import numpy as np

    t = race_horse_landmarks()
    labels = [int(f) for f in t.frame_labels]
    if int(frame) not in labels:
        raise ValueError(f"frame {frame} is not annotated; annotated frames: {labels}")
    r = labels.index(int(frame))
    (sx, sy), (gx, gy) = (t.points[r, t.bodyparts.index(n)] for n in ("Stifle", "Girth"))
    runs = []
    for c in race_horse_outline(int(frame)):
        x, y = c[:, 0], c[:, 1]
        # the stifle-girth line, extended flat beyond both landmarks
        line = np.interp(x, [min(sx, gx), max(sx, gx)], [sy, gy] if sx <= gx else [gy, sy])
        keep = y > line + margin
        for a, b in _runs(keep):
            if b - a >= 5:
                runs.append(c[a:b])
    return runs
