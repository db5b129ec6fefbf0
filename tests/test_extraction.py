import numpy as np
import pytest
import trimesh

from data_gen.occupancy import iou
from data_gen import occupancy
from nkf.extraction import ExtractionConfig, extract_mesh


def sphere_field(points):
    return np.linalg.norm(points - np.array([0.05, -0.02, 0.03]), axis=1) - 0.3


def thin_plate_and_rod(points):
    """Union of a thin plate (12 mm) and a thin rod (radius 8 mm): thinner than the coarse spacing (34 mm)."""
    plate = np.abs(points[:, 1] - 0.12) - 0.006  # between the coarse samples at y = 0.103 and 0.1375
    plate = np.maximum(plate, np.abs(points[:, [0, 2]]).max(axis=1) - 0.35)
    rod = np.linalg.norm(points[:, [0, 2]] - 0.2, axis=1) - 0.008
    rod = np.maximum(rod, np.abs(points[:, 1]) - 0.4)
    return np.minimum(plate, rod)


def test_dense_sphere_mesh_is_correct_and_outward():
    out = extract_mesh(sphere_field, ExtractionConfig(resolution=64, coarse_to_fine=False))
    assert out.evaluations == 65**3
    mesh = out.mesh
    assert mesh.is_watertight and mesh.volume > 0  # outward-facing
    assert mesh.volume == pytest.approx(4 / 3 * np.pi * 0.3**3, rel=0.01)
    r = np.linalg.norm(mesh.vertices - np.array([0.05, -0.02, 0.03]), axis=1)
    assert np.abs(r - 0.3).max() < 2e-3


def thin_surface_points():
    """Points on the thin plate and rod, as an input cloud would provide."""
    rng = np.random.default_rng(7)
    plate = np.column_stack([rng.uniform(-0.35, 0.35, 300), np.full(300, 0.126), rng.uniform(-0.35, 0.35, 300)])
    angle = rng.uniform(0, 2 * np.pi, 100)
    rod = np.column_stack([0.2 + 0.008 * np.cos(angle), rng.uniform(-0.4, 0.4, 100), 0.2 + 0.008 * np.sin(angle)])
    return np.concatenate([plate, rod])


@pytest.mark.parametrize("field,config,hints", [
    (sphere_field, ExtractionConfig(resolution=128), None),
    (thin_plate_and_rod, ExtractionConfig(resolution=128), thin_surface_points()),  # found via the input points
    (thin_plate_and_rod, ExtractionConfig(resolution=128, band=1.0), None),        # found via |f| band
])
def test_coarse_to_fine_matches_dense(field, config, hints):
    dense = extract_mesh(field, ExtractionConfig(resolution=128, coarse_to_fine=False))
    fine = extract_mesh(field, config, hint_points=hints)
    assert fine.evaluations < 0.25 * dense.evaluations
    points = np.random.default_rng(0).uniform(-0.55, 0.55, size=(100_000, 3))
    occ_dense = occupancy.inside(dense.mesh.vertices, dense.mesh.faces, points)
    occ_fine = occupancy.inside(fine.mesh.vertices, fine.mesh.faces, points)
    assert iou(occ_fine, occ_dense) >= 0.995
    # the surfaces coincide: identical vertices wherever the grids agree near the surface
    assert abs(len(fine.mesh.faces) - len(dense.mesh.faces)) <= 0.01 * len(dense.mesh.faces)


def test_thin_part_between_coarse_samples_is_missed_without_help():
    # documents why hint points / band exist: sign changes alone miss the 12 mm plate
    fine = extract_mesh(thin_plate_and_rod, ExtractionConfig(resolution=128))
    dense = extract_mesh(thin_plate_and_rod, ExtractionConfig(resolution=128, coarse_to_fine=False))
    assert len(fine.mesh.faces) < 0.5 * len(dense.mesh.faces)


def test_no_surface_gives_empty_mesh():
    out = extract_mesh(lambda p: np.ones(len(p)), ExtractionConfig(resolution=32))
    assert len(out.mesh.faces) == 0


def test_chunking_bounds_calls():
    sizes = []

    def field(p):
        sizes.append(len(p))
        return sphere_field(p)

    extract_mesh(field, ExtractionConfig(resolution=64, coarse_to_fine=False, chunk=5000))
    assert max(sizes) <= 5000


def test_bad_config():
    with pytest.raises(ValueError, match="coarse_stride"):
        ExtractionConfig(resolution=100, coarse_stride=8)
