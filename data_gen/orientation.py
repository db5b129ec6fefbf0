"""Normals for clouds that come without them: estimated by MeshLab, then turned to face outward.

MeshLab's estimate (:func:`data_gen.meshlab.point_cloud_normals`) propagates one orientation over
the cloud's neighbour graph; which side is out it does not know.  The convex hull does: at a point of
the cloud on its hull the outward normal cannot point into the hull, so the hull's points vote, and
the whole cloud is flipped when most of them point in.  Where opposite sides of a thin part are
nearer than the points' spacing, propagation crosses from one side to the other and some normals
stay wrong; the benchmark's ``unoriented`` input mode measures what that costs each method.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from data_gen.meshlab import point_cloud_normals


@dataclass(frozen=True)
class NormalEstimation:
    """neighbours: points in each plane fit; smoothing: neighbour-averaging passes (MeshLab's)."""

    neighbours: int = 10
    smoothing: int = 0


def orient_outward(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """``normals`` (n, 3), all flipped when most of the cloud's convex-hull points have theirs pointing
    into the hull (the vote uses the hull's facet normals at those points)."""
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError):  # flat or degenerate: no inside to point away from
        return normals
    votes = 0.0
    for facet, plane in zip(hull.simplices, hull.equations):
        votes += float(np.sign(normals[facet] @ plane[:3]).sum())  # plane[:3]: the facet's outward normal
    return -normals if votes < 0 else normals


def estimate_normals(points: np.ndarray, settings: NormalEstimation = NormalEstimation()) -> np.ndarray:
    """Unit outward normals (n, 3) for ``points`` (n, 3) without any (see the module notes)."""
    points = np.asarray(points, dtype=np.float64)
    spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    if len(points) < 3 or spread[1] <= 1e-9 * spread[0]:
        raise ValueError("the points are collinear (or coincide): no surface normal is defined")
    k = max(3, min(settings.neighbours, len(points) - 1))
    normals = point_cloud_normals(points, k, settings.smoothing)
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    bad = ~np.isfinite(length[:, 0]) | (length[:, 0] < 1e-12)
    normals = np.where(bad[:, None], 0.0, normals / np.where(bad[:, None], 1.0, length))
    if bad.any():  # a point whose neighbours are collinear: take the nearest good neighbour's normal
        good = np.flatnonzero(~bad)
        if len(good) == 0:
            raise ValueError("no normal could be estimated: the points are collinear")
        from scipy.spatial import cKDTree

        _, nearest = cKDTree(points[good]).query(points[bad])
        normals[bad] = normals[good[nearest]]
    return orient_outward(points, normals)
