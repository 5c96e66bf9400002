"""Co-located solid/water partners (the interaction's locked-phase treatment, docs/flow.md)."""

import numpy as np
import pytest
from landlab import RasterModelGrid

from landlab_geoflow import SPHTwoPhaseFlow
from landlab_geoflow.cases.dam_break import seed_dam_break


def _overlapping_blocks():
    grid = RasterModelGrid((12, 20), xy_spacing=1.0)
    grid.add_zeros("topographic__elevation", at="node")
    x, y = grid.x_of_node, grid.y_of_node
    solid = (x >= 3) & (x < 10) & (y >= 3) & (y < 8)
    water = (x >= 6) & (x < 14) & (y >= 3) & (y < 8)  # overlaps the solid block in part
    grid.add_field("debris_flow__release_solid_thickness", np.where(solid, 0.6, 0.0), at="node")
    grid.add_field("debris_flow__release_water_thickness", np.where(water, 0.4, 0.0), at="node")
    return grid, solid & water


def test_partners_are_the_mutually_nearest_co_located_particles():
    grid, both = _overlapping_blocks()
    flow = SPHTwoPhaseFlow(grid)
    s, w = flow.solid_particles, flow.water_particles
    i, j, phi = flow.interphase.partner_weights(flow.current_stage)
    assert i.size == np.count_nonzero(both)  # one partner per shared point
    assert np.array_equal(s.x[i], w.x[j]) and np.array_equal(s.y[i], w.y[j])
    assert np.allclose(phi, 1.0)  # co-located: full weight
    assert np.unique(i).size == i.size and np.unique(j).size == j.size  # one-to-one
    # particles of one phase only (no other-phase particle within the radius) have none
    alone = np.setdiff1d(np.arange(s.size), i)
    assert np.all(s.x[alone] < 6)


def test_partners_follow_positions_not_seeding_labels():
    """A water particle moved onto another solid's position becomes that solid's partner."""
    grid, _ = _overlapping_blocks()
    flow = SPHTwoPhaseFlow(grid)
    s, w = flow.solid_particles, flow.water_particles
    i0, j0, _ = flow.interphase.partner_weights(flow.current_stage)
    a, b = i0[0], j0[0]
    target = i0[np.argmax(np.hypot(s.x[i0] - s.x[a], s.y[i0] - s.y[a]))]  # far solid
    wx, wy = w.x.copy(), w.y.copy()
    partner_of_target = j0[i0 == target][0]
    # swap the two water particles: each now sits on the other's solid
    wx[[b, partner_of_target]] = wx[[partner_of_target, b]]
    wy[[b, partner_of_target]] = wy[[partner_of_target, b]]
    flow.interphase.state.w.x, flow.interphase.state.w.y = wx, wy
    flow.run_one_step(0.0)  # nothing moves; the stage is evaluated at the new positions
    flow._update_stage()
    i1, j1, phi1 = flow.interphase.partner_weights(flow.current_stage)
    assert j1[i1 == a][0] == partner_of_target and j1[i1 == target][0] == b
    assert np.allclose(phi1, 1.0)


def test_no_partner_coupling_gives_no_partners():
    grid, _ = _overlapping_blocks()
    flow = SPHTwoPhaseFlow(grid, partner_coupling="none")
    i, j, phi = flow.interphase.partner_weights(flow.current_stage)
    assert i.size == j.size == phi.size == 0
    with pytest.raises(ValueError, match="partner_coupling"):
        SPHTwoPhaseFlow(grid, partner_coupling="label")


@pytest.mark.parametrize("scheme", ["verlet", "rk4"])
def test_locked_phases_need_the_partners(scheme):
    """The locked dam break (V_T = 1e-3 m/s, 3 s): with partners the phases move together
    (relative velocity 3.5e-4 m/s, the Darcy seepage; particles seeded together 1.2 mm apart;
    no desaturation); without them the particle-scale relative velocity is not damped and the
    sets drift apart (0.70 / 0.43 m/s, 0.53 / 0.94 m apart, the back desaturates: alpha 0.96 /
    0.84 with Verlet / RK4; measured 2026-12-18)."""
    out = {}
    for pc in ("nearest", "none"):
        r = seed_dam_break("two_layer", times=(0.0, 3.0), terminal_velocity=1e-3,
                           flow_options=dict(partner_coupling=pc, time_scheme=scheme))  # fmt: skip
        f = r.components["flow"]
        s, w = f.solid_particles, f.water_particles
        os_, ow = np.argsort(s.ids), np.argsort(w.ids)
        out[pc] = (np.abs(s.vx[os_] - w.vx[ow]).max(), np.abs(s.x[os_] - w.x[ow]).max(),
                   float(f.solid_state["alpha"].min()))  # fmt: skip
    rel, sep, alpha = out["nearest"]
    assert rel <= 1e-3 and sep <= 0.01 * 0.2 and alpha == 1.0
    rel, sep, alpha = out["none"]
    assert rel > 0.1 and sep > 0.2 and alpha < 0.99
