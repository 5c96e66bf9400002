"""Run our solver on avaWog and compare its footprint and wall time with AvaFrame's.

Run from the repository root with this project's environment, after
``run_avaframe.py`` has written its folder::

    .venv/bin/python benchmarks/vs_avaframe/compare.py --avaframe runs/avaframe_wog

Our run: ``avawog.toml`` here (dry Coulomb flow, tan(phi) = mu = 0.155, the same DEM and
1 m release, the same simulated time). Footprints: our running maximum of the vertical flow
depth > 0.1 m against AvaFrame's peak flow thickness (bed-normal) > 0.1 m, on the DEM's
nodes; intersection over union, and both areas. Prints one JSON line and writes
``comparison.json`` into the AvaFrame folder (our run's figures first, so that a failing
comparison keeps them).

com1DFA writes its peak rasters on its own copy of the DEM: the same lower-left node, the cell
size rounded to 5.0 m (the DEM's is 4.99768 m) and one row and one column fewer. Its cell
(row, col) is compared with our node (row, col) over the common block: the two are at most
1.2 m apart, a quarter of a cell.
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

    ava = json.loads((args.avaframe / "avaframe.json").read_text())
    cfg = load_config(HERE / "avawog.toml",
                      overrides={"run.end_time": f"{ava['simulated_s']} s"})  # fmt: skip
    inputs = prepare_inputs(cfg)
    t0 = time.perf_counter()
    result = run_config(cfg, inputs, progress=False, threads=args.threads)
    wall = time.perf_counter() - t0
    grid = result.grid
    s = result.summary
    out = dict(
        ours=dict(wall_s=wall, run_wall_s=s["wall_time_s"], setup_s=s["setup_time_s"],
                  particles=s["solid_particles"], steps=s["steps"], simulated_s=s["end_time_s"],
                  mean_dt_s=s["end_time_s"] / s["steps"] if s["steps"] else 0.0,
                  threads=s["threads"], split_s=s.get("component_timings_s")),
        avaframe=dict(wall_s=ava["wall_s"], particles=ava.get("particles_logged"),
                      simulated_s=ava["simulated_s"], cpus=ava["cpus"], steps=ava.get("steps")),
        threshold_m=args.threshold,
        wall_ratio_avaframe_over_ours=ava["wall_s"] / wall if wall > 0 else float("nan"),
    )  # fmt: skip
    (args.avaframe / "comparison.json").write_text(json.dumps(out, indent=1) + "\n")
    theirs_z = read_esri_ascii(Path(ava["peak_flow_thickness"]))
    ours_z = np.asarray(grid.at_node["debris_flow__maximum_depth"]).reshape(grid.shape)
    nr, nc = min(ours_z.shape[0], theirs_z.shape[0]), min(ours_z.shape[1], theirs_z.shape[1])
    ours = ours_z[:nr, :nc] > args.threshold
    theirs = np.nan_to_num(theirs_z[:nr, :nc]) > args.threshold
    inter = int(np.count_nonzero(ours & theirs))
    union = int(np.count_nonzero(ours | theirs))
    area = grid.dx * grid.dy
    out["ours"]["footprint_m2"] = float(ours.sum() * area)
    out["avaframe"]["footprint_m2"] = float(theirs.sum() * area)
    out["iou"] = inter / union if union else float("nan")
    (args.avaframe / "comparison.json").write_text(json.dumps(out, indent=1) + "\n")
    print(json.dumps(out))


def read_esri_ascii(path: Path) -> np.ndarray:
    """An ESRI ASCII grid as a 2-D array with row 0 at the south (Landlab's node order)."""
    with open(path) as f:
        head = [f.readline() for _ in range(6)]
    nodata = float(head[5].split()[1]) if head[5].split()[0].lower() == "nodata_value" else None
    z = np.loadtxt(path, skiprows=6 if nodata is not None else 5)
    if nodata is not None and np.isfinite(nodata):
        z[z == nodata] = np.nan
    return np.flipud(z)


if __name__ == "__main__":
    main()
