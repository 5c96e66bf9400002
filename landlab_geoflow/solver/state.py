"""Two-phase particle state: the solid and water particle sets and what follows them.

:class:`TwoPhaseState` owns the two :class:`~landlab_geoflow.particles.ParticleSet`
objects, their persistent ids, the per-solid excess pore pressures handed
over by PoreConsolidation, the per-id flags of the neighbour lists, the outflow
tallies and the closure mode in use. Removing particles (open edges, drained
water) and re-ordering them (spatial sorting) keep all of these aligned.

Examples
--------
>>> import numpy as np
>>> from landlab_geoflow.particles import ParticleSet
>>> z, one = np.zeros(2), np.ones(2)
>>> kw = dict(y=z, vx=z, vy=z, volume=one, height=one, smoothing_length=one)
>>> s = ParticleSet("solid", x=np.array([0.0, 1.0]), **kw)
>>> w = ParticleSet("water", x=np.array([1.0, 0.0]), **kw)
>>> st = TwoPhaseState(s, w)
>>> st.remove("s", np.array([True, False])), st.outflow_solid, st.sid.tolist()
(True, 1.0, [1])
"""

from __future__ import annotations

import numpy as np

from ..particles import ParticleSet
from .parameters import ClosureMode

__all__ = ["ReadOnlyParticles", "TwoPhaseState"]


class ReadOnlyParticles:
    """Read-only view of a particle set (arrays cannot be written)."""

    def __init__(self, pset: ParticleSet, ids: np.ndarray):
        self._p = pset
        self._ids = ids

    def _ro(self, arr):
        view = arr.view()
        view.flags.writeable = False
        return view

    x = property(lambda self: self._ro(self._p.x), doc="x position (m)")
    y = property(lambda self: self._ro(self._p.y), doc="y position (m)")
    vx = property(lambda self: self._ro(self._p.vx), doc="x velocity (m/s)")
    vy = property(lambda self: self._ro(self._p.vy), doc="y velocity (m/s)")
    volume = property(lambda self: self._ro(self._p.volume), doc="partial volume (m3)")
    height = property(lambda self: self._ro(self._p.height), doc="partial height (m)")
    smoothing_length = property(
        lambda self: self._ro(self._p.smoothing_length), doc="SPH smoothing length (m)"
    )
    ids = property(lambda self: self._ro(self._ids), doc="persistent particle ids")

    @property
    def size(self) -> int:
        """Number of particles."""
        return self._p.size

    def __len__(self):
        return self._p.size


class TwoPhaseState:
    """The particle sets of both phases and the per-particle data that follow them."""

    def __init__(self, solid: ParticleSet, water: ParticleSet):
        self.s, self.w = solid, water
        self.sid = np.arange(solid.size, dtype=np.int64)
        self.wid = np.arange(water.size, dtype=np.int64)
        # by particle id: smoothing lengths that grew fast get the wider list bound
        self.wide_s = np.zeros(solid.size, dtype=bool)
        self.wide_w = np.zeros(water.size, dtype=bool)
        self.dp_b = np.zeros(solid.size)  # basal excess pore pressure (Pa) per solid
        self.dp_mean = np.zeros(solid.size)  # depth-averaged excess pore pressure (Pa)
        self.outflow_solid = 0.0
        self.outflow_water = 0.0
        self.closure = ClosureMode()  # the closure in use (Dewatering selects it)

    def phase(self, key):
        """The particle set of phase ``key`` ("s" or "w")."""
        return self.s if key == "s" else self.w

    def remove(self, key, gone, tally=True):
        """Take the particles flagged ``gone`` out through an open edge (outflow
        tallies, unless ``tally`` is False); True if any."""
        if not gone.any():
            return False
        p = self.phase(key)
        vol = float(p.volume[gone].sum()) if tally else 0.0
        keep = ~gone
        if key == "s":
            self.outflow_solid += vol
            self.s = p.select(keep)
            self.sid = self.sid[keep]
            self.dp_b = self.dp_b[keep]
            self.dp_mean = self.dp_mean[keep]
        else:
            self.outflow_water += vol
            self.w = p.select(keep)
            self.wid = self.wid[keep]
        return True

    def set_pore_pressure(self, basal_excess, mean_excess):
        """Set the basal and depth-averaged excess pore pressure (Pa) of every solid."""
        b = np.ascontiguousarray(basal_excess, dtype=np.float64)
        m = np.ascontiguousarray(mean_excess, dtype=np.float64)
        if b.shape != (self.s.size,) or m.shape != (self.s.size,):
            raise ValueError(f"pore pressures need one value per solid particle ({self.s.size})")
        if not (np.all(np.isfinite(b)) and np.all(np.isfinite(m))):
            raise ValueError("pore pressures must be finite")
        self.dp_b = b.copy()
        self.dp_mean = m.copy()

    def set_velocity(self, phase, vx, vy):
        """Set the velocity (m/s; scalars or one value per particle) of ``phase``."""
        if phase not in ("solid", "water"):
            raise ValueError(f"phase must be 'solid' or 'water', got {phase!r}")
        p = self.s if phase == "solid" else self.w
        vx = np.broadcast_to(np.asarray(vx, dtype=np.float64), (p.size,))
        vy = np.broadcast_to(np.asarray(vy, dtype=np.float64), (p.size,))
        if not (np.all(np.isfinite(vx)) and np.all(np.isfinite(vy))):
            raise ValueError("velocities must be finite")
        p.vx = np.ascontiguousarray(vx, dtype=np.float64).copy()
        p.vy = np.ascontiguousarray(vy, dtype=np.float64).copy()

    def take_water(self, volume):
        """Take ``volume`` (m3, one value per water particle, each in [0, particle
        volume]) out of the water particles (no outflow tally); a particle left with
        less than 1e-12 of its volume goes whole. Returns the volume removed from each."""
        w = self.w
        dv = np.ascontiguousarray(volume, dtype=np.float64)
        if dv.shape != (w.size,):
            raise ValueError(f"volume needs one value per water particle ({w.size})")
        if not np.all(np.isfinite(dv)) or np.any(dv < 0.0) or np.any(dv > w.volume):
            raise ValueError("volume must be finite and in [0, particle volume]")
        if w.size == 0 or not np.any(dv > 0.0):
            return np.zeros(w.size)
        left = w.volume - dv
        gone = left <= 1e-12 * w.volume
        removed = np.where(gone, w.volume, dv)
        w.volume = np.where(gone, 0.0, left)
        if gone.any():
            self.w = w.select(~gone)
            self.wid = self.wid[~gone]
        return removed

    def add_volume(self, key, volume):
        """Add ``volume`` (m3, one value >= 0 per particle of phase ``key``) at rest:
        each particle's momentum is kept, so its velocity falls by ``V / (V + dV)``."""
        p = self.phase(key)
        dv = np.ascontiguousarray(volume, dtype=np.float64)
        if dv.shape != (p.size,):
            raise ValueError(f"volume needs one value per {p.phase} particle ({p.size})")
        if not np.all(np.isfinite(dv)) or np.any(dv < 0.0):
            raise ValueError("added volumes must be finite and >= 0")
        new = p.volume + dv
        keep = np.where(new > 0.0, p.volume / np.where(new > 0.0, new, 1.0), 1.0)
        p.vx = p.vx * keep
        p.vy = p.vy * keep
        p.volume = new

    def add_water(self, x, y, volume, height, smoothing_length):
        """Append water particles at rest (new ids after every id given so far)."""
        w = self.w
        n = np.asarray(x).shape[0]
        z = np.zeros(n)
        add = ParticleSet("water", x=x, y=y, vx=z, vy=z, volume=volume, height=height,
                          smoothing_length=smoothing_length)  # fmt: skip
        self.w = ParticleSet("water", **{k: np.concatenate((a, getattr(add, k)))
                                        for k, a in w.arrays().items()})  # fmt: skip
        first = max(self.wide_w.size, int(self.wid.max()) + 1 if self.wid.size else 0)
        self.wid = np.concatenate((self.wid, np.arange(first, first + n, dtype=np.int64)))
        self.wide_w = np.concatenate((self.wide_w, np.zeros(first + n - self.wide_w.size, bool)))

    def sort(self, cell, xmin, ymin):
        """Re-order both phases by cell of side ``cell`` (memory locality of the pair
        loops). Deterministic (positions only); ids and pore pressures follow."""
        for key in ("s", "w"):
            p = self.phase(key)
            if p.size < 2:
                continue
            cx = np.floor((p.x - xmin) / cell).astype(np.int64)
            cy = np.floor((p.y - ymin) / cell).astype(np.int64)
            order = np.lexsort((p.x, cx, cy))
            sorted_p = ParticleSet(p.phase, **{k: a[order] for k, a in p.arrays().items()})
            if key == "s":
                self.s = sorted_p
                self.sid = self.sid[order]
                self.dp_b = self.dp_b[order]
                self.dp_mean = self.dp_mean[order]
            else:
                self.w = sorted_p
                self.wid = self.wid[order]
        self.wide_s[:] = False
        self.wide_w[:] = False
