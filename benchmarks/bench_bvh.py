"""Reading the bundled CMU walk BVH (38 joints, 2,752 frames).

Baseline in the same run: ``numpy.loadtxt`` of the file's MOTION block alone (the
numbers only: no header, no rotation conversion), the floor any BVH reader pays.
Target on a 2-core machine: :func:`fauna_nb.io.read_bvh` under 1 s (the check that
used to sit in ``tests/io/test_bvh.py``; timings do not belong in unit tests).

Run: ``python benchmarks/bench_bvh.py``
"""

from __future__ import annotations

import io

import numpy as np
from _common import print_table, single_threaded_blas, time_call

from fauna_nb.data import cmu_walk_path
from fauna_nb.io import read_bvh


def main() -> None:
    path = cmu_walk_path()
    text = path.read_text()
    block = text.split("Frame Time:", 1)[1].split("\n", 1)[1]
    with single_threaded_blas():
        t_read = time_call(lambda: read_bvh(path), repeat=5, number=1)
        t_floor = time_call(lambda: np.loadtxt(io.StringIO(block)), repeat=5, number=1)
    ratio = t_read / t_floor
    met = t_read < 1.0
    print_table(
        "read_bvh on the CMU walk (38 joints, 2,752 frames), median of 5",
        ["method", "ms", "x floor"],
        [["numpy.loadtxt of the MOTION block (baseline)", f"{1e3 * t_floor:.1f}", "1.00"],
         ["fauna_nb.io.read_bvh", f"{1e3 * t_read:.1f}", f"{ratio:.2f}"]],
    )
    print(f"target (< 1 s): {'met' if met else 'NOT met'}")


if __name__ == "__main__":
    main()
