"""Skill of runs against a mapped event (calibration; docs/ensembles.md).

The observed impact area ``O`` is a footprint raster (impact where > 0) or a DEM of
difference (impact where ``|dz| >= threshold``; nodata counts as no impact); a run's
footprint ``M`` is where its peak field exceeds ``field_threshold``. Over the cells
where the runs' rasters have data (the DEM's):

    IoU = |M & O| / |M | O|,   TPR = |M & O| / |O|,   FPR = |M & ~O| / |~O|

(the FPR depends on how much unimpacted terrain the DEM holds). The ensemble's
probability map ``p`` is scored by the area under its ROC curve, the probability that
a random impacted cell has a higher ``p`` than a random unimpacted one (ties count one
half; the Mann-Whitney form).

Examples
--------
>>> import numpy as np
>>> obs = np.array([1, 1, 0, 0], bool); mod = np.array([1, 0, 1, 0], bool)
>>> s = footprint_skill(mod, obs, np.ones(4, bool))
>>> s["iou"], s["tpr"], s["fpr"]
(0.3333333333333333, 0.5, 0.5)
>>> roc_auc(np.array([0.9, 0.8, 0.1, 0.1]), obs, np.ones(4, bool))
1.0
"""

from __future__ import annotations

import numpy as np

from .aggregate import read_raster

__all__ = ["footprint_skill", "observed_impact", "roc_auc", "run_skill"]


def observed_impact(observed, profile) -> np.ndarray:
    """Impact raster of an :class:`~landlab_geoflow.ensemble.spec.Observed` event on the
    members' grid (``profile``: a member raster's); the raster's nodata counts as no
    impact (a DEM of difference is nodata where nothing changed). ValueError if the
    grids differ."""
    import rasterio

    with rasterio.open(observed.path) as src:
        v = src.read(1).astype(np.float64)
        nd, transform = src.nodata, src.transform
    if v.shape != (profile["height"], profile["width"]):
        raise ValueError(f"{observed.path}: {v.shape[1]} x {v.shape[0]} cells, the runs' grid "
                         f"{profile['width']} x {profile['height']}")  # fmt: skip
    if not transform.almost_equals(profile["transform"], precision=1e-6 * abs(transform.a)):
        raise ValueError(f"{observed.path}: not on the runs' grid (transform {tuple(transform)[:6]}"
                         f" against {tuple(profile['transform'])[:6]})")  # fmt: skip
    ok = np.isfinite(v) if nd is None else np.isfinite(v) & (v != nd)
    v = np.where(ok, v, 0.0)
    return v > 0.0 if observed.kind == "footprint" else np.abs(v) >= observed.threshold


def footprint_skill(model: np.ndarray, observed: np.ndarray, valid: np.ndarray) -> dict:
    """IoU, TPR and FPR of footprint ``model`` against ``observed`` over ``valid`` cells."""
    m, o = model & valid, observed & valid
    inter = np.count_nonzero(m & o)
    union = np.count_nonzero(m | o)
    n_o, n_not = np.count_nonzero(o), np.count_nonzero(valid & ~o)
    return {
        "iou": inter / union if union else 0.0,
        "tpr": inter / n_o if n_o else 0.0,
        "fpr": np.count_nonzero(m & ~o) / n_not if n_not else 0.0,
    }


def run_skill(folder, observed, impact) -> dict:
    """:func:`footprint_skill` of the run in ``folder`` (its ``FIELD.tif``) over the
    cells where that raster has data (the DEM's)."""
    v, _ = read_raster(f"{folder}/{observed.field}.tif")
    ok = np.isfinite(v)
    return footprint_skill(np.nan_to_num(v, nan=-np.inf) > observed.field_threshold, impact, ok)


def roc_auc(prob: np.ndarray, observed: np.ndarray, valid: np.ndarray) -> float:
    """Area under the ROC curve of scores ``prob`` for ``observed`` over ``valid`` cells."""
    from scipy.stats import rankdata

    ok = valid & np.isfinite(prob)
    p, o = prob[ok], observed[ok]
    n1, n0 = np.count_nonzero(o), np.count_nonzero(~o)
    if n1 == 0 or n0 == 0:
        return float("nan")
    r = rankdata(p)
    return float((r[o].sum() - n1 * (n1 + 1) / 2.0) / (n1 * n0))
