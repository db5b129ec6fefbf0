"""The per-shape files on disk (ConvONet-compatible) and how to write and read them.

A shape directory holds:

- ``mesh.ply``        the watertight mesh in the unit frame;
- ``pointcloud.npz``  ``points`` (n_surface, 3) float16 and ``normals`` (n_surface, 3) float16;
- ``points.npz``      ``points`` (n_uniform, 3) float16 uniform in the box and
                      ``occupancies`` (ceil(n_uniform/8),) uint8 packed bits;
- ``points_near.npz`` the same for near-surface training points, plus ``sigma`` (n_near,) float16;
- ``meta.json``       category, generator name/version/params, seed, source file, repairs.

Occupancy is computed on the float16-rounded points, so stored labels are exact
for the stored coordinates.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from data_gen import occupancy
from data_gen.files import dumps_json, write_npz
from data_gen.sampling import sample_near_surface, sample_surface, sample_uniform

SHAPE_FILES = ("mesh.ply", "pointcloud.npz", "points.npz", "points_near.npz", "meta.json")


@dataclass(frozen=True)
class SampleConfig:
    """How many samples each shape stores.

    n_surface:   surface points with normals (pointcloud.npz).
    n_uniform:   uniform points in the box with occupancy (points.npz; IoU is scored on them).
    n_near:      near-surface training points with occupancy (points_near.npz).
    near_sigmas: standard deviations of the near-surface offsets, shared out evenly.
    """

    n_surface: int = 100_000
    n_uniform: int = 100_000
    n_near: int = 100_000
    near_sigmas: tuple[float, ...] = (0.01, 0.03)


POINT_ARRAYS = ("surface_points", "surface_normals", "uniform_points", "near_points")  # of a ShapeData


@dataclass(frozen=True)
class ShapeData:
    """A shape read back from disk; point arrays as float32 (unless read as float16), occupancies
    unpacked to bool."""

    path: Path
    mesh: trimesh.Trimesh
    surface_points: np.ndarray
    surface_normals: np.ndarray
    uniform_points: np.ndarray
    uniform_occupancy: np.ndarray
    near_points: np.ndarray
    near_occupancy: np.ndarray
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def nbytes(self) -> int:
        """Bytes of its point and occupancy arrays (the mesh not counted)."""
        return sum(getattr(self, name).nbytes for name in (*POINT_ARRAYS, "uniform_occupancy", "near_occupancy"))


def _half(x: np.ndarray) -> np.ndarray:
    return np.asarray(x, dtype=np.float16)


def write_shape_files(directory: Path, mesh: trimesh.Trimesh, meta: dict[str, Any],
                      config: SampleConfig, rng: np.random.Generator,
                      face_weight: np.ndarray | None = None) -> None:
    """Sample ``mesh`` (watertight, unit frame) and write all shape files into ``directory``.

    face_weight: optional (f,) multiplier on face areas for the surface samples.
    """
    surface = sample_surface(mesh, config.n_surface, rng, face_weight)
    uniform = _half(sample_uniform(config.n_uniform, rng))
    near = _half(sample_near_surface(surface.points, config.n_near, config.near_sigmas, rng))
    sigma = _half(np.asarray(config.near_sigmas)[np.arange(config.n_near) % len(config.near_sigmas)])
    occ_uniform = occupancy.inside(mesh.vertices, mesh.faces, uniform)
    occ_near = occupancy.inside(mesh.vertices, mesh.faces, near)

    mesh.export(directory / "mesh.ply", file_type="ply", encoding="binary")
    write_npz(directory / "pointcloud.npz", points=_half(surface.points), normals=_half(surface.normals))
    write_npz(directory / "points.npz", points=uniform, occupancies=occupancy.pack(occ_uniform))
    write_npz(directory / "points_near.npz", points=near, occupancies=occupancy.pack(occ_near), sigma=sigma)
    stats = {
        "n_faces": int(len(mesh.faces)),
        "n_vertices": int(len(mesh.vertices)),
        "volume": float(mesh.volume),
        "area": float(mesh.area),
        "inside_fraction_uniform": float(occ_uniform.mean()),
        "samples": {"n_surface": config.n_surface, "n_uniform": config.n_uniform,
                    "n_near": config.n_near, "near_sigmas": list(config.near_sigmas)},
    }
    (directory / "meta.json").write_text(dumps_json({**meta, "stats": stats}))


def is_complete(directory: Path) -> bool:
    """True when every shape file exists (shapes are renamed into place whole)."""
    return all((directory / name).is_file() for name in SHAPE_FILES)


def load_shape(directory: Path, dtype: type = np.float32) -> ShapeData:
    """Read a shape directory written by :func:`write_shape_files`.

    dtype: of the point arrays; ``np.float16`` keeps them as stored (half the memory of float32,
    and every value the same: float32 holds each float16 exactly).
    """
    directory = Path(directory)
    mesh = trimesh.load(directory / "mesh.ply", force="mesh", process=False)
    with np.load(directory / "pointcloud.npz") as pc, np.load(directory / "points.npz") as pts, \
            np.load(directory / "points_near.npz") as near:
        uniform_points = pts["points"].astype(dtype)
        near_points = near["points"].astype(dtype)
        return ShapeData(
            path=directory,
            mesh=mesh,
            surface_points=pc["points"].astype(dtype),
            surface_normals=pc["normals"].astype(dtype),
            uniform_points=uniform_points,
            uniform_occupancy=occupancy.unpack(pts["occupancies"], len(uniform_points)),
            near_points=near_points,
            near_occupancy=occupancy.unpack(near["occupancies"], len(near_points)),
            meta=json.loads((directory / "meta.json").read_text()),
        )
