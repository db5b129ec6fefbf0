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
from plyfile import PlyData

from benchmarks import methods as registry
from data_gen.files import atomic_path
from data_gen.frame import Normalisation
from data_gen.ingest import MESH_SUFFIXES
from data_gen.meshclean import MeshError, clean_trimesh
from data_gen.meshlab import MeshlabError
from data_gen.native import NativeCrash
from data_gen.orientation import estimate_normals
from nkf.extraction import ExtractionConfig
from nkf.interface import (InputError, Reconstruction, ReconstructionError, check_reconstruction, one_line,
                           validate_cloud)

TEXT_SUFFIXES = (".xyz", ".txt", ".pts", ".csv", ".xyzn")


def _read_ply(path: Path) -> tuple[np.ndarray, np.ndarray | None] | None:
    """A PLY point cloud's points and normals (n, 3) (None without nx/ny/nz), or None when the file holds
    faces (a mesh).  Read with plyfile, which gives every vertex property by name."""
    try:
        ply = PlyData.read(str(path))
    except Exception as exc:  # plyfile raises several types for malformed headers and bodies
        raise InputError(f"{path}: cannot read the PLY ({type(exc).__name__}: {one_line(exc)})") from None
    elements = {e.name: e for e in ply.elements}
    if "face" in elements and elements["face"].count > 0:
        return None
    if "vertex" not in elements:
        raise InputError(f"{path}: the PLY has no vertex element")
    vertex = elements["vertex"]
    names = {p.name for p in vertex.properties}
    if not {"x", "y", "z"} <= names:
        raise InputError(f"{path}: the PLY's vertices have no x, y, z properties")
    oriented = {"nx", "ny", "nz"} <= names
    try:
        points, normals = (np.column_stack([np.asarray(vertex[k], dtype=np.float64) for k in keys])
                           for keys in (("x", "y", "z"), ("nx", "ny", "nz") if oriented else ("x", "y", "z")))
    except (ValueError, TypeError) as exc:
        raise InputError(f"{path}: unreadable vertex properties ({one_line(exc)})") from None
    return points, normals if oriented else None


def read_cloud(path: str | Path, mesh_samples: int = 3000,
               seed: int = 0) -> tuple[np.ndarray, np.ndarray | None]:
    """Points (n, 3) and normals (n, 3) or None (a cloud without them), float64, from a file.

    PLY point clouds with or without nx/ny/nz vertex properties; text files with three columns
    x y z or six, x y z nx ny nz; .npz files with ``points`` and optionally ``normals``; a mesh (PLY with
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
        normals = None if normals is None else np.asarray(normals, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{path}: points and normals must be numbers") from None
    if points.ndim != 2 or points.shape[1] != 3 or (normals is not None and normals.shape != points.shape):
        found = "" if normals is None else f" and {normals.shape}"
        raise InputError(f"{path}: need points and normals of shape (n, 3), found {points.shape}{found}")
    return points, normals


def _read(path: Path, mesh_samples: int, seed: int) -> tuple[np.ndarray, np.ndarray | None]:
    suffix = path.suffix.lower()
    try:
        if suffix in TEXT_SUFFIXES:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # an empty file is reported below, not warned about
                data = np.loadtxt(path, delimiter="," if suffix == ".csv" else None, ndmin=2)
            if data.shape[1] != 3 and data.shape[1] < 6:
                raise InputError(f"{path}: need 3 columns (x y z) or 6 (x y z nx ny nz), found {data.shape[1]}")
            return data[:, :3], (data[:, 3:6] if data.shape[1] >= 6 else None)
        if suffix == ".npz":
            with np.load(path) as arrays:
                if "points" not in arrays:
                    raise InputError(f"{path}: .npz needs an array 'points' (and 'normals', if it has them)")
                normals = arrays["normals"].astype(np.float64) if "normals" in arrays else None
                return arrays["points"].astype(np.float64), normals
        if suffix == ".ply":  # a cloud, or a mesh (read below)
            cloud = _read_ply(path)
            if cloud is not None:
                return cloud
        elif suffix not in MESH_SUFFIXES:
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
    if isinstance(loaded, trimesh.PointCloud):  # a cloud in a format without normals (e.g. OBJ vertices)
        return np.asarray(loaded.vertices, dtype=np.float64), None
    raise InputError(f"{path}: holds neither a point cloud nor a mesh")


@dataclass(frozen=True)
class CloudReconstruction:
    """mesh: in the input's units and placement; unit: the method's result in the unit frame;
    estimated_normals: whether the normals were estimated (the cloud came without them)."""

    mesh: trimesh.Trimesh
    unit: Reconstruction
    normalisation: Normalisation
    estimated_normals: bool = False


def reconstruct_cloud(points: np.ndarray, normals: np.ndarray | None, method: str = "ns", resolution: int = 128,
                      overrides: dict[str, Any] | None = None, source: str = "input") -> CloudReconstruction:
    """Normalise the cloud into the unit frame, reconstruct it with ``method``, map the mesh back.

    Without ``normals`` they are estimated from the points and turned outward
    (:func:`data_gen.orientation.estimate_normals`; thin parts may keep some wrong).
    """
    estimated = normals is None
    if estimated:
        points, _ = validate_cloud(points, np.ones_like(np.asarray(points, dtype=np.float64)), source)
        try:
            normals = estimate_normals(points)
        except (MeshlabError, NativeCrash, ValueError) as exc:
            raise InputError(f"{source}: normals could not be estimated: {one_line(exc)}") from None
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
        unit = check_reconstruction(runner.reconstruct(norm.apply(points), normals,
                                                       ExtractionConfig(resolution=resolution)), method)
    except InputError as exc:
        raise InputError(f"{source}: {one_line(exc)}") from None
    except (ReconstructionError, ValueError, FloatingPointError) as exc:
        raise ReconstructionError(f"{source}: {method}: {one_line(exc)}") from None
    except Exception as exc:
        if registry.METHODS[method].origin == registry.BUILTIN:
            raise  # a bug of ours: the traceback says where
        raise ReconstructionError(f"{source}: {method} ({registry.METHODS[method].origin}) failed: "
                                  f"{type(exc).__name__}: {one_line(exc)}") from None
    mesh = trimesh.Trimesh(norm.invert(np.asarray(unit.mesh.vertices)), unit.mesh.faces, process=False)
    return CloudReconstruction(mesh, unit, norm, estimated)


def write_mesh_atomic(mesh: trimesh.Trimesh, out: Path, file_type: str | None = None) -> None:
    """Export ``mesh`` to ``out`` (format from ``file_type`` or the suffix) through :func:`atomic_path`."""
    with atomic_path(Path(out)) as tmp:
        mesh.export(tmp, file_type=file_type)
