"""Shared pytest set-up: Landlab's doctest print style and fast-fail numba threading."""

import numpy as np
import pytest


@pytest.fixture(autouse=True)
def _legacy_print(doctest_namespace):
    np.set_printoptions(legacy="1.25")
    doctest_namespace["np"] = np
    yield
