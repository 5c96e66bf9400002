"""Checkpoint and resume: a run killed between checkpoints goes on to bit-identical outputs."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import rasterio
import xarray as xr
from geoflow_fixtures import CONFIG, write_config

from landlab_geoflow import cli
from landlab_geoflow.checkpoint import CHECKPOINT, read_checkpoint
from landlab_geoflow.run_folder import GEOTIFFS
from landlab_geoflow.solver import integrator

# the tiny slope with every process component that keeps state (pore columns, the
# dewatering closure), long enough to kill between checkpoints
LONG = (
    CONFIG.replace("consolidation = false", "consolidation = true")
    .replace("dewatering = false", "dewatering = true")
    .replace('closure = "previous"', 'closure = "two_layer"')
    .replace("[material]\n", "[material]\ninitial_pore_pressure_ratio = 0.5\n")
    .replace('end_time = "3 s"', 'end_time = "60 s"')
    .replace('output_times = [0, "1.5 s", "3 s"]', 'output_interval = "7.5 s"')
)
CHECKPOINTED = LONG.replace("[run]\n", '[run]\ncheckpoint_interval = "2 s"\n')


def _main(capsys, *argv):
    rc = cli.main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def _arrays(folder: Path) -> dict:
    """Every output array of a run folder: the GeoTIFF bands and the snapshot variables."""
    out = {}
    for name in GEOTIFFS:
        if (folder / name).exists():
            with rasterio.open(folder / name) as src:
                out[name] = src.read(1)
    with xr.open_dataset(folder / "snapshots.nc") as ds:
        for k in ds.data_vars:
            out[f"snapshots.nc:{k}"] = ds[k].values.copy()
        out["snapshots.nc:time"] = ds.time.values.copy()
    return out


def _assert_identical(a: dict, b: dict):
    assert sorted(a) == sorted(b)
    for k in a:
        assert a[k].shape == b[k].shape, k
        assert np.array_equal(a[k], b[k], equal_nan=True), k


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run without checkpoints: its output arrays and results."""
    d = tmp_path_factory.mktemp("reference")
    out = d / "out"
    rc = cli.main(["run", str(write_config(d, LONG)), "--out", str(out)])
    assert rc == 0
    return _arrays(out), json.loads((out / "run.json").read_text())["results"]


def test_checkpoints_change_nothing_and_resume_in_process(tmp_path, capsys, reference):
    ref_arrays, ref_results = reference
    out = tmp_path / "out"
    rc, _, err = _main(capsys, "run", write_config(tmp_path, CHECKPOINTED), "--out", out)
    assert rc == 0, err
    # the finished folder is a normal run folder: the checkpoint is gone
    assert not (out / CHECKPOINT).exists()
    doc = json.loads((out / "run.json").read_text())
    assert doc["status"] == "finished"
    _assert_identical(_arrays(out), ref_arrays)
    assert doc["results"]["steps"] == ref_results["steps"]
    assert doc["results"]["runout_m"] == ref_results["runout_m"]


def _geoflow(*argv):
    """``geoflow`` in a process of its own (it loads the kernels from numba's cache)."""
    cmd = [sys.executable, "-m", "landlab_geoflow.cli", *map(str, argv), "--progress", "off"]
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)  # fmt: skip


def test_kill_between_checkpoints_then_resume(tmp_path):
    """kill -9 a run after its first checkpoint; ``--resume`` gives the same arrays.

    Every run here is a process of its own, after a warm-up run has put every kernel
    in numba's cache: results differ at round-off between kernels compiled in the
    running process and kernels loaded from the cache (docs/flow.md, Known gaps), and
    the interrupted and the resumed process both load them from the cache.
    """
    cfg = write_config(tmp_path, CHECKPOINTED)
    warm = _geoflow("run", cfg, "--out", tmp_path / "warm", "--set", 'run.end_time="4 s"',
                    "--set", 'run.output_interval="2 s"')  # fmt: skip
    assert warm.wait(timeout=300) == 0, warm.stderr.read()
    ref = _geoflow("run", write_config(tmp_path, LONG, "long.toml"), "--out", tmp_path / "ref")
    assert ref.wait(timeout=300) == 0, ref.stderr.read()
    out = tmp_path / "out"
    proc = _geoflow("run", cfg, "--out", out)
    t_killed = None
    deadline = time.monotonic() + 300
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                doc = json.loads((out / "run.json").read_text())
            except (OSError, ValueError):
                doc = None
            cp = doc.get("checkpoint") if doc and doc.get("status") == "running" else None
            if cp and cp["time_s"] >= 2.0:
                proc.send_signal(signal.SIGKILL)
                t_killed = cp["time_s"]
                break
            time.sleep(0.01)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=60)
    assert t_killed is not None, "the run ended before it was killed"
    assert proc.returncode == -signal.SIGKILL
    # the killed run's folder: a checkpoint and a run.json that says running
    assert (out / CHECKPOINT).exists()
    assert json.loads((out / "run.json").read_text())["status"] == "running"
    assert not list(out.glob("*.tif"))
    assert read_checkpoint(out).loop.t >= 2.0
    resumed = _geoflow("run", "--resume", out)
    assert resumed.wait(timeout=300) == 0, resumed.stderr.read()
    doc = json.loads((out / "run.json").read_text())
    ref_doc = json.loads((tmp_path / "ref" / "run.json").read_text())
    assert doc["status"] == "finished" and not (out / CHECKPOINT).exists()
    assert doc["results"]["resumed_from_time_s"][0] >= 2.0
    _assert_identical(_arrays(out), _arrays(tmp_path / "ref"))
    for key in ("steps", "end_time_s", "runout_m", "volume_balance_error", "max_speed_m_s"):
        assert doc["results"][key] == ref_doc["results"][key], key


def test_resume_refuses_bad_use(tmp_path, capsys):
    cfg = write_config(tmp_path, CHECKPOINTED)
    rc, _, err = _main(capsys, "run", cfg, "--resume", tmp_path)
    assert rc == 2 and err.count("\n") == 1 and "--resume" in err and "CONFIG" in err
    rc, _, err = _main(capsys, "run", "--resume", tmp_path / "nothing")
    assert rc == 2 and err.count("\n") == 1 and "no checkpoint.pkl" in err
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / CHECKPOINT).write_bytes(b"not a pickle")
    rc, _, err = _main(capsys, "run", "--resume", tmp_path / "junk")
    assert rc == 2 and err.count("\n") == 1 and "unreadable checkpoint" in err


def test_failed_run_keeps_its_last_checkpoint(tmp_path, capsys, monkeypatch, reference):
    original = integrator.VerletIntegrator.step
    count = {"n": 0}
    half = reference[1]["steps"] // 2

    def step(self, dt, d0):  # a blow-up half-way (well after the first checkpoint at 2 s)
        count["n"] += 1
        if self.state.s.size and count["n"] == half:
            self.state.s.vx[0] = np.nan
        return original(self, dt, d0)

    monkeypatch.setattr(integrator.VerletIntegrator, "step", step)
    out = tmp_path / "out"
    rc, _, err = _main(capsys, "run", write_config(tmp_path, CHECKPOINTED), "--out", out)
    assert rc == 3, err
    assert sorted(p.name for p in out.iterdir()) == sorted([CHECKPOINT, "run.json"])
    doc = json.loads((out / "run.json").read_text())
    assert doc["status"] == "failed" and doc["failure"]["quantity"] == "non-finite velocity"
    assert doc["outputs"] == [CHECKPOINT, "run.json"]
    assert 2.0 <= doc["checkpoint"]["time_s"] <= doc["failure"]["time_s"]
    assert read_checkpoint(out).loop.t == doc["checkpoint"]["time_s"]
    # resuming it fails again, the same way, and records it again (exit 3, not 1)
    count["n"] = int(read_checkpoint(out).loop.steps)
    rc, _, err = _main(capsys, "run", "--resume", out, "--progress", "off")
    assert rc == 3, err
    again = json.loads((out / "run.json").read_text())
    assert again["status"] == "failed" and again["failure"] == doc["failure"]
    assert (out / CHECKPOINT).exists()


def test_deposition_stop_resumes_identically(tmp_path):
    """The deposition rule's state (peak energies, quiet time) goes through a checkpoint."""
    from landlab_geoflow.config import load_config
    from landlab_geoflow.model_setup import resume_run, run_config

    text = CHECKPOINTED.replace("[run]\n", '[run]\nstop = "deposition"\nquiet_duration = "2 s"\n')
    cfg = load_config(write_config(tmp_path, text))
    full = run_config(cfg, checkpoint_dir=tmp_path / "cp", progress=False)
    assert full.summary["stop_reason"] == "deposition"
    last = read_checkpoint(tmp_path / "cp").loop
    assert last.t < full.summary["end_time_s"] and max(last.peak) > 0.0  # per phase
    again = resume_run(tmp_path / "cp", progress=False)
    for key in ("stop_reason", "end_time_s", "steps", "runout_m", "max_speed_m_s"):
        assert again.summary[key] == full.summary[key], key
    for name in ("debris_flow__maximum_depth", "debris_flow__arrival_time", "debris_flow__depth"):
        assert np.array_equal(again.grid.at_node[name], full.grid.at_node[name], equal_nan=True)
    assert again.snapshots.identical(full.snapshots)


def test_ctrl_c_keeps_a_checkpointed_folder_only_after_a_checkpoint(tmp_path, capsys, monkeypatch):
    from landlab_geoflow import model_setup

    original = model_setup.write_checkpoint

    def write_then_interrupt(*a, **k):
        original(*a, **k)
        raise KeyboardInterrupt

    cfg = write_config(tmp_path, CHECKPOINTED)
    monkeypatch.setattr(model_setup, "write_checkpoint", write_then_interrupt)
    out = tmp_path / "after"
    rc, _, err = _main(capsys, "run", cfg, "--out", out)
    assert rc == 130 and f"geoflow run --resume {out}" in err and err.count("\n") == 1
    assert (out / CHECKPOINT).exists()
    monkeypatch.undo()
    rc, _, err = _main(capsys, "run", "--resume", out, "--progress", "off")
    assert rc == 0, err

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(model_setup, "write_checkpoint", interrupt)
    out = tmp_path / "before"
    rc, _, err = _main(capsys, "run", cfg, "--out", out)
    assert rc == 130 and "no run folder written" in err
    assert not out.exists()


def test_entrainment_resumes_identically(tmp_path):
    """The eroded bed, the entrained tallies and the pending water go through a checkpoint."""
    from landlab_geoflow.config import load_config
    from landlab_geoflow.model_setup import resume_run, run_config

    text = CHECKPOINTED.replace('end_time = "60 s"', 'end_time = "8 s"') + (
        '\n[entrainment]\ngrowth_rate = "0.05 1/m"\nerodible_depth = "0.3 m"\ndeposit = true\n'
    )
    cfg = load_config(write_config(tmp_path, text))
    full = run_config(cfg, checkpoint_dir=tmp_path / "cp", progress=False)
    assert read_checkpoint(tmp_path / "cp").loop.t < full.summary["end_time_s"]
    again = resume_run(tmp_path / "cp", progress=False)
    for key in ("entrained_solid_volume_m3", "entrained_water_volume_m3",
                "deposited_solid_volume_m3", "volume_balance_error", "steps"):  # fmt: skip
        assert again.summary[key] == full.summary[key], key
    assert full.summary["entrained_solid_volume_m3"] > 0.0
    for name in ("topographic__elevation", "soil__depth", "debris_flow__erosion_depth",
                 "debris_flow_deposit__thickness", "debris_flow__maximum_depth"):  # fmt: skip
        assert np.array_equal(again.grid.at_node[name], full.grid.at_node[name]), name
