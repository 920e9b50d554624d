"""Zoom and pan of a frame on a canvas: pure coordinate maps, no widgets.

A :class:`Viewport` shows the image rectangle starting at image pixel
``(x0, y0)`` magnified by ``zoom`` on a canvas of ``canvas_size`` pixels::

    canvas = (image - (x0, y0)) * zoom
    image  = canvas / zoom + (x0, y0)

Both in the pixel convention of docs/conventions.md (x right, y down, origin
at the top-left corner).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["Viewport"]


@dataclass(frozen=True)
class Viewport:
    """Visible part of an image on a canvas.

    Parameters
    ----------
    image_size : (int, int)
        Image ``(width, height)`` in pixels.
    canvas_size : (int, int)
        Canvas ``(width, height)`` in pixels.
    zoom : float
        Canvas pixels per image pixel (> 0).
    x0, y0 : float
        Image coordinates shown at the canvas's top-left corner.
    """

    image_size: tuple[int, int]
    canvas_size: tuple[int, int]
    zoom: float = 1.0
    x0: float = 0.0
    y0: float = 0.0

    def __post_init__(self):
        if not (np.isfinite(self.zoom) and self.zoom > 0):
            raise ValueError(f"zoom must be a positive number, got {self.zoom!r}")
        for name in ("image_size", "canvas_size"):
            w, h = getattr(self, name)
            if w < 1 or h < 1:
                raise ValueError(f"{name} must be (width, height) >= 1, got {(w, h)}")

    @classmethod
    def fit(cls, image_size, max_width: int = 960) -> Viewport:
        """Whole image scaled to fit ``max_width`` canvas pixels (never enlarged)."""
        w, h = (int(v) for v in image_size)
        zoom = min(1.0, max_width / w)
        return cls((w, h), (max(1, round(w * zoom)), max(1, round(h * zoom))), zoom)

    @property
    def base_zoom(self) -> float:
        """Zoom at which the whole image fills the canvas width."""
        return self.canvas_size[0] / self.image_size[0]

    def to_canvas(self, points) -> np.ndarray:
        """Image points ``(..., 2)`` -> canvas points ``(..., 2)``."""
        p = np.asarray(points, dtype=float)
        return (p - (self.x0, self.y0)) * self.zoom

    def to_image(self, points) -> np.ndarray:
        """Canvas points ``(..., 2)`` -> image points ``(..., 2)``."""
        p = np.asarray(points, dtype=float)
        return p / self.zoom + (self.x0, self.y0)

    def zoomed(self, factor: float, at_canvas=None) -> Viewport:
        """Zoom by ``factor`` keeping the image point under ``at_canvas`` fixed.

        The zoom is kept between the whole-image fit and 16 canvas pixels per
        image pixel; the view is kept inside the image.
        """
        if not (np.isfinite(factor) and factor > 0):
            raise ValueError(f"zoom factor must be positive, got {factor!r}")
        at = np.asarray(
            at_canvas if at_canvas is not None else np.array(self.canvas_size) / 2, float
        )
        anchor = self.to_image(at)
        zoom = float(np.clip(self.zoom * factor, self.base_zoom, 16.0))
        x0, y0 = anchor - at / zoom
        return self._clamped(dataclasses.replace(self, zoom=zoom, x0=x0, y0=y0))

    def panned(self, d_canvas) -> Viewport:
        """Move the view by a canvas-pixel drag ``(dx, dy)`` (content follows the mouse)."""
        dx, dy = np.asarray(d_canvas, float) / self.zoom
        return self._clamped(dataclasses.replace(self, x0=self.x0 - dx, y0=self.y0 - dy))

    def _clamped(self, v: Viewport) -> Viewport:
        vis_w = v.canvas_size[0] / v.zoom
        vis_h = v.canvas_size[1] / v.zoom
        x0 = float(np.clip(v.x0, 0.0, max(0.0, v.image_size[0] - vis_w)))
        y0 = float(np.clip(v.y0, 0.0, max(0.0, v.image_size[1] - vis_h)))
        return dataclasses.replace(v, x0=x0, y0=y0)

    def render(self, image: np.ndarray, out: np.ndarray | None = None, *,
               share: bool = False) -> np.ndarray:
        """The visible part of ``image`` resampled to the canvas size.

        Parameters
        ----------
        image : ndarray, shape (h, w) or (h, w, 3), uint8
        out : ndarray, optional
            Preallocated output of shape ``(canvas_h, canvas_w, channels)``.
        share : bool
            Return ``image`` itself (not a copy) when it is shown as it is (RGB,
            canvas-sized, not zoomed or panned).

        Returns
        -------
        ndarray, shape (canvas_h, canvas_w, 3), uint8
        """
        cw, ch = self.canvas_size
        m = np.array(
            [[self.zoom, 0.0, -self.x0 * self.zoom], [0.0, self.zoom, -self.y0 * self.zoom]]
        )
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2RGB)
        if self.zoom == 1.0 and self.x0 == 0 and self.y0 == 0 and image.shape[:2] == (ch, cw) \
                and share:
            return image
        if out is None:
            out = np.empty((ch, cw, 3), np.uint8)
        if self.zoom == 1.0 and self.x0 == 0 and self.y0 == 0 and image.shape[:2] == (ch, cw):
            np.copyto(out, image)
            return out
        if self.zoom < 1 and self.x0 == 0 and self.y0 == 0:
            return cv2.resize(image, (cw, ch), dst=out, interpolation=cv2.INTER_AREA)
        interp = cv2.INTER_LINEAR if self.zoom < 1 else cv2.INTER_NEAREST
        # warpAffine's pixel centres are at integers; ours at +0.5: shift accordingly
        m[:, 2] += 0.5 * (self.zoom - 1.0)
        cv2.warpAffine(image, m, (cw, ch), dst=out, flags=interp, borderMode=cv2.BORDER_REPLICATE)
        return out
