"""The +/- epsilon constraints along the normals, shared by NKF, Neural Splines and Conv-OccNet*.

An oriented point x with unit normal n gives x + eps n (outside, target +eps)
and x - eps n (inside, target -eps); Neural Splines also keeps x itself
(target 0).  The sign convention is the project's: f < 0 inside.

NKF also pins its far field (:func:`far_field_constraints`): points on the
padded box's boundary, which lies outside every shape of the unit frame.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import torch

from data_gen.frame import BOX_HALF

# every shape lies in the unit cube [-0.5, 0.5]^3, so the padded box's boundary is at least this far outside it
FAR_FIELD_MARGIN = BOX_HALF - 0.5


@dataclass(frozen=True)
class Constraints:
    """points: (m, 3), ordered [X, X+, X-] (or [X+, X-] without the surface);
    labels: (m,) 0 on the surface, +1 outside, -1 inside; targets: (m,) labels * epsilon.
    All in the dtype and on the device of the input points."""

    points: torch.Tensor
    labels: torch.Tensor
    targets: torch.Tensor


def offset_constraints(points: torch.Tensor, normals: torch.Tensor, epsilon: float,
                       include_surface: bool) -> Constraints:
    """The constraint points of an oriented cloud ``points``, ``normals`` : (n, 3) (unit normals)."""
    points = torch.as_tensor(points)
    normals = torch.as_tensor(normals, dtype=points.dtype, device=points.device)
    ones = points.new_ones(len(points))
    parts, labels = [points + epsilon * normals, points - epsilon * normals], [ones, -ones]
    if include_surface:
        parts.insert(0, points)
        labels.insert(0, points.new_zeros(len(points)))
    label = torch.cat(labels)
    return Constraints(torch.cat(parts), label, label * epsilon)


def far_field_constraints(lattice: int, dtype: torch.dtype = torch.float32,
                          device: torch.device | str = "cpu") -> Constraints:
    """The points of a ``lattice``^3 grid spanning the padded box that lie on its boundary, as outside constraints.

    lattice = 3 gives the 26 corners, edge midpoints and face centres; their target is
    +FAR_FIELD_MARGIN, a lower bound of their distance to any shape (the field near the data
    has the scale of a distance: +/- eps at offset eps).  lattice < 2 gives none.
    """
    ticks = torch.linspace(-BOX_HALF, BOX_HALF, lattice, dtype=torch.float64).tolist() if lattice >= 2 else []
    points = [p for p in itertools.product(ticks, repeat=3) if max(abs(c) for c in p) >= BOX_HALF - 1e-9]
    points = torch.tensor(points, dtype=dtype, device=device).reshape(-1, 3)
    labels = torch.ones(len(points), dtype=dtype, device=device)
    return Constraints(points, labels, labels * FAR_FIELD_MARGIN)
