"""Slow, obvious reference implementations that the fast paths are tested against."""

from __future__ import annotations

import numpy as np


def ray_parity_inside(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray,
                      direction: tuple[float, float, float] = (0.5773, 0.5774, 0.5775)) -> np.ndarray:
    """Inside test by counting ray crossings (Moller-Trumbore), one point at a time.

    Correct for closed meshes whose triangles the ray does not graze; the odd
    direction makes grazing practically impossible.
    """
    d = np.asarray(direction, dtype=np.float64)
    d /= np.linalg.norm(d)
    tri = vertices[faces]
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    inside = np.zeros(len(points), dtype=bool)
    for i, p in enumerate(points):
        h = np.cross(d, e2)
        a = np.einsum("ij,ij->i", e1, h)
        ok = np.abs(a) > 1e-12
        f = np.where(ok, 1.0 / np.where(ok, a, 1.0), 0.0)
        s = p - tri[:, 0]
        u = f * np.einsum("ij,ij->i", s, h)
        q = np.cross(s, e1)
        v = f * (q @ d)
        t = f * np.einsum("ij,ij->i", e2, q)
        hits = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-12)
        inside[i] = hits.sum() % 2 == 1
    return inside
