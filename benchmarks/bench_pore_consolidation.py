"""Benchmark: PoreConsolidation column update per step against one SPH step.

Builds the 2-D dam break of ``bench_dam_break.py`` (default 1e5 particles per phase),
attaches 21-level columns to every solid particle and prints, per step: the column
kernel alone (TR-BDF2 solve of every column), the whole ``pore.run_one_step`` (closure
read-out, sources, solve, hand-over to the flow and node fields), the flow's
``set_pore_pressure`` refresh inside it, and one ``flow.run_one_step`` at the stable
step. Run: ``python benchmarks/bench_pore_consolidation.py [--size N] [--steps K]``.
"""

import argparse
import time

import numba
import numpy as np
from bench_dam_break import dam_break

from landlab_geoflow import PoreConsolidation, SPHTwoPhaseFlow
from landlab_geoflow.kernels.consolidation import implicit_step


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=100_000)
    parser.add_argument("--steps", type=int, default=3)
    parser.add_argument("--levels", type=int, default=21)
    args = parser.parse_args(argv)
    print(f"numba threads: {numba.get_num_threads()}")
    grid = dam_break(400)  # compile everything on a small case
    warm = SPHTwoPhaseFlow(grid, terminal_velocity=1e-3)
    wp = PoreConsolidation(grid, flow=warm, consolidation_coefficient=1.0)
    warm.run_one_step(warm.calc_time_step())
    wp.run_one_step(0.01)

    grid = dam_break(args.size)
    flow = SPHTwoPhaseFlow(grid, basal_friction_angle=20.0, terminal_velocity=1e-3)
    pore = PoreConsolidation(grid, flow=flow, consolidation_coefficient=1.0,
                             n_levels=args.levels, initial_pore_pressure_ratio=0.5)  # fmt: skip
    ns = flow.solid_particles.size
    t_flow = t_pore = t_set = t_kernel = 0.0
    for _ in range(args.steps):
        dt = flow.calc_time_step()
        t0 = time.perf_counter()
        flow.run_one_step(dt)
        t1 = time.perf_counter()
        pore.run_one_step(dt)
        t2 = time.perf_counter()
        t_flow += t1 - t0
        t_pore += t2 - t1
        b, m = flow.basal_excess_pore_pressure, pore.mean_excess
        t3 = time.perf_counter()
        flow.set_pore_pressure(b, m)
        t_set += time.perf_counter() - t3
        p = pore.column_profiles
        z = np.zeros(ns)
        t4 = time.perf_counter()
        implicit_step(p, np.full(ns, 10.0), z, z, np.zeros(ns, dtype=bool), z, 1)
        t_kernel += time.perf_counter() - t4
    k = args.steps
    sph = t_flow / k
    print(f"solid particles: {ns}, levels: {args.levels}, steps: {k}")
    print(f"one SPH step (flow.run_one_step at the stable dt): {sph * 1e3:9.1f} ms")
    print(f"column kernel (TR-BDF2, all columns):              {t_kernel / k * 1e3:9.1f} ms"
          f"  = {100 * t_kernel / k / sph:5.1f} % of an SPH step")  # fmt: skip
    print(f"pore.run_one_step (everything):                    {t_pore / k * 1e3:9.1f} ms"
          f"  = {100 * t_pore / k / sph:5.1f} %")  # fmt: skip
    print(f"  of which flow.set_pore_pressure (flow refresh):  {t_set / k * 1e3:9.1f} ms"
          f"  = {100 * t_set / k / sph:5.1f} %")  # fmt: skip
    print(f"  without it:                                      {(t_pore - t_set) / k * 1e3:9.1f} ms"
          f"  = {100 * (t_pore - t_set) / k / sph:5.1f} %")  # fmt: skip


if __name__ == "__main__":
    main()
