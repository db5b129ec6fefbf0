"""Every pymeshlab call of the project, each run in an isolated child process.

pymeshlab has ended the process on input it did not like (a segmentation fault
in the quadric decimation on zero-area faces), so its calls live here and go
through :func:`data_gen.native.isolated`: a crash raises
:class:`data_gen.native.NativeCrash` instead.  The ``_..._job`` functions are
the parts that run in the child; this module is preloaded by the isolation
server, so they cost no import there.  Callers clean meshes
(:func:`data_gen.meshclean.clean_mesh`) and validate clouds before calling.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from data_gen.native import isolated


class MeshlabError(RuntimeError):
    """pymeshlab refused the input (it raised instead of crashing); the message is its reason."""


@dataclass(frozen=True)
class PoissonSettings:
    """Settings of ``generate_surface_reconstruction_screened_poisson``.

    depth: octree depth; fulldepth: depth below which the octree is complete;
    samples_per_node: minimum points per node; point_weight: screening weight;
    scale: reconstruction cube / input bounding cube; iters: Gauss-Seidel
    iterations; threads: solver threads (1: more than one makes the result
    depend on thread timing).
    """

    depth: int = 8
    fulldepth: int = 5
    samples_per_node: float = 1.5
    point_weight: float = 4.0
    scale: float = 1.1
    iters: int = 8
    threads: int = 1


def _poisson_job(points: np.ndarray, normals: np.ndarray, settings: dict) -> tuple[np.ndarray, np.ndarray]:
    import pymeshlab

    meshset = pymeshlab.MeshSet()
    meshset.add_mesh(pymeshlab.Mesh(vertex_matrix=points, v_normals_matrix=normals))
    try:
        meshset.generate_surface_reconstruction_screened_poisson(
            depth=settings["depth"], fulldepth=settings["fulldepth"], cgdepth=0, scale=settings["scale"],
            samplespernode=settings["samples_per_node"], pointweight=settings["point_weight"],
            iters=settings["iters"], confidence=False, preclean=False, threads=settings["threads"])
    except pymeshlab.PyMeshLabException as exc:
        raise MeshlabError(str(exc)) from None
    out = meshset.current_mesh()
    return out.vertex_matrix(), out.face_matrix()


def screened_poisson(points: np.ndarray, normals: np.ndarray,
                     settings: PoissonSettings = PoissonSettings()) -> tuple[np.ndarray, np.ndarray]:
    """Screened Poisson surface of an oriented cloud.

    points, normals: (n, 3) float64, finite, unit normals.  Returns (vertices
    (v, 3) float64, faces (f, 3) int32) in the input's coordinates.  Raises
    :class:`MeshlabError` or :class:`data_gen.native.NativeCrash`.
    """
    return isolated(_poisson_job, np.ascontiguousarray(points, dtype=np.float64),
                    np.ascontiguousarray(normals, dtype=np.float64), asdict(settings),
                    what="pymeshlab screened Poisson")


def _decimation_job(vertices: np.ndarray, faces: np.ndarray, max_faces: int) -> tuple[np.ndarray, np.ndarray]:
    import pymeshlab

    target = max_faces
    for _ in range(4):
        meshset = pymeshlab.MeshSet()
        meshset.add_mesh(pymeshlab.Mesh(vertex_matrix=vertices, face_matrix=faces))
        try:
            meshset.meshing_decimation_quadric_edge_collapse(
                targetfacenum=target, preservenormal=True, autoclean=True)
        except pymeshlab.PyMeshLabException as exc:
            raise MeshlabError(str(exc)) from None
        result = meshset.current_mesh()
        out_vertices, out_faces = result.vertex_matrix(), result.face_matrix()
        if len(out_faces) <= max_faces:
            return out_vertices, out_faces
        # the collapse can stop a little above the target; aim lower and retry
        target = max(1, int(target * max_faces / len(out_faces)) - 1)
    raise MeshlabError(f"could not decimate {len(faces)} faces to at most {max_faces}")


def quadric_decimation(vertices: np.ndarray, faces: np.ndarray, max_faces: int) -> tuple[np.ndarray, np.ndarray]:
    """Quadric edge collapse to at most ``max_faces`` faces.

    vertices: (v, 3) float, faces: (f, 3) int, cleaned (no zero-area or
    duplicate faces: those crash it).  Returns (vertices (v', 3) float64, faces
    (f', 3) int32), the same for the same input.
    """
    return isolated(_decimation_job, np.ascontiguousarray(vertices, dtype=np.float64),
                    np.ascontiguousarray(faces, dtype=np.int32), int(max_faces),
                    what="pymeshlab quadric decimation")


def _normals_job(points: np.ndarray, neighbours: int, smoothing: int) -> np.ndarray:
    import pymeshlab

    meshset = pymeshlab.MeshSet()
    meshset.add_mesh(pymeshlab.Mesh(vertex_matrix=points))
    try:
        meshset.compute_normal_for_point_clouds(k=neighbours, smoothiter=smoothing, flipflag=False)
    except pymeshlab.PyMeshLabException as exc:
        raise MeshlabError(str(exc)) from None
    return meshset.current_mesh().vertex_normal_matrix()


def point_cloud_normals(points: np.ndarray, neighbours: int = 10, smoothing: int = 0) -> np.ndarray:
    """Normals (n, 3) of an unoriented cloud ``points`` (n, 3): MeshLab's plane fit over ``neighbours``
    nearest points, then ``smoothing`` passes of neighbour averaging; their signs are propagated over
    the neighbour graph, so each connected patch is consistent but its side (in or out) is not known.
    Raises :class:`MeshlabError` or :class:`data_gen.native.NativeCrash`."""
    return isolated(_normals_job, np.ascontiguousarray(points, dtype=np.float64), int(neighbours), int(smoothing),
                    what="pymeshlab point cloud normals")
