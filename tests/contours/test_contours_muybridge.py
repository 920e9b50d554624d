"""Tracking the back and belly of Muybridge's galloping horse on the real clip.

The contours are chosen automatically from the Otsu-thresholded silhouette of
frame 0: the back is the top boundary of the trunk between the tail root and
the jockey, the belly the bottom boundary of the trunk between the legs. The
check uses each frame's own Otsu silhouette, computed here independently of
the tracker (which only sees the edge pipeline's output).
"""

import cv2
import numpy as np
import pytest

from fauna_nb.contours import FAST_FLOW, ContourTrack, FrameStatus, track
from fauna_nb.data import race_horse_path

N_FRAMES = 11  # frame 0 (drawn) + 10 tracked frames


def silhouette(rgb):
    """The horse (with rider): largest dark component of the Otsu threshold, bool (h, w)."""
    g = cv2.medianBlur(np.ascontiguousarray(rgb.max(axis=2)), 5)
    _, m = cv2.threshold(g, 0, 255, cv2.THRESH_BINARY_INV + cv2.THRESH_OTSU)
    m = m > 0
    m[int(0.9 * m.shape[0]):] = False  # the track at the bottom of the picture
    _, lab, stats, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8))
    return lab == 1 + np.argmax(stats[1:, cv2.CC_STAT_AREA])


def distance_to_silhouette_edge(mask):
    """Distance (pixels) of every pixel to the nearest boundary pixel of ``mask``."""
    inner = cv2.erode(mask.astype(np.uint8), np.ones((3, 3), np.uint8))
    edge = (mask.astype(np.uint8) - inner) > 0
    return cv2.distanceTransform((~edge).astype(np.uint8), cv2.DIST_L2, 5)


def trunk_contours(mask):
    """Back and belly polylines (pixels) from the silhouette of one frame."""
    h, w = mask.shape
    top = np.full(w, -1)
    end = np.full(w, -1)  # last row of the first foreground run from the top
    for x in range(w):
        ys = np.flatnonzero(mask[:, x])
        if ys.size:
            top[x] = ys[0]
            gaps = np.flatnonzero(np.diff(ys) > 1)
            end[x] = ys[gaps[0]] if gaps.size else ys[-1]
    thick = np.where(top >= 0, end - top, 0)
    x0 = np.flatnonzero(thick > 80)[0]  # tail root: where the body gets thick
    rises = np.flatnonzero((np.diff(top) < -20) & (np.arange(w - 1) > x0))
    x1 = rises[0]  # the rider: the outline jumps up
    bx = np.arange(x0 + 10, x1 - 10, 8)
    back = np.column_stack([bx + 0.5, top[bx].astype(float)])  # top edge of the top pixel
    front = np.arange(int(x0 + 0.6 * (x1 - x0)), x1 - 5)
    belly_cols = front[end[front] <= end[front].min() + 15]  # between the legs
    ux = np.arange(belly_cols.min() + 3, belly_cols.max() - 2, 6)
    belly = np.column_stack([ux + 0.5, end[ux] + 1.0])  # bottom edge of the bottom pixel
    return back, belly


@pytest.fixture(scope="module")
def clip():
    from fauna_nb import video as video_mod
    video = video_mod.open_video(race_horse_path())
    yield video
    video.close()


@pytest.mark.parametrize("flow", [None, FAST_FLOW],
                         ids=["flow-default", "flow-fast"])
def test_back_and_belly_follow_the_silhouette(clip, flow):
    frames = np.stack([clip[i] for i in range(N_FRAMES)])
    masks = [silhouette(f) for f in frames]
    back_pts, belly_pts = trunk_contours(masks[0])
    assert len(back_pts) >= 10 and len(belly_pts) >= 4
    back = ContourTrack.from_points("back", len(clip), 0, back_pts)
    belly = ContourTrack.from_points("belly", len(clip), 0, belly_pts)
    res = track(clip, [back, belly], range(N_FRAMES), progress=False, flow=flow)
    assert (back.status[1:N_FRAMES] == FrameStatus.TRACKED).all()
    worst = {}
    for f in range(N_FRAMES):
        dist = distance_to_silhouette_edge(masks[f])
        for t in (back, belly):
            p = t.points[f]
            xi = np.clip(p[:, 0].astype(int), 0, dist.shape[1] - 1)
            yi = np.clip(p[:, 1].astype(int), 0, dist.shape[0] - 1)
            worst[t.name] = max(worst.get(t.name, 0.0), float(dist[yi, xi].max()))
    print(f"Muybridge ({'fast' if flow else 'default'} flow), {N_FRAMES - 1} tracked frames: "
          f"max distance to the silhouette edge "
          f"back {worst['back']:.2f} px, belly {worst['belly']:.2f} px; "
          f"median iterations {res.table['iterations'].median():.0f}")
    assert worst["back"] <= 3.0 and worst["belly"] <= 3.0
