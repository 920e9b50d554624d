"""CSV and Parquet round trips of the motion table."""

from __future__ import annotations

import csv
import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from fauna_nb.io.tables import read_table, write_table
from fauna_nb.motion import butterworth, motion_to_dataframe


@pytest.fixture
def table(two_segment_motion):
    """Two-segment skeleton, 30 random frames at 60 fps, a residual, flags, one NaN, filtered."""
    sk, m, rng = two_segment_motion(("a", "b"), (0.5, 0.3), "tip", 30, 60, seed=2)
    df = motion_to_dataframe(sk, m, residuals=rng.uniform(0, 2, 30),
                             flags={"key_frame": np.arange(30) % 7 == 0}, positions="all")
    df = butterworth(df, 10.0)
    df.iloc[4, 5] = np.nan
    return df


@pytest.mark.parametrize("ext", ["csv", "parquet"])
def test_round_trip(tmp_path, table, ext):
    p = write_table(table, tmp_path / f"m.{ext}")
    back = read_table(p)
    pd.testing.assert_frame_equal(back, table, check_exact=True)
    assert back.attrs == table.attrs
    assert back[("frame", "flag", "key_frame")].dtype == bool
    assert isinstance(back["time"], pd.Series)


def test_csv_has_three_header_rows(tmp_path, table):
    p = write_table(table, tmp_path / "m.csv")
    with open(p, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][0] == "segment" and rows[1][0] == "quantity" and rows[2][0] == "component"
    assert rows[3][0] == "frame"
    j = rows[0].index("b")
    assert rows[1][j] == "angle" and rows[2][j] == "flexion"
    assert float(rows[4 + 2][j]) == table[("b", "angle", "flexion")].iloc[2]
    side = json.loads((tmp_path / "m.csv.json").read_text())
    assert side["attrs"]["fps"] == 60 and side["attrs"]["provenance"][-1]["step"] == "butterworth"


def test_parquet_flat_names_and_metadata(tmp_path, table):
    p = write_table(table, tmp_path / "m.parquet")
    t = pq.read_table(p)
    assert "b|angle|flexion" in t.column_names and t.column_names[0] == "frame"
    meta = json.loads(t.schema.metadata[b"fauna_nb"])
    assert meta["attrs"]["fps"] == 60


def test_validation(tmp_path, table):
    with pytest.raises(ValueError, match="csv or .parquet"):
        write_table(table, tmp_path / "m.xlsx")
    bad = table.copy()
    bad.attrs = {"x": object()}
    with pytest.raises(TypeError, match="JSON"):
        write_table(bad, tmp_path / "m.csv")
    with pytest.raises(FileNotFoundError):
        read_table(tmp_path / "none.csv")


def test_malformed_tables_give_table_format_error(tmp_path):
    from fauna_nb.io.tables import TableFormatError

    df = pd.DataFrame({"a": [1.0, 2.0]})
    p = write_table(df, tmp_path / "t.csv")
    side = next(q for q in tmp_path.iterdir() if q.name != "t.csv")
    side.write_text("[" * 500 + "]" * 500)
    with pytest.raises(TableFormatError, match=r"nested 500 levels deep"):
        read_table(p)
    side.write_text('{"nlevels": 9}')
    with pytest.raises(TableFormatError, match=r"t\.csv: not a readable motion table"):
        read_table(p)
    q = tmp_path / "junk.parquet"
    q.write_bytes(b"PAR1 not really")
    with pytest.raises(TableFormatError, match=r"junk\.parquet: not a readable motion table"):
        read_table(q)
