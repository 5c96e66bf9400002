"""The stable time step and the particle that sets it.

Per particle ``i`` of either phase::

    dt_i = cfl * min( l_i / (sqrt(g_n h_i) + u_i),  dx / |V_i| )

``l_i`` the smoothing length, ``sqrt(g_n h_i)`` the wave speed of the total height,
``u_i`` the largest normal approach speed of a neighbour (compression; from the
momentum sum), ``|V_i|`` the speed along the bed and ``dx`` the grid spacing (no
particle crosses more than ``cfl`` of a bed cell per step). The absolute speed does
not enter the SPH term: a translating column needs no shorter step, only its
neighbours' approach does. The step is the smallest ``dt_i``, capped at
``max_time_step``.

Examples
--------
>>> from landlab import RasterModelGrid
>>> from landlab_geoflow import SPHTwoPhaseFlow
>>> grid = RasterModelGrid((8, 12))
>>> _ = grid.add_zeros("topographic__elevation", at="node")
>>> hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
>>> hs[(grid.x_of_node > 2) & (grid.x_of_node < 7)] = 1.0
>>> lim = SPHTwoPhaseFlow(grid).time_step_limiter()  # at rest: 0.3 l / sqrt(g h), l = 1.2 m
>>> lim["phase"], lim["term"], round(lim["dt"], 4), round(lim["wave_speed"], 3)
('solid', 'sph', 0.1154, 3.126)
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["particle_time_steps", "time_step_limiter"]


def particle_time_steps(stage, state, cfl, dx) -> dict:
    """Every particle's ``dt_i`` and its two terms (see the module docstring).

    Returns
    -------
    dict
        Per phase key (``"s"``, ``"w"``; a phase without particles is left out) a dict of
        arrays, one value per particle: ``dt`` (the smaller term), ``dt_sph`` (wave speed
        plus compression), ``dt_terrain`` (bed cells per step), ``wave_speed`` and
        ``speed`` (along the bed, m/s).
    """
    out = {}
    for key, p in (("s", state.s), ("w", state.w)):
        c = stage.phase(key) if p.size else None
        if c is None:
            continue
        speed = np.sqrt(p.vx**2 + p.vy**2) * c.sf
        wave = np.sqrt(np.maximum(c.g_n * c.h, 0.0))
        dt_sph = cfl * c.ell / (wave + c.umax + 1e-12)
        dt_ter = cfl * dx / (speed + 1e-12)
        out[key] = dict(dt=np.minimum(dt_sph, dt_ter), dt_sph=dt_sph, dt_terrain=dt_ter,
                        wave_speed=wave, speed=speed)  # fmt: skip
    return out


def time_step_limiter(stage, state, cfl, dx) -> dict:
    """The particle with the smallest ``dt_i`` (see the module docstring).

    Returns
    -------
    dict
        ``dt`` (s, before ``max_time_step``), ``phase`` ("solid"/"water"),
        ``index`` (current array index), ``id`` (persistent id), ``term``
        ("sph": wave speed plus compression, or "terrain": bed cells per step),
        ``smoothing_length``, ``wave_speed``, ``compression_speed`` and
        ``speed`` (m/s) of that particle.
    """
    best = dict(dt=math.inf, phase=None, index=-1, id=-1, term=None, smoothing_length=0.0,
                wave_speed=0.0, compression_speed=0.0, speed=0.0)  # fmt: skip
    ids = {"s": state.sid, "w": state.wid}
    for key, d in particle_time_steps(stage, state, cfl, dx).items():
        c = stage.phase(key)
        i = int(np.argmin(d["dt"]))
        if d["dt"][i] < best["dt"]:
            best = dict(
                dt=float(d["dt"][i]),
                phase="solid" if key == "s" else "water",
                index=i,
                id=int(ids[key][i]),
                term="sph" if d["dt_sph"][i] <= d["dt_terrain"][i] else "terrain",
                smoothing_length=float(c.ell[i]),
                wave_speed=float(d["wave_speed"][i]),
                compression_speed=float(c.umax[i]),
                speed=float(d["speed"][i]),
            )
    return best
