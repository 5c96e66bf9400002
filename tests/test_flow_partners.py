"""Co-located solid/water partners (the interaction's locked-phase treatment, docs/flow.md)."""

import numpy as np
from landlab import RasterModelGrid

from landlab_geoflow import SPHTwoPhaseFlow


def test_partners_are_the_particles_seeded_at_the_same_point():
    grid = RasterModelGrid((12, 20), xy_spacing=1.0)
    grid.add_zeros("topographic__elevation", at="node")
    x, y = grid.x_of_node, grid.y_of_node
    solid = (x >= 3) & (x < 10) & (y >= 3) & (y < 8)
    water = (x >= 6) & (x < 14) & (y >= 3) & (y < 8)  # overlaps the solid block in part
    grid.add_field("debris_flow__release_solid_thickness", np.where(solid, 0.6, 0.0), at="node")
    grid.add_field("debris_flow__release_water_thickness", np.where(water, 0.4, 0.0), at="node")
    flow = SPHTwoPhaseFlow(grid)
    s, w = flow.solid_particles, flow.water_particles
    p = flow.interphase.state.partner
    has = p >= 0
    assert has.sum() == np.count_nonzero(solid & water)  # one partner per shared point
    assert np.array_equal(w.x[p[has]], s.x[has]) and np.array_equal(w.y[p[has]], s.y[has])
    assert np.all(s.x[~has] < 6)  # solid-only points have none
    # partners still at their seeding points blend fully; the others not at all
    i, j, phi = flow.interphase.partner_weights(flow.current_stage)
    assert i.size == has.sum() and np.allclose(phi, 1.0)
