"""Inside tests and occupancy bit packing.

The inside test is libigl's generalised winding number: exact on closed meshes
and graceful on open ones (a hole lowers the winding number locally instead of
flipping whole rays, as ray parity does).

Speed: the exact sum costs O(points x faces) and wins on small meshes; the
Barnes-Hut approximation (``fast_winding_number``) is slow on the few, large
triangles that CSG produces, because its far-field test fails near them, so
large triangles are first split to at most ``MAX_EDGE`` of the mesh's extent.
"""

from __future__ import annotations

import igl
import numpy as np
import trimesh

from data_gen.meshclean import clean_mesh

_CHUNK = 200_000
EXACT_MAX_FACES = 1000
MAX_EDGE = 0.05


def winding_number(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Generalised winding number of ``points`` : (n, 3) w.r.t. the mesh.

    vertices: (v, 3) float, faces: (f, 3) int; the mesh is cleaned first
    (:func:`data_gen.meshclean.clean_mesh`: faces with bad indices, NaN
    vertices, null area or a duplicate are dropped).  Returns (n,) float64; about 1
    inside a closed, outward-oriented mesh and 0 outside.
    """
    q = np.ascontiguousarray(points, dtype=np.float64)
    if q.ndim != 2 or q.shape[1] != 3 or not np.isfinite(q).all():
        raise ValueError(f"query points must be finite with shape (n, 3), got {q.shape}")
    # libigl reads indices unchecked: only clean faces reach it (zero-area ones add nothing anyway)
    clean = clean_mesh(vertices, faces, "winding-number mesh", allow_empty=True)
    v, f = clean.vertices, clean.faces
    if len(q) == 0:
        return np.zeros(0)
    if len(f) == 0:
        return np.zeros(len(q))
    if len(f) <= EXACT_MAX_FACES:
        evaluate = igl.winding_number
    else:
        extent = float(np.ptp(v, axis=0).max())
        v, f = trimesh.remesh.subdivide_to_size(v, f, max_edge=MAX_EDGE * extent)
        v = np.ascontiguousarray(v, dtype=np.float64)
        f = np.ascontiguousarray(f, dtype=np.int64)
        evaluate = igl.fast_winding_number
    return np.concatenate([evaluate(v, f, q[i : i + _CHUNK]) for i in range(0, len(q), _CHUNK)])


def inside(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Boolean (n,) occupancy of ``points`` : (n, 3): |winding number| > 0.5.

    The absolute value makes the answer independent of the mesh's orientation.
    """
    return np.abs(winding_number(vertices, faces, points)) > 0.5


def iou(pred: np.ndarray, gt: np.ndarray) -> float:
    """Intersection over union of two boolean occupancy vectors (n,); 0 when both are empty."""
    union = np.logical_or(pred, gt).sum()
    return float(np.logical_and(pred, gt).sum() / union) if union else 0.0


def pack(occupancy: np.ndarray) -> np.ndarray:
    """(n,) bool -> (ceil(n/8),) uint8, as ConvONet stores occupancies."""
    return np.packbits(np.asarray(occupancy, dtype=bool))


def unpack(bits: np.ndarray, n: int) -> np.ndarray:
    """Inverse of :func:`pack`: (ceil(n/8),) uint8 -> (n,) bool."""
    return np.unpackbits(bits)[:n].astype(bool)
