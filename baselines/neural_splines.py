"""Neural Splines (Williams et al. 2021): kernel ridge regression with the fixed Neural Spline kernel.

Constraints: the input points X with target 0 and the points X +/- eps n along
the normals with targets +/- eps (outside +, inside -), 3S in all; the field
f(x) = sum_j alpha_j K(x, x_j) with (G + lambda I) alpha = y.  The same kernel
(nkf.kernels) and solve (nkf.solve) serve NKF, where phi adds learned features.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import torch

from nkf.constraints import offset_constraints
from nkf.extraction import ExtractionConfig, extract_mesh
from nkf.interface import InputError, Reconstruction, ReconstructionError, validate_cloud
from nkf.kernels import kernel_matvec, neural_spline_kernel
from nkf.solve import SolveError, ridge_solve


@dataclass(frozen=True)
class NeuralSplinesConfig:
    """Neural Splines settings.

    epsilon: offset of the +/- constraints along the normals (unit frame). 0.005 scored
             a little better than 0.01 and 0.02 on validation shapes.
    regularization: ridge lambda relative to the mean Gram diagonal; raise it for noisy input.
    dtype: precision of the Gram matrix and solve: 'float64' (default; the system is
           ill-conditioned at tiny lambda) or 'float32'.
    eval_dtype: precision of the kernel entries during evaluation. The sum over centres
           is always accumulated in float64: a float32 sum of ~3000 terms of size ~3
           errs by ~1e-3 in f, float32 entries with a float64 sum by ~5e-5, at 2.5x the speed.
    eval_chunk: query points per kernel block during evaluation (1024 keeps blocks in cache).
    max_points: largest input accepted: the dense solve over 3n centres needs about 144 n^2 bytes
           (n = 5000: 3.6 GB in float64); subsample larger clouds.
    """

    epsilon: float = 0.005
    regularization: float = 1e-8
    dtype: str = "float64"
    eval_dtype: str = "float32"
    eval_chunk: int = 1024
    max_points: int = 5000


_DTYPES = {"float64": torch.float64, "float32": torch.float32}


class KernelField:
    """f(x) = sum_j alpha_j K(x, c_j) for fixed centres ``c`` (m, 3) and coefficients ``alpha`` (m,).

    Kernel entries are computed in ``centres.dtype``; the sum is accumulated in float64.
    """

    def __init__(self, centres: torch.Tensor, alpha: torch.Tensor, chunk: int) -> None:
        self.centres, self.alpha, self.chunk = centres, alpha.to(torch.float64), chunk

    @torch.no_grad()
    def __call__(self, points: np.ndarray) -> np.ndarray:
        q = torch.as_tensor(np.asarray(points), dtype=self.centres.dtype)
        return kernel_matvec(q, self.centres, self.alpha, torch.float64, chunk=self.chunk).numpy()


class NeuralSplines:
    """The ``ns`` method."""

    name = "ns"

    def __init__(self, config: NeuralSplinesConfig = NeuralSplinesConfig()) -> None:
        self.config = config

    def fit(self, points: np.ndarray, normals: np.ndarray) -> KernelField:
        """Solve for the coefficients; returns the field."""
        points, normals = validate_cloud(points, normals)
        if len(points) > self.config.max_points:
            raise InputError(f"neural splines: {len(points)} points exceed max_points={self.config.max_points} "
                             "of the dense solve; subsample the cloud or raise max_points")
        dtype = _DTYPES[self.config.dtype]
        constraints = offset_constraints(torch.as_tensor(points, dtype=dtype), torch.as_tensor(normals, dtype=dtype),
                                         self.config.epsilon, include_surface=True)
        centres, targets = constraints.points, constraints.targets
        with torch.no_grad():
            gram = neural_spline_kernel(centres, centres)
            try:
                alpha = ridge_solve(gram, targets, self.config.regularization)
            except SolveError as exc:
                raise ReconstructionError(f"neural splines: {exc}") from None
        return KernelField(centres.to(_DTYPES[self.config.eval_dtype]), alpha, self.config.eval_chunk)

    def reconstruct(self, points: np.ndarray, normals: np.ndarray,
                    extraction: ExtractionConfig = ExtractionConfig()) -> Reconstruction:
        start = time.perf_counter()
        field = self.fit(points, normals)
        fitted = time.perf_counter()
        result = extract_mesh(field, extraction, hint_points=np.asarray(points))
        return Reconstruction(result.mesh, field,
                              {"fit": fitted - start, "evaluation": result.seconds_evaluation,
                               "marching_cubes": result.seconds_marching_cubes},
                              {"evaluations": result.evaluations, "centres": int(len(field.centres))})
