"""Bad states of a run: what a blow-up is, how it is detected and how it is reported.

A run stops at once, with one :class:`FlowFailure`, when

* a particle's position, velocity, volume, height, smoothing length, explicit
  acceleration or bed data (elevation gradient, normal gravity) is not finite
  (:func:`check_finite`; checked by :class:`~landlab_geoflow.SPHTwoPhaseFlow` at
  every step, positions and velocities before the walls and open edges act, so
  that a particle that blew up is never counted as outflow);
* the volumes stop balancing: released = in the domain + outflow (+ drained, for the
  water) to more than :data:`BALANCE_TOL` of the released volume of that phase
  (:func:`check_balance`; checked by :func:`landlab_geoflow.driver.run_coupled` after
  every step).

The failure names the time, the step (when a driver ran it), the phase, the
particle's id and last finite position, and the quantity. ``geoflow run`` prints it
as one line, writes the run folder with only ``run.json`` (``"status": "failed"``
and the failure record) and exits with code 3.

Examples
--------
>>> import numpy as np
>>> x = np.array([0.0, 1.0, 2.0])
>>> check_finite("solid", np.arange(3), x, x, {"velocity": (x, np.array([0.0, np.nan, 0.0]))})
Traceback (most recent call last):
...
landlab_geoflow.failures.FlowFailure: solid particle 1 at (1, 1) m: non-finite velocity (nan)
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["BALANCE_TOL", "FlowFailure", "check_balance", "check_finite"]

BALANCE_TOL = 1e-9  # largest relative volume-balance error of a phase (round-off is ~1e-13)


class FlowFailure(RuntimeError):
    """The flow reached a state it cannot go on from (see the module docstring).

    Attributes ``quantity`` (what went wrong), ``time`` (s, None if unknown),
    ``step`` (the driver's step count, None outside a driver), ``phase``
    ("solid", "water" or None), ``particle_id``, ``position`` ((x, y) in m, the
    last finite one) and ``value``; :meth:`record` gives them as a dict.
    """

    def __init__(self, quantity, *, time=None, step=None, phase=None, particle_id=None,
                 position=None, value=None):  # fmt: skip
        super().__init__(quantity)
        self.quantity = quantity
        self.time = time
        self.step = step
        self.phase = phase
        self.particle_id = particle_id
        self.position = position
        self.value = value

    def __str__(self):
        parts = []
        if self.time is not None:
            parts.append(f"t = {self.time:.6g} s")
        if self.step is not None:
            parts.append(f"step {self.step}")
        where = ", ".join(parts)
        who = ""
        if self.phase is not None and self.particle_id is not None:
            who = f"{self.phase} particle {self.particle_id}"
            if self.position is not None:
                who += f" at ({self.position[0]:.6g}, {self.position[1]:.6g}) m"
        what = self.quantity if self.value is None else f"{self.quantity} ({self.value:.6g})"
        head = ": ".join(p for p in (where, who) if p)
        return f"{head}: {what}" if head else what

    def record(self) -> dict:
        """The failure as JSON-ready values (NaN and infinities as strings)."""

        def num(v):
            if v is None:
                return None
            v = float(v)
            return v if math.isfinite(v) else str(v)

        return {
            "message": str(self),
            "quantity": self.quantity,
            "time_s": num(self.time),
            "step": self.step,
            "phase": self.phase,
            "particle_id": None if self.particle_id is None else int(self.particle_id),
            "position_m": None if self.position is None else [num(c) for c in self.position],
            "value": num(self.value),
        }


def check_finite(phase, ids, x, y, arrays) -> None:
    """Raise :class:`FlowFailure` at the first particle with a non-finite value.

    ``arrays`` maps a quantity's name to one array or a tuple of arrays (components)
    of one value per particle; ``x``, ``y`` are positions to report (the last
    finite ones). Names are checked in order, particles by index.
    """
    groups = [(name, arrs if isinstance(arrs, tuple) else (arrs,)) for name, arrs in arrays.items()]
    # fast path, every step: NaN and infinities propagate through sums (a finite total
    # means all values are finite; an overflowing total only leads to the exact search)
    total = 0.0
    for _, arrs in groups:
        for a in arrs:
            if a is not None and a.size:
                total += float(np.sum(a))
    if math.isfinite(total):
        return
    for name, arrs in groups:
        for a in arrs:
            if a is None or a.size == 0:
                continue
            bad = ~np.isfinite(a)
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                pos = (float(x[i]), float(y[i])) if x is not None and x.size > i else None
                raise FlowFailure(f"non-finite {name}", phase=phase, particle_id=int(ids[i]),
                                  position=pos, value=float(a[i]))  # fmt: skip


def check_balance(phase, released, now, gone) -> None:
    """Raise :class:`FlowFailure` if ``now + gone`` (volumes in the domain and removed
    through edges or drains) differs from ``released`` by more than
    :data:`BALANCE_TOL` of it."""
    if released <= 0.0:
        return
    err = (now + gone - released) / released
    if not abs(err) <= BALANCE_TOL:  # also catches NaN
        raise FlowFailure(f"{phase} volume balance off by a relative {err:.3g} "
                          f"(released {released:.6g} m3, in the domain {now:.6g} m3, "
                          f"removed {gone:.6g} m3)", phase=phase, value=err)  # fmt: skip
