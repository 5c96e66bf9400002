"""Figures: hillshade, run maps, gauge series, deposit maps, dam-break profiles, fronts.

Every plotting helper of the package: :func:`hillshade` (terrain shading, used
by the run folder's map and the synthetic DEMs' previews), :func:`write_map`
(``map.png`` of a run folder), :func:`plot_gauges` and :func:`plot_deposit`
(the Trondheim flume's Figures 8 and 7), :func:`plot_profiles` (the dam
break's Figure 5), :func:`plot_fronts` (the fronts against the exact dam
breaks) and :func:`plot_phase_maps` (each phase's depth at snapshot times, like
the Popocatepetl lahar's Figure 10 c-e). Matplotlib is imported on first use, with the ``Agg``
backend; every PNG is written atomically.

Examples
--------
>>> import numpy as np
>>> shade = hillshade(np.outer(np.arange(3.0), np.ones(4)), 1.0)  # rising to the north
>>> shade.shape, round(float(shade.mean()), 3)
((3, 4), 0.146)
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from landlab import NodeStatus

from .terrain_io import atomic_path

__all__ = [
    "hillshade",
    "plot_deposit",
    "plot_fronts",
    "plot_gauges",
    "plot_phase_maps",
    "plot_profiles",
    "write_map",
]


def _pyplot(force=True):
    """matplotlib.pyplot on the Agg backend."""
    import matplotlib

    matplotlib.use("Agg", force=force)
    import matplotlib.pyplot as plt

    return plt


def hillshade(z2d, dx, azimuth=315.0, altitude=45.0):
    """Hillshade (0-1) of a (nrows, ncols) south-first elevation array.

    Parameters
    ----------
    z2d : (nrows, ncols) array
        Elevation (m), row 0 the southernmost; NaN where there is no data.
    dx : float
        Cell size (m).
    azimuth, altitude : float
        Direction (degrees clockwise from north) and height (degrees) of the light.

    Examples
    --------
    >>> z = np.tile(np.arange(4.0), (3, 1))  # a 45 degree slope rising to the east
    >>> hillshade(z, 1.0)[1].round(3).tolist()
    [0.146, 0.146, 0.146, 0.146]
    >>> hillshade(np.zeros((2, 2)), 1.0).round(3).tolist()[0]
    [0.707, 0.707]
    """
    zf = np.where(np.isfinite(z2d), z2d, np.nanmin(z2d))
    gy, gx = np.gradient(zf, dx)
    slope = np.arctan(np.hypot(gx, gy))
    aspect = np.arctan2(-gx, gy)
    az = math.radians(360.0 - azimuth + 90.0)
    alt = math.radians(altitude)
    shade = np.sin(alt) * np.cos(slope) + np.cos(alt) * np.sin(slope) * np.cos(az - aspect)
    return np.clip(shade, 0.0, 1.0)


def write_map(grid, georef, path, threshold=0.1, title="") -> Path:
    """PNG map: hillshade, maximum depth above ``threshold``, final deposit outline."""
    plt = _pyplot(force=False)
    nrows, ncols = grid.shape
    z = np.array(grid.at_node["topographic__elevation"], dtype=float)
    closed = grid.status_at_node == NodeStatus.CLOSED
    if georef is not None and georef.nodata_mask is not None:
        closed = closed | georef.nodata_mask
    z[closed] = np.nan
    z2 = z.reshape(nrows, ncols)
    dx = grid.dx
    x0, y0 = grid.x_of_node[0] - dx / 2, grid.y_of_node[0] - dx / 2
    ext = (x0, x0 + ncols * dx, y0, y0 + nrows * dx)
    hmax = np.array(grid.at_node["debris_flow__maximum_depth"], float).reshape(nrows, ncols)
    dep = np.array(grid.at_node["debris_flow__depth"], float).reshape(nrows, ncols)
    aspect = nrows / ncols
    fig, ax = plt.subplots(figsize=(8, max(3.0, min(10.0, 8 * aspect + 1))), dpi=110)
    shade = np.ma.masked_invalid(np.where(np.isfinite(z2), hillshade(z2, dx), np.nan))
    ax.imshow(shade, origin="lower", extent=ext, cmap="gray", vmin=0, vmax=1)
    m = np.ma.masked_less_equal(hmax, threshold)
    if m.count():
        im = ax.imshow(m, origin="lower", extent=ext, cmap="YlOrRd", alpha=0.8)
        fig.colorbar(im, ax=ax, shrink=0.8, label="maximum depth (m)")
        xs = grid.x_of_node[:ncols]
        ys = grid.y_of_node[::ncols]
        if (dep > threshold).any() and (dep <= threshold).any():
            ax.contour(xs, ys, (dep > threshold).astype(float), levels=[0.5], colors="blue",
                       linewidths=1.0)  # fmt: skip
        for name, colour in (("debris_flow__release_solid_thickness", "black"),):
            if name in grid.at_node:
                rel = (np.asarray(grid.at_node[name]) > 0).reshape(nrows, ncols)
                if rel.any() and not rel.all():
                    ax.contour(xs, ys, rel.astype(float), levels=[0.5], colors=colour,
                               linewidths=0.8, linestyles="dashed")  # fmt: skip
    return _save_map(plt, fig, ax, title + "\nmaximum depth; blue: final deposit; dashed: release",
                     path)  # fmt: skip


def _save_map(plt, fig, ax, title, path) -> Path:
    """Axis labels in metres, the title, and the PNG written atomically."""
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title, fontsize=9)
    ax.ticklabel_format(useOffset=False, style="plain")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return Path(path)


def plot_phase_maps(result, times, path, threshold=0.01, labels=None) -> Path:
    """Solid and water depth over the hillshade at each of ``times`` (one panel per phase
    and time, stacked), cropped to the nodes wetter than ``threshold`` (m) in any panel;
    ``labels`` (one string per time) go under the panels' titles."""
    plt = _pyplot()
    grid = result.grid
    nr, nc = grid.shape
    dx = grid.dx
    z = np.array(grid.at_node["topographic__elevation"], dtype=float).reshape(nr, nc)
    z[(grid.status_at_node == NodeStatus.CLOSED).reshape(nr, nc)] = np.nan
    x0, y0 = grid.x_of_node[0] - dx / 2, grid.y_of_node[0] - dx / 2
    ext = (x0, x0 + nc * dx, y0, y0 + nr * dx)
    phases = (("debris_flow__solid_depth", "solid", "YlOrBr"),
              ("debris_flow__water_depth", "water", "Blues"))  # fmt: skip
    maps = {(t, name): result.snapshots.sel(time=t)[name].values.reshape(nr, nc)
            for t in times for name, _, _ in phases}  # fmt: skip
    wet = np.any([m > threshold for m in maps.values()], axis=0)
    if not wet.any():
        raise ValueError(f"no node deeper than {threshold} m at the times {list(times)}")
    rows, cols = np.nonzero(wet)
    pad = 20
    r0, r1 = max(rows.min() - pad, 0), min(rows.max() + pad, nr - 1)
    c0, c1 = max(cols.min() - pad, 0), min(cols.max() + pad, nc - 1)
    span = (r1 - r0 + 1) / (c1 - c0 + 1)
    panel = max(1.8, 9.0 * span + 0.9)  # inches per panel: one phase at one time, full width
    fig, axes = plt.subplots(2 * len(times), 1, figsize=(11, panel * 2 * len(times)), dpi=110)
    shade = np.ma.masked_invalid(np.where(np.isfinite(z), hillshade(z, dx), np.nan))
    vmax = {}  # per phase, over the times: the 99th percentile of the wet depths
    for name, _, _ in phases:
        wet_d = np.concatenate([maps[(t, name)][maps[(t, name)] > threshold] for t in times])
        vmax[name] = float(np.percentile(wet_d, 99)) if wet_d.size else 1.0
    for i, t in enumerate(times):
        for j, (name, label, cmap) in enumerate(phases):
            ax = axes[2 * i + j]
            ax.imshow(shade, origin="lower", extent=ext, cmap="gray", vmin=0, vmax=1)
            m = np.ma.masked_less_equal(maps[(t, name)], threshold)
            im = ax.imshow(m, origin="lower", extent=ext, cmap=cmap, vmin=0.0, vmax=vmax[name])
            fig.colorbar(im, ax=ax, shrink=0.9, pad=0.01, label=f"{label} depth (m)")
            ax.set_xlim(x0 + c0 * dx, x0 + (c1 + 1) * dx)
            ax.set_ylim(y0 + r0 * dx, y0 + (r1 + 1) * dx)
            ax.set_ylabel("y (m)")
            ax.ticklabel_format(useOffset=False, style="plain")
            extra = f"\n{labels[i]}" if labels is not None else ""
            ax.set_title(f"{label} depth at {t:g} s (> {threshold:g} m){extra}", fontsize=9)
    axes[-1].set_xlabel("x (m)")
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png")
    plt.close(fig)
    return Path(path)


def plot_gauges(results: dict, path) -> Path:
    """Flow height at the gauges against time, one line per run (like the paper's Figure 8)."""
    plt = _pyplot()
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
    plt = _pyplot()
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


def plot_profiles(profiles: dict, path, xlim=(-120.0, 25.0), wet_depth=0.01) -> Path:
    """Profiles of h, h_s, h_w and n at each time, one row per model (the paper's Figure 5).

    Parameters
    ----------
    profiles : dict
        Model name -> :class:`xarray.Dataset` with ``height``, ``solid_height``,
        ``water_height`` and ``porosity`` on ``time`` and ``x`` (as
        :func:`landlab_geoflow.cases.dam_break.profiles` returns them).
    path : path-like
        The PNG to write.
    xlim : (float, float)
        x range (m).
    wet_depth : float
        Porosity is drawn where the height exceeds this (m).
    """
    plt = _pyplot()
    models = list(profiles)
    times = profiles[models[0]].time.values
    fig, axes = plt.subplots(len(models), len(times), figsize=(3.6 * len(times), 3.2 * len(models)),
                             sharex=True, sharey=True, squeeze=False)  # fmt: skip
    for r, m in enumerate(models):
        prof = profiles[m]
        x = prof.x.values
        for c, t in enumerate(times):
            ax = axes[r, c]
            ax.plot(x, prof["height"].values[c], "k-", lw=1.4, label="h")
            ax.plot(x, prof["solid_height"].values[c], "-", c="tab:brown", label="h_s")
            ax.plot(x, prof["water_height"].values[c], "-", c="tab:blue", label="h_w")
            ax.set_xlim(*xlim)
            ax.set_ylim(0, 11)
            ax.set_title(f"{m}: t = {t:g} s", fontsize=9)
            ax2 = ax.twinx()
            n = prof["porosity"].values[c]
            wet = prof["height"].values[c] > wet_depth
            ax2.plot(x[wet], n[wet], ".", ms=1.5, c="tab:red", label="n")
            ax2.set_ylim(0, 1.05)
            if c == len(times) - 1:
                ax2.set_ylabel("porosity n", color="tab:red")
            else:
                ax2.set_yticklabels([])
            if c == 0:
                ax.set_ylabel("height (m)")
            if r == len(models) - 1:
                ax.set_xlabel("x (m)")
            if r == 0 and c == 0:
                ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return Path(path)


def plot_fronts(runs: dict, levels, h0: float, path) -> Path:
    """Computed against exact depth profiles of the front cases, fronts marked.

    Parameters
    ----------
    runs : dict
        ``(case, law)`` -> a record of :func:`landlab_geoflow.cases.fronts.ritter_strip`
        (``profile`` = (x, h, h_exact) and ``{level: (computed, exact)}`` fronts).
    levels : sequence of float
        Front levels as fractions of ``h0``.
    h0 : float
        Initial depth (m).
    path : path-like
        The PNG to write.
    """
    plt = _pyplot()
    cases = list(dict.fromkeys(c for c, _ in runs))
    fig, axes = plt.subplots(1, len(cases), figsize=(6.0 * len(cases), 3.6), squeeze=False)
    colours = {"isotropic": "tab:red", "stretched": "tab:blue"}
    for ax, case in zip(axes[0], cases, strict=True):
        exact_drawn = False
        for (c, law), r in runs.items():
            if c != case:
                continue
            x, h, he = r["profile"]
            if not exact_drawn:
                ax.plot(x, he, "k-", lw=1.6, label="exact")
                for f in levels:
                    ax.axvline(r[f][1], color="k", lw=0.6, ls=":")
                exact_drawn = True
            ax.plot(x, h, "-", lw=1.0, c=colours.get(law, "tab:green"), label=f"SPH, {law}")
            for f in levels:
                ax.plot(r[f][0], f * h0, "o", ms=4, c=colours.get(law, "tab:green"))
        ax.set_title(f"{case}: fronts at {', '.join(f'{f:.0%}' for f in levels)} of h0 "
                     "(dots; exact dotted)", fontsize=9)  # fmt: skip
        ax.set_xlabel("x along the flow (m)")
        ax.set_ylabel("depth (m)")
        ax.set_ylim(0, 1.05 * h0)
        ax.legend(fontsize=8)
    fig.tight_layout()
    with atomic_path(Path(path)) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return Path(path)


def write_probability_map(z, prob, transform, path, title="", observed=None) -> Path:
    """PNG of an exceedance-probability raster over the hillshade of DEM ``z``.

    ``z`` and ``prob`` are north-first rasters (GeoTIFF order) on one grid with affine
    ``transform``; cells where ``prob`` is 0 or NaN are left clear; ``observed``, a
    boolean raster, is outlined in blue.
    """
    plt = _pyplot(force=False)
    nrows, ncols = prob.shape
    dx = abs(transform.a)
    x0, y1 = transform.c, transform.f
    ext = (x0, x0 + ncols * dx, y1 - nrows * dx, y1)
    fig, ax = plt.subplots(figsize=(8, max(3.0, min(10.0, 8 * nrows / ncols + 1))), dpi=110)
    shade = hillshade(np.flipud(z), dx)
    shade = np.ma.masked_invalid(np.where(np.isfinite(np.flipud(z)), shade, np.nan))
    ax.imshow(shade, origin="lower", extent=ext, cmap="gray", vmin=0, vmax=1)
    p = np.ma.masked_where(~(np.nan_to_num(prob) > 0.0), prob)
    if p.count():
        im = ax.imshow(p, origin="upper", extent=ext, cmap="magma_r", vmin=0, vmax=1, alpha=0.85)
        fig.colorbar(im, ax=ax, shrink=0.8, label="exceedance probability")
    if observed is not None and observed.any() and not observed.all():
        xs = x0 + (np.arange(ncols) + 0.5) * dx
        ys = y1 - (np.arange(nrows) + 0.5) * dx
        ax.contour(xs, ys, observed.astype(float), levels=[0.5], colors="blue", linewidths=1.0)
    return _save_map(plt, fig, ax, title, path)
