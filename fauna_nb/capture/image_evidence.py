"""Image evidence: how well the model's bone volumes cover the animal in the image.

Contour and keypoint anchors say where the model *should* be; the image says
where the animal *is*. Two measures of the second, for a dark animal on a
light background (Muybridge's plates, many side-view gait videos):

* :func:`image_silhouette` thresholds a frame (Otsu) into the animal's mask,
  and :func:`model_silhouette` renders the model's bone volumes
  (:func:`fauna_nb.capture.render.render_frames`) into the model's mask;
  :func:`silhouette_scores` compares them: intersection over union, the
  fraction of the model outside the animal, and the chamfer distance (pixels)
  from the model's outline to the animal's. :func:`image_residual` does it
  per frame of a motion: the residual against the image that a pull or a fit
  can report.
* :class:`OutsideTerm` is the differentiable version used inside a fit: the
  distance (pixels) from the animal of sample points on every limb, neck and
  head bone axis, read from the distance transform of the background, so a
  bone that leaves the silhouette is pulled back in (``fit_keyframe(...,
  image=frame)``).

Pixels follow the house convention (``(x, y)``, pixel ``(i, j)``'s centre at
``(i + 0.5, j + 0.5)``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.kinematics import forward_kinematics
from ..model.skeleton import Skeleton
from .camera import Camera

__all__ = ["OutsideTerm", "image_residual", "image_silhouette", "model_silhouette",
           "silhouette_scores"]

_AXIAL_GROUPS = ("cervical", "head")
_FRACTIONS = (0.2, 0.5, 0.8)


def image_silhouette(image, *, ground_y: int | None = None, blur: int = 3,
                     dark: bool = True) -> np.ndarray:
    """The animal's mask ``(h, w)`` bool by Otsu's threshold.

    The same as :func:`fauna_nb.image.silhouette.otsu_silhouette` (its
    parameters and errors), kept here beside :func:`model_silhouette`.
    """
    from ..image.silhouette import otsu_silhouette

    return otsu_silhouette(image, blur=blur, dark=dark, ground_y=ground_y)


def model_silhouette(skeleton: Skeleton, pose, camera: Camera, size) -> np.ndarray:
    """The pixels covered by the model's bone volumes.

    Parameters
    ----------
    skeleton : Skeleton
    pose : Pose
    camera : Camera
    size : (int, int)
        ``(width, height)``.

    Returns
    -------
    ndarray of bool, shape (height, width)
    """
    from .render import render_frames

    _, _, seg = render_frames(skeleton, pose, camera, size=tuple(int(v) for v in size),
                              shading=False)
    return seg[0] >= 0


def _outline(mask: np.ndarray) -> np.ndarray:
    import cv2

    m = mask.astype(np.uint8)
    er = cv2.erode(m, np.ones((3, 3), np.uint8))
    return (m > 0) & (er == 0)


def silhouette_scores(model_mask, image_mask) -> dict:
    """Compare the model's silhouette with the animal's.

    Parameters
    ----------
    model_mask, image_mask : ndarray of bool, shape (h, w)

    Returns
    -------
    dict
        ``iou`` (intersection over union), ``outside`` (fraction of the model's
        pixels outside the animal), ``chamfer_px`` (mean distance from the
        model's outline pixels to the animal's outline, pixels; NaN when either
        is empty).

    Raises
    ------
    ValueError
        Masks of different shapes.
    """
    import cv2

    a = np.asarray(model_mask, dtype=bool)
    b = np.asarray(image_mask, dtype=bool)
    if a.shape != b.shape or a.ndim != 2:
        raise ValueError(f"masks must be 2D and of one shape, got {a.shape} and {b.shape}")
    union = np.logical_or(a, b).sum()
    iou = float(np.logical_and(a, b).sum() / union) if union else float("nan")
    outside = float(np.logical_and(a, ~b).sum() / a.sum()) if a.any() else float("nan")
    oa, ob = _outline(a), _outline(b)
    if not oa.any() or not ob.any():
        chamfer = float("nan")
    else:
        dt = cv2.distanceTransform((~ob).astype(np.uint8), cv2.DIST_L2, 3)
        chamfer = float(dt[oa].mean())
    return {"iou": iou, "outside": outside, "chamfer_px": chamfer}


def image_residual(skeleton: Skeleton, motion, camera, images, *, frames=None,
                   ground_y: int | None = None) -> dict:
    """Per-frame agreement of the model with the image (silhouettes).

    Parameters
    ----------
    skeleton : Skeleton
    motion : Motion
    camera : Camera or sequence of Camera (one per measured frame)
    images : sequence of ndarray
        Frames indexed like the motion (``images[f]`` for frame ``f``).
    frames : sequence of int, optional
        Frames to measure (default all of the motion's).
    ground_y : int, optional
        Passed to :func:`image_silhouette`.

    Returns
    -------
    dict
        ``frames`` (int array) and per frame arrays ``iou``, ``outside`` and
        ``chamfer_px``.
    """
    from ..model.motion import Pose

    n = motion.n_frames
    fr = np.arange(n) if frames is None else np.asarray(frames, dtype=np.intp)
    cams = [camera] * len(fr) if isinstance(camera, Camera) else list(camera)
    if len(cams) != len(fr):
        raise ValueError(f"camera: one per frame ({len(fr)}), got {len(cams)}")
    out = {"frames": fr, "iou": [], "outside": [], "chamfer_px": []}
    for f, cam in zip(fr, cams, strict=True):
        img = np.asarray(images[int(f)])
        h, w = img.shape[:2]
        pose = Pose(motion.rotations[f], motion.root_translation[f])
        s = silhouette_scores(model_silhouette(skeleton, pose, cam, (w, h)),
                              image_silhouette(img, ground_y=ground_y))
        for k in ("iou", "outside", "chamfer_px"):
            out[k].append(s[k])
    for k in ("iou", "outside", "chamfer_px"):
        out[k] = np.asarray(out[k], dtype=float)
    return out


@dataclass(frozen=True)
class OutsideTerm:
    """Residuals (pixels) of bone-axis sample points that lie outside the animal.

    Build with :meth:`from_image`; call :meth:`residuals` with a state and a
    camera. Sample points sit at 20, 50 and 80 % of the axis of every limb,
    neck and head segment (the limbs' bone axes lie inside the animal in any
    pose); each residual is the distance-transform value of the background at
    the point's projection (0 inside the silhouette), read bilinearly.
    """

    distance: np.ndarray  # (h, w) float32, px outside the silhouette
    segments: np.ndarray  # (m,) int
    along: np.ndarray  # (m,) metres along the segment's z axis

    @classmethod
    def from_image(cls, skeleton: Skeleton, image, *, ground_y: int | None = None,
                   mask=None) -> OutsideTerm:
        """Distance map of the image's background and the sample points of the skeleton."""
        import cv2

        m = image_silhouette(image, ground_y=ground_y) if mask is None else np.asarray(mask,
                                                                                       bool)
        dist = cv2.distanceTransform((~m).astype(np.uint8), cv2.DIST_L2, 5).astype(np.float32)
        segs, along = [], []
        for i, s in enumerate(skeleton.segments):
            limb = s.group[:1] in ("L", "R") and s.group[1:2] in ("F", "H")
            if (limb or s.group in _AXIAL_GROUPS) and s.length > 0.03:
                for fr in _FRACTIONS:
                    segs.append(i)
                    along.append(fr * float(s.length))
        return cls(dist, np.asarray(segs, dtype=np.intp), np.asarray(along, dtype=float))

    def residuals(self, skeleton: Skeleton, state, camera: Camera) -> np.ndarray:
        """Pixels outside the silhouette per sample point, shape ``(m,)``."""
        from scipy.ndimage import map_coordinates

        w = forward_kinematics(skeleton, state)
        pts = w[self.segments, :3, 3] + w[self.segments, :3, 2] * self.along[:, None]
        px = camera.project(pts)
        # pixel (i, j) has its centre at (i + 0.5, j + 0.5)
        coords = np.stack([px[:, 1] - 0.5, px[:, 0] - 0.5])
        return map_coordinates(self.distance, coords, order=1, mode="nearest")
