"""The Popocatepetl 22 January 2001 lahar (paper section 3.3; model-spec V10) from Python.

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
from .registry import case_config_path
from .result import CaseResult

__all__ = ["popocatepetl", "popocatepetl_config"]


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
    from ..model_setup import run_config

    return run_config(popocatepetl_config(overrides), progress=progress)
