"""A virtual range scanner: input clouds from simulated depth scans of a mesh.

A scan is what a depth camera returns, not a uniform sample of the surface:
each of ``views`` cameras around the object sees only what is not occluded,
depth noise grows with the square of the distance (as with structured light
or time of flight), surfaces seen at a grazing angle are lost, and normals
come from the depth image itself (central differences of the back-projected
pixels, turned towards the camera), so they carry the scan's noise.

A scan is a pure function of (mesh, :class:`ScanSpec`, rng): the cameras and
the noise come from ``rng`` and the depth images from a deterministic
software rasteriser (``data_gen.render.depth_image``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from data_gen.render import ROW_SHIFT, Camera, depth_image


@dataclass(frozen=True)
class ScanSpec:
    """How the virtual scanner sees a shape in the unit frame.

    views:          number of depth images, from cameras at random azimuths and at elevations drawn
                    from ``elevation`` (degrees), all aimed at the origin.
    resolution:     pixels per side of each (square) depth image.
    distance:       distance of each camera from the origin.
    view_angle:     vertical field of view in degrees (52 degrees at distance 2 frame the whole ball around the unit box).
    depth_noise:    standard deviation of the depth error, along the ray, at ``distance``; it scales with
                    (depth / distance)^2.
    max_incidence:  pixels whose surface is seen more obliquely than this (degrees from the normal) are
                    dropped, as are silhouette pixels whose neighbours lie on another surface.
    """

    views: int = 6
    resolution: int = 128
    distance: float = 2.0
    view_angle: float = 52.0
    depth_noise: float = 0.002
    elevation: tuple[float, float] = (-15.0, 60.0)
    max_incidence: float = 80.0

    def __post_init__(self) -> None:
        if not 1 <= self.views <= 64:
            raise ValueError(f"scan views must be between 1 and 64, got {self.views}")
        if not 8 <= self.resolution <= 1024:
            raise ValueError(f"scan resolution must be between 8 and 1024 pixels, got {self.resolution}")
        if not (np.isfinite(self.distance) and self.distance > 0.9):
            raise ValueError(f"scan distance must put the camera outside the unit box (> 0.9), got {self.distance}")
        if not (np.isfinite(self.depth_noise) and self.depth_noise >= 0):
            raise ValueError(f"scan depth_noise must be a finite non-negative std, got {self.depth_noise}")
        lo, hi = self.elevation
        if not -89.0 <= lo <= hi <= 89.0:
            raise ValueError(f"scan elevation must satisfy -89 <= min <= max <= 89, got {self.elevation}")
        if not 0.0 < self.max_incidence < 90.0:
            raise ValueError(f"scan max_incidence must be in (0, 90) degrees, got {self.max_incidence}")
        Camera((0.0, 0.0, self.distance), view_angle=self.view_angle)  # validates the field of view


def cameras(spec: ScanSpec, rng: np.random.Generator) -> list[Camera]:
    """``spec.views`` cameras at random azimuths (evenly spread, randomly turned) and elevations."""
    turn = rng.uniform(0.0, 2 * np.pi)
    azimuths = turn + 2 * np.pi * (np.arange(spec.views) + rng.uniform(-0.3, 0.3, spec.views)) / spec.views
    lo, hi = np.radians(spec.elevation)
    elevations = np.arcsin(rng.uniform(np.sin(lo), np.sin(hi), spec.views))
    out = []
    for az, el in zip(azimuths, elevations):
        direction = np.array([np.sin(az) * np.cos(el), np.sin(el), np.cos(az) * np.cos(el)])
        out.append(Camera(tuple(map(float, spec.distance * direction)), view_angle=spec.view_angle))
    return out


def back_project(depth: np.ndarray, camera: Camera) -> np.ndarray:
    """(r, r, 3) world points of the depth image ``depth`` : (r, r) of ``camera`` (NaN where it is NaN)."""
    r = depth.shape[0]
    right, up, forward = camera.frame()
    t = np.tan(np.radians(camera.view_angle) / 2)
    x = (2 * (np.arange(r) + 0.5) / r - 1) * t
    y = (1 - 2 * (np.arange(r) + 0.5 + ROW_SHIFT) / r) * t
    rays = forward + x[None, :, None] * right + y[:, None, None] * up  # (r, r, 3), unit depth along the axis
    return np.asarray(camera.position) + depth[:, :, None] * rays


def scan_view(depth: np.ndarray, camera: Camera, spec: ScanSpec,
              rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Points (k, 3) and unit normals (k, 3) of one depth image, with depth noise, normals from the noisy
    image, and grazing or silhouette pixels dropped."""
    noisy = depth + rng.normal(size=depth.shape) * spec.depth_noise * (depth / spec.distance) ** 2
    points = back_project(noisy, camera)
    # central differences; a pixel needs all four neighbours on a surface
    du = np.full_like(points, np.nan)
    dv = np.full_like(points, np.nan)
    du[:, 1:-1] = points[:, 2:] - points[:, :-2]
    dv[1:-1, :] = points[:-2, :] - points[2:, :]
    normals = np.cross(du, dv)
    length = np.linalg.norm(normals, axis=2)
    with np.errstate(invalid="ignore", divide="ignore"):
        normals = normals / length[:, :, None]
    to_camera = np.asarray(camera.position) - points
    with np.errstate(invalid="ignore", divide="ignore"):
        to_camera /= np.linalg.norm(to_camera, axis=2, keepdims=True)
    facing = np.einsum("ijk,ijk->ij", normals, to_camera)
    normals = np.where((facing < 0)[:, :, None], -normals, normals)
    # across a depth jump the difference normal lies almost across the ray: a grazing angle, so dropped too
    keep = np.isfinite(facing) & (length > 0) & (np.abs(facing) >= np.cos(np.radians(spec.max_incidence)))
    return points[keep], normals[keep]


def scan(mesh: trimesh.Trimesh, spec: ScanSpec, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """All views of ``mesh``: points (k, 3) float64 and unit normals (k, 3), in view order.

    Raises ValueError when no view sees the surface, and data_gen.render.RenderUnavailable
    without off-screen OpenGL.
    """
    points, normals = [], []
    for camera in cameras(spec, rng):
        depth = depth_image(mesh, camera, spec.resolution)
        p, n = scan_view(depth, camera, spec, rng)
        points.append(p)
        normals.append(n)
    points, normals = np.concatenate(points), np.concatenate(normals)
    if len(points) == 0:
        raise ValueError("the virtual scanner saw no surface from any view")
    return points, normals
