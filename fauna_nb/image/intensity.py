"""Point operations on intensity: brighten, threshold, transfer curve, equalise, normalise.

uint8 images hold levels 0..255; float32 images are taken to hold ``[0, 1]``.
"""

from __future__ import annotations

import cv2
import numpy as np

from fauna_nb.image._kernel import Kernel, check_image, check_number, run_kernel

__all__ = ["brighten", "clahe", "equalize", "normalise", "threshold", "transfer"]


def _lut_kernel(shape, lut: np.ndarray) -> Kernel:
    def run(src, dst):
        cv2.LUT(src, lut, dst=dst)

    return Kernel(tuple(shape), np.dtype(np.uint8), run)


# -- brighten -------------------------------------------------------------------
def _make_brighten(shape, dtype, amount=0.0, gain=1.0) -> Kernel:
    amount = check_number(amount, "brighten", "amount")
    gain = check_number(gain, "brighten", "gain")
    if gain < 0:
        raise ValueError(f"brighten: gain must be >= 0, got {gain}")
    if np.dtype(dtype) == np.uint8:
        levels = np.arange(256, dtype=np.float64) * gain + amount
        return _lut_kernel(shape, np.clip(np.rint(levels), 0, 255).astype(np.uint8))

    def run(src, dst):
        np.multiply(src, np.float32(gain), out=dst)
        np.add(dst, np.float32(amount), out=dst)
        np.clip(dst, 0.0, 1.0, out=dst)

    return Kernel(tuple(shape), np.dtype(np.float32), run)


def brighten(image, amount: float = 0.0, *, gain: float = 1.0, out=None) -> np.ndarray:
    """Global brighten or darken: ``gain * image + amount``, saturated.

    Parameters
    ----------
    image : numpy.ndarray
        ``(h, w)`` or ``(h, w, 3)``, uint8 (levels 0..255) or float32 (0..1).
    amount : float, default 0
        Added to every pixel, in the image's units (levels for uint8, a
        fraction for float32). Negative darkens.
    gain : float, default 1
        Multiplies every pixel first (contrast), ``>= 0``.
    out : numpy.ndarray, optional
        Array of the input's shape and dtype to write into.

    Returns
    -------
    numpy.ndarray
        Same shape and dtype; uint8 results are rounded and saturated to
        0..255, float32 results clipped to ``[0, 1]``.
    """
    image = check_image(image, "brighten")
    k = _make_brighten(image.shape, image.dtype, amount=amount, gain=gain)
    return run_kernel(k, image, out, "brighten")


# -- threshold -------------------------------------------------------------------
def _make_threshold(shape, dtype, level=128, invert=False) -> Kernel:
    if not isinstance(invert, (bool, np.bool_)):
        raise TypeError(f"threshold: invert must be a bool, got {type(invert).__name__}")
    kind = cv2.THRESH_BINARY_INV if invert else cv2.THRESH_BINARY
    top = 255 if np.dtype(dtype) == np.uint8 else 1.0
    if isinstance(level, str):
        if level != "otsu":
            raise ValueError(f"threshold: level must be a number or 'otsu', got {level!r}")
        if np.dtype(dtype) != np.uint8 or len(shape) != 2:
            raise ValueError("threshold: level='otsu' needs an (h, w) uint8 image")
        kind |= cv2.THRESH_OTSU
        level = 0.0
    else:
        level = check_number(level, "threshold", "level")

    def run(src, dst):
        cv2.threshold(src, level, top, kind, dst=dst)

    return Kernel(tuple(shape), np.dtype(dtype), run)


def threshold(image, level=128, *, invert: bool = False, out=None) -> np.ndarray:
    """Binary threshold: pixels brighter than ``level`` become full brightness, others 0.

    Parameters
    ----------
    image : numpy.ndarray
        ``(h, w)`` or ``(h, w, 3)`` (per channel), uint8 or float32.
    level : float or "otsu", default 128
        Threshold in the image's units; a pixel is "on" when ``value > level``.
        ``"otsu"`` picks the level by Otsu's method ((h, w) uint8 only).
    invert : bool, default False
        Swap on and off.
    out : numpy.ndarray, optional
        Array of the input's shape and dtype to write into.

    Returns
    -------
    numpy.ndarray
        Same shape and dtype, values in {0, 255} (uint8) or {0, 1} (float32).
    """
    image = check_image(image, "threshold")
    k = _make_threshold(image.shape, image.dtype, level=level, invert=invert)
    return run_kernel(k, image, out, "threshold")


# -- transfer ---------------------------------------------------------------------
def _curve_lut(curve) -> np.ndarray:
    curve = np.asarray(curve, dtype=np.float64)
    if curve.shape == (256,):
        lut = curve
    elif curve.ndim == 2 and curve.shape[1] == 2 and curve.shape[0] >= 2:
        x, y = curve[:, 0], curve[:, 1]
        if np.any(np.diff(x) <= 0):
            raise ValueError("transfer: control point x values must be strictly increasing")
        lut = np.interp(np.arange(256), x, y)
    else:
        raise ValueError(
            "transfer: curve must be 256 output levels or a (k, 2) list of (input, output) "
            f"control points with k >= 2, got shape {curve.shape}"
        )
    if not np.all(np.isfinite(lut)) or lut.min() < 0 or lut.max() > 255:
        raise ValueError("transfer: curve values must be finite levels in 0..255")
    return np.rint(lut).astype(np.uint8)


def _require_uint8(dtype, name: str) -> None:
    """The level operations (lookup curves, histograms) are defined on 8-bit levels."""
    if np.dtype(dtype) != np.uint8:
        raise TypeError(f"{name}: expected a uint8 image, got {dtype}")


def _make_transfer(shape, dtype, curve=None) -> Kernel:
    _require_uint8(dtype, "transfer")
    if curve is None:
        raise ValueError("transfer: a curve is required")
    return _lut_kernel(shape, _curve_lut(curve))


def transfer(image, curve, *, out=None) -> np.ndarray:
    """Map every level through a transfer function (lookup curve).

    Parameters
    ----------
    image : numpy.ndarray
        ``(h, w)`` or ``(h, w, 3)`` uint8.
    curve : array_like
        Either 256 output levels (``curve[v]`` is the output for input ``v``),
        or ``(k, 2)`` control points ``(input, output)`` with strictly
        increasing inputs, joined by straight lines and held flat beyond the
        first and last point. Levels in 0..255; outputs are rounded.
    out : numpy.ndarray, optional
        Array of the input's shape and dtype to write into.

    Returns
    -------
    numpy.ndarray
        uint8, the input's shape: every level ``v`` replaced by the curve's output for ``v``.
    """
    image = check_image(image, "transfer", dtypes=(np.uint8,))
    return run_kernel(_make_transfer(image.shape, image.dtype, curve=curve), image, out, "transfer")


# -- equalize and CLAHE ------------------------------------------------------------------
def _luma_kernel(shape, apply_grey) -> Kernel:
    """Apply a grey-level operation to an image, or to the luma of an RGB image."""
    if len(shape) == 2:
        return Kernel(tuple(shape), np.dtype(np.uint8), lambda src, dst: apply_grey(src, dst))
    h, w = shape[:2]
    ycc = np.empty((h, w, 3), np.uint8)
    y_in = np.empty((h, w), np.uint8)
    y_out = np.empty((h, w), np.uint8)

    def run(src, dst):
        cv2.cvtColor(src, cv2.COLOR_RGB2YCrCb, dst=ycc)
        cv2.extractChannel(ycc, 0, dst=y_in)
        apply_grey(y_in, y_out)
        cv2.insertChannel(y_out, ycc, 0)
        cv2.cvtColor(ycc, cv2.COLOR_YCrCb2RGB, dst=dst)

    return Kernel(tuple(shape), np.dtype(np.uint8), run)


def _make_equalize(shape, dtype) -> Kernel:
    _require_uint8(dtype, "equalize")
    return _luma_kernel(shape, lambda src, dst: cv2.equalizeHist(src, dst=dst))


def equalize(image, *, out=None) -> np.ndarray:
    """Histogram equalisation (OpenCV ``equalizeHist``).

    Parameters
    ----------
    image : numpy.ndarray
        ``(h, w)`` uint8, or ``(h, w, 3)`` uint8 RGB (its luma Y of YCrCb is
        equalised and the colour kept).
    out : numpy.ndarray, optional
        Array of the input's shape and dtype to write into.

    Returns
    -------
    numpy.ndarray
        uint8, the input's shape, with levels spread so their cumulative
        histogram is close to a straight line.
    """
    image = check_image(image, "equalize", dtypes=(np.uint8,))
    return run_kernel(_make_equalize(image.shape, image.dtype), image, out, "equalize")


def _make_clahe(shape, dtype, clip_limit=2.0, tiles=8) -> Kernel:
    _require_uint8(dtype, "clahe")
    clip_limit = check_number(clip_limit, "clahe", "clip_limit", positive=True)
    if isinstance(tiles, bool) or not isinstance(tiles, (int, np.integer)) or tiles < 1:
        raise ValueError(f"clahe: tiles must be an int >= 1 (tiles per side), got {tiles!r}")
    op = cv2.createCLAHE(clipLimit=clip_limit, tileGridSize=(int(tiles), int(tiles)))
    return _luma_kernel(shape, lambda src, dst: op.apply(src, dst=dst))


def clahe(image, clip_limit: float = 2.0, tiles: int = 8, *, out=None) -> np.ndarray:
    """Contrast-limited adaptive histogram equalisation (OpenCV ``CLAHE``).

    Parameters
    ----------
    image : numpy.ndarray
        ``(h, w)`` uint8, or ``(h, w, 3)`` uint8 RGB (luma only, as :func:`equalize`).
    clip_limit : float, default 2
        Contrast limit per tile (multiple of the mean histogram count), > 0.
    tiles : int, default 8
        The image is split into ``tiles x tiles`` regions.
    out : numpy.ndarray, optional
        Array of the input's shape and dtype to write into.

    Returns
    -------
    numpy.ndarray
        uint8, the input's shape, equalised per tile with the histogram clipped
        at ``clip_limit`` (the tiles blended bilinearly).
    """
    image = check_image(image, "clahe", dtypes=(np.uint8,))
    k = _make_clahe(image.shape, image.dtype, clip_limit=clip_limit, tiles=tiles)
    return run_kernel(k, image, out, "clahe")


# -- normalise -------------------------------------------------------------------------
def _make_normalise(shape, dtype) -> Kernel:
    flat = (int(np.prod(shape[:2])), shape[2]) if len(shape) == 3 else tuple(shape)

    def run(src, dst):
        lo, hi = cv2.minMaxLoc(src.reshape(flat[0], -1) if len(shape) == 3 else src)[:2]
        if lo < 0:
            raise ValueError(f"normalise: expected non-negative values, got a minimum of {lo}")
        np.multiply(src, np.float32(1.0 / hi if hi > 0 else 0.0), out=dst)

    return Kernel(tuple(shape), np.dtype(np.float32), run)


def normalise(image, *, out=None) -> np.ndarray:
    """Divide by the greatest value, giving float32 in ``[0, 1]`` (full brightness 1).

    Parameters
    ----------
    image : numpy.ndarray
        ``(h, w)`` or ``(h, w, 3)``, uint8 or float32, non-negative.
    out : numpy.ndarray, optional
        float32 array of the input's shape to write into.

    Returns
    -------
    numpy.ndarray
        float32, the input's shape; all zeros if the image is all zero.
    """
    image = check_image(image, "normalise")
    return run_kernel(_make_normalise(image.shape, image.dtype), image, out, "normalise")
