"""Checkpoints of a run: the complete state in the run folder, and reading it back.

With ``[run] checkpoint_interval``, ``geoflow run`` writes ``checkpoint.pkl`` into the
run folder after the first step at or beyond every multiple of the interval: a pickle
of the run's whole context (config, inputs, the components with their particles,
pore columns, node fields, running maxima and arrival times, and the driver's loop
with its clocks, history, snapshots and stop rule), and beside it a ``run.json`` with
``"status": "running"`` and the checkpoint's time, so that the folder never looks
finished. Both are written atomically (a temporary file renamed into place), so a
run killed at any moment leaves the previous checkpoint intact. ``geoflow run
--resume DIR`` unpickles it and goes on; the steps taken are those of the run without
the stop, so every output array is bit-identical to the uninterrupted run's.

A checkpoint is a Python pickle: resume only run folders you wrote yourself, with the
same version of landlab_geoflow (the version is checked).

Examples
--------
>>> import tempfile
>>> from pathlib import Path
>>> d = Path(tempfile.mkdtemp())
>>> write_checkpoint(d, {"state": [1, 2, 3]}, time=1.5, name="demo")
>>> read_checkpoint(d)["state"], running_record(d)["checkpoint"]["time_s"]
([1, 2, 3], 1.5)
"""

from __future__ import annotations

import json
import os
import pickle
from pathlib import Path

__all__ = [
    "CHECKPOINT",
    "CheckpointError",
    "mark_running",
    "read_checkpoint",
    "running_record",
    "write_checkpoint",
]

CHECKPOINT = "checkpoint.pkl"
_FORMAT = 2  # 2: the deposition rule keeps a peak per phase


class CheckpointError(ValueError):
    """A folder without a usable checkpoint (message: one line naming the folder)."""


def _version():
    from . import __version__

    return __version__


def _atomic_write(path: Path, write) -> int:
    """``write(f)`` into a temporary file beside ``path``, renamed into place; bytes."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
            size = f.tell()
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return size


def write_checkpoint(folder, context, *, time, name, step=None):
    """Pickle ``context`` into ``folder/checkpoint.pkl`` and mark the folder running.

    ``time`` (s) and ``step`` are those of the state pickled; ``name`` the run's.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    doc = {"format": _FORMAT, "version": _version(), "context": context}
    proto = pickle.HIGHEST_PROTOCOL
    size = _atomic_write(folder / CHECKPOINT, lambda f: pickle.dump(doc, f, protocol=proto))
    mark_running(folder, name, {"file": CHECKPOINT, "time_s": float(time), "step": step,
                                "bytes": size})  # fmt: skip


def mark_running(folder, name, checkpoint=None):
    """Write ``folder/run.json`` saying a run is under way there (``checkpoint``: the
    last one written, None before the first)."""
    folder = Path(folder)
    rec = {"status": "running", "name": name, "version": _version(), "checkpoint": checkpoint,
           "resume": f"geoflow run --resume {folder}"}  # fmt: skip
    text = (json.dumps(rec, indent=2) + "\n").encode()
    _atomic_write(folder / "run.json", lambda f: f.write(text))


def running_record(folder) -> dict | None:
    """The ``run.json`` of ``folder`` if it marks a run in progress (else None)."""
    p = Path(folder) / "run.json"
    try:
        doc = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) and doc.get("status") == "running" else None


def read_checkpoint(folder):
    """The context pickled by :func:`write_checkpoint` in ``folder``.

    Raises :class:`CheckpointError` when there is none, it cannot be read, or another
    version of landlab_geoflow wrote it.
    """
    folder = Path(folder)
    p = folder / CHECKPOINT
    if not p.is_file():
        raise CheckpointError(f"{folder}: no {CHECKPOINT} (run with [run] checkpoint_interval "
                              "to write checkpoints)")  # fmt: skip
    try:
        with open(p, "rb") as f:
            doc = pickle.load(f)
    except Exception as e:  # noqa: BLE001 - any unpickling error means an unusable file
        raise CheckpointError(f"{p}: unreadable checkpoint ({type(e).__name__})") from None
    if not isinstance(doc, dict) or doc.get("format") != _FORMAT or "context" not in doc:
        raise CheckpointError(f"{p}: not a landlab_geoflow checkpoint")
    if doc.get("version") != _version():
        raise CheckpointError(f"{p}: written by landlab_geoflow {doc.get('version')}, "
                              f"this is {_version()}")  # fmt: skip
    return doc["context"]
