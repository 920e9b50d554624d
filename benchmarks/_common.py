"""Shared helpers for the benchmarks: BLAS pinning, timing, table printing and the
bare-OpenCV edge baseline."""

from __future__ import annotations

import contextlib
import statistics
import time
from collections.abc import Callable

import numpy as np


@contextlib.contextmanager
def single_threaded_blas():
    """Pin numpy's and scipy's OpenBLAS (and OpenMP) pools to one thread."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1):
        yield


def time_call(
    fn: Callable[[], object], *, repeat: int = 7, number: int | None = None, min_time: float = 0.05
) -> float:
    """Median seconds per call of ``fn`` over ``repeat`` rounds.

    ``number`` calls per round are chosen so that a round lasts ``min_time``.
    """
    fn()  # warm-up (JIT compilation, caches)
    if number is None:
        number, elapsed = 1, 0.0
        while True:
            t0 = time.perf_counter()
            for _ in range(number):
                fn()
            elapsed = time.perf_counter() - t0
            if elapsed >= min_time or number >= 1_000_000:
                break
            number *= 2
    rounds = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        rounds.append((time.perf_counter() - t0) / number)
    return statistics.median(rounds)


def print_table(title: str, header: list[str], rows: list[list[object]]) -> None:
    """Print a plain-text table with aligned columns."""
    cells = [header] + [[str(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    line = "  ".join("-" * w for w in widths)
    print(f"\n{title}")
    print(line)
    for k, row in enumerate(cells):
        pairs = enumerate(zip(row, widths, strict=True))
        print("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in pairs))
        if k == 0:
            print(line)
    print(line)


def raw_edge_buffers(height: int, width: int) -> tuple:
    """Preallocated scratch buffers for :func:`raw_edges` on ``(height, width)`` frames.

    Returns
    -------
    tuple
        ``(planes, grey, smooth, gx)``: three uint8 channel planes, uint8 grey
        and smoothed images, and a float32 x-gradient, all ``(height, width)``.
    """
    planes = [np.empty((height, width), np.uint8) for _ in range(3)]
    grey = np.empty((height, width), np.uint8)
    smooth = np.empty((height, width), np.uint8)
    gx = np.empty((height, width), np.float32)
    return planes, grey, smooth, gx


def raw_edges(image: np.ndarray, bufs: tuple) -> np.ndarray:
    """``edge_pipeline()`` written as bare OpenCV calls: the baseline it is timed against.

    Max of channels, 3x3 median, ``max(|Gx|, |Gy|)`` of the 3x3 Sobel masks,
    divided by its maximum. Deliberately independent of :mod:`fauna_nb.image`
    (the benchmarks assert the two agree exactly).

    Parameters
    ----------
    image : ndarray, uint8, shape (h, w, 3)
        RGB or BGR frame (the max of channels is the same).
    bufs : tuple
        From :func:`raw_edge_buffers` for ``(h, w)``.

    Returns
    -------
    ndarray, float32, shape (h, w)
        Edge strength in ``[0, 1]`` (a new array).
    """
    import cv2

    planes, grey, smooth, gx = bufs
    out = np.empty(grey.shape, np.float32)
    cv2.split(image, planes)
    cv2.max(planes[0], planes[1], dst=grey)
    cv2.max(grey, planes[2], dst=grey)
    cv2.medianBlur(grey, 3, dst=smooth)
    for order, grad in (((1, 0), gx), ((0, 1), out)):  # |Gx|, then |Gy| into ``out``
        cv2.Sobel(smooth, cv2.CV_32F, *order, dst=grad, ksize=3)
        cv2.absdiff(grad, 0.0, dst=grad)
    cv2.max(gx, out, dst=out)
    cv2.normalize(out, out, 1.0, 0.0, cv2.NORM_INF)  # divide by the maximum (none if 0)
    return out
