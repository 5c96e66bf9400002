"""Benchmark: memory, set-up and cost per step on large DEMs with a small release.

A synthetic N x N DEM at 5 m (a 10 % plane toward +x with a parabolic valley along
it), written as a float32 GeoTIFF, and a square release of 1 m (60 % solid) of
about 10,000 particles per phase near the top of the valley; the run goes through
the same path as ``geoflow run`` (``load_config``, ``prepare_inputs``, ``run_config``)
for ``--steps`` steps (``run.end_time`` large, no deposition stop, the output times
0 and the end), with ``[dem] window`` set to ``--window`` (``auto``: the DEM is read
over the release grown by 1 km when it has more than 4e6 nodes; ``full``: all of it).
The inputs are written by one process and each size runs in another, one after the
other (so the peak RSS is the run's alone), and reports:
peak RSS (``ru_maxrss``), the DEM's own size (float64, N^2 x 8 bytes), where the
memory goes (node fields, the bed's Hermite patches, the Landlab grid's own arrays,
the snapshots), set-up seconds, and the mean wall time per step over the last half
of the steps (the per-step cost must not grow with the DEM).

Run (from the repository root, on an idle machine)::

    python benchmarks/bench_large_dem.py --sizes 1000 2500 5000 --steps 100 --window auto
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RELEASE_SIDE = 500.0  # m: 100 x 100 particles at 5 m


def _nbytes(obj, seen) -> int:
    """Bytes of the numpy arrays reachable from ``obj`` (each array once)."""
    stack, total = [obj], 0
    while stack:
        o = stack.pop()
        if id(o) in seen:
            continue
        seen.add(id(o))
        if isinstance(o, np.ndarray):
            base = o if o.base is None else o.base
            if isinstance(base, np.ndarray) and id(base) not in seen:
                seen.add(id(base))
                total += base.nbytes
            elif base is o:
                total += o.nbytes
            continue
        if isinstance(o, dict):
            stack.extend(o.values())
        elif isinstance(o, (list, tuple, set)):
            stack.extend(o)
        elif hasattr(o, "__dict__") and not isinstance(o, type):
            stack.extend(vars(o).values())
    return total


def _write_inputs(folder: Path, n: int, window: str, dx: float = 5.0):
    import rasterio
    from rasterio.transform import from_origin

    side = n * dx
    x = (np.arange(n) + 0.5) * dx
    y = (np.arange(n) + 0.5) * dx
    z = (0.1 * (side - x))[None, :] + 2e-4 * (y[:, None] - side / 2) ** 2
    profile = dict(driver="GTiff", height=n, width=n, count=1, dtype="float32",
                   crs="EPSG:32614", nodata=-9999.0,
                   transform=from_origin(500000.0, 2100000.0 + side, dx, dx))  # fmt: skip
    with rasterio.open(folder / "dem.tif", "w", **profile) as dst:
        dst.write(np.flipud(z).astype(np.float32), 1)
    x0, y0 = 500000.0 + 2000.0, 2100000.0 + side / 2 - RELEASE_SIDE / 2
    ring = [[x0, y0], [x0 + RELEASE_SIDE, y0], [x0 + RELEASE_SIDE, y0 + RELEASE_SIDE],
            [x0, y0 + RELEASE_SIDE], [x0, y0]]  # fmt: skip
    feat = {"type": "Feature", "properties": {},
            "geometry": {"type": "Polygon", "coordinates": [ring]}}  # fmt: skip
    (folder / "release.geojson").write_text(json.dumps(feat))
    (folder / "run.toml").write_text(f"""\
name = "large_{n}"
[dem]
path = "dem.tif"
window = "{window}"
[release]
polygon = "release.geojson"
thickness = "1 m"
solid_volume_fraction = 0.6
[material]
basal_friction_angle = "15 deg"
[numerics]
particle_spacing = "5 m"
[model]
dewatering = false
consolidation = false
closure = "previous"
[run]
end_time = "1 h"
output_times = ["0 s", "1 h"]
""")


def worker(n: int, steps: int, folder: Path) -> dict:
    from landlab_geoflow.config import load_config
    from landlab_geoflow.model_setup import _start

    rss_inputs = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    t0 = time.perf_counter()
    cfg = load_config(folder / "run.toml")
    ctx = _start(cfg, None)
    setup = time.perf_counter() - t0
    rss_setup = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    loop, flow, grid = ctx.loop, ctx.comps["flow"], ctx.inputs.grid
    times = []

    def on_step(_t):
        times.append(time.perf_counter())
        if len(times) >= steps:
            raise StopIteration

    loop.on_step = on_step
    t_run = time.perf_counter()
    try:
        loop.run(progress=False)
    except StopIteration:
        pass
    wall = time.perf_counter() - t_run
    half = np.diff(np.asarray(times))[len(times) // 2 :]
    seen: set = set()
    fields = sum(grid.at_node[k].nbytes for k in grid.at_node)
    for k in grid.at_node:
        seen.add(id(grid.at_node[k]))
    bed = _nbytes(flow._domain.bed, seen)
    snaps = sum(int(v.nbytes) for s in loop.snaps for v in s.data_vars.values())
    grid_own = _nbytes(grid, seen)
    return dict(
        nodes=n * n,
        window=cfg.get("dem.window"),
        grid_nodes=int(grid.number_of_nodes),
        dem_mb=n * n * 8 / 1e6,
        particles_per_phase=int(flow.solid_particles.size),
        setup_s=setup,
        steps=len(times),
        run_s=wall,
        step_ms_last_half=1e3 * float(np.mean(half)) if half.size else None,
        peak_rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        rss_after_imports_mb=rss_inputs,
        rss_after_setup_mb=rss_setup,
        node_fields_mb=fields / 1e6,
        node_field_count=len(grid.at_node),
        bed_patches_mb=bed / 1e6,
        grid_other_arrays_mb=grid_own / 1e6,
        snapshots_mb=snaps / 1e6,
    )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 2500, 5000])
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--window", choices=("auto", "release", "full"), default="auto")
    ap.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--write", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--folder", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.write:
        _write_inputs(args.folder, args.write, args.window)
        return
    if args.worker:
        print("RESULT " + json.dumps(worker(args.worker, args.steps, args.folder)), flush=True)
        return
    for n in args.sizes:
        with tempfile.TemporaryDirectory() as d:
            base = [sys.executable, __file__, "--folder", d, "--window", args.window]
            subprocess.run([*base, "--write", str(n)], check=True)
            p = subprocess.run([*base, "--worker", str(n), "--steps", str(args.steps)],
                               capture_output=True, text=True)  # fmt: skip
        lines = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT ")]
        if p.returncode or not lines:
            print(json.dumps(dict(nodes=n * n, error=p.stderr.strip().splitlines()[-1:])))
            continue
        print(lines[-1][len("RESULT ") :], flush=True)


if __name__ == "__main__":
    main()
