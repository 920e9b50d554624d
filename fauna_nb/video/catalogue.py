"""A catalogue of small video files of every common kind, encoded with PyAV.

Used by the tests and the benchmark to check that :class:`~fauna_nb.video.FileVideo`
is frame-exact on what cameras, phones and editors write: H.264 with B-frames,
H.265, VP9/WebM, MPEG-4 Part 2, Motion-JPEG AVI, a variable-frame-rate MP4, an MP4
whose edit list hides its first frames, a phone-style rotated MP4, fast-start and
moov-at-end MP4s, H.264 in Matroska, in MPEG-TS (which seeks by decoding time)
and as a raw elementary stream (no time stamps at all), 10-bit H.264, MPEG-2 in
an MPEG program stream and AV1, and copies of them cut short. Whatever this
FFmpeg build cannot encode is skipped (:func:`encodable`).

Run ``python -m fauna_nb.video.catalogue FOLDER`` to write the catalogue and
print what was made.
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import numpy as np

__all__ = ["KINDS", "CatalogueEntry", "encodable", "make_catalogue", "pattern_frames",
           "truncate_file"]


@dataclass(frozen=True)
class CatalogueEntry:
    """One kind of file in the catalogue.

    Attributes
    ----------
    name : str
        Short name, also the file stem.
    suffix : str
        File suffix (container).
    codec : str
        FFmpeg encoder name.
    n_frames : int
        Frames encoded (those a player shows; an edit list may hide more).
    options : dict
        Encoder options.
    vfr : bool
        Variable frame rate (irregular presentation times).
    rotation : int
        Display rotation in degrees counter-clockwise stored in the container.
    hidden : int
        Frames encoded before the start of the edit list (not shown).
    movflags : str
        ``movflags`` muxer option (``"faststart"`` moves the index first).
    """

    name: str
    suffix: str
    codec: str
    n_frames: int = 48
    options: dict = field(default_factory=dict)
    vfr: bool = False
    rotation: int = 0
    hidden: int = 0
    movflags: str = ""
    pix_fmt: str = "yuv420p"
    fps: int = 25


_X264 = {"preset": "veryfast", "x264-params": "bframes=3:keyint=12:min-keyint=4:scenecut=0"}

#: The catalogue: one entry per kind of file.
KINDS: tuple[CatalogueEntry, ...] = (
    CatalogueEntry("h264_bframes", ".mp4", "libx264", options=_X264),
    CatalogueEntry("h265", ".mp4", "libx265",
                   options={"preset": "ultrafast",
                            "x265-params": "keyint=12:min-keyint=4:bframes=3:log-level=error"}),
    CatalogueEntry("vp9_webm", ".webm", "libvpx-vp9",
                   options={"g": "12", "deadline": "realtime", "cpu-used": "8", "crf": "30",
                            "b": "0"}),
    CatalogueEntry("mpeg4", ".mp4", "mpeg4", options={"g": "12", "bf": "2", "qscale": "4"}),
    CatalogueEntry("mjpeg_avi", ".avi", "mjpeg", pix_fmt="yuvj420p", options={"q": "4"}),
    CatalogueEntry("h264_vfr", ".mp4", "libx264", options=_X264, vfr=True),
    CatalogueEntry("h264_editlist", ".mp4", "libx264", options=_X264, hidden=5),
    CatalogueEntry("h264_rotated", ".mp4", "libx264", options=_X264, rotation=90),
    CatalogueEntry("h264_faststart", ".mp4", "libx264", options=_X264, movflags="faststart"),
    CatalogueEntry("h264_moov_at_end", ".mp4", "libx264", options=_X264),
    CatalogueEntry("h264_mkv", ".mkv", "libx264", options=_X264),
    CatalogueEntry("h264_mpegts", ".ts", "libx264", options=_X264),
    CatalogueEntry("h264_raw", ".h264", "libx264", options=_X264),
    CatalogueEntry("h264_10bit", ".mp4", "libx264", options=_X264, pix_fmt="yuv420p10le"),
    CatalogueEntry("mpeg2_mpg", ".mpg", "mpeg2video", options={"g": "12", "bf": "2",
                                                             "qscale": "4"}),
    CatalogueEntry("av1_mkv", ".mkv", "libsvtav1", options={"preset": "12", "g": "12",
                                                           "svtav1-params": "lp=1"}),
)


def pattern_frames(n: int, height: int = 120, width: int = 160, seed: int = 0) -> np.ndarray:
    """``(n, height, width, 3)`` uint8 RGB frames, each distinct and codec-friendly.

    A smooth colour gradient that drifts, a bright box moving one pixel per frame
    and the frame number written as 8 binary blocks along the top (white = 1), so
    frames can be told apart after lossy coding.
    """
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:height, 0:width]
    texture = rng.integers(0, 24, (height, width), dtype=np.int16)
    frames = np.empty((n, height, width, 3), np.uint8)
    for i in range(n):
        r = (x * 200 // width + 2 * i) % 256
        g = (y * 200 // height + i) % 256
        b = ((x + y) * 120 // (width + height) + 40) % 256
        img = np.stack([r, g, b], axis=-1).astype(np.int16) + texture[..., None]
        bx = 20 + (i * 2) % (width - 40)
        img[60:90, bx:bx + 20] = (250, 250, 60)
        for bit in range(8):
            img[4:16, 8 + bit * 18:22 + bit * 18] = 255 if (i >> bit) & 1 else 0
        frames[i] = np.clip(img, 0, 255)
    return frames


def encodable(codec: str) -> bool:
    """Whether this FFmpeg build (PyAV's) has the encoder ``codec``."""
    import av

    try:
        av.codec.Codec(codec, "w")
    except Exception:  # noqa: BLE001 - any failure means "cannot encode"
        return False
    return True


def _vfr_durations(n: int) -> np.ndarray:
    """Frame durations in 1/1000 s cycling through 40, 40, 20, 80, 33 ms (irregular)."""
    return np.resize(np.array([40, 40, 20, 80, 33]), n)


def write_entry(entry: CatalogueEntry, path: Path, frames: np.ndarray) -> Path:
    """Encode ``frames`` (RGB uint8) into ``path`` as ``entry`` describes."""
    import av

    options = {"movflags": entry.movflags} if entry.movflags else {}
    with av.open(str(path), "w", options=options) as out:
        stream = out.add_stream(entry.codec, rate=entry.fps, options=dict(entry.options))
        stream.width, stream.height = frames.shape[2], frames.shape[1]
        stream.pix_fmt = entry.pix_fmt
        if entry.vfr:
            stream.codec_context.time_base = Fraction(1, 1000)
        else:
            stream.codec_context.time_base = Fraction(1, entry.fps)
        if entry.rotation:
            stream.set_display_rotation(entry.rotation)
        if entry.vfr:
            starts = np.concatenate([[0], np.cumsum(_vfr_durations(len(frames)))[:-1]])
        else:
            starts = np.arange(len(frames))
        for i, rgb in enumerate(frames):
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(rgb), format="rgb24")
            # frames before the edit list's start get negative times: the MP4 muxer then
            # writes an edit list that starts presentation at time 0, hiding them
            frame.pts = int(starts[i]) - (int(starts[entry.hidden]) if entry.hidden else 0)
            for packet in stream.encode(frame):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    return path


def truncate_file(path: Path, out: Path, keep: float = 0.9) -> Path:
    """Copy the first ``keep`` fraction of the bytes of ``path`` into ``out``."""
    data = Path(path).read_bytes()
    Path(out).write_bytes(data[: int(len(data) * keep)])
    return Path(out)


def make_catalogue(folder, *, n_frames: int | None = None, truncated: bool = True,
                   height: int = 120, width: int = 160) -> dict[str, Path]:
    """Write every encodable kind of :data:`KINDS` (and 90 % cuts) into ``folder``.

    Parameters
    ----------
    folder : str or os.PathLike
        Where to write (created if missing).
    n_frames : int, optional
        Frames per file (default: each entry's own, 48).
    truncated : bool, default True
        Also write ``NAME_cut90`` copies cut at 90 % of their bytes. The
        moov-at-end MP4 loses its index that way and is unreadable on purpose.

    Returns
    -------
    dict of str to pathlib.Path
        File name stem -> path, for the files that were written.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    made = {}
    for entry in KINDS:
        if not encodable(entry.codec):
            continue
        n = entry.n_frames if n_frames is None else n_frames
        frames = pattern_frames(n + entry.hidden, height, width)
        path = write_entry(entry, folder / f"{entry.name}{entry.suffix}", frames)
        made[entry.name] = path
        if truncated:
            cut = folder / f"{entry.name}_cut90{entry.suffix}"
            whole = path
            if entry.suffix == ".mp4" and entry.name != "h264_moov_at_end":
                # an MP4 cut short is readable only if its index comes first (a download
                # of a fast-start file); the moov-at-end one is cut as it is, unreadable
                whole = write_entry(dataclasses.replace(entry, movflags="faststart"),
                                    folder / f"{entry.name}_fast{entry.suffix}", frames)
            made[f"{entry.name}_cut90"] = truncate_file(whole, cut, 0.9)
            if whole != path:
                whole.unlink()
    return made


def entry(name: str) -> CatalogueEntry:
    """The :data:`KINDS` entry called ``name`` (a ``_cut90`` suffix is ignored)."""
    base = name.removesuffix("_cut90")
    for e in KINDS:
        if e.name == base:
            return e
    raise KeyError(f"no catalogue entry called {name!r}")


if __name__ == "__main__":  # pragma: no cover - manual tool
    target = Path(sys.argv[1] if len(sys.argv) > 1 else "video_catalogue")
    for stem, p in make_catalogue(target).items():
        print(f"{stem:<28} {p.stat().st_size:>9} bytes  {p}")
