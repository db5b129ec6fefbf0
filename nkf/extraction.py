"""Mesh extraction from any implicit field over the box [-0.55, 0.55]^3.

Convention: f < 0 inside, f > 0 outside, the surface is f = 0.

``resolution`` counts grid *cells* per axis (128 -> 129^3 samples).  The
coarse-to-fine path (like ConvONet's MISE) evaluates a coarse lattice, then
repeatedly halves the spacing only inside cells that may hold surface: a sign
change at the corners, a cell at or next to one of the input points (the
surface passes through them, so thin parts that fall between coarse samples are
still found), or optionally a corner whose |f| is below ``band`` times the
cell diagonal.  Elsewhere values are filled in by trilinear upsampling, which
cannot create a zero crossing, so marching cubes sees the same surface as a
dense evaluation.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh
from skimage import measure

from data_gen.frame import BOX_HALF

Field = Callable[[np.ndarray], np.ndarray]
"""An implicit field: points (n, 3) float32 -> values (n,) float."""


@dataclass(frozen=True)
class ExtractionConfig:
    """How to turn a field into a mesh.

    resolution: grid cells per axis over the box (power-of-two multiple of ``coarse_stride``).
    coarse_to_fine: refine near the surface only (False: evaluate every grid point).
    coarse_stride: spacing of the first lattice in fine cells (4 -> a 33^3 start at 128, as MISE).
    band: also refine a cell when some corner has |f| < band * cell diagonal (0: off; for
          fields whose |f| is close to the distance, 1 catches features thinner than a cell).
    chunk: points per field call, bounding memory at any resolution.
    """

    resolution: int = 128
    coarse_to_fine: bool = True
    coarse_stride: int = 4
    band: float = 0.0
    chunk: int = 32_768

    def __post_init__(self) -> None:
        if self.resolution < 2:
            raise ValueError(f"resolution must be at least 2, got {self.resolution}")
        if self.coarse_to_fine and (self.coarse_stride & (self.coarse_stride - 1) or
                                    self.resolution % self.coarse_stride):
            raise ValueError(f"coarse_stride {self.coarse_stride} must be a power of two dividing "
                             f"resolution {self.resolution}")


@dataclass(frozen=True)
class Extraction:
    """mesh: the zero level set (unit frame, outward normals; may be empty);
    values: (r+1, r+1, r+1) float32 grid of f; evaluations: field points evaluated."""

    mesh: trimesh.Trimesh
    values: np.ndarray
    evaluations: int
    seconds_evaluation: float = 0.0
    seconds_marching_cubes: float = 0.0


def evaluate_in_chunks(field: Field, points: np.ndarray, chunk: int) -> np.ndarray:
    """f at ``points`` : (n, 3), ``chunk`` points per call; returns (n,) float32."""
    out = np.empty(len(points), dtype=np.float32)
    for i in range(0, len(points), chunk):
        out[i : i + chunk] = np.asarray(field(points[i : i + chunk].astype(np.float32)), dtype=np.float32)
    return out


def _coords(index: np.ndarray, resolution: int) -> np.ndarray:
    return (-BOX_HALF + index * (2 * BOX_HALF / resolution)).astype(np.float32)


def _dense(field: Field, config: ExtractionConfig) -> tuple[np.ndarray, int]:
    n = config.resolution + 1
    idx = np.stack(np.meshgrid(*(np.arange(n),) * 3, indexing="ij"), axis=-1).reshape(-1, 3)
    return evaluate_in_chunks(field, _coords(idx, config.resolution), config.chunk).reshape(n, n, n), n**3


def _upsample(values: np.ndarray) -> np.ndarray:
    """Trilinear 2x upsampling of a lattice (k, k, k) -> (2k - 1, 2k - 1, 2k - 1)."""
    for axis in range(3):
        shape = list(values.shape)
        shape[axis] = 2 * shape[axis] - 1
        out = np.empty(shape, dtype=values.dtype)
        even = [slice(None)] * 3
        even[axis] = slice(0, None, 2)
        odd = [slice(None)] * 3
        odd[axis] = slice(1, None, 2)
        out[tuple(even)] = values
        lo = [slice(None)] * 3
        lo[axis] = slice(0, -1)
        hi = [slice(None)] * 3
        hi[axis] = slice(1, None)
        out[tuple(odd)] = 0.5 * (values[tuple(lo)] + values[tuple(hi)])
        values = out
    return values


def _active_cells(values: np.ndarray, threshold: float) -> np.ndarray:
    """(k-1,)^3 bool: cells of lattice ``values`` (k,)^3 with a sign change or a small corner value."""
    corners = [values[i : values.shape[0] - 1 + i, j : values.shape[1] - 1 + j, k : values.shape[2] - 1 + k]
               for i in (0, 1) for j in (0, 1) for k in (0, 1)]
    stack = np.stack(corners)
    sign_change = (stack.min(axis=0) < 0) & (stack.max(axis=0) >= 0)
    return sign_change | (np.abs(stack).min(axis=0) < threshold)


_NEIGHBOURS = np.stack(np.meshgrid(*([-1, 0, 1],) * 3, indexing="ij"), axis=-1).reshape(-1, 3)


def _cells_near_points(points: np.ndarray, resolution: int, stride: int) -> np.ndarray:
    """(m, 3) int indices of the stride-sized cells holding ``points`` : (n, 3) and their 26 neighbours.

    The neighbours bridge the gaps between sparse input points.
    """
    cells = np.unique(np.floor((points + BOX_HALF) / (2 * BOX_HALF) * resolution / stride).astype(np.int64), axis=0)
    cells = (cells[:, None, :] + _NEIGHBOURS[None]).reshape(-1, 3)
    return np.unique(np.clip(cells, 0, resolution // stride - 1), axis=0)


def _coarse_to_fine(field: Field, config: ExtractionConfig,
                    hint_points: np.ndarray | None) -> tuple[np.ndarray, int]:
    res, stride = config.resolution, config.coarse_stride
    k = res // stride + 1
    idx = np.stack(np.meshgrid(*(np.arange(k),) * 3, indexing="ij"), axis=-1).reshape(-1, 3) * stride
    values = evaluate_in_chunks(field, _coords(idx, res), config.chunk).reshape(k, k, k)
    evaluations = len(idx)
    cell = 2 * BOX_HALF / res
    while stride > 1:
        active = _active_cells(values, config.band * stride * cell * np.sqrt(3.0))
        if hint_points is not None and len(hint_points):
            hit = _cells_near_points(hint_points, res, stride)
            active[hit[:, 0], hit[:, 1], hit[:, 2]] = True
        finer = _upsample(values)
        # the lattice points of the finer level that lie in (the closure of) an active cell
        need = np.zeros(finer.shape, dtype=bool)
        for di in (0, 1, 2):
            for dj in (0, 1, 2):
                for dk in (0, 1, 2):
                    need[di : di + 2 * active.shape[0] : 2, dj : dj + 2 * active.shape[1] : 2,
                         dk : dk + 2 * active.shape[2] : 2] |= active
        need[::2, ::2, ::2] = False  # already known from the coarser level
        new = np.argwhere(need)
        stride //= 2
        if len(new):
            finer[need] = evaluate_in_chunks(field, _coords(new * stride, res), config.chunk)
            evaluations += len(new)
        values = finer
    return values, evaluations


def extract_mesh(field: Field, config: ExtractionConfig = ExtractionConfig(),
                 hint_points: np.ndarray | None = None) -> Extraction:
    """Evaluate ``field`` on the grid and return its zero level set as a mesh.

    hint_points: optional (n, 3) points known to lie on or near the surface (the
    input cloud); coarse-to-fine refines every cell that holds one.
    """
    start = time.perf_counter()
    if config.coarse_to_fine:
        values, evaluations = _coarse_to_fine(field, config, hint_points)
    else:
        values, evaluations = _dense(field, config)
    evaluated = time.perf_counter()
    mesh = mesh_from_grid(values, config.resolution)
    return Extraction(mesh, values, evaluations, evaluated - start, time.perf_counter() - evaluated)


def mesh_from_grid(values: np.ndarray, resolution: int) -> trimesh.Trimesh:
    """Marching cubes on a (r+1)^3 grid of f over the box; an empty mesh if f never changes sign.

    Raises ValueError when f is NaN or infinite anywhere: a broken field must
    fail loudly, not pass as an empty surface.
    """
    bad = int(values.size - np.isfinite(values).sum())
    if bad:
        raise ValueError(f"the field is NaN or infinite at {bad} of {values.size} grid points")
    if not (values.min() < 0 < values.max()):
        return trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
    step = 2 * BOX_HALF / resolution
    # skimage's default ("descent") orients faces outward for a field that is lower inside
    verts, faces, _, _ = measure.marching_cubes(values, level=0.0, spacing=(step,) * 3)
    return trimesh.Trimesh(vertices=verts - BOX_HALF, faces=faces, process=True)
