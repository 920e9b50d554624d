"""Draw the model over the footage: frame, contours, keypoints and projected skeleton.

:func:`draw_overlay` draws one frame on a matplotlib axes; :func:`contact_sheet`
lays out several frames on one figure (and can write it as a PNG). They are
core functions (matplotlib only, no widgets); :meth:`fauna_nb.Project.overlay`
and the demo call them.

The skeleton is drawn as a stick figure: one line per segment from its joint
to its distal end (the joint of its chain child, or ``length`` along its long
axis for an end segment). Limbs of the right side (the side facing the camera,
``docs/conventions.md``) are drawn solid and bright, those of the left side
dashed, so a swapped pair of legs is seen at a glance. Landmark targets
(``truth``) are drawn as crosses with a thin line to the model's projected
point of the same name, so every residual is visible.

Pixels follow the house convention ``(x, y)``, y down; matplotlib's
``imshow`` puts pixel ``(i, j)``'s centre at ``(i, j)``, so images are drawn
with ``extent`` shifted by half a pixel to keep the house convention.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..model.kinematics import forward_kinematics
from ..model.skeleton import Skeleton
from .camera import Camera

__all__ = ["contact_sheet", "draw_overlay", "skeleton_lines"]

_SIDE_COLOURS = {"R": "#00e5ff", "L": "#ff9f1c"}
_AXIAL_COLOUR = "#7CFC00"


def _side(name: str, group: str) -> str | None:
    for key in (group, name):
        if key[:1] in ("L", "R") and (key[1:2] in ("F", "H", "_") or key[1:].startswith(
                ("eft", "ight"))):
            return key[0]
    return None


def skeleton_lines(skeleton: Skeleton, pose, camera: Camera, *, groups_skip=("soft",)):
    """Projected stick-figure lines of a posed skeleton.

    Parameters
    ----------
    skeleton : Skeleton
    pose : Pose or (rotations, translation)
    camera : Camera
    groups_skip : sequence of str
        Anatomical groups not drawn (default: the soft-tissue segments).

    Returns
    -------
    lines : ndarray, shape (n, 2, 2)
        Start and end pixel of every drawn segment.
    sides : list of str or None
        ``"L"``, ``"R"`` or ``None`` (axial) per line.
    names : list of str
        Segment names.
    """
    world = forward_kinematics(skeleton, pose)
    lines, sides, names = [], [], []
    for i, s in enumerate(skeleton.segments):
        if s.group in groups_skip:
            continue
        a = world[i, :3, 3]
        b = a + world[i, :3, 2] * float(s.length)
        p = camera.project(np.stack([a, b]))
        lines.append(p)
        sides.append(_side(s.name, s.group))
        names.append(s.name)
    return np.asarray(lines, dtype=float).reshape(-1, 2, 2), sides, names


def _model_points(skeleton: Skeleton, pose, camera: Camera, names) -> dict:
    from .fit import _world_points, resolve_targets

    known = {}
    lms = dict(skeleton.metadata.get("landmarks", {}) or {})
    for n in names:
        if n in lms or n in skeleton:
            known[n] = (0.0, 0.0)
    if not known:
        return {}
    tg = resolve_targets(skeleton, known)
    proj = camera.project(_world_points(skeleton, pose, tg))
    return {t.name: proj[k] for k, t in enumerate(tg)}


def draw_overlay(
    ax,
    image=None,
    *,
    skeleton: Skeleton | None = None,
    pose=None,
    camera: Camera | None = None,
    contours: Mapping | None = None,
    keypoints: Mapping | None = None,
    truth: Mapping | None = None,
    title: str | None = None,
    labels: bool = False,
    linewidth: float = 1.6,
):
    """Draw a frame with the model and the tracked data on a matplotlib axes.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
    image : ndarray, shape (h, w) or (h, w, 3), optional
        The frame (uint8 or float in [0, 1]).
    skeleton, pose, camera : optional
        Draw the projected skeleton (all three needed).
    contours : mapping name -> ndarray (n, 2), optional
        Contour polylines in pixels (NaN rows are skipped).
    keypoints : mapping name -> (x, y), optional
        Points to mark (e.g. detected keypoints), drawn as dots.
    truth : mapping name -> (x, y), optional
        Landmark targets (annotations): crosses, joined by a red line to the
        model's projected point of that name when the model is drawn.
    title : str, optional
    labels : bool
        Write the names of ``truth`` points.
    linewidth : float

    Returns
    -------
    dict
        ``residuals``: name -> pixel distance for the ``truth`` points the
        model has (empty when no model is drawn).
    """
    out = {"residuals": {}}
    if image is not None:
        img = np.asarray(image)
        h, w = img.shape[:2]
        ax.imshow(img, cmap="gray" if img.ndim == 2 else None, extent=(0, w, h, 0),
                  interpolation="bilinear")
        ax.set_xlim(0, w)
        ax.set_ylim(h, 0)
    for pts in (contours or {}).values():
        p = np.asarray(pts, dtype=float).reshape(-1, 2)
        ok = np.all(np.isfinite(p), axis=1)
        if ok.sum() >= 2:
            ax.plot(p[ok, 0], p[ok, 1], "-", color="#ff2fd0", lw=1.0, alpha=0.9)
            ax.plot(p[ok, 0], p[ok, 1], ".", color="#ff2fd0", ms=2.5)
    have_model = skeleton is not None and pose is not None and camera is not None
    if have_model:
        lines, sides, _ = skeleton_lines(skeleton, pose, camera)
        for seg, side in zip(lines, sides, strict=True):
            colour = _SIDE_COLOURS.get(side, _AXIAL_COLOUR)
            ax.plot(seg[:, 0], seg[:, 1], "--" if side == "L" else "-", color=colour,
                    lw=linewidth, alpha=0.95, solid_capstyle="round")
    for _name, xy in (keypoints or {}).items():
        xy = np.asarray(xy, dtype=float)
        if np.all(np.isfinite(xy)):
            ax.plot(xy[0], xy[1], "o", color="yellow", ms=3, mec="k", mew=0.4)
    if truth:
        model = _model_points(skeleton, pose, camera, list(truth)) if have_model else {}
        for name, xy in truth.items():
            xy = np.asarray(xy, dtype=float)
            if not np.all(np.isfinite(xy)):
                continue
            ax.plot(xy[0], xy[1], "+", color="red", ms=7, mew=1.2)
            if name in model:
                m = model[name]
                ax.plot([xy[0], m[0]], [xy[1], m[1]], "-", color="red", lw=0.9)
                out["residuals"][name] = float(np.hypot(*(m - xy)))
            if labels:
                ax.text(xy[0] + 3, xy[1] - 3, name, color="red", fontsize=5)
    if title:
        ax.set_title(title, fontsize=8)
    ax.set_xticks([])
    ax.set_yticks([])
    return out


def contact_sheet(
    images: Sequence,
    *,
    skeleton: Skeleton | Sequence[Skeleton] | None = None,
    poses: Sequence | None = None,
    camera: Camera | Sequence[Camera] | None = None,
    contours: Sequence[Mapping] | None = None,
    keypoints: Sequence[Mapping] | None = None,
    truth: Sequence[Mapping] | None = None,
    titles: Sequence[str] | None = None,
    ncols: int = 4,
    panel_width: float = 3.2,
    path=None,
    dpi: int = 110,
    suptitle: str | None = None,
):
    """Several frames with their overlays on one figure.

    Parameters
    ----------
    images : sequence of ndarray
        One image per panel.
    skeleton : Skeleton or sequence of Skeleton, optional
        One skeleton for all panels or one per panel (e.g. each fit's own, with
        its skin slides).
    poses : sequence of Pose, optional
        One per panel (``None`` entries draw no model).
    camera : Camera or sequence of Camera, optional
        One camera for all panels or one per panel.
    contours, keypoints, truth : sequence of mapping, optional
        Per panel, as in :func:`draw_overlay`.
    titles : sequence of str, optional
    ncols : int
        Panels per row (>= 1).
    panel_width : float
        Inches per panel.
    path : str or os.PathLike, optional
        Write the figure there (PNG by suffix) and close it.
    dpi : int
    suptitle : str, optional

    Returns
    -------
    matplotlib.figure.Figure or pathlib.Path
        The figure, or the written path when ``path`` is given.

    Raises
    ------
    ValueError
        No images, ``ncols < 1``, or per-panel sequences of the wrong length.
    """
    import matplotlib

    if path is not None:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    n = len(images)
    if n == 0:
        raise ValueError("contact_sheet needs at least one image")
    if isinstance(ncols, bool) or not isinstance(ncols, (int, np.integer)) or ncols < 1:
        raise ValueError(f"ncols must be an integer >= 1, got {ncols!r}")

    def per(seq, what):
        if seq is None:
            return [None] * n
        if len(seq) != n:
            raise ValueError(f"{what} must have one entry per image ({n}), got {len(seq)}")
        return list(seq)

    cams = [camera] * n if camera is None or isinstance(camera, Camera) else per(camera,
                                                                                  "camera")
    sks = ([skeleton] * n if skeleton is None or isinstance(skeleton, Skeleton)
           else per(skeleton, "skeleton"))
    poses, contours, keypoints, truth, titles = (
        per(poses, "poses"), per(contours, "contours"), per(keypoints, "keypoints"),
        per(truth, "truth"), per(titles, "titles"))
    ncols = min(int(ncols), n)
    nrows = (n + ncols - 1) // ncols
    h, w = np.asarray(images[0]).shape[:2]
    fig, axes = plt.subplots(nrows, ncols, figsize=(panel_width * ncols,
                                                     (panel_width * h / w + 0.25) * nrows
                                                     + (0.3 if suptitle else 0.0)),
                             squeeze=False)
    for k, ax in enumerate(axes.ravel()):
        if k >= n:
            ax.axis("off")
            continue
        draw_overlay(ax, images[k], skeleton=sks[k] if poses[k] is not None else None,
                     pose=poses[k], camera=cams[k], contours=contours[k],
                     keypoints=keypoints[k], truth=truth[k], title=titles[k])
    if suptitle:
        fig.suptitle(suptitle, fontsize=10)
    height = fig.get_size_inches()[1]
    top = 1.0 - (0.55 if suptitle else 0.25) / height  # room for the titles, in inches
    fig.subplots_adjust(left=0.005, right=0.995, bottom=0.005, top=top, wspace=0.02,
                        hspace=0.25 / (height / nrows))
    if path is None:
        return fig
    from pathlib import Path

    p = Path(path)
    fig.savefig(p, dpi=dpi)
    plt.close(fig)
    return p
