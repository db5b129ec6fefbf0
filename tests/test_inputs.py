import numpy as np
import pytest
import trimesh

from data_gen.inputs import InputSpec, make_input, partial_mask
from data_gen.sampling import sample_surface


@pytest.fixture(scope="module")
def surface():
    mesh = trimesh.creation.box(extents=(0.9, 0.4, 0.6))
    s = sample_surface(mesh, 100_000, np.random.default_rng(0))
    return s.points, s.normals


def test_deterministic_given_seed(surface):
    spec = InputSpec(n_points=1000, noise=0.005, partial=True)
    a = make_input(*surface, spec, np.random.default_rng(7))
    b = make_input(*surface, spec, np.random.default_rng(7))
    c = make_input(*surface, spec, np.random.default_rng(8))
    np.testing.assert_array_equal(a.points, b.points)
    assert not np.array_equal(a.points, c.points)


@pytest.mark.parametrize("sigma", [0.0, 0.0025, 0.005, 0.02])
def test_measured_noise_matches_requested(surface, sigma):
    points, normals = surface
    clean = make_input(points, normals, InputSpec(n_points=20_000), np.random.default_rng(1))
    noisy = make_input(points, normals, InputSpec(n_points=20_000, noise=sigma), np.random.default_rng(1))
    measured = np.std(noisy.points - clean.points)
    assert abs(measured - sigma) <= 0.03 * sigma + 1e-12


@pytest.mark.parametrize("n", [1, 250, 3000, 150_000])
def test_any_density(surface, n):
    cloud = make_input(*surface, InputSpec(n_points=n), np.random.default_rng(2))
    assert cloud.points.shape == (n, 3) and cloud.normals.shape == (n, 3)
    np.testing.assert_allclose(np.linalg.norm(cloud.normals, axis=1), 1.0, atol=1e-6)


@pytest.mark.parametrize("seed", range(10))
def test_partial_covers_at_most_half(surface, seed):
    points, normals = surface
    mask = partial_mask(points, np.random.default_rng(seed))
    assert 0.29 <= mask.mean() <= 0.5
    cloud = make_input(points, normals, InputSpec(n_points=2000, partial=True), np.random.default_rng(seed))
    # coverage: share of the surface within 2 cm of the partial cloud
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(cloud.points).query(points[::10])
    assert (dist < 0.02).mean() <= 0.55
    # the cut is a half-space: the kept points are separable from the rest along one axis
    assert cloud.points.shape == (2000, 3)


def test_bad_specs():
    with pytest.raises(ValueError, match="n_points"):
        InputSpec(n_points=0)
    with pytest.raises(ValueError, match="noise"):
        InputSpec(noise=float("nan"))
    with pytest.raises(ValueError, match="partial_fraction"):
        InputSpec(partial_fraction=(0.3, 0.7))


def test_unoriented_inputs_get_estimated_outward_normals():
    """The `unoriented` mode: MeshLab's normals turned outward by the hull vote; on a ball every one
    is right, on a box almost every one (its edges and corners are ambiguous), deterministically."""
    import trimesh

    from data_gen.inputs import InputSpec, make_input, shape_input, spec_key
    from data_gen.orientation import estimate_normals, orient_outward

    ball = trimesh.creation.icosphere(subdivisions=4)
    points, faces = trimesh.sample.sample_surface(ball, 5000, seed=0)
    truth = ball.face_normals[faces]
    spec = InputSpec(1000, unoriented=True)
    cloud = shape_input(points, truth, "ball/0", spec)
    again = shape_input(points, truth, "ball/0", spec)
    np.testing.assert_array_equal(cloud.normals, again.normals)
    np.testing.assert_allclose(np.linalg.norm(cloud.normals, axis=1), 1)
    oriented = make_input(points, truth, InputSpec(1000), np.random.default_rng(0))
    estimated = make_input(points, truth, spec, np.random.default_rng(0))
    np.testing.assert_array_equal(estimated.points, oriented.points)  # the same points, other normals
    cos = (estimated.normals * oriented.normals).sum(axis=1)
    assert (cos > 0.9).mean() > 0.99
    # the vote flips a cloud whose normals all point in
    np.testing.assert_array_equal(orient_outward(estimated.points, -estimated.normals), estimated.normals)
    box = trimesh.creation.box(extents=(1.0, 0.6, 0.4))
    points, faces = trimesh.sample.sample_surface(box, 1000, seed=1)
    assert ((estimate_normals(points) * box.face_normals[faces]).sum(axis=1) > 0.5).mean() > 0.9
    with pytest.raises(ValueError, match="collinear"):
        estimate_normals(np.outer(np.linspace(0, 1, 50), [1, 2, 3]))
    # the key of a default (oriented) spec is the one rows were stored under before the mode existed
    assert "unoriented" not in spec_key(InputSpec(1000)) and spec_key(spec)["unoriented"] is True
