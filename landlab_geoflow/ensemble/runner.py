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

from .aggregate import ExceedanceCounter, depth_statistics, read_raster
from .member import finished, run_member
from .skill import observed_impact, roc_auc, run_skill
from .spec import EnsembleSpec, member_key, threshold_label

__all__ = ["EnsembleResult", "run_ensemble"]

ENSEMBLE_JSON_FORMAT = 1
MAP_INTERVAL_S = 30.0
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
    if out.exists() and overwrite:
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
        raise FileExistsError(f"{out} exists and is not an ensemble folder; use --overwrite")
    (out / "runs").mkdir(parents=True, exist_ok=True)


def _write_atomic(path: Path, text: str):
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _write_csv(path: Path, rows: list, params: list):
    if not rows:
        return
    cols = ["round", "index", "key", "status", "attempts", "cached", *params,
            *SUMMARY_COLUMNS, "iou", "tpr", "fpr", "error"]  # fmt: skip
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
        w.writeheader()
        for r in sorted(rows, key=lambda r: (r["round"], r["index"])):
            w.writerow({k: r.get(k, "") for k in cols})
    os.replace(tmp, path)


class _Progress:
    """A bar over the members of a round (done, failed, running, ETA); off a terminal, none."""

    def __init__(self, total, desc, enabled):
        from tqdm.auto import tqdm

        on = sys.stderr.isatty() if enabled is None else enabled
        self.bar = tqdm(total=total, desc=desc, unit="run", disable=not on, file=sys.stderr,
                        dynamic_ncols=True)  # fmt: skip
        self.done = self.failed = 0

    def update(self, status, running):
        self.done += status == "finished"
        self.failed += status == "failed"
        self.bar.set_postfix(done=self.done, failed=self.failed, running=running, refresh=False)
        self.bar.update(1)

    def close(self):
        self.bar.close()


def _members(spec, round_, centre, out):
    """The round's tasks, one per distinct key (sample order kept)."""
    tasks, seen = [], set()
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


def _run_round(client, spec, tasks, member, on_done, progress, desc):
    """Run ``tasks`` (cached ones first); ``on_done(task, row)`` for each; the rows."""
    from distributed import as_completed

    rows, todo, pending = [], [], {}
    bar = _Progress(len(tasks), desc, progress)
    try:
        for t in tasks:
            res = finished(t["folder"])
            if res is not None and res.get("ensemble_key") == t["key"]:
                rows.append(_row(t, {"status": "finished", "summary": res}, 0, True))
                on_done(t, rows[-1])
                bar.update("finished", 0)
            else:
                todo.append(t)
        if not todo:
            return rows
        for t in todo:
            pending[client.submit(member, t, pure=False)] = (t, 1)
        ac = as_completed(list(pending))
        for fut in ac:
            t, attempt = pending.pop(fut)
            try:
                rec = fut.result()
            except Exception as e:  # noqa: BLE001 - a lost worker is that member's failure
                rec = {"key": t["key"], "status": "failed",
                       "error": f"{type(e).__name__}: {' '.join(str(e).split())}"}  # fmt: skip
            if rec["status"] != "finished" and attempt <= spec.retries:
                nxt = client.submit(member, t, pure=False)
                pending[nxt] = (t, attempt + 1)
                ac.add(nxt)
                continue
            rows.append(_row(t, rec, attempt, False))
            on_done(t, rows[-1])
            bar.update(rec["status"], len(pending))
    except BaseException:
        for fut in list(pending):
            fut.cancel()
        raise
    finally:
        bar.close()
    return rows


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
        Remove ``out`` first (else finished runs there are reused).
    progress : bool or None
        Progress bar on stderr (None: only on a terminal).
    refine : int, optional
        Refinement rounds (default: the file's ``refine.rounds``).
    member : callable
        What runs one member (default :func:`~landlab_geoflow.ensemble.member.run_member`).
    """
    t0 = time.perf_counter()
    out = Path(out if out is not None else Path("ensembles") / spec.name).resolve()
    _prepare_out(spec, out, overwrite)
    rounds = spec.refine_rounds if refine is None else int(refine)
    if rounds and spec.observed is None:
        raise ValueError("refinement needs an [observed] event in the ensemble file")
    params = [p.key for p in spec.parameters]
    thresholds = {f: list(v) for f, v in spec.thresholds.items()}
    obs = spec.observed
    if obs is not None and obs.field_threshold not in thresholds[obs.field]:
        thresholds[obs.field] = sorted(thresholds[obs.field] + [obs.field_threshold])
    counter = ExceedanceCounter(thresholds)
    prob_dir = out / "probability"
    state = {"last_maps": 0.0, "impact": None}
    all_rows: list = []
    record = {"format": ENSEMBLE_JSON_FORMAT, "status": "running", "fingerprint":
              spec.fingerprint(), "ensemble": spec.to_dict(), "versions": _versions()}  # fmt: skip
    _write_atomic(out / "ensemble.json", json.dumps(record, indent=1, default=str))

    def score(row):
        if obs is None or row["status"] != "finished":
            return
        if state["impact"] is None:
            state["impact"] = observed_impact(obs, counter.profile or _profile(out, row["key"]))
        row.update(run_skill(out / "runs" / row["key"], obs, state["impact"]))

    def on_done(task, row):
        if row["status"] == "finished":
            if task["round"] == 0:
                counter.add(task["folder"])
                if time.perf_counter() - state["last_maps"] > MAP_INTERVAL_S:
                    counter.write(prob_dir, threshold_label)
                    state["last_maps"] = time.perf_counter()
            score(row)
        _write_csv(out / "ensemble.csv", all_rows + [row], params)

    client, cluster = _client(workers, scheduler)
    n_workers = len(client.scheduler_info()["workers"])
    maps, best, auc = [], None, None
    try:
        rows0 = _run_round(client, spec, _members(spec, 0, None, out), member, on_done,
                           progress, f"{spec.name}")  # fmt: skip
        all_rows.extend(rows0)
        maps = counter.write(prob_dir, threshold_label)
        ok = [r for r in sorted(rows0, key=lambda r: r["index"]) if r["status"] == "finished"]
        maps += depth_statistics([out / "runs" / r["key"] for r in ok], prob_dir)
        if obs is not None and ok:
            prob = counter.probability(obs.field, obs.field_threshold)
            auc = roc_auc(prob, state["impact"], np.isfinite(prob))
        best = _best(all_rows)
        for r in range(1, rounds + 1):
            if best is None:
                break
            centre = {k: best[k] for k in params}
            rows = _run_round(client, spec, _members(spec, r, centre, out), member, on_done,
                              progress, f"{spec.name} round {r}")  # fmt: skip
            all_rows.extend(rows)
            best = _best(all_rows)
        if counter.members:
            maps.append(_png(spec, counter, out, state["impact"]))
    except BaseException:
        record["status"] = "interrupted"
        _write_csv(out / "ensemble.csv", all_rows, params)
        _write_atomic(out / "ensemble.json", json.dumps(record, indent=1, default=str))
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    _write_csv(out / "ensemble.csv", all_rows, params)
    wall = time.perf_counter() - t0
    done = [r for r in all_rows if r["status"] == "finished"]
    record.update(
        status="finished", workers=n_workers, scheduler=scheduler or "local",
        members=len(all_rows), finished=len(done), failed=len(all_rows) - len(done),
        runs_in_maps=counter.members, maps=[str(p.relative_to(out)) for p in maps],
        samples=[{"round": r["round"], "index": r["index"], "key": r["key"],
                  "values": {k: r[k] for k in params}} for r in all_rows],
        timings={"wall_s": wall, "mean_run_s": float(np.mean([float(r["wall_time_s"])
                                                              for r in done])) if done else None},
        calibration=None if obs is None else {"best": best, "roc_auc": auc,
                                              "score": "iou", "rounds": rounds},
    )  # fmt: skip
    _write_atomic(out / "ensemble.json", json.dumps(record, indent=1, default=str))
    return EnsembleResult(out, all_rows, maps, n_workers, wall, best, auc, record)


def _profile(out, key):
    return read_raster(out / "runs" / key / "maximum_depth.tif")[1]


def _best(rows):
    scored = [r for r in rows if r["status"] == "finished" and r.get("iou") is not None
              and "iou" in r]  # fmt: skip
    if not scored:
        return None
    return dict(max(scored, key=lambda r: (r["iou"], -r["round"], -r["index"])))


def _png(spec, counter, out, impact):
    """``probability.png``: the middle depth threshold's map over the DEM's hillshade."""
    from landlab import NodeStatus

    from ..model_inputs import prepare_inputs
    from ..plotting import write_probability_map

    inputs = prepare_inputs(spec.load_member({}))
    g = inputs.grid
    z = np.array(g.at_node["topographic__elevation"], float)
    z[g.status_at_node == NodeStatus.CLOSED] = np.nan
    z = np.flipud(z.reshape(g.shape))
    vals = counter.thresholds["maximum_depth"]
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
