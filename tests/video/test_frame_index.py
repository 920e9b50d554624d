"""The frame index: packet scan, tail check, seek time stamps, stream choice, caching."""

from __future__ import annotations

import dataclasses
import os

import av
import numpy as np
import pytest

from fauna_nb.video import catalogue, open_video
from fauna_nb.video.frame_index import build_index, cached_index


def _write(tmp_path, name, suffix=None, n=24, **changes):
    entry = dataclasses.replace(catalogue.entry(name), **changes)
    if suffix:
        entry = dataclasses.replace(entry, suffix=suffix)
    path = tmp_path / f"{entry.name}{entry.suffix}"
    return catalogue.write_entry(entry, path, catalogue.pattern_frames(n + entry.hidden))


def test_edit_list_frames_are_not_indexed(tmp_path):
    path = _write(tmp_path, "h264_editlist")
    index = build_index(path)
    assert len(index) == 24 and index.pts[0] == 0  # the 5 hidden frames have pts < 0
    assert index.reported == 29  # the container counts the hidden ones
    assert index.mode == "packets" and not index.careful and not len(index.damaged)


def test_a_cut_file_marks_its_last_gop_for_careful_decoding(tmp_path):
    path = _write(tmp_path, "h264_bframes", movflags="faststart")
    cut = catalogue.truncate_file(path, tmp_path / "cut.mp4", 0.8)
    index = build_index(cut)
    assert 0 < len(index) < index.reported == 24
    assert index.careful == {len(index.key_pts) - 1}  # the GOP the cut went through
    assert np.all(np.diff(index.pts) > 0)


def test_mpeg_ts_learns_to_seek_by_decoding_time(tmp_path):
    ts = build_index(_write(tmp_path, "h264_bframes", ".ts", n=48))
    mp4 = build_index(_write(tmp_path, "h264_bframes", ".mp4", n=48))
    assert ts.seek_by_dts and not mp4.seek_by_dts
    assert np.all(ts.key_dts < ts.key_pts)  # B-frames: decoding runs ahead of display


def test_cover_art_stream_is_not_the_video(tmp_path):
    path = tmp_path / "cover.mkv"
    frames = catalogue.pattern_frames(10)
    with av.open(str(path), "w") as out:
        cover = out.add_stream("mjpeg", rate=1)
        cover.width, cover.height, cover.pix_fmt = 160, 120, "yuvj420p"
        video = out.add_stream("libx264", rate=25)
        video.width, video.height, video.pix_fmt = 160, 120, "yuv420p"
        still = av.VideoFrame.from_ndarray(np.zeros((120, 160, 3), np.uint8), format="rgb24")
        still.pts = 0
        for packet in [*cover.encode(still), *cover.encode()]:
            out.mux(packet)
        for i, rgb in enumerate(frames):
            frame = av.VideoFrame.from_ndarray(rgb, format="rgb24")
            frame.pts = i
            for packet in video.encode(frame):
                out.mux(packet)
        for packet in video.encode():
            out.mux(packet)
    with av.open(str(path)) as check:
        assert [s.codec_context.name for s in check.streams.video] == ["mjpeg", "h264"]
    with open_video(path) as clip:
        assert len(clip) == 10 and clip.codec == "h264"


def test_cached_index_follows_the_file_version(tmp_path):
    path = _write(tmp_path, "h264_bframes", n=12)
    first = cached_index(path)
    assert cached_index(path) is first
    _write(tmp_path, "h264_bframes", n=20)  # same name, new content
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    second = cached_index(path)
    assert second is not first and len(second) == 20


def test_bad_mode_is_refused(tmp_path):
    with pytest.raises(ValueError, match="index mode"):
        build_index(_write(tmp_path, "h264_bframes", n=4), mode="fast")
