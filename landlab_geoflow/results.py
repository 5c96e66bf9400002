"""What a run returns: the driver's :class:`RunRecord` and a case's :class:`CaseResult`.

:func:`~landlab_geoflow.driver.run_coupled` returns a :class:`RunRecord` (the
snapshots, the stop reason and the step counts of one time loop); every case
and :func:`~landlab_geoflow.model_setup.run_config` wrap it into a
:class:`CaseResult` (the grid at the end, the snapshots, optional gauges, the
headline figures and the components). This module imports nothing else of the
package, so the driver, the model set-up and the cases can all depend on it.

Examples
--------
>>> import xarray as xr
>>> rec = RunRecord(snapshots=xr.Dataset(), end_time=2.0, stop_reason="end_time",
...                 steps=4, wall_time=0.5, particle_steps=800)
>>> rec.particle_steps_per_second
1600.0
>>> r = CaseResult(grid=None, snapshots=rec.snapshots, summary={"runout_m": 1.0})
>>> r.summary["runout_m"], r.gauges is None
(1.0, True)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import xarray as xr

__all__ = ["CaseResult", "RunRecord"]


@dataclass
class RunRecord:
    """What :func:`~landlab_geoflow.driver.run_coupled` returns.

    Attributes
    ----------
    snapshots : xarray.Dataset
        Node fields at the output times reached (``time``, ``y``, ``x``).
    end_time : float
        Simulated time reached (s).
    stop_reason : str
        ``"end_time"`` or ``"deposition"`` (kinetic-energy criterion).
    steps : int
        Time steps taken.
    wall_time : float
        Wall-clock seconds of the loop.
    particle_steps : int
        Particles advanced one time step, summed (both phases).
    history : dict
        Time series per step: ``time``, ``kinetic_energy`` (J, both phases),
        ``solid_kinetic_energy`` and ``water_kinetic_energy`` (J), ``moving_particles``.
    """

    snapshots: xr.Dataset
    end_time: float
    stop_reason: str
    steps: int
    wall_time: float
    particle_steps: int
    history: dict = field(default_factory=dict)

    @property
    def particle_steps_per_second(self) -> float:
        """Particle-steps per wall-clock second of the loop."""
        return self.particle_steps / self.wall_time if self.wall_time > 0 else 0.0


@dataclass
class CaseResult:
    """What a case (or :func:`~landlab_geoflow.model_setup.run_config`) returns.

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
    """

    grid: object
    snapshots: xr.Dataset
    gauges: xr.Dataset | None = None
    summary: dict = field(default_factory=dict)
    components: dict = field(default_factory=dict)
