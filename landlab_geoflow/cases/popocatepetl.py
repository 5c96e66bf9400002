"""The Popocatepetl 22 January 2001 lahar (paper section 3.3; case V10, docs/cases.md) from Python.

The case is the built-in run configuration ``cases/configs/popocatepetl.toml``
(the same one ``geoflow run --case popocatepetl`` runs) on the bundled
synthetic Huiloac-like gorge: 160,000 m3 including 68,000 m3 of water,
rho_s 2400, rho_w 1000, basal friction 11 deg, Manning 0.015, no turbulence,
V_T 15 mm/s, E_m 1e7 Pa. Its comments document every choice the paper leaves
open (n_min, spacing, stop rule).

Examples
--------
>>> from landlab_geoflow.cases.popocatepetl import popocatepetl_config
>>> cfg = popocatepetl_config({"numerics.particle_spacing": "30 m"})
>>> cfg.get("material.basal_friction_angle")
11.0
"""

from __future__ import annotations

from ..config import load_config
from ..model_setup import run_config
from ..results import CaseResult
from ..runout import thalweg_distance_at_nodes
from .registry import case_config_path

__all__ = ["fronts", "popocatepetl", "popocatepetl_config"]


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


def fronts(result, threshold: float = 0.05, zone: float = 300.0) -> list[dict]:
    """Solid and water fronts along the thalweg at each snapshot (the V10 checks of docs/cases.md).

    For every snapshot time: ``solid_front_m`` and ``water_front_m`` (distance
    along the thalweg from the release's upstream end to the farthest node with
    more than ``threshold`` of partial depth), and ``front_porosity`` (the
    porosity of the frontal zone: water over solid plus water, by volume, over
    the nodes within ``zone`` metres behind the water front).
    """
    inputs = result.components["inputs"]
    grid = result.grid
    s_nodes = thalweg_distance_at_nodes(grid, inputs.thalweg, inputs.release_mask)

    def front(depth):
        wet = depth > threshold
        return float(max(0.0, s_nodes[wet].max())) if wet.any() else 0.0

    out = []
    ds = result.snapshots
    for t in ds.time.values:
        snap = ds.sel(time=t)
        hs = snap["debris_flow__solid_depth"].values.ravel()
        hw = snap["debris_flow__water_depth"].values.ravel()
        xw = front(hw)
        # frontal zone: wet nodes whose thalweg distance lies within `zone` of the water front
        sel = ((hs + hw) > threshold) & (s_nodes >= xw - zone)
        n_front = float(hw[sel].sum() / (hs[sel] + hw[sel]).sum()) if sel.any() else float("nan")
        out.append(dict(time_s=float(t), solid_front_m=front(hs), water_front_m=xw,
                        front_porosity=n_front))  # fmt: skip
    return out
