"""Benchmark: 2-D two-phase dam break on a flat DEM at 1e4, 1e5 and 4e5 particles per phase.

Prints, for each size, particle-steps per second (a particle-step = one particle of
either phase advanced one full RK4 time step), wall time, and the split of the
step between neighbour search, SPH summation, forces and interaction (drag,
Coulomb stopping), for the best of ``--repeat`` consecutive windows of ``--steps``
steps (this machine's speed varies by 10-30 % from minute to minute), and the
median over the windows. Run:
``python benchmarks/bench_dam_break.py [--steps N] [--repeat R] [--sizes ...]``.
"""

import argparse
import time

import numba
import numpy as np
from landlab import RasterModelGrid

from landlab_geoflow import SPHTwoPhaseFlow


def dam_break(n_per_phase):
    """Square reservoir of n_per_phase particles per phase in a domain 3x wider."""
    side = int(round(np.sqrt(n_per_phase)))
    dx = 1.0
    ncols = 3 * side
    grid = RasterModelGrid((side + 20, ncols), xy_spacing=dx)
    grid.set_closed_boundaries_at_grid_edges(True, True, True, True)
    grid.add_zeros("topographic__elevation", at="node")
    x, y = grid.x_of_node, grid.y_of_node
    block = (x >= 1) & (x < 1 + side) & (y >= 10) & (y < 10 + side)
    hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    hw = grid.add_zeros("debris_flow__release_water_thickness", at="node")
    hs[block], hw[block] = 5.8, 4.2
    return grid


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=5, help="time steps per timed window")
    parser.add_argument("--repeat", type=int, default=3, help="timed windows per size")
    parser.add_argument("--sizes", type=int, nargs="*", default=[10_000, 100_000, 400_000])
    args = parser.parse_args(argv)
    print(f"numba threads: {numba.get_num_threads()}")
    warm = SPHTwoPhaseFlow(dam_break(400), basal_friction_angle=20.0)  # compile
    warm.run_one_step(warm.calc_time_step())
    print(f"{'case':<22}{'particles':>12}{'steps':>7}{'wall s':>9}{'p-steps/s':>12}"
          f"{'us/p-step':>11}{'median':>11}  split (neigh/sum/force/interact)")  # fmt: skip
    for n in args.sizes:
        grid = dam_break(n)
        flow = SPHTwoPhaseFlow(grid, basal_friction_angle=20.0, terminal_velocity=5.0)
        flow.run_one_step(flow.calc_time_step())  # first step outside the timing
        rates, best = [], None
        for _ in range(args.repeat):  # consecutive windows of the same run
            t0 = {k: v for k, v in flow.timings.items()}
            ps0 = flow.particle_steps
            start = time.perf_counter()
            for _ in range(args.steps):
                flow.run_one_step(flow.calc_time_step())
            wall = time.perf_counter() - start
            ps = flow.particle_steps - ps0
            rates.append(ps / wall)
            if best is None or ps / wall > best[0]:
                best = (ps / wall, wall, ps, {k: flow.timings[k] - t0[k] for k in t0})
        rate, wall, ps, split = best
        parts = "/".join(f"{100 * v / wall:.0f}%" for v in split.values())
        total = flow.solid_particles.size + flow.water_particles.size
        med = float(np.median(rates))
        print(f"{'dam_break_2d_' + str(n):<22}{total:>12d}{args.steps:>7d}{wall:>9.2f}"
              f"{rate:>12.3e}{1e6 * wall / ps:>11.2f}{med:>11.3e}  {parts}")  # fmt: skip
    print("p-steps/s, us/p-step, wall and split: the best of the windows; median: of p-steps/s")


if __name__ == "__main__":
    main()
