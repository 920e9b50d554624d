"""Write ``project_93e7c77.fauna``: a project saved by fauna_nb at commit 93e7c77.

Run with that commit's package on the path (``python make_project_93e7c77.py OUT``). The
file pins the format older releases wrote: tests/test_project_io.py loads it with the current
code. Frames: ``frames()`` below (6 synthetic 60 x 80 frames, passed as ``video=``).
"""

import sys

import numpy as np

import fauna_nb
from fauna_nb.capture import PerspectiveCamera
from fauna_nb.model import Pose
from fauna_nb.model.limits import default_horse_limits, with_limits
from fauna_nb.model.presets import horse


def frames():
    f = np.full((6, 60, 80, 3), 200, np.uint8)
    for i in range(6):
        f[i, 20:40, 10 + 2 * i : 30 + 2 * i] = 30
    return f


if __name__ == "__main__":
    sk = with_limits(horse(), default_horse_limits(), strict=False)
    sk = sk.replace_segments(sk.segments, metadata={**sk.metadata, "note": ("a", 1, float("nan")),
                                                    "scales": np.array([1.0, np.nan, 2.5])})
    p = fauna_nb.Project(fauna_nb.open_video(frames()), skeleton=sk,
                         camera=PerspectiveCamera(900.0, 41.5, 29.0, 6.0), name="main-93e7c77")
    t = p.new_contour([[12, 22], [20, 30], [28, 38]], frame=0)
    p.anchor(t.name, frame=0)
    p.set_keyframe(3, Pose(np.full((sk.n_segments, 3), 0.02), np.zeros(3)))
    p.motion = p.initial_motion()
    p.save(sys.argv[1], overwrite=True)
