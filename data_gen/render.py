"""Off-screen pictures and depth images of meshes, with pyvista (VTK through EGL, no display).

VTK renders without a display through EGL and Mesa's software rasteriser; on
Debian that needs ``libegl1 libegl-mesa0 libgl1-mesa-dri`` (``make`` installs
them when it runs as root).  Whether it works is probed once per process in a
child process, because a VTK that cannot open a context may take its process
down with it.  Without EGL, :func:`picture` falls back to a matplotlib drawing
with a one-line notice; depth images (the virtual scanner) need EGL and raise
:class:`RenderUnavailable` instead.

Frames: the unit frame of the datasets, +y up, the object's front along +z.
A :class:`Camera` looks from ``position`` at ``focal_point``; ``view_angle`` is
the vertical field of view in degrees and images are square.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import trimesh

EGL_PACKAGES = "libegl1 libegl-mesa0 libgl1-mesa-dri"
SURFACE_RGB = (0.55, 0.65, 0.85)
_BACKEND_ENV = "NKF_RENDER"  # "matplotlib" forces the fallback (for tests and for machines with a broken EGL)
_PROBE = """
import os
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
import numpy as np, pyvista as pv
mesh = pv.PolyData.from_regular_faces(np.eye(3), np.array([[0, 1, 2]]))
plotter = pv.Plotter(off_screen=True, window_size=(8, 8))
plotter.add_mesh(mesh)
plotter.screenshot(return_img=True)
plotter.close()
"""


# VTK's depth rows, as pyvista returns them, sit half a pixel lower than the pixel centres: measured by
# back-projecting depth images of spheres (the radius error is smallest at 0.35-0.5; tests/test_scanner.py)
ROW_SHIFT = 0.5


class RenderUnavailable(RuntimeError):
    """Off-screen OpenGL (pyvista through EGL) cannot run on this machine."""


@dataclass(frozen=True)
class Camera:
    """A pinhole camera: eye ``position``, the point it looks at, the up direction and the
    vertical field of view in degrees."""

    position: tuple[float, float, float]
    focal_point: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    view_angle: float = 30.0

    def __post_init__(self) -> None:
        if not 1.0 <= self.view_angle <= 120.0:
            raise ValueError(f"view_angle must be in [1, 120] degrees, got {self.view_angle}")
        axis = np.subtract(self.focal_point, self.position)
        if not np.isfinite(axis).all() or np.linalg.norm(axis) < 1e-9:
            raise ValueError("camera position and focal point must be finite and distinct")
        if np.linalg.norm(np.cross(axis, self.up)) < 1e-9 * np.linalg.norm(axis) * np.linalg.norm(self.up):
            raise ValueError("camera up direction must not be parallel to the viewing direction")

    def frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, forward): orthonormal (3,) axes of the camera in world coordinates."""
        forward = np.subtract(self.focal_point, self.position).astype(np.float64)
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, self.up)
        right /= np.linalg.norm(right)
        return right, np.cross(right, forward), forward


def orbit_camera(azimuth: float = 30.0, elevation: float = 22.0, radius: float = 0.75,
                 view_angle: float = 30.0, centre: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Camera:
    """A camera on a sphere around ``centre`` that frames a ball of ``radius`` about it.

    azimuth: degrees about +y, from the front (+z) towards +x; elevation: degrees above the xz plane.
    """
    az, el = np.radians(azimuth), np.radians(elevation)
    direction = np.array([np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)])
    distance = radius / np.sin(np.radians(view_angle) / 2)
    up = (0.0, 1.0, 0.0) if abs(direction[1]) < 0.999 else (0.0, 0.0, -1.0)
    centre = np.asarray(centre, dtype=np.float64)
    return Camera(tuple(map(float, centre + distance * direction)), tuple(map(float, centre)), up, view_angle)


def framing_camera(mesh: trimesh.Trimesh, azimuth: float = 30.0, elevation: float = 22.0) -> Camera:
    """An :func:`orbit_camera` aimed at the centre of ``mesh``'s bounding box that shows all of it."""
    low, high = np.asarray(mesh.bounds, dtype=np.float64)
    return orbit_camera(azimuth, elevation, radius=_radius(mesh), centre=tuple((low + high) / 2))


@lru_cache(maxsize=1)
def _probe() -> str | None:
    """None when pyvista renders off-screen here, else why not (one line)."""
    if os.environ.get(_BACKEND_ENV, "").lower() == "matplotlib":
        return f"{_BACKEND_ENV}=matplotlib"
    try:
        import pyvista  # noqa: F401
    except ImportError as exc:
        return f"pyvista is not installed ({exc})"
    env = dict(os.environ, VTK_DEFAULT_OPENGL_WINDOW="vtkEGLRenderWindow")
    try:
        done = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=120)
    except subprocess.TimeoutExpired:
        return "an off-screen test render did not finish in 120 s"
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or [f"exit status {done.returncode}"])[-1]
        return f"no off-screen OpenGL through EGL (install {EGL_PACKAGES}): {last[:200]}"
    return None


def offscreen_reason() -> str | None:
    """None when :func:`render_image` and :func:`depth_image` can run, else the reason they cannot."""
    return _probe()


def _plotter(size: int):
    reason = _probe()
    if reason is not None:
        raise RenderUnavailable(reason)
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista as pv

    return pv.Plotter(off_screen=True, window_size=(int(size), int(size)), lighting="light kit")


def _polydata(mesh: trimesh.Trimesh):
    import pyvista as pv

    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if len(faces) == 0 or not np.isfinite(vertices).all():
        raise ValueError("mesh has no faces or non-finite vertices")
    return pv.PolyData.from_regular_faces(vertices, faces)


def _place(plotter, camera: Camera, near: float, far: float) -> None:
    plotter.camera.position = camera.position
    plotter.camera.focal_point = camera.focal_point
    plotter.camera.up = camera.up
    plotter.camera.view_angle = camera.view_angle
    plotter.camera.clipping_range = (near, far)


def _depth_range(mesh: trimesh.Trimesh, camera: Camera) -> tuple[float, float]:
    """Near and far planes that bracket ``mesh``, for the most depth precision."""
    _, _, forward = camera.frame()
    depths = (np.asarray(mesh.vertices) - np.asarray(camera.position)) @ forward
    near, far = float(depths.min()), float(depths.max())
    span = max(far - near, 1e-3)
    return max(near - 0.05 * span, 1e-3), far + 0.05 * span


def render_image(mesh: trimesh.Trimesh, camera: Camera | None = None, size: int = 400,
                 rgb: tuple[float, float, float] = SURFACE_RGB, background: str | tuple = "white") -> np.ndarray:
    """(size, size, 3) uint8 shaded picture of ``mesh`` on ``background``, through pyvista.

    Raises :class:`RenderUnavailable` without off-screen OpenGL, ValueError for a mesh with no faces.
    """
    camera = camera or framing_camera(mesh)
    plotter = _plotter(size)
    try:
        plotter.set_background(background)
        plotter.add_mesh(_polydata(mesh), color=rgb, smooth_shading=False, specular=0.2)
        _place(plotter, camera, *_depth_range(mesh, camera))
        return np.asarray(plotter.screenshot(return_img=True), dtype=np.uint8)[:, :, :3].copy()
    finally:
        plotter.close()


def depth_image(mesh: trimesh.Trimesh, camera: Camera, resolution: int) -> np.ndarray:
    """(resolution, resolution) float64 depth of the nearest surface along the camera's axis, NaN where
    a pixel sees no surface.  Row 0 is the top of the image, column 0 its left.

    Pixel (i, j) looks along ``forward + x right + y up`` with
    ``x = (2 (j + 0.5) / resolution - 1) t`` and ``y = (1 - 2 (i + 0.5 + ROW_SHIFT) / resolution) t``,
    ``t = tan(view_angle / 2)``, so its surface point is ``position + depth (forward + x right + y up)``
    (``data_gen.scanner.back_project``).
    """
    plotter = _plotter(resolution)
    try:
        plotter.add_mesh(_polydata(mesh), color="white", lighting=False)
        near, far = _depth_range(mesh, camera)
        _place(plotter, camera, near, far)
        plotter.screenshot(return_img=True)  # renders; a plain render() leaves pyvista 'not set up'
        depth = np.asarray(plotter.get_image_depth(fill_value=np.nan), dtype=np.float64)
    finally:
        plotter.close()
    if depth.shape != (resolution, resolution):
        raise RenderUnavailable(f"depth buffer is {depth.shape}, expected {(resolution, resolution)}")
    return -depth  # pyvista gives camera-space z, negative in front of the camera


def _radius(mesh: trimesh.Trimesh) -> float:
    low, high = np.asarray(mesh.bounds, dtype=np.float64)
    return max(float(np.linalg.norm(high - low) / 2), 1e-3)


def _matplotlib_image(mesh: trimesh.Trimesh, camera: Camera, size: int, rgb, background) -> np.ndarray:
    """The fallback: a flat-shaded matplotlib drawing of ``mesh`` as seen from ``camera``'s direction."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    light = np.array([0.35, 0.8, 0.5]) / np.linalg.norm([0.35, 0.8, 0.5])
    direction = -camera.frame()[2]
    elevation = float(np.degrees(np.arcsin(np.clip(direction[1], -1, 1))))
    azimuth = float(np.degrees(np.arctan2(direction[0], direction[2])))
    fig = plt.figure(figsize=(size / 100, size / 100), dpi=100, facecolor=background)
    ax = fig.add_axes((0, 0, 1, 1), projection="3d", facecolor=background)
    # plot axes (z, x, y): world +y is up on the page; matplotlib's azimuth is measured from its x (our z)
    # small faces keep matplotlib's per-face depth sorting from drawing far faces over near ones
    vertices, faces = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, max_edge=0.08 * _radius(mesh))
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    tri = mesh.vertices[mesh.faces][:, :, [2, 0, 1]]
    shade = 0.35 + 0.65 * np.clip(mesh.face_normals @ light, 0.0, 1.0)
    colours = np.stack([rgb[0] * shade, rgb[1] * shade, rgb[2] * shade, np.ones_like(shade)], axis=1)
    ax.add_collection3d(Poly3DCollection(tri, facecolors=colours, edgecolor="none"))
    centre, radius = mesh.bounds.mean(axis=0)[[2, 0, 1]], _radius(mesh)
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
        setter(c - radius, c + radius)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=elevation, azim=azimuth)
    ax.set_axis_off()
    fig.canvas.draw()
    image = np.asarray(fig.canvas.buffer_rgba())[:, :, :3].copy()
    plt.close(fig)
    return image


_NOTICE_SHOWN = False


def picture(mesh: trimesh.Trimesh, camera: Camera | None = None, size: int = 400,
            rgb: tuple[float, float, float] = SURFACE_RGB, background: str | tuple = "white") -> tuple[np.ndarray, str]:
    """(image (size, size, 3) uint8, backend): pyvista when off-screen OpenGL works, else matplotlib,
    with a one-line notice on stderr the first time."""
    global _NOTICE_SHOWN
    camera = camera or framing_camera(mesh)
    reason = _probe()
    if reason is None:
        return render_image(mesh, camera, size, rgb, background), "pyvista"
    if not _NOTICE_SHOWN:
        print(f"nkf-bench: notice: drawing with matplotlib instead of pyvista: {reason}", file=sys.stderr)
        _NOTICE_SHOWN = True
    return _matplotlib_image(mesh, camera, size, rgb, background), "matplotlib"


def png_bytes(image: np.ndarray) -> bytes:
    """``image`` (h, w, 3) uint8 encoded as PNG."""
    import io

    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8)).save(buffer, format="PNG", optimize=True)
    return buffer.getvalue()


def write_png(image: np.ndarray, path: Path) -> Path:
    """Write ``image`` to ``path`` atomically (a reader never sees half a file)."""
    from data_gen.files import atomic_path

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        tmp.write_bytes(png_bytes(image))
    return path
