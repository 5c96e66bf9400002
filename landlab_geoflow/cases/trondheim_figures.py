"""Figures and tables of the Trondheim flume case: gauges (Figure 8) and deposits (Figure 7)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from landlab import NodeStatus

from ..terrain_io import atomic_path

__all__ = ["write_gauges_csv", "plot_gauges", "plot_deposit", "write_figures"]


def write_gauges_csv(result, path) -> Path:
    """Gauge time series as CSV: time (s) and one flow-height column (m) per gauge."""
    g = result.gauges
    names = [str(n) for n in g.gauge.values]
    header = "time_s," + ",".join(f"{n}_flow_height_m" for n in names)
    data = np.column_stack((g.time.values, g.flow_height.values))
    with atomic_path(path) as tmp:
        np.savetxt(tmp, data, delimiter=",", header=header, comments="", fmt="%.6g")
    return Path(path)


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_gauges(results: dict, path) -> Path:
    """Flow height at the gauges against time, one line per run (like the paper's Figure 8)."""
    plt = _plt()
    first = next(iter(results.values()))
    names = [str(n) for n in first.gauges.gauge.values]
    fig, axes = plt.subplots(len(names), 1, figsize=(7, 2.3 * len(names)), sharex=True)
    for ax, name in zip(np.atleast_1d(axes), names, strict=True):
        for label, r in results.items():
            g = r.gauges.sel(gauge=name)
            ax.plot(g.time.values, 100 * g.flow_height.values, label=label)
        s = float(first.gauges.bed_distance.sel(gauge=name))
        ax.set_title(f"{name} at {s:g} m along the bed", fontsize=9)
        ax.set_ylabel("flow height (cm)")
    np.atleast_1d(axes)[0].legend(fontsize=8)
    np.atleast_1d(axes)[-1].set_xlabel("time (s)")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return Path(path)


def plot_deposit(result, path) -> Path:
    """Final solid, water and air thickness maps and the screen outline (like Figure 7)."""
    plt = _plt()
    grid = result.grid
    nr, nc = grid.shape
    x = grid.x_of_node.reshape(nr, nc)[0]
    y = grid.y_of_node.reshape(nr, nc)[:, 0]
    closed = (grid.status_at_node == NodeStatus.CLOSED).reshape(nr, nc)
    layers = [("debris_flow__solid_depth", "solid"), ("debris_flow__water_depth", "water"),
              ("debris_flow__air_depth", "air")]  # fmt: skip
    fig, axes = plt.subplots(len(layers), 1, figsize=(10, 2.2 * len(layers)), sharex=True)
    mask = np.asarray(grid.at_node["drainage_screen__mask"]).reshape(nr, nc)
    for ax, (name, label) in zip(axes, layers, strict=True):
        v = 100 * np.asarray(grid.at_node[name]).reshape(nr, nc)
        v = np.ma.masked_where(closed | (v <= 0.0), v)
        im = ax.pcolormesh(x, y, v, shading="nearest", cmap="viridis")
        ax.contour(x, y, closed.astype(float), levels=[0.5], colors="k", linewidths=0.5)
        if mask.any():
            ax.contour(x, y, mask.astype(float), levels=[0.5], colors="r", linewidths=0.8)
        ax.set_aspect("equal")
        ax.set_ylabel("y (m)")
        ax.set_title(f"{label} thickness at {result.summary.get('end_time_s', 10):g} s (cm); "
                     "red: screen", fontsize=9)  # fmt: skip
        fig.colorbar(im, ax=ax, shrink=0.8)
    axes[-1].set_xlabel("x (m)")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return Path(path)


def write_figures(result, out_dir, compare=None) -> list[Path]:
    """Gauges CSV and PNG, deposit PNG into ``out_dir``; ``compare`` adds runs to the gauges."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = {"with screen" if result.summary.get("screen", True) else "no screen": result}
    runs.update(compare or {})
    return [
        write_gauges_csv(result, out / "gauges.csv"),
        plot_gauges(runs, out / "gauges.png"),
        plot_deposit(result, out / "deposit.png"),
    ]
