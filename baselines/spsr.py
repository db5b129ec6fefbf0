"""Screened Poisson surface reconstruction (Kazhdan & Hoppe 2013) through pymeshlab."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import trimesh

from data_gen.meshclean import clean_mesh
from data_gen.meshlab import MeshlabError, PoissonSettings, screened_poisson
from data_gen.native import NativeCrash
from nkf.extraction import ExtractionConfig
from nkf.interface import Reconstruction, ReconstructionError, validate_cloud


@dataclass(frozen=True)
class SPSRConfig:
    """pymeshlab's ``generate_surface_reconstruction_screened_poisson`` settings.

    depth: octree depth (8 -> up to 256^3 cells; 10 barely differs on 10k points).
    samples_per_node: minimum points per octree node (caps the depth on sparse input).
    point_weight: screening weight of the interpolation constraint (4 is the default).
    scale: ratio of the reconstruction cube to the input's bounding cube.
    threads: solver threads.  1 by default: with 2, identical calls gave three different
        meshes in three runs (the parallel solver's sums depend on thread timing), and a row must
        be a pure function of its key; one thread costs about 0.1 s more per 1k-point cloud.
    """

    depth: int = 8
    samples_per_node: float = 1.5
    point_weight: float = 4.0
    scale: float = 1.1
    threads: int = 1


class ScreenedPoisson:
    """The ``spsr`` method (mesh only: it exposes no field)."""

    name = "spsr"

    def __init__(self, config: SPSRConfig = SPSRConfig()) -> None:
        self.config = config

    def reconstruct(self, points: np.ndarray, normals: np.ndarray,
                    extraction: ExtractionConfig = ExtractionConfig()) -> Reconstruction:
        # validate first: zero or NaN normals must never reach pymeshlab
        points, normals = validate_cloud(points, normals)
        start = time.perf_counter()
        settings = PoissonSettings(depth=self.config.depth, samples_per_node=self.config.samples_per_node,
                                   point_weight=self.config.point_weight, scale=self.config.scale,
                                   threads=self.config.threads)
        try:
            vertices, faces = screened_poisson(points, normals, settings)
        except (MeshlabError, NativeCrash) as exc:
            raise ReconstructionError(f"screened poisson: {exc}") from None
        # pymeshlab keeps the input's coordinates, so the mesh is already in the unit frame
        clean = clean_mesh(vertices, faces, "screened Poisson output", allow_empty=True)
        mesh = trimesh.Trimesh(vertices=clean.vertices, faces=clean.faces, process=True)
        return Reconstruction(mesh, None, {"fit": time.perf_counter() - start},
                              {"faces": int(len(mesh.faces))})
