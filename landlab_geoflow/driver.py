"""Coupled time loop: the flow and its process components, with outputs and a stop rule.

The loop is Landlab's operator splitting: at every step the flow advances
first, then each process component (Dewatering, PoreConsolidation,
DrainageScreen, in the order given) with the same ``dt``. Steps are shortened
so that every output time is hit exactly. The run stops at ``end_time`` or,
when ``kinetic_energy_fraction`` is given, once the kinetic energy of both
phases has stayed below that fraction of its running peak for
``quiet_duration`` seconds (deposition).

Examples
--------
>>> import numpy as np
>>> from landlab import RasterModelGrid
>>> from landlab_geoflow import SPHTwoPhaseFlow
>>> g = RasterModelGrid((5, 8), xy_spacing=1.0)
>>> _ = g.add_zeros("topographic__elevation", at="node")
>>> flow = SPHTwoPhaseFlow(g)
>>> rec = run_coupled(flow, end_time=2.0, output_times=[0.0, 1.0, 2.0], progress=False)
>>> rec.stop_reason, rec.snapshots.time.values.tolist()
('end_time', [0.0, 1.0, 2.0])
"""

from __future__ import annotations

import math
import sys
import time as _time

import numpy as np
import xarray as xr

from .results import RunRecord
from .terrain_io import node_fields_to_dataset

__all__ = [
    "DEFAULT_SNAPSHOT_FIELDS",
    "RunRecord",
    "kinetic_energy",
    "moving_particles",
    "run_coupled",
]

DEFAULT_SNAPSHOT_FIELDS = (
    "debris_flow__depth",
    "debris_flow__solid_depth",
    "debris_flow__water_depth",
    "debris_flow__speed",
    "debris_flow__porosity",
    "debris_flow__basal_pore_pressure",
)


def kinetic_energy(flow) -> float:
    """Kinetic energy of both particle sets (J), with the true densities."""
    e = 0.0
    for p, rho in (
        (flow.solid_particles, flow.solid_density),
        (flow.water_particles, flow.water_density),
    ):
        if p.size:
            e += 0.5 * rho * float(np.sum(p.volume * (p.vx**2 + p.vy**2)))
    return e


def moving_particles(flow, threshold: float = 1e-3) -> int:
    """Particles of either phase faster than ``threshold`` (m/s)."""
    n = 0
    for p in (flow.solid_particles, flow.water_particles):
        if p.size:
            n += int(np.count_nonzero(p.vx**2 + p.vy**2 > threshold**2))
    return n


class _Progress:
    """A tqdm bar on a terminal, silence elsewhere."""

    def __init__(self, total, enabled):
        if enabled is None:
            enabled = sys.stderr.isatty()
        self._bar = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(
                total=float(total),
                unit="s",
                unit_scale=False,
                bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s sim [{elapsed}<{remaining}] "
                "{postfix}",
                file=sys.stderr,
                smoothing=0.05,
            )
        self._done = 0.0

    def update(self, t, moving):
        if self._bar is not None:
            self._bar.update(t - self._done)
            self._done = t
            self._bar.set_postfix_str(f"{moving} moving", refresh=False)

    def close(self):
        if self._bar is not None:
            self._bar.close()


def run_coupled(
    flow,
    processes=(),
    *,
    end_time: float,
    output_times=(),
    kinetic_energy_fraction: float | None = None,
    quiet_duration: float = 10.0,
    snapshot_fields=DEFAULT_SNAPSHOT_FIELDS,
    georef=None,
    progress: bool | None = None,
    on_step=None,
) -> RunRecord:
    """Run ``flow`` and ``processes`` to ``end_time`` or deposition.

    Parameters
    ----------
    flow : SPHTwoPhaseFlow
    processes : sequence of components
        Each has ``run_one_step(dt)``; run after the flow, in this order.
    end_time : float
        Last simulated time (s).
    output_times : sequence of float
        Times (s, in [0, end_time]) at which node fields are snapshotted.
    kinetic_energy_fraction : float or None
        Stop once the kinetic energy stays below this fraction of its peak for
        ``quiet_duration`` seconds (only after the peak).
    snapshot_fields : sequence of str
        Node fields in the snapshots (missing ones are skipped).
    georef : GeoReference or None
        CRS carried into the snapshots.
    progress : bool or None
        Progress bar; ``None`` shows it only when stderr is a terminal.
    on_step : callable or None
        ``on_step(t)`` after every step (gauges, custom records).
    """
    end_time = float(end_time)
    if not (end_time >= 0.0 and math.isfinite(end_time)):
        raise ValueError(f"end_time must be finite and >= 0, got {end_time}")
    outs = sorted({float(t) for t in output_times})
    if outs and (outs[0] < 0.0 or outs[-1] > end_time + 1e-12):
        raise ValueError("output_times must lie in [0, end_time]")
    if kinetic_energy_fraction is not None and not (0.0 < kinetic_energy_fraction < 1.0):
        raise ValueError("kinetic_energy_fraction must be in (0, 1)")
    grid = flow.grid
    names = [n for n in snapshot_fields if n in grid.at_node]
    snaps = []

    def snapshot(t):
        snaps.append(node_fields_to_dataset(grid, names, georef=georef, time=t))

    t0 = flow.elapsed_time
    t = t0
    hist_t, hist_e, hist_m = [t], [kinetic_energy(flow)], [moving_particles(flow)]
    peak, quiet_since = hist_e[0], None
    pending = [o for o in outs]
    while pending and pending[0] <= t + 1e-12:
        snapshot(pending.pop(0))
    steps, ps0 = 0, flow.particle_steps
    reason = "end_time"
    bar = _Progress(end_time - t0, progress)
    wall0 = _time.perf_counter()
    try:
        while t < end_time - 1e-12:
            dt = flow.calc_time_step()
            target = pending[0] if pending else end_time
            dt = min(dt, target - t, end_time - t)
            flow.run_one_step(dt)
            for c in processes:
                c.run_one_step(dt)
            t = t + dt if t + dt < target - 1e-12 else target
            steps += 1
            e, m = kinetic_energy(flow), moving_particles(flow)
            hist_t.append(t)
            hist_e.append(e)
            hist_m.append(m)
            if on_step is not None:
                on_step(t)
            while pending and pending[0] <= t + 1e-12:
                snapshot(pending.pop(0))
            bar.update(t - t0, m)
            if kinetic_energy_fraction is not None:
                peak = max(peak, e)
                if peak > 0.0 and e < kinetic_energy_fraction * peak and e < peak:
                    quiet_since = t if quiet_since is None else quiet_since
                    if t - quiet_since >= quiet_duration:
                        reason = "deposition"
                        break
                else:
                    quiet_since = None
    finally:
        bar.close()
    wall = _time.perf_counter() - wall0
    if reason == "deposition" and (not snaps or float(snaps[-1].time[0]) < t):
        snapshot(t)
    ds = (
        xr.concat(snaps, dim="time", data_vars="minimal", coords="minimal", compat="override")
        if snaps
        else xr.Dataset()
    )
    return RunRecord(
        snapshots=ds,
        end_time=t,
        stop_reason=reason,
        steps=steps,
        wall_time=wall,
        particle_steps=flow.particle_steps - ps0,
        history=dict(
            time=np.asarray(hist_t),
            kinetic_energy=np.asarray(hist_e),
            moving_particles=np.asarray(hist_m, dtype=np.int64),
        ),  # fmt: skip
    )
