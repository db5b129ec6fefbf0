"""Native calls: meshes are cleaned before pymeshlab / libigl see them, and a crash fails the call, not the run."""

import os
import signal
from pathlib import Path

import numpy as np
import pytest
import trimesh

from baselines.spsr import ScreenedPoisson
from benchmarks import viewer
from data_gen import meshlab, occupancy
from data_gen.meshclean import MeshError, clean_mesh
from data_gen.native import NativeCrash, isolated
from nkf.extraction import mesh_from_grid
from nkf.interface import ReconstructionError

# a marching-cubes mesh (4585 vertices, 8905 faces, 8 faces with a repeated index) on which
# pymeshlab 2025.7's quadric decimation to 4000 faces segfaults
CRASH_MESH = Path(__file__).parent / "data" / "pymeshlab_decimation_crash.npz"


def _segfault() -> None:
    os.kill(os.getpid(), signal.SIGSEGV)


def _raise_key_error(key: str) -> None:
    raise KeyError(key)


class _Unpicklable(Exception):
    def __init__(self, handle):
        super().__init__("holds a handle")
        self.handle = handle

    def __reduce__(self):
        raise TypeError("cannot pickle")


def _raise_unpicklable() -> None:
    raise _Unpicklable(object())


def _naive_bad_faces(vertices: np.ndarray, faces: np.ndarray) -> set[int]:
    """Indices of faces clean_mesh must drop, by a plain loop over the rules."""
    bad, seen = set(), set()
    for i, face in enumerate(faces.tolist()):
        if min(face) < 0 or max(face) >= len(vertices) or not np.isfinite(vertices[face]).all() or len(set(face)) < 3:
            bad.add(i)
    survivors = [f for i, f in enumerate(faces.tolist()) if i not in bad]
    extent = np.ptp(vertices[np.unique(survivors)], axis=0).max()
    for i, face in enumerate(faces.tolist()):
        if i in bad:
            continue
        a, b, c = vertices[face]
        if np.linalg.norm(np.cross(b - a, c - a)) <= 1e-12 * extent**2:
            bad.add(i)
            continue
        key = frozenset(face)
        if key in seen:
            bad.add(i)
        seen.add(key)
    return bad


def test_clean_mesh_drops_exactly_the_bad_faces_and_unused_vertices():
    rng = np.random.default_rng(0)
    vertices = rng.normal(size=(40, 3))
    vertices[3] = np.nan
    vertices[7] = vertices[8]  # coincident: a face on 7, 8, x has zero area
    faces = rng.integers(0, 40, size=(120, 3))
    faces = np.vstack([faces, faces[:5], faces[5:8, ::-1], [[0, 1, 41], [-1, 2, 3], [7, 8, 9], [4, 4, 5]]])
    expected_bad = _naive_bad_faces(vertices, faces)
    clean = clean_mesh(vertices, faces)
    kept = [f for i, f in enumerate(faces.tolist()) if i not in expected_bad]
    assert len(clean.faces) == len(kept) and sum(clean.removed.get(k, 0) for k in
                                                 ("index out of range", "non-finite vertex", "repeated index",
                                                  "zero area", "duplicate")) == len(expected_bad)
    np.testing.assert_array_equal(clean.vertices[clean.faces], vertices[np.array(kept)])
    assert np.isfinite(clean.vertices).all()
    assert len(np.unique(clean.faces)) == len(clean.vertices)  # every vertex is used
    assert clean.vertices.flags.c_contiguous and clean.faces.dtype == np.int64


def test_clean_mesh_rejects_shapes_and_empty_results():
    with pytest.raises(MeshError, match="vertices must have shape"):
        clean_mesh(np.zeros((4, 2)), np.zeros((1, 3), int))
    with pytest.raises(MeshError, match="faces must have shape"):
        clean_mesh(np.zeros((4, 3)), np.zeros((2, 4), int))
    with pytest.raises(MeshError, match="my.ply: no usable faces"):
        clean_mesh(np.zeros((4, 3)), np.array([[0, 1, 2]]), "my.ply")
    assert len(clean_mesh(np.zeros((4, 3)), np.array([[0, 1, 2]]), allow_empty=True).faces) == 0


def test_the_crash_mesh_goes_through_the_report_decimation():
    data = np.load(CRASH_MESH)
    mesh = trimesh.Trimesh(data["v"], data["f"], process=False)
    clean = clean_mesh(mesh.vertices, mesh.faces)
    assert clean.removed  # the fixture still holds the faces that crash pymeshlab
    small = viewer.decimate(mesh, int(data["m"]))
    assert 0 < len(small.faces) <= int(data["m"])
    assert np.isfinite(small.vertices).all() and small.faces.max() < len(small.vertices)
    # the figure of the report path embeds it, with no "no preview" caption
    html = viewer.viewer_figure([("ground truth", mesh)], "crash", max_faces=int(data["m"]))
    assert "no preview" not in html and '"empty":false' in html


def test_a_native_crash_becomes_an_error_and_the_next_call_works():
    with pytest.raises(NativeCrash, match=r"segfaulting call: .*signal 11 \(SIGSEGV\)"):
        isolated(_segfault, what="segfaulting call")
    assert isolated(np.add, np.arange(3), 1, what="after the crash").tolist() == [1, 2, 3]


def test_isolated_returns_results_and_reraises_exceptions():
    big = np.random.default_rng(1).normal(size=(200_000, 3))
    np.testing.assert_array_equal(isolated(np.copy, big, what="copy"), big)
    with pytest.raises(KeyError, match="missing"):
        isolated(_raise_key_error, "missing", what="lookup")
    with pytest.raises(RuntimeError, match="_Unpicklable: holds a handle"):
        isolated(_raise_unpicklable, what="unpicklable")


def test_a_crash_in_the_report_decimation_leaves_a_captioned_empty_view(monkeypatch):
    def crash(*args):
        return isolated(_segfault, what="pymeshlab quadric decimation")

    monkeypatch.setattr(viewer, "quadric_decimation", crash)
    box = trimesh.creation.icosphere(subdivisions=3)
    html = viewer.viewer_figure([("NKF", box), ("ground truth", None)], "fig", max_faces=100)
    assert "NKF (no preview: the decimation failed)" in html and html.count('"empty":true') == 2


def test_a_crash_in_poisson_is_a_reconstruction_error(monkeypatch):
    import baselines.spsr as spsr

    monkeypatch.setattr(spsr, "screened_poisson", lambda *a: isolated(_segfault, what="pymeshlab screened Poisson"))
    sphere = trimesh.creation.icosphere(subdivisions=2)
    with pytest.raises(ReconstructionError, match="screened poisson: pymeshlab screened Poisson: .*SIGSEGV"):
        ScreenedPoisson().reconstruct(sphere.vertices, sphere.vertex_normals)


def test_poisson_through_the_isolated_call_reconstructs_a_sphere():
    sphere = trimesh.creation.icosphere(subdivisions=3)
    settings = meshlab.PoissonSettings(depth=6, threads=1)
    vertices, faces = meshlab.screened_poisson(0.4 * sphere.vertices, sphere.vertex_normals, settings)
    radius = np.linalg.norm(vertices, axis=1)
    assert len(faces) > 100 and abs(np.median(radius) - 0.4) < 0.01


def test_winding_number_ignores_faces_libigl_cannot_take():
    box = trimesh.creation.box()
    queries = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    reference = occupancy.winding_number(box.vertices, box.faces, queries)
    vertices = np.vstack([box.vertices, [[np.nan, 0, 0]]])
    bad = np.array([[0, 1, 99], [0, 0, 1], [0, 1, len(vertices) - 1]])
    np.testing.assert_allclose(occupancy.winding_number(vertices, np.vstack([box.faces, bad]), queries), reference)
    np.testing.assert_allclose(reference, [1.0, 0.0], atol=1e-9)
    with pytest.raises(ValueError, match="query points"):
        occupancy.winding_number(box.vertices, box.faces, np.array([[np.nan, 0.0, 0.0]]))


def test_a_field_with_nan_fails_loudly_instead_of_meshing_empty():
    values = np.ones((9, 9, 9))
    values[4, 4, 4] = -1.0
    assert len(mesh_from_grid(values, 8).faces) > 0
    values[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite at 1 of 729"):
        mesh_from_grid(values, 8)


def test_a_shape_that_kills_its_worker_fails_alone_and_the_build_goes_on(tmp_path, monkeypatch):
    from data_gen.categories import GENERATORS
    from data_gen.dataset import DatasetConfig, SplitCounts, build_dataset
    from data_gen.shapefiles import SampleConfig

    def crashing_chair(rng):
        _segfault()

    monkeypatch.setitem(GENERATORS, "chair", crashing_chair)
    config = DatasetConfig(categories=("chair", "table"), objects=SplitCounts(1, 0, 1), rooms=SplitCounts(),
                           samples=SampleConfig(n_surface=500, n_uniform=500, n_near=500))
    summary = build_dataset(tmp_path / "d", config, workers=2)
    assert summary.built == 2  # both tables
    assert len(summary.failures) == 2 and all("worker process crashed" in f for f in summary.failures)
    assert all("chair/" in f for f in summary.failures)
    chairs = tmp_path / "d" / "chair"
    assert not chairs.exists() or not any(p.name.startswith(".") for p in chairs.iterdir())
    assert sorted(p.name for p in (tmp_path / "d" / "table").iterdir() if p.is_dir()) == ["test_00000", "train_00000"]
