"""The common return type of the reusable cases."""

from __future__ import annotations

from dataclasses import dataclass, field

import xarray as xr


@dataclass
class CaseResult:
    """What a case returns.

    Attributes
    ----------
    grid : landlab.RasterModelGrid
        The grid with every output field at the end of the run.
    snapshots : xarray.Dataset
        Node fields at the output times, on ``time``, ``y`` and ``x`` coordinates.
    gauges : xarray.Dataset or None
        Gauge time series (``time`` and ``gauge`` dimensions) where the case has gauges.
    summary : dict
        The case's headline figures (plain Python numbers and strings).
    components : dict
        The components that ran (``flow``, ``dewatering``, ...), for inspection.

    Examples
    --------
    >>> import xarray as xr
    >>> r = CaseResult(grid=None, snapshots=xr.Dataset(), summary={"runout_m": 1.0})
    >>> r.summary["runout_m"], r.gauges is None
    (1.0, True)
    """

    grid: object
    snapshots: xr.Dataset
    gauges: xr.Dataset | None = None
    summary: dict = field(default_factory=dict)
    components: dict = field(default_factory=dict)
