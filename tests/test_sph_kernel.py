"""The cubic B-spline kernel and its division-free forms used in the hot loops."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from landlab_geoflow.kernels.sph_kernel import (
    dwdr_cubic,
    dwdr_cubic_inv,
    w_and_rdwdr_cubic,
    w_cubic,
    w_cubic_inv,
)


@pytest.mark.parametrize("dim", [1, 2])
def test_kernel_is_normalised_and_its_derivative_is_consistent(dim, ell=0.7):
    if dim == 1:
        total = 2.0 * quad(lambda r: w_cubic(r, ell, 1), 0.0, 2.0 * ell)[0]
    else:
        total = quad(lambda r: 2.0 * math.pi * r * w_cubic(r, ell, 2), 0.0, 2.0 * ell)[0]
    assert total == pytest.approx(1.0, rel=1e-10)
    for r in np.linspace(0.05, 1.95, 13) * ell:
        fd = (w_cubic(r + 1e-6, ell, dim) - w_cubic(r - 1e-6, ell, dim)) / 2e-6
        assert dwdr_cubic(r, ell, dim) == pytest.approx(fd, rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("dim", [1, 2])
@pytest.mark.parametrize("ell", [0.013, 1.3, 40.0])
def test_division_free_forms_match_the_kernel(dim, ell):
    w0 = w_cubic(0.0, ell, dim)  # scale: round-off at q = 2 is relative to it
    for q in np.linspace(0.0, 2.5, 26):
        r = q * ell
        w, rdw = w_and_rdwdr_cubic(r, 1.0 / ell, dim)
        assert w == pytest.approx(w_cubic(r, ell, dim), rel=1e-12, abs=1e-14 * w0)
        assert w_cubic_inv(r, 1.0 / ell, dim) == pytest.approx(w, rel=1e-15, abs=1e-15 * w0)
        assert rdw == pytest.approx(r * dwdr_cubic(r, ell, dim), rel=1e-12, abs=1e-14 * w0)
        assert dwdr_cubic_inv(r, 1.0 / ell, dim) == pytest.approx(
            dwdr_cubic(r, ell, dim), rel=1e-12, abs=1e-14 * w0 / ell
        )
