"""Clean and validate triangle meshes before native code sees them.

pymeshlab, libigl and manifold3d are C++ libraries: handed a face with an
out-of-range index, a NaN vertex, a zero-area or a duplicated face, some of
them end the process (pymeshlab's quadric decimation segfaults on a
marching-cubes mesh with eight zero-area faces and one duplicate).  Every mesh
passes through :func:`clean_mesh` on its way to them: it returns arrays those
libraries accept (C-contiguous float64 vertices, int64 faces) holding only
faces with three distinct, finite, referenced vertices and a non-zero area,
each vertex set once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

# a face whose doubled area is below this fraction of the mesh's squared extent
# has no usable normal: null for every library that divides by it
AREA_TOLERANCE = 1e-12


class MeshError(ValueError):
    """A mesh that cannot be cleaned into a usable surface; the message says why."""


@dataclass(frozen=True)
class CleanMesh:
    """vertices: (v, 3) float64, faces: (f, 3) int64, both C-contiguous;
    removed: how many faces (or vertices) each check dropped, by reason."""

    vertices: np.ndarray
    faces: np.ndarray
    removed: dict[str, int] = field(default_factory=dict)

    def trimesh(self) -> trimesh.Trimesh:
        """The cleaned mesh as a trimesh, without trimesh's own processing."""
        return trimesh.Trimesh(vertices=self.vertices, faces=self.faces, process=False)


def clean_mesh(vertices: np.ndarray, faces: np.ndarray, what: str = "mesh",
               allow_empty: bool = False) -> CleanMesh:
    """Drop every face native code may choke on and every vertex no face uses.

    vertices: (v, 3) float, faces: (f, 3) int.  Faces are dropped when an index
    is out of range, a vertex is NaN/inf, two indices repeat, the area is null
    (relative to the mesh's extent, :data:`AREA_TOLERANCE`) or the same vertex
    set appeared before (either orientation; the first is kept).  Raises
    :class:`MeshError` naming ``what`` for arrays of the wrong shape, and for a
    mesh left without faces unless ``allow_empty``.
    """
    v = np.asarray(vertices, dtype=np.float64)
    f = np.asarray(faces)
    if v.ndim != 2 or v.shape[1] != 3:
        raise MeshError(f"{what}: vertices must have shape (n, 3), got {v.shape}")
    if f.size == 0:
        f = np.zeros((0, 3), dtype=np.int64)
    if f.ndim != 2 or f.shape[1] != 3:
        raise MeshError(f"{what}: faces must have shape (m, 3), got {f.shape}")
    if not np.issubdtype(f.dtype, np.integer):
        raise MeshError(f"{what}: face indices must be integers, got {f.dtype}")
    f = f.astype(np.int64, copy=False)
    removed: dict[str, int] = {}

    def keep(mask: np.ndarray, reason: str) -> None:
        nonlocal f
        dropped = int(len(mask) - mask.sum())
        if dropped:
            removed[reason] = removed.get(reason, 0) + dropped
            f = f[mask]

    keep(((f >= 0) & (f < len(v))).all(axis=1), "index out of range")
    finite = np.isfinite(v).all(axis=1)
    keep(finite[f].all(axis=1), "non-finite vertex")
    keep((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]), "repeated index")
    if len(f):
        corners = v[f]
        doubled_area = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1)
        used = v[np.unique(f)]
        extent = float(np.ptp(used, axis=0).max())
        keep(doubled_area > AREA_TOLERANCE * extent**2, "zero area")
    if len(f):
        _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
        mask = np.zeros(len(f), dtype=bool)
        mask[first] = True
        keep(mask, "duplicate")
    referenced = np.unique(f)
    if len(referenced) < len(v):
        removed["unreferenced vertices"] = int(len(v) - len(referenced))
    remap = np.full(len(v), -1, dtype=np.int64)
    remap[referenced] = np.arange(len(referenced))
    out_v = np.ascontiguousarray(v[referenced])
    out_f = np.ascontiguousarray(remap[f]).reshape(-1, 3)
    if len(out_f) == 0 and not allow_empty:
        raise MeshError(f"{what}: no usable faces left after cleaning ({_summary(removed) or 'none given'})")
    return CleanMesh(out_v, out_f, removed)


def clean_trimesh(mesh: trimesh.Trimesh, what: str = "mesh", allow_empty: bool = False) -> trimesh.Trimesh:
    """:func:`clean_mesh` of a trimesh, as a trimesh (the input itself when nothing was dropped)."""
    cleaned = clean_mesh(mesh.vertices, mesh.faces, what, allow_empty)
    if not cleaned.removed:
        return mesh
    return cleaned.trimesh()


def _summary(removed: dict[str, int]) -> str:
    return ", ".join(f"{n} {reason}" for reason, n in removed.items())
