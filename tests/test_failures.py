"""Blow-ups and bad states stop a run at once, with one clear line and a failed run record."""

from __future__ import annotations

import json

import numpy as np
import pytest
from geoflow_fixtures import CONFIG, write_config
from landlab import RasterModelGrid

from landlab_geoflow import SPHTwoPhaseFlow, cli
from landlab_geoflow.driver import run_coupled
from landlab_geoflow.failures import BALANCE_TOL, FlowFailure, check_balance
from landlab_geoflow.solver import integrator, stage


def _block_flow():
    """A 1 m solid-water block on a flat 12 x 20 grid with open edges."""
    g = RasterModelGrid((12, 20))
    g.add_zeros("topographic__elevation", at="node")
    for name, h in (("solid", 0.6), ("water", 0.4)):
        f = g.add_zeros(f"debris_flow__release_{name}_thickness", at="node")
        f[(g.x_of_node > 3) & (g.x_of_node < 8) & (g.y_of_node > 3) & (g.y_of_node < 8)] = h
    return SPHTwoPhaseFlow(g, basal_friction_angle=20.0, terminal_velocity=1.0)


def _poison_after(monkeypatch, calls, key="s", index=3):
    """Make the velocity of one particle NaN at the start of Verlet step ``calls``."""
    original = integrator.VerletIntegrator.step
    count = {"n": 0}
    target = {}

    def step(self, dt, d0):
        count["n"] += 1
        if count["n"] == calls:
            p = self.state.phase(key)
            target.update(id=int((self.state.sid if key == "s" else self.state.wid)[index]),
                          x=float(p.x[index]), y=float(p.y[index]))  # fmt: skip
            p.vx[index] = np.nan
        return original(self, dt, d0)

    monkeypatch.setattr(integrator.VerletIntegrator, "step", step)
    return target


def test_nonfinite_velocity_stops_the_flow_and_is_not_outflow(monkeypatch):
    flow = _block_flow()
    target = _poison_after(monkeypatch, 4, key="s", index=5)
    with pytest.raises(FlowFailure) as info:
        for _ in range(10):
            flow.run_one_step(0.05)
    e = info.value
    assert e.quantity == "non-finite velocity" and e.phase == "solid"
    assert e.particle_id == target["id"]
    assert e.position == pytest.approx((target["x"], target["y"]))
    assert 0.15 < e.time <= 0.2 + 1e-12  # the fourth step ends in (0.15, 0.2] s
    line = str(e)
    assert "\n" not in line and f"solid particle {target['id']} at (" in line
    assert line.startswith(f"t = {e.time:.6g} s: ")
    # the NaN particle did not leave through the open edges as outflow
    assert flow.outflow_water_volume == 0.0 and flow.outflow_solid_volume == 0.0
    assert flow.water_particles.size == flow.solid_particles.size


def test_nonfinite_acceleration_is_named(monkeypatch):
    flow = _block_flow()
    original = stage.momentum_sum
    count = {"n": 0}

    def momentum_sum(*args):
        count["n"] += 1
        ax, ay, umax = original(*args)
        if count["n"] >= 5:  # the solids of the third evaluation after the first
            ax = ax.copy()
            ax[2] = np.inf
        return ax, ay, umax

    monkeypatch.setattr(stage, "momentum_sum", momentum_sum)
    with pytest.raises(FlowFailure) as info:
        for _ in range(10):
            flow.run_one_step(0.05)
    e = info.value
    assert e.quantity == "non-finite acceleration" and e.phase == "solid"
    assert not np.isfinite(e.value) and np.all(np.isfinite(e.position))
    assert e.particle_id == 2 and count["n"] == 6  # caught in that evaluation, not later


class _Leak:
    """A process component that loses solid volume without accounting for it."""

    def __init__(self, flow, at_call, fraction):
        self.flow, self.at_call, self.fraction, self.calls = flow, at_call, fraction, 0

    def run_one_step(self, dt):
        self.calls += 1
        if self.calls == self.at_call:
            self.flow._state.s.volume[0] *= 1.0 - self.fraction


def test_volume_balance_is_checked_every_step():
    flow = _block_flow()
    v_particle, v_total = float(flow.solid_particles.volume[0]), flow.solid_volume
    with pytest.raises(FlowFailure) as info:
        run_coupled(flow, [_Leak(flow, 3, 1e-6)], end_time=2.0, progress=False)
    e = info.value
    assert e.step == 3 and e.phase == "solid" and "solid volume balance" in e.quantity
    assert e.value == pytest.approx(-1e-6 * v_particle / v_total, rel=1e-6)
    assert str(e).startswith(f"t = {e.time:.6g} s, step 3: solid volume balance off by")
    # round-off is not a failure; the tolerance is far above it and far below a real leak
    check_balance("water", 1.0, 1.0 - 0.5 * BALANCE_TOL, 0.0)
    with pytest.raises(FlowFailure):
        check_balance("water", 1.0, 1.0 - 2.0 * BALANCE_TOL, 0.0)
    with pytest.raises(FlowFailure):
        check_balance("water", 1.0, float("nan"), 0.0)


class _Blower:
    """A process component whose own state blows up at its third step."""

    def __init__(self):
        self.calls = 0

    def run_one_step(self, dt):
        self.calls += 1
        if self.calls == 3:
            raise FlowFailure("non-finite pore pressure", phase="solid", particle_id=7)


def test_failure_of_a_process_gets_the_time_and_step():
    flow = _block_flow()
    with pytest.raises(FlowFailure) as info:
        run_coupled(flow, [_Blower()], end_time=2.0, progress=False)
    e = info.value
    assert e.step == 3 and e.time == pytest.approx(flow.elapsed_time)
    assert str(e).startswith(f"t = {e.time:.6g} s, step 3: solid particle 7: non-finite pore")


def test_run_without_failure_balances():
    flow = _block_flow()
    rec = run_coupled(flow, [_Leak(flow, 10**9, 0.5)], end_time=0.5, progress=False)
    assert rec.stop_reason == "end_time" and rec.steps > 0


def test_cli_blow_up_exit_3_with_failed_record(tmp_path, capsys, monkeypatch):
    _poison_after(monkeypatch, 6)
    cfg = write_config(tmp_path, CONFIG)
    out = tmp_path / "runs" / "tiny"
    rc = cli.main(["run", str(cfg), "--out", str(out)])
    stdout, err = capsys.readouterr()
    assert rc == 3, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err
    assert lines[0].startswith("geoflow: run failed: t = ")
    assert "step 6: solid particle 3 at (" in lines[0] and "non-finite velocity" in lines[0]
    assert str(out / "run.json") in lines[0]
    # the folder holds the record only: nothing in it looks like a finished run
    assert sorted(p.name for p in out.iterdir()) == ["run.json"]
    assert not [p for p in out.parent.iterdir() if ".partial-" in p.name]
    doc = json.loads((out / "run.json").read_text())
    assert doc["status"] == "failed" and doc["outputs"] == ["run.json"]
    f = doc["failure"]
    assert f["quantity"] == "non-finite velocity" and f["step"] == 6 and f["phase"] == "solid"
    assert f["value"] == "nan" and len(f["position_m"]) == 2
    assert doc["results"]["stop_reason"] == "failed" and doc["results"]["steps"] == 5
    assert doc["results"]["released_solid_volume_m3"] == pytest.approx(57.6)
    assert doc["config"]["material"]["terminal_velocity"] == 0.1
    # a finished run over it (with --overwrite) replaces the record
    monkeypatch.undo()
    rc = cli.main(["run", str(cfg), "--out", str(out), "--overwrite"])
    capsys.readouterr()
    assert rc == 0
    assert json.loads((out / "run.json").read_text())["status"] == "finished"
