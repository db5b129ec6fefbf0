"""The +/- epsilon constraints along the normals, shared by NKF, Neural Splines and Conv-OccNet*.

An oriented point x with unit normal n gives x + eps n (outside, target +eps)
and x - eps n (inside, target -eps); Neural Splines also keeps x itself
(target 0).  The sign convention is the project's: f < 0 inside.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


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
