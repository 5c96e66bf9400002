"""From a :class:`~landlab_geoflow.config.RunConfig` to a finished run.

Three steps, each usable alone and each in its own module:

* :func:`~landlab_geoflow.model_inputs.prepare_inputs` reads the DEM and
  builds the release, screen mask and thalweg (:mod:`~landlab_geoflow.model_inputs`);
* :func:`~landlab_geoflow.model_builder.build_components` builds
  ``SPHTwoPhaseFlow`` and, as the config asks, ``Dewatering``,
  ``PoreConsolidation`` and ``DrainageScreen`` (:mod:`~landlab_geoflow.model_builder`,
  the one builder of every case);
* :func:`run_config` (here) runs them with :func:`~landlab_geoflow.driver.run_coupled`
  (order flow, dewatering, pore, screen), tracks the running maximum of
  ``debris_flow__pore_pressure_ratio`` when that field exists, measures the
  runout (:mod:`~landlab_geoflow.runout`) and returns a
  :class:`~landlab_geoflow.results.CaseResult` whose ``summary`` holds the
  volumes, the runout and the timings.

The names of those modules stay importable from here.

Examples
--------
>>> from landlab_geoflow.cases.popocatepetl import popocatepetl_config
>>> cfg = popocatepetl_config({"numerics.particle_spacing": "60 m", "run.end_time": "4 s",
...                            "run.stop": "end_time", "run.output_times": ["0 s", "4 s"]})
>>> r = run_config(cfg, progress=False)
>>> r.summary["stop_reason"], r.summary["end_time_s"], r.summary["solid_particles"]
('end_time', 4.0, 122)
>>> round(r.summary["released_solid_volume_m3"]), round(r.summary["released_water_volume_m3"])
(92000, 68000)
>>> list(r.components)
['flow', 'dewatering', 'pore', 'record', 'inputs', 'config']
"""

from __future__ import annotations

import pickle
import sys
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .checkpoint import CHECKPOINT, CheckpointError, read_checkpoint, write_checkpoint
from .config import RunConfig, output_times
from .dem_window import WindowGuard, WindowTooSmall, window_edges
from .driver import DEFAULT_SNAPSHOT_FIELDS, CoupledLoop
from .failures import FlowFailure
from .model_builder import build_components
from .model_inputs import Inputs, points_in_polygons, prepare_inputs, sha256
from .results import CaseResult
from .runout import runout_distance, thalweg_distance_at_nodes
from .solver.grid_output import OUTPUT_FIELDS

__all__ = [
    "Inputs",
    "build_components",
    "check_run",
    "points_in_polygons",
    "prepare_inputs",
    "resume_run",
    "run_config",
    "runout_distance",
    "sha256",
    "snapshot_fields",
    "thalweg_distance_at_nodes",
]

PORE_RATIO = "debris_flow__pore_pressure_ratio"
MAX_PORE_RATIO = "debris_flow__maximum_pore_pressure_ratio"
#: Node fields snapshotted besides the driver's defaults where ``output.snapshot_fields`` is unset.
EXTRA_SNAPSHOT_FIELDS = (
    PORE_RATIO,
    "debris_flow__basal_excess_pore_pressure",
    "debris_flow__peclet_number",
    "debris_flow__saturated_fraction",
    "debris_flow__air_depth",
    "drainage_screen__drained_water_depth",
)


def snapshot_fields(cfg: RunConfig, grid) -> list[str]:
    """The node fields of the snapshots; ConfigError for one the built model lacks."""
    fields = cfg.get("output.snapshot_fields")
    if fields is None:
        return list(DEFAULT_SNAPSHOT_FIELDS) + list(EXTRA_SNAPSHOT_FIELDS)
    missing = [f for f in fields if f not in grid.at_node]
    if missing:
        raise cfg.error("output.snapshot_fields", f"no node field {missing[0]!r} in this run")
    return list(fields)


def check_run(cfg: RunConfig, inputs: Inputs | None = None):
    """Everything :func:`run_config` checks before its first step (``geoflow validate``).

    Reads the inputs (unless given), builds the components on them without
    stepping and checks the snapshot fields, so whatever ``geoflow run`` would
    refuse is refused here with the same message.

    Returns
    -------
    inputs : Inputs
    components : dict
        As :func:`~landlab_geoflow.model_builder.build_components` returns them.

    Raises
    ------
    ConfigError
    """
    if inputs is None:
        inputs = prepare_inputs(cfg)
    components = build_components(cfg, inputs.grid)
    snapshot_fields(cfg, inputs.grid)
    return inputs, components


class _PoreRatioMax:
    """Running maximum of ``debris_flow__pore_pressure_ratio`` at the nodes (the loop's
    ``on_step``), where that field exists."""

    def __init__(self, flow):
        self.flow, self.max_ru = flow, None
        self()

    def __call__(self, _t=None):
        grid = self.flow.grid
        if PORE_RATIO not in grid.at_node:
            return
        if self.max_ru is None:
            self.max_ru = np.nan_to_num(np.asarray(grid.at_node[PORE_RATIO], dtype=float))
            return
        nodes = self.flow.active_nodes  # only the flow's active nodes can change
        ru = np.nan_to_num(grid.at_node[PORE_RATIO][nodes])
        self.max_ru[nodes] = np.maximum(self.max_ru[nodes], ru)


class _StepHooks:
    """The loop's ``on_step``: each hook in turn."""

    def __init__(self, hooks):
        self.hooks = tuple(hooks)

    def __call__(self, t=None):
        for h in self.hooks:
            h(t)


@dataclass
class _RunContext:
    """Everything a run needs to go on: what a checkpoint pickles."""

    cfg: RunConfig
    inputs: Inputs
    comps: dict
    loop: CoupledLoop
    pore_ratio: _PoreRatioMax
    released: tuple  # (solid m3, water m3, solid particles, water particles)
    setup_s: float
    resumed_from: list = field(default_factory=list)  # checkpoint times resumed from
    window_restarts: list = field(default_factory=list)  # earlier attempts in smaller windows


def _start(cfg, inputs) -> _RunContext:
    t_setup = time.perf_counter()
    if inputs is None:
        inputs = prepare_inputs(cfg)
    comps = build_components(cfg, inputs.grid)
    flow = comps["flow"]
    released = (flow.solid_volume, flow.water_volume, flow.solid_particles.size,
                flow.water_particles.size)  # fmt: skip
    pore_ratio = _PoreRatioMax(flow)
    guard = WindowGuard(flow, window_edges(inputs.georef))
    run = cfg["run"]
    deposition = run["stop"] == "deposition"
    loop = CoupledLoop(
        flow,
        [c for k, c in comps.items() if k != "flow"],
        end_time=run["end_time"],
        output_times=output_times(cfg),
        kinetic_energy_fraction=run["kinetic_energy_fraction"] if deposition else None,
        quiet_duration=run["quiet_duration"],
        snapshot_fields=snapshot_fields(cfg, inputs.grid),
        georef=inputs.georef,
        on_step=_StepHooks((pore_ratio, guard)),
    )
    return _RunContext(cfg, inputs, comps, loop, pore_ratio, released,
                       time.perf_counter() - t_setup)  # fmt: skip


def _go(ctx: _RunContext, progress, checkpoint_dir):
    """Run (or go on with) ``ctx`` to its end; checkpoints into ``checkpoint_dir``."""
    every = ctx.cfg["run"]["checkpoint_interval"] if checkpoint_dir is not None else None
    if checkpoint_dir is not None and every is None:
        raise ValueError("checkpoint_dir needs [run] checkpoint_interval in the config")

    def save(loop):
        try:
            write_checkpoint(checkpoint_dir, ctx, time=loop.t, name=ctx.cfg.name,
                             step=loop.steps)  # fmt: skip
        # disk full, or a component that does not pickle: the run goes on, the last stays
        except (OSError, pickle.PicklingError, TypeError, AttributeError) as e:
            warnings.warn(f"checkpoint at t = {loop.t:.6g} s not written ({e}); the run goes "
                          "on", RuntimeWarning, stacklevel=2)  # fmt: skip

    try:
        rec = ctx.loop.run(progress=progress, checkpoint_every=every,
                           checkpoint=save if every else None)  # fmt: skip
    except FlowFailure as e:  # what the failed run's record keeps
        e.context = ctx
        v_s0, v_w0, n_s0, n_w0 = ctx.released
        e.partial = {
            "name": ctx.cfg.name,
            "stop_reason": "failed",
            "end_time_s": e.time,
            "steps": None if e.step is None else e.step - 1,  # completed before the failure
            "solid_particles": int(n_s0),
            "water_particles": int(n_w0),
            "released_solid_volume_m3": float(v_s0),
            "released_water_volume_m3": float(v_w0),
            "setup_time_s": float(ctx.setup_s),
            "wall_time_s": float(ctx.loop.wall),
        }
        if ctx.window_restarts:
            e.partial["dem_window_restarts"] = list(ctx.window_restarts)
        raise
    return _finish(ctx, rec)


def resume_run(folder, progress: bool | None = None, threads: int | None = None):
    """Go on with the run checkpointed in ``folder`` (:mod:`~landlab_geoflow.checkpoint`)
    to its end, checkpointing on into it; returns the :class:`CaseResult` of
    :func:`run_config`, bit-identical to the uninterrupted run's.

    Raises :class:`~landlab_geoflow.checkpoint.CheckpointError` without a usable
    checkpoint there.
    """
    from .threads import numba_threads

    ctx = read_checkpoint(folder)
    if not isinstance(ctx, _RunContext):
        raise CheckpointError(f"{folder}: the checkpoint holds no run")
    ctx.resumed_from.append(float(ctx.loop.t))
    with numba_threads(threads) as n:
        result = _run_in_window(ctx.cfg, ctx, progress, Path(folder))
    result.summary["threads"] = n
    return result


def run_config(
    cfg: RunConfig,
    inputs: Inputs | None = None,
    progress: bool | None = None,
    threads: int | None = None,
    checkpoint_dir=None,
):
    """Run ``cfg`` to its end time or deposition.

    Parameters
    ----------
    cfg : RunConfig
    inputs : Inputs, optional
        From :func:`prepare_inputs` (read here when omitted).
    progress : bool or None
        Progress bar (``None``: only when stderr is a terminal).
    threads : int or None
        Numba threads for the run (restored afterwards); None: as set (all cores by
        default). Results do not depend on it.
    checkpoint_dir : path-like, optional
        With ``[run] checkpoint_interval``, the folder that receives the checkpoints
        (the run folder; :func:`resume_run` goes on from them).

    Returns
    -------
    result : CaseResult
        ``summary`` holds the headline figures; ``components`` the components
        plus ``record`` (the :class:`~landlab_geoflow.driver.RunRecord`),
        ``inputs`` and ``config``.

    Raises
    ------
    FlowFailure
        On a blow-up or a volume balance beyond round-off
        (:mod:`~landlab_geoflow.failures`); its ``partial`` holds the figures up to it
        and its ``context`` the run.
    """
    from .threads import numba_threads

    with numba_threads(threads) as n:
        ctx = _start(cfg, inputs)
        cp = None if checkpoint_dir is None else Path(checkpoint_dir)
        result = _run_in_window(cfg, ctx, progress, cp)
    result.summary["threads"] = n
    return result


def _run_in_window(cfg, ctx, progress, checkpoint_dir):
    """Run ``ctx`` to its end; where the flow reaches an inner edge of its DEM window
    (:mod:`~landlab_geoflow.dem_window`), start again, from the config's files, with the
    margin doubled (the previous attempt's checkpoint is removed)."""
    while True:
        try:
            return _go(ctx, progress, checkpoint_dir)
        except WindowTooSmall as e:
            win = ctx.inputs.notes["dem_window"]
            margin = 2.0 * win["margin_m"]
            history = [*ctx.window_restarts, {
                "time_s": float(e.time), "side": e.side, "margin_m": win["margin_m"],
                "rows": win["rows"], "cols": win["cols"],
                "wall_s": float(ctx.setup_s + ctx.loop.wall)}]  # fmt: skip
            print(f"geoflow: {e} (window {win['rows']} x {win['cols']} nodes); starting again "
                  f"with a {margin:g} m margin", file=sys.stderr)  # fmt: skip
            if checkpoint_dir is not None:
                (Path(checkpoint_dir) / CHECKPOINT).unlink(missing_ok=True)
            ctx = _start(cfg, prepare_inputs(cfg, window_margin=margin))
            ctx.window_restarts = history


def _entrainment_summary(cfg, grid, flow, ent) -> dict:
    """Entrained and eroded volumes; with ``entrainment.deposit`` the flow's final
    depth becomes bed (the flow's node fields keep its final state, for the run folder's
    rasters and map)."""
    erosion = grid.at_node["debris_flow__erosion_depth"]
    out = {
        "entrained_solid_volume_m3": ent.entrained_solid_volume,
        "entrained_water_volume_m3": ent.entrained_water_volume,
        "entrained_bulk_volume_m3": ent.budget["entrained_bulk"],
        "max_erosion_depth_m": float(np.max(erosion)),
        "eroded_area_m2": float(np.count_nonzero(erosion > 0.0) * grid.dx * grid.dy),
        "new_water_particles": int(ent.new_water_particles),
        "deposited_to_bed": bool(cfg.get("entrainment.deposit")),
    }
    if cfg.get("entrainment.deposit"):
        keep = {k: grid.at_node[k].copy() for k in OUTPUT_FIELDS}
        solid, water = ent.deposit()
        for k, v in keep.items():
            grid.at_node[k][:] = v
        out["deposited_solid_volume_m3"], out["deposited_water_volume_m3"] = solid, water
    return out


def _finish(ctx: _RunContext, rec):
    """The summary of a finished run (:class:`CaseResult`)."""
    cfg, inputs, comps = ctx.cfg, ctx.inputs, ctx.comps
    flow, grid = comps["flow"], inputs.grid
    v_s0, v_w0, n_s0, n_w0 = ctx.released
    max_ru = ctx.pore_ratio.max_ru
    if max_ru is not None:
        grid.add_field(MAX_PORE_RATIO, max_ru, at="node", units="-", clobber=True)

    at = grid.at_node
    thr = cfg.get("runout.depth_threshold")
    area = grid.dx * grid.dy
    runout = runout_distance(grid, at["debris_flow__maximum_depth"], inputs.release_mask, thr,
                             inputs.thalweg)  # fmt: skip
    ent = comps.get("entrainment")
    added = 0.0 if ent is None else ent.entrained_solid_volume + ent.entrained_water_volume
    released = v_s0 + v_w0 + added
    now = flow.solid_volume + flow.water_volume
    out = flow.outflow_solid_volume + flow.outflow_water_volume
    drained = float(getattr(comps.get("screen"), "drained_water_volume", 0.0) or 0.0)
    summary = {
        "name": cfg.name,
        "stop_reason": rec.stop_reason,
        "end_time_s": float(rec.end_time),
        "steps": int(rec.steps),
        "solid_particles": int(n_s0),
        "water_particles": int(n_w0),
        "released_solid_volume_m3": float(v_s0),
        "released_water_volume_m3": float(v_w0),
        "final_solid_volume_m3": float(flow.solid_volume),
        "final_water_volume_m3": float(flow.water_volume),
        "outflow_solid_volume_m3": float(flow.outflow_solid_volume),
        "outflow_water_volume_m3": float(flow.outflow_water_volume),
        "drained_water_volume_m3": drained,
        "volume_balance_error": float((now + out + drained - released) / released)
        if released > 0
        else 0.0,
        "runout_m": float(runout),
        "runout_method": "thalweg" if inputs.thalweg is not None else "distance_from_release",
        "runout_depth_threshold_m": float(thr),
        "inundated_area_m2": float(np.count_nonzero(at["debris_flow__maximum_depth"] > thr) * area),
        "deposit_area_m2": float(np.count_nonzero(at["debris_flow__depth"] > thr) * area),
        "max_depth_m": float(np.nanmax(at["debris_flow__maximum_depth"])),
        "max_speed_m_s": float(np.nanmax(at["debris_flow__maximum_speed"])),
        "max_impact_pressure_pa": float(np.nanmax(at["debris_flow__maximum_impact_pressure"])),
        "max_pore_pressure_ratio": None if max_ru is None else float(np.max(max_ru)),
        "setup_time_s": float(ctx.setup_s),
        "wall_time_s": float(rec.wall_time),
        "particle_steps": int(rec.particle_steps),
        "particle_steps_per_second": float(rec.particle_steps_per_second),
        "component_timings_s": {k: float(v) for k, v in flow.timings.items()},
        **inputs.notes,
    }
    if ent is not None:
        summary.update(_entrainment_summary(cfg, grid, flow, ent))
    if ctx.resumed_from:
        summary["resumed_from_time_s"] = list(ctx.resumed_from)
    if ctx.window_restarts:
        summary["dem_window_restarts"] = list(ctx.window_restarts)
    comps = dict(comps, record=rec, inputs=inputs, config=cfg)
    return CaseResult(grid=grid, snapshots=rec.snapshots, summary=summary, components=comps)
