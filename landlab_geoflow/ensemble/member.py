"""One ensemble member, run on a worker: its config, its run and its run folder.

:func:`run_member` is what the scheduler sends to the workers. It loads the member's
run config (the ensemble's base with the overrides and the sampled values), runs it on
one numba thread (the workers are the parallelism) and writes its run folder
``DIR/runs/<key>/`` atomically, with the run folder's names (``maximum_depth.tif``, ...,
``run.json``). It never raises: a failure, a blow-up included, comes back as a record
with ``status = "failed"`` and the error's one line, and leaves a ``run.json`` saying so.

A member whose folder holds a finished ``run.json`` for the same key is
:func:`finished` and is not run again.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

__all__ = ["finished", "record_failure", "run_member"]

RUN_JSON = "run.json"


def finished(folder) -> dict | None:
    """The results of the finished run in ``folder`` (None if it has none)."""
    p = Path(folder) / RUN_JSON
    try:
        doc = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    if doc.get("status") != "finished":
        return None
    return doc.get("results")


def run_member(task: dict) -> dict:
    """Run one member (``task``: ``key``, ``folder``, ``base_config``, ``builtin``,
    ``overrides``); returns ``{"key", "status", "summary" | "error", "wall_s"}``."""
    from ..config import load_config, one_line
    from ..failures import FlowFailure
    from ..model_setup import run_config
    from ..run_folder import write_failed_run_folder, write_run_folder

    t0 = time.perf_counter()
    key, folder = task["key"], Path(task["folder"])
    cmd = ["landlab_geoflow.ensemble", task["ensemble"], key]
    out = {"key": key, "status": "failed"}
    try:
        cfg = load_config(task["base_config"], builtin=task["builtin"],
                          overrides=task["overrides"])  # fmt: skip
        cfg.name = key
        result = run_config(cfg, progress=False, threads=1)
        result.summary["ensemble_key"] = key
        write_run_folder(folder, result, cfg, result.components["inputs"].georef, command=cmd,
                         overwrite=True)  # fmt: skip
        out.update(status="finished", summary=result.summary)
    except FlowFailure as e:
        out["error"] = f"run failed: {one_line(e)}"
        ctx = getattr(e, "context", None)
        try:
            write_failed_run_folder(folder, e, ctx.cfg, ctx.inputs.georef, ctx.inputs.files,
                                    command=cmd, overwrite=True)  # fmt: skip
        except Exception:  # noqa: BLE001 - without its context, the short record
            record_failure(folder, key, out["error"])
    except Exception as e:  # noqa: BLE001 - one member's error must not stop the others
        out["error"] = f"{type(e).__name__}: {one_line(e)}"
        record_failure(folder, key, out["error"])
    out["wall_s"] = time.perf_counter() - t0
    return out


def record_failure(folder: Path, key: str, error: str):
    """A ``run.json`` saying the member failed, with its error (written atomically)."""
    import os

    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = folder / f".{RUN_JSON}.tmp"
        tmp.write_text(json.dumps({"status": "failed", "name": key, "error": error}, indent=1))
        os.replace(tmp, folder / RUN_JSON)
    except OSError:
        pass
