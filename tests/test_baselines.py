import numpy as np
import pytest
import torch
import trimesh

from baselines.neural_splines import NeuralSplines, NeuralSplinesConfig
from baselines.spsr import ScreenedPoisson
from benchmarks.metrics import GroundTruth, evaluate_mesh
from data_gen import occupancy
from data_gen.sampling import sample_surface, sample_uniform
from nkf.constraints import offset_constraints
from nkf.extraction import ExtractionConfig
from nkf.interface import InputError
from nkf.kernels import neural_spline_kernel
from nkf.solve import SolveError, ridge_solve, ridge_solve_differentiable


def sphere_cloud(n=400, seed=0, r=0.35):
    mesh = trimesh.creation.icosphere(subdivisions=4, radius=r)
    s = sample_surface(mesh, n, np.random.default_rng(seed))
    return mesh, s.points, s.normals


def sphere_gt(mesh, seed=1):
    rng = np.random.default_rng(seed)
    s = sample_surface(mesh, 20_000, rng)
    u = sample_uniform(20_000, rng)
    return GroundTruth(s.points, s.normals, u, occupancy.inside(mesh.vertices, mesh.faces, u))


def test_constraints_layout():
    p = np.zeros((2, 3))
    n = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    c = offset_constraints(torch.as_tensor(p), torch.as_tensor(n), 0.01, include_surface=True)
    assert c.points.shape == (6, 3) and c.targets.tolist() == [0, 0, 0.01, 0.01, -0.01, -0.01]
    assert c.labels.tolist() == [0, 0, 1, 1, -1, -1]
    np.testing.assert_allclose(c.points[2], [0, 0.01, 0])  # outside point along the normal gets +eps
    c2 = offset_constraints(torch.as_tensor(p), torch.as_tensor(n), 0.01, include_surface=False)
    assert c2.points.shape == (4, 3) and c2.targets.tolist() == [0.01, 0.01, -0.01, -0.01]
    np.testing.assert_allclose(c2.points[3], [-0.01, 0, 0])  # inside point against the normal gets -eps


def test_fit_interpolates_constraints_as_lambda_vanishes():
    _, points, normals = sphere_cloud(150)
    errors = []
    for reg in (1e-4, 1e-7, 1e-10):
        field = NeuralSplines(NeuralSplinesConfig(regularization=reg, eval_dtype="float64")).fit(points, normals)
        c = offset_constraints(torch.as_tensor(points), torch.as_tensor(normals), 0.005, include_surface=True)
        errors.append(np.abs(field(c.points.numpy()) - c.targets.numpy()).max())
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-5


def test_sign_convention_negative_inside():
    _, points, normals = sphere_cloud(300)
    field = NeuralSplines().fit(points, normals)
    assert field(np.zeros((1, 3)))[0] < 0
    assert field(np.array([[0.5, 0.5, 0.5]]))[0] > 0


def test_ridge_solve_matches_numpy_and_reports_failure():
    x = torch.rand(50, 3, dtype=torch.float64)
    gram = neural_spline_kernel(x, x)
    y = torch.rand(50, dtype=torch.float64)
    alpha = ridge_solve(gram, y, 1e-6)
    lam = 1e-6 * torch.diagonal(gram).mean()
    expected = np.linalg.solve(gram.numpy() + lam.item() * np.eye(50), y.numpy())
    np.testing.assert_allclose(alpha.numpy(), expected, rtol=1e-6)
    with pytest.raises(SolveError, match="Cholesky failed"):
        ridge_solve(-gram, y, 1e-6)


def test_a_singular_float32_gram_is_solved_in_float64_not_an_error():
    torch.manual_seed(0)
    x = torch.rand(40, 3)
    x = torch.cat([x, x])  # every point twice: the Gram matrix has rank <= 40 of 80
    gram = neural_spline_kernel(x, x)
    y = torch.rand(80)
    assert int(torch.linalg.cholesky_ex(gram)[1]) != 0  # plain float32 Cholesky fails without ridge
    alpha = ridge_solve(gram, y, 0.0)
    assert alpha.dtype == torch.float32 and torch.isfinite(alpha).all()
    # with the duplicates the fit can only give each pair one value, ideally the mean of its two
    # targets; how close it gets depends on the ridge the fallback needed, which differs between
    # CPUs (on an AMD EPYC the worst pair is 0.14 off, 14 % of the means' norm), so the bound is loose
    fitted = (gram.double() @ alpha.double()).numpy()
    means = ((y[:40] + y[40:]) / 2).double().numpy()
    np.testing.assert_allclose(fitted[:40], fitted[40:], atol=1e-4)
    assert np.linalg.norm(fitted[:40] - means) < 0.3 * np.linalg.norm(means)
    # the differentiable solve takes the same path, and its gradients are finite
    g = gram.clone().requires_grad_(True)
    ridge_solve_differentiable(g, y, 0.0).sum().backward()
    assert g.grad.dtype == torch.float32 and torch.isfinite(g.grad).all()


@pytest.mark.parametrize("method", [NeuralSplines(), ScreenedPoisson()])
def test_methods_reconstruct_a_sphere(method):
    mesh, points, normals = sphere_cloud(800)
    recon = method.reconstruct(points, normals, ExtractionConfig(resolution=64))
    m = evaluate_mesh(recon.mesh, sphere_gt(mesh), np.random.default_rng(0), n_samples=20_000)
    assert m.iou > 0.9 and m.chamfer_l1 < 0.01 and m.normal_consistency > 0.95
    # unit frame: the result lies where the input does
    assert np.abs(recon.mesh.bounds).max() < 0.45
    assert "fit" in recon.timings


@pytest.mark.parametrize("method", [NeuralSplines(), ScreenedPoisson()])
@pytest.mark.parametrize("bad,message", [
    ("zero", "zero length"), ("nan_normal", "NaN or inf"), ("nan_point", "NaN or inf"), ("few", "only 3 points"),
])
def test_bad_inputs_are_refused_clearly(method, bad, message):
    _, points, normals = sphere_cloud(100)
    if bad == "zero":
        normals[5] = 0
    elif bad == "nan_normal":
        normals[3, 1] = np.nan
    elif bad == "nan_point":
        points[7, 0] = np.inf
    else:
        points, normals = points[:3], normals[:3]
    with pytest.raises(InputError, match=message):
        method.reconstruct(points, normals, ExtractionConfig(resolution=32))


def test_spsr_gives_the_same_mesh_every_call():
    # a row must be a pure function of its key: the multi-threaded solver was not
    _, points, normals = sphere_cloud(800)
    first, second = (ScreenedPoisson().reconstruct(points, normals).mesh for _ in range(2))
    np.testing.assert_array_equal(first.vertices, second.vertices)
    np.testing.assert_array_equal(first.faces, second.faces)
