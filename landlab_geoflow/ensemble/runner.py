"""Running an ensemble on dask.distributed (docs/ensembles.md).

:func:`run_ensemble` samples the members, skips those whose run folder
``DIR/runs/<key>/`` already holds a finished run, sends the others to a dask cluster
(a ``LocalCluster`` of one-thread worker processes by default, or the scheduler at
``scheduler``: the same code on dask-jobqueue or Kubernetes, with ``DIR`` on a file
system the workers share), retries a failing member ``retries`` times and records it
with its error if it still fails, while the others go on. As members finish it
counts the exceedances (:mod:`~landlab_geoflow.ensemble.aggregate`), rewrites
``ensemble.csv`` and, at most every ``MAP_INTERVAL_S``, the probability maps. At the
end of the first round it writes the depth statistics, the PNG and ``ensemble.json``;
with an ``[observed]`` event it scores every run (:mod:`~landlab_geoflow.ensemble.skill`)
and runs the refinement rounds around the best one.

Ctrl-C stops the cluster and keeps every finished run: the same command goes on.
"""

from __future__ import annotations

import csv
import json
import logging
import os
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..config import one_line
from .aggregate import ExceedanceCounter, depth_statistics, read_raster
from .member import finished, record_failure, run_member
from .skill import observed_impact, roc_auc, run_skill
from .spec import EnsembleSpec, member_key, threshold_label

__all__ = ["EnsembleResult", "run_ensemble"]

ENSEMBLE_JSON_FORMAT = 1
MAP_INTERVAL_S = 30.0
CSV_INTERVAL_S = 2.0
SUMMARY_COLUMNS = (
    "runout_m", "released_solid_volume_m3", "released_water_volume_m3", "final_solid_volume_m3",
    "final_water_volume_m3", "outflow_solid_volume_m3", "outflow_water_volume_m3",
    "max_depth_m", "max_speed_m_s", "max_impact_pressure_pa", "steps", "wall_time_s",
)  # fmt: skip


@dataclass
class EnsembleResult:
    """What :func:`run_ensemble` did: the rows of ``ensemble.csv``, the maps written,
    the best run of a calibration and the ROC AUC of its probability map."""

    out: Path
    rows: list
    maps: list
    workers: int
    wall_s: float
    best: dict | None = None
    roc_auc: float | None = None
    record: dict = field(default_factory=dict)

    def probability(self, label: str) -> np.ndarray:
        """The probability map ``probability/<label>.tif`` (north-first, NaN off the DEM)."""
        return read_raster(self.out / "probability" / f"{label}.tif")[0]


def _client(workers, scheduler):
    from distributed import Client, LocalCluster

    if scheduler is not None:
        return Client(scheduler), None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
        silence_logs=logging.ERROR, env={"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"},
    )  # fmt: skip
    return Client(cluster), cluster


def _prepare_out(spec: EnsembleSpec, out: Path, overwrite: bool):
    doc = out / "ensemble.json"
    mine = doc.is_file() or (out.is_dir() and not any(out.iterdir()))
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"{out} is a file")
    if out.exists() and overwrite:
        if not mine:  # --overwrite removes an ensemble folder, never anything else
            raise FileExistsError(f"{out} is not an ensemble folder (no ensemble.json); "
                                  "--overwrite removes ensemble folders only")  # fmt: skip
        shutil.rmtree(out)
    elif doc.is_file():
        try:
            old = json.loads(doc.read_text()).get("fingerprint")
        except ValueError:
            old = None
        if old != spec.fingerprint():
            raise FileExistsError(
                f"{out} holds another ensemble (a different base, sampling, "
                "parameters or overrides); use --overwrite or another --out"
            )
    elif out.exists() and any(p for p in out.iterdir() if p.name != "runs"):
        raise FileExistsError(f"{out} exists and is not an ensemble folder; give another --out")
    (out / "runs").mkdir(parents=True, exist_ok=True)


def _write_atomic(path: Path, text: str):
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _ordered(rows):
    return sorted(rows, key=lambda r: (r["round"], r["index"]))


def _write_csv(path: Path, rows: list, params: list):
    cols = ["round", "index", "key", "status", "attempts", "cached", *params,
            *SUMMARY_COLUMNS, "iou", "tpr", "fpr", "error"]  # fmt: skip
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in _ordered(rows):
            w.writerow({k: r.get(k, "") for k in cols})
    os.replace(tmp, path)


class _Progress:
    """A bar over the members of a round (done, failed, running, queued, ETA); off a
    terminal, none."""

    def __init__(self, total, desc, enabled, workers):
        from tqdm import tqdm

        on = sys.stderr.isatty() if enabled is None else enabled
        self.bar = tqdm(total=total, desc=desc, unit="run", disable=not on, file=sys.stderr,
                        dynamic_ncols=True)  # fmt: skip
        self.done = self.failed = 0
        self.workers = workers

    def update(self, status, pending):
        self.done += status == "finished"
        self.failed += status == "failed"
        running = min(pending, self.workers)
        self.bar.set_postfix(done=self.done, failed=self.failed, running=running,
                             queued=pending - running, refresh=False)  # fmt: skip
        self.bar.update(1)

    def close(self):
        self.bar.close()


def _members(spec, round_, centre, out, seen):
    """The round's tasks, one per key not in ``seen`` (sample order kept; ``seen`` grows)."""
    tasks = []
    for i, values in enumerate(spec.samples(round_, centre)):
        cfg = spec.load_member(values)
        key = member_key(cfg)
        if key in seen:
            continue
        seen.add(key)
        tasks.append({
            "round": round_, "index": i, "key": key, "values": values,
            "folder": str(out / "runs" / key), "base_config": str(spec.base_config),
            "builtin": spec.builtin, "overrides": spec.member_overrides(values),
            "ensemble": spec.name,
        })  # fmt: skip
    return tasks


def _row(task, rec, attempts, cached):
    row = {"round": task["round"], "index": task["index"], "key": task["key"],
           "status": rec["status"], "attempts": attempts, "cached": cached,
           **task["values"], "error": rec.get("error", "")}  # fmt: skip
    s = rec.get("summary") or {}
    row.update({k: s.get(k, "") for k in SUMMARY_COLUMNS})
    return row


def _run_round(client, spec, tasks, member, on_done, progress, desc, workers):
    """Run ``tasks`` (finished ones are taken from disk); ``on_done(task, row)`` for each."""
    from distributed import as_completed

    todo, pending = [], {}
    bar = _Progress(len(tasks), desc, progress, workers)
    try:
        for t in tasks:
            res = finished(t["folder"])
            if res is not None and res.get("ensemble_key") == t["key"]:
                on_done(t, _row(t, {"status": "finished", "summary": res}, 0, True))
                bar.update("finished", 0)
            else:
                todo.append(t)
        for t in todo:
            pending[client.submit(member, t, pure=False)] = (t, 1)
        ac = as_completed(list(pending))
        for fut in ac:
            t, attempt = pending.pop(fut)
            try:
                rec = fut.result()
            except Exception as e:  # noqa: BLE001 - a lost worker is that member's failure
                rec = {"key": t["key"], "status": "failed",
                       "error": f"{type(e).__name__}: {one_line(e)}"}  # fmt: skip
            if rec["status"] != "finished" and attempt <= spec.retries:
                nxt = client.submit(member, t, pure=False)
                pending[nxt] = (t, attempt + 1)
                ac.add(nxt)
                continue
            if rec["status"] != "finished" and not (Path(t["folder"]) / "run.json").is_file():
                # no record from the member itself (it raised, or its worker was lost)
                record_failure(Path(t["folder"]), t["key"], rec["error"])
            on_done(t, _row(t, rec, attempt, False))
            bar.update(rec["status"], len(pending))
    except BaseException:
        for fut in list(pending):
            fut.cancel()
        raise
    finally:
        bar.close()


def _observed_on_grid(spec: EnsembleSpec):
    """The observed impact on the base run's grid, and that run's inputs (ConfigError if
    the observed raster is on another grid: found before anything runs)."""
    from ..config import ConfigError
    from ..model_inputs import prepare_inputs

    inputs = prepare_inputs(spec.load_member({}))
    if "dem_window" in inputs.notes:  # members would choose (and grow) their own windows
        raise ConfigError(
            f"{spec.path}: base: its DEM is read over a window that each member would grow on "
            "its own (dem.window); ensembles need one grid for every member: give [dem] bounds "
            "or dem.window = 'full' in the base config"
        )
    geo = inputs.georef
    profile = {"height": geo.shape[0], "width": geo.shape[1], "transform": geo.transform}
    impact = None
    if spec.observed is not None:
        try:
            impact = observed_impact(spec.observed, profile)
        except (ValueError, OSError) as e:
            where = f"{spec.path}: observed.{spec.observed.kind}"
            raise ConfigError(f"{where}: {one_line(e)}") from None
    return impact, inputs


def run_ensemble(spec: EnsembleSpec, out=None, *, workers=None, scheduler=None, overwrite=False,
                 progress=None, refine=None, member=run_member) -> EnsembleResult:  # fmt: skip
    """Run the ensemble ``spec`` into ``out`` (default ``ensembles/NAME``); module docstring.

    Parameters
    ----------
    workers : int, optional
        Worker processes of the local cluster (default: the cores).
    scheduler : str, optional
        Address of a running dask scheduler to use instead of a local cluster.
    overwrite : bool
        Remove the ensemble folder ``out`` first (else finished runs there are reused).
    progress : bool or None
        Progress bar on stderr (None: only on a terminal).
    refine : int, optional
        Refinement rounds (default: the file's ``refine.rounds``).
    member : callable
        What runs one member (default :func:`~landlab_geoflow.ensemble.member.run_member`).

    Raises
    ------
    ConfigError
        An observed raster on another grid than the runs' (before anything is written).
    FileExistsError
        ``out`` holds another ensemble, or is not an ensemble folder.
    """
    t0 = time.perf_counter()
    out = Path(out if out is not None else Path("ensembles") / spec.name).resolve()
    rounds = spec.refine_rounds if refine is None else int(refine)
    if rounds and spec.observed is None:
        raise ValueError("refinement needs an [observed] event in the ensemble file")
    impact, inputs = _observed_on_grid(spec)
    params = [p.key for p in spec.parameters]
    thresholds = {f: list(v) for f, v in spec.thresholds.items()}
    obs = spec.observed
    if obs is not None and obs.field_threshold not in thresholds[obs.field]:
        thresholds[obs.field] = sorted(thresholds[obs.field] + [obs.field_threshold])
    client, cluster = _client(workers, scheduler)
    try:
        _prepare_out(spec, out, overwrite)
    except BaseException:
        client.close()
        if cluster is not None:
            cluster.close()
        raise
    counter = ExceedanceCounter(thresholds)
    prob_dir = out / "probability"
    clock = {"maps": 0.0, "csv": 0.0}
    rows: list = []
    record = {"format": ENSEMBLE_JSON_FORMAT, "status": "running", "fingerprint":
              spec.fingerprint(), "ensemble": spec.to_dict(), "versions": _versions()}  # fmt: skip
    _write_atomic(out / "ensemble.json", json.dumps(record, indent=1, default=str))

    def on_done(task, row):
        if row["status"] == "finished":
            try:  # a member whose rasters cannot be read is that member's failure
                folder = Path(task["folder"])
                skill = None if obs is None else run_skill(folder, obs, impact)
                if task["round"] == 0:
                    counter.add(folder)
                row.update(skill or {})
            except (OSError, ValueError) as e:
                row.update(status="failed", error=f"aggregation: {one_line(e)}")
        rows.append(row)
        now = time.perf_counter()
        if task["round"] == 0 and now - clock["maps"] > MAP_INTERVAL_S and counter.members:
            counter.write(prob_dir, threshold_label)
            clock["maps"] = now
        if now - clock["csv"] > CSV_INTERVAL_S:
            _write_csv(out / "ensemble.csv", rows, params)
            clock["csv"] = now

    n_workers = len(client.scheduler_info()["workers"])
    maps, best, auc, seen = [], None, None, set()
    try:
        _run_round(client, spec, _members(spec, 0, None, out, seen), member, on_done, progress,
                   spec.name, n_workers)  # fmt: skip
        maps = counter.write(prob_dir, threshold_label)
        ok = [r for r in _ordered(rows) if r["status"] == "finished"]
        maps += depth_statistics([out / "runs" / r["key"] for r in ok], prob_dir)
        if obs is not None and ok:
            prob = counter.probability(obs.field, obs.field_threshold)
            auc = roc_auc(prob, impact, np.isfinite(prob))
        best = _best(rows)
        for r in range(1, rounds + 1):
            if best is None:
                break
            centre = {k: best[k] for k in params}
            _run_round(client, spec, _members(spec, r, centre, out, seen), member, on_done,
                       progress, f"{spec.name} round {r}", n_workers)  # fmt: skip
            best = _best(rows)
        if counter.members:
            maps.append(_png(spec, counter, out, impact, inputs))
    except BaseException:
        record["status"] = "interrupted"
        _write_csv(out / "ensemble.csv", rows, params)
        _write_atomic(out / "ensemble.json", json.dumps(record, indent=1, default=str))
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    rows = _ordered(rows)
    _write_csv(out / "ensemble.csv", rows, params)
    wall = time.perf_counter() - t0
    done = [r for r in rows if r["status"] == "finished"]
    run_s = [float(r["wall_time_s"]) for r in done if r.get("wall_time_s") not in ("", None)]
    record.update(
        status="finished", workers=n_workers, scheduler=scheduler or "local",
        members=len(rows), finished=len(done), failed=len(rows) - len(done),
        runs_in_maps=counter.members, maps=[str(p.relative_to(out)) for p in maps],
        samples=[{"round": r["round"], "index": r["index"], "key": r["key"],
                  "values": {k: r[k] for k in params}} for r in rows],
        timings={"wall_s": wall, "mean_run_s": float(np.mean(run_s)) if run_s else None},
        calibration=None if obs is None else {"best": best, "roc_auc": auc,
                                              "score": "iou", "rounds": rounds},
    )  # fmt: skip
    _write_atomic(out / "ensemble.json", json.dumps(record, indent=1, default=str))
    return EnsembleResult(out, rows, maps, n_workers, wall, best, auc, record)


def _best(rows):
    scored = [r for r in rows if r["status"] == "finished" and "iou" in r]
    if not scored:
        return None
    return dict(max(scored, key=lambda r: (r["iou"], -r["round"], -r["index"])))


def _png(spec, counter, out, impact, inputs):
    """``probability.png``: the middle depth threshold's map over the DEM's hillshade."""
    from landlab import NodeStatus

    from ..plotting import write_probability_map

    g = inputs.grid
    z = np.array(g.at_node["topographic__elevation"], float)
    z[g.status_at_node == NodeStatus.CLOSED] = np.nan
    z = np.flipud(z.reshape(g.shape))
    vals = spec.thresholds["maximum_depth"]
    t = vals[len(vals) // 2]
    prob = counter.probability("maximum_depth", t)
    title = (f"{spec.name}: P(maximum depth > {t:g} m), {counter.members} runs"
             + ("; blue: observed" if impact is not None else ""))  # fmt: skip
    return write_probability_map(z, prob, counter.profile["transform"], out / "probability.png",
                                 title, impact)  # fmt: skip


def _versions():
    import dask
    import distributed

    from ..run_folder import _versions as run_versions

    return dict(run_versions(), dask=dask.__version__, distributed=distributed.__version__)
