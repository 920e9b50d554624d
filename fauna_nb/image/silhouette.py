"""A silhouette by Otsu's threshold: the animal against a plain background."""

from __future__ import annotations

import cv2
import numpy as np

__all__ = ["otsu_silhouette"]


def otsu_silhouette(image, *, blur: int = 3, dark: bool = True,
                    ground_y: int | None = None) -> np.ndarray:
    """The pixels on the animal, by Otsu's threshold of the grey image.

    Parameters
    ----------
    image : ndarray, shape (h, w) or (h, w, 3), uint8
        Frame (RGB or grey).
    blur : int
        Side of the Gaussian blur before thresholding (odd; 0: none).
    dark : bool
        The animal is darker than the background (True) or lighter.
    ground_y : int, optional
        Rows from this one down are background (the ground line and shadows).

    Returns
    -------
    ndarray of bool, shape (h, w)

    Raises
    ------
    ValueError
        Not an ``(h, w[, 3])`` uint8 image.
    """
    img = np.asarray(image)
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_RGB2GRAY)
    if img.ndim != 2 or img.dtype != np.uint8:
        raise ValueError(f"image must be (h, w[, 3]) uint8, got {img.shape} {img.dtype}")
    if blur:
        img = cv2.GaussianBlur(img, (int(blur), int(blur)), 0)
    flag = cv2.THRESH_BINARY_INV if dark else cv2.THRESH_BINARY
    _, mask = cv2.threshold(img, 0, 255, flag + cv2.THRESH_OTSU)
    mask = mask > 0
    if ground_y is not None:
        mask[int(ground_y):] = False
    return mask
