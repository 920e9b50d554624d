"""The PyAV back end on the bundled H.264 clip, its truncated copies and bad input."""

from __future__ import annotations

import dataclasses

import av
import numpy as np
import pytest

from fauna_nb.data import race_horse_path
from fauna_nb.video import catalogue, open_video
from fauna_nb.video.pyav_file import PyAVVideo


def _sequential(path, digest=None):
    """pts (and digests) of a full sequential decode (no seeking, rejected packets skipped)."""
    pts, digests = [], []

    def keep(frames):
        for f in frames:
            pts.append(f.pts)
            if digest is not None:
                digests.append(digest(f.to_ndarray(format="rgb24")))

    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        for packet in container.demux(stream):
            if packet.size:
                try:
                    keep(stream.codec_context.decode(packet))
                except av.error.InvalidDataError:
                    pass
        keep(stream.codec_context.decode(None))
    return pts, digests


def _sequential_pts(path):
    return _sequential(path)[0]


def test_bundled_clip_every_frame_stepping_backward(horse_digests):
    """All 540 frames reached by backward stepping equal an independent sequential decode."""
    assert len(_sequential_pts(race_horse_path())) == 540
    with open_video(race_horse_path(), cache_mb=64) as video:
        assert isinstance(video, PyAVVideo) and len(video) == 540
        for i in range(len(video) - 1, -1, -1):
            assert horse_digests.of(video[i]) == horse_digests[i], i
        assert video.constant_rate and video.rotation == 0 and video.codec == "h264"
        assert np.array_equal(video.timestamps, np.arange(540) / video.fps)
        assert video.times is not None and not video.timestamps.flags.writeable


@pytest.mark.parametrize("keep", [0.9])
def test_truncated_fast_start_clip_has_the_sequential_length(tmp_path, horse_bytes, keep,
                                                             horse_digests, mp4_surgery):
    path = tmp_path / "cut.mp4"
    path.write_bytes(mp4_surgery.truncated_copy(horse_bytes, keep))
    expected, digests = _sequential(path, horse_digests.of)
    with open_video(path) as video:
        assert video.reported_frames == 540
        assert len(video) == len(expected)
        assert np.array_equal(video.index.pts, np.sort(expected))
        n = len(video)
        for i in (n - 1, n - 2, 0, n // 2, n - 3):
            assert horse_digests.of(video[i]) == digests[i], i
        # all but the last frames also equal the uncut clip's (the last may lack data)
        for i in (0, n // 2, n - 8):
            assert horse_digests.of(video[i]) == horse_digests[i], i


def test_the_index_is_built_once_per_file_version(tmp_path, horse_bytes):
    path = tmp_path / "clip.mp4"
    path.write_bytes(horse_bytes)
    with open_video(path, cache_mb=0) as a, open_video(path, cache_mb=0) as b:
        assert a.index is b.index
    before = {p.name for p in tmp_path.iterdir()}
    assert before == {"clip.mp4"}  # nothing written beside the user's file


def test_empty_file_names_the_file_and_the_problem(tmp_path):
    path = tmp_path / "empty.mp4"
    path.write_bytes(b"")
    with pytest.raises(ValueError, match=r"cannot read .*empty\.mp4.* empty \(0 bytes\)"):
        open_video(path)


def test_not_a_video_names_the_file_and_what_was_expected(tmp_path):
    path = tmp_path / "notes.mp4"
    path.write_text("meeting notes, not a video\n" * 50)
    with pytest.raises(ValueError, match=r"cannot read .*notes\.mp4.*expected a video file"):
        open_video(path)


def test_audio_only_file_has_no_video_stream(tmp_path):
    path = tmp_path / "sound.mka"
    with av.open(str(path), "w") as out:
        stream = out.add_stream("mp2", rate=44100)
        for i in range(5):
            frame = av.AudioFrame.from_ndarray(np.zeros((1, 1152), np.int16), format="s16",
                                               layout="mono")
            frame.sample_rate, frame.pts = 44100, i * 1152
            for packet in stream.encode(frame):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    with pytest.raises(ValueError, match=r"sound\.mka.*no video stream.*audio"):
        open_video(path)


def test_unknown_codec_is_named_as_undecodable(tmp_path):
    entry = dataclasses.replace(catalogue.KINDS[0], suffix=".mkv")
    good = catalogue.write_entry(entry, tmp_path / "good.mkv", catalogue.pattern_frames(6))
    data = good.read_bytes()
    assert data.count(b"V_MPEG4/ISO/AVC") == 1
    bogus = tmp_path / "bogus.mkv"  # a Matroska codec id FFmpeg has never heard of
    bogus.write_bytes(data.replace(b"V_MPEG4/ISO/AVC", b"V_FAUNA/NB/TEST"))
    with pytest.raises(ValueError, match=r"bogus\.mkv.*codec.*no decoder"):
        open_video(bogus)


def test_index_mode_is_checked():
    with pytest.raises(ValueError, match="index mode"):
        open_video(race_horse_path(), index="guess")


def test_threads_sharing_one_video_get_the_right_frames(horse_digests):
    import threading

    errors = []
    with open_video(race_horse_path(), cache_mb=16) as video:

        def worker(seed):
            for i in np.random.default_rng(seed).integers(0, 540, 8):
                if horse_digests.of(video[int(i)]) != horse_digests[int(i)]:
                    errors.append(int(i))

        threads = [threading.Thread(target=worker, args=(s,)) for s in (1, 2, 3)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
    assert errors == []
