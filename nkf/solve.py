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
