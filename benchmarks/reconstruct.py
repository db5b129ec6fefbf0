"""Reconstruct a user's oriented point cloud: read it, normalise, run a method, map the mesh back.

Python use::

    from benchmarks.reconstruct import read_cloud, reconstruct_cloud
    points, normals = read_cloud("scan.ply")
    mesh = reconstruct_cloud(points, normals, method="ns").mesh   # trimesh, in the input's units
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from benchmarks import methods as registry
from data_gen.files import atomic_path
from data_gen.frame import Normalisation
from data_gen.ingest import MESH_SUFFIXES
from data_gen.meshclean import MeshError, clean_trimesh
from nkf.extraction import ExtractionConfig
from nkf.interface import InputError, Reconstruction, ReconstructionError, one_line, validate_cloud

TEXT_SUFFIXES = (".xyz", ".txt", ".pts", ".csv", ".xyzn")


def _ply_normals(cloud: trimesh.PointCloud) -> np.ndarray | None:
    raw = cloud.metadata.get("_ply_raw", {}).get("vertex", {}).get("data")
    if raw is None:
        return None
    names = raw.keys() if isinstance(raw, dict) else (raw.dtype.names or ())
    if not all(k in names for k in ("nx", "ny", "nz")):
        return None
    return np.column_stack([np.asarray(raw[k], dtype=np.float64).ravel() for k in ("nx", "ny", "nz")])


def read_cloud(path: str | Path, mesh_samples: int = 3000, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Oriented points (n, 3) and normals (n, 3), float64, from a file.

    PLY point clouds need nx/ny/nz vertex properties; text files hold six columns
    x y z nx ny nz; .npz files hold ``points`` and ``normals``; a mesh (PLY with
    faces, OBJ, OFF, STL, GLB) is sampled with face normals.  Raises
    :class:`InputError` (one line, naming the file) for anything else; the
    values themselves (NaN, zero normals) are checked by :func:`reconstruct_cloud`.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: no such file")
    points, normals = _read(path, mesh_samples, seed)
    try:
        points = np.asarray(points, dtype=np.float64)
        normals = np.asarray(normals, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{path}: points and normals must be numbers") from None
    if points.ndim != 2 or points.shape[1] != 3 or normals.shape != points.shape:
        raise InputError(f"{path}: need points and normals of shape (n, 3), found {points.shape} and {normals.shape}")
    return points, normals


def _read(path: Path, mesh_samples: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    suffix = path.suffix.lower()
    try:
        if suffix in TEXT_SUFFIXES:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # an empty file is reported below, not warned about
                data = np.loadtxt(path, delimiter="," if suffix == ".csv" else None, ndmin=2)
            if data.shape[1] < 6:
                raise InputError(f"{path}: need 6 columns (x y z nx ny nz), found {data.shape[1]}")
            return data[:, :3], data[:, 3:6]
        if suffix == ".npz":
            with np.load(path) as arrays:
                if "points" not in arrays or "normals" not in arrays:
                    raise InputError(f"{path}: .npz needs arrays 'points' and 'normals'")
                return arrays["points"].astype(np.float64), arrays["normals"].astype(np.float64)
        if suffix not in MESH_SUFFIXES:  # PLY holds a cloud or a mesh
            raise InputError(f"{path}: unsupported file type {suffix!r} (PLY, XYZ text, NPZ or a mesh)")
        loaded = trimesh.load(path, process=False)
        if isinstance(loaded, trimesh.Scene):
            loaded = loaded.to_geometry()
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"{path}: cannot read ({type(exc).__name__}: {one_line(exc)})") from None
    if isinstance(loaded, trimesh.Trimesh) and len(loaded.faces):
        try:  # faces with NaN corners or no area have no normal to sample
            mesh = clean_trimesh(loaded, str(path))
        except MeshError as exc:
            raise InputError(str(exc)) from None
        points, face = trimesh.sample.sample_surface(mesh, mesh_samples, seed=np.random.default_rng(seed))
        return np.asarray(points), np.asarray(mesh.face_normals[face])
    if isinstance(loaded, trimesh.PointCloud):
        try:
            normals = _ply_normals(loaded)
        except (ValueError, TypeError) as exc:
            raise InputError(f"{path}: unreadable normals ({one_line(exc)})") from None
        if normals is None:
            raise InputError(f"{path}: the point cloud has no normals (nx, ny, nz); the methods need oriented points")
        return np.asarray(loaded.vertices, dtype=np.float64), normals
    raise InputError(f"{path}: holds neither a point cloud nor a mesh")


@dataclass(frozen=True)
class CloudReconstruction:
    """mesh: in the input's units and placement; unit: the method's result in the unit frame."""

    mesh: trimesh.Trimesh
    unit: Reconstruction
    normalisation: Normalisation


def reconstruct_cloud(points: np.ndarray, normals: np.ndarray, method: str = "ns", resolution: int = 128,
                      overrides: dict[str, Any] | None = None, source: str = "input") -> CloudReconstruction:
    """Normalise the cloud into the unit frame, reconstruct it with ``method``, map the mesh back."""
    points, normals = validate_cloud(points, normals, source)
    try:
        norm = Normalisation.of(points)
    except ValueError:
        raise InputError(f"{source}: all points coincide") from None
    try:
        runner, _ = registry.build(method, overrides)
    except KeyError as exc:  # an unknown method or config field
        raise ValueError(exc.args[0]) from None
    try:
        unit = runner.reconstruct(norm.apply(points), normals, ExtractionConfig(resolution=resolution))
    except InputError as exc:
        raise InputError(f"{source}: {one_line(exc)}") from None
    except (ReconstructionError, ValueError, FloatingPointError) as exc:
        raise ReconstructionError(f"{source}: {method}: {one_line(exc)}") from None
    mesh = trimesh.Trimesh(norm.invert(np.asarray(unit.mesh.vertices)), unit.mesh.faces, process=False)
    return CloudReconstruction(mesh, unit, norm)


def write_mesh_atomic(mesh: trimesh.Trimesh, out: Path, file_type: str | None = None) -> None:
    """Export ``mesh`` to ``out`` (format from ``file_type`` or the suffix) through :func:`atomic_path`."""
    with atomic_path(Path(out)) as tmp:
        mesh.export(tmp, file_type=file_type)
