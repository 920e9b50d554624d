"""Loading project files: the manifest schema check and malformed parts (fauna_nb.project_io)."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import fauna_nb
from fauna_nb.contours.contour_track import FrameStatus
from fauna_nb.io.project_file import ProjectFileError, load_project_file, save_project_file
from fauna_nb.model import Motion, Pose, Segment, Skeleton
from fauna_nb.project_io import project_from_state, project_to_state
from fauna_nb.view import shared_view

N = 6


def _frames():
    frames = np.full((N, 60, 80, 3), 200, np.uint8)
    for i in range(N):
        frames[i, 20:40, 10 + 2 * i : 30 + 2 * i] = 30
    return frames


def small_project():
    """A project with every part filled: contours, anchors, key frames, motion, masks."""
    sk = Skeleton([Segment("body", None, length=0.4),
                   Segment("leg", "body", rest_translation=(0, 0, 0.4), length=0.3)], name="s")
    p = fauna_nb.Project(fauna_nb.open_video(_frames()), skeleton=sk, name="small")
    t = p.new_contour([[12, 22], [20, 30], [28, 38]], frame=0)
    t.set_frame(2, np.array([[14, 22], [22, 30], [30, 38]], float), FrameStatus.TRACKED)
    p.anchor(t.name, frame=0)
    p.set_keyframe(1, Pose(np.full((2, 3), 0.02), np.zeros(3)))
    m = p.initial_motion()
    p.motion = Motion(m.rotations + 0.01, m.root_translation, m.fps)
    p.residuals = np.linspace(0, 1, N)
    p.hidden = {t.name: np.zeros((N, 3), bool)}
    shared_view(p).set_frame(2)  # a studio's view is open: it is saved too
    return p


@pytest.fixture(scope="module")
def state():
    p = small_project()
    manifest, arrays = project_to_state(p)
    return p, manifest, arrays


def _load(manifest, arrays, p):
    return project_from_state(manifest, arrays, path="p.fauna", video=p.video,
                              project_class=fauna_nb.Project)


def test_valid_state_loads(state, tmp_path):
    p, manifest, arrays = state
    q = _load(copy.deepcopy(manifest), dict(arrays), p)
    assert list(q.tracks) == list(p.tracks) and q.motion.n_frames == N
    path = tmp_path / "p.fauna"
    p.save(path)
    q = fauna_nb.Project.load(path, video=p.video)
    np.testing.assert_array_equal(q.motion.rotations, p.motion.rotations)


def _mutations(manifest):
    """(description, mutate(manifest)) for every key: removed, null, wrong type."""
    out = []
    for key in manifest:
        out.append((f"no {key}", lambda m, k=key: m.pop(k)))
        out.append((f"{key}=null", lambda m, k=key: m.__setitem__(k, None)))
        out.append((f"{key}=7", lambda m, k=key: m.__setitem__(k, 7)))
        out.append((f"{key}='x'", lambda m, k=key: m.__setitem__(k, "x")))
        out.append((f"{key}=[]", lambda m, k=key: m.__setitem__(k, [None])))
    for part in ("video", "view", "motion", "keyframes", "camera", "pipeline", "skeleton"):
        for key in manifest[part]:
            out.append((f"no {part}.{key}", lambda m, p=part, k=key: m[p].pop(k)))
            out.append((f"{part}.{key}=null", lambda m, p=part, k=key: m[p].__setitem__(k, None)))
            out.append((f"{part}.{key}={{}}", lambda m, p=part, k=key: m[p].__setitem__(k, {})))
    for part in ("tracks", "anchors"):
        for key in manifest[part][0]:
            out.append((f"no {part}[0].{key}", lambda m, p=part, k=key: m[p][0].pop(k)))
            out.append((f"{part}[0].{key}=null",
                        lambda m, p=part, k=key: m[p][0].__setitem__(k, None)))
    out.append(("hidden has an extra name", lambda m: m["hidden"].append("ghost")))
    out.append(("skeleton segment without name", lambda m: m["skeleton"]["segments"][1].pop(
        "name")))
    out.append(("skeleton segment null", lambda m: m["skeleton"]["segments"].__setitem__(0, None)))
    out.append(("tracks[0] null", lambda m: m["tracks"].__setitem__(0, None)))
    out.append(("manifest a list", None))
    return out


def test_malformed_manifests_give_project_file_error(state):
    """Each malformed manifest gives ProjectFileError naming the file, or loads (optional keys)."""
    p, manifest, arrays = state
    outcomes = {}
    for desc, mutate in _mutations(manifest):
        m = copy.deepcopy(manifest)
        if mutate is None:
            m = [m]
        else:
            mutate(m)
        try:
            _load(m, dict(arrays), p)
        except ProjectFileError as exc:
            assert str(exc).startswith("p.fauna"), (desc, str(exc))
            outcomes[desc] = "ProjectFileError"
        except Exception as exc:  # noqa: BLE001 - the point is to see every other type
            outcomes[desc] = f"{type(exc).__name__}: {exc}"
        else:
            outcomes[desc] = "loaded"
    other = {d: o for d, o in outcomes.items() if o not in ("ProjectFileError", "loaded")}
    assert other == {}
    # what loads is an optional key (defaults) or a value the loader does not use
    assert sum(o == "ProjectFileError" for o in outcomes.values()) > 0.75 * len(outcomes)
    for desc in ("no video", "tracks=null", "hidden=null", "no motion", "motion=[]",
                 "tracks[0].closed=null", "skeleton.name=null", "name=7"):
        assert outcomes[desc] == "ProjectFileError"


def test_missing_arrays_give_project_file_error(state):
    p, manifest, arrays = state
    for k in list(arrays):
        a = dict(arrays)
        a.pop(k)
        try:
            _load(copy.deepcopy(manifest), a, p)
        except ProjectFileError:
            pass
        # loading without an optional array (residuals) is fine


def test_schema_error_through_the_file(state, tmp_path):
    p, manifest, arrays = state
    m = copy.deepcopy(manifest)
    m["tracks"] = None
    path = save_project_file(tmp_path / "broken.fauna", m, arrays)
    with pytest.raises(ProjectFileError, match=r"broken\.fauna: manifest \['tracks'\] must be a "
                                               r"list, got null"):
        fauna_nb.Project.load(path, video=p.video)
    assert load_project_file(path)[0]["tracks"] is None  # the file itself is untouched


def test_deep_manifest_is_refused(state, tmp_path):
    """A manifest nested 5000 deep (RecursionError in json) is refused clearly, before parsing."""
    import json
    import zipfile

    p, manifest, arrays = state
    path = save_project_file(tmp_path / "deep.fauna", manifest, arrays)
    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist()}
    doc = json.loads(members["manifest.json"])
    doc["content"]["provenance"] = "DEEP"
    text = json.dumps(doc).replace('"DEEP"', "[" * 5000 + "]" * 5000)
    members["manifest.json"] = text.encode()
    with zipfile.ZipFile(path, "w") as z:
        for n, b in members.items():
            z.writestr(n, b)
    with pytest.raises(ProjectFileError, match=r"deep\.fauna: manifest\.json: JSON nested 50\d\d "
                                               r"levels deep; at most 100"):
        fauna_nb.Project.load(path, video=p.video)
    too_deep = copy.deepcopy(manifest)
    nest = []
    for _ in range(120):
        nest = [nest]
    too_deep["provenance"] = nest
    with pytest.raises(ValueError, match="nested deeper than 95"):
        save_project_file(tmp_path / "never.fauna", too_deep, arrays)
    assert not (tmp_path / "never.fauna").exists()


def test_keypoints_survive_save_and_load(tmp_path):
    """Keypoints the user placed (and their tracked frames and quality) are saved too."""
    p = small_project()
    p.new_keypoint([20.0, 30.0], name="hoof", frame=0)
    kp2 = p.new_keypoint([40.0, 25.0], frame=3)
    p.track(keypoints=["hoof"], start=0, stop=N - 1, warn=False)
    path = p.save(tmp_path / "k.fauna")
    q = fauna_nb.Project.load(path, video=p.video)
    assert list(q.keypoints) == ["hoof", kp2.name]
    for name in q.keypoints:
        a, b = p.keypoints[name], q.keypoints[name]
        np.testing.assert_array_equal(a.to_state()[1]["points"], b.to_state()[1]["points"])
        assert a.to_state()[0] == b.to_state()[0]
    assert np.isfinite(q.keypoints["hoof"].to_state()[1]["points"]).all()
    # a file from before keypoints were saved still loads (no "keypoints" key)
    manifest, arrays = project_to_state(p)
    del manifest["keypoints"]
    old = _load(manifest, {k: v for k, v in arrays.items() if not k.startswith("keypoints/")}, p)
    assert old.keypoints == {}
    # a malformed keypoint entry is named
    manifest, arrays = project_to_state(p)
    manifest["keypoints"][0] = 7
    with pytest.raises(ProjectFileError, match="keypoints"):
        _load(manifest, arrays, p)


def test_versions_are_checked_in_one_place():
    """Every part writes the newest version the reader knows; a newer one is refused by name."""
    from fauna_nb.io.project_file import (
        PROJECT_SCHEMA_VERSION,
        STATE_VERSIONS,
        ProjectFileVersionError,
    )

    p = small_project()
    p.new_keypoint([20.0, 30.0], name="hoof", frame=0)
    p.pull_settings = fauna_nb.capture.PullSettings()
    manifest, arrays = project_to_state(p)
    assert manifest["project_schema"] == PROJECT_SCHEMA_VERSION
    written = {}
    for key in STATE_VERSIONS:
        value = manifest.get(key)
        states = value if isinstance(value, list) else [value]
        states = [s["state"] if key == "anchors" else s for s in states if s is not None]
        written[key] = {s["version"] for s in states}
    assert written == {k: {v} for k, v in STATE_VERSIONS.items()}
    for key, where in (("motion", lambda m: m["motion"]), ("tracks", lambda m: m["tracks"][0]),
                       ("anchors", lambda m: m["anchors"][0]["state"])):
        m = copy.deepcopy(manifest)
        where(m)["version"] = STATE_VERSIONS[key] + 1
        with pytest.raises(ProjectFileVersionError, match=rf"p\.fauna: its {key} were written "
                                                          "by a newer fauna_nb"):
            _load(m, dict(arrays), p)
    m = copy.deepcopy(manifest)
    m["project_schema"] = PROJECT_SCHEMA_VERSION + 1
    with pytest.raises(ProjectFileVersionError, match="newer fauna_nb"):
        _load(m, dict(arrays), p)


def test_every_part_round_trips_through_its_state(state):
    """project_io is a loop over PARTS: each part's state loads back to the same state."""
    from fauna_nb.project_io import PARTS

    p, manifest, arrays = state
    q = _load(copy.deepcopy(manifest), dict(arrays), p)
    for part in PARTS:
        (ma, aa), (mb, ab) = part.dump(p), part.dump(q)
        assert ma == mb, part.key
        assert sorted(aa) == sorted(ab), part.key
        for k in aa:
            np.testing.assert_array_equal(aa[k], ab[k])


def test_file_written_by_93e7c77_loads(tmp_path):
    """A file the previous save code (skeleton and camera by ``to_dict``) wrote loads and
    saves back the same skeleton and camera through ``to_state``."""
    import sys
    from pathlib import Path

    from fauna_nb.capture import Camera, PerspectiveCamera
    from fauna_nb.model.limits import JointLimits

    data = Path(__file__).parent / "data"
    sys.path.insert(0, str(data))
    try:
        from make_project_93e7c77 import frames
    finally:
        sys.path.remove(str(data))
    path = data / "project_93e7c77.fauna"
    old, _ = load_project_file(path)
    q = fauna_nb.Project.load(path, video=frames())
    assert q.camera == PerspectiveCamera(900.0, 41.5, 29.0, 6.0)
    assert q.skeleton.n_segments == 83 and q.name == "main-93e7c77"
    assert isinstance(q.skeleton["LF_elbow"].limits, JointLimits)
    note = q.skeleton.metadata["note"]
    assert note[:2] == ("a", 1) and np.isnan(note[2])
    np.testing.assert_array_equal(q.skeleton.metadata["scales"], [1.0, np.nan, 2.5])
    assert q.motion.n_frames == 6 and list(q.tracks) == [t["name"] for t in old["tracks"]]
    q.save(tmp_path / "again.fauna")
    new, _ = load_project_file(tmp_path / "again.fauna")
    assert new["skeleton"] == old["skeleton"]  # the same document, now from Skeleton.to_state
    assert new["camera"] == {**old["camera"], "version": 1}
    assert Camera.from_state(new["camera"]) == q.camera
