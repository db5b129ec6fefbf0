"""What every reconstruction method takes and returns.

A method receives an oriented point cloud in the unit frame (points (n, 3),
normals (n, 3)) and returns a :class:`Reconstruction`: a mesh and, where the
method has one, the implicit field (f < 0 inside) it was extracted from.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import trimesh

from nkf.extraction import ExtractionConfig, Field


class InputError(ValueError):
    """The input point cloud cannot be reconstructed; the message says what is wrong."""


class ReconstructionError(RuntimeError):
    """A method failed on a valid input (e.g. the solver broke down)."""


def one_line(exc: BaseException | str) -> str:
    """An error's message on one line (library messages may span several), for a user-facing error."""
    return " ".join(str(exc).split())


@dataclass(frozen=True)
class Reconstruction:
    """mesh: unit frame (may be empty); field: f(points (n,3)) -> (n,), or None;
    timings: seconds per stage ('fit', 'extraction', ...); info: method-specific facts."""

    mesh: trimesh.Trimesh
    field: Field | None = None
    timings: dict[str, float] = dataclasses.field(default_factory=dict)
    info: dict[str, Any] = dataclasses.field(default_factory=dict)


class Method(Protocol):
    """A reconstruction method with a typed config (a dataclass; its fields are what ``--set`` overrides).

    ``reconstruct`` gets the cloud in the unit frame (the shape's bounding box centred at the origin,
    its longest side 1; the benchmark's box is [-0.55, 0.55]^3): points (n, 3) and unit normals (n, 3),
    float64, outward, already checked by :func:`validate_cloud`. ``extraction`` says how a method with an
    implicit field should mesh it (``nkf.extraction.extract_mesh`` does that for any f(points) -> values).
    It returns a :class:`Reconstruction` in the same frame. It raises :class:`InputError` for an input it
    cannot take and :class:`ReconstructionError` when it fails on a valid one; the benchmark records
    either as a failed row and goes on.
    """

    name: str
    config: Any

    def reconstruct(self, points: np.ndarray, normals: np.ndarray,
                    extraction: ExtractionConfig) -> Reconstruction: ...


def check_reconstruction(result: Any, source: str) -> Reconstruction:
    """``result`` if it is a Reconstruction with a finite triangle mesh and numeric timings; else
    :class:`ReconstructionError` naming ``source`` (the method) and what is wrong."""
    if not isinstance(result, Reconstruction):
        raise ReconstructionError(f"{source}: reconstruct() returned {type(result).__name__}, not a Reconstruction")
    mesh = result.mesh
    if not isinstance(mesh, trimesh.Trimesh):
        raise ReconstructionError(f"{source}: the reconstruction's mesh is a {type(mesh).__name__}, not a trimesh.Trimesh")
    if len(mesh.vertices) and not np.isfinite(np.asarray(mesh.vertices)).all():
        raise ReconstructionError(f"{source}: the mesh has NaN or inf vertices")
    if result.field is not None and not callable(result.field):
        raise ReconstructionError(f"{source}: the reconstruction's field is not callable")
    timings = result.timings if isinstance(result.timings, dict) else {"(not a dict)": None}
    bad = [k for k, v in timings.items() if not isinstance(v, (int, float)) or isinstance(v, bool)]
    if bad:
        raise ReconstructionError(f"{source}: timings must map stage names to seconds (bad: {', '.join(map(str, bad))})")
    return result


MIN_POINTS = 8


def validate_cloud(points: np.ndarray, normals: np.ndarray, source: str = "input") -> tuple[np.ndarray, np.ndarray]:
    """Check an oriented cloud and return it as float64 with unit normals.

    Raises :class:`InputError` naming ``source`` for: wrong shapes, fewer than
    MIN_POINTS points, NaN/inf coordinates or normals, zero-length normals.
    """
    points = np.asarray(points, dtype=np.float64)
    normals = np.asarray(normals, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"{source}: points must have shape (n, 3), got {points.shape}")
    if normals.shape != points.shape:
        raise InputError(f"{source}: normals shape {normals.shape} does not match points {points.shape}")
    if len(points) < MIN_POINTS:
        raise InputError(f"{source}: only {len(points)} points; at least {MIN_POINTS} are needed")
    if not np.isfinite(points).all():
        raise InputError(f"{source}: {int((~np.isfinite(points)).any(axis=1).sum())} points have NaN or inf coordinates")
    if not np.isfinite(normals).all():
        raise InputError(f"{source}: {int((~np.isfinite(normals)).any(axis=1).sum())} normals have NaN or inf entries")
    length = np.linalg.norm(normals, axis=1)
    zero = length < 1e-8
    if zero.any():
        raise InputError(f"{source}: {int(zero.sum())} of {len(points)} normals have zero length; "
                         "the methods need oriented points")
    return points, normals / length[:, None]
