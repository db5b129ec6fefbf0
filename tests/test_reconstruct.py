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
    np.savetxt(cols, np.random.rand(20, 3))
    _error(cli("reconstruct", str(cols), "-o", str(out)), "need 6 columns")
    bare = tmp_path / "bare.ply"
    trimesh.PointCloud(np.random.rand(30, 3)).export(bare)
    _error(cli("reconstruct", str(bare), "-o", str(out)), "no normals")
    garbage = tmp_path / "garbage.ply"
    garbage.write_bytes(b"\x00\x01garbage")
    _error(cli("reconstruct", str(garbage), "-o", str(out)), "garbage.ply")
    path, _ = _cloud(tmp_path)
    _error(cli("reconstruct", str(path), "-o", str(tmp_path / "nodir" / "m.ply")), "cannot write there")
    _error(cli("reconstruct", str(path), "-o", str(out), "--method", "nkf", "--checkpoint", str(tmp_path / "no.pt")),
           "checkpoint")
    assert not out.exists() and not list(tmp_path.glob(".out.ply*"))
