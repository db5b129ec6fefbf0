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

_CHUNK = 200_000
EXACT_MAX_FACES = 1000
MAX_EDGE = 0.05


def winding_number(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Generalised winding number of ``points`` : (n, 3) w.r.t. the mesh.

    vertices: (v, 3) float, faces: (f, 3) int.  Returns (n,) float64; about 1
    inside a closed, outward-oriented mesh and 0 outside.
    """
    v = np.ascontiguousarray(vertices, dtype=np.float64)
    f = np.ascontiguousarray(faces, dtype=np.int64)
    q = np.ascontiguousarray(points, dtype=np.float64)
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


def pack(occupancy: np.ndarray) -> np.ndarray:
    """(n,) bool -> (ceil(n/8),) uint8, as ConvONet stores occupancies."""
    return np.packbits(np.asarray(occupancy, dtype=bool))


def unpack(bits: np.ndarray, n: int) -> np.ndarray:
    """Inverse of :func:`pack`: (ceil(n/8),) uint8 -> (n,) bool."""
    return np.unpackbits(bits)[:n].astype(bool)
