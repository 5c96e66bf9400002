"""Wall-time accounts of the solver's parts (neighbour lists, SPH sums, forces, interaction).

Examples
--------
>>> t = Timings()
>>> with t.tick("forces"):
...     pass
>>> sorted(t.as_dict())
['forces', 'interaction', 'neighbours', 'summation']
"""

from __future__ import annotations

import time
from contextlib import contextmanager

__all__ = ["Timings"]


class Timings:
    """Accumulated wall time (s) per part of the step."""

    PARTS = ("neighbours", "summation", "forces", "interaction")

    def __init__(self):
        self._t = dict.fromkeys(self.PARTS, 0.0)

    @contextmanager
    def tick(self, name):
        """Add the wall time of the ``with`` block to part ``name``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self._t[name] += time.perf_counter() - t0

    def add(self, name, seconds):
        """Add ``seconds`` to part ``name``."""
        self._t[name] += seconds

    def as_dict(self) -> dict:
        """A copy of the accounts."""
        return dict(self._t)
