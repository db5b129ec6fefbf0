import numpy as np
import trimesh

from data_gen.sampling import sample_surface


def _cloud(tmp_path, n=400, scale=10.0, offset=(5.0, -3.0, 2.0)):
    """A sphere cloud in its own units (radius 3.5 at an offset), as XYZ+normals text."""
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.35 * scale)
    sphere.apply_translation(offset)
    s = sample_surface(sphere, n, np.random.default_rng(0))
    path = tmp_path / "scan.xyz"
    np.savetxt(path, np.column_stack([s.points, s.normals]))
    return path, sphere


def test_reconstruct_maps_back_to_input_units(cli, tmp_path):
    path, sphere = _cloud(tmp_path)
    out = tmp_path / "mesh.ply"
    result = cli("reconstruct", str(path), "-o", str(out), "--method", "spsr")
    assert result.returncode == 0, result.stderr
    mesh = trimesh.load(out)
    np.testing.assert_allclose(mesh.bounds, sphere.bounds, atol=0.15)
    out2 = tmp_path / "ns.obj"
    assert cli("reconstruct", str(path), "-o", str(out2), "--method", "ns", "--resolution", "32").returncode == 0
    assert abs(trimesh.load(out2).volume - sphere.volume) / sphere.volume < 0.1


def test_ply_point_cloud_with_normals(cli, tmp_path):
    _, sphere = _cloud(tmp_path)
    s = sample_surface(sphere, 300, np.random.default_rng(1))
    cloud = trimesh.PointCloud(s.points)
    ply = tmp_path / "cloud.ply"
    header = "ply\nformat ascii 1.0\nelement vertex 300\nproperty float x\nproperty float y\nproperty float z\n" \
             "property float nx\nproperty float ny\nproperty float nz\nend_header\n"
    ply.write_text(header + "\n".join(" ".join(f"{v:.6f}" for v in row)
                                      for row in np.column_stack([cloud.vertices, s.normals])) + "\n")
    assert cli("reconstruct", str(ply), "-o", str(tmp_path / "o.ply"), "--method", "spsr").returncode == 0


def _error(result, fragment):
    assert result.returncode != 0 and fragment in result.stderr and "Traceback" not in result.stderr, result.stderr


def test_bad_inputs(cli, tmp_path):
    out = tmp_path / "out.ply"
    _error(cli("reconstruct", str(tmp_path / "missing.xyz"), "-o", str(out)), "no such file")
    zero = tmp_path / "zero.xyz"
    np.savetxt(zero, np.column_stack([np.random.rand(50, 3), np.zeros((50, 3))]))
    _error(cli("reconstruct", str(zero), "-o", str(out)), "zero length")
    nan = tmp_path / "nan.xyz"
    data = np.column_stack([np.random.rand(50, 3), np.tile([0, 0, 1.0], (50, 1))])
    data[4, 1] = np.nan
    np.savetxt(nan, data)
    _error(cli("reconstruct", str(nan), "-o", str(out)), "NaN or inf")
    few = tmp_path / "few.xyz"
    np.savetxt(few, data[:3] * 0 + 1)
    _error(cli("reconstruct", str(few), "-o", str(out)), "at least 8")
    cols = tmp_path / "cols.xyz"
    np.savetxt(cols, np.random.rand(20, 4))
    _error(cli("reconstruct", str(cols), "-o", str(out)), "need 3 columns (x y z) or 6")
    line = tmp_path / "line.xyz"
    np.savetxt(line, np.outer(np.linspace(0, 1, 30), [1, 2, 3]))
    _error(cli("reconstruct", str(line), "-o", str(out)), "line.xyz: normals could not be estimated")
    garbage = tmp_path / "garbage.ply"
    garbage.write_bytes(b"\x00\x01garbage")
    _error(cli("reconstruct", str(garbage), "-o", str(out)), "garbage.ply")
    path, _ = _cloud(tmp_path)
    _error(cli("reconstruct", str(path), "-o", str(tmp_path / "nodir" / "m.ply")), "cannot write there")
    _error(cli("reconstruct", str(path), "-o", str(out), "--method", "nkf", "--checkpoint", str(tmp_path / "no.pt")),
           "checkpoint")
    assert not out.exists() and not list(tmp_path.glob(".out.ply*"))


def test_binary_ply_clouds_with_extra_properties_and_ply_meshes(tmp_path):
    """A scanner's binary PLY (double coordinates, float normals, colour and confidence, any property
    order) reads by property name; a PLY with faces is a mesh and is sampled."""
    import pytest
    from plyfile import PlyData, PlyElement

    from benchmarks.reconstruct import read_cloud
    from nkf.interface import InputError

    rng = np.random.default_rng(1)
    points = rng.normal(size=(50, 3))
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    dtype = [("red", "u1"), ("nx", "f4"), ("ny", "f4"), ("nz", "f4"), ("x", "f8"), ("y", "f8"), ("z", "f8"),
             ("confidence", "f4")]
    vertex = np.empty(50, dtype=dtype)
    vertex["red"], vertex["confidence"] = 200, 0.5
    for i, k in enumerate("xyz"):
        vertex[k], vertex["n" + k] = points[:, i], normals[:, i]
    scan = tmp_path / "scan.ply"
    PlyData([PlyElement.describe(vertex, "vertex")], byte_order="<").write(str(scan))
    got_points, got_normals = read_cloud(scan)
    np.testing.assert_array_equal(got_points, points)
    np.testing.assert_allclose(got_normals, normals, atol=1e-6)
    # the same cloud without normals is refused by name
    bare = tmp_path / "bare.ply"
    from numpy.lib.recfunctions import repack_fields

    PlyData([PlyElement.describe(repack_fields(vertex[["x", "y", "z", "red"]]), "vertex")]).write(str(bare))
    got_points, got_normals = read_cloud(bare)
    assert got_normals is None
    np.testing.assert_array_equal(got_points, points)
    box = tmp_path / "box.ply"
    trimesh.creation.box(extents=(2, 2, 2)).export(box)
    got_points, got_normals = read_cloud(box, mesh_samples=200)
    assert got_points.shape == (200, 3) and np.allclose(np.abs(got_points).max(axis=1), 1)
    np.testing.assert_allclose(np.abs(got_normals).sum(axis=1), 1)  # axis-aligned face normals


def test_a_cloud_without_normals_is_reconstructed_with_estimated_ones(cli, tmp_path):
    """`reconstruct` on a PLY of bare positions: normals estimated, turned outward, a notice on stderr."""
    path, sphere = _cloud(tmp_path, n=1500)
    bare = tmp_path / "bare.ply"
    trimesh.PointCloud(np.loadtxt(path)[:, :3]).export(bare)
    out = tmp_path / "bare_mesh.ply"
    result = cli("reconstruct", str(bare), "-o", str(out), "--method", "ns", "--resolution", "32")
    assert result.returncode == 0, result.stderr
    assert "has no normals: estimated them" in result.stderr
    mesh = trimesh.load(out)
    # outward normals give the ball itself; inward ones would give the box minus the ball, or nothing
    assert abs(mesh.volume - sphere.volume) / sphere.volume < 0.1
