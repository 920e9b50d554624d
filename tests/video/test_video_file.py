"""Video files: the sample H.264 clip, synthetic encodes, truncated and broken files."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

import fauna_nb
from fauna_nb.data import race_horse, race_horse_path
from fauna_nb.video import FileVideo, OpenCVVideo, VideoSource, open_video
from fauna_nb.video.frame_index import Decoder
from fauna_nb.video.pyav_file import PyAVVideo


@pytest.fixture
def horse():
    with open_video(race_horse_path()) as video:
        yield video


def test_sample_clip_properties(horse):
    assert isinstance(horse, FileVideo) and isinstance(horse, VideoSource)
    assert len(horse) == 540
    assert horse.shape == (540, 540, 960, 3)
    assert (horse.width, horse.height) == (960, 540)
    assert horse.fps == pytest.approx(23.98, abs=0.01)
    assert horse.path == race_horse_path()
    assert horse.duration == pytest.approx(540 / horse.fps)
    assert horse.time(48) == pytest.approx(48 / horse.fps)
    frame = horse[0]
    assert frame.shape == (540, 960, 3) and frame.dtype == np.uint8
    assert not frame.flags.writeable


def test_race_horse_helper_and_top_level_open_video():
    with race_horse(cache_mb=16) as video:
        assert len(video) == 540
    assert fauna_nb.open_video is open_video


def test_sequential_read_matches_independent_decode(horse, horse_digests):
    assert len(horse_digests) == len(horse)
    for i, frame in enumerate(horse):
        assert horse_digests.of(frame) == horse_digests[i], i


def test_random_access_matches_sequential_decode(horse, horse_digests):
    rng = np.random.default_rng(3)
    for i in rng.integers(0, len(horse), 20):
        assert horse_digests.of(horse[int(i)]) == horse_digests[i], i


def test_backward_stepping_is_correct_and_decodes_in_runs(horse, horse_digests):
    start = 300
    horse[start]  # position the decoder
    misses_before = horse.cache_info().misses
    for i in range(start - 1, start - 121, -1):
        assert horse_digests.of(horse[i]) == horse_digests[i], i
    misses = horse.cache_info().misses - misses_before
    # runs of >= 4 frames are decoded per miss, so at most 120 / 4 misses (+1 slack)
    assert misses <= 31


def test_negative_numpy_and_slice_indices(horse, horse_digests):
    assert horse_digests.of(horse[-1]) == horse_digests[-1]
    assert horse_digests.of(horse[np.int64(5)]) == horse_digests[5]
    stack = horse[10:16:2]
    assert stack.shape == (3, 540, 960, 3)
    assert [horse_digests.of(f) for f in stack] == [horse_digests[i] for i in (10, 12, 14)]
    assert horse[5:5].shape == (0, 540, 960, 3)


@pytest.mark.parametrize("index", [540, 10_000, -541])
def test_out_of_range_index_raises_index_error(horse, index):
    with pytest.raises(IndexError, match=r"out of range.*540 frames"):
        horse[index]


@pytest.mark.parametrize("index", [1.0, "3", True, None])
def test_non_integer_index_raises_type_error(horse, index):
    with pytest.raises(TypeError, match="int or a slice"):
        horse[index]


def test_cache_respects_its_budget(horse_digests):
    frame_bytes = 540 * 960 * 3
    with open_video(race_horse_path(), cache_mb=10) as video:
        for i in range(40):
            assert horse_digests.of(video[i]) == horse_digests[i]
            info = video.cache_info()
            assert info.nbytes <= 10 * 2**20
            assert info.n_frames <= (10 * 2**20) // frame_bytes
        assert info.max_bytes == 10 * 2**20


def test_disabled_cache_still_reads_correctly(horse_digests):
    with open_video(race_horse_path(), cache_mb=0) as video:
        for i in (7, 6, 5, 100):
            assert horse_digests.of(video[i]) == horse_digests[i]
        assert video.cache_info().n_frames == 0


def test_fps_override():
    with open_video(race_horse_path(), fps=12.5, cache_mb=8) as video:
        assert video.fps == 12.5


@pytest.mark.parametrize("fps, error", [(0, ValueError), (-3, ValueError),
                                        (float("nan"), ValueError), ("25", TypeError)])
def test_bad_fps(fps, error):
    with pytest.raises(error, match="fps"):
        open_video(race_horse_path(), fps=fps)


def test_closed_video_refuses_access():
    video = open_video(race_horse_path(), cache_mb=8)
    with video:
        video[3]
    assert video.closed
    with pytest.raises(ValueError, match="closed"):
        video[3]
    video.close()  # twice is fine


def test_truncated_mp4_yields_its_readable_frames(tmp_path, horse_bytes, horse_digests,
                                                  mp4_surgery):
    path = tmp_path / "cut.mp4"
    path.write_bytes(mp4_surgery.truncated_copy(horse_bytes, 0.5))
    with open_video(path) as video:
        assert video.reported_frames == 540  # the index still promises every frame
        assert 100 < len(video) < 540
        n = len(video)
        for i in (n - 1, n - 2, 0, n // 2):  # random access near the real end
            assert horse_digests.of(video[i]) == horse_digests[i]
        with pytest.raises(IndexError, match="out of range"):
            video[n]
    with open_video(path) as video:
        frames = [horse_digests.of(f) for f in video]
        assert frames == horse_digests[: len(frames)]
        assert len(frames) == len(video)


def test_fast_start_rewrite_is_lossless(tmp_path, horse_bytes, horse_digests, mp4_surgery):
    path = tmp_path / "fast.mp4"
    path.write_bytes(mp4_surgery.faststart(horse_bytes))
    with open_video(path) as video:
        assert len(video) == 540
        assert horse_digests.of(video[123]) == horse_digests[123]


def test_mp4_cut_before_its_index_is_unreadable(tmp_path, horse_bytes):
    path = tmp_path / "cut_no_index.mp4"
    path.write_bytes(horse_bytes[: len(horse_bytes) // 2])  # moov is at the end: lost
    with pytest.raises(ValueError, match="cannot read"):
        open_video(path)


def test_mp4_with_index_but_no_frame_data_has_zero_frames(tmp_path, horse_bytes, mp4_surgery):
    path = tmp_path / "empty.mp4"
    path.write_bytes(mp4_surgery.truncated_copy(horse_bytes, 0.0))
    with pytest.raises(ValueError, match="zero readable frames|cannot read"):
        open_video(path)


@pytest.mark.parametrize("content", [b"", b"not a video at all " * 100,
                                     bytes(np.random.default_rng(0).integers(0, 256, 5000,
                                                                              np.uint8))])
def test_corrupt_file_raises_value_error(tmp_path, content):
    path = tmp_path / "broken.mp4"
    path.write_bytes(content)
    with pytest.raises(ValueError, match="cannot read|zero readable"):
        open_video(path)


def test_missing_file_raises_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such video"):
        open_video(tmp_path / "nope.mp4")
    with pytest.raises(FileNotFoundError, match="not found"):
        FileVideo(tmp_path / "nope.mp4")


@pytest.mark.parametrize("fourcc, suffix", [("mp4v", ".mp4"), ("MJPG", ".avi")])
def test_synthetic_encode_random_access_equals_sequential(tmp_path, write_video,
                                                          numbered_frames, fourcc, suffix):
    frames = numbered_frames(40)
    path = tmp_path / f"synthetic{suffix}"
    write_video(path, frames, fourcc, fps=30)
    with open_video(path, max_chunk=8) as video:
        assert len(video) == 40 and video.fps == pytest.approx(30)
        sequential = [f.copy() for f in video]
    with open_video(path, max_chunk=8) as video:
        for i in [39, 38, 37, 20, 0, 25, 24, 23, 22, 5]:
            assert np.array_equal(video[i], sequential[i]), i
        # lossy codecs: frames stay close to what was encoded
        for i in (0, 17, 39):
            assert np.abs(sequential[i].astype(int) - frames[i]).mean() < 6


def test_truncated_avi_yields_its_readable_frames(tmp_path, write_video, numbered_frames):
    frames = numbered_frames(40)
    full = tmp_path / "full.avi"
    write_video(full, frames, "MJPG")
    with open_video(full) as video:
        reference = [f.copy() for f in video]
    data = full.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with open_video(cut) as video:
        assert 0 < len(video) < 40
        got = list(video)
        assert len(got) == len(video)
        for i, f in enumerate(got):
            assert np.array_equal(f, reference[i])
        assert np.array_equal(video[len(video) - 1], reference[len(video) - 1])


def test_gif_reads_all_frames_with_its_frame_rate(tmp_path, numbered_frames):
    if not hasattr(cv2, "imwriteanimation"):
        pytest.skip("this OpenCV cannot write GIFs")
    frames = numbered_frames(6)
    anim = cv2.Animation()
    anim.frames = [cv2.cvtColor(f, cv2.COLOR_RGB2BGR) for f in frames]
    anim.durations = [40] * 6
    path = tmp_path / "clip.gif"
    assert cv2.imwriteanimation(str(path), anim)
    with open_video(path) as video:
        assert len(video) == 6
        assert video.fps == pytest.approx(25)
        for i in range(6):  # the GIF palette is dithered: compare region means
            got = video[i].astype(float)
            assert np.abs(got[30:, :].mean((0, 1)) - frames[i][30:, :].mean((0, 1))).max() < 4
            assert np.abs(got[10:18, 12 + i:20 + i].mean((0, 1)) - (255, 40, 40)).max() < 25


def test_opencv_seek_that_misses_falls_back_to_decoding_forward(tmp_path, write_video,
                                                                  numbered_frames, monkeypatch):
    path = tmp_path / "synthetic.mp4"
    write_video(path, numbered_frames(30), "mp4v")
    with open_video(path, backend="opencv") as video:
        reference = [f.copy() for f in video]
    with open_video(path, cache_mb=0, backend="opencv") as video:
        assert isinstance(video, OpenCVVideo)
        monkeypatch.setattr(OpenCVVideo, "_landed", lambda self, index: False)  # seeks "miss"
        for i in (25, 3, 29, 10):
            assert np.array_equal(video[i], reference[i]), i
        assert len(video) == 30


def test_pyav_seek_that_lands_late_falls_back_to_earlier_key_frames(monkeypatch):
    with open_video(race_horse_path(), cache_mb=0) as video:
        reference = {i: video[i].copy() for i in (0, 100, 101, 300)}
    late = Decoder.seek

    def seek_too_far(self, pts):  # every seek lands on the last key frame
        late(self, int(self.stream.duration or 0) * 10)

    monkeypatch.setattr(Decoder, "seek", seek_too_far)
    with open_video(race_horse_path(), cache_mb=0) as video:
        assert isinstance(video, PyAVVideo)
        for i in (300, 100, 101, 0):
            assert np.array_equal(video[i], reference[i]), i


def test_backend_choice_and_its_errors():
    with FileVideo(race_horse_path(), cache_mb=8) as video:
        assert isinstance(video, PyAVVideo) and video.backend == "pyav"
    with FileVideo(race_horse_path(), backend="opencv", cache_mb=8) as video:
        assert isinstance(video, OpenCVVideo) and isinstance(video, FileVideo)
    with pytest.raises(ValueError, match="backend must be one of"):
        open_video(race_horse_path(), backend="gstreamer")


def test_without_pyav_file_video_warns_and_uses_opencv(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "av", None)  # "import av" now fails
    with pytest.warns(UserWarning, match="PyAV"):
        video = FileVideo(race_horse_path(), cache_mb=8)
    with video:
        assert isinstance(video, OpenCVVideo) and len(video) == 540


def test_recycled_buffers_never_overwrite_frames_still_held(horse_digests):
    # OpenCV decodes into recycled buffers; PyAV allocates each frame
    with open_video(race_horse_path(), cache_mb=8, backend="opencv") as video:  # ~5 frames
        held = {i: video[i] for i in (0, 1, 2)}
        view = video[3][100:200, 100:300]  # a view keeps its frame alive too
        view_digest = horse_digests.of(view)
        for i in range(4, 60):
            assert horse_digests.of(video[i]) == horse_digests[i]
        assert video._spares  # evicted frames nobody held were kept for reuse
        for i, frame in held.items():
            assert horse_digests.of(frame) == horse_digests[i]
        assert horse_digests.of(view) == view_digest
