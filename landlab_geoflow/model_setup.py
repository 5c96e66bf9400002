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
['flow', 'dewatering', 'pore', 'record', 'inputs']
"""

from __future__ import annotations

import time

import numpy as np

from .config import RunConfig, output_times
from .driver import DEFAULT_SNAPSHOT_FIELDS, run_coupled
from .model_builder import build_components
from .model_inputs import Inputs, points_in_polygons, prepare_inputs, sha256
from .results import CaseResult
from .runout import runout_distance, thalweg_distance_at_nodes

__all__ = [
    "Inputs",
    "build_components",
    "check_run",
    "points_in_polygons",
    "prepare_inputs",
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


def run_config(
    cfg: RunConfig,
    inputs: Inputs | None = None,
    progress: bool | None = None,
    threads: int | None = None,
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

    Returns
    -------
    result : CaseResult
        ``summary`` holds the headline figures; ``components`` the components
        plus ``record`` (the :class:`~landlab_geoflow.driver.RunRecord`) and
        ``inputs``.
    """
    from .threads import numba_threads

    with numba_threads(threads) as n:
        result = _run(cfg, inputs, progress)
    result.summary["threads"] = n
    return result


def _run(cfg, inputs, progress):
    t_setup = time.perf_counter()
    if inputs is None:
        inputs = prepare_inputs(cfg)
    grid = inputs.grid
    comps = build_components(cfg, grid)
    flow = comps["flow"]
    v_s0, v_w0 = flow.solid_volume, flow.water_volume
    n_s0, n_w0 = flow.solid_particles.size, flow.water_particles.size
    setup_s = time.perf_counter() - t_setup

    max_ru = None

    def track(_t=None):
        nonlocal max_ru
        if PORE_RATIO in grid.at_node:
            if max_ru is None:
                max_ru = np.nan_to_num(np.asarray(grid.at_node[PORE_RATIO], dtype=float))
                return
            # only the flow's active window can change
            rs, cs = flow.active_window
            ru = np.nan_to_num(flow.window_view(PORE_RATIO))
            block = max_ru.reshape(grid.shape)[rs, cs]
            np.maximum(block, ru, out=block)

    track()
    fields = snapshot_fields(cfg, grid)
    run = cfg["run"]
    deposition = run["stop"] == "deposition"
    rec = run_coupled(
        flow,
        [c for k, c in comps.items() if k != "flow"],
        end_time=run["end_time"],
        output_times=output_times(cfg),
        kinetic_energy_fraction=run["kinetic_energy_fraction"] if deposition else None,
        quiet_duration=run["quiet_duration"],
        snapshot_fields=fields,
        georef=inputs.georef,
        progress=progress,
        on_step=track,
    )
    if max_ru is not None:
        grid.add_field(MAX_PORE_RATIO, max_ru, at="node", units="-", clobber=True)

    at = grid.at_node
    thr = cfg.get("runout.depth_threshold")
    area = grid.dx * grid.dy
    runout = runout_distance(grid, at["debris_flow__maximum_depth"], inputs.release_mask, thr,
                             inputs.thalweg)  # fmt: skip
    released = v_s0 + v_w0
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
        "setup_time_s": float(setup_s),
        "wall_time_s": float(rec.wall_time),
        "particle_steps": int(rec.particle_steps),
        "particle_steps_per_second": float(rec.particle_steps_per_second),
        "component_timings_s": {k: float(v) for k, v in flow.timings.items()},
        **inputs.notes,
    }
    comps = dict(comps, record=rec, inputs=inputs)
    return CaseResult(grid=grid, snapshots=rec.snapshots, summary=summary, components=comps)
