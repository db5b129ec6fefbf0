"""Input point clouds: a pure, seeded function of a shape's stored surface samples (or of its mesh, for
virtual scans).

Inputs are never stored as ground truth: the same (shape, n_points, noise,
partial, scan, seed) always gives the same cloud, so every method sees the same input.
"""

from __future__ import annotations

import zlib
from dataclasses import asdict, dataclass

import numpy as np
import trimesh

from data_gen.orientation import estimate_normals
from data_gen.scanner import ScanSpec, scan


@dataclass(frozen=True)
class InputSpec:
    """How to derive an input cloud from a shape's surface samples.

    n_points: number of points to return (any positive count).
    noise:    standard deviation of Gaussian noise added to each coordinate (unit frame).
    partial:  keep only a cap of the surface cut along one principal axis (paper §4.2).
    partial_fraction: (min, max) share of the surface the cap covers; at most 0.5.
    seed:     seed of the derivation; combined with the shape's own id by the caller.
    unoriented: replace the true normals by ones estimated from the input points alone
              (data_gen.orientation), to measure what a method loses without them.
    scan:     draw the points from virtual depth scans of the mesh (data_gen.scanner) instead of its
              surface samples: occlusion, depth noise, and normals from the depth images.
    """

    n_points: int = 1000
    noise: float = 0.0
    partial: bool = False
    partial_fraction: tuple[float, float] = (0.3, 0.5)
    seed: int = 0
    unoriented: bool = False
    scan: ScanSpec | None = None

    def __post_init__(self) -> None:
        if self.scan is not None and self.partial:
            raise ValueError("a scanned input is already partial: use scan or partial, not both")
        if self.n_points <= 0:
            raise ValueError(f"n_points must be positive, got {self.n_points}")
        if not (self.noise >= 0 and np.isfinite(self.noise)):
            raise ValueError(f"noise must be a finite non-negative std, got {self.noise}")
        lo, hi = self.partial_fraction
        if not 0 < lo <= hi <= 0.5:
            raise ValueError(f"partial_fraction must satisfy 0 < min <= max <= 0.5, got {self.partial_fraction}")


@dataclass(frozen=True)
class PointCloud:
    """points: (n, 3) float64; normals: (n, 3) float64 unit vectors (the true, noise-free directions,
    or estimated ones for an ``unoriented`` spec)."""

    points: np.ndarray
    normals: np.ndarray


def principal_axes(points: np.ndarray) -> np.ndarray:
    """(3, 3) rows = principal axes of ``points`` : (n, 3), largest variance first."""
    centred = points - points.mean(axis=0)
    _, _, vt = np.linalg.svd(centred[:: max(1, len(points) // 20000)], full_matrices=False)
    return vt


def partial_mask(points: np.ndarray, rng: np.random.Generator,
                 fraction: tuple[float, float] = (0.3, 0.5)) -> np.ndarray:
    """(n,) bool: the points of a cap cut by a plane normal to a random principal axis.

    The cap holds a share of ``points`` drawn uniformly from ``fraction``; since
    surface samples are area-uniform, that share is the share of surface covered.
    """
    axis = principal_axes(points)[rng.integers(0, 3)]
    sign = 1.0 if rng.random() < 0.5 else -1.0
    share = rng.uniform(*fraction)
    projection = sign * (points @ axis)
    return projection >= np.quantile(projection, 1.0 - share)


def make_input(points: np.ndarray, normals: np.ndarray, spec: InputSpec,
               rng: np.random.Generator, mesh: trimesh.Trimesh | None = None) -> PointCloud:
    """Draw an input cloud from surface samples ``points``, ``normals`` : (m, 3).

    Points are drawn without replacement when the (possibly partial) pool is
    large enough, then perturbed by Gaussian noise of std ``spec.noise``.
    With ``spec.scan`` the pool is a virtual scan of ``mesh`` instead (required then).
    """
    if spec.scan is not None:
        if mesh is None:
            raise ValueError("a scanned input needs the shape's mesh")
        points, normals = scan(mesh, spec.scan, rng)
    points, normals = np.asarray(points), np.asarray(normals)
    if len(points) == 0:
        raise ValueError("shape has no surface samples")
    pool = (np.flatnonzero(partial_mask(points.astype(np.float64), rng, spec.partial_fraction)) if spec.partial
            else np.arange(len(points)))
    replace = spec.n_points > len(pool)
    chosen = pool[rng.choice(len(pool), size=spec.n_points, replace=replace)]
    # only the chosen samples are widened to float64 (the pool may be float16, as stored)
    out_points = points[chosen].astype(np.float64)
    if spec.noise > 0:
        out_points = out_points + rng.normal(scale=spec.noise, size=out_points.shape)
    if spec.unoriented:
        return PointCloud(out_points, estimate_normals(out_points))
    out_normals = normals[chosen].astype(np.float64)
    out_normals = out_normals / np.linalg.norm(out_normals, axis=1, keepdims=True)
    return PointCloud(out_points, out_normals)


def spec_key(spec: InputSpec) -> dict:
    """What of ``spec`` enters a result's key: every field, less ``unoriented`` while it is False and
    ``scan`` while it is None, so that rows stored before those fields existed keep their keys."""
    fields = asdict(spec)
    if not spec.unoriented:
        del fields["unoriented"]
    if spec.scan is None:
        del fields["scan"]
    return fields


def shape_input(points: np.ndarray, normals: np.ndarray, shape_key: str, spec: InputSpec,
                mesh: trimesh.Trimesh | None = None) -> PointCloud:
    """The benchmark input of one shape: ``make_input`` seeded by (spec.seed, ``shape_key``).

    shape_key: a stable name of the shape, e.g. 'chair/test_00003'; every method
    evaluated on that shape with the same spec sees exactly the same cloud.
    mesh: the shape's mesh, needed by (and only by) a ``scan`` spec.
    """
    seq = np.random.SeedSequence([spec.seed, zlib.crc32(shape_key.encode())])
    return make_input(points, normals, spec, np.random.default_rng(seq), mesh)
