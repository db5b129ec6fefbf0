"""The Nyström solver (nkf.nystrom) and its use by Neural Splines and NKF inference."""

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest
import torch
import trimesh

import baselines.neural_splines as ns_module
import nkf.nystrom as nystrom
from baselines.neural_splines import NeuralSplines, NeuralSplinesConfig
from data_gen import occupancy
from data_gen.sampling import sample_surface, sample_uniform
from nkf.backbone import BackboneConfig
from nkf.constraints import offset_constraints
from nkf.extraction import ExtractionConfig
from nkf.interface import InputError
from nkf.kernels import kernel_matvec, neural_spline_kernel
from nkf.model import InferenceSolver, NeuralKernelField, NKFConfig
from nkf.nystrom import NystromConfig, group_centres, nystrom_ridge, select_points
from nkf.solve import ridge_solve

SMALL = BackboneConfig(grid=8, point_channels=8, unet_channels=(8, 16), features=4, groups=2)
TIGHT = NystromConfig(max_iterations=500, tolerance=1e-12)


def box_cloud(n, seed=0):
    mesh = trimesh.creation.box(extents=(0.6, 0.4, 0.5))
    s = sample_surface(mesh, n, np.random.default_rng(seed))
    return mesh, s.points, s.normals


def ns_constraints(points, normals):
    return offset_constraints(torch.as_tensor(points), torch.as_tensor(normals), 0.005, include_surface=True)


@pytest.mark.parametrize("regularization", [1e-3, 1e-8])
def test_cg_with_every_point_as_centre_is_the_dense_ridge_solution(regularization):
    _, points, normals = box_cloud(150)
    c = ns_constraints(points, normals)
    dense = ridge_solve(neural_spline_kernel(c.points, c.points), c.targets, regularization)
    fit = nystrom_ridge(c.points, c.targets, c.points, regularization, TIGHT, entries=torch.float64)
    # M = N: the preconditioner is exact up to its jitter, so CG needs a handful of steps
    assert fit.iterations <= 5
    q = torch.as_tensor(sample_uniform(2000, np.random.default_rng(1)))
    f_dense = neural_spline_kernel(q, c.points) @ dense
    f_cg = neural_spline_kernel(q, c.points) @ fit.coefficients
    assert torch.allclose(f_cg, f_dense, rtol=0, atol=1e-6 * float(f_dense.abs().max()))


def test_cg_solves_the_weighted_nystrom_normal_equations_quickly():
    # the answer of CG with any SPD preconditioner is the same; the preconditioner decides the speed
    _, points, normals = box_cloud(200)
    c = ns_constraints(points, normals)
    centres = c.points[::4]
    w = torch.as_tensor(np.random.default_rng(2).uniform(0.5, 1.5, len(c.points)))
    reg = 1e-6
    knm, kmm = neural_spline_kernel(c.points, centres), neural_spline_kernel(centres, centres)
    lam = reg * float((w**2 * 2 * (c.points.square().sum(1) + 1)).mean())
    system = knm.T @ (w[:, None] ** 2 * knm) + lam * kmm
    beta = torch.linalg.lstsq(system, knm.T @ (w**2 * c.targets)).solution
    fit = nystrom_ridge(c.points, c.targets, centres, reg, NystromConfig(max_iterations=60, tolerance=1e-10),
                        weights=w, entries=torch.float64)
    assert fit.residual <= 1e-10  # converged within 60 steps (20 steps still leave ~2e-5 in f)
    # two direct float64 solves of this system differ by ~2e-7 in f (its condition number is ~1e12)
    assert torch.allclose(knm @ fit.coefficients, knm @ beta, rtol=0, atol=2e-6)


def test_selection_spreads_points_and_is_deterministic():
    rng = np.random.default_rng(0)
    # a dense cluster and a sparse spread: farthest-point and voxel picks must not crowd the cluster
    points = np.concatenate([rng.normal(0, 0.01, (5000, 3)), rng.uniform(-0.5, 0.5, (500, 3))])
    for selection in ("voxel", "farthest", "random"):
        chosen = select_points(points, 200, selection, seed=3)
        assert len(set(chosen)) == len(chosen) and 150 <= len(chosen) <= 200
        np.testing.assert_array_equal(chosen, select_points(points, 200, selection, seed=3))
        in_cluster = np.mean(chosen < 5000)
        assert in_cluster < 0.3 if selection != "random" else in_cluster > 0.8
    np.testing.assert_array_equal(select_points(points[:50], 200), np.arange(50))
    np.testing.assert_array_equal(group_centres(np.array([1, 4]), 10, 3), [1, 4, 11, 14, 21, 24])
    # at most max_share of the points carry centres
    assert NystromConfig(centres=10_000).points_for(5000, 2) == 3000
    assert NystromConfig(centres=10_000).points_for(100_000, 2) == 5000


def occupancy_of(mesh, queries):
    return occupancy.inside(mesh.vertices, mesh.faces, queries)


def test_nystrom_mesh_is_close_to_the_dense_mesh_at_2000_points():
    mesh, points, normals = box_cloud(2000)
    extraction = ExtractionConfig(resolution=64)
    dense = NeuralSplines(NeuralSplinesConfig(solver="dense")).reconstruct(points, normals, extraction)
    approx = NeuralSplines(NeuralSplinesConfig(solver="nystrom", nystrom_centres=2000)).reconstruct(
        points, normals, extraction)
    assert dense.info["solver"] == "dense" and approx.info["solver"] == "nystrom"
    assert approx.info["centres"] == 2000 and approx.info["cg_iterations"] < 50
    q = sample_uniform(50_000, np.random.default_rng(3))
    gt = occupancy_of(mesh, q)
    occ_dense, occ_approx = occupancy_of(dense.mesh, q), occupancy_of(approx.mesh, q)
    assert occupancy.iou(occ_approx, occ_dense) > 0.99
    assert abs(occupancy.iou(occ_approx, gt) - occupancy.iou(occ_dense, gt)) < 0.01


def test_above_the_dense_threshold_ns_switches_to_nystrom_instead_of_refusing():
    mesh, points, normals = box_cloud(700)
    method = NeuralSplines(NeuralSplinesConfig(dense_max_points=600, nystrom_centres=800))
    recon = method.reconstruct(points, normals, ExtractionConfig(resolution=32))
    assert recon.info["solver"] == "nystrom" and recon.info["centres"] == 800
    q = sample_uniform(20_000, np.random.default_rng(4))
    assert occupancy.iou(occupancy_of(recon.mesh, q), occupancy_of(mesh, q)) > 0.9
    assert method.solver_for(600) == "dense"


def test_a_dense_solve_that_cannot_fit_in_memory_is_refused_clearly(monkeypatch):
    _, points, normals = box_cloud(100)
    monkeypatch.setattr(ns_module, "_physical_memory", lambda: 10**6)
    with pytest.raises(InputError, match="use solver='nystrom'"):
        NeuralSplines(NeuralSplinesConfig(solver="dense")).fit(points, normals)
    NeuralSplines(NeuralSplinesConfig(solver="nystrom")).fit(points, normals)  # needs no N^2 memory


def test_small_clouds_keep_the_dense_path_bit_for_bit():
    _, points, normals = box_cloud(300)
    field = NeuralSplines().fit(points, normals)  # default config: 'auto'
    c = ns_constraints(points, normals)
    with torch.no_grad():
        alpha = ridge_solve(neural_spline_kernel(c.points, c.points), c.targets, 1e-8)
    q = sample_uniform(3000, np.random.default_rng(5)).astype(np.float32)
    expected = kernel_matvec(torch.as_tensor(q), c.points.float(), alpha.double(), torch.float64, chunk=1024)
    assert len(field.centres) == 900
    np.testing.assert_array_equal(field(q), expected.numpy())


def test_the_solve_never_forms_an_n_by_m_matrix(monkeypatch):
    formed = []
    real = nystrom.neural_spline_kernel

    def spy(x, z):
        formed.append((len(x), len(z)))
        return real(x, z)

    monkeypatch.setattr(nystrom, "neural_spline_kernel", spy)
    _, points, normals = box_cloud(3000)
    c = ns_constraints(points, normals)
    nystrom_ridge(c.points, c.targets, c.points[:300], 1e-8, NystromConfig(max_iterations=3))
    assert formed and max(max(shape) for shape in formed) == 300


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads ru_maxrss in kilobytes")
def test_solve_memory_grows_with_n_plus_m_squared_not_n_times_m():
    # 200k constraints x 1000 centres: an N x M float32 block alone would be 800 MB
    script = textwrap.dedent("""
        import json, resource, torch
        from nkf.nystrom import NystromConfig, nystrom_ridge
        torch.manual_seed(0)
        x = torch.rand(200_000, 3, dtype=torch.float64) - 0.5
        y = torch.sign(x[:, 0]) * 0.005
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        nystrom_ridge(x, y, x[:1000], 1e-6, NystromConfig(max_iterations=2))
        print(json.dumps((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024))
    """)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120,
                         env={"OMP_NUM_THREADS": "1", "PATH": ""}, cwd=str(__import__("pathlib").Path(__file__).parents[1]))
    assert out.returncode == 0, out.stderr
    grown_mb = json.loads(out.stdout.strip().splitlines()[-1])
    assert grown_mb < 200, f"the solve grew the peak RSS by {grown_mb:.0f} MB"


def nkf_model(weighted=False, solver=InferenceSolver()):
    torch.manual_seed(0)
    model = NeuralKernelField(NKFConfig(backbone=SMALL, weighted=weighted), solver)
    if weighted:  # non-trivial weights, so the weighted path is really exercised
        torch.nn.init.normal_(model.weight_net[-1].weight, std=0.5)
    return model.eval()


def nkf_cloud(n):
    _, points, normals = box_cloud(n)
    return torch.as_tensor(points, dtype=torch.float32), torch.as_tensor(normals, dtype=torch.float32)


@pytest.mark.parametrize("weighted", [False, True])
def test_nkf_nystrom_with_every_centre_reproduces_the_dense_fit(weighted):
    # in float64: the float32 dense fit is only good to ~1 % at this lambda (see test_nkf)
    points, normals = (t.double() for t in nkf_cloud(200))
    everything = InferenceSolver(dense_max_centres=100, nystrom=NystromConfig(centres=400, max_share=1.0, tolerance=1e-10))
    model = nkf_model(weighted, everything).double()
    q = torch.rand(2000, 3, generator=torch.Generator().manual_seed(0), dtype=torch.float64) - 0.5
    with torch.no_grad():
        f_nystrom = model.field(points, normals)(q)
        assert model.last_solve["solver"] == "nystrom" and model.last_solve["centres"] == 400 + 26  # + far field
        f_dense = model.evaluate(model.fit(points, normals), q)
    assert torch.allclose(f_nystrom, f_dense, rtol=0, atol=1e-9 * float(f_dense.abs().max()))


def test_nkf_field_switches_only_without_gradients_and_above_the_threshold():
    points, normals = nkf_cloud(300)
    model = nkf_model(solver=InferenceSolver(dense_max_centres=500, nystrom=NystromConfig(centres=200)))
    q = torch.rand(500, 3, generator=torch.Generator().manual_seed(1)) - 0.5
    with torch.no_grad():
        f_small = model.field(points[:250], normals[:250])(q)  # 500 centres: dense, the same as fit
        assert torch.equal(f_small, model.evaluate(model.fit(points[:250], normals[:250]), q))
        approx = model.field(points, normals)(q)
        dense = model.evaluate(model.fit(points, normals), q)
    assert approx.dtype == torch.float64  # the Nyström field sums in float64
    assert (torch.sign(approx.float()) == torch.sign(dense)).float().mean() > 0.97
    f = model.field(points, normals)(q)  # with gradients: the dense differentiable fit
    assert model.last_solve["solver"] == "dense" and f.requires_grad


def test_cg_stops_at_its_best_iterate_when_rounding_breaks_definiteness():
    config = NystromConfig(max_iterations=200, tolerance=1e-12)
    rng = np.random.default_rng(0)
    q, _ = np.linalg.qr(rng.normal(size=(50, 50)))
    spd = torch.as_tensor(q @ np.diag(np.logspace(0, 3, 50)) @ q.T)
    b = torch.as_tensor(rng.normal(size=50))
    x, iterations, residual = nystrom._conjugate_gradients(lambda v: spd @ v, b, config)
    assert residual < 1e-10 and torch.allclose(spd @ x, b, atol=1e-8)
    # an operator with negative eigenvalues (what float32 noise makes of near-null directions)
    indefinite = torch.as_tensor(q @ np.diag(np.r_[np.logspace(0, 3, 48), -np.full(2, 1e-2)]) @ q.T)
    x, iterations, residual = nystrom._conjugate_gradients(lambda v: indefinite @ v, b, config)
    true_residual = float(torch.linalg.norm(indefinite @ x - b) / torch.linalg.norm(b))
    # it stops early, and what it returns is the best iterate with its true residual
    assert torch.isfinite(x).all() and iterations < 100 and true_residual == pytest.approx(residual, rel=1e-6)
    assert residual < 0.9
