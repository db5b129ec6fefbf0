"""Off-screen pictures and depth images (data_gen.render), the `render` command and the dataset preview."""
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from data_gen import render
from data_gen.render import Camera, depth_image, orbit_camera, picture

needs_egl = pytest.mark.skipif(render.offscreen_reason() is not None,
                               reason=f"no off-screen OpenGL: {render.offscreen_reason()}")


@needs_egl
def test_depth_image_puts_a_box_face_where_the_camera_model_says():
    box = trimesh.creation.box((0.2, 0.2, 0.2))
    box.apply_translation((0.3, 0.25, 0.0))  # right of and above the axis
    camera = Camera((0.0, 0.0, 2.0), view_angle=40.0)
    r = 64
    depth = depth_image(box, camera, r)
    rows, cols = np.nonzero(np.isfinite(depth))
    assert rows.max() < r / 2 and cols.min() > r / 2  # top right of the image
    from data_gen.scanner import back_project
    points = back_project(depth, camera)[rows, cols]
    low, high = box.bounds
    assert (points >= low - 4e-3).all() and (points <= high + 4e-3).all()  # within a fifth of a pixel
    front = np.abs(points[:, 2] - 0.1) < 1e-3
    assert front.mean() > 0.7  # most pixels see the front face z = 0.1, the rest its left and bottom sides
    np.testing.assert_array_equal(depth, depth_image(box, camera, r))  # deterministic


@needs_egl
def test_picture_frames_the_mesh_and_is_not_blank():
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.3)
    mesh.apply_translation((2.0, -1.0, 0.5))  # far from the origin: the camera follows it
    image, backend = picture(mesh, size=80)
    assert backend == "pyvista" and image.shape == (80, 80, 3) and image.dtype == np.uint8
    covered = image.min(axis=2) < 240
    assert 0.2 < covered.mean() < 0.9
    rows, cols = np.nonzero(covered)
    assert abs(rows.mean() - 40) < 8 and abs(cols.mean() - 40) < 8  # centred


def test_matplotlib_fallback_says_so_once(monkeypatch, capsys):
    monkeypatch.setattr(render, "_probe", lambda: "no EGL here")
    monkeypatch.setattr(render, "_NOTICE_SHOWN", False)
    mesh = trimesh.creation.box((0.5, 0.5, 0.5))
    image, backend = picture(mesh, size=60)
    picture(mesh, size=60)
    assert backend == "matplotlib" and image.shape == (60, 60, 3)
    assert (image.min(axis=2) < 240).mean() > 0.05
    err = capsys.readouterr().err
    assert err.count("notice") == 1 and "no EGL here" in err
    with pytest.raises(render.RenderUnavailable, match="no EGL here"):
        depth_image(mesh, orbit_camera(), 16)


def test_camera_rejects_degenerate_setups():
    with pytest.raises(ValueError, match="distinct"):
        Camera((0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="parallel"):
        Camera((0.0, 2.0, 0.0))  # looking straight down with +y up
    with pytest.raises(ValueError, match="view_angle"):
        Camera((0.0, 0.0, 2.0), view_angle=0.0)
    top = orbit_camera(elevation=90.0)  # straight above: a different up vector
    assert np.allclose(top.frame()[2], (0.0, -1.0, 0.0))


def test_render_command_writes_a_png_and_refuses_bad_files(tmp_path, capsys):
    from benchmarks.cli import main

    mesh = tmp_path / "box.ply"
    trimesh.creation.box((1.0, 0.5, 0.3)).export(mesh)
    out = tmp_path / "box.png"
    done = subprocess.run([sys.executable, "-m", "benchmarks.cli", "render", str(mesh), "-o", str(out),
                           "--size", "50"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    from PIL import Image
    assert Image.open(out).size == (50, 50)
    bad = tmp_path / "bad.ply"
    bad.write_text("not a mesh")
    assert main(["render", str(bad), "-o", str(tmp_path / "bad.png")]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "bad.png").exists()
    assert main(["render", str(tmp_path / "missing.ply"), "-o", str(out)]) == 2
    with pytest.raises(SystemExit) as exit_:
        main(["render", str(mesh), "-o", str(tmp_path / "x.jpg")])
    assert exit_.value.code == 2
