"""distinct_frames: exact and near-duplicate frames grouped, true times of the pictures."""

import numpy as np
import pytest

from fauna_nb.video import ArrayVideo
from fauna_nb.video.distinct import distinct_frames, frame_difference


def _clip(repeats=(3, 2, 3, 1, 2), noise=1.5, seed=0):
    """Pictures of a square moving 6 px per picture, each shown ``repeats[k]`` times.

    Every repeat gets fresh noise (like a re-encoded frame), so repeats are
    near-duplicates, not exact ones.
    """
    rng = np.random.default_rng(seed)
    frames = []
    for k, r in enumerate(repeats):
        base = np.full((60, 80, 3), 200.0)
        base[20:40, 10 + 6 * k:30 + 6 * k] = 40
        for _ in range(r):
            frames.append(np.clip(base + rng.normal(0, noise, base.shape), 0, 255)
                          .astype(np.uint8))
    return np.stack(frames)


def test_groups_near_duplicates_and_gives_first_frames():
    video = ArrayVideo(_clip(), fps=25.0)
    d = distinct_frames(video)
    assert d.first.tolist() == [0, 3, 5, 8, 9]
    assert d.counts.tolist() == [3, 2, 3, 1, 2]
    assert d.group.tolist() == [0, 0, 0, 1, 1, 2, 2, 2, 3, 4, 4]
    assert [g.tolist() for g in d.groups()][1] == [3, 4]
    assert d.representative(7) == 5
    assert video.distinct_frames().first.tolist() == d.first.tolist()


def test_exact_duplicates_only_with_zero_threshold():
    frames = _clip(noise=0.0)
    d0 = distinct_frames(frames, 0.0, fps=10.0)
    assert d0.first.tolist() == [0, 3, 5, 8, 9]
    noisy = distinct_frames(_clip(noise=1.5), 0.0, fps=10.0)
    assert len(noisy) == len(_clip())  # noise: nothing repeats exactly


def test_true_times():
    d = distinct_frames(_clip(), fps=10.0)
    np.testing.assert_allclose(d.times("first"), [0.0, 0.3, 0.5, 0.8, 0.9])
    np.testing.assert_allclose(d.times("centre"), [0.1, 0.35, 0.6, 0.8, 0.95])
    np.testing.assert_allclose(d.times("uniform"), np.arange(5) * 1.1 / 5)
    with pytest.raises(ValueError, match="mode"):
        d.times("middle")


def test_frame_difference_sees_a_small_moving_part():
    a = np.full((200, 300), 200, np.uint8)
    b = a.copy()
    b[100:120, 100:130] = 30  # 1 % of the picture changes
    assert frame_difference(a, a) == 0.0
    assert frame_difference(a, b, size=300) > 50


@pytest.mark.parametrize("kwargs, err", [({"threshold": -1}, ValueError),
                                         ({"size": 2}, ValueError),
                                         ({"frames": range(0, 99)}, ValueError)])
def test_bad_input(kwargs, err):
    with pytest.raises(err):
        distinct_frames(_clip(), **kwargs)
    with pytest.raises(TypeError, match="len"):
        distinct_frames(object())


def test_muybridge_clip_first_stride():
    from fauna_nb.data import race_horse

    with race_horse() as video:
        d = distinct_frames(video, frames=range(0, 24))
    # frames 0-23 hold 10 distinct photographs (each shown 2-3 frames)
    assert d.first[d.first < 24].tolist() == [0, 3, 5, 8, 10, 12, 15, 17, 20, 22]
