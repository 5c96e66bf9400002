"""The paper's two-phase dam break (section 3.1, Figure 5; case V8, docs/dewatering.md).

A 10 m high saturated column (rho_s 2400, rho_w 1000, n0 0.42) rests on a
horizontal bed against a right wall; the left dam is removed at t = 0. The
water, drained through the skeleton at a rate set by the terminal velocity
V_T = 5 m/s, runs ahead of the solid; the back of the mass dewaters once its
porosity reaches n_min = 0.40 (two-layer model) or keeps compacting below it
(the "previous model").

The paper gives only the densities, n0, n_min, V_T, the 10 m height and the
snapshot times. Assumed (docs/dewatering.md), each a parameter:

- heights h_s = 5.8 m, h_w = 4.2 m (``composition="porosity"``, consistent
  with n0 = 0.42, the default). The paper's h_s = 6 m, h_w = 4 m
  (``composition="paper_heights"``) contradicts n0 = 0.42: it starts at
  n = 0.40 = n_min;
- a horizontal bed, a 20 m reservoir against the right wall, 250 m of dry bed
  to the left (the open left edge takes what reaches it; tallied as outflow);
- basal friction 30 deg (with 20 deg
  the solid still moves at 19 % of its peak speed at 10 s, while the paper's
  Figure 5a4 shows it at rest), Manning 0.01 for the water, no turbulent
  term, drag exponent m = 1, S_r = 0;
- E_m = 1e7 Pa and k from V_T by the drag-Darcy identity (c_v ~ 1.1e3 m2/s:
  the column drains in ~0.1 s), initial excess pore pressure 0;
- particle spacing 0.2 m, 1-D SPH on a periodic strip of 3 rows.

Examples
--------
>>> r = seed_dam_break(times=(0.0, 0.3), particle_spacing=0.5, consolidation=False)
>>> sorted(r.snapshots.time.values.tolist())
[0.0, 0.3]
>>> bool(r.summary["min_porosity"] >= 0.40 - 1e-12)
True
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import xarray as xr
from landlab import NodeStatus, RasterModelGrid

from ..driver import run_coupled
from ..kernels.closure import closure
from ..model_builder import ModelParameters, build_model
from ..results import CaseResult

__all__ = ["seed_dam_break", "seed_dam_break_model", "profiles", "plot_figure5", "main"]

PAPER_TIMES = (0.0, 1.5, 3.0, 10.0)
SNAPSHOT_FIELDS = (
    "debris_flow__depth",
    "debris_flow__solid_depth",
    "debris_flow__water_depth",
    "debris_flow__porosity",
    "debris_flow__saturated_fraction",
    "debris_flow__air_depth",
    "debris_flow__x_velocity",
    "debris_flow__basal_pore_pressure",
)
FRONT_DEPTH = 0.01  # m: a front is the farthest point with more than this partial depth


def seed_dam_break_model(
    model: str = "two_layer",
    *,
    composition: str = "porosity",
    height: float = 10.0,
    reservoir_length: float = 20.0,
    runout_length: float = 250.0,
    particle_spacing: float = 0.2,
    solid_density: float = 2400.0,
    water_density: float = 1000.0,
    initial_porosity: float = 0.42,
    min_porosity: float = 0.40,
    terminal_velocity: float = 5.0,
    basal_friction_angle: float = 30.0,
    manning_n: float = 0.01,
    oedometric_modulus: float = 1e7,
    consolidation: bool = True,
    flow_options: dict | None = None,
):
    """Build the dam break: returns ``(grid, flow, processes)`` at t = 0.

    ``model`` is ``"two_layer"`` (with :class:`Dewatering`) or ``"previous"``
    (alpha = 1, porosity unclamped). ``processes`` are run after the flow, in
    order, with the same time step. ``flow_options``: further
    :class:`~landlab_geoflow.flow.SPHTwoPhaseFlow` keywords (``time_scheme``,
    ``cfl``, ``partner_coupling``, ...).
    """
    if model not in ("two_layer", "previous"):
        raise ValueError(f"model must be 'two_layer' or 'previous', got {model!r}")
    if composition == "porosity":
        if not (0.0 < initial_porosity < 1.0):
            raise ValueError(f"initial_porosity must be in (0, 1), got {initial_porosity}")
        hs0, hw0 = (1.0 - initial_porosity) * height, initial_porosity * height
    elif composition == "paper_heights":
        hs0, hw0 = 0.6 * height, 0.4 * height
    else:
        raise ValueError(f"composition must be 'porosity' or 'paper_heights', got {composition!r}")
    for name, v in (
        ("height", height),
        ("reservoir_length", reservoir_length),
        ("runout_length", runout_length),
        ("particle_spacing", particle_spacing),
    ):
        if not (v > 0.0 and math.isfinite(v)):
            raise ValueError(f"{name} must be positive, got {v}")
    dx = float(particle_spacing)
    ncols = int(round((reservoir_length + runout_length) / dx)) + 1  # + the wall column
    x0 = -runout_length + 0.5 * dx
    grid = RasterModelGrid((3, ncols), xy_spacing=dx, xy_of_lower_left=(x0, 0.0))
    grid.set_looped_boundaries(True, False)
    grid.status_at_node[grid.nodes[:, -1]] = NodeStatus.CLOSED  # the right dam stays
    grid.add_zeros("topographic__elevation", at="node")
    hs = grid.add_zeros("debris_flow__release_solid_thickness", at="node")
    hw = grid.add_zeros("debris_flow__release_water_thickness", at="node")
    col = (grid.x_of_node > 0.0) & (grid.x_of_node < reservoir_length)
    col &= grid.status_at_node != NodeStatus.CLOSED
    hs[col], hw[col] = hs0, hw0
    two_layer = model == "two_layer"
    built = build_model(
        grid,
        ModelParameters(
            flow=dict(
                solid_density=solid_density,
                water_density=water_density,
                basal_friction_angle=basal_friction_angle,
                manning_n=manning_n,
                terminal_velocity=terminal_velocity,
                drag_exponent=1,
                particle_spacing=dx,
                dimension=1,
            )
            | dict(flow_options or {}),
            closure=dict(min_porosity=min_porosity) if two_layer else None,
            dewatering=two_layer,
            consolidation=dict(oedometric_modulus=oedometric_modulus) if consolidation else None,
        ),
    )
    return grid, built.flow, built.processes


PROFILE_VARIABLES = (
    "solid_height",
    "water_height",
    "height",
    "porosity",
    "saturated_fraction",
    "air_height",
    "solid_velocity",
    "water_velocity",
)


def sph_profile(flow, x, two_layer, n_min, s_r=0.0) -> dict:
    """SPH heights, closure and velocities of both phases at points ``x`` on the strip."""
    y = np.full(x.size, float(flow.grid.y_of_node[flow.grid.number_of_nodes // 2]))
    hs, vs, _ = flow.sample(x, y, "solid")
    hw, vw, _ = flow.sample(x, y, "water")
    n, alpha, h, ha = closure(hs, hw, two_layer, n_min, s_r)
    wet = h > 0.0
    return dict(
        solid_height=hs,
        water_height=hw,
        height=h,
        porosity=np.where(wet, n, np.nan),
        saturated_fraction=np.where(wet, alpha, np.nan),
        air_height=ha,
        solid_velocity=vs,
        water_velocity=vw,
    )


def profiles(snapshots: xr.Dataset) -> xr.Dataset:
    """The SPH profiles along x (``profile_*`` variables on ``x_profile``), renamed."""
    names = {f"profile_{v}": v for v in PROFILE_VARIABLES}
    return snapshots[list(names)].rename(names).rename(x_profile="x")


def _front(x, depth):
    wet = depth > FRONT_DEPTH
    return float(x[wet].min()) if wet.any() else math.nan


def seed_dam_break(
    model: str = "two_layer",
    times=PAPER_TIMES,
    progress: bool | None = False,
    **kwargs,
) -> CaseResult:
    """Run the paper's dam break and return a :class:`CaseResult`.

    Parameters
    ----------
    model : {"two_layer", "previous"}
        With the Dewatering closure (default) or the paper's previous model.
    times : sequence of float
        Output times (s); the run ends at the last one. Default 0, 1.5, 3, 10 s.
    progress : bool or None
        Progress bar (None: only on a terminal).
    **kwargs
        Passed to :func:`seed_dam_break_model` (composition, V_T, spacing, ...).

    Returns
    -------
    CaseResult
        ``snapshots``: node fields (h, h_s, h_w, n, alpha, air, velocity, basal
        pore pressure) at ``times``; ``summary``: per output time the solid and
        water fronts ``front_solid_m``/``front_water_m`` (distance from the dam,
        m, where the partial depth exceeds 1 cm), their ``separation_m``, the
        porosity at the water front, and over the run ``min_porosity``,
        ``max_solid_speed`` (peak), ``final_max_solid_speed``, the time the
        porosity first reached its floor and the volume balance. The porosity
        at the water front is the grid's (``debris_flow__porosity`` at the
        foremost node with more than 1 cm of water) and, as
        ``porosity_at_water_front_sph``, the SPH-sampled one: the latter feels
        the long kernels of the few, widely spaced solid particles of a thin
        front (2 l can reach 30 m at 10 s), so it lies a few per cent below 1.
    """
    times = sorted(float(t) for t in times)
    if not times or times[0] < 0.0:
        raise ValueError("times must be a non-empty sequence of non-negative numbers")
    grid, flow, processes = seed_dam_break_model(model, **kwargs)
    n_min = float(kwargs.get("min_porosity", 0.40))
    vs0, vw0 = flow.solid_volume, flow.water_volume
    track = dict(peak_vs=0.0, min_n=1.0, floor_time=math.nan)

    xp = np.arange(-kwargs.get("runout_length", 250.0), kwargs.get("reservoir_length", 20.0),
                   0.5 * kwargs.get("particle_spacing", 0.2))  # fmt: skip
    two = model == "two_layer"
    recorded = {}

    def record(t):
        for T in times:
            if abs(t - T) <= 1e-9 * max(1.0, T) and T not in recorded:
                recorded[T] = sph_profile(flow, xp, two, n_min)

    record(0.0)

    def on_step(t):
        record(t)
        p = flow.solid_particles
        if p.size:
            track["peak_vs"] = max(track["peak_vs"], float(np.abs(p.vx).max()))
            n = flow.solid_state["n"]
            nm = float(n.min())
            track["min_n"] = min(track["min_n"], nm)
            if math.isnan(track["floor_time"]) and nm <= n_min + 1e-12:
                track["floor_time"] = t

    n0 = flow.solid_state["n"]
    if n0.size:
        track["min_n"] = float(n0.min())
        if n0.min() <= n_min + 1e-12:
            track["floor_time"] = 0.0
    rec = run_coupled(
        flow,
        processes,
        end_time=times[-1],
        output_times=times,
        snapshot_fields=SNAPSHOT_FIELDS,
        progress=progress,
        on_step=on_step,
    )
    ts = sorted(recorded)
    snaps = rec.snapshots.assign_coords(
        x_profile=("x_profile", xp, {"units": "m", "long_name": "x along the strip"})
    )
    for v in PROFILE_VARIABLES:
        snaps[f"profile_{v}"] = (("time", "x_profile"), np.array([recorded[t][v] for t in ts]))
    prof = profiles(snaps)
    x = prof.x.values
    per_time = []
    for i, t in enumerate(prof.time.values):
        hs, hw = prof["solid_height"].values[i], prof["water_height"].values[i]
        xs, xw = _front(x, hs), _front(x, hw)
        n = prof["porosity"].values[i]
        iw = (
            int(np.argmin(np.where(hw > FRONT_DEPTH, x, np.inf))) if (hw > FRONT_DEPTH).any() else 0
        )
        node = rec.snapshots.isel(time=i, y=rec.snapshots.sizes["y"] // 2)
        nx = node.x.values
        nw = node["debris_flow__water_depth"].values > FRONT_DEPTH
        jw = int(np.argmin(np.where(nw, nx, np.inf))) if nw.any() else 0
        per_time.append(
            dict(
                time_s=float(t),
                front_solid_m=-xs,
                front_water_m=-xw,
                separation_m=xs - xw,
                porosity_at_water_front=float(node["debris_flow__porosity"].values[jw]),
                porosity_at_water_front_sph=float(n[iw]),
            )
        )
    ps = flow.solid_particles
    summary = dict(
        model=model,
        snapshots=per_time,
        min_porosity=track["min_n"],
        floor_time_s=track["floor_time"],
        max_solid_speed=track["peak_vs"],
        final_max_solid_speed=float(np.abs(ps.vx).max()) if ps.size else 0.0,
        solid_volume_initial=vs0,
        water_volume_initial=vw0,
        solid_volume_balance=flow.solid_volume + flow.outflow_solid_volume - vs0,
        water_volume_balance=flow.water_volume + flow.outflow_water_volume - vw0,
        wall_time_s=rec.wall_time,
        particle_steps_per_second=rec.particle_steps_per_second,
    )
    comps = dict(flow=flow)
    for c in processes:
        comps[type(c).__name__] = c
    return CaseResult(grid=grid, snapshots=snaps, summary=summary, components=comps)


def plot_figure5(results: dict, path, xlim=(-120.0, 25.0)):
    """Profiles of h, h_s, h_w and n at the output times, one row per model (Figure 5).

    ``results``: model name -> :class:`CaseResult` of :func:`seed_dam_break`;
    drawn by :func:`landlab_geoflow.plotting.plot_profiles`.
    """
    from ..plotting import plot_profiles

    prof = {m: profiles(r.snapshots) for m, r in results.items()}
    return plot_profiles(prof, path, xlim=xlim, wet_depth=FRONT_DEPTH)


def main(argv=None) -> int:
    """``python -m landlab_geoflow.cases.dam_break --out DIR``: Figure 5 PNG and profile CSV."""
    ap = argparse.ArgumentParser(description=main.__doc__)
    ap.add_argument("--out", default="runs/dam_break", help="output folder")
    ap.add_argument("--composition", default="porosity", choices=["porosity", "paper_heights"])
    ap.add_argument("--spacing", type=float, default=0.2, help="particle spacing (m)")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    for m in ("two_layer", "previous"):
        results[m] = seed_dam_break(
            m, composition=args.composition, particle_spacing=args.spacing, progress=None
        )
        for s in results[m].summary["snapshots"]:
            print(
                f"{m:9s} t={s['time_s']:5.1f} s  solid front {s['front_solid_m']:7.2f} m  "
                f"water front {s['front_water_m']:7.2f} m  "
                f"separation {s['separation_m']:6.2f} m  "
                f"n(water front) {s['porosity_at_water_front']:.3f}"
            )
        print(f"{m:9s} min n {results[m].summary['min_porosity']:.4f}")
    plot_figure5(results, out / "figure5_dam_break.png")
    prof = xr.concat([profiles(results[m].snapshots) for m in results], dim="model")
    prof = prof.assign_coords(model=list(results))
    from ..terrain_io import atomic_path

    with atomic_path(out / "profiles.csv") as tmp:
        prof.drop_vars([v for v in ("y",) if v in prof.coords]).to_dataframe().to_csv(tmp)
    print(f"wrote {out / 'figure5_dam_break.png'} and {out / 'profiles.csv'}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
