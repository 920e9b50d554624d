"""The video catalogue: every common kind of file, each frame checked against a sequential decode.

The files are encoded at test time with PyAV (``fauna_nb.video.catalogue``); the
reference is a plain sequential PyAV decode written here (every packet in file
order, packets the decoder rejects skipped, then the decoder drained), which
never seeks. fauna_nb's reader must give the same length and the same pixels in
any access order, and frame ``i`` must look like the ``i``-th picture encoded.
"""

from __future__ import annotations

import av
import cv2
import numpy as np
import pytest

from fauna_nb.video import catalogue, open_video
from fauna_nb.video.pyav_file import PyAVVideo

NAMES = [f"{e.name}{cut}" for e in catalogue.KINDS for cut in ("", "_cut90")]


@pytest.fixture(scope="session")
def made(tmp_path_factory):
    return catalogue.make_catalogue(tmp_path_factory.mktemp("catalogue"))


def sequential_decode(path):
    """(frames RGB as decoded -- not rotated --, pts, rotation) of a full sequential decode."""
    frames, pts, rotation = [], [], 0
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        ctx = stream.codec_context
        tb = stream.time_base

        def keep(decoded):
            nonlocal rotation
            for f in decoded:
                frames.append(f.to_ndarray(format="rgb24"))
                pts.append(f.pts)
                rotation = f.rotation or 0

        for packet in container.demux(stream):
            if packet.size == 0:
                continue
            try:
                keep(ctx.decode(packet))
            except av.error.InvalidDataError:
                continue
        try:
            keep(ctx.decode(None))
        except (av.error.FFmpegError, EOFError):
            pass
    return frames, np.asarray(pts, float) * float(tb), rotation


@pytest.fixture(scope="session")
def references(made):
    out = {}
    for name, path in made.items():
        try:
            out[name] = sequential_decode(path)
        except av.error.InvalidDataError:
            out[name] = None  # not openable at all
    return out


def _upright(rgb, rotation):
    return np.rot90(rgb, int(round(rotation / 90)) % 4)


@pytest.mark.parametrize("name", NAMES)
def test_every_frame_equals_the_sequential_decode(made, references, name):
    if name not in made:
        pytest.skip(f"this FFmpeg build cannot encode {catalogue.entry(name).codec}")
    path, ref = made[name], references[name]
    entry = catalogue.entry(name)
    if ref is None:  # the moov-at-end MP4 cut short: its index is gone
        assert name == "h264_moov_at_end_cut90"
        with pytest.raises(ValueError, match="cannot read.*moov_at_end_cut90"):
            open_video(path)
        return
    frames, seconds, rotation = ref
    expected = [np.ascontiguousarray(_upright(f, rotation)) for f in frames]
    if name.endswith("_cut90"):
        assert 0 < len(expected) < entry.n_frames  # the cut really lost frames
    else:
        assert len(expected) == entry.n_frames
    with open_video(path, cache_mb=0) as video:  # no cache: every access seeks or decodes on
        assert isinstance(video, PyAVVideo)
        assert len(video) == len(expected)
        assert video.shape[1:3] == expected[0].shape[:2]
        # a frame decoded from a cut-off packet is concealment where its data is missing
        # (MJPEG fills it from whatever buffer the decoder reuses): only its size is defined
        damaged = set(video.damaged_frames.tolist())
        assert len(damaged) <= 1  # at most the one packet the cut went through
        exact = [i for i in range(len(video)) if i not in damaged]
        order = np.random.default_rng(len(name)).permutation(exact)
        for i in order:
            assert np.array_equal(video[int(i)], expected[i]), (name, int(i))
    with open_video(path, max_chunk=8) as video:  # backward stepping through the cache
        for i in exact[::-1]:
            assert np.array_equal(video[i], expected[i]), (name, i)
        got = [f.copy() for f in video]
        assert len(got) == len(expected)
        assert all(np.array_equal(got[i], expected[i]) for i in exact)
        assert all(got[i].shape == expected[i].shape for i in damaged)
        # time stamps: the decoder's, and exactly i / fps when those are evenly spaced
        tick = float(video.index.time_base)
        if np.isnan(seconds).any():  # a raw stream: no time stamps, frames at the stated rate
            seconds = np.arange(len(video)) / video.fps
        np.testing.assert_allclose(video.timestamps, seconds - seconds[0], atol=1.5 * tick)
        assert video.fps == pytest.approx(entry.fps, rel=0.2 if entry.vfr else 1e-9)
        if entry.vfr:
            assert not video.constant_rate
            assert np.ptp(np.diff(video.timestamps)) > 0.05
        elif not name.endswith("_cut90"):  # a cut may lose frames in the middle too
            assert video.constant_rate
            assert np.array_equal(video.timestamps, np.arange(len(video)) / video.fps)
        assert video.times is not None and video.time(len(video) - 1) == video.timestamps[-1]


@pytest.mark.parametrize("name", [e.name for e in catalogue.KINDS])
def test_frame_i_is_the_i_th_picture_shown(made, name):
    """Lossy, but close to what was encoded: frame ``i`` is picture ``hidden + i``."""
    if name not in made:
        pytest.skip("encoder missing")
    entry = catalogue.entry(name)
    pictures = catalogue.pattern_frames(entry.n_frames + entry.hidden)[entry.hidden:]
    with open_video(made[name]) as video:
        assert video.rotation == entry.rotation
        for i in (0, 1, len(video) // 2, len(video) - 1):
            got = np.rot90(video[i], -entry.rotation // 90).astype(int)
            err = np.abs(got - pictures[i]).mean(axis=(0, 1)).max()
            others = [np.abs(got - pictures[j]).mean() for j in (i - 1, i + 1)
                      if 0 <= j < len(pictures)]
            assert err < 12, (name, i, err)
            assert all(err < o for o in others), (name, i)  # nearer to its own picture


def test_rotated_file_is_upright_like_opencv_shows_it(made):
    """OpenCV's FFmpeg backend applies the display matrix too: an independent check."""
    with open_video(made["h264_rotated"]) as video:
        assert (video.width, video.height) == (120, 160)  # encoded 160x120, shown rotated
        cap = cv2.VideoCapture(str(made["h264_rotated"]))
        for i in range(5):
            ok, bgr = cap.read()
            assert ok
            assert bgr.shape[:2] == video[i].shape[:2]
            assert np.abs(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB).astype(int) - video[i]).mean() < 2
        cap.release()


@pytest.mark.parametrize("degrees", [180, 270, -90])
def test_other_rotations_are_upright_like_opencv_shows_them(tmp_path, degrees):
    import dataclasses

    entry = dataclasses.replace(catalogue.entry("h264_rotated"), rotation=degrees, n_frames=6)
    path = catalogue.write_entry(entry, tmp_path / "turned.mp4", catalogue.pattern_frames(6))
    cap = cv2.VideoCapture(str(path))
    with open_video(path) as video:
        assert video.rotation == degrees % 360
        for i in range(len(video)):
            ok, bgr = cap.read()
            assert ok and bgr.shape == video[i].shape
            assert np.abs(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB).astype(int) - video[i]).mean() < 2
    cap.release()


@pytest.mark.parametrize("name", ["h264_bframes_cut90", "h265_cut90", "mjpeg_avi_cut90",
                                  "vp9_webm_cut90", "h264_editlist", "h264_vfr",
                                  "h264_mpegts_cut90"])
def test_full_decode_index_agrees_with_the_packet_scan(made, name):
    if name not in made:
        pytest.skip("encoder missing")
    with open_video(made[name], index="decode") as slow, open_video(made[name]) as fast:
        assert slow.index.mode == "decode" and fast.index.mode == "packets"
        assert np.array_equal(slow.index.pts, fast.index.pts)
        assert np.array_equal(slow[len(slow) - 1], fast[len(fast) - 1])
