"""The cohort table: strides of the finished items with their manifest columns."""

from __future__ import annotations

import pandas as pd

from fauna_nb.batch import gather_cohort, read_manifest, run_batch, write_cohort


def test_cohort_columns_types_and_missing(cohort, tmp_path):
    manifest = cohort / "manifest.csv"
    lines = manifest.read_text().splitlines()
    # add a text column, and a column whose name clashes with a stride column
    lines = [lines[0] + ",side,speed"] + [ln + ",left,fast" for ln in lines[1:]]
    manifest.write_text("\n".join(lines) + "\n")
    items = read_manifest(manifest)[:3]
    out = tmp_path / "out"
    run_batch(items[:2], out, dask=False, progress=False)
    table = gather_cohort(items, out)
    assert table.attrs["missing"] == [items[2].id]
    assert table.attrs["items"] == [items[0].id, items[1].id]
    assert list(table.columns[:2]) == ["item", "kind"]
    assert table["clip"].dtype.kind in "if" and table["side"].iloc[0] == "left"
    assert table["manifest_speed"].eq("fast").all() and table["speed"].dtype.kind == "f"
    n = {i: len(pd.read_parquet(out / "items" / i / "strides.parquet")) for i in
         table.attrs["items"]}
    assert table["item"].value_counts().to_dict() == n
    path = write_cohort(table, tmp_path / "c" / "cohort.parquet")
    back = pd.read_parquet(path)
    pd.testing.assert_frame_equal(back, table.reset_index(drop=True), check_dtype=False)
    assert [p.name for p in path.parent.iterdir()] == ["cohort.parquet"]
    # after an input changes, check_inputs leaves the item out
    kp = cohort / "clips" / f"{items[0].id}_keypoints.csv"
    kp.write_text(kp.read_text() + "\n")
    assert gather_cohort(items, out, check_inputs=True).attrs["missing"] == [items[0].id,
                                                                              items[2].id]
