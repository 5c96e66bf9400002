"""A lahar on real terrain: Volcan de Colima (Mexico), 20 m DEM from the Titan2D examples.

The built-in configuration ``cases/configs/colima.toml`` (the same one
``geoflow run --case colima`` runs): 100,000 m3 of saturated debris (60,000 m3
solid, 40,000 m3 water) released from a disc of 100 m radius at an upper
south-flank channel head (``data/colima/make_release.py`` documents how it was
found), with the Popocatepetl material parameters, run to deposition on a
3.6 km x 4.4 km window of the DEM.

Examples
--------
>>> from landlab_geoflow.cases.colima import colima_config
>>> colima_config().get("numerics.particle_spacing")
20.0
"""

from __future__ import annotations

from ..config import load_config
from ..model_setup import run_config
from ..results import CaseResult
from .registry import case_config_path

__all__ = ["colima", "colima_config"]


def colima_config(overrides: dict | None = None):
    """The resolved built-in configuration, with ``{"section.key": value}`` overrides."""
    return load_config(case_config_path("colima"), builtin=True, overrides=overrides)


def colima(overrides: dict | None = None, progress: bool | None = False) -> CaseResult:
    """Run the Colima lahar and return a :class:`CaseResult` (see :func:`colima_config`)."""
    return run_config(colima_config(overrides), progress=progress)
