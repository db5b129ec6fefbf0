"""Kernel ridge regression: alpha = (G + lambda I)^-1 y by Cholesky."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch


class SolveError(RuntimeError):
    """The regularised Gram matrix was not numerically positive definite."""


# extra diagonal, relative to mean(diag G), tried in turn (in float64) when Cholesky fails: a float32
# factorisation of an ill-conditioned Gram (near-duplicate points) can break down below lambda
JITTER = (0.0, 1e-6, 1e-5, 1e-4, 1e-3)


@contextmanager
def one_thread() -> Iterator[None]:
    """Run the enclosed torch calls on one thread.

    For triangular solves with a few right-hand sides (O(m^2) work, memory-bound), MKL's
    threaded path was 50x slower than one thread here: 2000^2 float32 ``cholesky_solve``
    took 270 ms with 2 threads and 5 ms with 1 on a 2-core machine under load.
    """
    threads = torch.get_num_threads()
    if threads == 1:
        yield
        return
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def cholesky_solve(rhs: torch.Tensor, factor: torch.Tensor) -> torch.Tensor:
    """(L L^T)^-1 rhs for the lower Cholesky ``factor`` L (m, m) and a few right-hand sides ``rhs`` (m, k).

    Two ``solve_triangular`` calls on one thread (see one_thread): 1.3 ms at m = 2000 in float32,
    against 6 ms for ``torch.cholesky_solve`` (same result to rounding).
    """
    with one_thread():
        half = torch.linalg.solve_triangular(factor, rhs, upper=False)
        return torch.linalg.solve_triangular(factor.mH, half, upper=True)


def _ridged(gram: torch.Tensor, lam: torch.Tensor) -> torch.Tensor:
    """G + lam I as one new (m, m) matrix (differentiable); ``gram + lam * eye`` made three, and a fresh
    3000^2 float64 buffer costs ~0.2 s of page faults here."""
    system = gram.clone()
    system.diagonal().add_(lam)
    return system


def cholesky_with_jitter(system: torch.Tensor, jitters: tuple[float, ...] = JITTER,
                         what: str = "the Gram matrix") -> torch.Tensor:
    """The lower Cholesky factor of ``system`` (m, m), or of it in float64 with the first of ``jitters``
    (relative to mean(diag)) added to the diagonal that works; raises :class:`SolveError` if none does.

    The factor's dtype is float64 when the fallback was needed; callers solve in the factor's dtype.
    """
    factor, info = torch.linalg.cholesky_ex(system)
    if int(info) == 0:
        return factor
    wide = system.double()
    scale = torch.diagonal(wide).mean().abs()
    for jitter in jitters:
        factor, info = torch.linalg.cholesky_ex(_ridged(wide, jitter * scale) if jitter else wide)
        if int(info) == 0:
            return factor
    raise SolveError(f"Cholesky failed at pivot {int(info)} of {system.shape[0]}, even in float64 with "
                     f"{jitters[-1]:g} x mean(diag) added (is {what} finite and positive semi-definite?)")


def ridge_solve(gram: torch.Tensor, targets: torch.Tensor, regularization: float) -> torch.Tensor:
    """Solve (G + lambda I) alpha = y for ``gram`` (m, m) SPD and ``targets`` (m,) or (m, k).

    lambda = ``regularization`` * mean(diag G), so the setting does not depend
    on the scale of the kernel.  If Cholesky fails it is retried in float64, then with a little more
    ridge (see JITTER); raises :class:`SolveError` if it still fails.
    """
    lam = regularization * torch.diagonal(gram).mean()
    system = _ridged(gram, lam)
    factor = cholesky_with_jitter(system)
    rhs = targets[:, None] if targets.ndim == 1 else targets
    alpha = cholesky_solve(rhs.to(factor.dtype), factor).to(targets.dtype)
    return alpha[:, 0] if targets.ndim == 1 else alpha


class _CholeskySolve(torch.autograd.Function):
    """alpha = A^-1 y with an implicit backward: g_y = A^-1 g, g_A = -g_y alpha^T.

    Backpropagating through ``cholesky`` + ``cholesky_solve`` costs several times
    the forward; the implicit form reuses the factor and costs two triangular solves.
    """

    @staticmethod
    def forward(ctx, system: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
        factor = cholesky_with_jitter(system)
        alpha = cholesky_solve(targets[:, None].to(factor.dtype), factor)[:, 0]
        ctx.save_for_backward(factor, alpha)
        return alpha.to(targets.dtype)

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        factor, alpha = ctx.saved_tensors
        grad_y = cholesky_solve(grad[:, None].to(factor.dtype), factor)[:, 0]
        grad_a = -grad_y[:, None] * alpha[None, :] if ctx.needs_input_grad[0] else None
        return (None if grad_a is None else grad_a.to(grad.dtype)), grad_y.to(grad.dtype)


def ridge_solve_differentiable(gram: torch.Tensor, targets: torch.Tensor, regularization: float) -> torch.Tensor:
    """Differentiable :func:`ridge_solve` for ``gram`` (m, m) and ``targets`` (m,) (implicit gradient)."""
    lam = regularization * torch.diagonal(gram).mean()
    return _CholeskySolve.apply(_ridged(gram, lam), targets)
