"""Coupled time loop: the flow and its process components, with outputs and a stop rule.

The loop is Landlab's operator splitting: at every step the flow advances
first, then each process component (Dewatering, PoreConsolidation,
DrainageScreen, in the order given) with the same ``dt``. Steps are shortened
so that every output time is hit exactly. The run stops at ``end_time`` or,
when ``kinetic_energy_fraction`` is given, once the kinetic energy of each
phase has stayed below that fraction of the phase's own running peak for
``quiet_duration`` seconds (deposition): a water front that runs on after the
solid has stopped keeps the run going, although its energy is a small share
of the mixture's.

After every step the volumes must balance (released + the processes'
``entrained_*_volume`` = in the domain + outflow + the processes'
``drained_water_volume`` and ``deposited_*_volume``, to round-off): a run that loses or
makes volume, or whose particles blow up, stops at once with a
:class:`~landlab_geoflow.failures.FlowFailure` that names the step.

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

from .failures import FlowFailure, check_balance
from .results import RunRecord
from .terrain_io import node_fields_to_dataset

__all__ = [
    "CoupledLoop",
    "DEFAULT_SNAPSHOT_FIELDS",
    "RunRecord",
    "kinetic_energy",
    "moving_particles",
    "phase_kinetic_energies",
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


def phase_kinetic_energies(flow) -> tuple[float, float]:
    """Kinetic energies (J) of the solid and of the water particle set, with the true
    densities."""
    out = []
    for p, rho in (
        (flow.solid_particles, flow.solid_density),
        (flow.water_particles, flow.water_density),
    ):
        out.append(0.5 * rho * float(np.sum(p.volume * (p.vx**2 + p.vy**2))) if p.size else 0.0)
    return out[0], out[1]


def kinetic_energy(flow) -> float:
    """Kinetic energy of both particle sets (J), with the true densities."""
    return sum(phase_kinetic_energies(flow))


def moving_particles(flow, threshold: float = 1e-3) -> int:
    """Particles of either phase faster than ``threshold`` (m/s)."""
    n = 0
    for p in (flow.solid_particles, flow.water_particles):
        if p.size:
            n += int(np.count_nonzero(p.vx**2 + p.vy**2 > threshold**2))
    return n


class _VolumeBalance:
    """Released volumes of both phases at the start of a run, and the check that
    what is in the domain and what left it still add up to them."""

    def __init__(self, flow, processes):
        self.flow = flow
        self.drains = [c for c in processes if hasattr(c, "drained_water_volume")]
        self.sources = [c for c in processes if hasattr(c, "entrained_solid_volume")]
        self.released = self._totals()

    def _totals(self):
        """Per phase: in the domain, removed (outflow, drains, deposits), added."""
        f = self.flow
        drained = sum(float(c.drained_water_volume) for c in self.drains)
        src = self.sources
        add_s = sum(c.entrained_solid_volume for c in src)
        add_w = sum(c.entrained_water_volume for c in src)
        dep_s = sum(c.deposited_solid_volume for c in src)
        dep_w = sum(c.deposited_water_volume for c in src)
        return (f.solid_volume, f.outflow_solid_volume + dep_s, add_s, f.water_volume,
                f.outflow_water_volume + drained + dep_w, add_w)  # fmt: skip

    def check(self, t):
        s0, out_s0, add_s0, w0, out_w0, add_w0 = self.released
        s, out_s, add_s, w, out_w, add_w = self._totals()
        try:
            check_balance("solid", s0 + out_s0 - add_s0 + add_s, s, out_s)
            check_balance("water", w0 + out_w0 - add_w0 + add_w, w, out_w)
        except FlowFailure as e:
            e.time = t
            raise


class _Progress:
    """A tqdm bar on a terminal, silence elsewhere."""

    def __init__(self, total, enabled, initial=0.0):
        if enabled is None:
            enabled = sys.stderr.isatty()
        self._bar = None
        if enabled:
            from tqdm import tqdm

            self._bar = tqdm(
                total=float(total),
                initial=float(initial),
                unit="s",
                unit_scale=False,
                bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} s sim [{elapsed}<{remaining}] "
                "{postfix}",
                file=sys.stderr,
                smoothing=0.05,
            )
        self._done = float(initial)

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
        Stop once the kinetic energy of each phase stays below this fraction of
        that phase's own peak for ``quiet_duration`` seconds (only after the peaks).
    snapshot_fields : sequence of str
        Node fields in the snapshots (missing ones are skipped).
    georef : GeoReference or None
        CRS carried into the snapshots.
    progress : bool or None
        Progress bar; ``None`` shows it only when stderr is a terminal.
    on_step : callable or None
        ``on_step(t)`` after every step (gauges, custom records).
    """
    loop = CoupledLoop(flow, processes, end_time=end_time, output_times=output_times,
                       kinetic_energy_fraction=kinetic_energy_fraction,
                       quiet_duration=quiet_duration, snapshot_fields=snapshot_fields,
                       georef=georef, on_step=on_step)  # fmt: skip
    return loop.run(progress=progress)


class CoupledLoop:
    """The loop of :func:`run_coupled` as an object whose whole state pickles.

    :meth:`run` may stop after a step (``checkpoint``) and go on later, in this
    process or, unpickled, in another: the steps taken are the same as without the
    stop, so the results are bit-identical (the checkpoints of ``geoflow run``).
    """

    def __init__(self, flow, processes=(), *, end_time, output_times=(),
                 kinetic_energy_fraction=None, quiet_duration=10.0,
                 snapshot_fields=DEFAULT_SNAPSHOT_FIELDS, georef=None, on_step=None):  # fmt: skip
        end_time = float(end_time)
        if not (end_time >= 0.0 and math.isfinite(end_time)):
            raise ValueError(f"end_time must be finite and >= 0, got {end_time}")
        outs = sorted({float(t) for t in output_times})
        if outs and (outs[0] < 0.0 or outs[-1] > end_time + 1e-12):
            raise ValueError("output_times must lie in [0, end_time]")
        if kinetic_energy_fraction is not None and not (0.0 < kinetic_energy_fraction < 1.0):
            raise ValueError("kinetic_energy_fraction must be in (0, 1)")
        self.flow, self.processes = flow, list(processes)
        self.end_time, self.quiet_duration = end_time, quiet_duration
        self.kinetic_energy_fraction = kinetic_energy_fraction
        self.names = [n for n in snapshot_fields if n in flow.grid.at_node]
        self.georef, self.on_step = georef, on_step
        self.snaps = []
        self.balance = _VolumeBalance(flow, self.processes)
        self.t0 = self.t = flow.elapsed_time
        self.hist_t, self.hist_e = [self.t], [phase_kinetic_energies(flow)]
        self.hist_m = [moving_particles(flow)]
        self.peak, self.quiet_since = self.hist_e[0], None  # per phase
        self.pending = list(outs)
        while self.pending and self.pending[0] <= self.t + 1e-12:
            self._snapshot(self.pending.pop(0))
        self.steps, self.ps0 = 0, flow.particle_steps
        self.reason = None  # None while running
        self.wall = 0.0  # wall-clock seconds of the loop so far

    def _snapshot(self, t):
        self.snaps.append(node_fields_to_dataset(self.flow.grid, self.names, georef=self.georef,
                                                 time=t))  # fmt: skip

    @property
    def done(self) -> bool:
        """The run reached its end time or deposition."""
        return self.reason is not None

    def run(self, progress=None, checkpoint_every=None, checkpoint=None) -> RunRecord | None:
        """Step to the end (returns the :class:`RunRecord`), or, with ``checkpoint``,
        call ``checkpoint(self)`` after the first step that ends at or beyond every
        multiple of ``checkpoint_every`` seconds (the steps are not shortened for it)."""
        flow, processes = self.flow, self.processes
        end_time = self.end_time
        next_cp = None
        if checkpoint is not None and checkpoint_every:
            next_cp = (math.floor(self.t / checkpoint_every + 1e-9) + 1) * checkpoint_every
        bar = _Progress(end_time - self.t0, progress, initial=self.t - self.t0)
        wall0 = _time.perf_counter()
        try:
            while self.reason is None and self.t < end_time - 1e-12:
                t = self.t
                dt = flow.calc_time_step()
                target = self.pending[0] if self.pending else end_time
                dt = min(dt, target - t, end_time - t)
                try:
                    flow.run_one_step(dt)
                    for c in processes:
                        c.run_one_step(dt)
                    self.balance.check(t + dt)
                except FlowFailure as e:  # from the flow, a process or the balance
                    e.step = self.steps + 1
                    if e.time is None:
                        e.time = t + dt
                    raise
                t = self.t = t + dt if t + dt < target - 1e-12 else target
                self.steps += 1
                e, m = phase_kinetic_energies(flow), moving_particles(flow)
                self.hist_t.append(t)
                self.hist_e.append(e)
                self.hist_m.append(m)
                if self.on_step is not None:
                    self.on_step(t)
                while self.pending and self.pending[0] <= t + 1e-12:
                    self._snapshot(self.pending.pop(0))
                bar.update(t - self.t0, m)
                if self.kinetic_energy_fraction is not None:
                    self.peak = peak = tuple(max(a, b) for a, b in zip(self.peak, e, strict=True))
                    if self._quiet(e, peak):
                        self.quiet_since = t if self.quiet_since is None else self.quiet_since
                        if t - self.quiet_since >= self.quiet_duration:
                            self.reason = "deposition"
                    else:
                        self.quiet_since = None
                cp_due = next_cp is not None and t >= next_cp - 1e-12
                if cp_due and self.reason is None and t < end_time - 1e-12:
                    next_cp = (math.floor(t / checkpoint_every + 1e-9) + 1) * checkpoint_every
                    self.wall += _time.perf_counter() - wall0
                    wall0 = _time.perf_counter()
                    checkpoint(self)
                    wall0 = _time.perf_counter()
        finally:
            bar.close()
            self.wall += _time.perf_counter() - wall0
        if self.reason is None:
            self.reason = "end_time"
        return self.record()

    def _quiet(self, e, peak) -> bool:
        """Each phase that has moved is below the fraction of its own peak."""
        frac = self.kinetic_energy_fraction
        moved = [(a, b) for a, b in zip(e, peak, strict=True) if b > 0.0]
        return bool(moved) and all(a < frac * b and a < b for a, b in moved)

    def record(self) -> RunRecord:
        """The :class:`RunRecord` of the finished loop."""
        t = self.t
        if self.reason == "deposition" and (not self.snaps or float(self.snaps[-1].time[0]) < t):
            self._snapshot(t)
        e = np.asarray(self.hist_e, dtype=float).reshape(-1, 2)
        ds = (
            xr.concat(
                self.snaps, dim="time", data_vars="minimal", coords="minimal", compat="override"
            )  # fmt: skip
            if self.snaps
            else xr.Dataset()
        )
        return RunRecord(
            snapshots=ds,
            end_time=t,
            stop_reason=self.reason,
            steps=self.steps,
            wall_time=self.wall,
            particle_steps=self.flow.particle_steps - self.ps0,
            history=dict(
                time=np.asarray(self.hist_t),
                kinetic_energy=e.sum(axis=1),
                solid_kinetic_energy=e[:, 0],
                water_kinetic_energy=e[:, 1],
                moving_particles=np.asarray(self.hist_m, dtype=np.int64),
            ),  # fmt: skip
        )
