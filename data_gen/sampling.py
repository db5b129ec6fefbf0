"""Point samples that every shape stores: surface, uniform volume and near-surface."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from data_gen.frame import BOX_HALF


@dataclass(frozen=True)
class SurfaceSamples:
    """points: (n, 3) float64 on the surface; normals: (n, 3) float64 unit face normals."""

    points: np.ndarray
    normals: np.ndarray


def sample_surface(mesh: trimesh.Trimesh, n: int, rng: np.random.Generator,
                   face_weight: np.ndarray | None = None) -> SurfaceSamples:
    """Area-weighted surface samples with the normals of the faces they lie on.

    face_weight: optional (f,) non-negative multiplier on each face's area
    (rooms use it to down-weight floor and walls).
    """
    weight = mesh.area_faces if face_weight is None else mesh.area_faces * face_weight
    points, face_index = trimesh.sample.sample_surface(mesh, n, face_weight=weight, seed=rng)
    return SurfaceSamples(np.asarray(points), np.asarray(mesh.face_normals[face_index]))


def sample_uniform(n: int, rng: np.random.Generator, half: float = BOX_HALF) -> np.ndarray:
    """(n, 3) float64 points uniform in the box [-half, half]^3."""
    return rng.uniform(-half, half, size=(n, 3))


def sample_near_surface(surface: np.ndarray, n: int, sigmas: tuple[float, ...],
                        rng: np.random.Generator, half: float = BOX_HALF) -> np.ndarray:
    """(n, 3) points: surface points displaced by isotropic Gaussians.

    surface: (m, 3) surface samples to start from.  The n points are split as
    evenly as possible over ``sigmas`` and clipped into the box.
    """
    picks = rng.integers(0, len(surface), size=n)
    scale = np.asarray(sigmas, dtype=np.float64)[np.arange(n) % len(sigmas)]
    points = surface[picks] + rng.normal(size=(n, 3)) * scale[:, None]
    return np.clip(points, -half, half)
