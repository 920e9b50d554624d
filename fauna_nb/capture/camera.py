"""Cameras: maps from the world (metres) to image pixels.

World: right-handed, metres; X to the right, Y up, Z toward the camera. The
image plane is the world XY plane (``Z = 0``).

Pixels: ``(x, y)``, x to the right, y down, origin at the top-left corner of
the top-left pixel (the OpenCV and canvas convention), so the centre of pixel
``(0, 0)`` is at ``(0.5, 0.5)``.

* :class:`OrthographicCamera` (the paper's default):
  ``x = cx + s * X``, ``y = cy - s * Y``; depth is ``Z`` (larger is nearer).
* :class:`PerspectiveCamera`: a pinhole on the +Z axis at ``distance`` metres
  from the image plane, looking toward -Z::

      x = cx + f * X / (distance - Z),   y = cy - f * Y / (distance - Z)

  with ``f`` the focal length in pixels. Points on the image plane (Z = 0)
  map like an orthographic camera of scale ``f / distance``, so the two
  cameras agree there when ``s = f / distance``. Depth is ``Z`` as well.

Both are invertible on any plane ``Z = z``: :meth:`unproject` takes pixels and
a depth and gives world points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Camera", "OrthographicCamera", "PerspectiveCamera", "camera_from_dict"]

#: ``version`` of a camera's saved state (:meth:`Camera.to_state`).
STATE_VERSION = 1


def _points(points, what: str = "points") -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.shape[-1:] != (3,):
        raise ValueError(f"{what} must have shape (..., 3) in metres, got {p.shape}")
    return p


def _pixels(pixels) -> np.ndarray:
    p = np.asarray(pixels, dtype=float)
    if p.shape[-1:] != (2,):
        raise ValueError(f"pixels must have shape (..., 2), got {p.shape}")
    return p


class Camera:
    """Base class; subclasses define :meth:`project`, :meth:`unproject`, :meth:`jacobian`."""

    kind = "camera"

    def project(self, points) -> np.ndarray:  # pragma: no cover - abstract
        """World points ``(..., 3)`` -> pixels ``(..., 2)``."""
        raise NotImplementedError

    def unproject(self, pixels, depth=0.0) -> np.ndarray:  # pragma: no cover - abstract
        """Pixels ``(..., 2)`` and world depths ``Z`` -> world points ``(..., 3)``."""
        raise NotImplementedError

    def jacobian(self, points) -> np.ndarray:  # pragma: no cover - abstract
        """Derivative of pixels with respect to world points, ``(..., 2, 3)``."""
        raise NotImplementedError

    def depth(self, points) -> np.ndarray:
        """Depth of world points toward the camera ``(...,)``: world Z, larger is nearer."""
        return _points(points)[..., 2].copy()

    @property
    def view_direction(self) -> np.ndarray:
        """Unit vector from the scene toward the camera (world +Z)."""
        return np.array([0.0, 0.0, 1.0])

    def to_dict(self) -> dict:
        """``{"kind": ..., <parameters>}``: the JSON-safe part of :meth:`to_state`."""
        raise NotImplementedError  # pragma: no cover

    def to_state(self) -> tuple[dict, dict]:
        """The camera as a JSON-safe dict and (no) arrays: the save protocol.

        Returns
        -------
        meta : dict
            ``{"kind": "orthographic" | "perspective", "version": 1, <parameters>}``
            (pixels, pixels per metre, metres).
        arrays : dict
            Empty.
        """
        return {**self.to_dict(), "version": STATE_VERSION}, {}

    @classmethod
    def from_state(cls, meta, arrays=None) -> Camera:
        """Inverse of :meth:`to_state` (also reads :meth:`to_dict` output).

        The version is checked by whoever read the file. ``Camera.from_state``
        builds the recorded kind; a subclass's only its own kind.

        Raises
        ------
        ValueError
            Not a camera state, an unknown kind, a parameter missing or not a
            number, or (called on a subclass) a camera of another kind.
        """
        camera = camera_from_dict(meta)
        if not isinstance(camera, cls):
            raise ValueError(f"expected a camera of kind {cls.kind!r}, got {camera.kind!r}")
        return camera


@dataclass(frozen=True)
class OrthographicCamera(Camera):
    """Orthographic side camera: ``x = cx + s X``, ``y = cy - s Y``.

    Parameters
    ----------
    scale : float
        Pixels per metre (> 0).
    cx, cy : float
        Pixel position of the world origin.
    """

    scale: float = 100.0
    cx: float = 0.0
    cy: float = 0.0
    kind = "orthographic"

    def __post_init__(self):
        if not (np.isfinite(self.scale) and self.scale > 0):
            raise ValueError(
                f"camera scale must be a positive number of pixels per metre, got {self.scale!r}"
            )
        if not (np.isfinite(self.cx) and np.isfinite(self.cy)):
            raise ValueError(f"camera centre must be finite, got ({self.cx!r}, {self.cy!r})")

    def project(self, points) -> np.ndarray:
        p = _points(points)
        out = np.empty(p.shape[:-1] + (2,))
        out[..., 0] = self.cx + self.scale * p[..., 0]
        out[..., 1] = self.cy - self.scale * p[..., 1]
        return out

    def unproject(self, pixels, depth=0.0) -> np.ndarray:
        q = _pixels(pixels)
        out = np.empty(q.shape[:-1] + (3,))
        out[..., 0] = (q[..., 0] - self.cx) / self.scale
        out[..., 1] = (self.cy - q[..., 1]) / self.scale
        out[..., 2] = depth
        return out

    def jacobian(self, points) -> np.ndarray:
        p = _points(points)
        j = np.zeros(p.shape[:-1] + (2, 3))
        j[..., 0, 0] = self.scale
        j[..., 1, 1] = -self.scale
        return j

    def to_dict(self) -> dict:
        return {"kind": self.kind, "scale": self.scale, "cx": self.cx, "cy": self.cy}


@dataclass(frozen=True)
class PerspectiveCamera(Camera):
    """Pinhole camera on the +Z axis looking toward -Z.

    Parameters
    ----------
    focal : float
        Focal length in pixels (> 0).
    cx, cy : float
        Principal point in pixels (where the world Z axis meets the image).
    distance : float
        Distance of the pinhole from the image plane ``Z = 0``, metres (> 0).
    """

    focal: float = 1000.0
    cx: float = 0.0
    cy: float = 0.0
    distance: float = 10.0
    kind = "perspective"

    def __post_init__(self):
        for name in ("focal", "distance"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"camera {name} must be a positive number, got {v!r}")
        if not (np.isfinite(self.cx) and np.isfinite(self.cy)):
            raise ValueError(f"principal point must be finite, got ({self.cx!r}, {self.cy!r})")

    def _w(self, p: np.ndarray) -> np.ndarray:
        w = self.distance - p[..., 2]
        if np.any(w <= 0):
            raise ValueError(
                f"points must lie in front of the camera (Z < distance = {self.distance}); "
                f"got Z up to {np.max(p[..., 2]):.3f}"
            )
        return w

    def project(self, points) -> np.ndarray:
        p = _points(points)
        k = self.focal / self._w(p)
        out = np.empty(p.shape[:-1] + (2,))
        out[..., 0] = self.cx + k * p[..., 0]
        out[..., 1] = self.cy - k * p[..., 1]
        return out

    def unproject(self, pixels, depth=0.0) -> np.ndarray:
        q = _pixels(pixels)
        z = np.broadcast_to(np.asarray(depth, dtype=float), q.shape[:-1])
        w = self.distance - z
        out = np.empty(q.shape[:-1] + (3,))
        out[..., 0] = (q[..., 0] - self.cx) * w / self.focal
        out[..., 1] = (self.cy - q[..., 1]) * w / self.focal
        out[..., 2] = z
        return out

    def jacobian(self, points) -> np.ndarray:
        p = _points(points)
        w = self._w(p)
        k = self.focal / w
        j = np.zeros(p.shape[:-1] + (2, 3))
        j[..., 0, 0] = k
        j[..., 0, 2] = k * p[..., 0] / w
        j[..., 1, 1] = -k
        j[..., 1, 2] = -k * p[..., 1] / w
        return j

    @property
    def scale(self) -> float:
        """Pixels per metre on the image plane ``Z = 0``."""
        return self.focal / self.distance

    def to_dict(self) -> dict:
        return {
            "kind": self.kind,
            "focal": self.focal,
            "cx": self.cx,
            "cy": self.cy,
            "distance": self.distance,
        }


def camera_from_dict(d: dict) -> Camera:
    """Inverse of :meth:`Camera.to_dict` and of :meth:`Camera.to_state` (a ``version`` is skipped).

    Raises
    ------
    ValueError
        Not a dict, an unknown kind, or parameters missing, unknown or not numbers.
    """
    kinds = {"orthographic": OrthographicCamera, "perspective": PerspectiveCamera}
    if not isinstance(d, dict) or d.get("kind") not in kinds:
        raise ValueError(f"expected a camera dict with kind in {sorted(kinds)}, got {d!r}")
    try:
        params = {k: float(v) for k, v in d.items() if k not in ("kind", "version")}
        return kinds[d["kind"]](**params)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"bad {d['kind']} camera parameters {d!r}: {exc}") from None
