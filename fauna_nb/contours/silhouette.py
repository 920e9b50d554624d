"""A silhouette (region) force for footage with a clean foreground.

Where the animal stands out from the background (a dark horse on a light
ground, a fixed camera), the boundary of the foreground region is a better
target for outline contours than the image gradient: the gradient also has
edges inside the animal (the rider, shading, the far legs) that a contour can
snap to. This module turns each frame into a foreground mask and the mask into
an *edge image* (1 on the boundary, smoothly falling off), which the tracker
uses in place of the gradient edges::

    edges = SilhouetteEdges(video)                    # Otsu, dark animal
    fauna_nb.track(video, contours, frames, edges=edges)

Masks come from Otsu's threshold, an adaptive (local mean) threshold, or a
background model of a fixed camera (OpenCV's MOG2 subtractor, see
:func:`background_masks`). Only the largest connected regions are kept.
"""

from __future__ import annotations

from numbers import Integral

import numpy as np

__all__ = ["SilhouetteEdges", "background_masks", "foreground_mask", "silhouette_edge"]

_METHODS = ("otsu", "adaptive")


def _grey(frame) -> np.ndarray:
    import cv2

    a = np.asarray(frame)
    if a.ndim == 3:
        a = cv2.cvtColor(np.ascontiguousarray(a[..., :3]), cv2.COLOR_RGB2GRAY)
    if a.ndim != 2 or a.dtype != np.uint8:
        raise ValueError(f"frame must be uint8 (h, w) or (h, w, 3); got {a.dtype} {a.shape}")
    return a


def _keep_large(mask: np.ndarray, min_area: int, keep: int) -> np.ndarray:
    import cv2

    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8))
    if n <= 1:
        return mask.astype(bool)
    areas = stats[1:, cv2.CC_STAT_AREA]
    order = np.argsort(areas)[::-1][:keep]
    good = [1 + i for i in order if areas[i] >= min_area]
    return np.isin(lab, good)


def foreground_mask(frame, method: str = "otsu", *, dark: bool = True, blur: int = 5,
                    block: int = 51, offset: float = 5.0, min_area: int = 500, keep: int = 1,
                    ignore_below: int | None = None) -> np.ndarray:
    """The animal as a bool mask ``(h, w)`` from a threshold.

    Parameters
    ----------
    frame : numpy.ndarray, (h, w, 3) or (h, w) uint8
    method : {"otsu", "adaptive"}
        Otsu's global threshold, or a local-mean threshold over ``block`` px.
    dark : bool
        The animal is darker than the background (as in the Muybridge plates).
    blur : int
        Median blur (odd px, 0 for none) before thresholding.
    block, offset
        Adaptive threshold: neighbourhood size (odd px) and offset (grey levels).
    min_area, keep
        Keep the ``keep`` largest connected regions of at least ``min_area`` px.
    ignore_below : int, optional
        Rows from this one down are background (e.g. a dark ground line).
    """
    import cv2

    if method not in _METHODS:
        raise ValueError(f"method must be one of {_METHODS}; got {method!r}")
    g = _grey(frame)
    if blur:
        if not (isinstance(blur, Integral) and blur % 2 == 1):
            raise ValueError(f"blur must be an odd number of pixels or 0; got {blur!r}")
        g = cv2.medianBlur(g, int(blur))
    inv = cv2.THRESH_BINARY_INV if dark else cv2.THRESH_BINARY
    if method == "otsu":
        _, m = cv2.threshold(g, 0, 255, inv + cv2.THRESH_OTSU)
    else:
        if not (isinstance(block, Integral) and block % 2 == 1 and block >= 3):
            raise ValueError(f"block must be an odd integer >= 3; got {block!r}")
        m = cv2.adaptiveThreshold(g, 255, cv2.ADAPTIVE_THRESH_MEAN_C, inv, int(block),
                                  float(offset))
    m = m > 0
    if ignore_below is not None:
        m[int(ignore_below):] = False
    return _keep_large(m, int(min_area), int(keep))


def silhouette_edge(mask, *, sigma: float = 1.0) -> np.ndarray:
    """Edge image of a mask's boundary: float32 ``(h, w)`` in [0, 1], 1 on the boundary.

    The boundary is the set of pixels where the mask changes (both sides),
    blurred by a Gaussian of ``sigma`` px and scaled to a maximum of 1.
    """
    import cv2

    m = np.asarray(mask).astype(np.uint8)
    if m.ndim != 2:
        raise ValueError(f"mask must be (h, w); got shape {m.shape}")
    k = np.ones((3, 3), np.uint8)
    edge = (cv2.dilate(m, k) - cv2.erode(m, k)).astype(np.float32)
    if sigma > 0:
        edge = cv2.GaussianBlur(edge, (0, 0), float(sigma))
    top = float(edge.max())
    return edge / top if top > 0 else edge


class SilhouetteEdges:
    """Sequence of silhouette edge images of a video (computed on access).

    ``edges[i] = silhouette_edge(foreground_mask(video[i], **mask_options))``;
    pass it as ``edges=`` to :func:`fauna_nb.contours.track`,
    :class:`~fauna_nb.contours.Tracker` or ``Project.track``.

    Parameters
    ----------
    video : sequence of frames
    sigma : float
        Blur of the boundary (px).
    masks : sequence of (h, w) bool, optional
        Precomputed masks (e.g. from :func:`background_masks`) instead of thresholds.
    **mask_options
        :func:`foreground_mask` options (``method``, ``dark``, ``ignore_below`` ...).
    """

    def __init__(self, video, *, sigma: float = 1.0, masks=None, **mask_options):
        self.video = video
        self.sigma = float(sigma)
        self.masks = masks
        self.options = mask_options
        if masks is not None and len(masks) != len(video):
            raise ValueError(f"masks has {len(masks)} frames; the video has {len(video)}")

    def __len__(self) -> int:
        return len(self.video)

    def mask(self, i: int) -> np.ndarray:
        """Foreground mask of frame ``i``."""
        if self.masks is not None:
            return np.asarray(self.masks[i], dtype=bool)
        return foreground_mask(self.video[i], **self.options)

    def __getitem__(self, i):
        return silhouette_edge(self.mask(int(i)), sigma=self.sigma)


def background_masks(video, frames=None, *, history: int = 200, var_threshold: float = 16.0,
                     learn_frames: int = 0, learning_rate: float | None = None,
                     min_area: int = 500, keep: int = 1) -> list:
    """Foreground masks from a background model of a fixed camera (OpenCV MOG2).

    Parameters
    ----------
    video : sequence of frames
    frames : range, optional
        Frames to return masks for, in order (default all).
    history, var_threshold
        ``cv2.createBackgroundSubtractorMOG2`` settings.
    learn_frames : int
        Frames fed before ``frames`` (from the clip's start) to learn the background.
    learning_rate : float, optional
        How fast the model keeps learning on ``frames`` (OpenCV's
        ``learningRate``; -1 automatic). Default: 0 (frozen) after
        ``learn_frames`` frames of learning, else automatic. A slow animal is
        absorbed into an automatically learning background within a few frames.
    min_area, keep
        As in :func:`foreground_mask`.

    Returns
    -------
    list of numpy.ndarray, (h, w) bool, one per frame of ``frames``
    """
    import cv2

    frames = range(len(video)) if frames is None else frames
    sub = cv2.createBackgroundSubtractorMOG2(history=int(history),
                                             varThreshold=float(var_threshold),
                                             detectShadows=False)
    for i in range(min(int(learn_frames), len(video))):
        sub.apply(np.ascontiguousarray(video[i]))
    if learning_rate is None:
        learning_rate = 0.0 if learn_frames > 0 else -1.0
    out = []
    for i in frames:
        m = sub.apply(np.ascontiguousarray(video[i]), learningRate=float(learning_rate)) > 0
        out.append(_keep_large(m, int(min_area), int(keep)))
    return out
