import numpy as np
import pytest
import trimesh
from skimage import measure

from data_gen.occupancy import iou
from data_gen import occupancy
from nkf.extraction import ExtractionConfig, extract_mesh, mesh_from_grid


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


CELL = 1.1 / 128  # fine cell at resolution 128
GRID_LINE = -0.55 + 87 * CELL  # a fine grid coordinate


def thin_rod(points):
    """A rod 4.3 mm across (an eighth of a coarse cell), along y on a fine grid line: dense sees one line."""
    rod = np.linalg.norm(points[:, [0, 2]] - GRID_LINE, axis=1) - 0.00215
    return np.maximum(rod, np.abs(points[:, 1]) - 0.3)


def thin_slab(points):
    """A slab 4.3 mm thick holding the fine grid plane z = GRID_LINE, off every coarser lattice."""
    slab = np.abs(points[:, 2] - GRID_LINE - 0.001) - 0.00215
    return np.maximum(slab, np.abs(points[:, :2]).max(axis=1) - 0.3)


def rod_points(n=200):
    rng = np.random.default_rng(3)
    angle = rng.uniform(0, 2 * np.pi, n)
    return np.column_stack([GRID_LINE + 0.00215 * np.cos(angle), rng.uniform(-0.3, 0.3, n),
                            GRID_LINE + 0.00215 * np.sin(angle)])


def slab_points(n=400):
    rng = np.random.default_rng(4)
    return np.column_stack([rng.uniform(-0.3, 0.3, (n, 2)), np.full(n, GRID_LINE + 0.001 + 0.00215)])


def sphere_points(n=1000):
    d = np.random.default_rng(1).normal(size=(n, 3))
    return d / np.linalg.norm(d, axis=1, keepdims=True) * 0.3 + np.array([0.05, -0.02, 0.03])


def sign_change_cells(values):
    """(k-1,)^3 bool: the cells of a grid (k,)^3 with corners on both sides of f = 0."""
    k = values.shape[0] - 1
    corners = np.stack([values[i : i + k, j : j + k, m : m + k] < 0 for i in (0, 1) for j in (0, 1) for m in (0, 1)])
    return corners.any(axis=0) & ~corners.all(axis=0)


def corners_of(cells):
    """(k+1,)^3 bool: the grid points that are a corner of one of ``cells`` (k,)^3."""
    k = cells.shape[0]
    out = np.zeros((k + 1,) * 3, dtype=bool)
    for i in (0, 1):
        for j in (0, 1):
            for m in (0, 1):
                out[i : i + k, j : j + k, m : m + k] |= cells
    return out


def assert_same_mesh(a, b):
    assert len(a.faces) > 0
    assert np.array_equal(a.faces, b.faces)
    assert np.allclose(a.vertices, b.vertices, atol=1e-7)


@pytest.mark.parametrize("field,hints", [(thin_rod, rod_points()), (thin_slab, slab_points()),
                                         (thin_plate_and_rod, thin_surface_points())])
def test_thin_parts_with_input_points_give_the_dense_mesh(field, hints):
    dense = extract_mesh(field, ExtractionConfig(resolution=128, coarse_to_fine=False))
    fine = extract_mesh(field, ExtractionConfig(resolution=128), hint_points=hints)
    assert_same_mesh(fine.mesh, dense.mesh)
    assert fine.evaluations < 0.05 * dense.evaluations


def test_every_cell_with_a_sign_change_has_evaluated_corners():
    evaluated = []

    def wavy(points):
        evaluated.append(np.rint((points + 0.55) / CELL).astype(int))
        return sphere_field(points) + 0.03 * np.sin(40 * points[:, 0]) * np.cos(30 * points[:, 1])

    out = extract_mesh(wavy, ExtractionConfig(resolution=128), hint_points=sphere_points(200))
    index = np.concatenate(evaluated)
    known = np.zeros(out.values.shape, dtype=bool)
    known[index[:, 0], index[:, 1], index[:, 2]] = True
    assert len(index) == out.evaluations == known.sum() == sum(out.evaluations_per_level)  # no point twice
    crossing = sign_change_cells(out.values)
    assert crossing.sum() > 10_000
    assert known[corners_of(crossing)].all()


def test_evaluations_stay_near_the_lower_bound_on_a_sphere():
    dense = extract_mesh(sphere_field, ExtractionConfig(resolution=128, coarse_to_fine=False))
    bound = corners_of(sign_change_cells(dense.values)).sum()  # any extraction matching dense evaluates these
    fine = extract_mesh(sphere_field, ExtractionConfig(resolution=128), hint_points=sphere_points())
    assert_same_mesh(fine.mesh, dense.mesh)
    assert fine.evaluations < 1.6 * bound
    assert fine.evaluations_per_level[0] == 17**3  # beyond the points' bounding box the start is twice as coarse


def test_a_void_away_from_the_points_within_their_bounding_box_is_found():
    # 64 mm across, centred on a cell centre of the 8-cell lattice: between its samples, not between the 4-cell ones
    centre = np.full(3, -0.55 + 68 * CELL)

    def ball_with_void(points):
        return np.maximum(sphere_field(points), 0.032 - np.linalg.norm(points - centre, axis=1))

    dense = extract_mesh(ball_with_void, ExtractionConfig(resolution=128, coarse_to_fine=False))
    fine = extract_mesh(ball_with_void, ExtractionConfig(resolution=128), hint_points=sphere_points())
    assert dense.mesh.body_count == 2
    assert_same_mesh(fine.mesh, dense.mesh)


def test_no_sign_change_with_hints_gives_an_empty_mesh():
    out = extract_mesh(lambda p: np.linalg.norm(p, axis=1) + 0.01, ExtractionConfig(resolution=64),
                       hint_points=sphere_points(100))
    assert len(out.mesh.faces) == 0 and (out.values > 0).all()
    assert out.evaluations < 0.2 * 65**3


def test_marching_cubes_on_the_surface_box_equals_the_whole_grid():
    grid = np.ones((40, 40, 40), dtype=np.float32)
    grid[5:9, 6:12, 7:10] = -1.0
    grid[30, 31, 32] = 0.0  # an exact zero far from the inside still makes (degenerate) triangles
    grid[20, 3:5, 15] = -0.5
    rng = np.random.default_rng(0)
    grid[10:25, 10:25, 10:25] = rng.uniform(-1, 1, (15, 15, 15))
    step = 1.1 / 39
    verts, faces, _, _ = measure.marching_cubes(grid, level=0.0, spacing=(step,) * 3)
    whole = trimesh.Trimesh(vertices=verts - 0.55, faces=faces, process=True)
    assert_same_mesh(mesh_from_grid(grid, 39), whole)
