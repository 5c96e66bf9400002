"""Run our solver on avaWog and compare its footprint and wall time with AvaFrame's.

Run from the repository root with this project's environment, after
``run_avaframe.py`` has written its folder::

    .venv/bin/python benchmarks/vs_avaframe/compare.py --avaframe runs/avaframe_wog

Our run: ``avawog.toml`` here (dry Coulomb flow, tan(phi) = mu = 0.155, the same DEM and
1 m release, the same simulated time). Footprints: our running maximum of the vertical flow
depth > 0.1 m against AvaFrame's peak flow thickness (bed-normal) > 0.1 m, on the DEM's
nodes; intersection over union, and both areas. Prints one JSON line and writes
``comparison.json`` into the AvaFrame folder.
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
    ap.add_argument("--avaframe", type=Path, required=True, help="run_avaframe.py's --out")
    ap.add_argument("--threshold", type=float, default=0.1, help="footprint depth (m)")
    ap.add_argument("--threads", type=int, default=None, help="numba threads (default all)")
    args = ap.parse_args(argv)

    from landlab_geoflow.config import load_config
    from landlab_geoflow.model_setup import prepare_inputs, run_config
    from landlab_geoflow.terrain_io import read_raster_to_field

    ava = json.loads((args.avaframe / "avaframe.json").read_text())
    cfg = load_config(HERE / "avawog.toml",
                      overrides={"run.end_time": f"{ava['simulated_s']} s"})  # fmt: skip
    inputs = prepare_inputs(cfg)
    t0 = time.perf_counter()
    result = run_config(cfg, inputs, progress=False, threads=args.threads)
    wall = time.perf_counter() - t0
    grid = result.grid
    pft = read_raster_to_field(grid, ava["peak_flow_thickness"], "avaframe__peak_flow_thickness",
                               inputs.georef)  # fmt: skip
    ours = np.asarray(grid.at_node["debris_flow__maximum_depth"]) > args.threshold
    theirs = np.nan_to_num(np.asarray(pft)) > args.threshold
    inter = int(np.count_nonzero(ours & theirs))
    union = int(np.count_nonzero(ours | theirs))
    area = grid.dx * grid.dy
    s = result.summary
    out = dict(
        ours=dict(wall_s=wall, run_wall_s=s["wall_time_s"], setup_s=s["setup_time_s"],
                  particles=s["solid_particles"], steps=s["steps"], simulated_s=s["end_time_s"],
                  threads=s["threads"], footprint_m2=float(ours.sum() * area)),
        avaframe=dict(wall_s=ava["wall_s"], particles=ava.get("particles_logged"),
                      simulated_s=ava["simulated_s"], cpus=ava["cpus"],
                      footprint_m2=float(theirs.sum() * area)),
        threshold_m=args.threshold,
        iou=inter / union if union else float("nan"),
        wall_ratio_avaframe_over_ours=ava["wall_s"] / wall if wall > 0 else float("nan"),
    )  # fmt: skip
    (args.avaframe / "comparison.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
