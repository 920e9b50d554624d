"""Video files decoded with PyAV (FFmpeg's libraries): frame-exact random access.

:class:`PyAVVideo` indexes every frame's presentation time once
(:mod:`fauna_nb.video.frame_index`); frame ``i`` is the ``i``-th frame of a full
sequential decode. A frame that is not cached is reached by seeking to the key
frame at or before it and decoding forward, identified by its time stamp, so the
answer does not depend on how the container's seek behaves; if a seek lands
later than asked, it retries from the key frame before, then from the start.

* Reading forward (the next frame, or any frame in a GOP the decoder has already
  entered) continues decoding without a seek.
* Stepping backward seeks once and keeps up to ``chunk`` decoded frames before
  the one asked for in the LRU cache, so the next steps back are cache hits.
* Display rotation (an MP4 display matrix, as phones write) is applied: frames
  come out upright and ``width``/``height`` are the upright ones.
* Variable frame rate: :attr:`PyAVVideo.timestamps` holds every frame's time.
"""

from __future__ import annotations

import threading

import numpy as np

from fauna_nb.video.base import check_fps
from fauna_nb.video.file import FileVideo, check_file
from fauna_nb.video.frame_index import Decoder, FrameIndex, cached_index

__all__ = ["PyAVVideo"]


class _Missed(Exception):
    """The decoder did not yield the frame asked for from where it was positioned."""


class PyAVVideo(FileVideo):
    """Frames of a video file read with PyAV; ``len()`` and every frame exact.

    Parameters
    ----------
    path : str or os.PathLike
        The video file.
    fps : float, optional
        Frame rate to report instead of the container's, in frames per second.
        With it, :attr:`timestamps` become ``i / fps``.
    cache_mb : float, default 256
        Memory budget of the decoded-frame cache in MiB (``0`` disables it and
        with it the backward read-ahead).
    max_chunk : int, default 64
        Largest run of frames kept in the cache when stepping backward (never
        more than half of what the cache holds).
    index : {"auto", "decode"}, default "auto"
        How the frame index is built: a packet scan that decodes only the last
        GOP and GOPs with damaged packets, or a full decode (slow, for files
        whose packets mislead).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        Naming the file: empty, not a video, no video stream, a codec this
        FFmpeg build cannot decode, zero decodable frames, or no frame rate
        stated and ``fps`` not given.

    Attributes
    ----------
    reported_frames : int
        The frame count the container states (may differ from ``len(self)``).
    rotation : int
        Display rotation applied, degrees counter-clockwise (0, 90, 180, 270).
    codec : str
        FFmpeg's name of the video codec.
    """

    backend = "pyav"

    def __init__(self, path, *, fps: float | None = None, cache_mb: float = 256,
                 max_chunk: int = 64, index: str = "auto", backend: str | None = None):
        super().__init__(cache_mb=cache_mb)
        self._closed = True  # until the decoder is open
        self._decoders: dict[bool, Decoder] = {}
        path, max_chunk = check_file(path, max_chunk)
        given = fps is not None
        if given:
            fps = check_fps(fps)  # before anything is opened
        self._path = path
        self._max_chunk = max_chunk
        self._lock = threading.RLock()
        self._last_miss: int | None = None
        self.rotation = 0
        self._index: FrameIndex = cached_index(path, index)
        self.reported_frames = int(self._index.reported)
        self._n = len(self._index)
        if self._n == 0:
            raise ValueError(f"video {str(path)!r} has zero readable frames "
                             f"(the container states {self.reported_frames})")
        dec = self._decoder(careful=0 in self._index.careful or -1 in self._index.careful)
        stream = dec.stream
        self.codec = stream.codec_context.name
        self._closed = False
        self._height = self._width = None
        try:
            first = self._decode_to(0, 0)
        except IndexError:
            self.close()
            raise ValueError(f"video {str(path)!r} has zero readable frames: its first frame "
                             "does not decode") from None
        self._height, self._width = first.shape[:2]
        self._put(0, first)
        self._fps = fps if given else check_fps(self._stated_fps(stream))
        self._timestamps = self._make_timestamps(from_stream=not given)

    # -- metadata --------------------------------------------------------------------------
    def _stated_fps(self, stream) -> float:
        for rate in (stream.average_rate, stream.guessed_rate):
            if rate is not None and rate.denominator and 0 < float(rate) < 10_000:
                return float(rate)
        secs = self._index.seconds()
        if self._index.seekable and len(secs) > 1 and secs[-1] > 0:
            return (len(secs) - 1) / float(secs[-1])
        self.close()
        raise ValueError(f"video {str(self._path)!r} does not state a usable frame rate; "
                         "pass fps=...")

    def _make_timestamps(self, from_stream: bool) -> np.ndarray:
        even = np.arange(self._n) / self._fps
        #: Whether the frames are evenly spaced in time (``timestamps == i / fps``).
        self.constant_rate = True
        if not from_stream or not self._index.seekable:
            return even
        secs = self._index.seconds()
        tick = float(self._index.time_base)
        if np.abs(secs - even).max() <= 1.5 * tick + 1e-9:
            return even  # constant rate: the pts are i / fps to within rounding
        self.constant_rate = False
        return secs

    @property
    def timestamps(self) -> np.ndarray:
        """Presentation time of every frame in seconds from the first, float64 ``(n,)``.

        For constant-rate video (every pts within 1.5 time-base ticks of
        ``i / fps``) exactly ``i / fps``; for variable frame rate the container's
        time stamps; with ``fps=`` given, ``i / fps``. A read-only array
        (:attr:`times` is the same).
        """
        out = self._timestamps[: self._n]
        out.setflags(write=False)
        return out

    def time(self, index: int) -> float:
        """Presentation time of frame ``index`` in seconds from the first frame."""
        return float(self._timestamps[self._check_index(index)])

    @property
    def damaged_frames(self) -> np.ndarray:
        """Indices of frames decoded from packets flagged corrupt (e.g. a truncated last one).

        Their damaged part is decoder concealment and may differ between a
        sequential decode and a seek; every other frame is exact.
        """
        return self._index.damaged.copy()

    @property
    def index(self) -> FrameIndex:
        """The frame index (pts of every frame, key frames, time base)."""
        return self._index

    # -- decoding --------------------------------------------------------------------------
    def _decoder(self, careful: bool) -> Decoder:
        careful = bool(careful)
        dec = self._decoders.get(careful)
        if dec is None:
            dec = self._decoders[careful] = Decoder(self._path, careful=careful)
        return dec

    def _convert(self, frame) -> np.ndarray:
        rgb = frame.to_ndarray(format="rgb24")
        if self._height is None:  # the first frame fixes the rotation
            self.rotation = int(round((frame.rotation or 0) / 90.0)) % 4 * 90
        if self.rotation:
            rgb = np.rot90(rgb, self.rotation // 90)
        rgb = np.ascontiguousarray(rgb)
        if self._height is not None and rgb.shape[:2] != (self._height, self._width):
            raise ValueError(
                f"{str(self._path)!r} changes frame size mid-stream (from "
                f"{self._width}x{self._height} to {rgb.shape[1]}x{rgb.shape[0]}); not supported"
            )
        return rgb

    def _put(self, index: int, frame: np.ndarray) -> None:
        frame.setflags(write=False)
        self._cache.put(index, frame)

    def _chunk(self) -> int:
        frame_bytes = self._width * self._height * 3
        room = self._cache.max_bytes // max(frame_bytes, 1) // 2
        return max(1, min(self._max_chunk, room))

    def _position(self, dec: Decoder, i: int, k: int, attempt: int) -> None:
        """Put ``dec`` where decoding forward reaches frame ``i`` (key-frame position ``k``).

        ``attempt`` 0: continue if the decoder is already in the run leading to
        ``i``, else seek to key frame ``k``; 1: seek to it by the other time stamp
        (pts/dts); 2: seek to the key frame before; 3: decode from the start.
        """
        index = self._index
        if not index.seekable or k < 0:
            if dec.next is None or dec.next > i or attempt > 0:
                dec.rewind()
            return
        if attempt == 0:
            start = int(index.key_first[k])
            if dec.next is not None and start <= dec.next <= i:
                return  # already inside the run that leads to i: keep decoding
            dec.seek(index.seek_ts(k))
        elif attempt == 1:
            dec.seek(index.seek_ts(k, other=True))
        elif attempt == 2 and k >= 1:
            dec.seek(index.seek_ts(k - 1))
        else:
            dec.rewind()

    def _run(self, dec: Decoder, i: int, keep_from: int) -> np.ndarray:
        index = self._index
        target = int(index.pts[i])
        for frame in dec.gen:
            if index.seekable:
                if frame.pts is None:
                    continue
                if dec.floor is not None and dec.floor > target:
                    raise _Missed("late")  # the seek landed after frame i
                if dec.floor is not None and frame.pts < dec.floor:
                    continue  # leading frames of an open GOP, not decodable from here
                j = index.position.get(int(frame.pts))
                if j is None:
                    continue  # hidden by an edit list or not in the index
            else:
                j = dec.next
            if dec.next is not None and j < dec.next:
                continue
            dec.next = j + 1
            if j == i:
                return self._convert(frame)
            if j > i:
                raise _Missed("lost")  # frame i never came
            if j >= keep_from and j not in self._cache:
                self._put(j, self._convert(frame))
        raise _Missed("late" if dec.floor is None else "lost")  # the end came first

    def _decode_to(self, i: int, keep_from: int) -> np.ndarray:
        index = self._index
        k = index.gop_of(i)
        # the fast (frame-threaded) decoder unless this GOP is known to need care; a
        # frame lost on the way switches to single-threaded decoding, a seek that
        # lands late moves on to the next attempt of _position
        careful = k in index.careful
        attempt = tries = 0
        while attempt < 4 and tries < 8:
            tries += 1
            dec = self._decoder(careful)
            errors = dec.errors
            self._position(dec, i, k, attempt)
            try:
                frame = self._run(dec, i, keep_from)
            except _Missed as miss:
                dec.next = None  # unknown: the next read seeks
                if miss.args[0] == "lost" and not careful:
                    careful = True  # frame threads may drop frames around a bad packet
                    index.careful.add(k)
                else:
                    attempt += 1
                continue
            if attempt == 1 and k >= 0 and index.key_dts[k] != index.key_pts[k]:
                index.seek_by_dts = not index.seek_by_dts  # the other time stamp works here
            if dec.errors != errors and not careful:
                index.careful.add(k)  # decode this GOP single-threaded from now on
            return frame
        raise IndexError(
            f"frame {i} cannot be decoded from {str(self._path)!r} although a scan of the "
            f"file found {self._n} frames; open it with index='decode' for an exact count"
        )

    def _decode_missed(self, index: int, chunk: int, backward: bool) -> np.ndarray:
        """Decode frame ``index`` (not cached), keeping up to ``chunk`` frames before it."""
        keep_from = index - chunk + 1 if backward else index
        return self._decode_to(index, keep_from)

    def _release(self) -> None:
        with self._lock:
            for dec in self._decoders.values():
                dec.close()
            self._decoders.clear()
