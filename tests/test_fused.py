"""The fused C++ kernel against the pair-by-pair reference and the torch path."""

import math
import shutil
import subprocess
import sys

import pytest
import torch

from nkf import fused, kernels
from nkf.kernels import kernel_matvec, neural_spline_kernel
from tests.test_kernels import naive_kernel

pytestmark = pytest.mark.skipif(fused.library() is None, reason="fused kernel not built (no C++ compiler)")


def cloud(n, d, seed, dtype=torch.float64, scale=0.4):
    return torch.randn(n, d, generator=torch.Generator().manual_seed(seed), dtype=dtype) * scale


@pytest.fixture
def torch_path(monkeypatch):
    """Run the kernels through the plain torch code (``.undo()`` returns to the fused one)."""
    monkeypatch.setattr(fused, "library", lambda: None)
    return monkeypatch


@pytest.mark.skipif(shutil.which("g++") is None, reason="no g++")
def test_a_machine_with_a_compiler_gets_the_fused_kernel():
    out = subprocess.run([sys.executable, "-c", "from nkf import fused; print(fused.library() is not None)"],
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True" and "unavailable" not in out.stderr


def test_loading_the_library_leaves_subnormals_alone():
    # a library linked with -ffast-math switches the process to flush-to-zero when loaded
    code = "from nkf import fused; import numpy as np; fused.library(); print(np.float64(5e-324) > 0)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True"


@pytest.mark.parametrize("d", [3, 19, 70])  # 70: rows wider than the C++ row buffer
def test_float32_and_float64_entries_match_the_reference(d):
    x, z = cloud(21, d, 0), cloud(300, d, 1)  # 21 rows: a short row block; 300: a partial column tile
    ref = naive_kernel(x[:, :3], z[:, :3]) if d == 3 else neural_spline_kernel_reference(x, z)
    torch.testing.assert_close(neural_spline_kernel(x, z), ref, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(neural_spline_kernel(x.float(), z.float()).double(), ref, rtol=2e-6, atol=2e-6)


def neural_spline_kernel_reference(x, z):
    """Eq. 14 in float64 from arccos, vectorised (the pair loop is slow at these sizes)."""
    hx, hz = kernels.homogeneous(x), kernels.homogeneous(z)
    a, b = hx.norm(dim=1), hz.norm(dim=1)
    c = ((hx @ hz.T) / (a[:, None] * b[None, :])).clamp(-1, 1)
    theta = torch.arccos(c)
    return a[:, None] * b[None, :] / math.pi * (torch.sin(theta) + 2 * (math.pi - theta) * c)


@pytest.mark.parametrize("dtype,accumulate,tol", [(torch.float64, torch.float64, 1e-11),
                                                  (torch.float32, torch.float64, 3e-6),
                                                  (torch.float32, torch.float32, 3e-5)])
@pytest.mark.parametrize("d", [3, 19])
def test_matvec_matches_the_formed_matrix(dtype, accumulate, tol, d):
    x, z = cloud(1003, d, 2), cloud(517, d, 3)
    w = cloud(517, 1, 4)[:, 0]
    ref = neural_spline_kernel_reference(x, z) @ w
    got = kernel_matvec(x.to(dtype), z.to(dtype), w.to(dtype), accumulate)
    assert got.dtype == accumulate and got.shape == (1003,)
    scale = (neural_spline_kernel_reference(x, z).abs() @ w.abs()).max()
    assert (got.double() - ref).abs().max() / scale < tol


def test_matvec_of_one_row_and_one_column():
    x, z, w = cloud(1, 3, 5), cloud(1, 3, 6), torch.tensor([2.0], dtype=torch.float64)
    torch.testing.assert_close(kernel_matvec(x, z, w), naive_kernel(x, z)[:, 0] * 2.0, rtol=1e-12, atol=0)


@pytest.mark.parametrize("dtype,tol", [(torch.float64, 1e-10), (torch.float32, 2e-4)])
def test_matvec_gradients_match_the_formed_kernel(dtype, tol):
    x, z = cloud(1100, 19, 7), cloud(300, 19, 8)  # 1100 rows: more than one backward block
    w, g = cloud(300, 1, 9)[:, 0], cloud(1100, 1, 10)[:, 0]
    leaves = [t.clone().requires_grad_(True) for t in (x, z, w)]
    ref = torch.autograd.grad((neural_spline_kernel_reference(leaves[0], leaves[1]) @ leaves[2] * g).sum(), leaves)
    leaves = [t.to(dtype).requires_grad_(True) for t in (x, z, w)]
    f = kernel_matvec(*leaves)
    assert f.requires_grad and f.dtype == dtype
    torch.testing.assert_close(f.detach().double(), neural_spline_kernel_reference(x, z) @ w,
                               rtol=tol, atol=tol * 100)
    for r, o in zip(ref, torch.autograd.grad((f * g.to(dtype)).sum(), leaves)):
        assert (o.double() - r).abs().max() / r.abs().max() < tol


def test_matvec_gradient_for_the_queries_only():
    x = cloud(50, 19, 11, torch.float32).requires_grad_(True)
    z, w = cloud(40, 19, 12, torch.float32), cloud(40, 1, 13, torch.float32)[:, 0]
    (gx,) = torch.autograd.grad(kernel_matvec(x, z, w).sum(), x)
    (ref,) = torch.autograd.grad((neural_spline_kernel(x, z) @ w).sum(), x)
    torch.testing.assert_close(gx, ref, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("d", [3, 19])
def test_gradients_match_the_reference_in_float64_and_float32(d):
    x, z = cloud(25, d, 10), cloud(18, d, 11)
    g = cloud(25, 18, 12)
    ref = torch.autograd.grad((neural_spline_kernel_reference(x.requires_grad_(True), z.requires_grad_(True)) * g)
                              .sum(), (x, z))
    for dtype, tol in ((torch.float64, 1e-10), (torch.float32, 2e-4)):
        xs, zs = x.detach().to(dtype).requires_grad_(True), z.detach().to(dtype).requires_grad_(True)
        got = torch.autograd.grad((neural_spline_kernel(xs, zs) * g.to(dtype)).sum(), (xs, zs))
        for r, o in zip(ref, got):
            assert (o.double() - r).abs().max() / r.abs().max() < tol


def test_the_exact_diagonal_and_its_gradient():
    x = cloud(30, 19, 13).requires_grad_(True)
    k = neural_spline_kernel(x, x)
    sq = 1 + (x * x).sum(dim=1)
    torch.testing.assert_close(torch.diagonal(k), 2 * sq, rtol=1e-14, atol=0)
    # d/dx of K(x, x) = 2 |x~|^2 is 4 x, once both arguments move together
    (grad,) = torch.autograd.grad(torch.diagonal(k).sum(), x)
    torch.testing.assert_close(grad, 4 * x.detach(), rtol=1e-12, atol=1e-12)
    for dtype in (torch.float32, torch.float64):
        xs = x.detach().to(dtype).requires_grad_(True)
        (gs,) = torch.autograd.grad(torch.diagonal(neural_spline_kernel(xs, xs)).sum(), xs)
        torch.testing.assert_close(gs, 4 * xs.detach(), rtol=1e-5, atol=1e-5)


def test_coincident_points_give_identical_rows_and_finite_gradients():
    x = cloud(20, 3, 14, torch.float32)
    x = torch.cat([x, x[:5]])  # five duplicated points
    k = neural_spline_kernel(x, x)
    torch.testing.assert_close(k[20:], k[:5], rtol=0, atol=0)
    torch.testing.assert_close(torch.diagonal(k), 2 * (1 + (x * x).sum(dim=1)), rtol=2e-7, atol=0)
    xs = x.clone().requires_grad_(True)
    (grad,) = torch.autograd.grad((neural_spline_kernel(xs, xs) * cloud(25, 25, 15, torch.float32)).sum(), xs)
    assert torch.isfinite(grad).all()


def test_nearly_coincident_points_stay_close_to_float64():
    x = cloud(50, 3, 16)
    z = x + 1e-4 * cloud(50, 3, 17)  # pairs 1e-4 apart: far below the offset epsilon of the methods
    ref = neural_spline_kernel_reference(x, z)
    got = neural_spline_kernel(x.float(), z.float()).double()
    assert ((got - ref).abs() / ref.abs()).max() < 2e-4


def test_torch_path_and_fused_path_agree(torch_path):
    x, z = cloud(40, 19, 18, torch.float32), cloud(33, 19, 19, torch.float32)
    w = cloud(33, 1, 20, torch.float32)[:, 0]
    slow_k, slow_f = neural_spline_kernel(x, z), kernel_matvec(x, z, w)
    torch_path.undo()
    torch.testing.assert_close(neural_spline_kernel(x, z), slow_k, rtol=2e-5, atol=2e-5)
    torch.testing.assert_close(kernel_matvec(x, z, w), slow_f, rtol=1e-4, atol=1e-4)


def test_without_a_compiler_the_torch_path_runs_with_one_notice(tmp_path):
    code = ("import os, torch; from nkf import fused; fused.SOURCE_DIR = fused.Path(os.environ['SRC']); "
            "from nkf.kernels import kernel_matvec; x = torch.rand(9, 3); "
            "print(float(kernel_matvec(x, x, torch.ones(9))[0]) > 0)")
    src = tmp_path / "csrc"
    src.mkdir()
    for name in fused.SOURCES:
        (src / name).write_bytes((fused.SOURCE_DIR / name).read_bytes())
    env = {"PATH": "/nonexistent", "CXX": "", "SRC": str(src), "XDG_CACHE_HOME": str(tmp_path / "cache"),
           "HOME": str(tmp_path)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    assert out.stdout.strip() == "True"
    notices = [line for line in out.stderr.splitlines() if "fused kernel unavailable" in line]
    assert len(notices) == 1 and "compiler" in notices[0]


def _grid_sample_features(grid, points, half):
    coords = (points / half).flip(-1).reshape(1, -1, 1, 1, 3)
    sampled = torch.nn.functional.grid_sample(grid, coords, mode="bilinear", padding_mode="border",
                                              align_corners=False)
    return sampled.reshape(grid.shape[1], -1).T


@pytest.mark.parametrize("layout", [torch.contiguous_format, torch.channels_last_3d])
def test_trilinear_matches_grid_sample_inside_and_beyond_the_box(layout):
    g = torch.Generator().manual_seed(3)
    grid = torch.randn(1, 5, 7, 7, 7, generator=g).contiguous(memory_format=layout)
    # inside, on cell centres and edges, and up to 30% beyond the box (border padding)
    points = (torch.rand(3001, 3, generator=g) * 2 - 1) * 0.55 * 1.3
    points[:7] = torch.tensor([[0.0, 0.0, 0.0], [0.55, 0.55, 0.55], [-0.55, -0.55, -0.55], [0.55, -0.55, 0.0],
                               [-0.55 + 0.55 / 7, 0.0, 0.1], [1.0, -1.0, 0.3], [-0.2, 0.55 / 7 * 3, 0.0]])
    got = fused.trilinear(grid, points, 0.55)
    want = _grid_sample_features(grid, points, 0.55)
    assert got.shape == (3001, 5)
    assert torch.allclose(got, want, atol=1e-5, rtol=0)  # float32 rounding of the coordinates


def test_interpolate_uses_grid_sample_when_gradients_are_needed_and_agrees_without():
    from nkf.backbone import interpolate
    g = torch.Generator().manual_seed(4)
    grid = torch.randn(1, 4, 8, 8, 8, generator=g, requires_grad=True)
    points = (torch.rand(200, 3, generator=g) * 2 - 1) * 0.5
    with_grad = interpolate(grid, points)
    assert with_grad.requires_grad
    (grad,) = torch.autograd.grad(with_grad.sum(), grid)
    assert grad.abs().sum() > 0
    with torch.no_grad():
        assert torch.allclose(interpolate(grid, points), with_grad.detach(), atol=1e-5, rtol=0)


def test_interpolate_on_a_one_cell_grid_falls_back_to_grid_sample():
    from nkf.backbone import interpolate
    grid = torch.randn(1, 3, 1, 1, 1)
    with torch.no_grad():
        out = interpolate(grid, torch.rand(10, 3) - 0.5)
    assert torch.allclose(out, grid.reshape(1, 3).expand(10, 3))
