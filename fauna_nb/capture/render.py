"""A CPU ray caster of bone volumes: synthetic video with depth and segment ground truth.

:func:`render_frames` draws every segment's :class:`~fauna_nb.model.skeleton.BoneVolume`
(ellipsoid or capsule) as seen by a camera of :mod:`fauna_nb.capture.camera`.
For every pixel centre inside a volume's projected bounding box a ray is cast
along the viewing direction (parallel to -Z for an orthographic camera, from the
pinhole for a perspective one) and intersected analytically with the volume; a
z-buffer keeps the nearest surface (largest world Z). The frame gets a Lambert
shading of the surface normal under one directional light plus ambient light,
over a plain or a procedural (seeded) background. Besides the RGB frames the
renderer returns the depth (world Z of the visible surface) and the index of
the visible segment per pixel, which are the ground truth for occlusion tests:
:func:`visibility` tells whether points fixed to segments are visible.

Pixels follow the house convention: ``(x, y)`` with the centre of pixel
``(i, j)`` (column ``i``, row ``j``) at ``(i + 0.5, j + 0.5)``. Frames are RGB.

The hot loops are compiled with numba and run in parallel over frames.
"""

from __future__ import annotations

import numba
import numpy as np

from ..model.kinematics import forward_kinematics, points_to_world
from ..model.motion import Motion, Pose
from ..model.skeleton import Skeleton
from ..model.validation import check_motion, check_pose, check_skeleton
from .camera import Camera, OrthographicCamera, PerspectiveCamera

__all__ = ["segment_colours", "render_frames", "visibility", "write_video"]

_ELLIPSOID, _CAPSULE = 0, 1
_ORTHO, _PERSP = 0, 1
_LIGHT = np.array([-0.35, 0.65, 0.68])  # toward the light: from upper left, in front
_AMBIENT = 0.35
_ORTHO_RAY_Z = 1.0e3  # orthographic rays start this far toward the camera (metres)


# --------------------------------------------------------------------------- kernels
@numba.njit(cache=True, nogil=True)
def _hit(shape, rot, trn, rx, ry, z0, z1, ox, oy, oz, dx, dy, dz):  # pragma: no cover
    """First intersection of the ray ``o + t d`` with one volume.

    Returns ``(t, nx, ny, nz)`` with the world normal, or ``t = inf`` on a miss.
    """
    # ray in the volume's local frame: R^T (o - T), R^T d
    px, py, pz = ox - trn[0], oy - trn[1], oz - trn[2]
    lx = rot[0, 0] * px + rot[1, 0] * py + rot[2, 0] * pz
    ly = rot[0, 1] * px + rot[1, 1] * py + rot[2, 1] * pz
    lz = rot[0, 2] * px + rot[1, 2] * py + rot[2, 2] * pz
    ex = rot[0, 0] * dx + rot[1, 0] * dy + rot[2, 0] * dz
    ey = rot[0, 1] * dx + rot[1, 1] * dy + rot[2, 1] * dz
    ez = rot[0, 2] * dx + rot[1, 2] * dy + rot[2, 2] * dz
    best = np.inf
    nlx = 0.0
    nly = 0.0
    nlz = 0.0
    if shape == _ELLIPSOID:
        zc = 0.5 * (z0 + z1)
        hz = max(0.5 * (z1 - z0), 1e-9)
        qx, qy, qz = lx / rx, ly / ry, (lz - zc) / hz
        fx, fy, fz = ex / rx, ey / ry, ez / hz
        a = fx * fx + fy * fy + fz * fz
        b = qx * fx + qy * fy + qz * fz
        c = qx * qx + qy * qy + qz * qz - 1.0
        disc = b * b - a * c
        if disc >= 0.0 and a > 0.0:
            t = (-b - np.sqrt(disc)) / a
            if t > 0.0:
                best = t
                nlx = (qx + t * fx) / rx
                nly = (qy + t * fy) / ry
                nlz = (qz + t * fz) / hz
    else:
        r = max(rx, ry)
        # cylinder side
        a = ex * ex + ey * ey
        if a > 1e-14:
            b = lx * ex + ly * ey
            c = lx * lx + ly * ly - r * r
            disc = b * b - a * c
            if disc >= 0.0:
                t = (-b - np.sqrt(disc)) / a
                z = lz + t * ez
                if t > 0.0 and z0 <= z <= z1:
                    best = t
                    nlx = lx + t * ex
                    nly = ly + t * ey
                    nlz = 0.0
        # the two hemispherical caps (whole spheres: their inner halves lie in the body)
        for zs in (z0, z1):
            qz = lz - zs
            a = ex * ex + ey * ey + ez * ez
            b = lx * ex + ly * ey + qz * ez
            c = lx * lx + ly * ly + qz * qz - r * r
            disc = b * b - a * c
            if disc >= 0.0:
                t = (-b - np.sqrt(disc)) / a
                if 0.0 < t < best:
                    best = t
                    nlx = lx + t * ex
                    nly = ly + t * ey
                    nlz = qz + t * ez
    if best == np.inf:
        return best, 0.0, 0.0, 0.0
    nx = rot[0, 0] * nlx + rot[0, 1] * nly + rot[0, 2] * nlz
    ny = rot[1, 0] * nlx + rot[1, 1] * nly + rot[1, 2] * nlz
    nz = rot[2, 0] * nlx + rot[2, 1] * nly + rot[2, 2] * nlz
    norm = np.sqrt(nx * nx + ny * ny + nz * nz)
    if norm > 0.0:
        nx /= norm
        ny /= norm
        nz /= norm
    return best, nx, ny, nz


@numba.njit(cache=True, nogil=True)
def _ray(kind, scale, cx, cy, dist, px, py):  # pragma: no cover - compiled
    """Origin and direction of the ray through pixel position ``(px, py)``."""
    if kind == _ORTHO:
        return (px - cx) / scale, (cy - py) / scale, _ORTHO_RAY_Z, 0.0, 0.0, -1.0
    # perspective: from the pinhole at (0, 0, dist) through the image-plane point
    return 0.0, 0.0, dist, (px - cx) * dist / scale, (cy - py) * dist / scale, -dist


@numba.njit(cache=True, nogil=True)
def _project(kind, scale, cx, cy, dist, x, y, z):  # pragma: no cover - compiled
    if kind == _ORTHO:
        return cx + scale * x, cy - scale * y
    k = scale / (dist - z)
    return cx + k * x, cy - k * y


@numba.njit(cache=True, parallel=True)
def _render_kernel(
    rots,
    trns,
    shapes,
    rx,
    ry,
    z0,
    z1,
    seg_of_vol,
    kind,
    scale,
    cx,
    cy,
    dist,
    width,
    height,
    light,
    depth,
    seg_out,
    shade,
):  # pragma: no cover - compiled
    n_frames = rots.shape[0]
    n_vol = shapes.shape[0]
    for f in numba.prange(n_frames):
        for v in range(n_vol):
            rot = rots[f, v]
            trn = trns[f, v]
            # projected bounding box of the local box around the volume
            if shapes[v] == _ELLIPSOID:
                bx, by, bz0, bz1 = rx[v], ry[v], z0[v], z1[v]
            else:
                r = max(rx[v], ry[v])
                bx, by, bz0, bz1 = r, r, z0[v] - r, z1[v] + r
            xmin = np.inf
            xmax = -np.inf
            ymin = np.inf
            ymax = -np.inf
            behind = False
            for sx in (-bx, bx):
                for sy in (-by, by):
                    for sz in (bz0, bz1):
                        wx = rot[0, 0] * sx + rot[0, 1] * sy + rot[0, 2] * sz + trn[0]
                        wy = rot[1, 0] * sx + rot[1, 1] * sy + rot[1, 2] * sz + trn[1]
                        wz = rot[2, 0] * sx + rot[2, 1] * sy + rot[2, 2] * sz + trn[2]
                        if kind == _PERSP and wz >= dist:
                            behind = True
                            continue
                        qx, qy = _project(kind, scale, cx, cy, dist, wx, wy, wz)
                        xmin = min(xmin, qx)
                        xmax = max(xmax, qx)
                        ymin = min(ymin, qy)
                        ymax = max(ymax, qy)
            if behind:
                continue  # volumes crossing the camera plane are not drawn
            i0 = max(int(np.ceil(xmin - 0.5)), 0)
            i1 = min(int(np.floor(xmax - 0.5)), width - 1)
            j0 = max(int(np.ceil(ymin - 0.5)), 0)
            j1 = min(int(np.floor(ymax - 0.5)), height - 1)
            for j in range(j0, j1 + 1):
                for i in range(i0, i1 + 1):
                    ox, oy, oz, dx, dy, dz = _ray(kind, scale, cx, cy, dist, i + 0.5, j + 0.5)
                    t, nx, ny, nz = _hit(
                        shapes[v], rot, trn, rx[v], ry[v], z0[v], z1[v], ox, oy, oz, dx, dy, dz
                    )
                    if t == np.inf:
                        continue
                    z = oz + t * dz
                    cur = depth[f, j, i]
                    if np.isnan(cur) or z > cur:
                        depth[f, j, i] = z
                        seg_out[f, j, i] = seg_of_vol[v]
                        # normal facing the viewer (-ray direction)
                        if nx * dx + ny * dy + nz * dz > 0.0:
                            nx, ny, nz = -nx, -ny, -nz
                        shade[f, j, i] = max(nx * light[0] + ny * light[1] + nz * light[2], 0.0)


@numba.njit(cache=True, nogil=True)
def _composite_kernel(seg, shade, colours, bg, ambient, shading, out):  # pragma: no cover
    """RGB frames from segment ids, shading and a background (one image or one per frame)."""
    n_frames, height, width = seg.shape
    n_bg = bg.shape[0]
    for f in range(n_frames):
        fb = np.int64(min(f, n_bg - 1))
        for j in range(height):
            for i in range(width):
                s = seg[f, j, i]
                if s < 0:
                    for c in range(3):
                        out[f, j, i, c] = bg[fb, j, i, c]
                else:
                    level = ambient + (1.0 - ambient) * shade[f, j, i] if shading else 1.0
                    for c in range(3):
                        val = colours[s, c] * level * 255.0 + 0.5
                        out[f, j, i, c] = min(max(int(val), 0), 255)


@numba.njit(cache=True, nogil=True)
def _own_depth_kernel(
    rots, trns, shapes, rx, ry, z0, z1, vol_of_point, pix, pz, kind, scale, cx, cy, dist, out
):  # pragma: no cover - compiled
    """Depth of each point's own volume surface along the ray of its pixel centre."""
    n_frames = pix.shape[0]
    n_pts = pix.shape[1]
    for f in range(n_frames):
        for k in range(n_pts):
            v = vol_of_point[k]
            zbest = pz[f, k]
            if v >= 0:
                ox, oy, oz, dx, dy, dz = _ray(kind, scale, cx, cy, dist, pix[f, k, 0], pix[f, k, 1])
                t, _, _, _ = _hit(
                    shapes[v],
                    rots[f, v],
                    trns[f, v],
                    rx[v],
                    ry[v],
                    z0[v],
                    z1[v],
                    ox,
                    oy,
                    oz,
                    dx,
                    dy,
                    dz,
                )
                if t != np.inf:
                    zbest = max(zbest, oz + t * dz)
            out[f, k] = zbest


# --------------------------------------------------------------------------- helpers
def _camera_params(camera) -> tuple[int, float, float, float, float]:
    if isinstance(camera, OrthographicCamera):
        return _ORTHO, float(camera.scale), float(camera.cx), float(camera.cy), 1.0
    if isinstance(camera, PerspectiveCamera):
        return (
            _PERSP,
            float(camera.focal),
            float(camera.cx),
            float(camera.cy),
            float(camera.distance),
        )
    raise TypeError(
        f"camera must be an OrthographicCamera or a PerspectiveCamera, got {type(camera).__name__}"
    )


def _volume_arrays(skeleton: Skeleton):
    """Per-segment volume parameters; segments without a volume get ``shape = -1``."""
    n = skeleton.n_segments
    shapes = np.full(n, -1, dtype=np.int64)
    rx = np.ones(n)
    ry = np.ones(n)
    z0 = np.zeros(n)
    z1 = np.zeros(n)
    for i, s in enumerate(skeleton.segments):
        vol = s.volume
        if vol is None:
            continue
        shapes[i] = _ELLIPSOID if vol.shape == "ellipsoid" else _CAPSULE
        rx[i], ry[i] = vol.radius_x, vol.radius_y
        z0[i], z1[i] = vol.start * s.length, vol.end * s.length
    return shapes, rx, ry, z0, z1


def _state(skeleton: Skeleton, motion) -> Motion:
    """Check ``skeleton`` and ``motion`` (a Motion or a Pose); a Pose becomes one frame."""
    if isinstance(motion, Pose):
        check_pose(skeleton, motion, name="motion")
        return Motion(motion.rotations[None], motion.root_translation[None], 30.0)
    check_skeleton(skeleton)
    if not isinstance(motion, Motion):
        raise TypeError(f"motion must be a Motion or a Pose, got {type(motion).__name__}")
    return check_motion(skeleton, motion)


def _frame_indices(frames, n_frames: int) -> np.ndarray:
    if frames is None:
        return np.arange(n_frames)
    idx = np.atleast_1d(np.asarray(frames))
    if idx.size == 0:
        return np.zeros(0, dtype=np.intp)
    if idx.ndim != 1 or not np.issubdtype(idx.dtype, np.integer):
        raise ValueError(f"frames must be a sequence of frame indices, got {frames!r}")
    if idx.size and (idx.min() < -n_frames or idx.max() >= n_frames):
        raise IndexError(f"frames out of range for a motion of {n_frames} frames: {frames!r}")
    return np.mod(idx, n_frames)


def _size(size) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in size)
    except (TypeError, ValueError):
        raise ValueError(f"size must be (width, height) in pixels, got {size!r}") from None
    if w < 1 or h < 1 or (w, h) != tuple(size):
        raise ValueError(f"size must be two positive integers (width, height), got {size!r}")
    return w, h


def segment_colours(skeleton: Skeleton) -> np.ndarray:
    """Base RGB colour of each segment, a bay horse by default.

    Trunk, neck, head and upper limbs brown; the lower limbs (below carpus and
    hock), the tail and the eyes near-black; hooves dark grey. The limbs, eye
    and ear of the far side (the side, ``L`` or ``R``, whose segments lie at
    lower world Z at rest) are 20 % darker, so that crossing legs stay apart.

    Returns
    -------
    ndarray, shape (n_segments, 3), float in [0, 1]
    """
    brown = (0.58, 0.36, 0.2)
    black = (0.17, 0.13, 0.11)
    hoof = (0.3, 0.29, 0.27)
    out = np.empty((skeleton.n_segments, 3))
    z = forward_kinematics(skeleton, Motion.rest(skeleton, 1))[0, :, 2, 3]
    sides = {"L": ("LF_", "LH_", "L_"), "R": ("RF_", "RH_", "R_")}
    mean_z = {}
    for side, prefixes in sides.items():
        members = [i for i, s in enumerate(skeleton.segments) if s.name.startswith(prefixes)]
        mean_z[side] = float(np.mean(z[members])) if members else 0.0
    far = sides["L"] if mean_z["L"] < mean_z["R"] else sides["R"]
    for i, s in enumerate(skeleton.segments):
        nm = s.name
        if nm.endswith("_coffin"):
            c = hoof
        elif nm.endswith(("_fetlock", "_pastern")) or nm.startswith("Cd") or nm.endswith("_eye"):
            c = black
        elif nm.endswith("_carpus") or nm.endswith("_hock"):
            c = tuple(0.5 * (a + b) for a, b in zip(brown, black, strict=True))
        elif nm in ("nose", "jaw"):
            c = (0.45, 0.3, 0.2)
        else:
            c = brown
        out[i] = np.asarray(c) * (0.8 if nm.startswith(far) else 1.0)
    return out


def _background(kind, width: int, height: int, camera, n_frames: int, seed) -> np.ndarray:
    """Background image ``(h, w, 3)`` or per-frame ``(F, h, w, 3)``, uint8 RGB."""
    if isinstance(kind, np.ndarray):
        if (
            kind.dtype != np.uint8
            or kind.shape[-3:] != (height, width, 3)
            or kind.ndim not in (3, 4)
        ):
            raise ValueError(
                f"a background image must be uint8 of shape ({height}, {width}, 3) or "
                f"(n_frames, {height}, {width}, 3), got {kind.dtype} {kind.shape}"
            )
        if kind.ndim == 4 and kind.shape[0] != n_frames:
            raise ValueError(f"a per-frame background needs {n_frames} frames, got {kind.shape[0]}")
        return kind
    if kind == "plain":
        return np.broadcast_to(np.array([200, 206, 212], np.uint8), (height, width, 3))
    if kind != "texture":
        raise ValueError(f"background must be 'plain', 'texture' or an image array, got {kind!r}")
    import cv2
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(seed)
    noise = np.zeros((height, width))
    for sigma, amp in ((24.0, 1.0), (6.0, 0.5), (1.5, 0.25)):
        # smooth noise drawn on a coarse grid (sigma / 3 pixels apart), then upsampled
        step = max(1, int(sigma // 3))
        hs, ws = -(-height // step) + 1, -(-width // step) + 1
        coarse = gaussian_filter(rng.standard_normal((hs, ws)), sigma / step, mode="wrap")
        layer = cv2.resize(coarse, (ws * step, hs * step), interpolation=cv2.INTER_CUBIC)
        layer = layer[:height, :width]
        noise += amp * layer / (layer.std() + 1e-12)
    noise /= 1.75
    # the ground line: where the world plane Y = 0 meets the image plane Z = 0
    ground = camera.project(np.array([0.0, 0.0, 0.0]))[1]
    rows = np.arange(height)[:, None] + 0.5
    sky = np.array([185.0, 200.0, 215.0])
    turf = np.array([120.0, 135.0, 85.0])
    base = np.where((rows >= ground)[..., None], turf, sky)  # (h, 1, 3)
    amp = np.where(rows >= ground, 22.0, 12.0)[..., None]
    img = base + amp * noise[..., None]
    img[np.abs(rows[:, 0] - ground) < 1.0] = (90.0, 85.0, 70.0)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


# --------------------------------------------------------------------------- API
def render_frames(
    skeleton: Skeleton,
    motion,
    camera: Camera,
    *,
    size=(640, 360),
    frames=None,
    background="plain",
    shading: bool = True,
    seed: int | None = None,
    colours=None,
):
    """Render the skeleton's bone volumes into RGB frames with depth and segment maps.

    Parameters
    ----------
    skeleton : Skeleton
        Segments without a volume are not drawn.
    motion : Motion or Pose
        The states to draw.
    camera : OrthographicCamera or PerspectiveCamera
    size : (int, int)
        ``(width, height)`` in pixels.
    frames : sequence of int, optional
        Frame indices of ``motion`` to render (default: all).
    background : {"plain", "texture"} or ndarray
        ``"plain"``: uniform light grey. ``"texture"``: smoothed noise sky above
        and turf below the ground line (the image of world ``Y = 0, Z = 0``),
        deterministic for ``seed``. An array: uint8 RGB ``(h, w, 3)`` or one per
        rendered frame ``(F, h, w, 3)``.
    shading : bool
        Lambert shading (one light from the upper left front, ambient 0.35);
        ``False`` draws flat segment colours (a clean silhouette).
    seed : int, optional
        Seed of the background texture.
    colours : array_like, shape (n_segments, 3), optional
        RGB base colour per segment in [0, 1] (default :func:`segment_colours`).

    Returns
    -------
    frames : ndarray, uint8, shape (F, h, w, 3)
        RGB images.
    depth : ndarray, float32, shape (F, h, w)
        World Z of the visible surface at each pixel centre (larger is nearer
        the camera), metres; NaN where the background shows.
    segment_id : ndarray, int16, shape (F, h, w)
        Index of the visible segment; -1 for the background.
    """
    motion = _state(skeleton, motion)
    kind, scale, cx, cy, dist = _camera_params(camera)
    width, height = _size(size)
    idx = _frame_indices(frames, motion.n_frames)
    n_out = idx.size
    if colours is None:
        colours = segment_colours(skeleton)
    colours = np.asarray(colours, dtype=float)
    if colours.shape != (skeleton.n_segments, 3):
        raise ValueError(f"colours must have shape ({skeleton.n_segments}, 3), got {colours.shape}")
    bg = _background(background, width, height, camera, n_out, seed)

    shapes, rx, ry, z0, z1 = _volume_arrays(skeleton)
    vols = np.flatnonzero(shapes >= 0)
    depth = np.empty((n_out, height, width), dtype=np.float32)
    depth.fill(np.nan)
    seg = np.empty((n_out, height, width), dtype=np.int16)
    seg.fill(-1)
    shade = np.zeros((n_out, height, width), dtype=np.float32)
    if n_out and vols.size:
        sub = Motion(motion.rotations[idx], motion.root_translation[idx], motion.fps)
        w = forward_kinematics(skeleton, sub)[:, vols]
        light = _LIGHT / np.linalg.norm(_LIGHT)
        volumes = (shapes[vols], rx[vols], ry[vols], z0[vols], z1[vols], vols.astype(np.int16))
        _render_kernel(np.ascontiguousarray(w[..., :3, :3]), np.ascontiguousarray(w[..., :3, 3]),
                       *volumes, kind, scale, cx, cy, dist, width, height, light, depth, seg,
                       shade)
    out = np.empty((n_out, height, width, 3), dtype=np.uint8)
    bg4 = np.ascontiguousarray(bg if bg.ndim == 4 else bg[None])
    _composite_kernel(seg, shade, colours, bg4, _AMBIENT, bool(shading), out)
    return out, depth, seg


def visibility(
    skeleton: Skeleton,
    motion,
    camera: Camera,
    points_seg_idx,
    local_points,
    depth_maps,
    *,
    tol: float = 0.005,
    frames=None,
) -> np.ndarray:
    """Ground-truth visibility of points fixed to segments, from rendered depth maps.

    A point is visible in a frame when it projects inside the image and, at the
    pixel that contains it, nothing lies more than ``tol`` nearer the camera than
    the point's own segment: the depth map (from :func:`render_frames`) is
    compared with the front surface of the point's own volume along that
    pixel's ray, or with the point itself where that ray misses its volume or
    the point lies in front of it. So points inside a volume (e.g. anchors on a
    segment's long axis) count as visible when their segment's surface is the
    one seen; a background pixel (NaN depth) leaves every point there visible.

    Parameters
    ----------
    skeleton : Skeleton
    motion : Motion or Pose
    camera : OrthographicCamera or PerspectiveCamera
        The camera the depth maps were rendered with.
    points_seg_idx : array_like of int, shape (n_points,)
        Segment index of each point.
    local_points : array_like, shape (n_points, 3)
        Points in their segment's local frame, metres.
    depth_maps : ndarray, shape (F, h, w)
        Depth output of :func:`render_frames` for the frames ``frames``.
    tol : float
        Depth tolerance, metres (>= 0).
    frames : sequence of int, optional
        Frames of ``motion`` the depth maps belong to (default: all).

    Returns
    -------
    ndarray of bool, shape (F, n_points)
    """
    motion = _state(skeleton, motion)
    kind, scale, cx, cy, dist = _camera_params(camera)
    idx = _frame_indices(frames, motion.n_frames)
    seg = np.atleast_1d(np.asarray(points_seg_idx))
    if seg.ndim != 1 or not np.issubdtype(seg.dtype, np.integer):
        raise ValueError(f"points_seg_idx must be a 1-D integer array, got {points_seg_idx!r}")
    if seg.size and (seg.min() < 0 or seg.max() >= skeleton.n_segments):
        raise ValueError(f"points_seg_idx must lie in 0..{skeleton.n_segments - 1}")
    loc = np.asarray(local_points, dtype=float)
    if loc.shape != (seg.size, 3):
        raise ValueError(f"local_points must have shape ({seg.size}, 3), got {loc.shape}")
    dm = np.asarray(depth_maps)
    if dm.ndim != 3 or dm.shape[0] != idx.size:
        raise ValueError(
            f"depth_maps must have shape ({idx.size}, h, w) for the frames asked, got {dm.shape}"
        )
    if not (np.isfinite(tol) and tol >= 0):
        raise ValueError(f"tol must be a non-negative number of metres, got {tol!r}")
    height, width = dm.shape[1:]
    sub = Motion(motion.rotations[idx], motion.root_translation[idx], motion.fps)
    w = forward_kinematics(skeleton, sub)
    pts = points_to_world(w, seg, loc)  # (F, n, 3)
    if kind == _PERSP and np.any(pts[..., 2] >= dist):
        raise ValueError("points must lie in front of the perspective camera")
    pix = camera.project(pts)
    ii = np.floor(pix[..., 0]).astype(np.int64)
    jj = np.floor(pix[..., 1]).astype(np.int64)
    inside = (ii >= 0) & (ii < width) & (jj >= 0) & (jj < height)
    shapes, rx, ry, z0, z1 = _volume_arrays(skeleton)
    vol_of_point = np.where(shapes[seg] >= 0, seg, -1).astype(np.int64)
    centre = np.stack([ii + 0.5, jj + 0.5], axis=-1).astype(float)
    own = np.empty(pts.shape[:2])
    _own_depth_kernel(
        np.ascontiguousarray(w[..., :3, :3]),
        np.ascontiguousarray(w[..., :3, 3]),
        shapes,
        rx,
        ry,
        z0,
        z1,
        vol_of_point,
        centre,
        np.ascontiguousarray(pts[..., 2]),
        kind,
        scale,
        cx,
        cy,
        dist,
        own,
    )
    f_idx = np.broadcast_to(np.arange(idx.size)[:, None], ii.shape)
    seen = np.full(ii.shape, np.nan)
    seen[inside] = dm[f_idx[inside], jj[inside], ii[inside]]
    vis = np.isnan(seen) | (own >= seen - tol)
    return vis & inside


def write_video(path, frames, fps: float = 30.0) -> str:
    """Write RGB frames to an MP4 file with OpenCV.

    Uses the ``mp4v`` (MPEG-4 part 2) codec, which OpenCV's bundled FFmpeg
    writes everywhere, and falls back to ``avc1`` (H.264).

    Parameters
    ----------
    path : str or os.PathLike
        Output file, usually ``*.mp4``.
    frames : ndarray, uint8, shape (F, h, w, 3)
        RGB frames (as from :func:`render_frames`).
    fps : float
        Frames per second (> 0).

    Returns
    -------
    str
        The fourcc that worked.
    """
    import os

    import cv2

    a = np.asarray(frames)
    if a.dtype != np.uint8 or a.ndim != 4 or a.shape[-1] != 3 or a.shape[0] < 1:
        raise ValueError(f"frames must be uint8 of shape (F, h, w, 3), got {a.dtype} {a.shape}")
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be a positive number, got {fps!r}")
    h, w = a.shape[1:3]
    path = os.fspath(path)
    for code in ("mp4v", "avc1"):
        writer = cv2.VideoWriter(path, cv2.VideoWriter_fourcc(*code), float(fps), (w, h))
        try:
            if not writer.isOpened():
                continue
            for img in a:
                writer.write(cv2.cvtColor(img, cv2.COLOR_RGB2BGR))
        finally:
            writer.release()
        if os.path.exists(path) and os.path.getsize(path) > 0:
            return code
    raise RuntimeError(f"OpenCV could not open a video writer for {path!r} (tried mp4v, avc1)")
