"""The number of threads of a run's numba kernels.

Every parallel kernel splits its particle loop over numba's threads; the results do
not depend on their number (fixed summation order). Two numba-parallel processes on
the same cores slow each other far more than twice (idle OpenMP/workqueue threads
spin), so ensembles should run one thread per process (docs/flow.md, Performance).

Examples
--------
>>> import numba
>>> before = numba.get_num_threads()
>>> with numba_threads(1):
...     numba.get_num_threads()
1
>>> numba.get_num_threads() == before
True
>>> check_threads(0)
Traceback (most recent call last):
...
ValueError: threads must be an integer from 1 to ...
"""

from __future__ import annotations

from contextlib import contextmanager

import numba

__all__ = ["check_threads", "max_threads", "numba_threads"]


def max_threads() -> int:
    """The most threads numba can use in this process (``NUMBA_NUM_THREADS``)."""
    return int(numba.config.NUMBA_NUM_THREADS)


def check_threads(threads) -> int | None:
    """``threads`` as an int in ``[1, max_threads()]`` (None stays None: all cores)."""
    if threads is None:
        return None
    top = max_threads()
    if isinstance(threads, bool) or not isinstance(threads, int) or not (1 <= threads <= top):
        raise ValueError(f"threads must be an integer from 1 to {top} (the cores numba sees), "
                         f"got {threads!r}")  # fmt: skip
    return threads


@contextmanager
def numba_threads(threads):
    """Run the block with ``threads`` numba threads (None: leave as is), then restore."""
    threads = check_threads(threads)
    before = numba.get_num_threads()
    if threads is not None:
        numba.set_num_threads(threads)
    try:
        yield numba.get_num_threads()
    finally:
        numba.set_num_threads(before)
