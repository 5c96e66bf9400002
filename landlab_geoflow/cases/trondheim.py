"""The Trondheim (NTNU) screen flume of the paper's section 3.2 (Figures 6-9; case V9).

25 L of saturated debris (solid concentration 0.60: V_s = 15 L, V_w = 10 L,
n0 = 0.40; rho_s 2750, rho_w 1000, mixture 2050) is released at the top of a
6 m x 0.3 m channel at 17 degrees that ends in a 4 m x 2.2 m deposition area at
2 degrees; a permeable bottom screen in the lower channel drains the flow.

The paper does not give the screen's position and length, V_T, E_m, friction
or n_min. Choices (each a parameter of :func:`trondheim_flume_model`):

- screen: 1.0 m long, from 4.4 m to 5.4 m along the bed (the lower channel,
  upstream of the deposition area, as drawn in the paper's Figure 6; 5.0 m,
  the second gauge, lies over it); open-area ratio 1, conductance
  0.1 m/s (a coarse grate: the soil, not the screen, limits the outflow);
- release: the 25 L fill the first 0.6 m of the channel (uniform, 0.139 m
  vertical thickness) behind a gate that opens at t = 0;
- basal friction 26.5 deg (a rounded gravel-sand mix), calibrated between two
  of the paper's observations: with 26 deg the high-permeability run traps only
  88 % of the solid on or above the screen (the paper: "almost the whole
  material"), with 27 deg the base (low-permeability) run no longer reaches the
  deposition area (the paper: a 2 cm deposit there) and with 28 deg it never
  reaches the 5.6 m gauge (Figure 8 shows it does); Manning 0.02 for the water;
- soil permeability through the terminal velocity of the drag law:
  ``permeability="low"``: V_T = 2e-3 m/s (k ~ 1e-4 m/s, a silty-sandy
  debris; phases nearly locked, slow dewatering, the paper's base case) and
  ``"high"``: V_T = 5e-2 m/s (k ~ 3e-3 m/s, clean sand-gravel: the water
  leaves the skeleton in the channel and the mass stops on the screen);
- E_m = 2e5 Pa (a loose, freshly deposited granular mass; c_v = k E_m /
  (rho_w g) ~ 2e-3 m2/s for "low", so the release keeps its pore pressure
  down the channel), initial pore pressure ratio r_u0 = 1 (a liquefied
  release: the experiment's debris was mixed to a slurry; with r_u0 = 0.65
  the undrained unloading of the thinning low-permeability mass, the loading
  term of the column equation, cancels the excess pressure within the first
  metres and the base case is *less* mobile than the drained high-permeability
  one, the opposite of the paper's Figures 7 and 9),
  n_min = 0.35 (the skeleton compacts by 5 % of the volume before
  desaturating), S_r = 0;
- grid: the synthetic flume DEM at 2.5 cm cells, particles at 2.5 cm.

Gauges: flow height at 2.6, 5.0 and 5.6 m along the bed on the channel axis
(the paper's fh-1, fh-2, fh-4).

Examples
--------
>>> r = trondheim_flume(end_time=0.2, cell_size=0.05)
>>> r.gauges.gauge.values.tolist()
['fh-1', 'fh-2', 'fh-4']
>>> abs(r.summary["water_volume_balance"]) < 1e-12
True
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import xarray as xr
from landlab import NodeStatus

from ..driver import run_coupled
from ..kernels.closure import closure
from ..model_builder import ModelParameters, build_model
from ..results import CaseResult
from ..synthetic_dem import trondheim_flume as flume_dem
from ..terrain_io import atomic_path

__all__ = [
    "GAUGES",
    "main",
    "trondheim_flume",
    "trondheim_flume_model",
    "write_figures",
    "write_gauges_csv",
]

#: Flow-height gauges: name -> distance along the bed from the channel top (m)
GAUGES = {"fh-1": 2.6, "fh-2": 5.0, "fh-4": 5.6}
TERMINAL_VELOCITY = {"low": 2e-3, "high": 5e-2}
ARRIVAL_HEIGHT = 0.005  # m: a gauge sees the front when the flow height first exceeds this
SNAPSHOT_FIELDS = (
    "debris_flow__depth",
    "debris_flow__solid_depth",
    "debris_flow__water_depth",
    "debris_flow__air_depth",
    "debris_flow__porosity",
    "debris_flow__speed",
    "debris_flow__basal_pore_pressure",
    "drainage_screen__drained_water_depth",
)


def trondheim_flume_model(
    permeability: str = "low",
    *,
    screen: bool = True,
    cell_size: float = 0.025,
    screen_start: float = 4.4,
    screen_length: float = 1.0,
    release_length: float = 0.6,
    solid_volume: float = 0.015,
    water_volume: float = 0.010,
    solid_density: float = 2750.0,
    water_density: float = 1000.0,
    basal_friction_angle: float = 26.5,
    manning_n: float = 0.02,
    terminal_velocity: float | None = None,
    oedometric_modulus: float = 2e5,
    initial_pore_pressure_ratio: float = 1.0,
    min_porosity: float = 0.35,
    screen_permeability: float = 0.1,
    flow_options: dict | None = None,
):
    """Build the flume: returns ``(grid, flow, processes, screen_component)``.

    ``flow_options``: further :class:`~landlab_geoflow.flow.SPHTwoPhaseFlow` keywords
    (``time_scheme``, ``cfl``, ``partner_coupling``, ...).
    """
    if permeability not in TERMINAL_VELOCITY:
        raise ValueError(f"permeability must be 'low' or 'high', got {permeability!r}")
    vt = TERMINAL_VELOCITY[permeability] if terminal_velocity is None else terminal_velocity
    for name, v in (("solid_volume", solid_volume), ("water_volume", water_volume),
                    ("release_length", release_length)):  # fmt: skip
        if not (v > 0.0 and math.isfinite(v)):
            raise ValueError(f"{name} must be positive, got {v}")
    dem = flume_dem(cell_size=cell_size, screen_start=screen_start, screen_length=screen_length)
    grid = dem.grid
    s = grid.at_node["flume__bed_distance"]
    open_ = grid.status_at_node != NodeStatus.CLOSED
    if not screen:
        grid.at_node["drainage_screen__mask"][:] = 0
    rel = open_ & (s >= 0.0) & (s <= release_length) & (grid.x_of_node >= 0.0)
    area = rel.sum() * grid.dx * grid.dy
    if area <= 0.0:
        raise ValueError("release_length: the release covers no open node")
    grid.add_zeros("debris_flow__release_solid_thickness", at="node")[rel] = solid_volume / area
    grid.add_zeros("debris_flow__release_water_thickness", at="node")[rel] = water_volume / area
    model = build_model(
        grid,
        ModelParameters(
            flow=dict(
                solid_density=solid_density,
                water_density=water_density,
                basal_friction_angle=basal_friction_angle,
                manning_n=manning_n,
                terminal_velocity=vt,
                particle_spacing=cell_size,
                arrival_depth=ARRIVAL_HEIGHT,
                max_time_step=0.05,
            )
            | dict(flow_options or {}),
            closure=dict(min_porosity=min_porosity),
            dewatering=True,
            consolidation=dict(
                oedometric_modulus=oedometric_modulus,
                initial_pore_pressure_ratio=initial_pore_pressure_ratio,
            ),
            screen=dict(screen_permeability=screen_permeability) if screen else None,
        ),
    )
    return grid, model.flow, model.processes, model.screen


def _gauge_points(grid):
    """x, y of each gauge on the channel axis (from the bed-distance field)."""
    nr, nc = grid.shape
    row = nr // 2
    s = np.asarray(grid.at_node["flume__bed_distance"]).reshape(nr, nc)[row]
    x = np.asarray(grid.x_of_node).reshape(nr, nc)[row]
    ok = s > -1.0
    xs = np.interp(list(GAUGES.values()), s[ok], x[ok])
    return xs, np.full(xs.size, float(grid.y_of_node.reshape(nr, nc)[row, 0]))


def trondheim_flume(
    permeability: str = "low",
    *,
    screen: bool = True,
    end_time: float = 10.0,
    output_times=None,
    gauge_interval: float = 0.02,
    progress: bool | None = False,
    **kwargs,
) -> CaseResult:
    """Run the flume to ``end_time`` (default 10 s) and return a :class:`CaseResult`.

    ``.grid`` holds the state at the end (with ``drainage_screen__mask``);
    ``.gauges`` the flow height (solid + water + air, vertical, m) at the gauges
    every ``gauge_interval`` seconds; ``.snapshots`` node fields at
    ``output_times`` (default 0, 1, 1.5, 6 and ``end_time``, Figure 6's times);
    ``.summary``: deposit over the screen (``screen_deposit_m``: the largest
    cross-channel mean of the total deposit thickness along the screen, m; and
    the largest node value ``screen_deposit_node_max_m``), the maximum deposit
    in the deposition area (beyond 6 m along the bed; thickness at a 12.5 cm
    footprint, :func:`deposit_thickness`), trapped solid fraction (on or above
    the screen's lower end), front arrival times at the gauges, runout, volume
    balances and drained volume.
    """
    grid, flow, processes, scr = trondheim_flume_model(permeability, screen=screen, **kwargs)
    if output_times is None:
        output_times = [t for t in (0.0, 1.0, 1.5, 6.0) if t < end_time] + [end_time]
    gx, gy = _gauge_points(grid)
    times, heights = [], []
    next_t = [0.0]

    dew_min = processes[0].min_porosity

    def height_at_gauges():
        """Total flow height (solid + water + air) by the two-layer closure of SPH heights."""
        hs = flow.sample(gx, gy, "solid")[0]
        hw = flow.sample(gx, gy, "water")[0]
        _, _, h, _ = closure(hs, hw, True, dew_min, 0.0)
        return h

    def on_step(t):
        if t + 1e-12 >= next_t[0]:
            times.append(t)
            heights.append(height_at_gauges())
            next_t[0] += gauge_interval

    on_step(0.0)
    vs0, vw0 = flow.solid_volume, flow.water_volume
    rec = run_coupled(flow, processes, end_time=end_time, output_times=output_times,
                      snapshot_fields=SNAPSHOT_FIELDS, progress=progress,
                      on_step=on_step)  # fmt: skip
    gauges = xr.Dataset(
        {"flow_height": (("time", "gauge"), np.array(heights), {"units": "m"})},
        coords={
            "time": ("time", np.array(times), {"units": "s"}),
            "gauge": ("gauge", list(GAUGES)),
            "bed_distance": ("gauge", list(GAUGES.values()), {"units": "m"}),
        },
    )
    at = grid.at_node
    s = at["flume__bed_distance"]
    mask = at["drainage_screen__mask"] == 1 if screen else np.zeros(grid.number_of_nodes, bool)
    start = kwargs.get("screen_start", 4.4)
    end = start + kwargs.get("screen_length", 1.0)
    over = (s >= start) & (s <= end) & (grid.status_at_node != NodeStatus.CLOSED)
    depth = deposit_thickness(grid)
    width_mean = _width_mean_profile(grid, depth)
    depo = (s > 6.0) & (grid.status_at_node != NodeStatus.CLOSED)
    sp = flow.solid_particles

    s_at = _bed_distance_at(grid, sp.x, sp.y)
    trapped = float(sp.volume[s_at <= end].sum()) / vs0 if sp.size else 0.0
    h_series = gauges.flow_height.values
    arrival = {}
    for j, name in enumerate(GAUGES):
        hit = np.nonzero(h_series[:, j] > ARRIVAL_HEIGHT)[0]
        arrival[name] = float(gauges.time.values[hit[0]]) if hit.size else math.nan
    drained = scr.drained_water_volume if scr is not None else 0.0
    reach = s[(depth > 0.002) & (grid.status_at_node != NodeStatus.CLOSED)]
    summary = dict(
        permeability=permeability,
        screen=bool(screen),
        end_time_s=float(rec.end_time),
        screen_deposit_m=float(width_mean(start, end)),
        screen_deposit_node_max_m=float(depth[over].max()) if over.any() else 0.0,
        deposition_area_max_m=float(depth[depo].max()) if depo.any() else 0.0,
        deposition_area_solid_volume_m3=float(
            at["debris_flow__solid_depth"][depo].sum() * grid.dx * grid.dy
        ),  # fmt: skip
        trapped_solid_fraction=trapped,
        arrival_time_s=arrival,
        runout_m=float(reach.max()) if reach.size else 0.0,
        drained_water_volume_m3=drained,
        solid_volume_balance=flow.solid_volume + flow.outflow_solid_volume - vs0,
        water_volume_balance=flow.water_volume + flow.outflow_water_volume + drained - vw0,
        max_basal_pore_pressure_over_screen_pa=float(
            np.abs(at["debris_flow__basal_pore_pressure"][mask & _interior(grid, mask)]).max()
        )
        if (mask & _interior(grid, mask)).any()
        else 0.0,  # fmt: skip
        wall_time_s=rec.wall_time,
        particle_steps_per_second=rec.particle_steps_per_second,
    )
    comps = dict(flow=flow)
    for c in processes:
        comps[type(c).__name__] = c
    return CaseResult(grid=grid, snapshots=rec.snapshots, gauges=gauges, summary=summary,
                      components=comps)  # fmt: skip


def deposit_thickness(grid, window: int = 5):
    """Total deposit thickness (solid + water + air, m) at the scale of a gauge footprint.

    ``debris_flow__depth`` averaged over a ``window`` x ``window`` block of open
    nodes (12.5 cm at the default 2.5 cm cells): node totals of a particle set
    whose spacing equals the cell size fluctuate by tens of per cent from node
    to node, a laser or ruler reading of a deposit does not.
    """
    from scipy.ndimage import uniform_filter

    nr, nc = grid.shape
    d = np.asarray(grid.at_node["debris_flow__depth"], dtype=float).reshape(nr, nc)
    op = (grid.status_at_node != NodeStatus.CLOSED).reshape(nr, nc).astype(float)
    num = uniform_filter(d * op, size=window, mode="constant")
    den = uniform_filter(op, size=window, mode="constant")
    out = np.where(op > 0, num / np.where(den > 0, den, 1.0), 0.0)
    return out.ravel()


def _width_mean_profile(grid, depth):
    """Maximum over [s0, s1] along the channel of the cross-channel mean deposit."""
    nr, nc = grid.shape
    d = np.asarray(depth).reshape(nr, nc)
    s = np.asarray(grid.at_node["flume__bed_distance"]).reshape(nr, nc)
    op = (grid.status_at_node != NodeStatus.CLOSED).reshape(nr, nc)
    ncol = op.sum(axis=0)
    mean = np.where(ncol > 0, (d * op).sum(axis=0) / np.maximum(ncol, 1), 0.0)
    scol = np.where(op, s, -np.inf).max(axis=0)

    def peak(s0, s1):
        sel = (scol >= s0) & (scol <= s1)
        return mean[sel].max() if sel.any() else 0.0

    return peak


def _interior(grid, mask):
    """Nodes of ``mask`` whose 8 neighbours are all in ``mask`` (away from its edges)."""
    nr, nc = grid.shape
    m = np.asarray(mask).reshape(nr, nc)
    inner = m.copy()
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            inner &= np.roll(np.roll(m, dr, 0), dc, 1)
    return inner.ravel()


def _bed_distance_at(grid, x, y):
    nr, nc = grid.shape
    c = np.clip(np.rint((np.asarray(x) - grid.x_of_node[0]) / grid.dx), 0, nc - 1).astype(int)
    r = np.clip(np.rint((np.asarray(y) - grid.y_of_node[0]) / grid.dy), 0, nr - 1).astype(int)
    return np.asarray(grid.at_node["flume__bed_distance"]).reshape(nr, nc)[r, c]


def write_gauges_csv(result, path) -> Path:
    """Gauge time series as CSV: time (s) and one flow-height column (m) per gauge."""
    g = result.gauges
    names = [str(n) for n in g.gauge.values]
    header = "time_s," + ",".join(f"{n}_flow_height_m" for n in names)
    data = np.column_stack((g.time.values, g.flow_height.values))
    with atomic_path(path) as tmp:
        np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.6g")
    return Path(path)


def write_figures(result, out_dir, compare=None) -> list[Path]:
    """Gauges CSV and PNG, deposit PNG into ``out_dir``; ``compare`` adds runs to the gauges."""
    from ..plotting import plot_deposit, plot_gauges

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = {"with screen" if result.summary.get("screen", True) else "no screen": result}
    runs.update(compare or {})
    return [
        write_gauges_csv(result, out / "gauges.csv"),
        plot_gauges(runs, out / "gauges.png"),
        plot_deposit(result, out / "deposit.png"),
    ]


def main(argv=None) -> int:  # pragma: no cover - exercised by the tutorial and docs
    """``python -m landlab_geoflow.cases.trondheim --out DIR``: gauges CSV/PNG, deposit PNG."""
    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--out", default="runs/trondheim_flume")
    ap.add_argument("--permeability", default="low", choices=sorted(TERMINAL_VELOCITY))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    r = trondheim_flume(args.permeability, progress=None)
    ref = trondheim_flume(args.permeability, screen=False, progress=None)
    for k, v in r.summary.items():
        print(f"{k}: {v}")
    for p in write_figures(r, out, compare={"no screen": ref}):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
