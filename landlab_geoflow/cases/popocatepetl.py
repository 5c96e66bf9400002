"""The Popocatepetl 22 January 2001 lahar (paper section 3.3; case V10, docs/cases.md) from Python.

The case is the built-in run configuration ``cases/configs/popocatepetl.toml``
(the same one ``geoflow run --case popocatepetl`` runs) on the bundled
synthetic Huiloac-like gorge: 160,000 m3 including 68,000 m3 of water,
rho_s 2400, rho_w 1000, basal friction 11 deg, Manning 0.015, no turbulence,
V_T 15 mm/s, E_m 1e7 Pa, read as a saturated skeleton at the paper's mixture
density (n_max = 0.2857: 36,800 m3 of pore water) plus 31,200 m3 of free water.
Its comments document every choice the paper leaves open (n_min, spacing, stop
rule). :func:`fronts` reads each phase's front along the thalweg;
``python -m landlab_geoflow.cases.popocatepetl --out DIR`` writes the
separation report (fronts at 0, 25, 500, 1000, 1500 and 1800 s, and the solid and
water depth maps at 500 and 1500 s).

Examples
--------
>>> from landlab_geoflow.cases.popocatepetl import popocatepetl_config
>>> cfg = popocatepetl_config({"numerics.particle_spacing": "30 m"})
>>> cfg.get("material.basal_friction_angle"), cfg.get("material.max_porosity")
(11.0, 0.2857)
"""

from __future__ import annotations

import numpy as np

from ..config import load_config
from ..model_setup import run_config
from ..results import CaseResult
from ..runout import thalweg_distance_at_nodes
from .registry import case_config_path

__all__ = [
    "REPORT_TIMES",
    "fronts",
    "popocatepetl",
    "popocatepetl_config",
    "release_thicknesses",
    "separation_report",
]


def popocatepetl_config(overrides: dict | None = None):
    """The resolved built-in configuration, with ``{"section.key": value}`` overrides."""
    return load_config(case_config_path("popocatepetl"), builtin=True, overrides=overrides)


def popocatepetl(overrides: dict | None = None, progress: bool | None = False) -> CaseResult:
    """Run the lahar and return a :class:`CaseResult`.

    Parameters
    ----------
    overrides : dict, optional
        Config values by dotted key, e.g. ``{"numerics.particle_spacing": "5 m"}``
        (the paper's resolution) or ``{"material.terminal_velocity": "30 mm/s"}``.
    progress : bool or None
        Progress bar (``None``: only on a terminal).

    Returns
    -------
    CaseResult
        ``summary`` holds ``runout_m`` (along the gorge thalweg from the release),
        the volumes in and out and the timings.
    """
    return run_config(popocatepetl_config(overrides), progress=progress)


def release_thicknesses(result) -> tuple[float, float]:
    """The released solid and water thickness (m): the largest over the release."""
    g = result.grid
    return tuple(float(np.max(g.at_node[f"debris_flow__release_{p}_thickness"]))
                 for p in ("solid", "water"))  # fmt: skip


def fronts(result, fraction: float = 0.05, zone: float = 300.0, threshold=None) -> list[dict]:
    """Solid and water fronts along the thalweg at each snapshot (docs/cases.md).

    For every snapshot time: ``solid_front_m`` and ``water_front_m`` (distance
    along the thalweg from the release's upstream end to the farthest node whose
    partial depth of that phase exceeds ``fraction`` of the phase's own release
    thickness, or one common ``threshold`` in metres when given: with less water
    than solid in the release, one common depth puts even locked phases' water
    front behind the solid's), and ``front_porosity`` (water over solid plus water,
    by volume, over the wet nodes within ``zone`` metres behind the water front).
    """
    inputs = result.components["inputs"]
    grid = result.grid
    s_nodes = thalweg_distance_at_nodes(grid, inputs.thalweg, inputs.release_mask)
    if threshold is None:
        th_s, th_w = (fraction * h for h in release_thicknesses(result))
    else:
        th_s = th_w = float(threshold)

    def front(depth, th):
        wet = depth > th
        return float(max(0.0, s_nodes[wet].max())) if wet.any() else 0.0

    out = []
    ds = result.snapshots
    for t in ds.time.values:
        snap = ds.sel(time=t)
        hs = snap["debris_flow__solid_depth"].values.ravel()
        hw = snap["debris_flow__water_depth"].values.ravel()
        xw = front(hw, th_w)
        # frontal zone: wet nodes whose thalweg distance lies within `zone` of the water front
        sel = ((hs + hw) > min(th_s, th_w)) & (s_nodes >= xw - zone)
        n_front = float(hw[sel].sum() / (hs[sel] + hw[sel]).sum()) if sel.any() else float("nan")
        out.append(dict(time_s=float(t), solid_front_m=front(hs, th_s), water_front_m=xw,
                        front_porosity=n_front))  # fmt: skip
    return out


#: the snapshot times of the separation report: the paper's Figure 10 b-e and a last one
REPORT_TIMES = (0.0, 25.0, 500.0, 1000.0, 1500.0, 1800.0)


def separation_report(spacing: float = 20.0, overrides: dict | None = None):
    """Run the lahar to 1800 s without the deposition stop, snapshots at
    :data:`REPORT_TIMES`; returns ``(result, fronts(result))``."""
    over = {"numerics.particle_spacing": f"{spacing:g} m", "run.stop": "end_time",
            "run.end_time": f"{REPORT_TIMES[-1]:g} s",
            "run.output_times": [f"{t:g} s" for t in REPORT_TIMES]}  # fmt: skip
    over.update(overrides or {})
    result = popocatepetl(over)
    return result, fronts(result)


def main(argv=None) -> int:
    """``python -m landlab_geoflow.cases.popocatepetl --out DIR``: the separation report
    (fronts table, ``popocatepetl_fronts.csv``, and the solid and water depth maps at
    500 and 1500 s, ``popocatepetl_phases.png``)."""
    import argparse
    import csv
    from pathlib import Path

    from ..plotting import plot_phase_maps

    ap = argparse.ArgumentParser(prog="python -m landlab_geoflow.cases.popocatepetl",
                                 description=main.__doc__.split("\n")[0])  # fmt: skip
    ap.add_argument("--out", type=Path, required=True, help="folder for the csv and png")
    ap.add_argument("--spacing", type=float, default=20.0, help="particle spacing (m)")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    result, fr = separation_report(args.spacing)
    th_s, th_w = (0.05 * h for h in release_thicknesses(result))
    print(f"fronts at 5 % of each phase's release thickness ({th_s:.3f} m solid, "
          f"{th_w:.3f} m water), {args.spacing:g} m particles")  # fmt: skip
    with open(args.out / "popocatepetl_fronts.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["time_s", "solid_front_m", "water_front_m", "front_porosity"])
        for f in fr:
            row = [f["time_s"], round(f["solid_front_m"]), round(f["water_front_m"]),
                   round(f["front_porosity"], 3)]  # fmt: skip
            w.writerow(row)
            print("t {:7.0f} s  solid front {:7.0f} m  water front {:7.0f} m  front n {:.3f}"
                  .format(*row))  # fmt: skip
    by_t = {f["time_s"]: f for f in fr}
    times = (500.0, 1500.0)
    labels = [f"solid front {by_t[t]['solid_front_m']:,.0f} m, water front "
              f"{by_t[t]['water_front_m']:,.0f} m along the thalweg" for t in times]  # fmt: skip
    plot_phase_maps(result, times, args.out / "popocatepetl_phases.png", labels=labels)
    print(f"wrote {args.out}/popocatepetl_fronts.csv and popocatepetl_phases.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
