"""Solid-modelling primitives on top of manifold3d.

Every shape generator builds its object from these parts and joins them with
:func:`union`; the data stage writes what :func:`finish` makes of it: unit
frame, any edge or point where parts merely touch filled, and verified to
load as a closed solid (see "merge safety" below).  Each boolean call makes
manifold3d evaluate everything built so far and costs about a millisecond per
part: cut detail out of a body rather than adding many small parts, and join
once at the end.  Lengths are in arbitrary units; :func:`normalise` maps the
result into the unit frame afterwards.  Convention: +y is up, objects face +z.
"""

from __future__ import annotations

from collections.abc import Sequence

import manifold3d as m3
import numpy as np
import trimesh

Vec3 = Sequence[float]


class CSGError(RuntimeError):
    """A boolean operation produced an empty or invalid solid."""


def box(size: Vec3, center: Vec3 = (0.0, 0.0, 0.0)) -> m3.Manifold:
    """Axis-aligned box with side lengths ``size`` centred at ``center``."""
    return m3.Manifold.cube(tuple(float(s) for s in size), True).translate(tuple(center))


def box_between(x0: float, x1: float, y0: float, y1: float, z0: float, z1: float) -> m3.Manifold:
    """Axis-aligned box from its extents along each axis."""
    return box((x1 - x0, y1 - y0, z1 - z0), ((x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2))


def trim_below(solid: m3.Manifold, y: float = 0.0) -> m3.Manifold:
    """Cut away everything below height ``y`` (splayed legs and tilted rods dip under the floor)."""
    if solid.bounding_box()[1] >= y:
        return solid
    return solid.trim_by_plane((0.0, 1.0, 0.0), y)


def sphere(center: Vec3, radius: float, segments: int = 24) -> m3.Manifold:
    """Sphere of ``radius`` at ``center``."""
    return m3.Manifold.sphere(float(radius), segments).translate(tuple(center))


def ellipsoid(center: Vec3, radii: Vec3, segments: int = 24) -> m3.Manifold:
    """Axis-aligned ellipsoid with semi-axes ``radii``."""
    return m3.Manifold.sphere(1.0, segments).scale(tuple(radii)).translate(tuple(center))


def _frame_from_axis(axis: np.ndarray) -> np.ndarray:
    """(3, 3) rotation whose third column is the unit vector ``axis``."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


def rod(a: Vec3, b: Vec3, radius: float, radius_b: float | None = None, segments: int = 16) -> m3.Manifold:
    """Cylinder (or truncated cone) from point ``a`` to point ``b``.

    ``radius`` is the radius at ``a``; ``radius_b`` (default: the same) at ``b``.
    """
    a_ = np.asarray(a, dtype=float)
    b_ = np.asarray(b, dtype=float)
    length = float(np.linalg.norm(b_ - a_))
    if length <= 0:
        raise CSGError("rod endpoints coincide")
    r_b = radius if radius_b is None else radius_b
    cyl = m3.Manifold.cylinder(length, float(radius), float(r_b), segments, False)
    rot = _frame_from_axis(b_ - a_)
    return cyl.transform(np.concatenate([rot, a_[:, None]], axis=1))


def capsule(a: Vec3, b: Vec3, radius: float, segments: int = 16) -> m3.Manifold:
    """Rod with hemispherical caps: the convex hull of two spheres."""
    return m3.Manifold.batch_hull([sphere(a, radius, segments), sphere(b, radius, segments)])


def hull(parts: Sequence[m3.Manifold]) -> m3.Manifold:
    """Convex hull of several solids (useful for fuselages, hulls, car bodies)."""
    return m3.Manifold.batch_hull(list(parts))


def hull_points(points: np.ndarray) -> m3.Manifold:
    """Convex hull of ``points`` : (n, 3) float."""
    return m3.Manifold.hull_points(np.asarray(points, dtype=np.float64))


def _ccw(polygon: np.ndarray) -> np.ndarray:
    """Return ``polygon`` : (n, 2) in counter-clockwise order (manifold3d drops clockwise ones)."""
    x, y = polygon[:, 0], polygon[:, 1]
    signed_area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    return polygon if signed_area > 0 else polygon[::-1]


def extrude_xy(polygon: np.ndarray, depth: float, z0: float = 0.0) -> m3.Manifold:
    """Extrude a simple polygon ``polygon`` : (n, 2) in the xy-plane along +z from ``z0``."""
    section = m3.CrossSection([_ccw(np.asarray(polygon, dtype=np.float64))])
    if section.is_empty():
        raise CSGError("extrusion profile is empty")
    return section.extrude(float(depth)).translate((0.0, 0.0, float(z0)))


def extrude_side(polygon: np.ndarray, width: float) -> m3.Manifold:
    """Extrude a profile drawn in the side view (z, y) symmetrically along x.

    ``polygon`` : (n, 2) with columns (z, y).  Handy for chair sides, sofas,
    rifle stocks and boat hulls whose silhouette is seen from the side.
    """
    solid = extrude_xy(polygon, width, -width / 2.0)  # profile in (x=z, y=y), depth along z=x
    # map (x, y, z) -> (z, y, x): profile x becomes world z, extrusion becomes world x
    # the permutation is a reflection; manifold3d re-orients the triangles itself
    perm = np.array([[0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
    return solid.transform(perm)


def _solid_from_triangles(vertices: np.ndarray, triangles: np.ndarray, what: str) -> m3.Manifold:
    solid = m3.Manifold(m3.Mesh(vert_properties=np.ascontiguousarray(vertices, dtype=np.float32),
                                tri_verts=np.ascontiguousarray(triangles, dtype=np.uint32)))
    if solid.status() != m3.Error.NoError or solid.volume() <= 0:
        raise CSGError(f"{what} failed: {solid.status()}")
    return solid


def loft(rings: Sequence[np.ndarray], start_tip: Vec3 | None = None, end_tip: Vec3 | None = None) -> m3.Manifold:
    """Closed solid through cross-section rings stacked along +z (fuselages, hulls).

    rings: (n, 3) arrays of equal n, ordered by increasing z, each running
    counter-clockwise seen from +z.  The ends are closed by a fan to
    ``start_tip`` / ``end_tip`` (default: the ring's centroid, a flat cap).
    """
    rings = [np.asarray(r, dtype=np.float64) for r in rings]
    n, k = len(rings[0]), len(rings)
    start = rings[0].mean(axis=0) if start_tip is None else np.asarray(start_tip, float)
    end = rings[-1].mean(axis=0) if end_tip is None else np.asarray(end_tip, float)
    verts = np.concatenate(rings + [start[None], end[None]])
    idx = np.arange(n)
    nxt = (idx + 1) % n
    tris = []
    for i in range(k - 1):
        a, b = i * n + idx, i * n + nxt
        c, d = (i + 1) * n + nxt, (i + 1) * n + idx
        tris += [np.stack([a, b, c], 1), np.stack([a, c, d], 1)]
    last = (k - 1) * n
    tris.append(np.stack([np.full(n, k * n), nxt, idx], 1))
    tris.append(np.stack([np.full(n, k * n + 1), last + idx, last + nxt], 1))
    return _solid_from_triangles(verts, np.concatenate(tris), "loft")


def transport_frames(tangents: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Twist-free normals (u, v), each (n, 3), along unit ``tangents`` (n, 3) by parallel transport.

    Plain floats in the loop: numpy calls on single 3-vectors are slow.
    """
    t0 = tangents[0]
    helper = (1.0, 0.0, 0.0) if abs(t0[0]) < 0.9 else (0.0, 1.0, 0.0)
    ux, uy, uz = (t0[1] * helper[2] - t0[2] * helper[1], t0[2] * helper[0] - t0[0] * helper[2],
                  t0[0] * helper[1] - t0[1] * helper[0])
    us, vs = [], []
    for tx, ty, tz in tangents.tolist():
        dot = ux * tx + uy * ty + uz * tz
        ux, uy, uz = ux - dot * tx, uy - dot * ty, uz - dot * tz
        norm = (ux * ux + uy * uy + uz * uz) ** 0.5
        ux, uy, uz = ux / norm, uy / norm, uz / norm
        us.append((ux, uy, uz))
        vs.append((ty * uz - tz * uy, tz * ux - tx * uz, tx * uy - ty * ux))
    return np.array(us), np.array(vs)


def tube(points: np.ndarray, radius: float, segments: int = 8) -> m3.Manifold:
    """A wire along ``points`` : (n, 3) as one swept tube with flat end caps (cords, arms).

    One part is far cheaper to union than a chain of rods and balls.  Rings sit
    on the planes bisecting each bend; consecutive points must be a fair
    fraction of a radius apart and bend gently, or the tube folds.
    """
    p = np.asarray(points, float)
    n, s = len(p), segments
    d = np.diff(p, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    tang = np.vstack([d[:1], d[:-1] + d[1:], d[-1:]])
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    u, v = transport_frames(tang)
    ang = np.linspace(0.0, 2 * np.pi, s, endpoint=False)
    rings = p[:, None, :] + radius * (np.cos(ang)[None, :, None] * u[:, None, :]
                                      + np.sin(ang)[None, :, None] * v[:, None, :])
    verts = np.vstack([rings.reshape(-1, 3), p[:1], p[-1:]])
    i, k = np.meshgrid(np.arange(n - 1), np.arange(s), indexing="ij")
    a, b = i * s + k, i * s + (k + 1) % s
    side = np.concatenate([np.stack([a, b, b + s], -1).reshape(-1, 3), np.stack([a, b + s, a + s], -1).reshape(-1, 3)])
    k = np.arange(s)
    caps = [np.stack([np.full(s, n * s), (k + 1) % s, k], 1),
            np.stack([np.full(s, n * s + 1), (n - 1) * s + k, (n - 1) * s + (k + 1) % s], 1)]
    return _solid_from_triangles(verts, np.concatenate([side, *caps]), "tube")


def revolve_y(profile: np.ndarray, segments: int = 32) -> m3.Manifold:
    """Solid of revolution about the +y axis.

    ``profile`` : (n, 2) with columns (r, y), r >= 0: the half-silhouette.
    """
    section = m3.CrossSection([_ccw(np.asarray(profile, dtype=np.float64))])
    if section.is_empty():
        raise CSGError("revolution profile is empty")
    solid = section.revolve(segments)  # revolves about section y, which becomes z
    to_y_up = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -1.0, 0.0, 0.0]])
    return solid.transform(to_y_up)


def rotate_y(solid: m3.Manifold, degrees: float) -> m3.Manifold:
    """Rotate about the vertical axis (yaw)."""
    return solid.rotate((0.0, float(degrees), 0.0))


def union(parts: Sequence[m3.Manifold], single_body: bool = True) -> m3.Manifold:
    """Boolean union of ``parts``; raises :class:`CSGError` on an empty or invalid result.

    With ``single_body`` the parts must fuse into one connected solid: parts
    that merely touch face to face stay separate bodies in manifold3d, so
    generators overlap their parts slightly.
    """
    if not parts:
        raise CSGError("union of no parts")
    result = m3.Manifold.batch_boolean(list(parts), m3.OpType.Add)
    if result.status() != m3.Error.NoError or result.num_tri() == 0:
        raise CSGError(f"union failed: status {result.status()}, {result.num_tri()} triangles")
    if single_body:
        bodies = len(result.decompose())
        if bodies != 1:
            raise CSGError(f"union has {bodies} separate bodies; overlap the parts")
    return result


def difference(solid: m3.Manifold, cutters: Sequence[m3.Manifold]) -> m3.Manifold:
    """``solid`` minus every cutter (let cutters overshoot the faces they open generously)."""
    result = m3.Manifold.batch_boolean([solid, *cutters], m3.OpType.Subtract)
    if result.status() != m3.Error.NoError:
        raise CSGError(f"difference failed: status {result.status()}")
    if result.num_tri() == 0:
        raise CSGError("difference removed the whole solid")
    return result


def intersection(parts: Sequence[m3.Manifold]) -> m3.Manifold:
    """Boolean intersection of ``parts``."""
    result = m3.Manifold.batch_boolean(list(parts), m3.OpType.Intersect)
    if result.status() != m3.Error.NoError or result.num_tri() == 0:
        raise CSGError("intersection is empty")
    return result


def normalise(solid: m3.Manifold) -> m3.Manifold:
    """Centre the bounding box at the origin and scale its longest side to 1 (the unit frame)."""
    lo = np.array(solid.bounding_box()[:3])
    hi = np.array(solid.bounding_box()[3:])
    extent = float(np.max(hi - lo))
    if not np.isfinite(extent) or extent <= 0:
        raise CSGError("solid has no extent")
    return solid.translate(tuple(-(lo + hi) / 2.0)).scale(1.0 / extent)


def to_trimesh(solid: m3.Manifold) -> trimesh.Trimesh:
    """Convert to a float64 trimesh (vertices (v, 3), faces (f, 3) int64) without reprocessing."""
    mesh = solid.to_mesh()
    vertices = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    faces = np.asarray(mesh.tri_verts, dtype=np.int64)
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


# --- merge safety -----------------------------------------------------------
#
# Where parts of a union touch along an edge or at a point instead of
# overlapping (typically an edge of one part lying exactly in a face of
# another: a rod's end cap flush with a face, a loft ring in a box's face
# plane), the result is not a 2-manifold in space.  manifold3d still returns a
# mesh that is manifold *by index*: it keeps one copy of each shared vertex
# per side, often with a zero-volume sliver between them.  A loader that
# merges vertices by position (trimesh's default) fuses the copies, and the
# contact edge ends up with four faces: not watertight.  Generators avoid such
# placements (see their comments); as a safety net, :func:`seal_contacts` fills
# every remaining contact with a thin rod, so the parts share volume there
# instead of a zero-width seam, and :func:`verified_mesh` checks the result.

# edges shorter than this (unit frame) are points: far below any modelled feature
CONTACT_TOLERANCE = 1e-6
# radius of the rods that fill a contact (unit frame: 0.1% of the shape's size)
SEAL_RADIUS = 1e-3
SEAL_ROUNDS = 3
SEAL_SCALES = (1.0, 2.0, 4.0)  # rod radii tried in turn, in units of SEAL_RADIUS


def merged_view(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """``mesh`` as a user's loader sees it: vertices merged by position (trimesh's default processing)."""
    return trimesh.Trimesh(vertices=np.asarray(mesh.vertices, dtype=np.float64),
                           faces=np.asarray(mesh.faces, dtype=np.int64), process=True)


def _bad_edges(merged: trimesh.Trimesh) -> np.ndarray:
    """(e, 2) vertex indices of ``merged``'s edges not shared by exactly two faces."""
    edges, counts = np.unique(merged.edges_sorted, axis=0, return_counts=True)
    return edges[counts != 2]


def _merged_points(mesh: trimesh.Trimesh, merged: trimesh.Trimesh) -> np.ndarray:
    """(p, 3) positions where the merge fused several vertices of ``mesh`` into one of ``merged``.

    A solid that is manifold by index only has such copies where its parts
    touch; ``merged`` keeps ``mesh``'s face order, so faces map the indices.
    """
    target = np.full(len(mesh.vertices), -1, dtype=np.int64)
    target[np.asarray(mesh.faces).ravel()] = np.asarray(merged.faces).ravel()
    target = target[target >= 0]
    fused = np.bincount(target, minlength=len(merged.vertices)) > 1
    return np.asarray(merged.vertices, dtype=np.float64)[fused]


def contact_defects(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Where ``mesh`` stops being a closed 2-manifold once vertices are merged by position.

    Returns (segments (e, 2, 3): endpoints of edges that do not have exactly two
    faces after the merge; points (p, 3): places where the merge fused several
    vertices, i.e. contact points and the ends of contact edges).  Both are
    empty for a merge-safe mesh.
    """
    merged = merged_view(mesh)
    segments = merged.vertices[_bad_edges(merged)].reshape(-1, 2, 3)
    points = _merged_points(mesh, merged)
    # an edge the merge collapsed to a point is filled like a contact point
    short = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1) < CONTACT_TOLERANCE
    if short.any():
        points = np.unique(np.concatenate([points, segments[short, 0]]), axis=0)
    return segments[~short], points


# the seals' facets must not line up with the axis-aligned faces around a
# contact (coplanar facets leave slivers that a merge collapses): an odd
# number of sides, turned by an angle unrelated to the parts' symmetries
_SEAL_SIDES = 7
_SEAL_TWIST = np.radians(11.3)
_SEAL_TILT = (23.9, 41.7, 7.1)


def _seal_rod(a: np.ndarray, b: np.ndarray, radius: float) -> m3.Manifold:
    """Prism of ``radius`` around segment a-b (each (3,)), overshooting both ends by ``radius``."""
    axis = (b - a) / np.linalg.norm(b - a)
    length = float(np.linalg.norm(b - a)) + 2 * radius
    c, s = np.cos(_SEAL_TWIST), np.sin(_SEAL_TWIST)
    twist = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    rot = _frame_from_axis(axis) @ twist
    start = a - radius * axis
    prism = m3.Manifold.cylinder(length, float(radius), float(radius), _SEAL_SIDES, False)
    return prism.transform(np.concatenate([rot, start[:, None]], axis=1))


def _seal_parts(segments: np.ndarray, points: np.ndarray, radius: float) -> list[m3.Manifold]:
    """Rods along ``segments`` (e, 2, 3) and balls at the ``points`` (p, 3) that no rod covers.

    Coarse: they only have to fill the contact.  Balls are a little larger
    than rods so their surfaces never coincide.
    """
    parts = [_seal_rod(a, b, radius) for a, b in segments]
    ends = segments.reshape(-1, 3)
    for p in points:
        if len(ends) and np.min(np.linalg.norm(ends - p, axis=1)) < radius:
            continue
        ball = m3.Manifold.sphere(1.5 * radius, _SEAL_SIDES + 1).rotate(_SEAL_TILT)
        parts.append(ball.translate(tuple(p)))
    return parts


def _seal_rounds(solid: m3.Manifold, radius: float, rounds: int) -> tuple[m3.Manifold, int, int]:
    """Seal ``solid`` up to ``rounds`` times; returns it with the counts of contact edges and points left."""
    segments, points = contact_defects(to_trimesh(solid))
    for _ in range(rounds):
        if len(segments) == 0 and len(points) == 0:
            break
        solid = union([solid, *_seal_parts(segments, points, radius)], single_body=False)
        segments, points = contact_defects(to_trimesh(solid))
    return solid, len(segments), len(points)


def seal_contacts(solid: m3.Manifold, radius: float = SEAL_RADIUS, what: str = "solid",
                  rounds: int = SEAL_ROUNDS) -> m3.Manifold:
    """``solid`` with every edge or point contact (see :func:`contact_defects`) filled by a thin rod.

    A seal can itself graze a nearby facet and make a new, smaller contact:
    up to ``rounds`` passes; if contacts remain, it starts over from ``solid``
    with a rod twice, then four times as thick, which reaches past such
    facets.  A pure function of ``solid`` (defects come out in sorted order).
    Raises :class:`CSGError` when contacts remain after all of that.
    """
    left = (0, 0)
    for scale in SEAL_SCALES:
        sealed, edges, points = _seal_rounds(solid, radius * scale, rounds)
        if edges == 0 and points == 0:
            return sealed
        left = (edges, points)
        if rounds == 0:
            break
    raise CSGError(f"{what}: {left[0]} contact edges and {left[1]} contact points remain "
                   f"after sealing with rods up to {radius * SEAL_SCALES[-1]:.3g} thick")


def merge_problems(mesh: trimesh.Trimesh, single_body: bool = True, cavities: bool = False) -> list[str]:
    """Why ``mesh`` is not a valid solid once loaded with a position merge (empty list: it is).

    Checks the merged mesh for edges without exactly two faces, watertightness,
    consistent winding, positive (outward) volume and, with ``single_body``,
    one face-connected shell.  With ``cavities`` too, inward-facing shells
    (negative volume: closed voids, like a lamp shade upturned on a floor) are
    allowed beside the one outward shell.
    """
    merged = merged_view(mesh)
    problems = []
    bad = len(_bad_edges(merged))
    if bad:
        problems.append(f"{bad} edges without exactly two faces")
    if not merged.is_watertight:
        problems.append("not watertight")
    if not merged.is_winding_consistent:
        problems.append("inconsistent winding")
    elif not merged.volume > 0:
        problems.append(f"volume {merged.volume:.3g} is not positive")
    if single_body and not problems:
        shells = merged.split(only_watertight=False)
        outward = sum(shell.volume > 0 for shell in shells) if cavities else len(shells)
        if outward != 1:
            problems.append(f"{outward} bodies")
    return problems


def verified_mesh(solid: m3.Manifold, what: str = "solid", single_body: bool = True,
                  cavities: bool = False) -> trimesh.Trimesh:
    """:func:`to_trimesh` of ``solid``, raising :class:`CSGError` if :func:`merge_problems` finds any."""
    mesh = to_trimesh(solid)
    problems = merge_problems(mesh, single_body, cavities)
    if problems:
        raise CSGError(f"{what}: not a closed solid after a position merge ({'; '.join(problems)})")
    return mesh


def sealed_unit(solid: m3.Manifold, what: str = "solid") -> m3.Manifold:
    """``solid`` in the unit frame with its contacts sealed (see :func:`seal_contacts`).

    Sealing runs in the unit frame so :data:`SEAL_RADIUS` means the same for
    every shape.  A rod may reach past the old bounding box, so a sealed solid
    is normalised again, and that rescaling can round two vertices together
    into a new contact: hence up to :data:`SEAL_ROUNDS` seal-and-normalise passes.
    """
    unit = normalise(solid)
    for _ in range(SEAL_ROUNDS):
        sealed = seal_contacts(unit, what=what)
        if sealed is unit:  # nothing to seal: already in the unit frame
            return unit
        unit = normalise(sealed)
    raise CSGError(f"{what}: renormalising the sealed solid keeps making new contacts")


def finish(solid: m3.Manifold, what: str = "solid", single_body: bool = True) -> trimesh.Trimesh:
    """The mesh a generated object is written as: unit frame, contacts sealed, verified.

    Raises :class:`CSGError` (naming ``what``) for a shape that cannot be made
    to load as a closed solid, rather than returning it.
    """
    return verified_mesh(sealed_unit(solid, what), what, single_body)
