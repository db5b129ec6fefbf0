"""Ingest a user's mesh files: read, diagnose, make watertight, normalise.

A closed manifold mesh is kept as it is (overlapping closed bodies are merged
by an exact CSG union).  Anything else, open, non-manifold or self-overlapping,
is rebuilt from its generalised winding number: occupancy ``|w| > 0.5`` on a
grid, then marching cubes.  The winding number closes holes sensibly, which is
why it is used rather than ray parity.  Every repair is recorded.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import manifold3d as m3
import numpy as np
import trimesh
from skimage import measure

from data_gen import occupancy
from data_gen.frame import BOX_HALF, Normalisation

MESH_SUFFIXES = (".obj", ".ply", ".off", ".stl", ".glb", ".gltf")


class IngestError(ValueError):
    """A mesh file that cannot be used; the message names the file and the reason."""


@dataclass(frozen=True)
class IngestedMesh:
    """mesh: watertight, unit frame; normalisation: source units -> unit frame; repairs: what was done."""

    mesh: trimesh.Trimesh
    normalisation: Normalisation
    repairs: tuple[str, ...]
    diagnosis: dict


def find_mesh_files(directory: Path) -> list[Path]:
    """Every supported mesh file under ``directory`` (recursively), sorted."""
    return sorted(p for p in directory.rglob("*") if p.is_file() and p.suffix.lower() in MESH_SUFFIXES)


def read_mesh(path: Path) -> trimesh.Trimesh:
    """Read any supported file as one triangle mesh (scenes are flattened)."""
    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for corrupt files
        raise IngestError(f"{path}: cannot read mesh ({type(exc).__name__}: {exc})") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise IngestError(f"{path}: file holds no triangles")
    vertices = np.asarray(loaded.vertices, dtype=np.float64)
    if not np.all(np.isfinite(vertices)):
        raise IngestError(f"{path}: vertex coordinates contain NaN or inf")
    mesh = trimesh.Trimesh(vertices=vertices, faces=np.asarray(loaded.faces, dtype=np.int64), process=True)
    if len(mesh.faces) == 0 or mesh.area <= 1e-12 * max(1.0, float(np.ptp(vertices, axis=0).max()) ** 2):
        raise IngestError(f"{path}: mesh has no surface area")
    return mesh


def _as_manifold(mesh: trimesh.Trimesh) -> m3.Manifold | None:
    """The mesh as a manifold3d solid, or None if it is not a closed 2-manifold."""
    solid = m3.Manifold(m3.Mesh(vert_properties=np.asarray(mesh.vertices, dtype=np.float32),
                                tri_verts=np.asarray(mesh.faces, dtype=np.uint32)))
    if solid.status() != m3.Error.NoError or solid.is_empty() or solid.volume() <= 0:
        return None
    return solid


def winding_remesh(mesh: trimesh.Trimesh, resolution: int) -> trimesh.Trimesh:
    """Watertight rebuild of ``mesh`` (unit frame) from winding-number occupancy on a grid.

    The grid spans the padded box [-BOX_HALF, BOX_HALF]^3 with ``resolution`` samples per axis.
    """
    axis = np.linspace(-BOX_HALF, BOX_HALF, resolution)
    grid = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), axis=-1).reshape(-1, 3)
    w = np.abs(occupancy.winding_number(mesh.vertices, mesh.faces, grid)).reshape((resolution,) * 3)
    if w.max() <= 0.5:
        raise IngestError("encloses no volume (winding number never exceeds 0.5)")
    w = np.pad(w, 1)  # a zero border closes surfaces that touch the box
    verts, faces, _, _ = measure.marching_cubes(w, level=0.5, spacing=(axis[1] - axis[0],) * 3)
    verts = verts - (axis[1] - axis[0]) + axis[0]
    # skimage orients triangles for a field increasing inward; flip to outward normals
    out = trimesh.Trimesh(vertices=verts, faces=faces[:, ::-1], process=True)
    if out.volume < 0:
        out.invert()
    return out


def make_watertight(path: Path, mesh: trimesh.Trimesh, resolution: int = 128) -> IngestedMesh:
    """Diagnose and repair ``mesh`` read from ``path``; return it watertight in the unit frame."""
    norm = Normalisation.of(mesh.vertices)
    mesh = trimesh.Trimesh(vertices=norm.apply(mesh.vertices), faces=mesh.faces, process=False)
    bodies = mesh.split(only_watertight=False)
    diagnosis = {
        "watertight": bool(mesh.is_watertight),
        "winding_consistent": bool(mesh.is_winding_consistent),
        "bodies": int(len(bodies)),
        "faces": int(len(mesh.faces)),
    }
    repairs: list[str] = []
    solid = _as_manifold(mesh) if mesh.is_watertight and mesh.is_winding_consistent else None
    if solid is None and mesh.is_watertight and mesh.is_winding_consistent:
        # closed but inside-out: flip and try again
        flipped = mesh.copy()
        flipped.invert()
        solid = _as_manifold(flipped)
        if solid is not None:
            repairs.append("flipped inward-facing normals")
    if solid is not None:
        parts = solid.decompose()
        if len(parts) > 1:
            solid = m3.Manifold.batch_boolean(parts, m3.OpType.Add)
            repairs.append(f"merged {len(parts)} closed bodies by CSG union")
        out = solid.to_mesh()
        result = trimesh.Trimesh(vertices=np.asarray(out.vert_properties[:, :3], dtype=np.float64),
                                 faces=np.asarray(out.tri_verts, dtype=np.int64), process=True)
    else:
        reasons = []
        if not mesh.is_watertight:
            reasons.append("open")
        if not mesh.is_winding_consistent:
            reasons.append("inconsistent winding")
        if mesh.is_watertight and mesh.is_winding_consistent:
            reasons.append("not a valid 2-manifold")
        if len(bodies) > 1:
            reasons.append(f"{len(bodies)} bodies")
        try:
            result = winding_remesh(mesh, resolution)
        except IngestError as exc:
            raise IngestError(f"{path}: {exc}") from None
        repairs.append(f"rebuilt from winding-number occupancy at {resolution}^3 ({', '.join(reasons)})")
    # the repaired mesh may differ slightly in extent: renormalise, composing the two maps
    second = Normalisation.of(result.vertices)
    result = trimesh.Trimesh(vertices=second.apply(result.vertices), faces=result.faces, process=False)
    total = Normalisation(
        center=tuple(float(c) for c in np.asarray(norm.center) + np.asarray(second.center) / norm.scale),
        scale=norm.scale * second.scale,
    )
    if not result.is_watertight or result.volume <= 0:
        raise IngestError(f"{path}: repair did not produce a closed solid")
    return IngestedMesh(result, total, tuple(repairs), diagnosis)


def ingest(path: Path, resolution: int = 128) -> IngestedMesh:
    """Read ``path`` and return it watertight in the unit frame, or raise :class:`IngestError`."""
    return make_watertight(path, read_mesh(path), resolution)
