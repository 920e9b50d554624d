"""Warm a worker before it runs items: imports, numba caches, first-call costs.

A fresh worker process pays, on its first item, for importing fauna_nb,
pandas' Parquet engine and the rest, and for loading (or compiling) the numba
kernels of the pull from their on-disk caches: about a second or more, which
a plain loop in one process pays once for all items. :func:`warm_up` pays it
up front by processing a tiny item (a standing toy horse, a few frames) in a
temporary folder that is then removed; :class:`WarmUpPlugin` runs it once on
every worker of a cluster, also on workers that join later (``adapt``).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path

try:  # distributed is optional (the ``batch`` extra); without it there are no workers
    from distributed.diagnostics.plugin import WorkerPlugin as _PluginBase
except ImportError:  # pragma: no cover
    _PluginBase = object

__all__ = ["WarmUpPlugin", "warm_up"]

_N_FRAMES = 4


def _tiny_item(folder: Path):
    """A keypoint item of a toy horse walking a few millimetres: files in ``folder``."""
    import numpy as np

    from fauna_nb.capture import OrthographicCamera
    from fauna_nb.capture.synthetic import LIMBS, toy_horse
    from fauna_nb.io.bvh import write_bvh
    from fauna_nb.io.dlc import project_to_dlc, write_dlc
    from fauna_nb.model import Motion

    from .manifest import BatchItem

    sk = toy_horse()
    rest = Motion.rest(sk, _N_FRAMES)
    trans = rest.root_translation.copy()
    trans[:, 0] += np.linspace(0.0, 0.01, _N_FRAMES)
    motion = Motion(rest.rotations, trans, 50.0)
    cam = OrthographicCamera(150.0, 240.0, 160.0)
    model = write_bvh(folder / "model.bvh", sk, Motion(rest.rotations[:1], trans[:1], 50.0))
    joints = project_to_dlc(sk, motion, cam)
    toes = project_to_dlc(sk, motion, cam, points="landmarks",
                          names=[f"{limb}_toe" for limb in LIMBS])
    kp = write_dlc(folder / "keypoints.csv", np.concatenate([joints.points, toes.points], 1),
                   joints.bodyparts + toes.bodyparts)
    settings = {"camera": "ortho", "scale": cam.scale, "center_x": cam.cx, "center_y": cam.cy,
                "fps": 50.0, "map": {f"{limb}_toe": f"{limb}_coffin_end" for limb in LIMBS}}
    return BatchItem("warm-up", "keypoints", 0, {"keypoints": str(kp), "model": str(model)},
                     settings)


def warm_up() -> dict:
    """Import the item pipeline and run it once on a tiny item (outputs discarded).

    Returns
    -------
    dict
        ``seconds`` (wall time of the warm-up) and ``pid``.
    """
    from .pipeline import process_item

    t0 = time.perf_counter()
    folder = Path(tempfile.mkdtemp(prefix="fauna-nb-warm-up-"))
    try:
        item = _tiny_item(folder)
        out = folder / "out"
        out.mkdir()
        process_item(item, out)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return {"seconds": time.perf_counter() - t0, "pid": os.getpid()}


class WarmUpPlugin(_PluginBase):
    """A ``distributed`` worker plugin running :func:`warm_up` when a worker starts.

    Registered with ``client.register_plugin(WarmUpPlugin())``: once per
    worker (``idempotent``: registering it again does nothing), also on
    workers that join later. A failing warm-up is only logged: the items then
    pay the first-call costs themselves.
    """

    name = "fauna-nb-warm-up"
    idempotent = True

    def setup(self, worker=None):
        import logging

        try:
            self.result = warm_up()
        except Exception:  # noqa: BLE001 - an optimisation, never a reason to lose a worker
            logging.getLogger(__name__).exception("fauna-nb worker warm-up failed")
            self.result = None
