"""The Popocatepetl 2001 lahar on the synthetic Huiloac gorge (model-spec V10; issues 7 and 18).

The release is the paper's 92,000 m3 of solid and 68,000 m3 of water read as a saturated
skeleton at the mixture density (n_max = 0.2857: 36,800 m3 of pore water) plus 31,200 m3
of free water (docs/cases.md). Each phase's front is read at 5 % of that phase's own
release thickness (released 0.30 m solid and 0.22 m water: 0.015 and 0.011 m).

The default suite runs reduced versions (40 m particles: the first 25 s, and ten minutes);
the full runs (20 m particles to 1800 s; the case's default is the paper's 5 m) and the
V_T sweeps are marked slow.
"""

import numpy as np
import pytest

from landlab_geoflow.cases import CaseResult, popocatepetl
from landlab_geoflow.cases.popocatepetl import fronts, popocatepetl_config, separation_report

N_MAX = 0.2857
# Air in the deposit at 1800 s, as a share of its pore volume: the release has none, the
# deposit 2.7 % (20 m particles, 2026-12-21; docs/cases.md)
AIR_SHARE = 0.05
RELEASED = {"solid": 92_000.0, "water": 68_000.0}


def _run(spacing, end_time, **over):
    times = ["0 s", "25 s", f"{end_time} s"] if end_time > 25 else ["0 s", f"{end_time} s"]
    cfg = {"numerics.particle_spacing": f"{spacing} m", "run.stop": "end_time",
           "run.end_time": f"{end_time} s", "run.output_times": times}  # fmt: skip
    cfg.update(over)
    return popocatepetl(cfg)


def test_config_carries_the_papers_data():
    cfg = popocatepetl_config()
    assert cfg.get("material.solid_density") == 2400.0
    assert cfg.get("material.water_density") == 1000.0
    assert cfg.get("material.basal_friction_angle") == 11.0
    assert cfg.get("material.manning_n") == 0.015
    assert cfg.get("material.terminal_velocity") == pytest.approx(15e-3)
    assert cfg.get("material.oedometric_modulus") == 1e7
    assert cfg.get("material.turbulence_coefficient") is None
    assert cfg.get("release.solid_volume") + cfg.get("release.water_volume") == 160_000.0
    assert cfg.get("release.water_volume") == 68_000.0
    # the skeleton at the paper's mixture density 2000 kg/m3
    n_max = cfg.get("material.max_porosity")
    assert (1 - n_max) * 2400.0 + n_max * 1000.0 == pytest.approx(2000.0, abs=0.1)
    pore = n_max / (1.0 - n_max) * cfg.get("release.solid_volume")
    assert pore == pytest.approx(36_800.0, rel=1e-3)
    assert cfg.get("release.water_volume") - pore == pytest.approx(31_200.0, rel=1e-3)


def _volumes_exact(result):
    f = result.components["flow"]
    for phase, v in RELEASED.items():
        total = getattr(f, f"{phase}_volume") + getattr(f, f"outflow_{phase}_volume")
        assert total == pytest.approx(v, rel=1e-12)


def _body(flow):
    h = flow.solid_state["h"]
    return h > 0.5 * h.max()


def _locked_skeleton(flow, q=50):
    """The skeleton's pore water moves with it and keeps the packing in the flow body:
    the ``q``-th percentile of |v_pore - v_s| there, and the share of the body whose
    skeleton porosity lies within 0.01 of n_max."""
    s = flow.solid_particles
    body = _body(flow)
    assert body.sum() >= 20
    rel = np.hypot(*(flow.water_layers["pore_velocity"] - np.column_stack((s.vx, s.vy))).T)
    n_k = flow.solid_state["skeleton_porosity"]
    return float(np.percentile(rel[body], q)), float(np.mean(np.abs(n_k[body] - N_MAX) <= 0.01))


def _peclet_in_the_body(snap):
    pe = snap["debris_flow__peclet_number"].values
    h = snap["debris_flow__depth"].values
    body = (h > 0.5 * np.nanmax(h)) & np.isfinite(pe) & (pe > 0)
    assert body.sum() >= 10
    return float(np.median(pe[body]))


@pytest.fixture(scope="module")
def first_25s():
    return _run(40, 25)


def test_first_25s_the_skeleton_is_locked(first_25s):
    """40 m particles at 25 s (measured 2026-12-21: median 3.8e-4 m/s; 97 % of the body
    within 0.01 of n_max): the pore water moves with its skeleton in most of the body."""
    rel, share = _locked_skeleton(first_25s.components["flow"])
    assert rel <= 5e-3
    assert share >= 0.5


@pytest.mark.xfail(
    strict=True,
    reason="measured 2026-12-21 at 40 / 20 m: 95th percentile of |v_pore - v_s| in the body"
    " 0.62 / 0.60 m/s; where free water runs over the skeleton the water particles, one"
    " velocity each, carry pore water away (docs/cases.md, the skeleton's tails)",
)
def test_first_25s_the_whole_body_is_locked(first_25s):
    rel, share = _locked_skeleton(first_25s.components["flow"], q=95)
    assert rel <= 5e-3
    assert share >= 0.95


@pytest.fixture(scope="module")
def short_run():
    return _run(40, 600)


def test_short_run_bookkeeping(short_run):
    assert isinstance(short_run, CaseResult)
    _volumes_exact(short_run)


def test_short_run_peclet_number_in_the_flow_body(short_run):
    """Pe = h V_T / c_v at 25 s in [3e-3, 5e-2] in the flow body (model-spec V10)."""
    assert 3e-3 <= _peclet_in_the_body(short_run.snapshots.sel(time=25.0)) <= 5e-2


def test_short_run_free_water_leads(short_run):
    """At 600 s the free water has left its skeleton behind (40 m particles)."""
    last = fronts(short_run)[-1]
    assert last["water_front_m"] > last["solid_front_m"] + 1000.0
    assert last["front_porosity"] > 0.9


# --------------------------------------------------------------------------- slow
@pytest.fixture(scope="module")
def report():
    return separation_report(20.0)


@pytest.mark.slow
def test_full_run_volumes_peclet_and_locked_skeleton(report):
    result, _ = report
    _volumes_exact(result)
    assert 3e-3 <= _peclet_in_the_body(result.snapshots.sel(time=25.0)) <= 5e-2
    rel, share = _locked_skeleton(_run(20, 25).components["flow"])
    assert rel <= 5e-3  # measured 6.2e-4 m/s
    assert share >= 0.5  # measured 76 %


@pytest.mark.slow
def test_full_run_water_front_leads_and_front_is_water(report):
    _, fr = report
    by_t = {round(f["time_s"]): f for f in fr}
    for t in (500, 1000, 1500):
        assert by_t[t]["water_front_m"] > by_t[t]["solid_front_m"] + 1000.0
    assert by_t[1500]["front_porosity"] > 0.9


@pytest.mark.slow
def test_full_run_deposit_stays_saturated(report):
    """At 1800 s the deposited skeleton keeps its pore water: see docs/cases.md."""
    result, _ = report
    flow = result.components["flow"]
    st = flow.solid_state
    n_k = st["skeleton_porosity"]
    pores = flow.solid_particles.volume * n_k / (1.0 - n_k)
    pore_volume = float(np.sum(pores))
    air = float(np.sum(pores * (1.0 - st["alpha"])))
    assert air <= AIR_SHARE * pore_volume


@pytest.fixture(scope="module")
def to_deposition():
    return popocatepetl({"numerics.particle_spacing": "20 m"})


@pytest.mark.slow
def test_deposition_stop_waits_for_the_water(to_deposition):
    """The default stop rule at 20 m: the solid is at rest long before the run stops;
    it stops once the water's energy too is below 0.2 % of its own peak (measured
    2026-12-21: stop at 1,488 s)."""
    result = to_deposition
    _volumes_exact(result)
    assert result.summary["stop_reason"] == "deposition"
    h = result.components["record"].history
    t, e_s, e_w = h["time"], h["solid_kinetic_energy"], h["water_kinetic_energy"]
    peak = int(np.argmax(e_s))
    below = e_s < 0.002 * e_s[peak]
    below[:peak] = False
    # from here on the solid stays under its threshold (measured: from about 384 s)
    first = int(np.argmax(below))
    assert below[first] and np.all(below[first:])
    assert result.summary["end_time_s"] > t[first] + 300.0
    # while the water ran on above its own: the mixture's sum was under the old rule's bar
    ran = (t > t[first] + 120.0) & (t < result.summary["end_time_s"] - 300.0)
    assert np.all(e_w[ran] > 0.002 * e_w.max())


@pytest.mark.slow
@pytest.mark.xfail(
    strict=True,
    reason="measured 2026-12-21 at 20 m: the solid front stops at 10.5 km, the free water"
    " runs to 18.6 km (farthest node deeper than 5 cm) by the stop at 1,488 s, on the synthetic"
    " stand-in for the gorge",
)
def test_runout_14_km(to_deposition):
    assert 12_600.0 <= to_deposition.summary["runout_m"] <= 15_400.0


def _solid_runout(spacing, vt, r_u0, end_time=1000):
    res = _run(spacing, end_time, **{"material.terminal_velocity": f"{vt} m/s",
                                     "material.initial_pore_pressure_ratio": r_u0})  # fmt: skip
    return fronts(res)[-1]["solid_front_m"]


# Drained (r_u0 = 0) the solid front at 1000 s (40 m particles) moves by 851 / 678 / 719 m
# at V_T = 1.5e-3 / 1.5e-2 / 1.5e-1 m/s when only the step sequence changes (cfl 0.28 /
# 0.30 / 0.32; at 15 mm/s 8,301 / 7,890 / 8,568 m, 2026-12-21) and by 192 m with other output
# times (2026-12-20, docs/cases.md): a change within this margin is not a trend.
RUNOUT_NOISE_40M = 1000.0
# Liquefied (r_u0 = 1) the lahar breaks into surges, the leading one sets the solid front,
# and at 40 m the step sequence alone moves it by kilometres. At 20 m particles the same
# cfl triple moves it by 764 / 676 / 710 / 1,198 m at V_T = 1.5e-6 / 1.5e-5 / 1.5e-4 /
# 1.5e-3 m/s with the covering law (2026-12-21, docs/cases.md).
RUNOUT_NOISE_20M_LIQUEFIED = 1000.0


@pytest.mark.slow
def test_liquefied_runout_falls_as_terminal_velocity_rises():
    """r_u0 = 1: the release starts liquefied and keeps its pore pressure for about
    h^2 / c_v (c_v = k E_m / (rho_w g), k from V_T): the lower V_T, the longer it flows.
    Measured 2026-12-21 at 20 m: 20,887 / 19,162 / 16,432 / 12,128 m at V_T = 1.5e-6 /
    1.5e-5 / 1.5e-4 / 1.5e-3 m/s."""
    runouts = [_solid_runout(20, vt, 1) for vt in (1.5e-6, 1.5e-5, 1.5e-4, 1.5e-3)]
    steps = zip(runouts, runouts[1:], strict=False)
    assert all(a > b + RUNOUT_NOISE_20M_LIQUEFIED for a, b in steps), runouts


@pytest.mark.slow
def test_drained_runout_is_independent_of_fast_consolidation():
    """r_u0 = 0: no initial excess, but the mass loads itself where it thickens into the
    gorge (the loading term), so V_T matters until that excess drains much faster than
    the flow evolves: with h^2 / c_v = 3.2 s and 0.32 s (V_T 15 and 150 mm/s) the runouts
    agree; at 32 s (V_T 1.5 mm/s) the loading's excess lengthens the runout."""
    slow, default, fast = (_solid_runout(40, vt, 0) for vt in (1.5e-3, 1.5e-2, 1.5e-1))
    assert abs(default - fast) <= RUNOUT_NOISE_40M
    assert slow > default + RUNOUT_NOISE_40M
