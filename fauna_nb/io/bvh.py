"""Read and write Biovision hierarchy (BVH) motion files.

A BVH file has two parts. ``HIERARCHY`` is a tree of joints: each joint has an
``OFFSET`` (its position in the parent joint's frame, in the file's length
unit) and a list of ``CHANNELS`` (``Xposition``, ``Yposition``,
``Zposition``, ``Xrotation``, ``Yrotation``, ``Zrotation`` in any order and
any subset); a leaf may end in an ``End Site`` that has only an offset.
``MOTION`` gives the number of frames, the frame time in seconds and one line
of channel values per frame (rotations in degrees).

BVH semantics used here
-----------------------
The world transform of a joint is ``G_i = G_parent @ T(t_i) @ R_i`` where
``R_i`` is the product of its rotation channels in the order listed, each an
elementary rotation about the joint's own (already rotated) axis, i.e. an
intrinsic sequence: ``Zrotation Yrotation Xrotation`` is ``Rz @ Ry @ Rx``, and
``t_i`` is the joint's position in its parent's frame: its position channels
where it has any (absent axes 0), else its ``OFFSET``. Position channels
*replace* the OFFSET, whatever their place in the channel list, as Blender's
importer and three.js's BVHLoader read them (fauna_nb 0.1.0 added them to
the OFFSET, which put a root with a non-zero OFFSET twice as far from the
origin). At rest (all rotations zero) every joint frame is parallel to the
world.

Position channels on joints
---------------------------
Many exporters (Bandai-Namco, Mixamo, MotionBuilder) give every joint six
channels. A fauna_nb motion translates only the root, so :func:`read_bvh`
reads them as follows (a channel is *constant* if it varies by at most
``1e-6`` of the skeleton's size over the take):

* **the root**: its channels are its world position, ``root_translation =
  scale * (p_root - OFFSET_root)`` (the skeleton's rest pose keeps the root
  at its OFFSET, as Blender's rest pose does);
* **constant channels on other joints** are the joint's rest position: the
  segment's rest translation is the channel value (recorded as
  ``joints[name]["position"]`` beside the file's ``"offset"``), so nothing is
  lost and the writer puts both back;
* **the whole-body carrier**: when the root itself stays put and its only
  child has varying position channels (Bandai files: a static ``reference``
  root, ``Hips`` carrying the walk), that child's translation becomes the
  root translation
  ``scale * (c0 + R_root (p_child - OFFSET_child) - OFFSET_root)`` where
  ``c0`` is the root's (constant) position. ``metadata["bvh"]`` records
  ``"translation_joint"`` and ``"root_position"``; :func:`write_bvh` puts the
  translation back on that joint and the root back at ``c0``. The root
  segment's own position then moves with the body (it has no length in such
  files);
* **any other varying joint translation** (or any at all besides a moving
  root) is refused with a
  :class:`BVHError` naming the joints, their lines, how much they vary and
  the file (fauna_nb motions have no per-joint translations); with
  ``joint_positions="ignore"`` they are dropped (the joint sits at its
  OFFSET; recorded in ``"dropped_position_channels"``).

Conversion to fauna_nb frames
-----------------------------
fauna_nb wants every segment's local z axis along its long axis, whereas BVH
frames are all parallel to the world at rest. :func:`read_bvh` therefore gives
each joint ``i`` an *alignment* rotation ``A_i`` (the world-at-rest orientation
of the fauna_nb frame, columns = local x, y, z in world coordinates):

* **Main child.** A joint's main child is its first child in file order
  (joints and end sites) whose offset is non-zero. The root is special: it
  uses its child only if exactly one child has a non-zero offset.
* **z** is the unit direction of the main child's offset; the segment length
  is that offset's length. A joint without a main child has length 0 and
  takes its parent's alignment (``A_i = A_parent``); a root without one takes
  an "up" frame: z = file +Y, x = file +X, y = file -Z (so a turn about the
  vertical is the last, twist angle of an ``"XYZ"`` root rotation).
* **x** is the reference axis projected onto the plane normal to z and
  normalised, where the reference is file +Z if the X component of z is
  strictly the largest in magnitude (bones that run sideways such as arms in
  a T pose), and file +X otherwise (legs, spine, feet, head: x is then the
  lateral flexion axis). The projection never degenerates (its norm is at
  least 0.7). ``y = z x x``.

With ``A_parent = I`` for the root, the fauna_nb segment has

* rest rotation ``A_parent^T @ A_i`` (as Euler angles of the skeleton's
  sequence) and rest translation ``scale * A_parent^T @ offset_i``,
* joint rotation ``Q_i = A_i^T @ R_i @ A_i``, root translation
  ``scale * p_root``,

so that ``W_i = G_i @ A_i`` for every frame: joint positions are exactly the
BVH positions (times ``scale``). End sites become zero-DOF leaf segments
named ``"<parent>_end"`` (``"<parent>_end2"`` ... if that name is taken);
their rotations are always zero. Joint angles are the principal Euler angles
of ``Q_i`` (middle angle in [-pi/2, pi/2]) unwrapped along time.

Units
-----
Offsets and position channels are in the file's own unit. ``scale`` (metres
per file unit) multiplies them; the default 1.0 converts nothing. CMU files
converted from the ASF/AMC originals use the ASF unit of 1/0.45 inch, so
``scale=CMU_SCALE`` (0.0254 / 0.45, about 0.0564 m) gives metres for them.
The scale is recorded in ``skeleton.metadata["bvh"]["unit_scale"]`` and used
again by :func:`write_bvh` (file value = value / scale).

Metadata layout
---------------
``skeleton.metadata["bvh"]`` (JSON-serialisable)::

    {"version": 1,
     "unit_scale": float,               # metres (or whatever) per file unit
     "frame_time": float,               # seconds, as written in the file
     "joints": {name: {"channels": [str, ...],   # file order, canonical spelling
                       "offset": [x, y, z],      # file units, as read
                       "alignment": [[...] * 3], # A_i, 3 x 3 nested lists
                       "end_site": bool,
                       "position": [x, y, z]},   # only for constant position channels
                ...},
     "translation_joint": str,          # only when a child of the root carried the travel
     "root_position": [x, y, z],        # the (static) root's position then, file units
     "dropped_position_channels": {name: [str, ...]}}  # only with joint_positions="ignore"

Errors
------
A malformed file raises :class:`BVHError` (a ``ValueError``) whose message
starts with the file name and gives the line and what was expected. Bytes
that are not UTF-8 are read as Latin-1 (numbers and keywords are ASCII).

:func:`write_bvh` writes any skeleton. It recomputes the alignments from the
skeleton's rest rotations (``A_i = A_parent @ Rest_i``, which reproduces the
stored ones for a skeleton read from BVH) and the offsets as
``A_parent @ rest_translation / scale``, so a skeleton that never came from a
BVH file (e.g. the horse) is written with its own segment frames folded into
the BVH rest pose. The metadata is used for channel orders, end sites, the
unit scale and the frame time, joint by joint where the names match. Written
angles are the principal Euler angles of ``R_i`` in the channel order,
unwrapped along time: where a file used the other, equivalent solution (the
CMU root after the subject turns round) the numbers differ, the rotations do
not.
"""

from __future__ import annotations

import io
import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fauna_nb.model.motion import Motion
from fauna_nb.model.rotations import (
    _AXIS_INDEX,
    DEFAULT_SEQUENCE,
    _elementary,
    euler_from_matrix,
    matrix_from_euler,
    validate_sequence,
)
from fauna_nb.model.skeleton import Segment, Skeleton
from fauna_nb.model.validation import check_motion

from .json_format import _atomic_write_text

__all__ = [
    "BVHError",
    "CMU_SCALE",
    "read_bvh",
    "read_bvh_skeleton",
    "rebase_motion",
    "world_rest_orientations",
    "write_bvh",
]

#: Metres per length unit of CMU BVH files converted from ASF/AMC (1/0.45 inch).
CMU_SCALE = 0.0254 / 0.45

_CHANNEL_NAMES = {
    "xposition": "Xposition",
    "yposition": "Yposition",
    "zposition": "Zposition",
    "xrotation": "Xrotation",
    "yrotation": "Yrotation",
    "zrotation": "Zrotation",
}
# columns x, y, z = file +X, -Z, +Y
_UP_FRAME = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
_METADATA_VERSION = 1


# ---------------------------------------------------------------------------- parsing
class BVHError(ValueError):
    """A BVH file is malformed: the message names the file, the line and what was expected."""


@dataclass
class _Joint:
    name: str
    parent: int
    line: int
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    channels: list[str] = field(default_factory=list)
    end_site: bool = False
    children: list[int] = field(default_factory=list)


class _Tokens:
    """Whitespace tokens of the HIERARCHY part with their line numbers."""

    def __init__(self, lines: list[tuple[int, str]], end_line: int, motion_found: bool):
        self.items: list[tuple[str, int, str]] = []  # (token, line, rest of line)
        for lineno, text in lines:
            parts = text.split()
            for k, tok in enumerate(parts):
                rest = " ".join(parts[k + 1 :])
                self.items.append((tok, lineno, rest))
        self.pos = 0
        self.end_line = end_line
        self.motion_found = motion_found

    def eof_error(self, what: str, open_joint: _Joint | None) -> BVHError:
        where = (
            f" inside joint {open_joint.name!r} opened at line {open_joint.line}"
            if open_joint
            else ""
        )
        if self.motion_found:
            return BVHError(
                f"BVH line {self.end_line}: MOTION reached while expecting {what}{where}: "
                "mismatched braces (a '}' is missing) or an incomplete joint"
            )
        return BVHError(
            f"BVH file truncated: end of file after line {self.end_line} while expecting "
            f"{what}{where}"
        )

    def next(self, what: str, open_joint: _Joint | None) -> tuple[str, int, str]:
        if self.pos >= len(self.items):
            raise self.eof_error(what, open_joint)
        item = self.items[self.pos]
        self.pos += 1
        return item

    def peek(self) -> tuple[str, int, str] | None:
        return self.items[self.pos] if self.pos < len(self.items) else None


def _number(tok: str, line: int, what: str) -> float:
    try:
        v = float(tok)
    except ValueError:
        raise BVHError(f"BVH line {line}: {what} must be a number, got {tok!r}") from None
    if not np.isfinite(v):
        raise BVHError(f"BVH line {line}: {what} must be finite, got {tok!r}")
    return v


def _parse_joint(
    tokens: _Tokens,
    joints: list[_Joint],
    parent: int,
    keyword: str,
    kw_line: int,
    rest: str,
    parent_joint: _Joint | None,
) -> None:
    """Parse one ROOT/JOINT block (its keyword already consumed) into ``joints``."""
    rest_tokens = rest.split()
    name_tokens = []
    for tok in rest_tokens:
        if tok == "{":
            break
        name_tokens.append(tok)
    if not name_tokens:
        raise BVHError(f"BVH line {kw_line}: {keyword} without a joint name")
    name = " ".join(name_tokens)
    tokens.pos += len(name_tokens)
    tok, line, _ = tokens.next(f"'{{' after {keyword} {name}", parent_joint)
    if tok != "{":
        raise BVHError(f"BVH line {line}: expected '{{' after {keyword} {name!r}, got {tok!r}")
    joint = _Joint(name=name, parent=parent, line=kw_line)
    index = len(joints)
    joints.append(joint)
    if parent >= 0:
        joints[parent].children.append(index)
    tok, line, _ = tokens.next(f"OFFSET of joint {name}", joint)
    if tok.upper() != "OFFSET":
        raise BVHError(f"BVH line {line}: expected OFFSET in joint {name!r}, got {tok!r}")
    joint.offset = np.array(
        [
            _number(tokens.next("OFFSET values", joint)[0], line, f"OFFSET of {name!r}")
            for _ in "xyz"
        ]
    )
    tok, line, _ = tokens.next(f"CHANNELS of joint {name}", joint)
    if tok.upper() != "CHANNELS":
        raise BVHError(f"BVH line {line}: expected CHANNELS in joint {name!r}, got {tok!r}")
    n_tok, n_line, _ = tokens.next("number of channels", joint)
    try:
        n = int(n_tok)
    except ValueError:
        raise BVHError(
            f"BVH line {n_line}: CHANNELS of {name!r} must start with an integer count, "
            f"got {n_tok!r}"
        ) from None
    if not 0 <= n <= 6:
        raise BVHError(f"BVH line {n_line}: joint {name!r} declares {n} channels (0..6 allowed)")
    for _ in range(n):
        c_tok, c_line, _ = tokens.next(f"channel names of {name}", joint)
        canon = _CHANNEL_NAMES.get(c_tok.lower())
        if canon is None:
            if c_line != n_line:
                raise BVHError(
                    f"BVH line {n_line}: joint {name!r} declares {n} channels but lists fewer "
                    f"(next token {c_tok!r} at line {c_line})"
                )
            raise BVHError(
                f"BVH line {c_line}: unknown channel name {c_tok!r} in joint {name!r}; expected "
                "one of Xposition Yposition Zposition Xrotation Yrotation Zrotation"
            )
        if canon in joint.channels:
            raise BVHError(f"BVH line {c_line}: channel {canon} repeated in joint {name!r}")
        joint.channels.append(canon)
    nxt = tokens.peek()
    if nxt is not None and nxt[1] == n_line and _CHANNEL_NAMES.get(nxt[0].lower()):
        raise BVHError(f"BVH line {n_line}: joint {name!r} declares {n} channels but lists more")
    while True:
        tok, line, rest = tokens.next("JOINT, End Site or '}'", joint)
        if tok == "}":
            return
        if tok.upper() == "JOINT":
            _parse_joint(tokens, joints, index, "JOINT", line, rest, joint)
        elif tok.upper() == "END":
            site, s_line, _ = tokens.next("'Site' after 'End'", joint)
            if site.upper() != "SITE":
                raise BVHError(f"BVH line {s_line}: expected 'End Site', got 'End {site}'")
            end = _Joint(name=f"End Site of {name}", parent=index, line=line, end_site=True)
            b, b_line, _ = tokens.next("'{' after End Site", end)
            if b != "{":
                raise BVHError(f"BVH line {b_line}: expected '{{' after End Site, got {b!r}")
            o, o_line, _ = tokens.next("OFFSET of End Site", end)
            if o.upper() != "OFFSET":
                raise BVHError(f"BVH line {o_line}: expected OFFSET in End Site, got {o!r}")
            end.offset = np.array(
                [
                    _number(tokens.next("OFFSET values", end)[0], o_line, "End Site OFFSET")
                    for _ in "xyz"
                ]
            )
            c, c_line, _ = tokens.next("'}' closing End Site", end)
            if c != "}":
                raise BVHError(f"BVH line {c_line}: expected '}}' closing End Site, got {c!r}")
            joint.children.append(len(joints))
            joints.append(end)
        else:
            raise BVHError(
                f"BVH line {line}: expected JOINT, End Site or '}}' in joint {name!r}, got {tok!r}"
            )


def _split_lines(text: str) -> list[str]:
    return text.replace("\r\n", "\n").replace("\r", "\n").split("\n")


def _parse_hierarchy(lines: list[str]) -> tuple[list[_Joint], int | None]:
    """Parse the HIERARCHY part; return joints (file order) and the MOTION line index."""
    motion_idx = None
    for k, text in enumerate(lines):
        if text.strip().split()[:1] == ["MOTION"] or text.strip().upper() == "MOTION":
            motion_idx = k
            break
    header = lines if motion_idx is None else lines[:motion_idx]
    numbered = [(k + 1, t) for k, t in enumerate(header) if t.strip()]
    if not numbered or numbered[0][1].split()[0].upper() != "HIERARCHY":
        where = numbered[0][0] if numbered else 1
        raise BVHError(f"BVH line {where}: file must start with HIERARCHY")
    end_line = numbered[-1][0] if numbered else 1
    tokens = _Tokens(numbered, end_line=end_line, motion_found=motion_idx is not None)
    if motion_idx is not None:
        tokens.end_line = motion_idx + 1
    tokens.next("HIERARCHY", None)
    joints: list[_Joint] = []
    tok = tokens.next("ROOT", None)
    if tok[0].upper() != "ROOT":
        raise BVHError(f"BVH line {tok[1]}: expected ROOT after HIERARCHY, got {tok[0]!r}")
    _parse_joint(tokens, joints, -1, "ROOT", tok[1], tok[2], None)
    extra = tokens.peek()
    if extra is not None:
        tok, line, _ = extra
        if tok == "}":
            raise BVHError(
                f"BVH line {line}: unexpected '}}' after the root joint closed (mismatched braces)"
            )
        if tok.upper() == "ROOT":
            raise BVHError(f"BVH line {line}: several ROOT joints are not supported")
        raise BVHError(f"BVH line {line}: unexpected {tok!r} after the hierarchy")
    return joints, motion_idx


def _name_end_sites(joints: list[_Joint]) -> None:
    taken = {j.name for j in joints if not j.end_site}
    seen_real: set[str] = set()
    for j in joints:
        if not j.end_site:
            if j.name in seen_real:
                raise BVHError(f"BVH line {j.line}: joint name {j.name!r} used twice")
            seen_real.add(j.name)
    for j in joints:
        if j.end_site:
            base = f"{joints[j.parent].name}_end"
            name, k = base, 2
            while name in taken:
                name, k = f"{base}{k}", k + 1
            j.name = name
            taken.add(name)


def _parse_motion_header(lines: list[str], motion_idx: int) -> tuple[int, float, int]:
    """Return (n_frames, frame_time, index of the first data line)."""
    k = motion_idx + 1
    info = []
    for key in ("Frames", "Frame Time"):
        while k < len(lines) and not lines[k].strip():
            k += 1
        if k >= len(lines):
            raise BVHError(
                f"BVH file truncated: '{key}:' line missing after MOTION (line {motion_idx + 1})"
            )
        m = re.fullmatch(rf"\s*{key}\s*:\s*(\S*)\s*", lines[k], flags=re.IGNORECASE)
        if m is None:
            raise BVHError(
                f"BVH line {k + 1}: expected '{key}: <value>', got {lines[k].strip()!r}"
            )
        info.append((m.group(1), k + 1))
        k += 1
    (frames_s, frames_line), (ft_s, ft_line) = info
    try:
        n_frames = int(frames_s)
    except ValueError:
        raise BVHError(
            f"BVH line {frames_line}: Frames must be an integer, got {frames_s!r}"
        ) from None
    if n_frames < 0:
        raise BVHError(f"BVH line {frames_line}: Frames must be >= 0, got {n_frames}")
    try:
        frame_time = float(ft_s)
    except ValueError:
        raise BVHError(
            f"BVH line {ft_line}: bad Frame Time {ft_s!r} (expected seconds)"
        ) from None
    if not (np.isfinite(frame_time) and frame_time > 0):
        raise BVHError(f"BVH line {ft_line}: Frame Time must be a positive number, got {ft_s!r}")
    return n_frames, frame_time, k


def _parse_data(lines: list[str], start: int, n_frames: int, n_channels: int) -> np.ndarray:
    """Frame values ``(n_frames, n_channels)`` from ``lines[start:]``, checked line by line.

    Token counts per line are found on the raw bytes and the numbers parsed in
    one C call, so the 2752 x 96 CMU block takes a few tens of milliseconds.
    """
    if n_channels == 0:
        return np.zeros((n_frames, 0))
    block = "\n".join(lines[start:])
    raw = np.frombuffer(block.encode("utf-8", errors="replace"), dtype=np.uint8)
    space = np.isin(raw, (9, 10, 11, 12, 13, 32))
    begins = ~space
    begins[1:] &= space[:-1]
    line_of = np.cumsum(raw == 10)
    counts = np.bincount(line_of[begins], minlength=len(lines) - start)
    filled = np.flatnonzero(counts)
    if len(filled) < n_frames:
        last = start + filled[-1] + 1 if len(filled) else start
        raise BVHError(
            f"BVH file truncated: Frames says {n_frames} but only {len(filled)} data lines follow "
            f"(last at line {last})"
        )
    if len(filled) > n_frames:
        raise BVHError(
            f"BVH line {start + filled[n_frames] + 1}: more data lines than the {n_frames} "
            "frames declared"
        )
    wrong = filled[counts[filled] != n_channels]
    if len(wrong):
        k = wrong[0]
        raise BVHError(
            f"BVH line {start + k + 1}: expected {n_channels} channel values, got {counts[k]}"
        )
    if n_frames == 0:
        return np.zeros((0, n_channels))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            data = np.fromstring(block, dtype=float, sep=" ")
        except (ValueError, DeprecationWarning):
            data = None
    if data is None or data.size != n_frames * n_channels:
        for k in filled:
            for tok in lines[start + k].split():
                try:
                    float(tok)
                except ValueError:
                    raise BVHError(
                        f"BVH line {start + k + 1}: non-numeric value {tok!r}"
                    ) from None
        raise BVHError(f"BVH lines {start + 1}-{len(lines)}: could not read the frame values")
    data = data.reshape(n_frames, n_channels)
    bad = ~np.isfinite(data)
    if bad.any():
        f, c = np.argwhere(bad)[0]
        raise BVHError(f"BVH line {start + filled[f] + 1}: non-finite value in channel {c + 1}")
    return data


def _read_text(path) -> str:
    raw = Path(os.fspath(path)).read_bytes()
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


# ---------------------------------------------------------------------------- frames
def _alignments(joints: list[_Joint], offsets=None) -> tuple[np.ndarray, np.ndarray]:
    """Alignment rotations ``(n, 3, 3)`` and segment lengths ``(n,)`` (file units).

    ``offsets`` are the joints' effective offsets (constant position channels
    in place of the OFFSET); default the OFFSETs.
    """
    n = len(joints)
    if offsets is None:
        offsets = [j.offset for j in joints]
    A = np.empty((n, 3, 3))
    lengths = np.zeros(n)
    for i, j in enumerate(joints):
        nonzero = [c for c in j.children if np.any(offsets[c] != 0.0)]
        main = None
        if j.parent < 0:
            main = nonzero[0] if len(nonzero) == 1 else None
        elif nonzero:
            main = nonzero[0]
        if main is None:
            A[i] = _UP_FRAME if j.parent < 0 else A[j.parent]
            continue
        d = offsets[main]
        lengths[i] = float(np.linalg.norm(d))
        A[i] = _frame_from_direction(d / lengths[i])
    return A, lengths


def _frame_from_direction(z: np.ndarray) -> np.ndarray:
    ax = np.abs(z)
    ref = np.array([0.0, 0.0, 1.0]) if ax[0] > max(ax[1], ax[2]) else np.array([1.0, 0.0, 0.0])
    x = ref - np.dot(ref, z) * z
    x /= np.linalg.norm(x)
    y = np.array([z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]])
    return np.stack([x, y, z], axis=1)


def _rotation_from_channels(order: str, values_deg: np.ndarray) -> np.ndarray:
    """``(F, 3, 3)`` product of elementary rotations in channel order."""
    f = values_deg.shape[0]
    if len(order) == 3:
        return matrix_from_euler(np.deg2rad(values_deg), order)
    R = np.broadcast_to(np.eye(3), (f, 3, 3)).copy()
    for k, ax in enumerate(order):
        R = R @ _elementary(_AXIS_INDEX[ax], np.deg2rad(values_deg[:, k]))
    return R


def _channel_columns(joints: list[_Joint]) -> list[dict[str, int]]:
    cols, col = [], 0
    for j in joints:
        cols.append({c: col + k for k, c in enumerate(j.channels)})
        col += len(j.channels)
    return cols


def _position_values(joints, data, cols) -> dict[int, np.ndarray]:
    """``{joint index: (n_frames, 3)}`` position-channel values, absent axes 0 (file units)."""
    out = {}
    for i, j in enumerate(joints):
        pos = [c for c in j.channels if c.endswith("position")]
        if pos:
            P = np.zeros((data.shape[0], 3))
            for c in pos:
                P[:, _AXIS_INDEX[c[0]]] = data[:, cols[i][c]]
            out[i] = P
    return out


def _constant_tolerance(joints, pos_vals) -> float:
    """Variation (file units) below which a position channel counts as constant.

    ``1e-6`` of the size of the skeleton at rest (joint offsets, or the first
    frame's position channels where a joint has them), at least ``1e-9``.
    """
    world = np.zeros((len(joints), 3))
    for i, j in enumerate(joints):
        local = pos_vals[i][0] if (i in pos_vals and i > 0 and len(pos_vals[i])) else j.offset
        world[i] = local if j.parent < 0 else world[j.parent] + local
    if len(joints) > 1:
        world = world[1:]
    extent = float(np.max(np.ptp(world, axis=0))) if len(world) else 0.0
    return max(1e-6 * extent, 1e-9)


def _root_rotation(joint: _Joint, data, cols) -> np.ndarray:
    """BVH rotation ``(n_frames, 3, 3)`` of a joint from its rotation channels."""
    order = "".join(c[0] for c in joint.channels if c.endswith("rotation"))
    f = data.shape[0]
    if not order:
        return np.broadcast_to(np.eye(3), (f, 3, 3)).copy()
    return _rotation_from_channels(order, data[:, [cols[c + "rotation"] for c in order]])


def _rest_euler(R: np.ndarray, sequence: str) -> np.ndarray:
    """Euler angles of one rest rotation, refined to machine precision.

    :func:`euler_from_matrix` treats middle angles within ~1e-6 rad of
    +-pi/2 as gimbal lock, which costs up to ~1e-6 rad; sideways bones (arms in
    a T pose under a vertical spine) sit right there. A few Gauss-Newton steps
    on the rotation error (Jacobian columns: the world axes of the three
    elementary rotations) make ``matrix_from_euler(angles) == R`` to ~1e-15.
    """
    ang = np.asarray(euler_from_matrix(R, sequence), dtype=float)
    axes = [_AXIS_INDEX[c] for c in sequence]
    err = np.linalg.norm(R - matrix_from_euler(ang, sequence))
    for _ in range(6):
        if err < 1e-15:
            break
        E = R @ matrix_from_euler(ang, sequence).T
        w = 0.5 * np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]])
        J = np.empty((3, 3))
        P = np.eye(3)
        for k, ax in enumerate(axes):
            J[:, k] = P[:, ax]
            P = P @ _elementary(ax, np.array(ang[k]))
        best = None
        for rcond in (1e-12, 1e-9, 1e-6, 1e-3):  # near lock, two columns are almost parallel
            cand = ang + np.linalg.lstsq(J, w, rcond=rcond)[0]
            e = np.linalg.norm(R - matrix_from_euler(cand, sequence))
            if best is None or e < best[0]:
                best = (e, cand)
        if best[0] >= err:
            break
        err, ang = best
    return ang


def _build(joints, data, frame_time, *, scale, euler_sequence, name, joint_positions):
    validate_sequence(euler_sequence)
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a positive number (units per file unit), got {scale!r}")
    if joint_positions not in ("error", "ignore"):
        raise ValueError(f"joint_positions must be 'error' or 'ignore', got {joint_positions!r}")
    n = len(joints)
    n_frames = data.shape[0]
    cols = _channel_columns(joints)
    pos_vals = _position_values(joints, data, cols)
    tol = _constant_tolerance(joints, pos_vals)

    def varies(i: int) -> float:
        P = pos_vals[i]
        return float(np.max(np.abs(P - P[0]))) if len(P) else 0.0

    # effective offsets: position channels replace the OFFSET (Blender, three.js)
    eff = [j.offset.copy() for j in joints]
    constant: dict[int, np.ndarray] = {}
    varying = []
    for i in pos_vals:
        if i == 0:
            continue
        if varies(i) > tol:
            varying.append(i)
        elif n_frames:
            eff[i] = pos_vals[i][0].copy()
            constant[i] = eff[i]
    root = joints[0]
    root_varies = 0 in pos_vals and varies(0) > tol
    carrier = None
    dropped: dict[str, list[str]] = {}
    if not root_varies and len(root.children) == 1 and root.children[0] in varying:
        carrier = root.children[0]  # the static root's only child carries the body
        varying = [i for i in varying if i != carrier]
    if varying:
        if joint_positions == "error":
            desc = ", ".join(
                f"{joints[i].name!r} (line {joints[i].line}, varies by {varies(i):.6g})"
                for i in varying
            )
            why = (
                "the root's position channels vary too"
                if root_varies
                else "only a static root's only child can carry the body's translation"
            )
            raise BVHError(
                f"BVH: joints {desc} have position channels that change over time; fauna_nb "
                f"motions translate only the root and {why}. Pass joint_positions='ignore' to "
                "drop them (each joint then sits at its OFFSET)."
            )
        for i in varying:
            dropped[joints[i].name] = [c for c in joints[i].channels if c.endswith("position")]
    A, lengths = _alignments(joints, eff)
    rotations = np.zeros((n_frames, n, 3))
    root_t = np.zeros((n_frames, 3))
    if 0 in pos_vals:
        root_world = pos_vals[0].copy()
    else:
        root_world = np.broadcast_to(root.offset, (n_frames, 3)).copy()
    root_position = None
    if carrier is not None and n_frames:
        root_position = root_world[0].copy()
        d = pos_vals[carrier] - joints[carrier].offset
        R0 = _root_rotation(root, data, cols[0])
        root_world = root_position + np.einsum("fij,fj->fi", R0, d)
    if n_frames:
        root_t = scale * (root_world - root.offset)
    segments = []
    meta_joints = {}
    for i, j in enumerate(joints):
        Ap = np.eye(3) if j.parent < 0 else A[j.parent]
        rest_R = Ap.T @ A[i]
        rest_rot = _rest_euler(rest_R, euler_sequence)
        rest_t = scale * (Ap.T @ eff[i])
        rot_order = "".join(c[0] for c in j.channels if c.endswith("rotation"))
        if rot_order and n_frames:
            vals = data[:, [cols[i][c + "rotation"] for c in rot_order]]
            R = _rotation_from_channels(rot_order, vals)
            Q = A[i].T @ R @ A[i]
            ang = euler_from_matrix(Q, euler_sequence)
            rotations[:, i] = np.unwrap(ang, axis=0)
        parent_name = None if j.parent < 0 else joints[j.parent].name
        segments.append(
            Segment(
                name=j.name,
                parent=parent_name,
                rest_translation=tuple(rest_t),
                rest_rotation=tuple(rest_rot),
                length=scale * lengths[i],
            )
        )
        kept = [c for c in j.channels if not (j.name in dropped and c.endswith("position"))]
        meta_joints[j.name] = {
            "channels": kept,
            "offset": [float(v) for v in j.offset],
            "alignment": A[i].tolist(),
            "end_site": bool(j.end_site),
        }
        if i in constant:
            meta_joints[j.name]["position"] = [float(v) for v in constant[i]]
    meta = {
        "version": _METADATA_VERSION,
        "unit_scale": float(scale),
        "frame_time": float(frame_time),
        "joints": meta_joints,
    }
    if dropped:
        meta["dropped_position_channels"] = dropped
    if carrier is not None:
        meta["translation_joint"] = joints[carrier].name
        if root_position is not None:
            meta["root_position"] = [float(v) for v in root_position]
    for arr in (rotations, root_t):
        if not np.all(np.isfinite(arr)):
            raise BVHError("BVH: channel values overflow to non-finite joint angles or positions")
    skeleton = Skeleton(
        tuple(segments),
        name=name,
        euler_sequence=euler_sequence,
        metadata={"source": "bvh", "bvh": meta},
    )
    if skeleton.names != [j.name for j in joints]:  # pragma: no cover - guarded by the parser
        raise RuntimeError("BVH joint order differs from the skeleton's topological order")
    return skeleton, Motion(rotations, root_t, 1.0 / frame_time)


def read_bvh(
    path,
    *,
    scale: float = 1.0,
    euler_sequence: str = DEFAULT_SEQUENCE,
    name: str | None = None,
    joint_positions: str = "error",
) -> tuple[Skeleton, Motion]:
    """Read a BVH file as a skeleton and a motion.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.bvh`` file.
    scale : float
        Output length units per file unit, applied to offsets, segment lengths
        and the root's position channels. Default 1.0 (file units). Use
        :data:`CMU_SCALE` to get metres from CMU files.
    euler_sequence : str
        Intrinsic Euler sequence of the returned skeleton's rest and joint
        rotations (default ``"XYZ"``: flexion, abduction, twist).
    name : str, optional
        Skeleton name; default the file's stem.
    joint_positions : {"error", "ignore"}
        What to do with *varying* position channels on non-root joints that
        are not the whole-body carrier (see "Position channels on joints" in
        the module docstring): raise a :class:`BVHError` (default), or drop
        them (the joint stays at its OFFSET; the dropped channel names are
        recorded in the metadata). Constant ones and the carrier are always
        read.

    Returns
    -------
    skeleton : Skeleton
        One segment per joint and per end site, in file order; frames aligned
        so that local z is the long axis (see the module docstring for the
        exact rule); ``metadata["bvh"]`` keeps what :func:`write_bvh` needs.
    motion : Motion
        ``rotations`` ``(n_frames, n_segments, 3)`` in radians (skeleton's
        sequence, unwrapped along time so each angle is continuous),
        ``root_translation`` ``(n_frames, 3)`` in ``scale`` units,
        ``fps = 1 / Frame Time``.

    Raises
    ------
    BVHError
        (a ``ValueError``) Malformed file, with its name and the offending
        line: truncated file, missing HIERARCHY or MOTION, mismatched braces,
        unknown channel name, wrong number of values in a frame line,
        non-numeric or overflowing data, bad ``Frames`` or ``Frame Time``,
        varying joint translations (see ``joint_positions``).
    """
    src = Path(os.fspath(path))
    _check_read_args(scale, euler_sequence, joint_positions)
    with _named_errors(src):
        lines = _split_lines(_read_text(src))
        joints, motion_idx = _parse_hierarchy(lines)
        if motion_idx is None:
            last = max((k + 1 for k, t in enumerate(lines) if t.strip()), default=1)
            raise BVHError(
                "BVH file truncated: no MOTION section after the hierarchy (file ends at line "
                f"{last})"
            )
        _name_end_sites(joints)
        n_frames, frame_time, start = _parse_motion_header(lines, motion_idx)
        n_channels = sum(len(j.channels) for j in joints)
        data = _parse_data(lines, start, n_frames, n_channels)
        return _build(
            joints,
            data,
            frame_time,
            scale=scale,
            euler_sequence=euler_sequence,
            name=src.stem if name is None else name,
            joint_positions=joint_positions,
        )


def _check_read_args(scale, euler_sequence, joint_positions) -> None:
    validate_sequence(euler_sequence)
    if isinstance(scale, bool) or not isinstance(scale, (int, float, np.floating)):
        raise TypeError(f"scale must be a number, got {type(scale).__name__}")
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a positive number (units per file unit), got {scale!r}")
    if joint_positions not in ("error", "ignore"):
        raise ValueError(f"joint_positions must be 'error' or 'ignore', got {joint_positions!r}")


class _named_errors:
    """Context manager turning a malformed-structure error into a BVHError naming the file."""

    def __init__(self, path: Path):
        self.path = path

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc is None or exc_type in (FileNotFoundError, IsADirectoryError, PermissionError):
            return False
        name = self.path.name
        if isinstance(exc, BVHError):
            msg = str(exc)
            if not msg.startswith(f"{name}: "):
                raise BVHError(f"{name}: {msg}") from None
            return False
        if isinstance(exc, (ValueError, OverflowError, FloatingPointError, MemoryError)):
            raise BVHError(f"{name}: not a valid BVH file ({exc})") from exc
        return False


def read_bvh_skeleton(
    path,
    *,
    scale: float = 1.0,
    euler_sequence: str = DEFAULT_SEQUENCE,
    name: str | None = None,
) -> Skeleton:
    """Read only the HIERARCHY of a BVH file (the MOTION data is not parsed).

    Same conversion and parameters as :func:`read_bvh`. When non-root joints
    have position channels (which set their rest positions) the frames are
    read too, with ``joint_positions="ignore"``. The metadata's
    ``frame_time`` is that of the file (``nan`` if there is no MOTION part).
    """
    src = Path(os.fspath(path))
    _check_read_args(scale, euler_sequence, "ignore")
    with _named_errors(src):
        lines = _split_lines(_read_text(src))
        joints, motion_idx = _parse_hierarchy(lines)
        if motion_idx is not None and any(
            c.endswith("position") for j in joints[1:] for c in j.channels
        ):
            # position channels on joints change the rest offsets: read the frames too
            skeleton, _ = read_bvh(
                src, scale=scale, euler_sequence=euler_sequence, name=name,
                joint_positions="ignore",
            )
            return skeleton
        _name_end_sites(joints)
        frame_time = float("nan")
        if motion_idx is not None:
            frame_time = _parse_motion_header(lines, motion_idx)[1]
        n_channels = sum(len(j.channels) for j in joints)
        skeleton, _ = _build(
            joints,
            np.zeros((0, n_channels)),
            1.0,
            scale=scale,
            euler_sequence=euler_sequence,
            name=src.stem if name is None else name,
            joint_positions="ignore",
        )
        skeleton.metadata["bvh"]["frame_time"] = frame_time
        return skeleton


# ------------------------------------------------------------------- frames of any skeleton
def world_rest_orientations(skeleton: Skeleton) -> np.ndarray:
    """World orientation of every segment frame in the rest posture.

    Parameters
    ----------
    skeleton : Skeleton

    Returns
    -------
    ndarray, shape (n_segments, 3, 3)
        ``A_i = A_parent @ Rest_i`` (rest rotations only; the root's is its own
        rest rotation). For a skeleton read from BVH these are the alignment
        rotations of the module docstring.
    """
    rest = skeleton.rest_matrices[:, :3, :3]
    A = np.empty((skeleton.n_segments, 3, 3))
    for i, p in enumerate(skeleton.parents):
        A[i] = rest[i] if p < 0 else A[p] @ rest[i]
    return A


def rebase_motion(motion: Motion, source: Skeleton, target: Skeleton) -> Motion:
    """Re-express a motion of ``source`` as joint rotations in the frames of ``target``.

    BVH joint rotations are given in frames parallel to the world at rest, so
    they carry over between skeletons with the same joint names whatever the
    bone lengths (this is how motions of different CMU subjects share one
    hierarchy). A fauna_nb joint rotation is ``Q = A^T R A`` with ``A`` the
    segment's world rest orientation; this function computes
    ``Q_target = A_t^T A_s Q_source A_s^T A_t`` segment by segment, so that
    the BVH rotation ``R`` is unchanged. Use it to drive
    :func:`fauna_nb.model.presets.human` with a file whose offsets (and
    hence alignment frames) differ from the bundled CMU subject.

    Parameters
    ----------
    motion : Motion
        Motion of ``source``.
    source, target : Skeleton
        Skeletons with the same segment names (in any order).

    Returns
    -------
    Motion
        Rotations ``(n_frames, target.n_segments, 3)`` in ``target``'s Euler
        sequence; the root translation and fps are copied unchanged (scale
        them yourself if the skeletons differ in size).
    """
    if motion.n_segments != source.n_segments:
        raise ValueError(
            f"motion has {motion.n_segments} segments, source {source.name!r} has "
            f"{source.n_segments}"
        )
    if sorted(source.names) != sorted(target.names):
        missing = sorted(set(source.names) ^ set(target.names))
        raise ValueError(f"source and target must have the same segment names; differ: {missing}")
    A_s = world_rest_orientations(source)
    A_t = world_rest_orientations(target)
    out = np.zeros((motion.n_frames, target.n_segments, 3))
    for j, name in enumerate(target.names):
        i = source.index(name)
        Q = matrix_from_euler(motion.rotations[:, i], source.euler_sequence)
        B = A_s[i].T @ A_t[j]  # target frame in source frame
        Qt = B.T @ Q @ B
        ang = np.unwrap(euler_from_matrix(Qt, target.euler_sequence), axis=0)
        rest = np.all(motion.rotations[:, i] == 0.0, axis=-1)
        ang[rest] = 0.0  # the rest posture stays exactly zero, free of round-off
        out[:, j] = ang
    return Motion(out, motion.root_translation.copy(), motion.fps)


# ---------------------------------------------------------------------------- writing
def _complete_sequence(order: str) -> str:
    return order + "".join(a for a in "XYZ" if a not in order)


def _channels_for(
    seg: Segment, meta: dict | None, channel_order, is_root: bool, needs_position: bool
) -> list[str]:
    """Channel list of one written joint."""
    default_rot = "ZXY"
    if isinstance(channel_order, str):
        rot = channel_order
    elif isinstance(channel_order, dict) and seg.name in channel_order:
        rot = channel_order[seg.name]
    else:
        rot = None
    if rot is not None:
        rot = str(rot).upper()
        if len(rot) != 3 or sorted(rot) != ["X", "Y", "Z"]:
            raise ValueError(
                f"channel order for {seg.name!r} must be a permutation of 'XYZ', got {rot!r}"
            )
    if meta is not None and rot is None:
        channels = list(meta["channels"])
    else:
        if rot is None:
            rot = default_rot
        if meta is not None:
            pos = [c for c in meta["channels"] if c.endswith("position")]
        else:
            pos = ["Xposition", "Yposition", "Zposition"] if is_root else []
        channels = pos + [a + "rotation" for a in rot]
    if is_root and needs_position and not any(c.endswith("position") for c in channels):
        channels = ["Xposition", "Yposition", "Zposition"] + channels
    return channels


def _fmt(v: float, precision: int) -> str:
    s = f"{v:.{precision}g}"
    return "0" if s == "-0" else s


def _written_positions(skeleton, motion, bvh_meta, channel_lists, offsets, A, scale,
                       has_root_position) -> dict[int, np.ndarray]:
    """Values ``(n_frames, 3)`` (file units) of the root's and the carrier's position channels.

    The root's position channels hold its world position (they replace the
    OFFSET). A skeleton read from a file whose whole-body translation sat on
    the root's only child (``metadata["bvh"]["translation_joint"]``) gets it
    back there: the root stays at its recorded position and the child's
    channels carry ``OFFSET + R_root^T (P_root - root_position)``.
    """
    nf = motion.n_frames
    world = offsets[0] + motion.root_translation / scale
    if not has_root_position:
        return {}
    out = {0: world}
    name = bvh_meta.get("translation_joint")
    c0 = bvh_meta.get("root_position")
    if not (isinstance(name, str) and name in skeleton.names):
        return out
    c = skeleton.index(name)
    only_child = [i for i in range(1, skeleton.n_segments) if skeleton.parents[i] == 0] == [c]
    if not (only_child and any(ch.endswith("position") for ch in channel_lists[c])):
        return out
    if c0 is None:
        c0 = offsets[0]
    c0 = np.asarray(c0, dtype=float)
    if c0.shape != (3,) or not np.all(np.isfinite(c0)):
        return out
    Q = matrix_from_euler(motion.rotations[:, 0], skeleton.euler_sequence)
    R = A[0] @ Q @ A[0].T
    d = np.einsum("fji,fj->fi", R, world - c0)
    out[0] = np.broadcast_to(c0, (nf, 3)).copy()
    out[c] = offsets[c] + d
    return out


def write_bvh(
    path,
    skeleton: Skeleton,
    motion: Motion,
    *,
    channel_order: str | dict | None = None,
    scale: float | None = None,
    precision: int = 10,
) -> Path:
    """Write a skeleton and a motion as a BVH file.

    Parameters
    ----------
    path : str or os.PathLike
        Output file (written atomically; an existing file is replaced).
    skeleton : Skeleton
        Any skeleton. A skeleton read by :func:`read_bvh` is written back with
        its original hierarchy, channel lists and end sites; any other is
        written with one JOINT per segment (see the module docstring).
    motion : Motion
        ``(n_frames, n_segments, 3)`` rotations of ``skeleton``.
    channel_order : str or dict, optional
        Rotation channel order, e.g. ``"ZXY"`` for every joint, or a dict
        ``{segment name: "XYZ"}`` for some joints. Default: the orders recorded
        in ``skeleton.metadata["bvh"]``, else ``"ZXY"``. The root always gets
        position channels (``Xposition Yposition Zposition`` unless recorded
        otherwise).
    scale : float, optional
        Skeleton length units per file unit (file value = value / scale).
        Default: ``metadata["bvh"]["unit_scale"]`` if present, else 1.0.
    precision : int
        Significant digits of the written numbers (default 10).

    Returns
    -------
    Path
        The written file.

    Raises
    ------
    ValueError
        Motion and skeleton do not match, an end-site segment has a rotation
        above 1e-9 rad (BVH end sites carry no channels), or a recorded channel list
        with fewer than three rotations cannot represent the motion.

    Notes
    -----
    The root's position channels hold its world position (rest translation
    plus root translation: they replace the OFFSET when read, by fauna_nb,
    Blender or three.js); recorded constant joint positions and a recorded
    whole-body carrier joint (``metadata["bvh"]["translation_joint"]``) are
    written back as they were read.
    Leaf segments that are not recorded end sites get an End Site at their
    tip, ``length`` along local z; reading the file back adds a
    ``"<name>_end"`` segment for it. Joint positions of the written file equal
    the skeleton's forward kinematics (a test proves it).
    """
    check_motion(skeleton, motion)
    if not all(np.all(np.isfinite(a)) for a in (motion.rotations, motion.root_translation)):
        raise ValueError("motion contains non-finite values; BVH cannot store them")
    if channel_order is not None and not isinstance(channel_order, (str, dict)):
        raise TypeError(f"channel_order must be a str, a dict or None, got {channel_order!r}")
    if not (isinstance(precision, int) and 1 <= precision <= 17):
        raise ValueError(f"precision must be an integer in 1..17, got {precision!r}")
    bvh_meta = skeleton.metadata.get("bvh") if isinstance(skeleton.metadata, dict) else None
    if not isinstance(bvh_meta, dict):
        bvh_meta = {}
    joints_meta = bvh_meta.get("joints") if isinstance(bvh_meta.get("joints"), dict) else {}
    if scale is None:
        scale = float(bvh_meta.get("unit_scale", 1.0))
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a positive number, got {scale!r}")

    if isinstance(channel_order, dict):
        unknown = sorted(set(channel_order) - set(skeleton.names))
        if unknown:
            raise ValueError(f"channel_order names segments not in the skeleton: {unknown}")
    for seg in skeleton.segments:
        if seg.name != " ".join(seg.name.split()) or any(c in seg.name for c in "{}"):
            raise ValueError(
                f"segment name {seg.name!r} cannot be written to BVH (braces, line breaks or "
                "leading, trailing or repeated spaces)"
            )
    n = skeleton.n_segments
    parents = skeleton.parents
    A = world_rest_orientations(skeleton)
    offsets = np.empty((n, 3))
    for i in range(n):
        p = parents[i]
        Ap = np.eye(3) if p < 0 else A[p]
        offsets[i] = Ap @ skeleton.rest_translations[i] / scale
    same_unit = scale == bvh_meta.get("unit_scale", None)
    # offsets: effective joint positions in the parent (position channels where constant);
    # file_offsets: what the OFFSET lines say (the file's own OFFSET where it is recorded)
    file_offsets = np.empty((n, 3))
    for i, seg in enumerate(skeleton.segments):
        o = offsets[i]
        # 1e-6 relative: rest rotations stored as Euler angles lose up to ~1e-7 near gimbal lock
        tol = 1e-6 * max(1.0, float(np.linalg.norm(o)))
        meta = joints_meta.get(seg.name)
        meta = meta if isinstance(meta, dict) else {}
        recorded = meta.get("offset")
        position = meta.get("position") if i > 0 else None
        target = position if position is not None else recorded
        if same_unit and target is not None and np.shape(target) == (3,):
            if np.all(np.abs(np.asarray(target, dtype=float) - o) <= tol):
                offsets[i] = target  # the file's own digits, free of round-off
                ok = recorded is not None and np.shape(recorded) == (3,)
                file_offsets[i] = recorded if ok else offsets[i]
                continue
        offsets[i] = np.where(np.abs(o) <= 1e-12 * max(1.0, float(np.linalg.norm(o))), 0.0, o)
        file_offsets[i] = offsets[i]
    children = [[] for _ in range(n)]
    for i in range(1, n):
        children[parents[i]].append(i)

    nf = motion.n_frames
    seq = skeleton.euler_sequence
    needs_position = bool(np.any(motion.root_translation != 0.0))
    is_end = []
    channel_lists = []
    for i, seg in enumerate(skeleton.segments):
        meta = joints_meta.get(seg.name)
        if not (isinstance(meta, dict) and isinstance(meta.get("channels"), list)):
            meta = None
        elif not all(c in _CHANNEL_NAMES.values() for c in meta["channels"]):
            meta = None  # not a channel list this module wrote: ignore it
        end = bool(i > 0 and not children[i] and meta is not None and meta.get("end_site"))
        is_end.append(end)
        if end:
            if np.any(np.abs(motion.rotations[:, i]) > 1e-9):
                raise ValueError(
                    f"segment {seg.name!r} is a BVH End Site but has non-zero rotations in the "
                    "motion; end sites carry no channels (set its rotations to zero)"
                )
            channel_lists.append([])
            continue
        channel_lists.append(_channels_for(seg, meta, channel_order, i == 0, needs_position))

    positions = _written_positions(
        skeleton, motion, bvh_meta, channel_lists, offsets, A, scale, has_root_position=any(
            c.endswith("position") for c in channel_lists[0]
        )
    )
    columns = []
    for i, seg in enumerate(skeleton.segments):
        chans = channel_lists[i]
        if not chans:
            continue
        block = np.zeros((nf, len(chans)))
        rot = [c[0] for c in chans if c.endswith("rotation")]
        if rot and nf:
            Q = matrix_from_euler(motion.rotations[:, i], seq)
            R = A[i] @ Q @ A[i].T
            order = "".join(rot)
            full = _complete_sequence(order)
            ang = euler_from_matrix(R, full)
            if len(order) < 3:
                # the dropped (last) angle must vanish; the principal solution may put pi
                # there, then the equivalent (a + pi, pi - b, c + pi) has it at zero
                flip = np.abs(ang[:, 2]) > np.pi / 2
                ang[flip] = ang[flip] + [np.pi, 0.0, np.pi]
                ang[flip, 1] = np.pi - ang[flip, 1]
                resid = np.abs(np.angle(np.exp(1j * ang[:, len(order) :])))
                if np.any(resid > 1e-9):
                    f = int(np.argwhere(resid > 1e-9)[0, 0])
                    raise ValueError(
                        f"joint {seg.name!r} has rotation channels {order!r} only, but its "
                        f"rotation in frame {f} needs the other axes too"
                    )
            ang = np.unwrap(ang, axis=0)
            deg = np.rad2deg(ang[:, : len(order)])
            for k, ax in enumerate(order):
                block[:, chans.index(ax + "rotation")] = deg[:, k]
        value = positions.get(i)
        if value is None and i > 0 and any(c.endswith("position") for c in chans):
            value = np.broadcast_to(offsets[i], (nf, 3))
        if value is not None:
            for ax, k in _AXIS_INDEX.items():
                c = ax + "position"
                if c in chans:
                    block[:, chans.index(c)] = value[:, k]
                elif np.any(np.abs(value[:, k]) > 1e-9 * max(1.0, float(np.max(np.abs(value))))):
                    what = "root translation" if i == 0 else f"position of joint {seg.name!r}"
                    raise ValueError(
                        f"{what} along {ax} is non-zero but the recorded channels {chans} have "
                        f"no {c} (position channels replace the OFFSET)"
                    )
        columns.append(block)
    data = np.concatenate(columns, axis=1) + 0.0 if columns else np.zeros((nf, 0))

    out = io.StringIO()
    out.write("HIERARCHY\n")

    def vec(v):
        return " ".join(_fmt(float(x), precision) for x in v)

    def write_joint(i: int, depth: int):
        tab = "\t" * depth
        seg = skeleton.segments[i]
        kw = "ROOT" if i == 0 else "JOINT"
        out.write(f"{tab}{kw} {seg.name}\n{tab}{{\n")
        out.write(f"{tab}\tOFFSET {vec(file_offsets[i])}\n")
        chans = channel_lists[i]
        out.write(f"{tab}\tCHANNELS {len(chans)}{''.join(' ' + c for c in chans)}\n")
        for c in children[i]:
            if is_end[c]:
                out.write(f"{tab}\tEnd Site\n{tab}\t{{\n{tab}\t\tOFFSET {vec(file_offsets[c])}\n")
                out.write(f"{tab}\t}}\n")
            else:
                write_joint(c, depth + 1)
        if not children[i] and skeleton.segments[i].name not in joints_meta:
            tip = A[i] @ np.array([0.0, 0.0, seg.length]) / scale
            out.write(f"{tab}\tEnd Site\n{tab}\t{{\n{tab}\t\tOFFSET {vec(tip)}\n{tab}\t}}\n")
        out.write(f"{tab}}}\n")

    write_joint(0, 0)
    frame_time = 1.0 / motion.fps
    recorded = bvh_meta.get("frame_time")
    if isinstance(recorded, float) and np.isfinite(recorded) and recorded > 0:
        if abs(1.0 / recorded - motion.fps) <= 1e-12 * motion.fps:
            frame_time = recorded
    out.write(f"MOTION\nFrames: {nf}\nFrame Time: {float(frame_time)!r}\n")
    if nf and data.shape[1]:
        fmt = f"%.{precision}g"
        np.savetxt(out, data, fmt=fmt, delimiter=" ")
    elif nf:
        out.write("\n" * nf)
    return _atomic_write_text(path, out.getvalue())
