import numpy as np
import pytest
import torch
import trimesh

from baselines.neural_splines import NeuralSplines, NeuralSplinesConfig
from benchmarks.methods import CHECKPOINTS
from data_gen.frame import BOX_HALF
from data_gen.sampling import sample_surface
from nkf.learned import config_from_dict
from nkf.backbone import BackboneConfig, interpolate
from nkf.kernels import neural_spline_kernel
from nkf.model import NeuralKernelField, NKFConfig
from nkf.solve import ridge_solve_differentiable

SMALL = BackboneConfig(grid=8, point_channels=8, unet_channels=(8, 16), features=4, groups=2)


def cloud(n=200, seed=0):
    mesh = trimesh.creation.box(extents=(0.6, 0.4, 0.5))
    s = sample_surface(mesh, n, np.random.default_rng(seed))
    return torch.as_tensor(s.points, dtype=torch.float32), torch.as_tensor(s.normals, dtype=torch.float32)


def test_solve_gradients_match_finite_differences():
    torch.manual_seed(0)
    x = torch.rand(12, 4, dtype=torch.float64)
    y = torch.rand(12, dtype=torch.float64, requires_grad=True)

    def solve(features, targets):
        return ridge_solve_differentiable(neural_spline_kernel(features, features), targets, 1e-3)

    assert torch.autograd.gradcheck(solve, (x.clone().requires_grad_(), y))


def test_zero_features_reproduce_the_plain_kernel_fit():
    # in float64: at lambda = 1e-4 the Gram's condition number (~1e5) makes a float32 fit
    # differ by ~1 % from any reference, and by as much between 1 and 2 threads
    points, normals = (t.double() for t in cloud())
    model = NeuralKernelField(NKFConfig(backbone=SMALL, feature_scale=1.0, regularization=1e-4, far_field=0)).double()
    with torch.no_grad():
        model.log_scale.fill_(-1e9)  # s = exp(-1e9) = 0: phi is switched off
        fitted = model.fit(points, normals)
        queries = torch.rand(500, 3, generator=torch.Generator().manual_seed(0), dtype=torch.float64) - 0.5
        f_nkf = model.evaluate(fitted, queries)
    # the Neural Splines code path on the same centres (X+ and X-, no surface points)
    centres = torch.cat([points + 0.005 * normals, points - 0.005 * normals]).double()
    targets = torch.cat([torch.full((200,), 0.005), torch.full((200,), -0.005)]).double()
    gram = neural_spline_kernel(centres, centres)
    alpha = torch.linalg.solve(gram + 1e-4 * torch.diagonal(gram).mean() * torch.eye(400, dtype=torch.float64),
                               targets)
    f_ns = neural_spline_kernel(queries, centres) @ alpha
    assert torch.allclose(f_nkf, f_ns, atol=1e-8)
    # and the same sign as the NS baseline (which also uses the surface points) almost everywhere
    ns = NeuralSplines(NeuralSplinesConfig()).fit(points.numpy(), normals.numpy())
    agree = np.mean(np.sign(ns(queries.numpy())) == np.sign(f_nkf.numpy()))
    assert agree > 0.97


def test_fit_interpolates_constraints_as_lambda_vanishes():
    points, normals = cloud(100)
    errors = []
    for reg in (1e-2, 1e-4, 1e-6):
        model = NeuralKernelField(NKFConfig(backbone=SMALL, regularization=reg))
        with torch.no_grad():
            fitted = model.fit(points, normals)
            f = model.evaluate(fitted, fitted.centres)
        # X+, X-, then the 26 far-field points at +0.05
        targets = torch.cat([torch.full((100,), 0.005), torch.full((100,), -0.005), torch.full((26,), 0.05)])
        assert len(fitted.centres) == 226 and torch.all(fitted.centres[200:].abs().amax(dim=1) == BOX_HALF)
        errors.append((f - targets).abs().max().item())
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 5e-4


def test_features_receive_gradients():
    points, normals = cloud()
    model = NeuralKernelField(NKFConfig(backbone=SMALL))
    fitted = model.fit(points, normals)
    f = model.evaluate(fitted, torch.rand(300, 3) - 0.5)
    f.abs().mean().backward()
    assert model.backbone.unet.out.weight.grad.abs().sum() > 0
    assert model.log_scale.grad.abs() > 0


def test_weighted_variant_starts_unweighted():
    points, normals = cloud()
    plain = NeuralKernelField(NKFConfig(backbone=SMALL))
    weighted = NeuralKernelField(NKFConfig(backbone=SMALL, weighted=True))
    weighted.load_state_dict(plain.state_dict(), strict=False)
    q = torch.rand(200, 3) - 0.5
    with torch.no_grad():
        a = plain.evaluate(plain.fit(points, normals), q)
        b = weighted.evaluate(weighted.fit(points, normals), q)
    assert torch.allclose(a, b, atol=1e-5)


def test_far_field_keeps_a_thin_slab_closed():
    # a phone-like slab 0.09 thick: without the far-field constraints the shipped weights put
    # f < 0 on 10-13 % of the box (the slab fills 4.5 %), a sheet below the slab (IoU 0.26-0.32)
    checkpoint = torch.load(CHECKPOINTS / "nkf.pt", weights_only=True)
    config = config_from_dict(NKFConfig, checkpoint["meta"]["model_config"])
    assert config.far_field == 3
    model = NeuralKernelField(config)
    model.load_state_dict(checkpoint["model"])
    extents = np.array([0.5, 1.0, 0.09])
    s = sample_surface(trimesh.creation.box(extents=extents), 1000, np.random.default_rng(0))
    queries = np.random.default_rng(1).uniform(-BOX_HALF, BOX_HALF, (20_000, 3))
    inside = np.all(np.abs(queries) < extents / 2, axis=1)
    with torch.no_grad():
        f = model.field(torch.as_tensor(s.points, dtype=torch.float32),
                        torch.as_tensor(s.normals, dtype=torch.float32))(torch.as_tensor(queries, dtype=torch.float32))
    negative = f.numpy() < 0
    assert (inside & negative).sum() / (inside | negative).sum() > 0.8
    assert negative.mean() < 1.5 * inside.mean()


def test_interpolate_hits_cell_centres():
    grid = torch.arange(8.0).reshape(1, 1, 2, 2, 2)  # value = 4i + 2j + k
    centres = torch.tensor([[-0.275, -0.275, -0.275], [0.275, -0.275, 0.275], [-0.275, 0.275, -0.275]])
    torch.testing.assert_close(interpolate(grid, centres)[:, 0], torch.tensor([0.0, 5.0, 2.0]))
