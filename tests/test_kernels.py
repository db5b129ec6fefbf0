import math

import numpy as np
import pytest
import torch

from nkf.kernels import neural_spline_kernel


def naive_kernel(x: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    """Eq. 14-15 evaluated pair by pair, with explicit vectors (autograd-differentiable)."""
    rows = []
    for xi in x:
        row = []
        for zj in z:
            xt = torch.cat([xi, xi.new_ones(1)])
            zt = torch.cat([zj, zj.new_ones(1)])
            a, b = xt.norm(), zt.norm()
            theta = 2 * torch.atan2((b * xt - a * zt).norm(), (b * xt + a * zt).norm())
            row.append(a * b / math.pi * (torch.sin(theta) + 2 * (math.pi - theta) * torch.cos(theta)))
        rows.append(torch.stack(row))
    return torch.stack(rows)


@pytest.mark.parametrize("d", [3, 8])
def test_matches_naive_values(d):
    g = torch.Generator().manual_seed(0)
    x = torch.randn(17, d, generator=g, dtype=torch.float64) * 0.4
    z = torch.randn(13, d, generator=g, dtype=torch.float64) * 0.4
    torch.testing.assert_close(neural_spline_kernel(x, z), naive_kernel(x, z), rtol=1e-10, atol=1e-12)


def test_matches_naive_gradients():
    g = torch.Generator().manual_seed(1)
    x = (torch.randn(9, 5, generator=g, dtype=torch.float64) * 0.4).requires_grad_()
    z = (torch.randn(7, 5, generator=g, dtype=torch.float64) * 0.4).requires_grad_()
    w = torch.randn(9, 7, generator=g, dtype=torch.float64)
    gx, gz = torch.autograd.grad((neural_spline_kernel(x, z) * w).sum(), (x, z))
    nx, nz = torch.autograd.grad((naive_kernel(x, z) * w).sum(), (x, z))
    torch.testing.assert_close(gx, nx, rtol=1e-7, atol=1e-9)
    torch.testing.assert_close(gz, nz, rtol=1e-7, atol=1e-9)
    assert torch.autograd.gradcheck(neural_spline_kernel, (x[:4], z[:3]))


def test_gradient_finite_on_coincident_points():
    x = (torch.rand(20, 4, dtype=torch.float64) - 0.5).requires_grad_()
    k = neural_spline_kernel(x, x)
    (g,) = torch.autograd.grad(k.sum(), x)
    assert torch.isfinite(g).all()


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_gram_diagonal_is_exact(dtype):
    # rounding in ab - u must not leak onto the diagonal as sqrt(eps)-sized noise
    x = (torch.rand(500, 19, dtype=torch.float64) - 0.5).to(dtype)
    k = neural_spline_kernel(x, x)
    exact = 2 * (x.double().pow(2).sum(1) + 1)
    assert ((torch.diagonal(k).double() - exact).abs() / exact).max() < 10 * torch.finfo(dtype).eps


def test_gram_gradient_matches_finite_differences():
    x = torch.rand(6, 4, dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda a: neural_spline_kernel(a, a), (x,))


def test_diagonal_and_symmetry_and_positive_definite():
    rng = np.random.default_rng(2)
    x = torch.from_numpy(rng.uniform(-0.5, 0.5, size=(300, 3)))
    k = neural_spline_kernel(x, x)
    torch.testing.assert_close(k, k.T)
    # K(x, x) = 2 |x~|^2 (theta = 0)
    torch.testing.assert_close(torch.diagonal(k), 2 * (x.pow(2).sum(1) + 1))
    eig = torch.linalg.eigvalsh(k)
    assert eig.min() > 0
    torch.linalg.cholesky(k)  # must not raise


def test_float32_close_to_float64():
    rng = np.random.default_rng(3)
    x = torch.from_numpy(rng.uniform(-0.5, 0.5, size=(2000, 3)))
    z = torch.from_numpy(rng.uniform(-0.5, 0.5, size=(500, 3)))
    k64 = neural_spline_kernel(x, z)
    k32 = neural_spline_kernel(x.float(), z.float())
    assert (k32.double() - k64).abs().max() < 1e-4
