"""The presentation-time index of a video file, built once with PyAV (FFmpeg).

Frame ``i`` of a video is defined as the ``i``-th frame a full sequential decode
returns (decoding every packet in file order, skipping packets the decoder
rejects, then draining the decoder). :func:`build_index` finds every such frame's
presentation time stamp (pts) without decoding the whole file:

1. **Packet scan** (demux only, no decoding): every packet's pts, key-frame flag,
   "discard" flag (frames an MP4 edit list hides) and "corrupt" flag (a packet cut
   by the end of a truncated file). The frames are the non-discarded packets in
   pts order -- so B-frames, edit lists and variable frame rates come out right.
2. **Decode where needed**: the last group of pictures (GOP) and every GOP holding
   a corrupt packet are decoded (single-threaded, tolerant of errors) and the
   frames they really yield replace what the packets promised. This finds the
   real end of truncated files.

Files whose packets carry no usable time stamps (raw elementary streams,
duplicate pts) fall back to a full sequential decode (``mode="decode"``, also
available on request).

The index is kept in memory, keyed by the file's resolved path, size and
modification time, so opening the same file again costs nothing; nothing is
ever written beside the user's files.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

__all__ = ["Decoder", "FrameIndex", "build_index", "cached_index", "open_stream"]

#: Indexes kept in memory (one per file version).
_INDEX_CACHE_SIZE = 64
_index_cache: OrderedDict[tuple, FrameIndex] = OrderedDict()
_index_lock = threading.Lock()


def _av():
    import av

    return av


def open_stream(path: Path):
    """Open ``path`` with PyAV; return ``(container, video_stream)``.

    Raises
    ------
    ValueError
        Naming the file and what was expected: empty file, not a media file
        FFmpeg recognises, no video stream, or a codec this FFmpeg build cannot
        decode.
    """
    av = _av()
    size = path.stat().st_size
    if size == 0:
        raise ValueError(f"cannot read {str(path)!r} as a video: the file is empty (0 bytes)")
    try:
        container = av.open(str(path), "r")
    except av.error.FFmpegError as exc:
        raise ValueError(
            f"cannot read {str(path)!r} as a video: FFmpeg could not open it "
            f"({exc.strerror or exc}); expected a video file (mp4, mov, avi, mkv, webm, ...) "
            "-- the file is corrupt, truncated before its index, or not a video"
        ) from None
    streams = container.streams.video
    if not streams:
        kinds = sorted({s.type for s in container.streams}) or ["none"]
        container.close()
        raise ValueError(
            f"cannot read {str(path)!r} as a video: it holds no video stream "
            f"(streams found: {', '.join(kinds)})"
        )
    # cover art and thumbnails are video streams too: FFmpeg's choice of the "best"
    # stream skips them and prefers the default stream with several frames
    still = av.stream.Disposition.attached_pic | av.stream.Disposition.timed_thumbnails
    stream = container.streams.best("video")
    if stream is None or stream.disposition & still:
        moving = [s for s in streams if not (s.disposition & still)]
        stream = (moving or list(streams))[0]
    ctx = stream.codec_context
    if ctx is None or ctx.codec is None or not ctx.codec.is_decoder:
        name = getattr(getattr(stream, "codec_context", None), "name", None) or "unknown"
        container.close()
        raise ValueError(
            f"cannot read {str(path)!r} as a video: its video codec ({name}) has no decoder "
            "in this FFmpeg build (PyAV); re-encode it, e.g. to H.264"
        )
    return container, stream


class Decoder:
    """One PyAV container + decoder, positioned by seeks, yielding frames in pts order.

    Parameters
    ----------
    path : pathlib.Path
        The video file.
    careful : bool
        Decode with slice threads only. Frame threading is faster but, when a
        packet fails to decode, it drops the frames in flight with it; a full
        sequential decode does not, so GOPs holding bad packets are decoded
        carefully.
    """

    def __init__(self, path: Path, *, careful: bool):
        self.path = path
        self.careful = careful
        self.container, self.stream = open_stream(path)
        ctx = self.stream.codec_context
        ctx.thread_type = "SLICE" if careful else "AUTO"
        ctx.thread_count = 0
        self.errors = 0  # packets the decoder rejected
        self.floor: int | None = None  # frames with pts below this are not trusted
        self.gen = None  # the running frame generator
        self.next: int | None = 0  # index of the next frame ``gen`` yields, if known
        self._seeked = False
        self.gen = self._frames()

    def seek(self, pts: int) -> None:
        """Position at the key frame at or before ``pts`` (stream time base)."""
        self.container.seek(int(pts), stream=self.stream, backward=True, any_frame=False)
        self.stream.codec_context.flush_buffers()
        self.floor = None
        self._seeked = True
        self.next = None
        self.gen = self._frames()

    def rewind(self) -> None:
        """Reopen the file: decoding restarts exactly at its first packet."""
        self.close()
        self.container, self.stream = open_stream(self.path)
        ctx = self.stream.codec_context
        ctx.thread_type = "SLICE" if self.careful else "AUTO"
        ctx.thread_count = 0
        self.floor = None
        self._seeked = False
        self.next = 0
        self.gen = self._frames()

    def _frames(self):
        av = _av()
        ctx = self.stream.codec_context
        waiting_for_key = self._seeked
        for packet in self.container.demux(self.stream):
            if packet.size == 0:
                continue
            if waiting_for_key:
                if not packet.is_keyframe or packet.pts is None:
                    continue  # after a seek, decode only from a key frame on
                waiting_for_key = False
                self.floor = int(packet.pts)
            try:
                frames = ctx.decode(packet)
            except av.error.FFmpegError:
                self.errors += 1
                continue
            yield from frames
        try:
            yield from ctx.decode(None)
        except (av.error.FFmpegError, EOFError):
            pass

    def close(self) -> None:
        """Close the container."""
        if self.container is not None:
            self.gen = None
            self.container.close()
            self.container = None


@dataclass
class FrameIndex:
    """Presentation times of every frame and the key frames to seek to.

    Attributes
    ----------
    pts : ndarray, int64, shape (n,)
        Presentation time stamp of frame ``i`` in units of ``time_base``,
        increasing.
    key_pts : ndarray, int64, shape (k,)
        Presentation time stamps of the key frames (seek points), increasing.
    time_base : fractions.Fraction
        Seconds per pts unit.
    careful : set of int
        Positions in ``key_pts`` of GOPs to decode single-threaded (they hold
        packets the decoder may reject); ``-1`` is the run before the first key frame.
    reported : int
        The frame count the container states (0 if it states none).
    mode : str
        ``"packets"`` (packet scan, tail decoded) or ``"decode"`` (full decode).
    key_dts : ndarray, int64, shape (k,)
        Decoding time stamps of the key frames.
    seek_by_dts : bool
        Whether seeks use ``key_dts`` (see :meth:`seek_ts`).
    damaged : ndarray, int64
        Frames decoded from packets the demuxer flagged corrupt (typically the
        last, cut-off frame of a truncated file). Their damaged part is whatever
        the decoder conceals it with, which may depend on what was decoded
        before: such a frame can differ between a sequential decode and a seek.
    seekable : bool
        False when the file has no usable time stamps: frames are then found by
        decoding forward from the start.
    """

    pts: np.ndarray
    key_pts: np.ndarray
    time_base: Fraction
    careful: set = field(default_factory=set)
    reported: int = 0
    mode: str = "packets"
    seekable: bool = True
    damaged: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    key_dts: np.ndarray | None = None
    seek_by_dts: bool = False

    def __post_init__(self):
        if self.key_dts is None:
            self.key_dts = self.key_pts.copy()
        self.position = {int(p): i for i, p in enumerate(self.pts)}
        self.key_first = np.searchsorted(self.pts, self.key_pts)  # first frame at/after a key

    def __len__(self) -> int:
        return len(self.pts)

    def seek_ts(self, k: int, other: bool = False) -> int:
        """Time stamp to seek to for key frame ``k``.

        MP4 and Matroska seek by presentation time; MPEG-TS lands after the key
        frame unless given its decoding time. ``seek_by_dts`` records which
        works for this file (learnt when a seek lands late); ``other`` asks for
        the other one.
        """
        by_dts = self.seek_by_dts != other
        return int(self.key_dts[k] if by_dts else self.key_pts[k])

    def gop_of(self, index: int) -> int:
        """Position in ``key_pts`` of the last key frame at or before frame ``index`` (-1: none)."""
        return int(np.searchsorted(self.key_pts, self.pts[index], "right")) - 1

    def seconds(self) -> np.ndarray:
        """Presentation times in seconds from the first frame, float64 (n,)."""
        rel = (self.pts - self.pts[0]).astype(np.float64)
        return rel * float(self.time_base)


def _scan_packets(path: Path):
    container, stream = open_stream(path)
    try:
        reported = int(stream.frames or 0)
        tb = stream.time_base
        rows = []  # (pts, key, discard, corrupt) in decode order
        for packet in container.demux(stream):
            if packet.size == 0:
                continue
            rows.append((packet.pts, bool(packet.is_keyframe), bool(packet.is_discard),
                         bool(packet.is_corrupt), packet.dts))
    finally:
        container.close()
    return rows, tb, reported


def _decode_all(path: Path, reported: int) -> FrameIndex:
    """The exact index by decoding every frame once (slow, always right)."""
    dec = Decoder(path, careful=True)
    try:
        tb = dec.stream.time_base or Fraction(1, 1)
        pts, keys = [], []
        for f in dec.gen:
            pts.append(f.pts)
            if f.key_frame:
                keys.append(f.pts)
    finally:
        dec.close()
    if not pts:
        return FrameIndex(np.zeros(0, np.int64), np.zeros(0, np.int64), tb, set(), reported,
                          "decode", False)
    usable = all(p is not None for p in pts) and all(
        a < b for a, b in zip(pts[:-1], pts[1:], strict=True))
    if not usable:  # count frames; times come from the frame rate
        return FrameIndex(np.arange(len(pts), dtype=np.int64), np.zeros(0, np.int64), tb,
                          {-1}, reported, "decode", False)
    arr = np.asarray(pts, np.int64)
    key_pts = np.asarray(sorted({int(k) for k in keys} | {int(arr[0])}), np.int64)
    # a file that needed this is decoded single-threaded everywhere
    return FrameIndex(arr, key_pts, tb, set(range(-1, len(key_pts))), reported, "decode", True)


def _decode_range(path: Path, seek_pts: int | None, start_pts: int | None,
                  stop_pts: int | None, careful: bool = True) -> list[int] | None:
    """pts of the frames a sequential decode yields in ``[start_pts, stop_pts)``.

    Decodes from the key frame at or before ``seek_pts`` (``None``: from the file's
    start) until a frame at or after ``stop_pts`` (``None``: the end). Returns None
    if the seek did not land on a key frame at or before ``start_pts``. Not
    ``careful``: with frame threads, and if the decoder rejects a packet, again
    with slice threads only (frame threads may drop frames next to a bad packet).
    """
    got, errors = _decode_range_once(path, seek_pts, start_pts, stop_pts, careful)
    if errors and not careful:
        got, errors = _decode_range_once(path, seek_pts, start_pts, stop_pts, True)
    return got


def _decode_range_once(path, seek_pts, start_pts, stop_pts, careful):
    dec = Decoder(path, careful=careful)
    try:
        if seek_pts is not None:
            dec.seek(seek_pts)
        out = []
        for f in dec.gen:
            if f.pts is None:
                return None, dec.errors
            if seek_pts is not None and dec.floor is not None and dec.floor > start_pts:
                return None, dec.errors  # landed after the key frame asked for
            if start_pts is not None and f.pts < start_pts:
                continue
            if stop_pts is not None and f.pts >= stop_pts:
                break
            out.append(int(f.pts))
        if seek_pts is not None and dec.floor is None:
            return None, dec.errors  # the seek found no key frame (landed at the end)
        return out, dec.errors
    finally:
        dec.close()


def build_index(path, mode: str = "auto") -> FrameIndex:
    """Index every frame of the video file ``path`` (see the module docstring).

    Parameters
    ----------
    path : str or os.PathLike
        The video file.
    mode : {"auto", "decode"}
        ``"auto"``: packet scan, decoding only the last GOP and GOPs with
        corrupt packets; ``"decode"``: decode every frame.

    Returns
    -------
    FrameIndex
        May hold zero frames; the caller decides what that means.
    """
    if mode not in ("auto", "decode"):
        raise ValueError(f"index mode must be 'auto' or 'decode', got {mode!r}")
    path = Path(path)
    rows, tb, reported = _scan_packets(path)
    if mode == "decode" or not rows:
        return _decode_all(path, reported)
    shown = [r[0] for r in rows if not r[2]]
    keys = sorted({r[0] for r in rows if r[1] and r[0] is not None})
    if (any(p is None for p in shown) or len(set(shown)) != len(shown) or not keys
            or tb is None):
        return _decode_all(path, reported)
    pts = np.array(sorted(shown), np.int64)
    key_pts = np.array(keys, np.int64)
    careful = set()
    seek_by_dts = False
    last_key = None
    key_dts = key_pts.copy()
    for p, key, _discard, _corrupt, dts in rows:
        if key and p is not None and dts is not None:
            at = int(np.searchsorted(key_pts, p))
            key_dts[at] = min(key_dts[at], dts)
    for p, key, _discard, corrupt, _dts in rows:
        if key and p is not None:
            last_key = p
        if corrupt:
            careful.add(-1 if last_key is None else int(np.searchsorted(key_pts, last_key)))
    # verify by decoding: the GOPs with corrupt packets and the last one
    for k in sorted(careful | {len(key_pts) - 1}):
        start = None if k < 0 else int(key_pts[k])
        stop = int(key_pts[k + 1]) if k + 1 < len(key_pts) else None
        # seek to the GOP's key frame; if the container's seek misses, to the one
        # before; at last decode from the start (always exact, slower)
        seeks = [] if k < 0 else [int(key_pts[k]), int(key_dts[k])]
        if k >= 1:
            seeks.append(int(key_pts[k - 1]))
        for attempt, seek in enumerate([*seeks, None]):
            got = _decode_range(path, seek, start, stop, careful=k in careful)
            if got is not None:
                seek_by_dts = seek_by_dts or (attempt == 1 and key_dts[k] != key_pts[k])
                break
        if got is None:
            return _decode_all(path, reported)
        lo = -np.inf if start is None else start
        hi = np.inf if stop is None else stop
        inside = (pts >= lo) & (pts < hi)
        if not set(got) <= set(pts[inside].tolist()):
            return _decode_all(path, reported)  # frames the packets did not announce
        pts = np.concatenate([pts[~inside], np.array(got, np.int64)])
        pts.sort()
    bad = {r[0] for r in rows if r[3] and not r[2]}
    damaged = np.array([i for i, p in enumerate(pts.tolist()) if p in bad], np.int64)
    return FrameIndex(pts, key_pts, tb, careful, reported, "packets", True, damaged, key_dts,
                      seek_by_dts)


def cached_index(path: Path, mode: str = "auto") -> FrameIndex:
    """:func:`build_index`, remembered in memory per (file, size, modification time)."""
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns, mode)
    with _index_lock:
        hit = _index_cache.get(key)
        if hit is not None:
            _index_cache.move_to_end(key)
            return hit
    index = build_index(path, mode)
    with _index_lock:
        _index_cache[key] = index
        while len(_index_cache) > _INDEX_CACHE_SIZE:
            _index_cache.popitem(last=False)
    return index
