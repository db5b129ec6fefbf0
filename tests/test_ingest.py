from pathlib import Path

import numpy as np
import pytest
import trimesh

from data_gen.ingest import IngestError, ingest

SHARED = Path(__file__).resolve().parents[2] / "shared" / "meshes"


def _write(mesh: trimesh.Trimesh, path: Path) -> Path:
    mesh.export(path)
    return path


def test_closed_mesh_is_kept(tmp_path):
    box = trimesh.creation.box(extents=(2.0, 1.0, 0.5))
    result = ingest(_write(box, tmp_path / "box.obj"))
    assert result.repairs == ()
    assert np.isclose(result.mesh.volume, 2.0 * 1.0 * 0.5 / 8.0)  # scaled by 1/2
    # the recorded normalisation maps the unit-frame mesh back onto the source placement
    back = result.normalisation.invert(np.asarray(result.mesh.vertices))
    np.testing.assert_allclose(back.min(axis=0), box.vertices.min(axis=0), atol=1e-5)
    np.testing.assert_allclose(back.max(axis=0), box.vertices.max(axis=0), atol=1e-5)


def test_open_mesh_is_rebuilt_watertight(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    keep = sphere.triangles_center[:, 2] < 0.8  # cut a hole in the top
    holed = trimesh.Trimesh(sphere.vertices, sphere.faces[keep])
    assert not holed.is_watertight
    result = ingest(_write(holed, tmp_path / "holed.ply"), resolution=64)
    assert result.mesh.is_watertight
    assert any("winding-number" in r and "open" in r for r in result.repairs)
    # the hole is closed by the winding number: volume close to the sphere's (unit frame: radius 0.5)
    assert abs(result.mesh.volume - 4 / 3 * np.pi * 0.5**3) < 0.06


def test_overlapping_closed_bodies_are_merged(tmp_path):
    a = trimesh.creation.box(extents=(1, 1, 1))
    b = trimesh.creation.box(extents=(1, 1, 1))
    b.apply_translation((0.5, 0, 0))
    result = ingest(_write(trimesh.util.concatenate([a, b]), tmp_path / "two.stl"))
    assert any("merged 2" in r for r in result.repairs)
    assert np.isclose(result.mesh.volume, 1.5 / 1.5**3, rtol=1e-4)


def test_inside_out_mesh_is_flipped(tmp_path):
    box = trimesh.creation.box(extents=(1, 1, 1))
    box.invert()
    result = ingest(_write(box, tmp_path / "inverted.off"))
    assert result.mesh.volume > 0


def test_unreadable_file(tmp_path):
    bad = tmp_path / "garbage.ply"
    bad.write_bytes(b"this is not a ply file\n\x00\x01")
    with pytest.raises(IngestError, match="garbage.ply"):
        ingest(bad)


def test_mesh_without_area(tmp_path):
    path = tmp_path / "flat.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n")
    with pytest.raises(IngestError, match="flat.obj: .*(no surface area|no triangles|no usable faces)"):
        ingest(path)


def test_nan_vertices(tmp_path):
    path = tmp_path / "nan.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n")
    with pytest.raises(IngestError, match="nan.obj"):
        ingest(path)


@pytest.mark.skipif(not SHARED.is_dir(), reason="the shared real meshes are not next to this checkout")
@pytest.mark.parametrize("name,repaired", [("cow.obj", False), ("fandisk.obj", False),
                                           ("stanford-bunny.obj", True), ("teapot.obj", True)])
def test_real_meshes(name, repaired):
    result = ingest(SHARED / name, resolution=96)
    mesh = result.mesh
    assert mesh.is_watertight and mesh.volume > 0.01
    assert np.isclose(np.ptp(mesh.vertices, axis=0).max(), 1.0)
    assert bool(result.repairs) == repaired
