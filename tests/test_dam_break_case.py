"""The paper's dam break (model-spec V8) as a reusable case: Dewatering and the previous model."""

import numpy as np
import pytest

from landlab_geoflow.cases import CaseResult
from landlab_geoflow.cases.dam_break import (
    FRONT_DEPTH,
    profiles,
    seed_dam_break,
    seed_dam_break_model,
)

N_MIN = 0.40


@pytest.fixture(scope="module")
def two_layer():
    return seed_dam_break("two_layer")


@pytest.fixture(scope="module")
def previous():
    return seed_dam_break("previous")


def _prof(result, t):
    p = profiles(result.snapshots).sel(time=t)
    return {k: p[k].values for k in p.data_vars} | {"x": p.x.values}


def test_case_result_shape(two_layer):
    assert isinstance(two_layer, CaseResult)
    assert two_layer.snapshots.time.values.tolist() == [0.0, 1.5, 3.0, 10.0]
    for name in ("debris_flow__solid_depth", "debris_flow__porosity",
                 "debris_flow__saturated_fraction"):  # fmt: skip
        assert two_layer.snapshots[name].dims == ("time", "y", "x")
    assert "debris_flow__saturated_fraction" in two_layer.grid.at_node


def test_initial_state_saturated(two_layer):
    p = _prof(two_layer, 0.0)
    wet = p["height"] > FRONT_DEPTH
    assert np.allclose(p["porosity"][wet], 0.42, atol=1e-9)
    assert np.all(p["saturated_fraction"][wet] == 1.0)


def test_paper_heights_start_at_the_floor():
    grid, flow, _ = seed_dam_break_model("two_layer", composition="paper_heights",
                                         particle_spacing=0.5, consolidation=False)  # fmt: skip
    assert np.allclose(flow.solid_state["n"], 0.40, atol=1e-9)


def test_porosity_floor_and_desaturation(two_layer):
    assert two_layer.summary["min_porosity"] >= N_MIN - 1e-12
    ds = two_layer.snapshots
    wet = ds["debris_flow__depth"].values > FRONT_DEPTH
    assert ds["debris_flow__porosity"].values[wet].min() >= N_MIN - 1e-12
    a = ds["debris_flow__saturated_fraction"].values
    assert a.min() >= 0.0 and a.max() <= 1.0


def test_front_wetter_back_drier_at_1_5_s(two_layer):
    p = _prof(two_layer, 1.5)
    solid = p["solid_height"] > FRONT_DEPTH
    xs = p["x"][solid]
    front = solid & (p["x"] < xs.min() + 3.0)
    back = solid & (p["x"] > 0.5 * (xs.min() + xs.max()))  # the back half
    assert p["porosity"][front].max() > 0.42
    assert p["porosity"][back].min() < 0.42


def test_desaturated_where_floor_reached(two_layer):
    for t in (1.5, 3.0, 10.0):
        p = _prof(two_layer, t)
        hs, hw = p["solid_height"], p["water_height"]
        raw = np.where(hs + hw > 0, hw / np.where(hs + hw > 0, hs + hw, 1.0), 1.0)
        low = (hs > FRONT_DEPTH) & (raw < N_MIN - 1e-9)
        if not low.any():
            continue
        assert np.allclose(p["porosity"][low], N_MIN, atol=1e-12)
        assert np.all(p["saturated_fraction"][low] < 1.0)
        assert np.all(p["height"][low] > hs[low] + hw[low])
        assert np.allclose(p["air_height"][low], p["height"][low] - hs[low] - hw[low], atol=1e-9)
    p = _prof(two_layer, 10.0)
    back = (p["solid_height"] > FRONT_DEPTH) & (p["x"] > 15.0)
    assert back.any() and p["saturated_fraction"][back].max() < 0.99  # the back is dewatered


def test_water_leads_and_separates(two_layer):
    snaps = {s["time_s"]: s for s in two_layer.summary["snapshots"]}
    # Ritter: no front of a 10 m column outruns the frictionless dam break, 2 sqrt(g h0) t
    # (29.7 / 59.4 / 198 m at 1.5 / 3 / 10 s; measured 24.7 / 44.1 / 80.0 m)
    for t in (1.5, 3.0, 10.0):
        bound = 2.0 * np.sqrt(9.81 * 10.0) * t
        assert snaps[t]["front_solid_m"] <= snaps[t]["front_water_m"] <= bound
    # docs/dewatering.md: separation 0.4 m at 3 s and 8.9 m at 10 s (2026-12-18); +/- 0.2 m
    # at 3 s is one particle spacing, +/- 0.5 m at 10 s, where the thin front's particles are
    # widely spaced, five profile samples
    assert 0.2 <= snaps[3.0]["separation_m"] <= 0.6
    assert 8.4 <= snaps[10.0]["separation_m"] <= 9.4
    assert snaps[10.0]["porosity_at_water_front"] >= 0.99
    # a region of pure water (n = 1) at the front, on the grid at 3 s, in the SPH field at 10 s
    mid = two_layer.snapshots.sizes["y"] // 2
    g3 = two_layer.snapshots.sel(time=3.0).isel(y=mid)
    pure = (g3["debris_flow__water_depth"].values > FRONT_DEPTH) & (
        g3["debris_flow__solid_depth"].values <= 0.0
    )
    assert pure.any() and np.all(g3["debris_flow__porosity"].values[pure] == 1.0)
    g10 = two_layer.snapshots.sel(time=10.0).isel(y=mid)
    pure = (g10["debris_flow__water_depth"].values > FRONT_DEPTH) & (
        g10["debris_flow__solid_depth"].values <= 0.0
    )
    assert pure.sum() >= 4 and np.all(g10["debris_flow__porosity"].values[pure] == 1.0)


def test_solid_nearly_at_rest_at_10_s_water_moving(two_layer):
    s = two_layer.summary
    assert s["final_max_solid_speed"] <= 0.05 * s["max_solid_speed"]
    w = two_layer.components["flow"].water_particles
    assert np.abs(w.vx).max() > 0.1  # the water keeps flowing


def test_drained_basal_pressure(two_layer):
    dp = two_layer.grid.at_node["debris_flow__basal_excess_pore_pressure"]
    st = two_layer.components["flow"].solid_state
    scale = float(np.max(st["rho_prime"] * st["g_n"] * st["h"]))
    assert np.abs(dp).max() <= 0.01 * scale


def test_volumes_conserved(two_layer, previous):
    for r in (two_layer, previous):
        s = r.summary
        assert abs(s["solid_volume_balance"]) <= 1e-12 * s["solid_volume_initial"]
        assert abs(s["water_volume_balance"]) <= 1e-12 * s["water_volume_initial"]


def test_previous_model_compacts_below_floor(previous):
    assert previous.summary["min_porosity"] < N_MIN - 1e-3
    p = _prof(previous, 10.0)
    solid = p["solid_height"] > FRONT_DEPTH
    assert p["porosity"][solid].min() < N_MIN
    hs, hw = p["solid_height"], p["water_height"]
    assert np.allclose(p["height"], hs + hw, atol=1e-12)  # no air
    assert np.all(previous.components["flow"].solid_state["alpha"] == 1.0)


def test_models_identical_until_floor():
    """Step by step, bit for bit, until a porosity first reaches n_min."""
    _, fa, pa = seed_dam_break_model("two_layer", particle_spacing=0.4)
    _, fb, pb = seed_dam_break_model("previous", particle_spacing=0.4)
    steps, nb_prev = 0, 1.0
    while True:
        dt = fa.calc_time_step()
        assert dt == fb.calc_time_step()
        for f, procs in ((fa, pa), (fb, pb)):
            f.run_one_step(dt)
            for c in procs:
                c.run_one_step(dt)
        nb = min(fb.solid_state["n"].min(), fb.current_stage.w.n.min())
        if nb < N_MIN:
            break
        steps += 1
        for ph in ("solid_particles", "water_particles"):
            a, b = getattr(fa, ph), getattr(fb, ph)
            assert np.array_equal(a.x, b.x) and np.array_equal(a.vx, b.vx)
            assert np.array_equal(a.height, b.height)
        # the RK stages of the next step run ahead of its end state: stop comparing
        # once the porosity's decline would take it to the floor within that step
        if steps > 1 and 2.0 * nb - nb_prev < N_MIN:
            break
        nb_prev = nb
    assert steps > 50
    # afterwards they differ
    for _ in range(20):
        dt = fa.calc_time_step()
        for f, procs in ((fa, pa), (fb, pb)):
            f.run_one_step(dt)
            for c in procs:
                c.run_one_step(dt)
    assert not np.array_equal(fa.solid_particles.x, fb.solid_particles.x)


def test_separation_grows_with_terminal_velocity(two_layer):
    fast = seed_dam_break("two_layer", times=(0.0, 10.0), terminal_velocity=10.0)
    sep = [{s["time_s"]: s["separation_m"] for s in r.summary["snapshots"]}[10.0]
           for r in (two_layer, fast)]  # fmt: skip
    assert sep[1] > sep[0]


def _locked_run(vt):
    r = seed_dam_break("two_layer", times=(0.0, 3.0), terminal_velocity=vt)
    f = r.components["flow"]
    s, w = f.solid_particles, f.water_particles
    assert np.array_equal(np.sort(s.ids), np.sort(w.ids))  # same lattice, same ids
    os_, ow = np.argsort(s.ids), np.argsort(w.ids)
    rel = np.abs(s.vx[os_] - w.vx[ow]).max()
    sep = np.abs(s.x[os_] - w.x[ow]).max()
    return r, f, np.abs(s.vx).max(), rel, sep


def test_small_terminal_velocity_locks_phases():
    """Spec V8: V_T <= 1e-3 gives |v_s - v_w| -> 0 and no desaturation.

    Locked is the Darcy limit: the relative velocity is the seepage a_rel / lambda,
    proportional to V_T (lambda ~ 1 / V_T), so it is bounded by V_T itself and
    falls with V_T, while the mixture flows at a speed hundreds of times larger.
    Particles seeded together stay together (separation << particle spacing).
    """
    runs = {vt: _locked_run(vt) for vt in (1e-3, 1e-4)}
    for vt, (r, f, vmax, rel, sep) in runs.items():
        assert vmax > 0.1  # it flows
        assert rel <= vt  # Darcy-limited relative velocity
        assert rel <= 2e-3 * vmax
        assert sep <= 0.01 * r.grid.dx  # no separation (particle spacing = grid spacing)
        assert r.summary["min_porosity"] > N_MIN  # no desaturation
        assert np.allclose(f.solid_state["alpha"], 1.0)
    assert runs[1e-4][3] < runs[1e-3][3]  # |v_s - v_w| -> 0 as V_T -> 0
