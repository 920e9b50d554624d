"""Silhouette force: foreground masks and their boundary as the tracker's edge image."""

import numpy as np
import pytest
from contour_scenes import blob, distance_to_polygon, render, rigid

from fauna_nb.contours import ContourTrack, track
from fauna_nb.contours.silhouette import (
    SilhouetteEdges,
    background_masks,
    foreground_mask,
    silhouette_edge,
)


def _scene(n=6):
    shape0 = blob(96)
    polys = [rigid(shape0, 0.0, (150 + 3 * t, 120)) for t in range(n)]
    frames = np.stack([render(p, shape=(240, 320)).copy() for p in polys])
    frames[:, 200:, :] = 60  # a dark ground band: not the animal
    frames[:, 30:40, 20:300] = 150  # an inner-contrast stripe in the background
    return frames, polys


@pytest.mark.parametrize("method", ["otsu", "adaptive"])
def test_mask_is_the_animal(method):
    frames, polys = _scene(1)
    m = foreground_mask(frames[0], method, ignore_below=200, block=101)
    import cv2

    truth = np.zeros(m.shape, np.uint8)
    cv2.fillPoly(truth, [np.round(polys[0] - 0.5).astype(np.int32)], 1)
    inter = (m & (truth > 0)).sum() / ((m | (truth > 0)).sum())
    assert inter > (0.97 if method == "otsu" else 0.6)
    e = silhouette_edge(m)
    assert e.dtype == np.float32 and e.max() == 1.0 and e[120, 150] == 0


def test_tracking_on_silhouette_edges():
    frames, polys = _scene()
    start = polys[0][::6]
    c = ContourTrack.from_points("out", len(frames), 0, start, closed=True)
    track(frames, c, range(len(frames)), edges=SilhouetteEdges(frames, ignore_below=200),
          progress=False)
    d = distance_to_polygon(c.points[-1], polys[-1])
    assert np.median(d) < 1.0


def test_background_masks_find_the_mover():
    frames, polys = _scene(6)
    rng = np.random.default_rng(5)
    empty = []
    for _ in range(10):  # the same background, no animal, its own camera noise
        e = render(polys[0] + 1000, shape=(240, 320), rng=rng).copy()
        e[200:], e[30:40, 20:300] = 60, 150
        empty.append(e)
    clip = np.concatenate([np.stack(empty), frames])
    masks = background_masks(clip, range(10, 16), learn_frames=10, min_area=100)
    assert len(masks) == 6
    assert masks[-1][120, 165] and not masks[-1][10, 10] and not masks[-1][35, 100]


def test_bad_input():
    with pytest.raises(ValueError, match="method"):
        foreground_mask(np.zeros((10, 10), np.uint8), "grabcut")
    with pytest.raises(ValueError, match="uint8"):
        foreground_mask(np.zeros((10, 10)), "otsu")
    with pytest.raises(ValueError, match="masks"):
        SilhouetteEdges(np.zeros((3, 10, 10, 3), np.uint8), masks=[np.zeros((10, 10))])
