"""Runout of a flow footprint: along a thalweg, or as distance from the release.

Runout (``summary["runout_m"]`` of a configured run) is measured on the
footprint of the flow: the nodes whose ``debris_flow__maximum_depth`` exceeds
``runout.depth_threshold``. With a thalweg (``runout.thalweg``) each footprint
node is projected on the nearest point of the thalweg polyline; the runout is
the largest along-thalweg distance of the footprint minus the smallest
along-thalweg distance of the release (its upstream end). Without a thalweg it
is the largest horizontal distance from a footprint node to the nearest
release node.

Examples
--------
>>> import numpy as np
>>> from landlab import RasterModelGrid
>>> g = RasterModelGrid((3, 6), xy_spacing=10.0)
>>> release = np.zeros(18, dtype=bool); release[6] = True
>>> depth = np.zeros(18); depth[6:10] = 1.0
>>> runout_distance(g, depth, release, threshold=0.1)
30.0
>>> thalweg = np.array([[0.0, 10.0, -5.0], [100.0, 10.0, 95.0]])
>>> runout_distance(g, depth, release, threshold=0.1, thalweg=thalweg)
30.0
>>> thalweg_distance_at_nodes(g, thalweg, release)[6:10].tolist()
[0.0, 10.0, 20.0, 30.0]
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["runout_distance", "thalweg_distance_at_nodes"]


def runout_distance(grid, max_depth, release_mask, threshold, thalweg=None) -> float:
    """Runout (m) of the footprint ``max_depth > threshold`` (see the module docstring).

    Parameters
    ----------
    grid : RasterModelGrid
    max_depth : array_like
        Per-node maximum flow depth (m).
    release_mask : array_like of bool
        Release nodes.
    threshold : float
        Depth threshold (m).
    thalweg : (n, 3) array or None
        Thalweg polyline ``x, y, s`` (s: along-thalweg distance).
    """
    foot = np.asarray(max_depth) > threshold
    release = np.asarray(release_mask, dtype=bool)
    if not foot.any() or not release.any():
        return 0.0
    if thalweg is None:
        from scipy.ndimage import distance_transform_edt

        d = distance_transform_edt(~release.reshape(grid.shape), sampling=(grid.dy, grid.dx))
        return float(d.reshape(-1)[foot].max())
    return float(max(0.0, thalweg_distance_at_nodes(grid, thalweg, release)[foot].max()))


def thalweg_distance_at_nodes(grid, thalweg, release_mask) -> np.ndarray:
    """Distance (m) along the thalweg of every node, from the release's upstream end.

    Each node takes the along-thalweg distance of its nearest point on the
    polyline ``thalweg`` (``x, y, s`` rows), densified to a quarter cell; the
    origin is the smallest such distance over the release nodes.
    """
    from scipy.spatial import cKDTree

    xy, s = thalweg[:, :2], thalweg[:, 2]
    step = 0.25 * grid.dx
    pts, ss = [xy[:1]], [s[:1]]
    for i in range(len(xy) - 1):
        seg = np.hypot(*(xy[i + 1] - xy[i]))
        k = max(1, int(math.ceil(seg / step)))
        f = np.arange(1, k + 1) / k
        pts.append(xy[i] + f[:, None] * (xy[i + 1] - xy[i]))
        ss.append(s[i] + f * (s[i + 1] - s[i]))
    tree = cKDTree(np.concatenate(pts))
    sd = np.concatenate(ss)
    _, i_n = tree.query(np.column_stack([grid.x_of_node, grid.y_of_node]))
    d = sd[i_n]
    return d - d[np.asarray(release_mask, dtype=bool)].min()
