"""Shared fixtures of the file-format tests."""

from __future__ import annotations

import numpy as np
import pytest

from fauna_nb.model import Motion, Segment, Skeleton


@pytest.fixture
def two_segment_motion():
    """Factory of a two-segment chain with a landmark at the end, and a random motion.

    ``make(names, lengths, landmark, n_frames, fps, seed)`` returns ``(skeleton, motion,
    rng)``: the child sits at the end of the root (``(0, 0, length)``), the landmark at the
    child's end; angles are N(0, 0.3) rad, root positions N(0, 1) m, drawn from
    ``default_rng(seed)`` (returned for further draws).
    """

    def make(names, lengths, landmark, n_frames, fps, seed):
        root, child = names
        sk = Skeleton([Segment(root, None, length=lengths[0]),
                       Segment(child, root, rest_translation=(0, 0, lengths[0]),
                               length=lengths[1])],
                      metadata={"landmarks": {landmark: [child, [0, 0, lengths[1]]]}})
        rng = np.random.default_rng(seed)
        m = Motion(rng.normal(0, 0.3, (n_frames, 2, 3)), rng.normal(0, 1, (n_frames, 3)), fps)
        return sk, m, rng

    return make
