"""The convex hull of the input points: the smallest example of an nkf-bench method.

A method is a class (or any callable) that, called with no argument, builds the method with its
default config and, called with a config, builds it with that one.  It has a ``name``, a dataclass
``config`` and ``reconstruct(points, normals, extraction) -> Reconstruction``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import trimesh

from nkf.extraction import ExtractionConfig
from nkf.interface import InputError, Reconstruction

__version__ = "0.1.0"


@dataclass(frozen=True)
class HullConfig:
    """inflate: how far the hull's vertices move out along their normals (unit frame)."""

    inflate: float = 0.0


class ConvexHull:
    name = "convex-hull"

    def __init__(self, config: HullConfig | None = None) -> None:
        self.config = config or HullConfig()

    def reconstruct(self, points: np.ndarray, normals: np.ndarray, extraction: ExtractionConfig) -> Reconstruction:
        start = time.perf_counter()
        if np.linalg.matrix_rank(points - points.mean(axis=0)) < 3:
            raise InputError("the points are flat: their convex hull has no volume")
        hull = trimesh.convex.convex_hull(points)
        if self.config.inflate:
            hull = trimesh.Trimesh(hull.vertices + self.config.inflate * hull.vertex_normals, hull.faces)
        return Reconstruction(hull, timings={"fit": time.perf_counter() - start})
