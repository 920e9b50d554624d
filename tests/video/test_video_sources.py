"""Image sequences, in-memory arrays, the dispatcher's errors, and the frame cache."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fauna_nb.video import (
    DEFAULT_FPS,
    ArrayVideo,
    FrameCache,
    ImageSequence,
    natural_key,
    open_video,
)


def _write_pngs(folder, frames, names):
    folder.mkdir(exist_ok=True)
    for f, name in zip(frames, names, strict=True):
        assert cv2.imwrite(str(folder / name), cv2.cvtColor(f, cv2.COLOR_RGB2BGR))


# -- natural sort ----------------------------------------------------------------------------
def test_natural_key_orders_numbers_by_value():
    names = ["img10.png", "img2.png", "IMG1.png", "img1b.png", "img100.png", "a.png"]
    assert sorted(names, key=natural_key) == [
        "a.png", "IMG1.png", "img1b.png", "img2.png", "img10.png", "img100.png"]


# -- image sequences -------------------------------------------------------------------------
def test_folder_sequence_is_sorted_naturally_and_lossless(tmp_path, numbered_frames):
    frames = numbered_frames(12)
    order = list(range(12))
    names = [f"frame_{i}.png" for i in order]  # frame_10 sorts after frame_9 only naturally
    _write_pngs(tmp_path / "seq", frames, names)
    (tmp_path / "seq" / "notes.txt").write_text("ignored")
    with open_video(tmp_path / "seq") as video:
        assert isinstance(video, ImageSequence)
        assert len(video) == 12 and video.fps == DEFAULT_FPS == 25.0
        assert video.shape == (12, 48, 64, 3)
        assert [p.name for p in video.files] == names
        for i in range(12):
            assert np.array_equal(video[i], frames[i])
        assert np.array_equal(video.read_all(), frames)


def test_glob_pattern_and_explicit_list(tmp_path, numbered_frames):
    frames = numbered_frames(5)
    _write_pngs(tmp_path, frames, [f"shot{i:03d}.png" for i in range(5)])
    with open_video(str(tmp_path / "shot00[1-3].png"), fps=10) as video:
        assert len(video) == 3 and video.fps == 10
        assert np.array_equal(video[0], frames[1])
    files = [tmp_path / "shot004.png", tmp_path / "shot000.png"]
    with open_video(files) as video:  # an explicit list keeps its order
        assert np.array_equal(video[0], frames[4]) and np.array_equal(video[1], frames[0])


def test_single_image_and_grey_or_16_bit_images_become_rgb(tmp_path):
    grey = np.arange(48 * 64, dtype=np.uint16).reshape(48, 64) * 20
    assert cv2.imwrite(str(tmp_path / "deep.png"), grey)
    with open_video(tmp_path / "deep.png") as video:
        frame = video[0]
        assert len(video) == 1 and frame.shape == (48, 64, 3) and frame.dtype == np.uint8
        assert np.array_equal(frame[..., 0], frame[..., 2])
        assert np.array_equal(frame[..., 0], (grey >> 8).astype(np.uint8))


def test_sequence_with_mixed_sizes_raises_on_the_odd_frame(tmp_path, numbered_frames):
    _write_pngs(tmp_path, numbered_frames(2), ["a1.png", "a2.png"])
    _write_pngs(tmp_path, numbered_frames(1, h=20, w=20), ["a3.png"])
    with open_video(tmp_path) as video:
        video[1]
        with pytest.raises(ValueError, match="one size"):
            video[2]


def test_unreadable_image_in_sequence(tmp_path, numbered_frames):
    _write_pngs(tmp_path, numbered_frames(1), ["b1.png"])
    (tmp_path / "b2.png").write_bytes(b"garbage")
    with open_video(tmp_path) as video:
        with pytest.raises(ValueError, match="cannot read"):
            video[1]


def test_empty_folder_and_unmatched_glob(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no images"):
        open_video(tmp_path / "empty")
    with pytest.raises(FileNotFoundError, match="no files match"):
        open_video(str(tmp_path / "*.png"))
    with pytest.raises(FileNotFoundError, match="not found"):
        open_video([tmp_path / "missing.png"])


# -- arrays ------------------------------------------------------------------------------------
def test_array_video_returns_read_only_views(numbered_frames):
    frames = numbered_frames(7)
    video = open_video(frames)
    assert isinstance(video, ArrayVideo)
    assert video.shape == frames.shape and video.fps == 25.0 and video.path is None
    f = video[-2]
    assert np.shares_memory(f, frames) and np.array_equal(f, frames[5])
    with pytest.raises(ValueError):
        f[0, 0, 0] = 1
    assert [int(g[40, 2, 0]) for g in video] == [int(frames[i, 40, 2, 0]) for i in range(7)]
    assert np.array_equal(video[1:3], frames[1:3])


def test_grey_array_frames_become_rgb(numbered_frames):
    grey = numbered_frames(3)[..., 1].copy()
    video = open_video(grey, fps=50)
    assert video.shape == (3, 48, 64, 3) and video.fps == 50
    assert np.array_equal(video[2], np.repeat(grey[2][..., None], 3, axis=2))


@pytest.mark.parametrize("bad, error, match", [
    (np.zeros((2, 4, 4, 3), np.float32), TypeError, "uint8"),
    (np.zeros((2, 4, 4, 4), np.uint8), ValueError, "shape"),
    (np.zeros((4, 4), np.uint8), ValueError, "shape"),
    (np.zeros((0, 4, 4, 3), np.uint8), ValueError, "at least one"),
])
def test_bad_arrays(bad, error, match):
    with pytest.raises(error, match=match):
        open_video(bad)


@pytest.mark.parametrize("source", [42, 3.5, None, [1, 2, 3], {"a": 1}])
def test_unsupported_source_type(source):
    with pytest.raises(TypeError, match="source must be|list source"):
        open_video(source)


def test_open_video_passes_an_open_source_through(numbered_frames):
    video = open_video(numbered_frames(2))
    assert open_video(video) is video
    with pytest.raises(ValueError, match="returned as it is"):
        open_video(video, fps=3)


# -- the cache ----------------------------------------------------------------------------------
def _arr(k, nbytes=100):
    return np.full(nbytes, k, np.uint8)


def test_frame_cache_evicts_least_recently_used():
    cache = FrameCache(300)
    for k in range(3):
        cache.put(k, _arr(k))
    assert cache.get(0) is not None  # 0 becomes most recent
    cache.put(3, _arr(3))  # evicts 1, the least recent
    assert cache.keys() == [2, 0, 3]
    assert cache.nbytes == 300 and len(cache) == 3
    info = cache.info()
    assert (info.hits, info.misses) == (1, 0)
    assert cache.get(1) is None and cache.info().misses == 1


def test_frame_cache_budget_and_read_only():
    cache = FrameCache(250)
    cache.put(0, _arr(0, 300))  # bigger than the budget: not stored
    assert len(cache) == 0
    a = _arr(1, 200)
    cache.put(1, a)
    assert not a.flags.writeable
    cache.put(1, _arr(1, 150))  # replacing a key frees the old bytes
    assert cache.nbytes == 150
    cache.put(2, _arr(2, 100))  # exactly fills the budget
    assert cache.nbytes == 250 and cache.keys() == [1, 2]
    cache.put(3, _arr(3, 100))
    assert cache.nbytes == 200 and cache.keys() == [2, 3]
    cache.clear()
    assert cache.nbytes == 0 and len(cache) == 0


@pytest.mark.parametrize("budget, error", [(-1, ValueError), (1.5, TypeError), (True, TypeError)])
def test_frame_cache_rejects_bad_budgets(budget, error):
    with pytest.raises(error):
        FrameCache(budget)


@pytest.mark.parametrize("cache_mb, error", [(-1, ValueError), ("big", TypeError),
                                             (float("inf"), ValueError)])
def test_open_video_rejects_bad_cache_budgets(numbered_frames, cache_mb, error):
    with pytest.raises(error, match="cache_mb"):
        open_video(numbered_frames(2), cache_mb=cache_mb)


@settings(max_examples=60, deadline=None)
@given(budget=st.integers(0, 1000),
       ops=st.lists(st.tuples(st.booleans(), st.integers(0, 9), st.integers(1, 400)),
                    max_size=60))
def test_frame_cache_matches_a_reference_lru(budget, ops):
    """Random puts and gets against a plain list model of an LRU with a byte budget."""
    cache = FrameCache(budget)
    model: list[tuple[int, int]] = []  # (key, nbytes), least recent first
    for is_put, key, size in ops:
        if is_put:
            model = [(k, s) for k, s in model if k != key]
            if size <= budget:
                while model and sum(s for _, s in model) + size > budget:
                    model.pop(0)
                model.append((key, size))
            cache.put(key, np.zeros(size, np.uint8))
        else:
            hit = cache.get(key)
            entry = [(k, s) for k, s in model if k == key]
            assert (hit is not None) == bool(entry)
            if entry:
                model.remove(entry[0])
                model.append(entry[0])
        assert cache.keys() == [k for k, _ in model]
        assert cache.nbytes == sum(s for _, s in model) <= budget


def test_gif_fallback_reader(tmp_path, numbered_frames):
    if not hasattr(cv2, "imwriteanimation"):
        pytest.skip("this OpenCV cannot write GIFs")
    from fauna_nb.video.dispatch import _gif_fallback

    anim = cv2.Animation()
    anim.frames = [cv2.cvtColor(f, cv2.COLOR_RGB2BGR) for f in numbered_frames(4)]
    anim.durations = [100] * 4
    path = tmp_path / "slow.gif"
    assert cv2.imwriteanimation(str(path), anim)
    video = _gif_fallback(path, None, 16)
    assert len(video) == 4 and video.fps == pytest.approx(10) and video.path == path
    (tmp_path / "bad.gif").write_bytes(b"GIF89a nonsense")
    with pytest.raises(ValueError, match="corrupt|cannot read"):
        open_video(tmp_path / "bad.gif")


def test_every_source_has_timestamps_at_its_frame_rate(numbered_frames):
    video = open_video(numbered_frames(5), fps=10)
    assert np.array_equal(video.timestamps, np.arange(5) / 10)
    assert np.array_equal(video.times, video.timestamps)
    assert video.time(4) == pytest.approx(0.4)
