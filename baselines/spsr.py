"""Screened Poisson surface reconstruction (Kazhdan & Hoppe 2013) through pymeshlab."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import trimesh

from nkf.extraction import ExtractionConfig
from nkf.interface import Reconstruction, ReconstructionError, validate_cloud


@dataclass(frozen=True)
class SPSRConfig:
    """pymeshlab's ``generate_surface_reconstruction_screened_poisson`` settings.

    depth: octree depth (8 -> up to 256^3 cells; 10 barely differs on 10k points).
    samples_per_node: minimum points per octree node (caps the depth on sparse input).
    point_weight: screening weight of the interpolation constraint (4 is the default).
    scale: ratio of the reconstruction cube to the input's bounding cube.
    threads: solver threads.
    """

    depth: int = 8
    samples_per_node: float = 1.5
    point_weight: float = 4.0
    scale: float = 1.1
    threads: int = 2


class ScreenedPoisson:
    """The ``spsr`` method (mesh only: it exposes no field)."""

    name = "spsr"

    def __init__(self, config: SPSRConfig = SPSRConfig()) -> None:
        self.config = config

    def reconstruct(self, points: np.ndarray, normals: np.ndarray,
                    extraction: ExtractionConfig = ExtractionConfig()) -> Reconstruction:
        import pymeshlab

        # validate first: zero or NaN normals must never reach pymeshlab
        points, normals = validate_cloud(points, normals)
        start = time.perf_counter()
        meshset = pymeshlab.MeshSet()
        meshset.add_mesh(pymeshlab.Mesh(vertex_matrix=points, v_normals_matrix=normals))
        try:
            meshset.generate_surface_reconstruction_screened_poisson(
                depth=self.config.depth, fulldepth=5, cgdepth=0, scale=self.config.scale,
                samplespernode=self.config.samples_per_node, pointweight=self.config.point_weight,
                iters=8, confidence=False, preclean=False, threads=self.config.threads)
        except pymeshlab.PyMeshLabException as exc:
            raise ReconstructionError(f"screened poisson: {exc}") from None
        out = meshset.current_mesh()
        # pymeshlab keeps the input's coordinates, so the mesh is already in the unit frame
        mesh = trimesh.Trimesh(vertices=out.vertex_matrix(), faces=out.face_matrix(), process=True)
        return Reconstruction(mesh, None, {"fit": time.perf_counter() - start},
                              {"faces": int(len(mesh.faces))})
