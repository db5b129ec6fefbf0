"""Neural Splines (Williams et al. 2021): kernel ridge regression with the fixed Neural Spline kernel.

Constraints: the input points X with target 0 and the points X +/- eps n along
the normals with targets +/- eps (outside +, inside -), 3S in all; the field
f(x) = sum_j alpha_j K(x, x_j) with (G + lambda I) alpha = y.  The same kernel
(nkf.kernels) and solve (nkf.solve) serve NKF, where phi adds learned features.

Large clouds are solved over Nyström centres by preconditioned conjugate
gradients (nkf.nystrom): the same 3S constraints and lambda, but the field is
restricted to centres x_k +/- eps n_k of a subset of the points, so memory grows
with S (not S^2) and evaluation costs M instead of 3S kernel entries per query.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass

import numpy as np
import torch

from nkf.constraints import offset_constraints
from nkf.extraction import ExtractionConfig, extract_mesh
from nkf.interface import InputError, Reconstruction, ReconstructionError, validate_cloud
from nkf.kernels import kernel_matvec, neural_spline_kernel
from nkf.nystrom import SELECTIONS, NystromConfig, NystromError, centre_points, group_centres, nystrom_ridge
from nkf.solve import SolveError, ridge_solve


@dataclass(frozen=True)
class NeuralSplinesConfig:
    """Neural Splines settings.

    epsilon: offset of the +/- constraints along the normals (unit frame). 0.005 scored
             a little better than 0.01 and 0.02 on validation shapes.
    regularization: ridge lambda relative to the mean Gram diagonal; raise it for noisy input.
             The Nyström solve uses the same lambda (see nkf.nystrom).
    dtype: precision of the dense Gram matrix and solve: 'float64' (default; the system is
           ill-conditioned at tiny lambda) or 'float32'.  The Nyström solve does its M x M algebra
           in float64 and its N x M products in ``eval_dtype`` with float64 sums.
    eval_dtype: precision of the kernel entries during evaluation and in the Nyström solve's
           N x M products (float32 ones are 2-3x faster and did not change meshes). The sum over centres
           is always accumulated in float64: a float32 sum of ~3000 terms of size ~3
           errs by ~1e-3 in f, float32 entries with a float64 sum by ~5e-5, at 2.5x the speed.
    eval_chunk: query points per kernel block during evaluation (1024 keeps blocks in cache).
    solver: 'dense' (Cholesky over all 3n constraints: about 216 n^2 bytes, n = 5000: 5.4 GB (7 GB
           peak RSS measured) in float64, and O(n^3) time), 'nystrom' (conjugate gradients over
           ``nystrom_centres`` centres: O(n + M^2) memory) or 'auto' (dense up to ``dense_max_points``
           points, Nyström above).  The dense solve interpolates every constraint; Nyström is the
           least-squares fit in the span of its centres, close to it but not equal: at 5000 points
           (6000 centres) its IoU against the ground truth was within 0.0025 of the dense one on an
           airplane, a chair and a table, its mesh at IoU 0.983-0.995 of the dense mesh
           (benchmarks/bench_large.py, docs/benchmarks.md).
    dense_max_points: largest cloud that 'auto' solves densely (5000: 0.5-2 min here).
    nystrom_centres: Nyström centres M, in pairs x +/- eps n of selected points (M / 2 points, at most
           ``nystrom_max_share`` of them).  Pairs did better per centre than triples (x, x +/- eps n)
           or a random subset of the constraints.  CG and evaluation cost grow as M, the preconditioner
           as M^3 and 24 M^2 bytes (10,000: 2.6 GB peak RSS).  On a 10,000-point room M = 10,000 gave
           IoU 0.535 in about 60 s to 256^3, 6000 gave 0.477 in 27 s, 14,000 gave 0.548 in 190 s.
    nystrom_selection: how the points behind the centres are chosen (nkf.nystrom.select_points):
           farthest-point sampling fitted the constraints best and converged fastest of 'farthest',
           'voxel' and 'random' at 5000 points (IoU within 0.007 of each other).
    nystrom_max_share: at most this share of the points carry centres (see NystromConfig).
    cg_iterations: cap on conjugate-gradient iterations (converged runs took 8 to 20).
    cg_tolerance: stop at this preconditioned residual relative to its start; below 1e-3 the
           mesh no longer changed in tests.
    """

    epsilon: float = 0.005
    regularization: float = 1e-8
    dtype: str = "float64"
    eval_dtype: str = "float32"
    eval_chunk: int = 1024
    solver: str = "auto"
    dense_max_points: int = 5000
    nystrom_centres: int = 10_000
    nystrom_selection: str = "farthest"
    nystrom_max_share: float = 0.6
    cg_iterations: int = 100
    cg_tolerance: float = 1e-4

    def __post_init__(self) -> None:
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {', '.join(SOLVERS)}, got {self.solver!r}")
        if self.nystrom_selection not in SELECTIONS:
            raise ValueError(f"nystrom_selection must be one of {', '.join(SELECTIONS)}, "
                             f"got {self.nystrom_selection!r}")
        self.nystrom()  # checks the Nyström settings

    def nystrom(self) -> NystromConfig:
        """The Nyström solver settings."""
        return NystromConfig(centres=self.nystrom_centres, selection=self.nystrom_selection,
                             max_share=self.nystrom_max_share, max_iterations=self.cg_iterations,
                             tolerance=self.cg_tolerance)


SOLVERS = ("auto", "dense", "nystrom")
_DTYPES = {"float64": torch.float64, "float32": torch.float32}


def _dense_bytes(n: int) -> int:
    """Peak bytes of the dense float64 solve of n points: Gram, regularised system and factor, (3n)^2 each."""
    return 3 * 8 * (3 * n) ** 2


def _physical_memory() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        return 1 << 62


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

    def solver_for(self, n: int) -> str:
        """'dense' or 'nystrom': the solve used for a cloud of ``n`` points."""
        if self.config.solver == "auto":
            return "dense" if n <= self.config.dense_max_points else "nystrom"
        return self.config.solver

    def fit(self, points: np.ndarray, normals: np.ndarray) -> KernelField:
        """Solve for the coefficients; returns the field."""
        points, normals = validate_cloud(points, normals)
        self.last_info = {"solver": self.solver_for(len(points))}
        if self.last_info["solver"] == "nystrom":
            return self._fit_nystrom(points, normals)
        needed = _dense_bytes(len(points))
        if needed > _physical_memory():
            raise InputError(f"neural splines: the dense solve of {len(points)} points needs about "
                             f"{needed / 1e9:.0f} GB, more than this machine's {_physical_memory() / 1e9:.0f} GB; "
                             "use solver='nystrom' or 'auto'")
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

    def _fit_nystrom(self, points: np.ndarray, normals: np.ndarray) -> KernelField:
        """The same constraints [X, X+, X-] (3n, float64) fitted over centres [X_S+, X_S-] of selected points S."""
        n = len(points)
        constraints = offset_constraints(torch.as_tensor(points), torch.as_tensor(normals),
                                         self.config.epsilon, include_surface=True)
        config = self.config.nystrom()
        selected = centre_points(points, config, 2)
        rows = torch.as_tensor(group_centres(selected, n, 3)[len(selected):])  # the X+ and X- blocks
        try:
            fit = nystrom_ridge(constraints.points, constraints.targets, constraints.points[rows],
                                self.config.regularization, config, entries=_DTYPES[self.config.eval_dtype])
        except NystromError as exc:
            raise ReconstructionError(f"neural splines: {exc}") from None
        if not torch.isfinite(fit.coefficients).all():
            raise ReconstructionError("neural splines: the Nyström solve diverged (non-finite coefficients)")
        self.last_info.update(cg_iterations=fit.iterations, cg_residual=fit.residual,
                              **{f"seconds_{k}": v for k, v in fit.seconds.items()})
        return KernelField(fit.centres.to(_DTYPES[self.config.eval_dtype]), fit.coefficients, self.config.eval_chunk)

    def reconstruct(self, points: np.ndarray, normals: np.ndarray,
                    extraction: ExtractionConfig = ExtractionConfig()) -> Reconstruction:
        start = time.perf_counter()
        field = self.fit(points, normals)
        fitted = time.perf_counter()
        result = extract_mesh(field, extraction, hint_points=np.asarray(points))
        return Reconstruction(result.mesh, field,
                              {"fit": fitted - start, "evaluation": result.seconds_evaluation,
                               "marching_cubes": result.seconds_marching_cubes},
                              {"evaluations": result.evaluations, "centres": int(len(field.centres)),
                               **self.last_info})
