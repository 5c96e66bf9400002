"""What sets our time step on avaWog, and the fewest steps each term alone would allow.

Runs ``avawog.toml`` (the side-by-side's dry Coulomb avalanche) for ``--end`` seconds and,
before every step, reads the time-step criterion's terms over all particles
(docs/flow.md, Time stepping; ``C = cfl``):

* ``actual``: the step taken, ``C min(l / (sqrt(g_n h) + u), dx / s)``;
* ``sph_without_compression``: ``C min l / sqrt(g_n h)`` (the SPH term without the
  neighbours' approach speed ``u``);
* ``bed_cell``: ``C dx / max s`` (no particle crosses more than ``C`` of a bed cell).

The number of steps a term alone would need is the integral of ``1 / dt_term`` over the
run. Also: the largest particle speed along the bed, its 99th percentile, the deepest
particle, and the total mechanical energy ``sum V (g z + s^2 / 2)`` per unit density each
second (it must fall: Coulomb friction only dissipates). Prints one JSON line.

Run from the repository root, on an idle machine::

    .venv/bin/python benchmarks/vs_avaframe/step_bounds.py --end 40
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--end", type=float, default=40.0, help="simulated time (s)")
    args = ap.parse_args(argv)

    from scipy.interpolate import RegularGridInterpolator

    from landlab_geoflow.config import load_config
    from landlab_geoflow.model_setup import build_components, prepare_inputs

    cfg = load_config(HERE / "avawog.toml")
    flow = build_components(cfg, prepare_inputs(cfg).grid)["flow"]
    grid = flow.grid
    z = grid.at_node["topographic__elevation"].reshape(grid.shape)
    bed_z = RegularGridInterpolator(
        (grid.y_of_node.reshape(grid.shape)[:, 0], grid.x_of_node.reshape(grid.shape)[0]), z
    )
    cfl = float(cfg["numerics"]["cfl"])
    rows, energy, next_e = [], [], 0.0
    wall0 = time.perf_counter()
    while flow.elapsed_time < args.end - 1e-9:
        c = flow.current_stage.s
        wave = np.sqrt(np.maximum(c.g_n * c.h, 0.0))
        rows.append((flow.elapsed_time, flow.calc_time_step(),
                     cfl * float(np.min(c.ell / (wave + 1e-12))),
                     cfl * grid.dx / (float(c.speed3.max()) + 1e-12),
                     float(c.speed3.max()), float(np.percentile(c.speed3, 99)),
                     float(c.hp.max())))  # fmt: skip
        if flow.elapsed_time >= next_e - 1e-9:
            s = flow.solid_particles
            pot = 9.81 * float(np.sum(s.volume * bed_z(np.column_stack((s.y, s.x)))))
            kin = 0.5 * float(np.sum(s.volume * c.speed3**2))
            energy.append((round(flow.elapsed_time, 3), pot + kin))
            next_e += 1.0
        flow.run_one_step(min(rows[-1][1], args.end - flow.elapsed_time))
    r = np.array(rows)
    dt_run = np.diff(np.append(r[:, 0], flow.elapsed_time))
    e = np.array([v for _, v in energy])
    out = dict(
        simulated_s=flow.elapsed_time,
        wall_s=time.perf_counter() - wall0,
        particles=int(flow.solid_particles.size),
        steps={name: float(np.sum(dt_run / r[:, k]))
               for k, name in ((1, "actual"), (2, "sph_without_compression"), (3, "bed_cell"))},
        max_speed=float(r[:, 4].max()),
        p99_speed_max=float(r[:, 5].max()),
        max_height=float(r[:, 6].max()),
        energy_per_density=energy,
        energy_rises=int(np.sum(np.diff(e) > 0.0)),
    )  # fmt: skip
    print(json.dumps(out))


if __name__ == "__main__":
    main()
