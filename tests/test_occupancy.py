import numpy as np
import pytest
import trimesh

from data_gen import csg, occupancy
from naive import ray_parity_inside


def test_pack_roundtrip():
    rng = np.random.default_rng(0)
    occ = rng.random(1003) < 0.3
    bits = occupancy.pack(occ)
    assert bits.dtype == np.uint8 and len(bits) == 126
    np.testing.assert_array_equal(occupancy.unpack(bits, 1003), occ)


@pytest.mark.parametrize("subdivisions", [1, 4])  # 80 faces: exact path; 5120 faces: fast path
def test_sphere_inside_fraction_matches_volume(subdivisions):
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions, radius=0.4)
    points = np.random.default_rng(1).uniform(-0.55, 0.55, size=(200_000, 3))
    frac = occupancy.inside(sphere.vertices, sphere.faces, points).mean()
    # compare with the polyhedron's own volume (the icosphere is slightly smaller than the ball)
    expected = sphere.volume / 1.1**3
    assert abs(frac - expected) < 4 * np.sqrt(expected * (1 - expected) / len(points)) + 1e-3


def test_box_inside_fraction_matches_volume():
    box = csg.to_trimesh(csg.box((0.6, 0.3, 0.9)))
    points = np.random.default_rng(2).uniform(-0.55, 0.55, size=(200_000, 3))
    frac = occupancy.inside(box.vertices, box.faces, points).mean()
    assert abs(frac - 0.6 * 0.3 * 0.9 / 1.1**3) < 0.003


@pytest.mark.parametrize("seed", range(3))
def test_winding_inside_agrees_with_ray_parity(seed):
    rng = np.random.default_rng(seed)
    # a non-convex CSG solid with many faces, so the subdivided fast path is exercised
    parts = [csg.box((0.8, 0.1, 0.6)), csg.rod((0, 0, 0), (0, 0.5, 0.0), 0.06, segments=40),
             csg.sphere((0.3, 0.1, 0.2), 0.15, segments=48)]
    mesh = csg.to_trimesh(csg.normalise(csg.union(parts)))
    assert len(mesh.faces) > occupancy.EXACT_MAX_FACES
    points = rng.uniform(-0.55, 0.55, size=(400, 3))
    near = mesh.sample(200, seed=rng) + rng.normal(scale=0.01, size=(200, 3))
    points = np.concatenate([points, near])
    fast = occupancy.inside(mesh.vertices, mesh.faces, points)
    slow = ray_parity_inside(mesh.vertices, mesh.faces, points)
    assert (fast != slow).mean() <= 0.005


def test_orientation_does_not_matter():
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.3)
    flipped = sphere.copy()
    flipped.invert()
    points = np.random.default_rng(3).uniform(-0.5, 0.5, size=(5000, 3))
    np.testing.assert_array_equal(occupancy.inside(sphere.vertices, sphere.faces, points),
                                  occupancy.inside(flipped.vertices, flipped.faces, points))
