"""Mesh extraction from any implicit field over the box [-0.55, 0.55]^3.

Convention: f < 0 inside, f > 0 outside, the surface is f = 0.

``resolution`` counts grid *cells* per axis (128 -> 129^3 samples).  The
coarse-to-fine path evaluates a coarse lattice (``coarse_stride`` fine cells
apart over the bounding box of the input points, twice that beyond it), then
halves the spacing level by level.  Each finer lattice starts as the trilinear
upsampling of the coarser one, which cannot create a zero crossing inside a
cell whose corners agree in sign, so the surface can only be in the children of
cells with a sign change.  On each level the field is evaluated at

* the corners of those children whose upsampled corner values change sign,
* the corners of every cell holding one of the input points (the surface
  passes through them, so thin parts that fall between coarse samples are
  still found), and optionally of every cell under a corner whose |f| is below
  ``band`` times the coarser cell's diagonal,

and then, until nothing changes, at the missing corners of any cell whose
corner values change sign now: the evaluated band follows the surface wherever
the upsampled guess put it a cell off.  On the final grid every cell with a
sign change has evaluated corners only, so on every surface component found
marching cubes sees the values of a dense evaluation; elsewhere the values are
interpolated.  What can be missed is a component that no coarse sample, sign
change or input point reaches: a blob or void of the field narrower than the
coarse spacing, away from the input points.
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
          With hint points it covers their bounding box (padded by twice the stride) and the
          rest of the box starts twice as coarse, where the resolution allows.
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
    values: (r+1, r+1, r+1) float32 grid of f; evaluations: field points evaluated;
    evaluations_per_level: their split over the lattices, coarsest first."""

    mesh: trimesh.Trimesh
    values: np.ndarray
    evaluations: int
    seconds_evaluation: float = 0.0
    seconds_marching_cubes: float = 0.0
    evaluations_per_level: tuple[int, ...] = ()


def evaluate_in_chunks(field: Field, points: np.ndarray, chunk: int) -> np.ndarray:
    """f at ``points`` : (n, 3), ``chunk`` points per call; returns (n,) float32."""
    out = np.empty(len(points), dtype=np.float32)
    for i in range(0, len(points), chunk):
        out[i : i + chunk] = np.asarray(field(points[i : i + chunk].astype(np.float32)), dtype=np.float32)
    return out


def _coords(index: np.ndarray, resolution: int) -> np.ndarray:
    return (-BOX_HALF + index * (2 * BOX_HALF / resolution)).astype(np.float32)


def _box(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(m, 3) int indices from ``lo`` to ``hi`` (3,) inclusive, in C order."""
    axes = [np.arange(a, b + 1) for a, b in zip(lo, hi)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)


def _lattice(n: int) -> np.ndarray:
    """(n^3, 3) int indices of an n^3 lattice, in C order."""
    return _box(np.zeros(3, dtype=np.int64), np.full(3, n - 1))


def _dense(field: Field, config: ExtractionConfig) -> tuple[np.ndarray, list[int]]:
    n = config.resolution + 1
    values = evaluate_in_chunks(field, _coords(_lattice(n), config.resolution), config.chunk)
    return values.reshape(n, n, n), [n**3]


def _upsample(values: np.ndarray) -> np.ndarray:
    """Trilinear 2x upsampling of a lattice (k, k, k) -> (2k - 1, 2k - 1, 2k - 1)."""
    for axis in range(3):
        def along(part: slice) -> tuple[slice, ...]:
            return tuple(part if a == axis else slice(None) for a in range(3))

        shape = list(values.shape)
        shape[axis] = 2 * shape[axis] - 1
        out = np.empty(shape, dtype=values.dtype)
        out[along(slice(0, None, 2))] = values
        odd = out[along(slice(1, None, 2))]
        np.add(values[along(slice(0, -1))], values[along(slice(1, None))], out=odd)
        odd *= 0.5
        values = out
    return values


_OFFSETS = np.array([(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)])
"""(8, 3) the corners of a cell relative to its lowest one."""


def _corner_stack(values: np.ndarray) -> np.ndarray:
    """(8, k-1, k-1, k-1) the corner values of every cell of a lattice ``values`` (k, k, k)."""
    k = values.shape[0] - 1
    return np.stack([values[i : i + k, j : j + k, m : m + k] for i, j, m in _OFFSETS])


def _sign_change(corners: np.ndarray) -> np.ndarray:
    """(k-1,)^3 bool: whether the corner values ``corners`` (8, k-1, k-1, k-1) hold both f < 0 and f >= 0."""
    inside = corners < 0
    return inside.any(axis=0) & ~inside.all(axis=0)


def _children(cells: np.ndarray) -> np.ndarray:
    """(8m, 3) the cells of the 2x finer lattice inside ``cells`` : (m, 3) int."""
    return (2 * cells[:, None, :] + _OFFSETS[None]).reshape(-1, 3)


def _cells_holding(points: np.ndarray, resolution: int, stride: int) -> np.ndarray:
    """(n, 3) int index of the stride-sized cell holding each of ``points`` : (n, 3), clipped to the box."""
    cells = np.floor((points + BOX_HALF) / (2 * BOX_HALF) * (resolution // stride)).astype(np.int64)
    return np.clip(cells, 0, resolution // stride - 1)


_ALL_INSIDE = np.ones(8, dtype=bool).view(np.uint64)[0]
"""The 8 inside flags of a cell read as one 64-bit word, when all are set."""


class _Level:
    """One lattice of the pyramid, stored flat: values (n^3,) float32 and known (n^3,) bool
    (evaluated rather than interpolated); a point or a cell (by its lowest corner) is one
    linear index (i * n + j) * n + k."""

    def __init__(self, values: np.ndarray, known: np.ndarray, stride: int) -> None:
        self.n, self.stride = values.shape[0], stride
        self.values, self.known = values.reshape(-1), known.reshape(-1)
        self.corner_steps = _OFFSETS @ np.array([self.n * self.n, self.n, 1])
        self._scratch = np.empty(self.n**3, dtype=np.int32)
        self.evaluations = 0

    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        """values and known as (n, n, n) arrays."""
        return self.values.reshape((self.n,) * 3), self.known.reshape((self.n,) * 3)

    def linear(self, index: np.ndarray) -> np.ndarray:
        """(m,) linear indices of ``index`` : (m, 3) int."""
        return (index[:, 0] * self.n + index[:, 1]) * self.n + index[:, 2]

    def distinct(self, linear: np.ndarray) -> np.ndarray:
        """``linear`` : (m,) int without repeats, in linear time (no sort)."""
        order = np.arange(len(linear), dtype=np.int32)
        self._scratch[linear] = order  # one of the positions of each value survives
        return linear[self._scratch[linear] == order]

    def cells_touching(self, points: np.ndarray) -> np.ndarray:
        """Distinct linear indices of the cells that have one of ``points`` : (m,) linear as a corner."""
        n = self.n
        # per axis, whether the cell below (offset 1) and the cell above (offset 0) the point exist
        exists = [(c < n - 1, c > 0) for c in (points // (n * n), points // n % n, points % n)]
        valid = np.stack([exists[0][i] & exists[1][j] & exists[2][k] for i, j, k in _OFFSETS])
        cells = points[None, :] - self.corner_steps[:, None]
        return self.distinct(cells[valid])

    def crossing_corners(self, cells: np.ndarray) -> np.ndarray:
        """(c, 8) linear corners of those ``cells`` : (m,) linear whose corner values change sign."""
        corners = cells[:, None] + self.corner_steps
        inside = (self.values[corners] < 0).view(np.uint64).reshape(-1)  # the 8 flags of a cell as one word
        return corners[(inside != 0) & (inside != _ALL_INSIDE)]

    def evaluate(self, field: Field, points: np.ndarray, resolution: int, chunk: int) -> np.ndarray:
        """Evaluate the field at the distinct unknown ones of ``points`` : (m,) linear.

        Returns those whose sign differs from the interpolated value they replace.
        """
        points = self.distinct(points[~self.known[points]])
        if not len(points):
            return points
        index = np.stack(np.unravel_index(points, (self.n,) * 3), axis=-1) * self.stride
        new = evaluate_in_chunks(field, _coords(index, resolution), chunk)
        flipped = (new < 0) != (self.values[points] < 0)
        self.values[points], self.known[points] = new, True
        self.evaluations += len(points)
        return points[flipped]


def _follow_surface(field: Field, level: _Level, candidates: np.ndarray, full: np.ndarray,
                    resolution: int, chunk: int) -> None:
    """Evaluate corners until no cell with a sign change has an interpolated corner.

    candidates: (m,) linear cells, all those whose corner values change sign (at least);
    full: (f,) linear cells whose corners are evaluated in any case.  A cell can only
    start to change sign where one of its corners flips, so each round looks at the
    cells around the points that flipped in the previous one.
    """
    corners = np.concatenate([(full[:, None] + level.corner_steps).reshape(-1),
                              level.crossing_corners(candidates).reshape(-1)])
    while len(corners):
        flipped = level.evaluate(field, corners, resolution, chunk)
        corners = level.crossing_corners(level.cells_touching(flipped)).reshape(-1)


def _box_cells(points: np.ndarray, resolution: int, stride: int, pad: int) -> np.ndarray:
    """(m, 3) int every stride-sized cell of the bounding box of ``points`` : (n, 3), ``pad`` cells wider."""
    cells = _cells_holding(points, resolution, stride)
    lo = np.maximum(cells.min(axis=0) - pad, 0)
    hi = np.minimum(cells.max(axis=0) + pad, resolution // stride - 1)
    return _box(lo, hi)


def _coarse_to_fine(field: Field, config: ExtractionConfig,
                    hint_points: np.ndarray | None) -> tuple[np.ndarray, list[int]]:
    res, stride = config.resolution, config.coarse_stride
    hints = hint_points is not None and len(hint_points) > 0
    if hints and res % (2 * stride) == 0:
        stride *= 2  # the first refinement covers the hint box at coarse_stride
    k = res // stride + 1
    values = evaluate_in_chunks(field, _coords(_lattice(k) * stride, res), config.chunk).reshape(k, k, k)
    known = np.ones(values.shape, dtype=bool)
    evaluations = [values.size]
    cell = 2 * BOX_HALF / res
    while stride > 1:
        stack = _corner_stack(values)
        seeds = _children(np.argwhere(_sign_change(stack)))
        full = [np.zeros((0, 3), dtype=np.int64)]
        if config.band > 0:
            full.append(_children(np.argwhere(np.abs(stack).min(axis=0) < config.band * stride * cell * np.sqrt(3))))
        if hints:
            full.append(_cells_holding(hint_points, res, stride // 2))
            if stride // 2 == config.coarse_stride:
                full.append(_box_cells(hint_points, res, stride // 2, pad=2))
        finer_known = np.zeros((2 * k - 1,) * 3, dtype=bool)
        finer_known[::2, ::2, ::2] = known
        stride, k = stride // 2, 2 * k - 1
        level = _Level(_upsample(values), finer_known, stride)
        _follow_surface(field, level, level.linear(seeds), level.distinct(level.linear(np.concatenate(full))),
                        res, config.chunk)
        evaluations.append(level.evaluations)
        values, known = level.grid()
    return values, evaluations


def extract_mesh(field: Field, config: ExtractionConfig = ExtractionConfig(),
                 hint_points: np.ndarray | None = None) -> Extraction:
    """Evaluate ``field`` on the grid and return its zero level set as a mesh.

    hint_points: optional (n, 3) points known to lie on or near the surface (the
    input cloud); coarse-to-fine evaluates the corners of every cell that holds one.
    """
    start = time.perf_counter()
    if config.coarse_to_fine:
        values, evaluations = _coarse_to_fine(field, config, hint_points)
    else:
        values, evaluations = _dense(field, config)
    evaluated = time.perf_counter()
    mesh = mesh_from_grid(values, config.resolution)
    return Extraction(mesh, values, sum(evaluations), evaluated - start, time.perf_counter() - evaluated,
                      tuple(evaluations))


def _surface_box(values: np.ndarray) -> tuple[slice, ...]:
    """Slices of the grid ``values`` (k, k, k) that hold every cell marching cubes makes triangles in.

    Such a cell has a corner with f <= 0 and one with f >= 0 (whichever side f = 0
    counts on), so it lies within one cell of the bounding box of either kind of grid point.
    """
    sides = (values <= 0, values >= 0)
    box = []
    for axis in range(3):
        others = tuple(a for a in range(3) if a != axis)
        ends = [np.flatnonzero(side.any(axis=others))[[0, -1]] for side in sides]
        lo = max(max(first for first, _ in ends) - 1, 0)
        hi = min(min(last for _, last in ends) + 1, values.shape[axis] - 1)
        box.append(slice(int(lo), int(hi) + 1))
    return tuple(box)


def _crossing_corner_mask(values: np.ndarray) -> np.ndarray:
    """(k, l, m) bool: the corners of every cell of ``values`` (k, l, m) with corners on both sides of 0.

    skimage's marching cubes skips a cell unless its corners are in the mask, so with this mask
    it visits only the cells that make triangles: the same mesh, in a fraction of the time.  A
    corner at exactly 0 counts on both sides, as in ``_surface_box``.
    """
    def cell_view(array: np.ndarray, offset) -> np.ndarray:
        return array[tuple(slice(o, o + n - 1) for o, n in zip(offset, values.shape))]

    shape = tuple(n - 1 for n in values.shape)
    le, ge = values <= 0, values >= 0
    below, above = np.zeros(shape, bool), np.zeros(shape, bool)
    for offset in _OFFSETS:
        below |= cell_view(le, offset)
        above |= cell_view(ge, offset)
    crossing = below & above
    mask = np.zeros(values.shape, bool)
    for offset in _OFFSETS:
        cell_view(mask, offset)[...] |= crossing
    return mask


def mesh_from_grid(values: np.ndarray, resolution: int) -> trimesh.Trimesh:
    """Marching cubes on a (r+1)^3 grid of f over the box; an empty mesh if f never changes sign.

    Only the bounding box of the cells with a sign change is processed (the same
    triangles as the whole grid, in the same order).  Raises ValueError when f
    is NaN or infinite anywhere: a broken field must fail loudly, not pass as an
    empty surface.
    """
    bad = int(values.size - np.isfinite(values).sum())
    if bad:
        raise ValueError(f"the field is NaN or infinite at {bad} of {values.size} grid points")
    if not (values.min() < 0 < values.max()):
        return trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64))
    step = 2 * BOX_HALF / resolution
    box = _surface_box(values)
    cropped = values[box]
    # skimage's default ("descent") orients faces outward for a field that is lower inside
    verts, faces, _, _ = measure.marching_cubes(cropped, level=0.0, spacing=(step,) * 3,
                                                mask=_crossing_corner_mask(cropped))
    origin = np.array([s.start for s in box]) * step - BOX_HALF
    # vertices lie inside distinct grid edges, so they are distinct unless f is exactly 0 at a grid
    # point; only then is trimesh's vertex merge (a hash of every vertex) needed
    return trimesh.Trimesh(vertices=verts + origin, faces=faces, process=bool((cropped == 0).any()))
