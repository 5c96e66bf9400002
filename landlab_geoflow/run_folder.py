"""The run folder: GeoTIFFs, netCDF snapshots, a PNG map and ``run.json``.

:func:`write_run_folder` writes everything into a fresh temporary folder
beside the target (``.NAME.partial-XXXX`` in the same parent) and renames it
into place only when every file is complete, so an error or Ctrl-C never
leaves a half-written run folder. Contents (see ``docs/cli.md``):

=================================== =================================================
``maximum_depth.tif``               running maximum of the flow depth (m)
``maximum_speed.tif``               running maximum of the speed (m/s)
``maximum_impact_pressure.tif``     running maximum of rho v^2 (Pa)
``maximum_pore_pressure_ratio.tif`` running maximum of r_u (only with consolidation)
``arrival_time.tif``                first time depth > arrival depth (s; nodata: never)
``deposit_solid_thickness.tif``     final vertical solid partial depth (m)
``deposit_water_thickness.tif``     final vertical water partial depth (m)
``erosion_depth.tif``               bed depth eroded (m; only with entrainment)
``deposit_thickness.tif``           deposit laid on the bed (m; entrainment.deposit)
``topography_after.tif``            the bed after erosion and deposit (m; same)
``snapshots.nc``                    node fields at the output times (x, y, time, CRS)
``map.png``                         hillshade, maximum depth, final deposit outline
``run.json``                        ``"status": "finished"``, resolved config, versions,
                                    input sha256, timings, results (``runout_m`` ...)
=================================== =================================================

A run that failed (:class:`~landlab_geoflow.failures.FlowFailure`) gets a folder with
``run.json`` (:func:`write_failed_run_folder`): ``"status": "failed"``, the failure
record and the figures up to it, and no raster, so it never looks finished; the last
good ``checkpoint.pkl`` stays beside it when the run wrote checkpoints. While a run
with checkpoints is under way its folder holds ``checkpoint.pkl`` and a ``run.json``
with ``"status": "running"`` (:mod:`~landlab_geoflow.checkpoint`); the finished (or
failed) run's folder replaces it.

GeoTIFFs are float32 with nodata -9999 on the DEM's grid and CRS.

Examples
--------
>>> sorted(GEOTIFFS)[:2]
['arrival_time.tif', 'deposit_solid_thickness.tif']
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import platform
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .checkpoint import CHECKPOINT, mark_running, running_record
from .plotting import write_map

__all__ = [
    "GEOTIFFS",
    "RUN_JSON_FORMAT",
    "prepare_checkpoint_folder",
    "summary_text",
    "write_failed_run_folder",
    "write_run_folder",
]

#: GeoTIFF file -> node field written into it.
GEOTIFFS = {
    "maximum_depth.tif": "debris_flow__maximum_depth",
    "maximum_speed.tif": "debris_flow__maximum_speed",
    "maximum_impact_pressure.tif": "debris_flow__maximum_impact_pressure",
    "maximum_pore_pressure_ratio.tif": "debris_flow__maximum_pore_pressure_ratio",
    "arrival_time.tif": "debris_flow__arrival_time",
    "deposit_solid_thickness.tif": "debris_flow__solid_depth",
    "deposit_water_thickness.tif": "debris_flow__water_depth",
    "erosion_depth.tif": "debris_flow__erosion_depth",
}
#: GeoTIFFs of runs with entrainment that laid their deposit on the bed.
DEPOSITED_GEOTIFFS = {
    "deposit_thickness.tif": "debris_flow_deposit__thickness",
    "topography_after.tif": "topographic__elevation",
}
NODATA = -9999.0
RUN_JSON_FORMAT = 2  # 2: with ``status`` (and ``failure`` for failed runs)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _versions():
    import landlab
    import numba

    from . import __version__

    return {
        "landlab_geoflow": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "landlab": landlab.__version__,
    }


def write_run_folder(out_dir, result, cfg, georef, *, command=None, overwrite=False):
    """Write the run folder of ``result`` atomically; return its path.

    Parameters
    ----------
    out_dir : str or path-like
        Target folder; must not exist (or be empty) unless ``overwrite``.
    result : CaseResult
        From :func:`landlab_geoflow.model_setup.run_config`.
    cfg : RunConfig
        The resolved config (copied into ``run.json``).
    georef : GeoReference
        The DEM's georeference (CRS and transform of every output).
    command : list of str, optional
        The command line, recorded in ``run.json``.
    overwrite : bool
        Replace an existing non-empty ``out_dir``.
    """
    from .terrain_io import write_geotiff, write_netcdf

    t0 = time.perf_counter()
    out_dir = Path(out_dir).resolve()
    with _staged(out_dir, overwrite) as tmp:
        grid = result.grid
        written = []
        out = cfg["output"]
        if out["geotiffs"]:
            tifs = dict(GEOTIFFS)
            if result.summary.get("deposited_to_bed"):
                tifs.update(DEPOSITED_GEOTIFFS)
            for fname, field in tifs.items():
                if field not in grid.at_node:
                    continue
                v = np.array(grid.at_node[field], dtype=np.float64)
                v[~np.isfinite(v)] = NODATA
                write_geotiff(grid, v, tmp / fname, georef, dtype="float32", nodata=NODATA)
                written.append(fname)
        if out["netcdf"]:
            ds = result.snapshots.copy()
            if "spatial_ref" in ds and "time" in ds["spatial_ref"].dims:
                # the concatenation of snapshots gives the CRS variable a time axis
                ds["spatial_ref"] = ds["spatial_ref"].isel(time=0, drop=True)
            ds.attrs.update(
                title=f"landlab_geoflow run {cfg.name}",
                source=f"landlab_geoflow {_versions()['landlab_geoflow']}",
                stop_reason=result.summary.get("stop_reason", ""),
            )
            write_netcdf(ds, tmp / "snapshots.nc")
            written.append("snapshots.nc")
        if out["map"]:
            write_map(grid, georef, tmp / "map.png", cfg.get("runout.depth_threshold"), cfg.name)
            written.append("map.png")
        inputs = result.components["inputs"].files if "inputs" in result.components else {}
        doc = _run_doc("finished", cfg, georef, command, inputs, result.summary,
                       time.perf_counter() - t0, written)  # fmt: skip
        _write_json(tmp, doc)
    return out_dir


def write_failed_run_folder(out_dir, failure, cfg, georef, inputs=None, *, command=None,
                            overwrite=False, keep_checkpoint=False):  # fmt: skip
    """Write the record of a failed run (``run.json`` only, ``"status": "failed"``).

    Parameters
    ----------
    out_dir : str or path-like
        Target folder (the rules of :func:`write_run_folder`).
    failure : FlowFailure
        The failure; its ``partial`` (set by
        :func:`landlab_geoflow.model_setup.run_config`) gives the figures up to it.
    cfg, georef, command, overwrite
        As for :func:`write_run_folder`; ``inputs`` the input files (role -> path, sha256).
    keep_checkpoint : bool
        The folder's ``checkpoint.pkl`` is this run's (it wrote checkpoints there, or
        was resumed from there): keep it beside the record, the last good state.
    """
    out_dir = Path(out_dir).resolve()
    with _staged(out_dir, overwrite) as tmp:
        written = []
        if keep_checkpoint and (out_dir / CHECKPOINT).is_file():  # its last good state
            try:  # a second name for the same file: the original stays until the install
                os.link(out_dir / CHECKPOINT, tmp / CHECKPOINT)
            except OSError:
                shutil.copy2(out_dir / CHECKPOINT, tmp / CHECKPOINT)
            written.append(CHECKPOINT)
        doc = _run_doc("failed", cfg, georef, command, inputs or {},
                       dict(getattr(failure, "partial", None) or {}), 0.0, written)  # fmt: skip
        doc["failure"] = failure.record()
        if written:
            doc["checkpoint"] = _previous_record(out_dir).get("checkpoint")
        _write_json(tmp, doc)
    return out_dir


def _previous_record(folder: Path) -> dict:
    """The ``run.json`` already in ``folder`` (empty if none or unreadable)."""
    try:
        doc = json.loads((folder / "run.json").read_text())
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


@contextlib.contextmanager
def _staged(out_dir: Path, overwrite: bool):
    """A temporary folder beside ``out_dir`` that replaces it when the block ends well
    and is removed when it does not. A folder of a run under way (its ``run.json``
    marked running: our own checkpoints) is replaced without ``overwrite``."""
    overwrite = overwrite or running_record(out_dir) is not None
    check_out_dir(out_dir, overwrite)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
    try:
        yield tmp
        _install(tmp, out_dir, overwrite)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _run_doc(status, cfg, georef, command, inputs, summary, write_s, written) -> dict:
    """The contents of ``run.json``."""
    s = summary
    return {
        "format": RUN_JSON_FORMAT,
        "status": status,
        "name": cfg.name,
        "created_utc": _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "command": list(command) if command is not None else list(sys.argv),
        "version": _versions()["landlab_geoflow"],
        "versions": _versions(),
        "crs": None if georef.crs is None else georef.crs.to_wkt(),
        "crs_epsg": None if georef.crs is None else georef.crs.to_epsg(),
        "config": cfg.to_dict(),
        "inputs": inputs,
        "timings": {
            "setup_s": s.get("setup_time_s"),
            "run_s": s.get("wall_time_s"),
            "write_s": write_s,
            "steps": s.get("steps"),
            "particle_steps": s.get("particle_steps"),
            "particle_steps_per_second": s.get("particle_steps_per_second"),
            "components_s": s.get("component_timings_s", {}),
        },
        "results": s,
        "outputs": written + ["run.json"],
    }


def _write_json(folder: Path, doc: dict):
    from .terrain_io import atomic_path

    with atomic_path(folder / "run.json") as p:
        p.write_text(json.dumps(_jsonable(doc), indent=2, sort_keys=False) + "\n")


def prepare_checkpoint_folder(out_dir, name) -> Path:
    """The run folder of a run that writes checkpoints, emptied and marked running
    (``run.json``; the caller has checked it with :func:`check_out_dir`: absent,
    empty, or to be overwritten), so that no other run takes it meanwhile."""
    out_dir = Path(out_dir).resolve()
    if out_dir.exists() and any(out_dir.iterdir()):
        shutil.rmtree(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    mark_running(out_dir, name)
    return out_dir


def check_out_dir(out_dir, overwrite=False):
    """Raise ``FileExistsError`` if ``out_dir`` holds files and ``overwrite`` is off."""
    out_dir = Path(out_dir)
    if out_dir.exists():
        if not out_dir.is_dir():
            raise FileExistsError(f"{out_dir}: exists and is not a folder")
        if any(out_dir.iterdir()) and not overwrite:
            raise FileExistsError(f"{out_dir}: run folder exists; use --overwrite to replace it")


def _install(tmp: Path, out_dir: Path, overwrite: bool):
    old = None
    if out_dir.exists():
        if any(out_dir.iterdir()):
            if not overwrite:
                raise FileExistsError(f"{out_dir}: appeared during the run; not replaced")
            old = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.old-", dir=out_dir.parent))
            os.replace(out_dir, old / "run")
        else:
            out_dir.rmdir()
    os.chmod(tmp, 0o755)
    os.replace(tmp, out_dir)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)


def summary_text(summary: dict, out_dir=None) -> str:
    """The one-screen end-of-run summary.

    Examples
    --------
    >>> print(summary_text({"name": "x", "runout_m": 12.5}).splitlines()[0])
    geoflow run x
    """
    g = summary.get

    def num(v, fmt):
        return "-" if v is None else format(v, fmt)

    lines = [f"geoflow run {g('name', '')}"]
    if "stop_reason" in summary:
        lines += [
            f"  stopped      {g('stop_reason')} at t = {num(g('end_time_s'), '.1f')} s "
            f"after {g('steps')} steps",
            f"  particles    {g('solid_particles')} solid, {g('water_particles')} water",
            "  volumes m3   solid / water",
            f"    released   {num(g('released_solid_volume_m3'), '12.1f')} / "
            f"{num(g('released_water_volume_m3'), '.1f')}",
            f"    in domain  {num(g('final_solid_volume_m3'), '12.1f')} / "
            f"{num(g('final_water_volume_m3'), '.1f')}",
            f"    outflow    {num(g('outflow_solid_volume_m3'), '12.1f')} / "
            f"{num(g('outflow_water_volume_m3'), '.1f')}",
        ]
        if g("drained_water_volume_m3"):
            lines.append(f"    drained    {'':>12} / {g('drained_water_volume_m3'):.1f} (screen)")
        lines += [
            f"    balance    {num(g('volume_balance_error'), '.2e')} (relative)",
        ]
    lines += [
        f"  runout       {num(g('runout_m'), '.1f')} m ({g('runout_method', '-')}, "
        f"depth > {num(g('runout_depth_threshold_m'), 'g')} m)",
    ]
    if "max_depth_m" in summary:
        ru = g("max_pore_pressure_ratio")
        lines += [
            f"  maxima       depth {g('max_depth_m'):.2f} m, speed {g('max_speed_m_s'):.2f} m/s,"
            f" impact {g('max_impact_pressure_pa') / 1e3:.1f} kPa"
            + ("" if ru is None else f", r_u {ru:.2f}"),
            f"  areas        inundated {g('inundated_area_m2') / 1e4:.2f} ha, deposit "
            f"{g('deposit_area_m2') / 1e4:.2f} ha",
            f"  wall time    {g('wall_time_s'):.1f} s run + {g('setup_time_s'):.1f} s setup, "
            f"{g('particle_steps_per_second'):.3g} particle-steps/s"
            + ("" if g("threads") is None else f", {g('threads')} threads"),
        ]
    if out_dir is not None:
        lines.append(f"  run folder   {out_dir}")
    return "\n".join(lines)
