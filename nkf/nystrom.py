"""Nyström kernel ridge regression by preconditioned conjugate gradients (the FALKON scheme).

The dense fit solves (G + lambda I) alpha = y over all N constraint points, which
needs the N x N Gram matrix (O(N^2) memory, O(N^3) time).  Restricting the field
to M << N centres c_1..c_M chosen among the constraint points,

    f(x) = sum_j beta_j K(x, c_j),

and minimising ||K_NM beta - y||^2 + lambda beta^T K_MM beta gives

    H beta = K_NM^T y,        H = K_NM^T K_NM + lambda K_MM.                 (1)

With M = N this is G (G + lambda I) beta = G y, i.e. exactly the dense solution,
so the same lambda (``regularization`` * mean(diag G_NN)) carries the dense
solve's regularisation over; mean(diag G_NN) is known in closed form, since
K(x, x) = 2 |x~|^2 for the Neural Spline kernel.

(1) is solved by conjugate gradients.  Each iteration applies H once: one pass of
``kernel_matvec(points, centres, .)`` and one of ``kernel_matvec(centres, points, .)``
(float32 entries, float64 sums; K_NM is never formed, so memory is O(N + M^2)),
plus K_MM p (M^2 entries).  The preconditioner is FALKON's: for centres spread
like the points, K_NM^T K_NM ~ (N / M) K_MM^2, so with K_MM = T^T T (Cholesky,
float64, a little jitter) and A^T A = (N / M) T T^T + lambda I,

    H ~ T^T A^T A T,     P = T^-1 A^-1,     P^T H P ~ I,

and CG runs on P^T H P gamma = P^T K_NM^T y, beta = P gamma.  The M x M work is
O(M^3) once (two Cholesky factorisations and T T^T) and O(M^2) per iteration;
memory is about 24 M^2 bytes at its peak (M = 10,000: 2.4 GB).

Choices, measured on 5000-point smoke shapes against the dense solve (see
benchmarks/bench_large.py): centres in pairs x +/- eps n of selected input points
fitted better per centre than triples (x too) or a random subset of the
constraints; farthest-point selection of those points fitted the constraints
best and converged fastest (voxel and random within 0.007 IoU of it); lambda
itself mattered little (1e-8 to 1e-5 relative gave the same IoU to 0.003) and is
kept equal to the dense one.  The preconditioned residual reaches 1e-4 in 10 to
30 steps, and meshes stopped changing below 1e-3.  Float32 products make the
operator SPD only to rounding, so CG keeps its best iterate and stops when
definiteness is lost or the residual diverges (seen at 60 % of 10,000 points
as centres in NKF's lifted space).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import torch

from nkf.kernels import kernel_matvec, neural_spline_kernel
from nkf.solve import SolveError, cholesky_with_jitter

SELECTIONS = ("voxel", "random", "farthest")
# extra diagonal on K_MM, relative to mean(diag K_MM), tried in turn when its Cholesky fails; it shapes
# only the preconditioner (H is applied with the exact kernel), so it changes the speed of CG, not its answer
JITTER = (1e-12, 1e-10, 1e-8, 1e-6, 1e-4)
DIVERGED = 100.0  # CG gives up when its residual exceeds this multiple of the best one so far


class NystromError(RuntimeError):
    """The Nyström preconditioner could not be factorised (non-finite or degenerate centres)."""


@dataclass(frozen=True)
class NystromConfig:
    """How to solve a kernel ridge regression over Nyström centres.

    centres: M, the number of centres, counted whole: callers make them in groups per selected
             input point (Neural Splines and NKF: two, x +/- eps n; see :meth:`points_for`).
    selection: how the input points behind the centres are picked: 'voxel' (one point per cell
             of a grid sized to give about M cells: even spacing over the surface), 'random'
             (uniform without replacement) or 'farthest' (farthest-point sampling, O(n M)).
    max_share: at most this share of the input points carry centres.  With (nearly) every point
             selected, near-coincident points make K_MM so ill-conditioned that CG with float32
             products stalled (5000 points, 10,000 centres: residual 6e-3 after 60 steps); at 60 %
             it converged in 10 to 30 steps.
    max_iterations: cap on conjugate-gradient iterations.
    tolerance: stop when the preconditioned residual falls below this fraction of its start.
    seed: seed of the random choices (random selection; ties in the voxel selection).
    """

    centres: int = 6000
    selection: str = "farthest"
    max_share: float = 0.6
    max_iterations: int = 100
    tolerance: float = 1e-4
    seed: int = 0

    def __post_init__(self) -> None:
        if self.centres < 1:
            raise ValueError(f"centres must be positive, got {self.centres}")
        if self.selection not in SELECTIONS:
            raise ValueError(f"selection must be one of {', '.join(SELECTIONS)}, got {self.selection!r}")
        if self.max_iterations < 1 or not self.tolerance > 0:
            raise ValueError("max_iterations must be positive and tolerance > 0")
        if not 0 < self.max_share <= 1:
            raise ValueError(f"max_share must be in (0, 1], got {self.max_share}")

    def points_for(self, n: int, per_point: int) -> int:
        """How many of ``n`` input points carry centres when each gives ``per_point`` of them."""
        return max(1, min(self.centres // per_point, int(self.max_share * n)))


@dataclass(frozen=True)
class NystromFit:
    """centres: (M, d) in the dtype of the points given; coefficients: (M,) float64 beta;
    iterations: CG iterations run; residual: final preconditioned residual relative to its start;
    seconds: wall-clock split ('preconditioner', 'cg')."""

    centres: torch.Tensor
    coefficients: torch.Tensor
    iterations: int
    residual: float
    seconds: dict[str, float]


def select_points(points: np.ndarray, count: int, selection: str = "farthest", seed: int = 0) -> np.ndarray:
    """Indices (k,) into ``points`` : (n, 3) of about ``count`` points spread over the cloud, sorted.

    All n when ``count`` >= n.  'voxel' returns at most ``count`` (usually within a few per cent of it).
    """
    n = len(points)
    if count >= n:
        return np.arange(n)
    rng = np.random.default_rng(seed)
    if selection == "random":
        return np.sort(rng.choice(n, size=count, replace=False))
    if selection == "farthest":
        return np.sort(_farthest(points, count, rng))
    return _voxel(points, count, rng)


def _farthest(points: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Greedy farthest-point sampling from a random first point: ``count`` passes over the n points."""
    p = np.asarray(points, dtype=np.float64)
    chosen = np.empty(count, dtype=np.int64)
    chosen[0] = rng.integers(len(p))
    dist = np.sum((p - p[chosen[0]]) ** 2, axis=1)
    for k in range(1, count):
        chosen[k] = int(np.argmax(dist))
        np.minimum(dist, np.sum((p - p[chosen[k]]) ** 2, axis=1), out=dist)
    return chosen


def _voxel_cells(points: np.ndarray, size: float) -> np.ndarray:
    """(n,) cell id of each point on a grid of spacing ``size``."""
    cell = np.floor((points - points.min(axis=0)) / size).astype(np.int64)
    dims = cell.max(axis=0) + 1
    return (cell[:, 0] * dims[1] + cell[:, 1]) * dims[2] + cell[:, 2]


def _voxel(points: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """One point per occupied cell, the cell size bisected (in log scale) to give at most ``count`` cells."""
    p = np.asarray(points, dtype=np.float64)
    extent = float(np.ptp(p, axis=0).max()) or 1.0
    lo, hi = extent * 1e-6, extent  # hi: one cell; lo: (practically) one point per cell
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        if len(np.unique(_voxel_cells(p, mid))) > count:
            lo = mid
        else:
            hi = mid
        if hi / lo < 1.002:
            break
    cells = _voxel_cells(p, hi)
    order = rng.permutation(len(p))  # a random representative of each cell
    _, first = np.unique(cells[order], return_index=True)
    return np.sort(order[first])


def centre_points(points: np.ndarray, config: NystromConfig, per_point: int) -> np.ndarray:
    """Indices (k,) of the input ``points`` (n, 3) behind the centres, ``per_point`` centres each."""
    return select_points(points, config.points_for(len(points), per_point), config.selection, config.seed)


def group_centres(selected: np.ndarray, n: int, groups: int) -> np.ndarray:
    """Rows of a constraint set made of ``groups`` blocks of n (e.g. [X, X+, X-]) behind points ``selected``.

    (k,) indices into the n input points -> (groups * k,) indices into the groups * n constraints.
    """
    return np.concatenate([selected + g * n for g in range(groups)])


def _factor(matrix: torch.Tensor, what: str) -> torch.Tensor:
    """Lower Cholesky factor of symmetric ``matrix`` (m, m) float64, retried with each JITTER in turn."""
    try:
        return cholesky_with_jitter(matrix, JITTER[1:], what)
    except SolveError as exc:
        raise NystromError(str(exc)) from None


def _gram_of_lower(lower: torch.Tensor, block: int = 1024) -> torch.Tensor:
    """L^T L for lower-triangular ``lower`` (m, m), by row blocks: the zeros right of each block are
    skipped, about m^3 / 3 multiply-adds instead of m^3 (measured 2.3x faster than one product at m = 6000)."""
    m = len(lower)
    out = torch.zeros(m, m, dtype=lower.dtype)
    for r0 in range(0, m, block):
        r1 = min(r0 + block, m)
        rows = lower[r0:r1, :r1]
        out[:r1, :r1].addmm_(rows.T, rows)
    return out


class _Preconditioner:
    """P = T^-1 A^-1 (see the module docstring) from ``centres`` (M, d); float64 throughout.

    Memory: two M x M float64 matrices (T and A), 16 M^2 bytes, plus one more while A is made.
    """

    def __init__(self, centres: torch.Tensor, n_points: float, lam: float) -> None:
        m = len(centres)
        with torch.no_grad():
            kmm = neural_spline_kernel(centres.double(), centres.double())
            kmm.diagonal().add_(JITTER[0] * float(torch.diagonal(kmm).mean()))
            self.lower = _factor(kmm, "K_MM")          # K_MM = L L^T, T = L^T
            del kmm
            inner = _gram_of_lower(self.lower)           # T T^T = L^T L
            inner.mul_(n_points / m).diagonal().add_(lam)
            self.inner = _factor(inner, "(N/M) T T^T + lambda I")   # La La^T, A = La^T
            del inner

    def apply(self, v: torch.Tensor) -> torch.Tensor:
        """P v = L^-T La^-T v for v (M,)."""
        u = torch.linalg.solve_triangular(self.inner.T, v[:, None], upper=True)
        return torch.linalg.solve_triangular(self.lower.T, u, upper=True)[:, 0]

    def apply_t(self, v: torch.Tensor) -> torch.Tensor:
        """P^T v = La^-1 L^-1 v for v (M,)."""
        u = torch.linalg.solve_triangular(self.lower, v[:, None], upper=False)
        return torch.linalg.solve_triangular(self.inner, u, upper=False)[:, 0]


def _conjugate_gradients(apply, b: torch.Tensor, config: NystromConfig) -> tuple[torch.Tensor, int, float]:
    """x with apply(x) ~ b for the SPD operator ``apply`` on (M,) float64 vectors, from x = 0.

    Returns (x, iterations, residual relative to |b|).  The float32 products make the operator
    symmetric and definite only to rounding; where that fails (p^T A p <= 0, or the residual grows
    to DIVERGED times its best) CG stops and the iterate with the smallest residual is returned.
    """
    x = torch.zeros_like(b)
    r = b.clone()
    p = r.clone()
    rr = float(r @ r)
    norm = math.sqrt(rr) or 1.0
    best, best_rr = x.clone(), rr
    iterations = 0
    while iterations < config.max_iterations and math.sqrt(rr) > config.tolerance * norm:
        q = apply(p)
        curvature = float(p @ q)
        if not curvature > 0:
            break
        step = rr / curvature
        x.add_(p, alpha=step)
        r.sub_(q, alpha=step)
        rr_new = float(r @ r)
        iterations += 1
        if rr_new < best_rr:
            best.copy_(x)
            best_rr = rr_new
        elif rr_new > (DIVERGED**2) * best_rr:
            break
        p.mul_(rr_new / rr).add_(r)
        rr = rr_new
    return best, iterations, math.sqrt(best_rr) / norm


def nystrom_ridge(points: torch.Tensor, targets: torch.Tensor, centres: torch.Tensor, regularization: float,
                  config: NystromConfig = NystromConfig(), weights: torch.Tensor | None = None,
                  entries: torch.dtype = torch.float32) -> NystromFit:
    """Solve (1) for constraint ``points`` (N, d), ``targets`` (N,) and ``centres`` (M, d).

    lambda = ``regularization`` * mean(diag G_NN), as in :func:`nkf.solve.ridge_solve`.  With
    ``weights`` w (N,) > 0 the data term is ||W (K_NM beta - y)||^2 and lambda = ``regularization``
    * mean(w_i^2 G_ii): with M = N that is the weighted dense fit (W G W + lambda I) alpha = W y,
    beta = W alpha.  Kernel entries of the N x M products are computed in ``entries`` (float32:
    2-3x faster than float64), their sums and all M x M algebra in float64.  Not differentiable.
    """
    start = time.perf_counter()
    with torch.no_grad():
        x = points.detach().to(entries).contiguous()
        c = centres.detach().to(entries).contiguous()
        y = targets.detach().double()
        w2 = None if weights is None else weights.detach().double().square()
        diagonal = 2.0 * (points.detach().double().square().sum(dim=1) + 1.0)  # K(x, x) = 2 |x~|^2
        lam = regularization * float(diagonal.mean() if w2 is None else (w2 * diagonal).mean())
        pre = _Preconditioner(centres.detach(), len(points) if w2 is None else float(w2.sum()), lam)
        built = time.perf_counter()

        def h(v: torch.Tensor) -> torch.Tensor:
            knm_v = kernel_matvec(x, c, v, torch.float64)
            if w2 is not None:
                knm_v.mul_(w2)
            return kernel_matvec(c, x, knm_v, torch.float64).add_(kernel_matvec(c, c, v, torch.float64), alpha=lam)

        b = pre.apply_t(kernel_matvec(c, x, y if w2 is None else w2 * y, torch.float64))
        gamma, iterations, residual = _conjugate_gradients(lambda v: pre.apply_t(h(pre.apply(v))), b, config)
        beta = pre.apply(gamma)
    end = time.perf_counter()
    return NystromFit(centres.detach(), beta, iterations, residual,
                      {"preconditioner": built - start, "cg": end - built})
