"""Smoothing: mean 3x3, median 3x3 and Gaussian, each repeatable ``n`` times.

Borders: mean and Gaussian reflect about the edge pixel (OpenCV
``BORDER_REFLECT_101``: ``...c b | a b c...``); OpenCV's median always
replicates the edge pixel (``BORDER_REPLICATE``: ``...a a | a b c...``).
"""

from __future__ import annotations

import cv2
import numpy as np

from fauna_nb.image._kernel import Kernel, check_image, check_number, check_passes, run_kernel

__all__ = ["gaussian_smooth", "mean_smooth", "median_smooth"]


def _repeat(shape, dtype, n, one_pass) -> Kernel:
    """First pass ``src -> dst``, the others in place on ``dst`` (OpenCV copies as needed)."""

    def run(src, dst):
        one_pass(src, dst)
        for _ in range(n - 1):
            one_pass(dst, dst)

    return Kernel(tuple(shape), np.dtype(dtype), run)


def _make_mean(shape, dtype, n=1) -> Kernel:
    n = check_passes(n, "mean_smooth")
    return _repeat(shape, dtype, n, lambda s, d: cv2.blur(s, (3, 3), dst=d,
                                                        borderType=cv2.BORDER_REFLECT_101))


def mean_smooth(image, n: int = 1, *, out=None) -> np.ndarray:
    """Mean (box) filter over 3x3 neighbourhoods, applied ``n`` times.

    Parameters
    ----------
    image : numpy.ndarray
        ``(h, w)`` or ``(h, w, 3)``, uint8 or float32.
    n : int, default 1
        Number of passes (``>= 1``); more passes approach a Gaussian.
    out : numpy.ndarray, optional
        Array of the input's shape and dtype to write into.

    Returns
    -------
    numpy.ndarray
        Same shape and dtype (uint8 results are rounded).
    """
    image = check_image(image, "mean_smooth")
    return run_kernel(_make_mean(image.shape, image.dtype, n=n), image, out, "mean_smooth")


def _make_median(shape, dtype, n=1) -> Kernel:
    n = check_passes(n, "median_smooth")
    return _repeat(shape, dtype, n, lambda s, d: cv2.medianBlur(s, 3, dst=d))


def median_smooth(image, n: int = 1, *, out=None) -> np.ndarray:
    """Median filter over 3x3 neighbourhoods, applied ``n`` times.

    Removes isolated specks (salt-and-pepper noise) while keeping edges sharp.

    Parameters
    ----------
    image : numpy.ndarray
        ``(h, w)`` or ``(h, w, 3)`` (per channel), uint8 or float32.
    n : int, default 1
        Number of passes (``>= 1``).
    out : numpy.ndarray, optional
        Array of the input's shape and dtype to write into.

    Returns
    -------
    numpy.ndarray
        Same shape and dtype; every value is one of its neighbourhood's (no rounding).
    """
    image = check_image(image, "median_smooth")
    return run_kernel(_make_median(image.shape, image.dtype, n=n), image, out, "median_smooth")


def _make_gaussian(shape, dtype, sigma=1.0, n=1) -> Kernel:
    sigma = check_number(sigma, "gaussian_smooth", "sigma", positive=True)
    n = check_passes(n, "gaussian_smooth")
    return _repeat(shape, dtype, n, lambda s, d: cv2.GaussianBlur(
        s, (0, 0), sigma, dst=d, sigmaY=sigma, borderType=cv2.BORDER_REFLECT_101))


def gaussian_smooth(image, sigma: float = 1.0, n: int = 1, *, out=None) -> np.ndarray:
    """Gaussian filter of standard deviation ``sigma`` pixels, applied ``n`` times.

    Parameters
    ----------
    image : numpy.ndarray
        ``(h, w)`` or ``(h, w, 3)``, uint8 or float32.
    sigma : float, default 1
        Standard deviation in pixels, ``> 0`` (the kernel spans about
        ``+-3 sigma``, as OpenCV chooses for ``ksize=(0, 0)``).
    n : int, default 1
        Number of passes (``>= 1``); ``n`` passes equal one of
        ``sigma * sqrt(n)`` up to rounding.
    out : numpy.ndarray, optional
        Array of the input's shape and dtype to write into.

    Returns
    -------
    numpy.ndarray
        Same shape and dtype (uint8 results are rounded and saturated).
    """
    image = check_image(image, "gaussian_smooth")
    k = _make_gaussian(image.shape, image.dtype, sigma=sigma, n=n)
    return run_kernel(k, image, out, "gaussian_smooth")
