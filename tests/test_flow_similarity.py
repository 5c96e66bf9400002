"""Savage-Hutter similarity solution on an inclined plane, in 2-D (model-spec V3)."""

import numpy as np
import pytest
from flow_cases import similarity_height, similarity_plane, similarity_solution


def test_similarity_reference_numbers():
    gg, ff, xc = similarity_solution([5.0, 10.0])
    np.testing.assert_allclose(gg, [1.11999, 1.43087], atol=2e-5)
    np.testing.assert_allclose(ff, [1.03954, 1.13694], atol=2e-5)
    np.testing.assert_allclose(4.0 / (gg * ff), [3.4356, 2.4588], atol=1e-4)
    np.testing.assert_allclose(xc, [23.495, 93.98], atol=1e-2)


def test_v3_similarity_solution_2d():
    gg, ff, xc = similarity_solution([5.0, 10.0])
    grid, flow = similarity_plane(dx=2.0)
    v0 = flow.solid_volume
    xs, ys = np.meshgrid(np.arange(-150.0, 250.0, 2.0), np.arange(-120.0, 120.0, 2.0))
    for k, t in enumerate((5.0, 10.0)):
        flow.run_one_step(t - flow.elapsed_time)
        s = flow.solid_particles
        com = np.sum(s.volume * s.x) / np.sum(s.volume)
        assert abs(com - xc[k]) <= 0.02 * xc[k]
        h = flow.sample(xs.ravel(), ys.ravel(), "solid")[0]
        he = similarity_height(xs.ravel(), ys.ravel(), t, gg[k], ff[k])
        assert h.max() == pytest.approx(he.max(), rel=0.05)
        inner = he > 0.1 * he.max()
        assert np.sum(np.abs(h - he)[inner]) / np.sum(he[inner]) <= 0.08
        assert flow.solid_volume == pytest.approx(v0, rel=1e-13)


@pytest.mark.parametrize("law", ["covering", "isotropic", "stretched"])
def test_similarity_fronts_with_either_law(law):
    """The cap's 5 %-depth fronts (of the initial 4 m) down and across the slope at 10 s, on
    the centre lines, within 1 % of the exact ones (measured 2026-12-18 at particles of 4 / 2 /
    1 / 0.5 m, isotropic and stretched law: within 0.25 %, docs/flow.md, Fronts; the covering
    law is held to the same 1 % at 2 m)."""
    from landlab_geoflow.cases.fronts import front_position

    t = 10.0
    gg, ff, _ = similarity_solution([t])
    _, flow = similarity_plane(dx=2.0, smoothing_length_law=law)
    flow.run_one_step(t)
    x = np.arange(-150.0, 300.0, 0.05)
    he = similarity_height(x, np.zeros(x.size), t, gg[0], ff[0])
    xm = float(x[np.argmax(he)])
    y = np.arange(0.0, 150.0, 0.05)
    for px, py, along in ((x, np.zeros(x.size), x), (np.full(y.size, xm), y, y)):
        h = flow.sample(px, py, "solid")[0]
        h_exact = similarity_height(px, py, t, gg[0], ff[0])
        f, fe = front_position(along, h, 0.2), front_position(along, h_exact, 0.2)
        assert abs(f - fe) <= 0.01 * fe, (f, fe)
