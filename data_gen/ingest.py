"""Ingest a user's mesh files: read, diagnose, make watertight, normalise.

A closed manifold mesh is kept as it is (overlapping closed bodies are merged
by an exact CSG union).  Anything else, open, non-manifold or self-overlapping,
is rebuilt from its generalised winding number: occupancy ``|w| > 0.5`` on a
grid, then marching cubes.  The winding number closes holes sensibly, which is
why it is used rather than ray parity.  Every repair is recorded.

Files are cleaned (:mod:`data_gen.meshclean`) before manifold3d or libigl see
them, and the result is checked the way a user loads it: after merging
vertices by position it must be edge-manifold, watertight, consistently
wound and of positive volume (:func:`data_gen.csg.merge_problems`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import manifold3d as m3
import numpy as np
import trimesh
from skimage import measure

from data_gen import csg, occupancy
from data_gen.frame import BOX_HALF, Normalisation
from data_gen.meshclean import MeshError, clean_mesh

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


def _cleaning_note(removed: dict[str, int], stage: str) -> list[str]:
    """The repairs entry for what :func:`clean_mesh` dropped at ``stage`` (none when nothing)."""
    if not removed:
        return []
    return [f"cleaned {stage}: dropped " + ", ".join(f"{n} {reason}" for reason, n in removed.items())]


def read_mesh(path: Path) -> tuple[trimesh.Trimesh, tuple[str, ...]]:
    """Read any supported file as one cleaned triangle mesh (scenes are flattened).

    Returns the mesh, vertices merged by position, and the cleaning it took
    (repairs entries).  Faces native code would choke on (bad indices, NaN
    vertices, null area, duplicates) are dropped, before and after the merge,
    which can collapse near-degenerate faces.
    """
    try:
        loaded = trimesh.load(path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for corrupt files
        raise IngestError(f"{path}: cannot read mesh ({type(exc).__name__}: {exc})") from None
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise IngestError(f"{path}: file holds no triangles")
    try:
        raw = clean_mesh(np.asarray(loaded.vertices, dtype=np.float64), np.asarray(loaded.faces), what=str(path))
        merged = trimesh.Trimesh(vertices=raw.vertices, faces=raw.faces, process=True)
        clean = clean_mesh(merged.vertices, merged.faces, what=str(path))
    except MeshError as exc:  # its message names the file
        raise IngestError(str(exc)) from None
    repairs = _cleaning_note(raw.removed, "file") + _cleaning_note(clean.removed, "after merging vertices")
    mesh = clean.trimesh()
    extent = float(np.ptp(mesh.vertices, axis=0).max())
    if mesh.area <= 1e-12 * max(1.0, extent) ** 2:
        raise IngestError(f"{path}: mesh has no surface area")
    return mesh, tuple(repairs)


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


def make_watertight(path: Path, mesh: trimesh.Trimesh, resolution: int = 128,
                    cleaning: tuple[str, ...] = ()) -> IngestedMesh:
    """Diagnose and repair ``mesh`` read from ``path``; return it watertight in the unit frame.

    ``mesh`` must be clean (as :func:`read_mesh` returns it); ``cleaning`` is
    what that took, the first repairs recorded.
    """
    norm = Normalisation.of(mesh.vertices)
    mesh = trimesh.Trimesh(vertices=norm.apply(mesh.vertices), faces=mesh.faces, process=False)
    bodies = mesh.split(only_watertight=False)
    diagnosis = {
        "watertight": bool(mesh.is_watertight),
        "winding_consistent": bool(mesh.is_winding_consistent),
        "bodies": int(len(bodies)),
        "faces": int(len(mesh.faces)),
    }
    repairs: list[str] = list(cleaning)
    solid = _as_manifold(mesh) if mesh.is_watertight and mesh.is_winding_consistent else None
    if solid is None and mesh.is_watertight and mesh.is_winding_consistent:
        # closed but inside-out: flip and try again
        flipped = mesh.copy()
        flipped.invert()
        solid = _as_manifold(flipped)
        if solid is not None:
            repairs.append("flipped inward-facing normals")
    result = None
    if solid is not None:
        parts = solid.decompose()
        if len(parts) > 1:
            solid = m3.Manifold.batch_boolean(parts, m3.OpType.Add)
            repairs.append(f"merged {len(parts)} closed bodies by CSG union")
        result = _merge_safe(solid, repairs)
    if result is None:
        reasons = []
        faces_per_edge = np.unique(mesh.edges_sorted, axis=0, return_counts=True)[1]
        if (faces_per_edge == 1).any():
            reasons.append("open")
        if (faces_per_edge > 2).any():
            reasons.append(f"{int((faces_per_edge > 2).sum())} non-manifold edges")
        if not mesh.is_winding_consistent:
            reasons.append("inconsistent winding")
        if mesh.is_watertight and mesh.is_winding_consistent:
            reasons.append("not a valid 2-manifold" if solid is None else "bodies touch after the union")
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
    # several bodies are allowed: a user's file may hold several objects
    problems = csg.merge_problems(result, single_body=False)
    if problems:
        raise IngestError(f"{path}: repair did not produce a closed solid ({'; '.join(problems)})")
    return IngestedMesh(result, total, tuple(repairs), diagnosis)


def _merge_safe(solid: m3.Manifold, repairs: list[str]) -> trimesh.Trimesh | None:
    """``solid`` (unit frame) as a mesh that stays closed under a position merge, or None.

    manifold3d keeps copies of vertices where bodies touch; merged by position,
    an edge contact has four faces.  Such contacts are filled with thin rods
    (:func:`data_gen.csg.seal_contacts`), recorded in ``repairs``; None when
    that fails (the caller then rebuilds from the winding number).  A mesh that
    merges cleanly is kept as it is, even with a vertex where two sheets meet.
    """
    mesh = csg.merged_view(csg.to_trimesh(solid))
    if not csg.merge_problems(mesh, single_body=False):
        return mesh
    segments, points = csg.contact_defects(csg.to_trimesh(solid))
    try:
        solid = csg.seal_contacts(solid)
    except csg.CSGError:
        return None
    repairs.append(f"filled {len(segments)} contact edges and {len(points)} contact points with thin rods")
    mesh = csg.merged_view(csg.to_trimesh(solid))
    return mesh if not csg.merge_problems(mesh, single_body=False) else None


def ingest(path: Path, resolution: int = 128) -> IngestedMesh:
    """Read ``path`` and return it watertight in the unit frame, or raise :class:`IngestError`."""
    mesh, cleaning = read_mesh(path)
    return make_watertight(path, mesh, resolution, cleaning)
