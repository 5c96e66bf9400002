"""Wet/dry fronts of the 2-D solver against the exact dam breaks (docs/flow.md, Fronts).

Three strips, looped across the flow and wide enough for the kernel (more than four
of the largest smoothing lengths):

* **Ritter**: frictionless water on a flat bed, h0 = 2 m, dam at x = 0, t = 1.5 s;
  exact ``h = (2 c0 - x/t)^2 / (9 g)`` on ``-c0 t <= x <= 2 c0 t`` (c0 = sqrt(g h0)).
* **Stoker**: frictionless water on a flat bed wet to h_r = 0.2 m downstream, h0 = 2 m,
  t = 1.5 s, artificial viscosity 1 (a bore): the shock at ``x = s t`` with
  ``h_m``, ``u_m``, ``s`` from the shock conditions (:func:`stoker_state`); its front
  is read where the depth crosses ``(h_m + h_r) / 2``.
* **Mangeney** (Mangeney et al. 2000): dry Coulomb material down a 30 deg plane with
  20 deg friction, h0 = 2 m, t = 4 s; exact ``h = (2 c0 - x/t + m0 t/2)^2 /
  (9 g cos th)`` between ``(m0 t/2 - c0) t`` and ``(m0 t/2 + 2 c0) t`` with
  ``m0 = g cos th (tan th - tan de)``, ``c0 = sqrt(g cos th h0)``.

Fronts are read from the SPH interpolant (``flow.sample``) along the strip's centre
line every 5 mm: the farthest point at 1 %, 5 % and 10 % of h0, interpolated
linearly to the crossing. L1 is ``sum |h - h_exact| / sum h_exact`` over the
rarefaction (Ritter), the fan (Mangeney) or the fan and the plateau (Stoker).

``python -m landlab_geoflow.cases.fronts --out DIR`` runs Ritter and Mangeney with the
three smoothing-length laws (``"covering"``, the default, ``"isotropic"`` and
``"stretched"``) at particles h0/16 (Ritter) and h0/8 (Mangeney), prints the fronts and
writes ``fronts.png`` (computed against exact profiles, fronts marked) and ``fronts.csv``;
``--convergence LAW`` runs Ritter, Mangeney and Stoker with one law at three resolutions.

Examples
--------
>>> import numpy as np
>>> x = np.linspace(-10.0, 20.0, 3001)
>>> h, _ = ritter_exact(x, 1.5, 2.0)
>>> round(front_position(x, h, 0.05 * 2.0), 2), round(float(ritter_exact(0.0, 1.5, 2.0)[0]), 3)
(8.83, 0.889)
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

G = 9.81
H0 = 2.0
LEVELS = (0.01, 0.05, 0.10)

__all__ = [
    "front_position",
    "looped_strip",
    "mangeney_exact",
    "mangeney_strip",
    "ritter_exact",
    "ritter_strip",
    "stoker_exact",
    "stoker_state",
    "stoker_strip",
]


def ritter_exact(x, t, h0=1.0, g=G):
    """Depth and velocity of Ritter's dry-bed dam break (flat, frictionless, dam at 0)."""
    c0 = math.sqrt(g * h0)
    xi = np.asarray(x, dtype=float) / t
    h = np.where(xi < -c0, h0, np.where(xi <= 2 * c0, (2 * c0 - xi) ** 2 / (9 * g), 0.0))
    u = np.where(xi < -c0, 0.0, np.where(xi <= 2 * c0, 2.0 / 3.0 * (c0 + xi), 0.0))
    return h, u


def stoker_state(hl, hr, g=G):
    """Intermediate depth ``h_m``, velocity ``u_m`` and shock speed ``s`` of Stoker's
    wet-bed dam break (depths ``hl`` upstream, ``hr`` downstream)."""
    cl = math.sqrt(g * hl)

    def res(hm):
        return 2 * (cl - math.sqrt(g * hm)) - (hm - hr) * math.sqrt(g * (hm + hr) / (2 * hm * hr))

    hm = brentq(res, hr * (1 + 1e-9), hl)
    um = 2 * (cl - math.sqrt(g * hm))
    return hm, um, hm * um / (hm - hr)


def stoker_exact(x, t, hl, hr, g=G):
    """Depth of Stoker's wet-bed dam break (flat, frictionless bed, dam at x = 0)."""
    hm, um, s = stoker_state(hl, hr, g)
    cl = math.sqrt(g * hl)
    xi = np.asarray(x, dtype=float) / t
    fan = (2 * cl - xi) ** 2 / (9 * g)
    return np.select([xi < -cl, xi < um - math.sqrt(g * hm), xi < s], [hl, fan, hm], default=hr)


def mangeney_exact(x, t, theta=30.0, delta=20.0, h0=1.0, g=G):
    """Depth, velocity, back and front of Mangeney's dam break on a Coulomb incline
    (coordinates along the bed, dam at 0): ``(h, u, back, front)``."""
    th, de = math.radians(theta), math.radians(delta)
    m0 = g * math.cos(th) * (math.tan(th) - math.tan(de))
    c0 = math.sqrt(g * math.cos(th) * h0)
    x = np.asarray(x, dtype=float)
    back = (0.5 * m0 * t - c0) * t
    front = (0.5 * m0 * t + 2 * c0) * t
    fan = (x > back) & (x <= front)
    h = np.where(x <= back, h0, 0.0)
    u = np.where(x <= back, m0 * t, 0.0)
    h = np.where(fan, (2 * c0 - x / t + 0.5 * m0 * t) ** 2 / (9 * g * math.cos(th)), h)
    u = np.where(fan, 2.0 / 3.0 * (c0 + x / t + m0 * t), u)
    return h, u, back, front


def front_position(x, h, level):
    """Farthest ``x`` with ``h >= level``, interpolated linearly to the crossing."""
    idx = np.flatnonzero(np.asarray(h) >= level)
    if idx.size == 0:
        raise ValueError(f"no point reaches the level {level}")
    i = idx[-1]
    if i + 1 < len(x) and h[i] > h[i + 1]:
        return float(x[i] + (h[i] - level) / (h[i] - h[i + 1]) * (x[i + 1] - x[i]))
    return float(x[i])


def looped_strip(nrows, x_left, x_right, res_left, dx=0.25):
    """A flat strip looped across the flow (y), open along it: ``(grid, reservoir)``, the
    reservoir the nodes with ``res_left < x < 0``."""
    from landlab import RasterModelGrid

    ncols = int(round((x_right - x_left) / dx))
    grid = RasterModelGrid((nrows, ncols), xy_spacing=dx, xy_of_lower_left=(x_left + dx / 2, 0.0))
    grid.set_looped_boundaries(True, False)
    grid.add_zeros("topographic__elevation", at="node")
    return grid, (grid.x_of_node > res_left) & (grid.x_of_node < 0.0)


def _measure(flow, phase, exact, window, ymid):
    x = np.arange(window[0] - 2.0, window[1] + 6.0, 0.005)
    h = flow.sample(x, np.full(x.size, ymid), phase)[0]
    he = exact(x)
    w = (x >= window[0]) & (x <= window[1])
    out = {f: (front_position(x, h, f * H0), front_position(x, he, f * H0)) for f in LEVELS}
    out["L1"] = float(np.sum(np.abs(h[w] - he[w])) / np.sum(he[w]))
    out["dam"] = float(flow.sample(np.array([0.0]), np.array([ymid]), phase)[0][0])
    out["profile"] = (x, h, he)
    return out


def ritter_strip(law, dp=0.125, width=12.0, t=1.5):
    """Ritter on a strip with particles at ``dp`` (m): fronts ``{level: (computed,
    exact)}``, ``"L1"``, ``"dam"`` (depth at the dam site) and ``"profile"`` (x, h, h_exact)."""
    from ..flow import SPHTwoPhaseFlow

    grid, res = looped_strip(int(width / 0.25), -30.0, 25.0, -15.0)
    grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    grid.add_field("debris_flow__release_water_thickness", np.where(res, H0, 0.0), at="node")
    flow = SPHTwoPhaseFlow(grid, basal_friction_angle=0.0, particle_spacing=dp,
                           smoothing_length_law=law)  # fmt: skip
    flow.run_one_step(t)
    c0 = math.sqrt(G * H0)
    return _measure(flow, "water", lambda x: ritter_exact(x, t, H0)[0], (-c0 * t, 2 * c0 * t),
                    0.5 * width)  # fmt: skip


def stoker_strip(law, dp=0.125, width=12.0, t=1.5, hr=0.2):
    """Stoker on a strip with particles at ``dp`` (m), the bed wet to ``hr`` over
    ``0 < x < 20`` m: ``{"shock": (computed, exact), "plateau": (computed, exact),
    "L1", "dam", "profile"}``."""
    from ..flow import SPHTwoPhaseFlow

    grid, res = looped_strip(int(width / 0.25), -30.0, 35.0, -15.0)
    x = grid.x_of_node
    grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    wet = (x > 0.0) & (x < 20.0)
    grid.add_field("debris_flow__release_water_thickness",
                   np.where(res, H0, np.where(wet, hr, 0.0)), at="node")  # fmt: skip
    flow = SPHTwoPhaseFlow(grid, basal_friction_angle=0.0, particle_spacing=dp,
                           artificial_viscosity=1.0, smoothing_length_law=law)  # fmt: skip
    flow.run_one_step(t)
    hm, um, s = stoker_state(H0, hr)
    tail = (um - math.sqrt(G * hm)) * t
    xs = np.arange(-math.sqrt(G * H0) * t - 2.0, s * t + 4.0, 0.005)
    h = flow.sample(xs, np.full(xs.size, 0.5 * width), "water")[0]
    he = stoker_exact(xs, t, H0, hr)
    w = (xs >= -math.sqrt(G * H0) * t) & (xs <= s * t)
    plateau = (xs > tail + 0.5) & (xs < s * t - 0.5)
    return {
        "shock": (front_position(xs, h, 0.5 * (hm + hr)), s * t),
        "plateau": (float(h[plateau].mean()), hm),
        "L1": float(np.sum(np.abs(h[w] - he[w])) / np.sum(he[w])),
        "dam": float(flow.sample(np.array([0.0]), np.array([0.5 * width]), "water")[0][0]),
        "profile": (xs, h, he),
    }


def mangeney_strip(law, dp=0.25, width=20.0, t=4.0):
    """Mangeney (30 deg plane, 20 deg friction) on a strip with particles at ``dp`` (m);
    the same record as :func:`ritter_strip`."""
    from ..flow import SPHTwoPhaseFlow

    grid, res = looped_strip(int(width / 0.25), -85.0, 65.0, -60.0)
    grid.add_field("debris_flow__release_solid_thickness", np.where(res, H0, 0.0), at="node")
    flow = SPHTwoPhaseFlow(grid, particle_spacing=dp, bed_slope_angle=30.0,
                           basal_friction_angle=20.0, smoothing_length_law=law)  # fmt: skip
    flow.run_one_step(t)
    _, _, back, front = mangeney_exact(np.zeros(1), t, h0=H0)
    return _measure(flow, "solid", lambda x: mangeney_exact(x, t, h0=H0)[0], (back, front),
                    0.5 * width)  # fmt: skip


def main(argv=None) -> int:
    """Run both cases with the three laws; write ``fronts.png`` and ``fronts.csv``."""
    from ..plotting import plot_fronts

    ap = argparse.ArgumentParser(prog="python -m landlab_geoflow.cases.fronts",
                                 description=__doc__.split("\n\n")[0])  # fmt: skip
    ap.add_argument("--out", type=Path, required=True, help="folder for fronts.png/csv")
    ap.add_argument("--convergence", metavar="LAW", choices=("covering", "isotropic", "stretched"),
                    help="instead: Ritter, Mangeney and Stoker with LAW at three resolutions "
                    "each, into convergence_LAW.csv")  # fmt: skip
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.convergence:
        return _convergence(args.convergence, args.out)
    runs = {}
    for case, fn in (("Ritter", ritter_strip), ("Mangeney", mangeney_strip)):
        for law in ("isotropic", "stretched", "covering"):
            runs[(case, law)] = r = fn(law)
            fr = ", ".join(f"{f:.0%} {r[f][0]:.2f} ({r[f][1]:.2f})" for f in LEVELS)
            print(f"{case:9s} {law:10s} fronts {fr} m; L1 {r['L1']:.2%}; dam {r['dam']:.3f} m")
    with open(args.out / "fronts.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "law", *(f"front_{f:.0%}_m" for f in LEVELS),
                    *(f"exact_{f:.0%}_m" for f in LEVELS), "L1", "dam_depth_m"])  # fmt: skip
        for (case, law), r in runs.items():
            w.writerow([case, law, *(round(r[f][0], 4) for f in LEVELS),
                        *(round(r[f][1], 4) for f in LEVELS), round(r["L1"], 5),
                        round(r["dam"], 4)])  # fmt: skip
    plot_fronts(runs, LEVELS, H0, args.out / "fronts.png")
    print(f"wrote {args.out / 'fronts.png'} and {args.out / 'fronts.csv'}")
    return 0


#: the resolutions of the convergence runs: (particle spacing, strip width) per case
CONVERGENCE_RUNS = {
    "Ritter": ((0.25, 12.0), (0.125, 12.0), (0.0625, 12.0)),
    "Mangeney": ((0.5, 32.0), (0.25, 20.0), (0.125, 24.0)),
    "Stoker": ((0.25, 12.0), (0.125, 12.0), (0.0625, 12.0)),
}


def _convergence(law, out) -> int:
    """Each case of :data:`CONVERGENCE_RUNS` with ``law``: fronts (or the shock and the
    plateau), L1 and the dam-site depth, printed and written to ``convergence_LAW.csv``."""
    fns = {"Ritter": ritter_strip, "Mangeney": mangeney_strip, "Stoker": stoker_strip}
    rows = []
    for case, runs in CONVERGENCE_RUNS.items():
        for dp, width in runs:
            r = fns[case](law, dp=dp, width=width)
            keys = ("shock", "plateau") if case == "Stoker" else LEVELS
            vals = [(str(k), r[k][0], r[k][1]) for k in keys]
            cells = [v for k in vals for v in k[1:]] + [""] * (6 - 2 * len(vals))
            rows.append([case, dp, width, *cells, r["L1"], r["dam"]])
            got = ", ".join(f"{k} {a:.3f} ({b:.3f})" for k, a, b in vals)
            print(f"{case:9s} {law} dp {dp}: {got} m; L1 {r['L1']:.2%}; dam {r['dam']:.4f} m",
                  flush=True)  # fmt: skip
    path = out / f"convergence_{law}.csv"
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "particle_spacing_m", "width_m", "front1_or_shock_m", "exact1_m",
                    "front2_or_plateau_m", "exact2_m", "front3_m", "exact3_m", "L1",
                    "dam_depth_m"])  # fmt: skip
        w.writerows(rows)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
