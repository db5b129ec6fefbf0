"""The virtual range scanner (data_gen.scanner) and scanned inputs."""
import dataclasses

import numpy as np
import pytest
import trimesh

from data_gen import render
from data_gen.inputs import InputSpec, shape_input, spec_key
from data_gen.scanner import ScanSpec, back_project, cameras, scan, scan_view

needs_egl = pytest.mark.skipif(render.offscreen_reason() is not None,
                               reason=f"no off-screen OpenGL: {render.offscreen_reason()}")


@needs_egl
def test_scan_of_a_sphere_lies_on_it_with_radial_normals():
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.4)
    spec = ScanSpec(views=3, resolution=48, depth_noise=0.0)
    points, normals = scan(sphere, spec, np.random.default_rng(0))
    radius = np.linalg.norm(points, axis=1)
    assert len(points) > 500
    assert np.abs(radius - 0.4).mean() < 0.004  # a tenth of a pixel (0.04 here): the pixel model matches VTK's
    assert np.abs(radius - 0.4).max() < 0.01
    radial = points / radius[:, None]
    assert np.quantile((normals * radial).sum(axis=1), 0.05) > 0.97  # outward, from the depth images alone
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-9)


@needs_egl
def test_scanner_sees_no_occluded_surface_and_adds_depth_noise():
    # two boxes on the z axis, seen from +z: the back one is hidden behind the front one
    front = trimesh.creation.box((0.4, 0.4, 0.1))
    front.apply_translation((0.0, 0.0, 0.3))
    back = trimesh.creation.box((0.2, 0.2, 0.1))
    back.apply_translation((0.0, 0.0, -0.3))
    scene = trimesh.util.concatenate([front, back])
    spec = ScanSpec(resolution=64, depth_noise=0.0)
    camera = render.Camera((0.0, 0.0, spec.distance), view_angle=spec.view_angle)
    depth = render.depth_image(scene, camera, spec.resolution)
    points, normals = scan_view(depth, camera, spec, np.random.default_rng(3))
    assert len(points) > 100 and (points[:, 2] > 0.2).all()  # the front box only
    assert (normals[:, 2] > 0.99).mean() > 0.9  # its front face, facing the camera
    noisy, _ = scan_view(depth, camera, dataclasses.replace(spec, depth_noise=0.01), np.random.default_rng(3))
    assert 0.002 < np.abs(noisy[:, 2].mean() - 0.35) + np.std(noisy[:, 2]) < 0.05
    views = cameras(ScanSpec(views=5), np.random.default_rng(0))
    assert all(np.linalg.norm(c.position) == pytest.approx(2.0) for c in views)


def test_back_projection_inverts_the_pixel_model():
    camera = render.Camera((0.0, 0.0, 2.0), view_angle=90.0)
    depth = np.full((2, 2), 1.0)
    points = back_project(depth, camera)
    # tan(45 deg) = 1: pixel centres at x = +-0.5 on the plane one unit in front (z = 1); rows shifted by
    # render.ROW_SHIFT pixels (each pixel is 1 unit tall there)
    np.testing.assert_allclose(points[0, 0], (-0.5, 0.5 - render.ROW_SHIFT, 1.0))
    np.testing.assert_allclose(points[1, 1], (0.5, -0.5 - render.ROW_SHIFT, 1.0))


@needs_egl
def test_scanned_input_is_a_pure_function_of_shape_spec_and_seed():
    mesh = trimesh.creation.box((0.6, 0.3, 0.2))
    surface, face = trimesh.sample.sample_surface(mesh, 2000, seed=np.random.default_rng(0))
    spec = InputSpec(300, scan=ScanSpec(views=2, resolution=32))
    a = shape_input(surface, mesh.face_normals[face], "box/test_0", spec, mesh)
    b = shape_input(surface, mesh.face_normals[face], "box/test_0", spec, mesh)
    c = shape_input(surface, mesh.face_normals[face], "box/test_1", spec, mesh)
    assert a.points.shape == (300, 3)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.normals, b.normals)
    assert not np.array_equal(a.points, c.points)
    with pytest.raises(ValueError, match="mesh"):
        shape_input(surface, mesh.face_normals[face], "box/test_0", spec)


def test_scan_spec_validation_and_keys():
    for bad in ({"views": 0}, {"resolution": 4}, {"distance": 0.5}, {"depth_noise": -1.0},
                {"elevation": (30.0, 10.0)}, {"max_incidence": 90.0}, {"view_angle": 0.5}):
        with pytest.raises(ValueError):
            ScanSpec(**bad)
    with pytest.raises(ValueError, match="partial"):
        InputSpec(scan=ScanSpec(), partial=True)
    assert "scan" not in spec_key(InputSpec())  # rows stored before scans keep their keys
    assert spec_key(InputSpec(scan=ScanSpec(views=3)))["scan"]["views"] == 3
