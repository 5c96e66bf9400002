"""Reusable cases: verification set-ups, the paper's cases and real terrain."""

from .dam_break import seed_dam_break
from .registry import builtin_cases, case_config_path
from .result import CaseResult
from .ucl_obstacle import UCL_GAUGES, ucl_obstacle_grid

__all__ = [
    "CaseResult",
    "UCL_GAUGES",
    "builtin_cases",
    "case_config_path",
    "seed_dam_break",
    "ucl_obstacle_grid",
]
