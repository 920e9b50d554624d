"""Manifest reading and validation: errors name the file, the row and the column."""

from __future__ import annotations

import pytest

from fauna_nb.batch import BatchItem, ManifestError, parse_shard, read_manifest, shard_items


def _write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


@pytest.fixture
def files(tmp_path):
    for name in ("a.csv", "a.bvh", "b.csv", "p.fauna", "v.mp4"):
        (tmp_path / name).write_text("x")
    return tmp_path


def test_reads_items_settings_and_meta(files):
    m = _write(files / "m.csv",
               "# a comment line\n"
               "keypoints,model,scale,center_x,center_y,method,frames,horse,gait\n"
               "a.csv,a.bvh,150,10,20,lsq,40,Bella,trot\n"
               "\n"
               "b.csv,a.bvh,150.5,0,0,,,Max,walk\n")
    items = read_manifest(m)
    assert [it.id for it in items] == ["a", "b"]
    a, b = items
    assert a.kind == "keypoints" and a.row == 3 and b.row == 5
    assert a.settings == {"scale": 150.0, "center_x": 10.0, "center_y": 20.0, "method": "lsq",
                          "frames": 40}
    assert b.settings == {"scale": 150.5, "center_x": 0.0, "center_y": 0.0}
    assert a.meta == {"horse": "Bella", "gait": "trot"}
    assert a.inputs["keypoints"] == str(files / "a.csv")
    assert a.settings_hash() != b.settings_hash()


def test_map_column(files):
    m = _write(files / "m.csv", "keypoints,model,scale,center_x,center_y,map\n"
                                "a.csv,a.bvh,1,0,0,LF_toe = LF_coffin_end; nose=skull;\n")
    assert read_manifest(m)[0].settings["map"] == {"LF_toe": "LF_coffin_end", "nose": "skull"}


def test_same_file_twice_gets_row_ids_and_id_column_wins(files):
    m = _write(files / "m.csv", "project,method,id\np.fauna,torque,\np.fauna,lsq,\n"
                                "p.fauna,lsq,custom-1\n")
    assert [it.id for it in read_manifest(m)] == ["p-r2", "p-r3", "custom-1"]


@pytest.mark.parametrize(
    "text, row, column, words",
    [
        ("keypoints,model,scale,center_x,center_y\na.csv,a.bvh,-3,0,0\n", 2, "scale",
         "positive number"),
        ("keypoints,model,scale,center_x,center_y,method\na.csv,a.bvh,1,0,0,fast\n", 2,
         "method", "'torque' or 'lsq'"),
        ("keypoints,model,scale,center_x,center_y\na.csv,a.bvh,1,0,0\nmissing.csv,a.bvh,1,0,0\n",
         3, "keypoints", "no such file"),
        ("keypoints,model,scale,center_x\na.csv,a.bvh,1,0\n", 2, "center_y", "expected a value"),
        ("keypoints,model,center_x,center_y\na.csv,,0,0\n", 2, "model", "expected a file"),
        ("project,scale\np.fauna,3\n", 2, "scale", "not a setting of project rows"),
        ("project,keypoints\np.fauna,a.csv\n", 2, "keypoints", "takes no"),
        ("project,frames\np.fauna,1\n", 2, "frames", "at least 2"),
        ("project,frames\np.fauna,two\n", 2, "frames", "positive integer"),
        ("project,id\np.fauna,../evil\n", 2, "id", "folder name"),
        ("project,id\np.fauna,x\np.fauna,x\n", 3, "id", "duplicate item id"),
        ("project,horse\n,Bella\n", 2, "project", "names no input"),
        ("keypoints,model,scale,center_x,center_y,map\na.csv,a.bvh,1,0,0,toe:LF_coffin\n", 2,
         "map", "PART=SEGMENT"),
        ("project,map\np.fauna,a=b\n", 2, "map", "not a setting of project rows"),
    ],
)
def test_errors_name_file_line_and_column(files, text, row, column, words):
    m = _write(files / "bad.csv", text)
    with pytest.raises(ManifestError) as info:
        read_manifest(m)
    msg = str(info.value)
    assert "bad.csv" in msg and f"line {row}" in msg and f"column {column!r}" in msg, msg
    assert words in msg, msg


def test_every_bad_row_is_reported(files):
    m = _write(files / "bad.csv", "project,method\np.fauna,x\np.fauna,torque\np.fauna,y\n")
    msg = str(pytest.raises(ManifestError, read_manifest, m).value)
    assert "line 2" in msg and "line 4" in msg and "line 3" not in msg


@pytest.mark.parametrize("text, words", [
    ("", "empty"),
    ("horse,gait\nBella,trot\n", "needs a 'project' column"),
    ("project,project\np.fauna,p.fauna\n", "duplicate column"),
    ("project\n", "no data rows"),
    ("project\np.fauna,extra\n", "2 cells"),
])
def test_header_and_shape_errors(files, text, words):
    m = _write(files / "bad.csv", text)
    msg = str(pytest.raises(ManifestError, read_manifest, m).value)
    assert "bad.csv" in msg and words in msg, msg


def test_missing_manifest(tmp_path):
    with pytest.raises(FileNotFoundError, match="no manifest"):
        read_manifest(tmp_path / "nope.csv")


def test_shards_split_round_robin_disjoint_and_complete():
    items = [BatchItem(f"i{k}", "project", k + 2, {}) for k in range(11)]
    shards = [shard_items(items, f"{i}/3") for i in range(3)]
    ids = [[it.id for it in s] for s in shards]
    assert ids[0] == ["i0", "i3", "i6", "i9"]
    assert sorted(sum(ids, [])) == sorted(it.id for it in items)
    assert len({x for s in ids for x in s}) == 11
    assert [len(s) for s in shards] == [4, 4, 3]


@pytest.mark.parametrize("bad", ["3/3", "1", "a/b", "-1/2", "0/0"])
def test_bad_shards(bad):
    with pytest.raises(ValueError, match="shard"):
        parse_shard(bad)


def test_slurm_shard(monkeypatch):
    monkeypatch.setenv("SLURM_ARRAY_TASK_ID", "5")
    monkeypatch.setenv("SLURM_ARRAY_TASK_MIN", "1")
    monkeypatch.setenv("SLURM_ARRAY_TASK_COUNT", "8")
    assert parse_shard("slurm") == (4, 8)
    monkeypatch.delenv("SLURM_ARRAY_TASK_ID")
    with pytest.raises(ValueError, match="SLURM_ARRAY_TASK_ID"):
        parse_shard("slurm")
