"""OpenSim TRC and MOT exports, re-read by plain text parsing."""

from __future__ import annotations

import numpy as np
import pytest

from fauna_nb.io.opensim import write_mot, write_trc
from fauna_nb.motion import motion_to_dataframe


@pytest.fixture
def table(two_segment_motion):
    """Two segments and one landmark, 25 frames at 50 fps, random angles."""
    sk, m, _ = two_segment_motion(("hip", "knee"), (0.5, 0.4), "toe", 25, 50, seed=4)
    return motion_to_dataframe(sk, m, positions="all")


def _lines(p):
    return p.read_text().split("\n")


def test_trc_header_and_values(tmp_path, table):
    table = table.copy()
    table.loc[3, ("knee", "position", "y")] = np.nan
    p = write_trc(tmp_path / "walk.trc", table, markers=["knee", "toe"], units="mm")
    lines = _lines(p)
    assert lines[0].split("\t") == ["PathFileType", "4", "(X/Y/Z)", "walk.trc"]
    assert lines[1].split("\t") == ["DataRate", "CameraRate", "NumFrames", "NumMarkers", "Units",
                                    "OrigDataRate", "OrigDataStartFrame", "OrigNumFrames"]
    v = lines[2].split("\t")
    assert float(v[0]) == 50 and float(v[1]) == 50 and v[2] == "25" and v[3] == "2"
    assert v[4] == "mm" and float(v[5]) == 50 and v[6] == "1" and v[7] == "25"
    assert lines[3].split("\t") == ["Frame#", "Time", "knee", "", "", "toe", "", ""]
    assert lines[4].split("\t") == ["", "", "X1", "Y1", "Z1", "X2", "Y2", "Z2"]
    assert lines[5] == ""
    data = [ln.split("\t") for ln in lines[6:] if ln]
    assert len(data) == 25 and all(len(r) == 2 + 6 for r in data)
    assert [int(r[0]) for r in data] == list(range(1, 26))
    np.testing.assert_allclose([float(r[1]) for r in data], np.arange(25) / 50, atol=1e-6)
    vals = np.array([[float(x) for x in r[2:]] for r in data])
    expect = np.column_stack([table[(m, "position", c)] for m in ("knee", "toe") for c in "xyz"])
    np.testing.assert_allclose(vals, expect * 1000, atol=1e-6, equal_nan=True)
    assert data[3][3] == "NaN"


def test_trc_from_array_in_metres(tmp_path):
    pts = np.arange(2 * 3 * 3, dtype=float).reshape(2, 3, 3) / 10
    p = write_trc(tmp_path / "a.trc", pts, ["m1", "m2", "m3"], fps=100, units="m", first_frame=5)
    lines = _lines(p)
    assert lines[2].split("\t")[4] == "m" and lines[2].split("\t")[6] == "5"
    row = lines[7].split("\t")
    assert row[0] == "6" and float(row[1]) == pytest.approx(0.01)
    np.testing.assert_allclose([float(x) for x in row[2:]], pts[1].ravel())
    with pytest.raises(ValueError, match="markers must name"):
        write_trc(tmp_path / "b.trc", pts, ["m1"], fps=100)
    with pytest.raises(ValueError, match=r"\.trc"):
        write_trc(tmp_path / "b.txt", pts, ["m1", "m2", "m3"], fps=100)
    with pytest.raises(ValueError, match="fps"):
        write_trc(tmp_path / "b.trc", pts, ["m1", "m2", "m3"])


def test_mot_header_and_values(tmp_path, table):
    p = write_mot(tmp_path / "angles.mot", table)
    lines = _lines(p)
    assert lines[0] == "angles"
    assert lines[1] == "version=1"
    header = dict(ln.split("=") for ln in lines[1:5])
    assert lines[5] == "endheader"
    cols = lines[6].split("\t")
    assert cols[0] == "time" and cols[1:4] == ["root_tx", "root_ty", "root_tz"]
    assert "knee_flexion" in cols and "hip_rotation" in cols
    assert header["nRows"] == "25" and header["nColumns"] == str(len(cols))
    assert header["inDegrees"] == "yes"
    data = np.array([[float(x) for x in ln.split("\t")] for ln in lines[7:] if ln])
    assert data.shape == (25, len(cols))
    np.testing.assert_allclose(data[:, 0], np.arange(25) / 50, atol=1e-6)
    k = cols.index("knee_flexion")
    np.testing.assert_allclose(data[:, k], table[("knee", "angle", "flexion")], atol=1e-6)
    np.testing.assert_allclose(data[:, 1], table[("root", "translation", "x")], atol=1e-6)


def test_mot_from_radians_table_and_array(tmp_path, table):
    sk_rad = table.copy()
    sk_rad.attrs = dict(table.attrs, units=dict(table.attrs["units"], angle="rad"))
    for c in [c for c in sk_rad.columns if c[1] == "angle"]:
        sk_rad[c] = np.deg2rad(sk_rad[c])
    p = write_mot(tmp_path / "r.mot", sk_rad, include_translation=False)
    lines = _lines(p)
    cols = lines[6].split("\t")
    assert "root_tx" not in cols
    data = np.array([[float(x) for x in ln.split("\t")] for ln in lines[7:] if ln])
    np.testing.assert_allclose(data[:, cols.index("knee_flexion")],
                               table[("knee", "angle", "flexion")], atol=1e-6)
    p = write_mot(tmp_path / "a.mot", np.ones((3, 2)), ["a_flex", "b_flex"], fps=10, name="trial")
    lines = _lines(p)
    assert lines[0] == "trial" and lines[3] == "nColumns=3"
    with pytest.raises(ValueError, match="whitespace"):
        write_mot(tmp_path / "c.mot", np.ones((3, 1)), ["a b"], fps=10)


# ---------------------------------------------------------------------------- reading back
def test_trc_and_mot_read_back(tmp_path, table):
    from fauna_nb.io.opensim import read_mot, read_trc

    p = write_trc(tmp_path / "walk.trc", table, markers=["knee", "toe"], units="mm")
    markers, xyz, time, fps = read_trc(p)
    assert markers == ["knee", "toe"] and fps == 50
    want = np.stack([table[[(m, "position", c) for c in "xyz"]].to_numpy() for m in markers], 1)
    np.testing.assert_allclose(xyz, want, atol=1e-6)
    np.testing.assert_allclose(time, np.arange(25) / 50, atol=1e-6)
    q = write_mot(tmp_path / "walk.mot", table)
    cols, t, vals, head = read_mot(q)
    assert head["inDegrees"] == "yes" and len(cols) == vals.shape[1] and len(t) == 25


@pytest.mark.parametrize(
    "edit, pattern",
    [
        (lambda t: t[: t.rfind("\t")], r"walk\.trc: the last line does not end"),
        (lambda t: t.replace("PathFileType", "Path"), r"walk\.trc line 1: expected"),
        (lambda t: t.replace("\tmm\t", "\tinch\t"), r"walk\.trc line 3: unknown Units"),
        (lambda t: "\n".join(t.split("\n")[:-3]) + "\n", r"NumFrames says 25 but 23"),
        (lambda t: t[: t.rfind("\t")] + "\tx\n", r"walk\.trc line 31: data row: non-numeric"),
        (lambda t: t.replace("Frame#", "Frame"), r"walk\.trc line 4: expected 'Frame#'"),
    ],
)
def test_malformed_trc(tmp_path, table, edit, pattern):
    from fauna_nb.io.opensim import OpenSimFormatError, read_trc

    p = write_trc(tmp_path / "walk.trc", table, markers=["knee", "toe"], units="mm")
    p.write_text(edit(p.read_text()))
    with pytest.raises(OpenSimFormatError, match=pattern):
        read_trc(p)


def test_malformed_mot_and_bytes(tmp_path, table):
    from fauna_nb.io.opensim import OpenSimFormatError, read_mot

    q = write_mot(tmp_path / "walk.mot", table)
    text = q.read_text()
    q.write_text(text.replace("endheader", "end"))
    with pytest.raises(OpenSimFormatError, match=r"walk\.mot: no 'endheader'"):
        read_mot(q)
    q.write_text(text.replace("nRows=25", "nRows=26"))
    with pytest.raises(OpenSimFormatError, match=r"nRows=26 but the file has 25"):
        read_mot(q)
    q.write_bytes(text.encode().replace(b"time", b"t\xffme", 1))
    with pytest.raises(OpenSimFormatError, match=r"walk\.mot: not UTF-8"):
        read_mot(q)
