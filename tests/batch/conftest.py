"""Fixtures of the batch tests: a small synthetic cohort (one procedural trot, cut into clips).

The trot of the toy horse (:func:`fauna_nb.capture.synthetic.toy_horse`) is
built once per session (its inverse kinematics is the slow part) and cut into
clips of 80 frames at 50 fps starting 8 frames apart; each clip is a keypoint
file (the 37 joints and 4 toes through an orthographic side camera, 150 px/m) and a BVH
model posed as in its first frame. Pulling such a clip takes a fraction of a
second.
"""

from __future__ import annotations

import shutil

import pytest

N_CLIPS = 10


@pytest.fixture(scope="session")
def cohort_source(tmp_path_factory):
    """Folder with ``manifest.csv`` (10 trot clips) and ``clips/``; never written by tests."""
    from fauna_nb.batch import read_manifest, run_item
    from fauna_nb.batch.examples import synthetic_cohort

    root = tmp_path_factory.mktemp("cohort")
    manifest = synthetic_cohort(root, gaits=("trot",), clips=N_CLIPS, n_frames=80, fps=50.0,
                                shift=8, seed=3)
    # compile (or load) the numba kernels in this process once, so that the workers of the
    # cluster tests find them in the on-disk cache
    item = read_manifest(manifest)[0]
    run_item(item, tmp_path_factory.mktemp("warmup"), retries=0)
    return root


@pytest.fixture
def cohort(cohort_source, tmp_path):
    """A private copy of the cohort source (tests may edit its files)."""
    dst = tmp_path / "cohort"
    shutil.copytree(cohort_source, dst)
    return dst
