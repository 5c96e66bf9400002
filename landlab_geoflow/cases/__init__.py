"""Reusable cases: verification set-ups, the paper's cases and real terrain."""

from .ucl_obstacle import UCL_GAUGES, ucl_obstacle_grid

__all__ = ["UCL_GAUGES", "ucl_obstacle_grid"]
