"""Otsu silhouettes (fauna_nb.image.silhouette)."""

import numpy as np
import pytest

from fauna_nb.image.silhouette import otsu_silhouette


def _scene():
    img = np.full((40, 60, 3), 210, np.uint8)
    img[10:30, 20:45] = 40  # a dark animal on a light background
    return img


def test_dark_animal_light_background():
    mask = otsu_silhouette(_scene(), blur=0)
    truth = np.zeros((40, 60), bool)
    truth[10:30, 20:45] = True
    np.testing.assert_array_equal(mask, truth)
    np.testing.assert_array_equal(otsu_silhouette(_scene(), blur=0, dark=False), ~truth)
    cut = otsu_silhouette(_scene()[..., 0], blur=3, ground_y=20)
    assert cut[12, 30] and not cut[25:].any()


def test_bad_images_are_refused():
    with pytest.raises(ValueError, match=r"\(h, w\[, 3\]\) uint8"):
        otsu_silhouette(np.zeros((4, 4), float))
    with pytest.raises(ValueError, match="uint8"):
        otsu_silhouette(np.zeros(5, np.uint8))
