"""Kernel ridge regression: alpha = (G + lambda I)^-1 y by Cholesky."""

from __future__ import annotations

import torch


class SolveError(RuntimeError):
    """The regularised Gram matrix was not numerically positive definite."""


def ridge_solve(gram: torch.Tensor, targets: torch.Tensor, regularization: float) -> torch.Tensor:
    """Solve (G + lambda I) alpha = y for ``gram`` (m, m) SPD and ``targets`` (m,) or (m, k).

    lambda = ``regularization`` * mean(diag G), so the setting does not depend
    on the scale of the kernel.  Raises :class:`SolveError` if Cholesky fails.
    """
    lam = regularization * torch.diagonal(gram).mean()
    system = gram + lam * torch.eye(gram.shape[0], dtype=gram.dtype, device=gram.device)
    factor, info = torch.linalg.cholesky_ex(system)
    if int(info) != 0:
        raise SolveError(f"Cholesky failed at pivot {int(info)} of {gram.shape[0]} "
                         f"(regularization {regularization:g} too small for this input?)")
    rhs = targets[:, None] if targets.ndim == 1 else targets
    alpha = torch.cholesky_solve(rhs, factor)
    return alpha[:, 0] if targets.ndim == 1 else alpha


class _CholeskySolve(torch.autograd.Function):
    """alpha = A^-1 y with an implicit backward: g_y = A^-1 g, g_A = -g_y alpha^T.

    Backpropagating through ``cholesky`` + ``cholesky_solve`` costs several times
    the forward; the implicit form reuses the factor and costs two triangular solves.
    """

    @staticmethod
    def forward(ctx, system: torch.Tensor, targets: torch.Tensor) -> torch.Tensor:
        factor, info = torch.linalg.cholesky_ex(system)
        if int(info) != 0:
            raise SolveError(f"Cholesky failed at pivot {int(info)} of {system.shape[0]}")
        alpha = torch.cholesky_solve(targets[:, None], factor)[:, 0]
        ctx.save_for_backward(factor, alpha)
        return alpha

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        factor, alpha = ctx.saved_tensors
        grad_y = torch.cholesky_solve(grad[:, None], factor)[:, 0]
        grad_a = -grad_y[:, None] * alpha[None, :] if ctx.needs_input_grad[0] else None
        return grad_a, grad_y


def ridge_solve_differentiable(gram: torch.Tensor, targets: torch.Tensor, regularization: float) -> torch.Tensor:
    """Differentiable :func:`ridge_solve` for ``gram`` (m, m) and ``targets`` (m,) (implicit gradient)."""
    lam = regularization * torch.diagonal(gram).mean()
    system = gram + lam * torch.eye(gram.shape[0], dtype=gram.dtype, device=gram.device)
    return _CholeskySolve.apply(system, targets)
