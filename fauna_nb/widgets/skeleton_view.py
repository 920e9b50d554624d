"""The 3D skeleton view (pythreejs): bones, joints, bone volumes and the frame as an image plane.

pythreejs is unmaintained (three.js r97), so this module is the only one that
imports it and offers a narrow interface: build it with a project, call
:meth:`SkeletonView.update` (it also follows the project's change events).
The camera is placed through traits (position, up, quaternion, controls
target), never one-shot calls, and the camera and controls are created with
them (no later update), so a page that connects late (Voila) shows the same
first view. Bone volumes (ellipsoids) and joints (spheres scaled to the
model) are drawn by default: WebGL lines are one pixel wide. While the studio
plays, the view waits and catches up when playback stops.

The current frame is drawn as a textured rectangle on the world image plane
(Z = 0) where the project's camera maps it, so the model stands embedded in
its image as in the paper.
"""

from __future__ import annotations

import numpy as np
import pythreejs as p3

from ..view import Event as E
from ..view import shared_view

__all__ = ["SkeletonView", "look_at_quaternion"]

TEXTURE_WIDTH = 320  # pixels: the image plane's texture is downscaled to this width


class SkeletonView:
    """pythreejs view of a project's skeleton in the current frame.

    Parameters
    ----------
    project : fauna_nb.Project
    width, height : int
        Renderer size in pixels.
    show_volumes : bool
        Draw the bone volumes as ellipsoids.
    show_image : bool
        Draw the current frame on the image plane.
    """

    def __init__(
        self,
        project,
        *,
        width: int = 480,
        height: int = 360,
        show_volumes: bool = True,
        show_image: bool = True,
        session=None,
    ):
        self.project = project
        self.session = session
        self.view = session.view if session is not None else shared_view(project)
        self.show_volumes = show_volumes
        self.show_image = show_image
        n = project.skeleton.n_segments
        self._bone_attr = p3.BufferAttribute(
            array=np.zeros((2 * n, 3), np.float32), normalized=False
        )
        self._bones = p3.LineSegments(
            p3.BufferGeometry(attributes={"position": self._bone_attr}),
            p3.LineBasicMaterial(color="#00a0ff", linewidth=2),
        )
        self._joint_attr = p3.BufferAttribute(array=np.zeros((n, 3), np.float32), normalized=False)
        self._joints = p3.Points(
            p3.BufferGeometry(attributes={"position": self._joint_attr}),
            p3.PointsMaterial(color="#ff8000", size=self._joint_size()),
        )
        self._selected = p3.Mesh(
            p3.SphereBufferGeometry(radius=0.04, widthSegments=12, heightSegments=8),
            p3.MeshBasicMaterial(color="#ff2060"),
        )
        self._volumes: list[p3.Mesh] = []
        self._texture = None
        self._plane = None
        # the model and the image plane sit in a group shifted so that the model's centre
        # (at construction) is the scene's origin: pythreejs' OrbitControls start aimed at
        # the origin whatever their target trait says (Lab and Voila alike), so the first
        # view is right without relying on it
        self._centre = self._model_centre()
        self._root = p3.Group(
            children=[self._bones, self._joints, self._selected],
            position=[float(-c) for c in self._centre],
        )
        self.scene = p3.Scene(
            children=[
                self._root,
                p3.AmbientLight(intensity=0.6),
                p3.DirectionalLight(position=[3, 5, 8], intensity=0.6),
            ],
            background="#202428",
        )
        self.camera = p3.PerspectiveCamera(fov=35, aspect=width / height, near=0.05, far=200)
        eye, up, quaternion, target = self.home_view()
        self.camera.position, self.camera.up, self.camera.quaternion = eye, up, quaternion
        # rotateSpeed: a drag across the whole view height turns it ~ 180 degrees
        self.controls = p3.OrbitControls(
            controlling=self.camera, target=target, rotateSpeed=0.5, zoomSpeed=0.6
        )
        self.widget = p3.Renderer(
            camera=self.camera,
            scene=self.scene,
            controls=[self.controls],
            width=width,
            height=height,
            antialias=True,
        )
        self.widget.add_class("fauna-skeleton-view")
        self._build_image_plane()
        self._build_volumes()
        self.update()
        self._stale = False
        project.observe(self._on_project_change)

    # ------------------------------------------------------------------ building
    def _image_rect(self):
        """World centre and size of the image plane rectangle (metres)."""
        cam = self.project.camera
        w, h = self.project.video.width, self.project.video.height
        tl = cam.unproject([0.0, 0.0], 0.0)
        br = cam.unproject([float(w), float(h)], 0.0)
        centre = (tl + br) / 2
        return centre, abs(br[0] - tl[0]), abs(tl[1] - br[1])

    def _build_image_plane(self) -> None:
        if not self.show_image:
            return
        centre, w, h = self._image_rect()
        self._texture = p3.DataTexture(
            data=self._texture_data(), format="RGBFormat", type="UnsignedByteType"
        )
        self._plane = p3.Mesh(
            p3.PlaneBufferGeometry(width=w, height=h),
            # depthWrite off: the model stays visible where it lies behind the
            # image plane, as the paper does by clearing the z-buffer after it
            p3.MeshBasicMaterial(
                map=self._texture,
                side="DoubleSide",
                transparent=True,
                opacity=0.85,
                depthWrite=False,
            ),
            position=[float(centre[0]), float(centre[1]), -0.001],
        )
        self._root.add(self._plane)

    def _texture_data(self) -> np.ndarray:
        import cv2

        frame = self.project.display_image(self.view.frame, layer=self.view.layer)
        if frame.ndim == 2:
            frame = cv2.cvtColor(frame, cv2.COLOR_GRAY2RGB)
        h, w = frame.shape[:2]
        tw = min(TEXTURE_WIDTH, w)
        th = max(1, round(h * tw / w))
        small = cv2.resize(frame, (tw, th), interpolation=cv2.INTER_AREA)
        return np.ascontiguousarray(small[::-1])  # texture rows run bottom-up

    def _build_volumes(self) -> None:
        if not self.show_volumes or self._volumes:
            return
        # one unit sphere and one material shared by all segments; each mesh is
        # scaled to its bone volume by its matrix in update()
        sphere = p3.SphereBufferGeometry(radius=1.0, widthSegments=12, heightSegments=8)
        material = p3.MeshLambertMaterial(color="#d8c8b0", transparent=True, opacity=0.5)
        for seg in self.project.skeleton.segments:
            if seg.volume is None:
                self._volumes.append(None)
                continue
            mesh = p3.Mesh(sphere, material, matrixAutoUpdate=False)
            self._volumes.append(mesh)
            self._root.add(mesh)

    def set_show_volumes(self, show: bool) -> None:
        """Show or hide the bone volumes (built on first use)."""
        self.show_volumes = bool(show)
        self._build_volumes()
        for mesh in self._volumes:
            if mesh is not None:
                mesh.visible = self.show_volumes
        self.update()

    # ------------------------------------------------------------------ updating
    def _model_centre(self) -> np.ndarray:
        """Centre of the model's joints (world, metres) in the current frame."""
        pts = self.project.world_transforms(self.view.frame)[:, :3, 3]
        return (pts.min(axis=0) + pts.max(axis=0)) / 2

    def _joint_size(self) -> float:
        """Joint marker size in metres: 3 % of the model's longest side."""
        world = self.project.world_transforms(self.view.frame)
        ext = np.ptp(world[:, :3, 3], axis=0).max()
        return float(max(0.02, 0.03 * ext))

    def _on_project_change(self, what: set[str]) -> None:
        if self.session is not None and self.session.playing:
            self._stale = True  # catch_up() when playback stops
            return
        if E.SKELETON in what and self._volumes:
            for mesh in self._volumes:
                if mesh is not None:
                    self._root.remove(mesh)
            self._volumes = []
            self._build_volumes()
        if what & {E.FRAME, E.MOTION, E.SKELETON, E.SELECTION_JOINT, E.KEYFRAMES, E.CAMERA}:
            self.update()
        if self.show_image and what & {E.FRAME, E.LAYER, E.PIPELINE}:
            self._texture.data = self._texture_data()

    def catch_up(self) -> None:
        """Show the current frame after playback (the view waits while the studio plays)."""
        if self._stale:
            self._stale = False
            self.update()
            if self.show_image and self._texture is not None:
                self._texture.data = self._texture_data()

    def update(self) -> None:
        """Move bones, joints and volumes to the pose of the current frame."""
        sk = self.project.skeleton
        world = self.project.world_transforms(self.view.frame)
        start = world[:, :3, 3]
        end = start + world[:, :3, 2] * sk.lengths[:, None]
        bones = np.empty((2 * sk.n_segments, 3), np.float32)
        bones[0::2] = start
        bones[1::2] = end
        self._bone_attr.array = bones
        self._joint_attr.array = start.astype(np.float32)
        joint = self.view.joint
        if joint is not None and joint in sk:
            self._selected.position = [float(v) for v in start[sk.index(joint)]]
            self._selected.visible = True
        else:
            self._selected.visible = False
        for seg, w, mesh in zip(sk.segments, world, self._volumes, strict=False):
            if mesh is None:
                continue
            v = seg.volume
            half = max(0.5 * (v.end - v.start) * seg.length, 0.5 * min(v.radius_x, v.radius_y))
            local = np.diag([v.radius_x, v.radius_y, half, 1.0])
            local[2, 3] = 0.5 * (v.start + v.end) * seg.length
            m = w @ local
            mesh.matrix = tuple(float(x) for x in m.T.ravel())  # three.js: column-major

    def home_view(self):
        """The first view: eye, up, quaternion and target (all lists of floats).

        It looks at the model in the current frame from in front, a little from
        the side and above, the model filling about 80 % of the view's width.
        """
        world = self.project.world_transforms(self.view.frame)
        pts = world[:, :3, 3] - self._centre  # scene coordinates (see __init__)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre = (lo + hi) / 2
        size = max(hi[0] - lo[0], (hi[1] - lo[1]) * self.camera.aspect, 0.5)
        half_fov = np.radians(self.camera.fov) / 2
        distance = 0.5 * size / 0.8 / (np.tan(half_fov) * self.camera.aspect)
        eye = centre + np.array([0.25, 0.2, 1.0]) / np.linalg.norm([0.25, 0.2, 1.0]) * distance
        return (
            [float(v) for v in eye],
            [0.0, 1.0, 0.0],
            look_at_quaternion(eye, centre),
            [float(c) for c in centre],
        )

    def reset_camera(self) -> None:
        """Back to the first view (set through traits)."""
        eye, up, quaternion, target = self.home_view()
        self.camera.position = eye
        self.camera.up = up
        self.camera.quaternion = quaternion
        self.controls.target = target


def look_at_quaternion(eye, target, up=(0.0, 1.0, 0.0)) -> list[float]:
    """three.js quaternion ``[x, y, z, w]`` of a camera at ``eye`` looking at ``target``.

    A three.js camera looks along its local -z with local +y up, so its
    rotation has columns ``x = up x z``, ``y = z x x``, ``z = (eye - target) / |eye - target|``.
    """
    from ..model.rotations import quaternion_from_matrix

    z = np.asarray(eye, float) - np.asarray(target, float)
    n = np.linalg.norm(z)
    if n == 0:
        raise ValueError("eye and target must differ")
    z /= n
    x = np.cross(up, z)
    if np.linalg.norm(x) < 1e-9:  # looking straight down or up
        x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    w, qx, qy, qz = quaternion_from_matrix(np.stack([x, y, z], axis=1))
    return [float(qx), float(qy), float(qz), float(w)]
