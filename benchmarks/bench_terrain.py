"""Benchmark: terrain sampling and particle-to-node transfer on the Huiloac-like gorge DEM.

Prints points per second and wall time for bed sampling (elevation, gradient,
Hessian, normal, g_eff) and for the conservative particle-to-node transfer at
1e4, 1e5 and 4e5 points. Run: ``python benchmarks/bench_terrain.py``.
"""

import time
from pathlib import Path

import numpy as np

from landlab_geoflow import BedSurface, particle_depth_at_nodes, read_dem

ROOT = Path(__file__).resolve().parents[1]


def _time(fn, repeat=5):
    fn()  # compile / warm up
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main():
    grid, _ = read_dem(ROOT / "data" / "synthetic_dem" / "huiloac_gorge.tif")
    bed = BedSurface(grid)
    rng = np.random.default_rng(0)
    x0, x1 = grid.x_of_node.min(), grid.x_of_node.max()
    y0, y1 = grid.y_of_node.min(), grid.y_of_node.max()
    print(f"case huiloac_gorge DEM {grid.shape}, {grid.dx} m cells")
    for n in (10_000, 100_000, 400_000):
        x = rng.uniform(x0, x1, n)
        y = rng.uniform(y0, y1, n)
        v = np.ones(n)
        ts = _time(lambda x=x, y=y: bed.sample(x, y))
        tt = _time(lambda x=x, y=y, v=v: particle_depth_at_nodes(grid, x, y, v))
        print(
            f"n={n:>7d}  sampling {n / ts:12.3e} points/s ({ts * 1e3:8.2f} ms)"
            f"  transfer {n / tt:12.3e} points/s ({tt * 1e3:8.2f} ms)"
        )


if __name__ == "__main__":
    main()
