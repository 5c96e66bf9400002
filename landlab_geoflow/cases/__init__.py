"""Reusable cases: verification set-ups, the paper's cases and real terrain."""

from ..results import CaseResult
from .colima import colima
from .dam_break import seed_dam_break
from .popocatepetl import popocatepetl
from .registry import builtin_cases, case_config_path
from .trondheim import trondheim_flume
from .ucl_obstacle import UCL_GAUGES, ucl_obstacle_grid

__all__ = [
    "CaseResult",
    "UCL_GAUGES",
    "builtin_cases",
    "case_config_path",
    "colima",
    "popocatepetl",
    "seed_dam_break",
    "trondheim_flume",
    "ucl_obstacle_grid",
]
