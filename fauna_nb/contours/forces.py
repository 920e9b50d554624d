"""Virtual forces on active contours (paper section 4.3), each usable and testable alone.

Every force is a field over the control points, in *pixels per iteration* at
``step=1`` (the relaxation moves each point by ``step * force``, clamped to
``max_step`` pixels). Each force has a user weight in :class:`Forces`.

Internal forces (keep the shape drawn by the user)
    * **length** -- a spring on each edge toward its rest length: the absolute
      rest length, or (``length_mode="relative"``) the rest length scaled by the
      ratio of the current to the rest total length, so the contour may grow or
      shrink but keeps its proportions. ``F = w (L - L_target)`` along the edge.
    * **angle** -- a restoring torque toward the rest exterior (turning) angle
      at each vertex: the gradient of ``E = w Lbar^2 (1 - cos(theta - theta0)) / 4``
      where ``Lbar`` is the mean rest length of the two edges, so a point pushed
      sideways by ``d`` pixels (neighbours held) feels about ``1.5 w d``.

Stability: the iteration is explicit. Its stiffest modes are zig-zags, about
``4 * length`` along the contour and ``4 * angle`` across it, plus ``edge`` times
the curvature of the smoothed edge image across its ridge; keep
``step * max(4 * length, 4 * angle + edge * curvature) < 2``. The defaults do,
and ``max_step`` bounds any single move.

Image forces (none on occluded points)
    * **edge** -- ``w * grad E`` of the edge image ``E`` (the preprocessing
      pipeline's output, optionally Gaussian-smoothed to widen the capture
      range), its gradient bilinearly interpolated at the control points, or
      sampled at one-pixel intervals along each edge and shared between the
      edge's two end points in proportion ``(1 - t, t)``.
      With ``normal_only=True`` (default) the image force is projected on the
      contour normal, which stops points creeping along edges.
    * **hue** -- pulls each point toward pixels whose hue matches the reference
      hue sampled at that point in the user frame: ``F = -w d grad H`` with
      ``d`` the circular hue difference (hue in [0, 1)).

Gravity
    * ``gravity_mode="normal"`` -- each edge is pushed along its normal with
      force ``w`` (shared by its end points). For a closed contour the normal
      points inward whatever the drawing direction (positive ``w`` shrink-wraps);
      for an open contour it is the edge direction turned by +90 degrees in image
      axes, i.e. *down the screen* for an edge drawn left to right.
    * ``gravity_mode="point"`` -- every point is pulled toward ``gravity_point``
      with force ``w`` (linear within one pixel of it, so it settles there).

Image coordinates follow the package convention: pixel ``[r, c]`` has its
centre at ``(c + 0.5, r + 0.5)``; samples within half a pixel of the border or
outside the field's region get no image force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

import cv2
import numpy as np

from ._kernels import (
    _acc_angle,
    _acc_edge,
    _acc_gravity,
    _acc_hue,
    _acc_length,
    _bilinear2,
)
from .contour import as_points

__all__ = [
    "ForceField",
    "Forces",
    "angle_force",
    "edge_force",
    "gravity_force",
    "hue_force",
    "length_force",
    "prepare_field",
    "RestShape",
    "rest_shape",
    "sample_hue",
]

_LENGTH_MODES = {"relative": 0, "absolute": 1}
_EDGE_SAMPLING = {"points": 0, "edges": 1}
_GRAVITY_MODES = {"normal": 0, "point": 1}
_TWO_PI = 2.0 * math.pi


def _check_weight(name, value):
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite real number; got {value!r}")
    return float(value)


@dataclass(frozen=True)
class Forces:
    """Weights and modes of the contour forces.

    Parameters
    ----------
    length : float
        Weight of the length-preserving spring (force per pixel of stretch).
    length_mode : {"relative", "absolute"}
        Keep relative edge lengths (the contour may grow or shrink) or absolute ones.
    angle : float
        Weight of the angle-preserving torque (about force per pixel of sideways bend).
    edge : float
        Weight of the image edge force (multiplies the edge-image gradient, 1/px).
    edge_sampling : {"points", "edges"}
        Edge force at control points only, or sampled at one-pixel intervals
        along each edge and distributed to its end points.
    normal_only : bool
        Project image forces on the contour normal (no sliding along edges).
    hue : float
        Weight of the hue force (needs a hue image and reference hues).
    gravity : float
        Weight of gravity (pixels per iteration).
    gravity_mode : {"normal", "point"}
        Along each edge's normal, or toward ``gravity_point``.
    gravity_point : tuple of float, optional
        ``(x, y)`` in pixels, required when ``gravity_mode="point"`` and ``gravity != 0``.
    """

    length: float = 0.3
    length_mode: str = "relative"
    angle: float = 0.2
    edge: float = 3.0
    edge_sampling: str = "points"
    normal_only: bool = True
    hue: float = 0.0
    gravity: float = 0.0
    gravity_mode: str = "normal"
    gravity_point: tuple | None = None

    def __post_init__(self):
        for name in ("length", "angle", "edge", "hue", "gravity"):
            object.__setattr__(self, name, _check_weight(name, getattr(self, name)))
        for name, allowed in (("length_mode", _LENGTH_MODES), ("edge_sampling", _EDGE_SAMPLING),
                              ("gravity_mode", _GRAVITY_MODES)):
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {sorted(allowed)}; "
                                 f"got {getattr(self, name)!r}")
        if not isinstance(self.normal_only, (bool, np.bool_)):
            raise TypeError(f"normal_only must be a bool; got {self.normal_only!r}")
        if self.gravity_point is not None:
            gp = np.asarray(self.gravity_point, dtype=np.float64)
            if gp.shape != (2,) or not np.isfinite(gp).all():
                raise ValueError(
                    f"gravity_point must be a finite (x, y); got {self.gravity_point!r}")
            object.__setattr__(self, "gravity_point", (float(gp[0]), float(gp[1])))
        if self.gravity_mode == "point" and self.gravity != 0 and self.gravity_point is None:
            raise ValueError("gravity_mode='point' needs gravity_point=(x, y)")

    def _weights(self) -> np.ndarray:
        return np.array([self.length, self.angle, self.edge, self.hue, self.gravity])

    def _modes(self) -> np.ndarray:
        return np.array([_LENGTH_MODES[self.length_mode], _EDGE_SAMPLING[self.edge_sampling],
                         int(bool(self.normal_only)), _GRAVITY_MODES[self.gravity_mode]],
                        dtype=np.int64)


# ----------------------------------------------------------------------------- field
@dataclass(frozen=True, eq=False)
class ForceField:
    """Precomputed per-frame images the image forces sample.

    The images are stored for one or more rectangular *patches* of the frame
    (the whole frame, a region of interest, or one region per contour), packed
    into flat float32 buffers.

    Attributes
    ----------
    gx, gy : numpy.ndarray, shape (total,), float32
        Gradient of the (smoothed) edge image, per pixel, all patches.
    hue_c, hue_s, hue_gx, hue_gy : numpy.ndarray, shape (total,) or (1,), float32
        Smoothed ``cos``/``sin`` of ``2 pi hue`` and the hue gradient (hue units
        per pixel); a single zero when no hue image was given.
    patches : numpy.ndarray, shape (n_patches, 5), int64
        ``(base, h, w, x0, y0)`` per patch: its pixels are
        ``gx[base:base + h * w]`` in row-major order and its pixel ``[0, 0]`` is
        the frame's pixel ``[y0, x0]``.
    """

    gx: np.ndarray
    gy: np.ndarray
    hue_c: np.ndarray
    hue_s: np.ndarray
    hue_gx: np.ndarray
    hue_gy: np.ndarray
    patches: np.ndarray

    @property
    def has_hue(self) -> bool:
        """True if the field carries a hue image."""
        return self.hue_c.shape == self.gx.shape and self.hue_c.size > 1

    @property
    def n_patches(self) -> int:
        """Number of patches."""
        return len(self.patches)

    def patch(self, i: int = 0) -> dict:
        """Patch ``i`` as 2-D views: ``gx``, ``gy`` (and hue arrays), ``x0``, ``y0``."""
        base, h, w, x0, y0 = (int(v) for v in self.patches[i])
        out = {"x0": x0, "y0": y0}
        names = ["gx", "gy"] + (["hue_c", "hue_s", "hue_gx", "hue_gy"] if self.has_hue else [])
        for name in names:
            out[name] = getattr(self, name)[base:base + h * w].reshape(h, w)
        return out

    @classmethod
    def from_gradient(cls, gx, gy, *, offset=(0, 0)) -> ForceField:
        """A single-patch field from given gradient images ``(h, w)`` (no hue)."""
        gx = np.ascontiguousarray(gx, dtype=np.float32)
        gy = np.ascontiguousarray(gy, dtype=np.float32)
        if gx.ndim != 2 or gx.shape != gy.shape or min(gx.shape) < 2:
            raise ValueError(f"gx and gy must be 2-D, equal shape, at least 2x2; got "
                             f"{gx.shape} and {gy.shape}")
        h, w = gx.shape
        z = np.zeros(1, np.float32)
        patches = np.array([[0, h, w, int(offset[0]), int(offset[1])]], dtype=np.int64)
        return cls(gx.ravel(), gy.ravel(), z, z, z, z, patches)


def _as_image(img, name, *, check_finite=True):
    arr = np.asarray(img)
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a 2-D (h, w) image; got shape {arr.shape}")
    if arr.shape[0] < 2 or arr.shape[1] < 2:
        raise ValueError(f"{name} must be at least 2x2 pixels; got shape {arr.shape}")
    if arr.dtype == np.uint8:
        return arr.astype(np.float32) / np.float32(255.0)
    if arr.dtype.kind not in "fiu":
        raise TypeError(f"{name} must be a real-valued image; got dtype {arr.dtype}")
    arr = arr.astype(np.float32, copy=False)
    if check_finite and not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite")
    return arr


def _gradient(img: np.ndarray, sigma: float):
    if sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE)
    gx = cv2.Sobel(img, cv2.CV_32F, 1, 0, ksize=3, scale=0.125,
                   borderType=cv2.BORDER_REPLICATE)
    gy = cv2.Sobel(img, cv2.CV_32F, 0, 1, ksize=3, scale=0.125,
                   borderType=cv2.BORDER_REPLICATE)
    return img, gx, gy


def _check_roi(roi, w, h):
    try:
        x0, y0, x1, y1 = (int(v) for v in roi)
    except (TypeError, ValueError):
        raise ValueError(f"roi must be (x0, y0, x1, y1) integers; got {roi!r}") from None
    x0, y0, x1, y1 = max(x0, 0), max(y0, 0), min(x1, w), min(y1, h)
    if x1 - x0 < 2 or y1 - y0 < 2:
        raise ValueError(f"roi {roi!r} leaves less than 2x2 pixels of the {w}x{h} image")
    return x0, y0, x1, y1


def prepare_field(edge, *, hue=None, sigma: float = 1.5, roi=None, rois=None) -> ForceField:
    """Precompute the images the forces sample, once per frame.

    Parameters
    ----------
    edge : array_like, shape (h, w)
        Edge image, e.g. the output of ``fauna_nb.image.edge_pipeline()``
        (float in [0, 1]; uint8 is divided by 255).
    hue : array_like, shape (h, w), optional
        Hue image in [0, 1) (e.g. ``fauna_nb.image.hue_pipeline()``).
    sigma : float
        Gaussian smoothing (pixels) of the edge and hue images before the
        gradient; larger widens the capture range and blunts precision.
        0 disables smoothing.
    roi : tuple of int, optional
        ``(x0, y0, x1, y1)`` pixel bounds (x1, y1 exclusive) to compute on; image
        forces vanish outside. Default: the whole image.
    rois : sequence of tuple of int, optional
        Several regions instead of ``roi``: one patch each (used by the tracker,
        one per contour; :func:`~fauna_nb.contours.relax_many` then pairs
        contour ``j`` with patch ``j``).

    Returns
    -------
    ForceField
    """
    e = _as_image(edge, "edge", check_finite=False)
    h, w = e.shape
    sigma = _check_weight("sigma", sigma)
    if sigma < 0:
        raise ValueError(f"sigma must be >= 0; got {sigma}")
    hue_arr = None
    if hue is not None:
        hue_arr = np.asarray(hue)
        if hue_arr.shape != e.shape:
            raise ValueError(f"hue must have the edge image's shape {e.shape}; "
                             f"got {hue_arr.shape}")
        hue_arr = _as_image(hue_arr, "hue", check_finite=False)
    if roi is not None and rois is not None:
        raise ValueError("give roi or rois, not both")
    if rois is None:
        rois = [(0, 0, w, h) if roi is None else roi]
    rects = [_check_roi(r, w, h) for r in rois]
    if not rects:
        raise ValueError("rois is empty")
    sizes = [(y1 - y0) * (x1 - x0) for x0, y0, x1, y1 in rects]
    bases = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
    total = int(bases[-1])
    gx_all = np.empty(total, np.float32)
    gy_all = np.empty(total, np.float32)
    if hue_arr is not None:
        hue_bufs = [np.empty(total, np.float32) for _ in range(4)]
    else:
        hue_bufs = [np.zeros(1, np.float32)] * 4
    patches = np.empty((len(rects), 5), np.int64)
    pad = int(math.ceil(3 * sigma)) + 2
    for k, (x0, y0, x1, y1) in enumerate(rects):
        px0, py0 = max(x0 - pad, 0), max(y0 - pad, 0)
        px1, py1 = min(x1 + pad, w), min(y1 + pad, h)
        sl = (slice(py0, py1), slice(px0, px1))
        inner = (slice(y0 - py0, y1 - py0), slice(x0 - px0, x1 - px0))
        crop = e[sl]  # a view: OpenCV takes the row stride, no copy needed
        if not np.isfinite(crop).all():
            raise ValueError("edge must be finite")
        _, gx, gy = _gradient(crop, sigma)
        ph, pw = y1 - y0, x1 - x0
        dst = slice(bases[k], bases[k + 1])
        gx_all[dst].reshape(ph, pw)[:] = gx[inner]
        gy_all[dst].reshape(ph, pw)[:] = gy[inner]
        patches[k] = (bases[k], ph, pw, x0, y0)
        if hue_arr is not None:
            hcrop = hue_arr[sl]
            if not np.isfinite(hcrop).all():
                raise ValueError("hue must be finite")
            ang = hcrop * np.float32(_TWO_PI)
            c, cgx, cgy = _gradient(np.cos(ang).astype(np.float32), sigma)
            s, sgx, sgy = _gradient(np.sin(ang).astype(np.float32), sigma)
            r2 = np.maximum(c * c + s * s, np.float32(1e-6)) * np.float32(_TWO_PI)
            for buf, img in zip(hue_bufs, (c, s, (c * sgx - s * cgx) / r2,
                                           (c * sgy - s * cgy) / r2), strict=True):
                buf[dst].reshape(ph, pw)[:] = img[inner]
    return ForceField(gx_all, gy_all, *hue_bufs, patches)


# ------------------------------------------------------------------------ rest shape
@dataclass(frozen=True, eq=False)
class RestShape:
    """The shape the internal forces restore.

    Attributes
    ----------
    lengths : numpy.ndarray, shape (n,)
        Rest length of the edge from point i to i + 1 (the last entry is the
        closing edge for a closed contour, unused for an open one).
    cos, sin : numpy.ndarray, shape (n,)
        Cosine and sine of the rest exterior angle at each vertex (1, 0 at an
        open contour's ends).
    lbar : numpy.ndarray, shape (n,)
        Mean rest length of the two edges meeting at each vertex.
    """

    lengths: np.ndarray
    cos: np.ndarray
    sin: np.ndarray
    lbar: np.ndarray


def rest_shape(points, *, closed: bool = False) -> RestShape:
    """Rest edge lengths and exterior angles of a contour, shapes ``(n,)``."""
    p = as_points(points, min_points=3 if closed else 2)
    nxt = np.roll(p, -1, axis=0)
    e = nxt - p  # e[i] = p[i+1] - p[i]
    lengths = np.linalg.norm(e, axis=1)
    if not closed:
        lengths[-1] = lengths[-2] if len(p) > 1 else 0.0
    if (lengths[: len(p) if closed else len(p) - 1] == 0).any():
        raise ValueError("contour has coincident consecutive points (zero-length edge)")
    e_in = np.roll(e, 1, axis=0)  # e_in[i] = p[i] - p[i-1]
    cross = e_in[:, 0] * e[:, 1] - e_in[:, 1] * e[:, 0]
    dot = (e_in * e).sum(axis=1)
    ang = np.arctan2(cross, dot)
    cos, sin = np.cos(ang), np.sin(ang)
    lbar = 0.5 * (lengths + np.roll(lengths, 1))
    if not closed:
        cos[[0, -1]] = 1.0
        sin[[0, -1]] = 0.0
        lbar[0], lbar[-1] = lengths[0], lengths[-2]
    return RestShape(lengths, cos, sin, lbar)


# ------------------------------------------------------------ Python-level wrappers
def _prep(points, closed):
    if not isinstance(closed, (bool, np.bool_)):
        raise TypeError(f"closed must be a bool; got {type(closed).__name__}")
    return as_points(points, min_points=3 if closed else 2)


def _prep_occ(occluded, n):
    if occluded is None:
        return np.zeros(n, dtype=np.bool_)
    occ = np.asarray(occluded)
    if occ.shape != (n,) or occ.dtype != bool:
        raise ValueError(f"occluded must be a bool array of shape ({n},); got {occ.dtype} "
                         f"{occ.shape}")
    return np.ascontiguousarray(occ)


def _check_rest(rest, n):
    if not isinstance(rest, RestShape):
        raise TypeError(f"rest must be a RestShape (see rest_shape); got {type(rest).__name__}")
    if rest.lengths.shape != (n,):
        raise ValueError(f"rest shape is for {rest.lengths.shape[0]} points; contour has {n}")
    return rest


def _patch_of(field, patch):
    if not isinstance(field, ForceField):
        raise TypeError(f"field must be a ForceField (see prepare_field); got "
                        f"{type(field).__name__}")
    if isinstance(patch, bool) or not isinstance(patch, int) or not (
            0 <= patch < field.n_patches):
        raise IndexError(f"patch {patch!r} out of range for {field.n_patches} patch(es)")
    return np.ascontiguousarray(field.patches[patch])


def length_force(points, rest: RestShape, *, closed: bool = False, mode: str = "relative",
                 weight: float = 1.0) -> np.ndarray:
    """Length-preserving force alone, shape ``(n, 2)`` (see module notes)."""
    p = _prep(points, closed)
    _check_rest(rest, len(p))
    if mode not in _LENGTH_MODES:
        raise ValueError(f"mode must be one of {sorted(_LENGTH_MODES)}; got {mode!r}")
    F = np.zeros_like(p)
    _acc_length(p, bool(closed), rest.lengths, mode == "relative",
                _check_weight("weight", weight), F)
    return F


def angle_force(points, rest: RestShape, *, closed: bool = False, weight: float = 1.0
                ) -> np.ndarray:
    """Angle-preserving (restoring torque) force alone, shape ``(n, 2)``."""
    p = _prep(points, closed)
    _check_rest(rest, len(p))
    F = np.zeros_like(p)
    _acc_angle(p, bool(closed), rest.cos, rest.sin, rest.lbar,
               _check_weight("weight", weight), F)
    return F


def edge_force(points, field: ForceField, *, closed: bool = False, sampling: str = "points",
               normal_only: bool = False, occluded=None, weight: float = 1.0,
               patch: int = 0) -> np.ndarray:
    """Image edge force alone, shape ``(n, 2)``: ``weight * grad E`` at or along the contour."""
    p = _prep(points, closed)
    if not isinstance(field, ForceField):
        raise TypeError(f"field must be a ForceField (see prepare_field); got "
                        f"{type(field).__name__}")
    if sampling not in _EDGE_SAMPLING:
        raise ValueError(f"sampling must be one of {sorted(_EDGE_SAMPLING)}; got {sampling!r}")
    occ = _prep_occ(occluded, len(p))
    F = np.zeros_like(p)
    _acc_edge(p, bool(closed), occ, field.gx, field.gy, _patch_of(field, patch),
              _EDGE_SAMPLING[sampling], bool(normal_only),
              _check_weight("weight", weight), F)
    return F


def hue_force(points, field: ForceField, ref_hue, *, occluded=None, weight: float = 1.0,
              patch: int = 0) -> np.ndarray:
    """Hue force alone, shape ``(n, 2)``; ``ref_hue`` shape ``(n,)`` in [0, 1)."""
    p = _prep(points, False)
    if not isinstance(field, ForceField) or not field.has_hue:
        raise ValueError("hue_force needs a ForceField prepared with a hue image")
    ref = np.asarray(ref_hue, dtype=np.float64)
    if ref.shape != (len(p),) or not np.isfinite(ref).all():
        raise ValueError(f"ref_hue must be finite with shape ({len(p)},); got {ref.shape}")
    occ = _prep_occ(occluded, len(p))
    F = np.zeros_like(p)
    _acc_hue(p, occ, field.hue_c, field.hue_s, field.hue_gx, field.hue_gy,
             _patch_of(field, patch), ref,
             _check_weight("weight", weight), F)
    return F


def sample_hue(field: ForceField, points, *, patch: int = 0) -> np.ndarray:
    """Hue in [0, 1) of the (smoothed) hue image at ``points``, shape ``(n,)``.

    Used to take the reference hues in the user frame. Points outside the field
    get NaN.
    """
    p = as_points(points, min_points=1)
    if not field.has_hue:
        raise ValueError("the ForceField has no hue image")
    out = np.empty(len(p))
    pd = _patch_of(field, patch)
    for i, (x, y) in enumerate(p):
        c, s, ok = _bilinear2(field.hue_c, field.hue_s, pd, float(x), float(y))
        out[i] = (math.atan2(s, c) / _TWO_PI) % 1.0 if ok else np.nan
    return out


def gravity_force(points, *, closed: bool = False, mode: str = "normal", point=None,
                  weight: float = 1.0) -> np.ndarray:
    """Gravity alone, shape ``(n, 2)`` (along edge normals, or toward ``point``)."""
    p = _prep(points, closed)
    if mode not in _GRAVITY_MODES:
        raise ValueError(f"mode must be one of {sorted(_GRAVITY_MODES)}; got {mode!r}")
    gp = (0.0, 0.0)
    if mode == "point":
        if point is None:
            raise ValueError("mode='point' needs point=(x, y)")
        gp = np.asarray(point, dtype=np.float64)
        if gp.shape != (2,) or not np.isfinite(gp).all():
            raise ValueError(f"point must be a finite (x, y); got {point!r}")
    F = np.zeros_like(p)
    _acc_gravity(p, bool(closed), _GRAVITY_MODES[mode], float(gp[0]), float(gp[1]),
                 _check_weight("weight", weight), F)
    return F
