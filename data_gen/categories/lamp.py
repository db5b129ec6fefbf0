"""Procedural lamps: desk, floor, table and pendant lamps.

Variants (``params["kind"]`` and the structural keys beside it):

* ``desk``: disc, square or weighted-dome base; an arm of one, two or three
  straight segments (single or twin parallel rods, hinge knuckles at the
  joints) or a curved gooseneck; a closed cone, dome or can shade pointing
  down and forward.
* ``floor``: ``shade`` (disc base, tall pole, open drum/cone/bell shade on a
  spider), ``tripod`` (three splayed legs meeting under the shade),
  ``torchiere`` (an upward bowl, sometimes with a small reading arm) and
  ``arc`` (heavy base, pole bending over into a hanging dome).
* ``table``: a turned body (vase, gourd, ginger jar, cylinder, slim column)
  with a harp carrying an open shade, or a mushroom dome on a short stem.
* ``pendant``: a ceiling canopy with one or three thin cords, each holding a
  dome, cone, bell, globe or drum shade with a bulb inside.

Shades are thin shells made by revolving an offset profile; standing lamps
may trail a thin power cord with a plug along the floor.
"""

from __future__ import annotations

import manifold3d as m3
import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register

SEG = 28  # circular resolution of shades and bodies
WALL = 1.5  # shade wall thickness in units of a lamp's ``thin`` (0.0058 x its size): ~0.0087 of it


# ----------------------------------------------------------------- helpers


def _rotation(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(3, 3) rotation taking unit direction ``u`` onto ``v`` (Rodrigues)."""
    u = np.asarray(u, float) / np.linalg.norm(u)
    v = np.asarray(v, float) / np.linalg.norm(v)
    c = float(u @ v)
    if c > 1.0 - 1e-9:
        return np.eye(3)
    if c < -1.0 + 1e-9:  # half turn about any axis perpendicular to u
        axis = np.cross(u, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(u, [0.0, 0.0, 1.0])
        axis /= np.linalg.norm(axis)
        return 2.0 * np.outer(axis, axis) - np.eye(3)
    k = np.cross(u, v)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + kx + kx @ kx / (1.0 + c)


def _place(solid, axis_from, axis_to, at):
    """Rotate ``solid`` so ``axis_from`` points along ``axis_to``, then move its origin to ``at``."""
    rot = _rotation(np.asarray(axis_from, float), np.asarray(axis_to, float))
    return solid.transform(np.concatenate([rot, np.asarray(at, float)[:, None]], axis=1))


def _bezier(ctrl, n: int) -> np.ndarray:
    """``n`` points on the cubic Bezier curve with control points ``ctrl`` : (4, 3)."""
    c = np.asarray(ctrl, float)
    s = np.linspace(0.0, 1.0, n)[:, None]
    return ((1 - s) ** 3) * c[0] + 3 * ((1 - s) ** 2) * s * c[1] + 3 * (1 - s) * s * s * c[2] + s ** 3 * c[3]


def _catmull_rom(ctrl: np.ndarray, per_seg: int = 5) -> np.ndarray:
    """Smooth curve through the 2-D control points ``ctrl`` : (n, 2)."""
    p = np.vstack([ctrl[0], ctrl, ctrl[-1]])
    out = []
    for i in range(1, len(p) - 2):
        p0, p1, p2, p3 = p[i - 1], p[i], p[i + 1], p[i + 2]
        for s in np.linspace(0.0, 1.0, per_seg, endpoint=False):
            out.append(0.5 * ((2 * p1) + (-p0 + p2) * s + (2 * p0 - 5 * p1 + 4 * p2 - p3) * s * s
                              + (-p0 + 3 * p1 - 3 * p2 + p3) * s ** 3))
    out.append(p[-2])
    return np.array(out)


# ------------------------------------------------------------------ shades


def _shade_curve(style: str, radius: float, height: float, rng: np.random.Generator, closed: bool) -> np.ndarray:
    """Outer (r, y) generatrix of a shade from its rim (y = 0) to its top (y = height).

    ``closed`` runs the curve in to the axis across the top (desk and pendant
    shades hang from their crown; open shades hang on a spider instead).
    """
    if style == "drum":
        curve = np.array([[radius, 0.0], [radius * rng.uniform(0.86, 1.0), height]])
    elif style == "cone":
        curve = np.array([[radius, 0.0], [radius * rng.uniform(0.3, 0.6), height]])
    elif style == "bell":
        s = np.linspace(0.0, 1.0, 9)
        top = radius * rng.uniform(0.42, 0.6)
        curve = np.stack([top + (radius - top) * (1.0 - s) ** rng.uniform(1.3, 2.0), height * s], axis=1)
    elif style == "dome":
        th = np.linspace(0.0, np.pi / 2, 10)
        curve = np.stack([radius * np.cos(th), height * np.sin(th)], axis=1)
        curve[-1, 0] = 0.0
    elif style == "globe":
        th = np.linspace(-np.radians(rng.uniform(35, 60)), np.pi / 2, 12)
        curve = np.stack([radius * np.cos(th), radius * (np.sin(th) - np.sin(th[0]))], axis=1)
        curve[-1, 0] = 0.0
    else:
        raise ValueError(style)
    if closed and curve[-1, 0] > 0:
        curve = np.vstack([curve, [0.0, curve[-1, 1]]])
    return curve


def _shell(curve: np.ndarray, thickness: float) -> np.ndarray:
    """Closed (r, y) polygon of a wall of ``thickness`` lying inside ``curve``.

    The curve's right-hand normal points out of the shade; interior vertices
    use mitred normals so the wall keeps its thickness at corners.
    """
    d = np.diff(curve, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    seg_n = np.stack([d[:, 1], -d[:, 0]], axis=1)
    n = np.empty_like(curve)
    n[0], n[-1] = seg_n[0], seg_n[-1]
    for i in range(1, len(curve) - 1):
        m = seg_n[i - 1] + seg_n[i]
        m /= np.linalg.norm(m)
        n[i] = m / max(float(m @ seg_n[i]), 0.4)
    inner = curve - thickness * n
    inner[:, 0] = np.maximum(inner[:, 0], 0.0)
    inner[curve[:, 0] <= 0.0, 0] = 0.0
    return np.vstack([curve, inner[::-1]])


def _shade(curve: np.ndarray, thickness: float):
    return csg.revolve_y(_shell(curve, thickness), SEG)


def _spider(curve: np.ndarray, y: float, thickness: float, wire: float, y0: float, n: int) -> list:
    """Horizontal spokes from the axis to the wall of an open shade (rim at ``y0``)."""
    r_wall = float(np.interp(y, curve[:, 1], curve[:, 0])) - 0.35 * thickness
    parts = [csg.sphere((0.0, y0 + y, 0.0), wire * 2.0, 12)]
    for k in range(n):
        a = 2 * np.pi * k / n + np.pi / 4
        parts.append(csg.rod((0.0, y0 + y, 0.0), (r_wall * np.cos(a), y0 + y, r_wall * np.sin(a)), wire, segments=10))
    return parts


def _bulb(center, radius: float) -> list:
    """A bulb with its socket underneath (socket axis along -y)."""
    c = np.asarray(center, float)
    return [csg.sphere(c, radius, 16), csg.rod(c - (0, radius * 1.6, 0), c - (0, radius * 0.4, 0), radius * 0.55, segments=14)]


def _extent(parts: list) -> float:
    """Longest side of the bounding box of ``parts`` (no boolean needed)."""
    bb = np.array([p.bounding_box() for p in parts])
    return float((bb[:, 3:].max(axis=0) - bb[:, :3].min(axis=0)).max())


def _floor_cord(rng: np.random.Generator, start, parts: list, length: float) -> list:
    """A power cord lying on the floor behind the lamp: a wandering tube and a plug.

    Its radius follows the size of the finished lamp (``parts`` plus the cord's
    own reach) so it stays visible once normalised.
    """
    radius = 0.0054 * (_extent(parts) + 0.6 * length)
    heading = np.pi + rng.uniform(-0.7, 0.7)  # direction (sin h, 0, cos h); pi points to -z
    pts = [np.array([start[0], radius, start[1]], float)]
    n = 7
    for _ in range(n):
        heading += rng.uniform(-0.6, 0.6)
        pts.append(pts[-1] + length / n * np.array([np.sin(heading), 0.0, np.cos(heading)]))
    plug_len = max(radius * 7, length * 0.12)
    plug = csg.box((radius * 5, radius * 3.2, plug_len), (0.0, radius * 1.6, plug_len / 2 - radius))
    plug = csg.rotate_y(plug, np.degrees(heading)).translate(tuple(pts[-1] * [1, 0, 1]))
    return [csg.tube(pts, radius, 10)] + [plug]


def _disc_base(radius: float, thick: float, domed: bool) -> object:
    """Turned base with a bevelled edge (optionally a low dome on top)."""
    if domed:
        th = np.linspace(0, np.pi / 2, 7)
        top = np.stack([radius * np.cos(th), thick * 0.45 + thick * 0.9 * np.sin(th)], 1)
        prof = np.vstack([[0.0, 0.0], [radius, 0.0], top[:-1], [0.0, top[-1, 1]]])
    else:
        prof = np.array([[0.0, 0.0], [radius, 0.0], [radius, thick * 0.6], [radius * 0.93, thick], [0.0, thick]])
    return csg.revolve_y(prof, SEG)


# ------------------------------------------------------------------- kinds


def _desk(rng: np.random.Generator) -> tuple[list, dict]:
    arm_k = rng.uniform(1.0, 1.5)
    base_kind = str(rng.choice(["disc", "square", "dome"]))
    rb = rng.uniform(0.075, 0.11)
    tb = rng.uniform(0.016, 0.03)
    parts = []
    if base_kind == "square":
        w = rb * 1.7
        parts.append(csg.hull([csg.rod((sx * w / 2, 0, sz * w / 2), (sx * w / 2, tb, sz * w / 2), w * 0.12, segments=12)
                               for sx in (-0.85, 0.85) for sz in (-0.85, 0.85)]))
    else:
        parts.append(_disc_base(rb, tb, base_kind == "dome"))
    top_b = tb * (1.4 if base_kind == "dome" else 1.0)

    arm = str(rng.choice(["two", "two", "two", "one", "three", "gooseneck"]))
    twin = bool(arm in ("two", "three") and rng.random() < 0.45)
    z0 = -rb * rng.uniform(0.2, 0.45)
    riser = rng.uniform(0.02, 0.07)
    if arm == "one":
        lens, angs = [rng.uniform(0.3, 0.42)], [rng.uniform(15, 40)]
    elif arm == "two":
        lens = [rng.uniform(0.22, 0.36), rng.uniform(0.22, 0.34)]
        angs = [rng.uniform(-20, 25), rng.uniform(70, 125)]
    elif arm == "three":
        lens = [rng.uniform(0.16, 0.24), rng.uniform(0.16, 0.24), rng.uniform(0.12, 0.2)]
        angs = [rng.uniform(-15, 15), rng.uniform(35, 70), rng.uniform(95, 140)]
    else:
        lens, angs = [rng.uniform(0.32, 0.45)], [0.0]
    tilt = np.radians(rng.uniform(5, 45))
    d = np.array([0.0, -np.cos(tilt), np.sin(tilt)])  # where the light points
    style = str(rng.choice(["cone", "dome", "drum"]))
    sr = rng.uniform(0.05, 0.085)
    sh = sr * (rng.uniform(0.9, 1.6) if style != "dome" else rng.uniform(0.7, 1.0))
    if style == "drum":
        sr *= 0.75

    # joints of the arm; the riser grows if the shade would dip into the desk
    def joints(rise: float) -> list:
        j = [np.array([0.0, top_b + rise, z0])]
        if arm == "gooseneck":
            return j
        for length, a in zip(lens, angs):
            a = np.radians(a)
            j.append(j[-1] + length * np.array([0.0, np.cos(a), np.sin(a)]))
        return j

    def goose(rise: float) -> np.ndarray:
        p0 = np.array([0.0, top_b + rise, z0])
        reach = lens[0]
        return _bezier([p0, p0 + (0, reach * 0.7, 0), p0 + (0, reach * 0.95, reach * 0.35),
                        p0 + (0, reach * 0.7, reach * 0.7)], 14)

    for _ in range(8):
        end = goose(riser)[-1] if arm == "gooseneck" else joints(riser)[-1]
        lowest = end[1] + d[1] * sh - sr * np.sqrt(1 - d[1] ** 2)
        if lowest > top_b + 0.04:
            break
        riser += top_b + 0.05 - lowest

    # the lamp's real size (arm path, shade, base) sets its thinnest parts
    path_pts = goose(riser) if arm == "gooseneck" else np.array(joints(riser))
    span = max(float(path_pts[:, 1].max()) + sr, float(path_pts[:, 2].max()) + sh + sr + rb, 2 * rb)
    thin = 0.0058 * span
    arm_r = thin * arm_k
    # riser post
    # a gooseneck starts flush on the post's top face; the post runs on past it
    # so the neck's end rim is not left touching that face along an edge
    post_top = top_b + riser + (arm_r if arm == "gooseneck" else 0.0)
    parts.append(csg.rod((0, top_b * 0.5, z0), (0, post_top, z0), arm_r * 1.6, segments=14))
    if arm == "gooseneck":
        path = goose(riser)
        parts += [csg.tube(path, arm_r * 1.3, 12)]
        end = path[-1]
    else:
        js = joints(riser)
        offs = (-arm_r * 1.8, arm_r * 1.8) if twin else (0.0,)
        for a, b in zip(js[:-1], js[1:]):
            for ox in offs:
                parts.append(csg.rod(a + (ox, 0, 0), b + (ox, 0, 0), arm_r, segments=10))
        knuckle = arm_r * (2.4 if twin else 1.8)
        half = arm_r * (3.2 if twin else 1.6)
        for j in js:
            parts.append(csg.rod(j - (half, 0, 0), j + (half, 0, 0), knuckle, segments=14))
        end = js[-1]
    # shade hangs from its crown at the end of the arm, via a short socket
    curve = _shade_curve(style, sr, sh, rng, closed=True)
    shade = _shade(curve, thin * WALL)
    crown = end + d * (arm_r * 2.0)
    parts.append(_place(shade.translate((0.0, -sh, 0.0)), (0, -1, 0), d, crown))
    # the socket starts a little inside the arm's end, not flush with its end cap
    parts.append(csg.rod(end - d * (arm_r * 0.5), crown + d * thin * 2, arm_r * 1.6, segments=12))
    parts.append(csg.sphere(crown + d * sh * 0.45, sr * 0.3, 14))  # bulb
    # the bulb's stem starts inside the shade's top wall: a cap flush with the
    # wall's outer face would be nearly coplanar with it, and the union leaves slivers
    parts.append(csg.rod(crown + d * (thin * WALL * 0.5), crown + d * sh * 0.4, sr * 0.15, segments=12))
    cord = bool(rng.random() < 0.4)
    if cord:
        parts += _floor_cord(rng, (0.0, z0 - rb * 0.3), parts, rng.uniform(0.2, 0.35))
    params = {"kind": "desk", "base": base_kind, "arm": arm, "arm_segments": 0 if arm == "gooseneck" else len(lens),
              "twin_rods": twin, "shade": style, "cord": cord, "shade_tilt_deg": float(np.degrees(tilt))}
    return parts, params


def _pole_top_shade(rng, parts, y_rim: float, thin: float, wire: float, style: str, sr: float, sh: float) -> np.ndarray:
    """Open shade whose rim sits at ``y_rim``, hung on a spider on the pole axis, with a bulb.

    Appends to ``parts``; returns the shade's outer (r, y) curve.
    """
    curve = _shade_curve(style, sr, sh, rng, closed=False)
    t = thin * WALL
    parts.append(_shade(curve, t).translate((0.0, y_rim, 0.0)))
    parts += _spider(curve, sh - 2.2 * t, t, wire, y_rim, int(rng.integers(3, 5)))
    parts += _bulb((0.0, y_rim + sh * 0.45, 0.0), min(sr, sh) * 0.28)
    parts.append(csg.rod((0, y_rim + sh * 0.2, 0), (0, y_rim + sh - 2.2 * t, 0), wire * 1.2, segments=10))
    return curve


def _floor(rng: np.random.Generator) -> tuple[list, dict]:
    style = str(rng.choice(["shade", "shade", "tripod", "torchiere", "arc"]))
    height = rng.uniform(1.35, 1.8)
    span = height * (1.1 if style == "arc" else 1.0)
    thin = 0.0058 * span
    pole_r = thin * rng.uniform(1.3, 2.0)
    parts = []
    params: dict = {"kind": "floor", "style": style}
    base_r = rng.uniform(0.13, 0.2)
    base_t = rng.uniform(0.02, 0.04)
    cord = False
    if style == "tripod":
        hub_y = height * rng.uniform(0.6, 0.8)
        spread = rng.uniform(0.25, 0.38)
        leg_r = pole_r * 1.1
        for k in range(3):
            a = np.radians(90 + 120 * k)  # one leg to the back, two to the front
            foot = np.array([spread * np.cos(a), 0.0, -spread * np.sin(a)])
            parts.append(csg.rod(foot + (0, leg_r, 0), (0.0, hub_y, 0.0), leg_r, leg_r * 0.8, segments=12))
            parts.append(csg.sphere(foot + (0, leg_r, 0), leg_r, 12))
        parts.append(csg.sphere((0.0, hub_y, 0.0), leg_r * 2.0, 14))
        pole_bottom = hub_y
    else:
        if style == "arc":
            base_r *= 1.25
            if rng.random() < 0.5:
                parts.append(csg.box((base_r * 1.6, base_t * 2.2, base_r * 1.6), (0.0, base_t * 1.1, 0.0)))
                params["base"] = "block"
            else:
                parts.append(_disc_base(base_r, base_t * 1.6, True))
                params["base"] = "dome"
        else:
            domed = bool(rng.random() < 0.5)
            parts.append(_disc_base(base_r, base_t, domed))
            params["base"] = "dome" if domed else "disc"
        pole_bottom = base_t * 0.5
        cord = bool(rng.random() < 0.45)

    if style in ("shade", "tripod"):
        shade = str(rng.choice(["drum", "cone", "bell"]))
        sr = rng.uniform(0.17, 0.27)
        sh = rng.uniform(0.2, 0.34) if shade != "cone" else rng.uniform(0.22, 0.3)
        y_rim = height - sh
        pole_top = y_rim + sh - 2.3 * thin
        parts.append(csg.rod((0, pole_bottom, 0), (0, pole_top, 0), pole_r, segments=14))
        if style == "shade" and rng.random() < 0.5:  # a collar joint half way up the pole
            yk = height * rng.uniform(0.35, 0.55)
            parts.append(csg.rod((0, yk - 0.02, 0), (0, yk + 0.02, 0), pole_r * 1.5, segments=14))
        _pole_top_shade(rng, parts, y_rim, thin, thin * 0.9, shade, sr, sh)
        params.update(shade=shade)
    elif style == "torchiere":
        bowl_r = rng.uniform(0.15, 0.24)
        bowl_h = rng.uniform(0.07, 0.14)
        y0 = height - bowl_h
        th = np.linspace(0.0, np.pi / 2, 9)
        flare = rng.uniform(0.0, 0.35)  # a conical rather than round bowl
        curve = np.stack([bowl_r * np.sin(th), bowl_h * (1 - np.cos(th)) * (1 - flare) + bowl_h * flare * th / (np.pi / 2)], 1)
        parts.append(csg.revolve_y(_shell(curve, thin * WALL), SEG).translate((0.0, y0, 0.0)))
        parts.append(csg.rod((0, pole_bottom, 0), (0, y0 + thin * 0.6, 0), pole_r, segments=14))
        parts.append(csg.rod((0, y0 - 0.06, 0), (0, y0 + thin, 0), pole_r * 1.6, pole_r * 2.5, segments=14))
        reading = bool(rng.random() < 0.45)
        if reading:  # "mother and child": a small gooseneck reading lamp
            ya = height * rng.uniform(0.55, 0.68)
            reach = rng.uniform(0.25, 0.4)
            p0 = np.array([0.0, ya, 0.0])
            path = _bezier([p0, p0 + (0, reach * 0.3, reach * 0.35), p0 + (0, reach * 0.55, reach * 0.8),
                            p0 + (0, reach * 0.4, reach)], 12)
            parts += [csg.tube(path, thin * 1.2, 12)]
            d = np.array([0.0, -0.9, 0.45])
            d /= np.linalg.norm(d)
            small = _shade(_shade_curve("cone", 0.055, 0.09, rng, closed=True), thin * WALL)
            parts.append(_place(small.translate((0.0, -0.09, 0.0)), (0, -1, 0), d, path[-1] + d * thin))
            # the socket starts inside the arm's end, not flush with its end cap
            parts.append(csg.rod(path[-1] - d * (thin * 0.6), path[-1] + d * thin * 3, thin * 1.8, segments=12))
        params.update(shade="bowl", reading_arm=reading)
    else:  # arc
        pole_h = height * rng.uniform(0.55, 0.75)
        reach = rng.uniform(0.8, 1.25)
        top = height * rng.uniform(1.05, 1.2)
        p0 = np.array([0.0, pole_h, 0.0])
        end = np.array([0.0, top - rng.uniform(0.05, 0.25), reach])
        path = _bezier([p0, (0.0, top * 0.98, 0.0), (0.0, top * 1.08, reach * 0.55), end], 16)
        # the pole runs a little past the arc's start: flush, the arc's end cap would lie
        # in the pole's top face and its rim touch it along an edge
        parts.append(csg.rod((0, pole_bottom, 0), p0 + (0.0, pole_r, 0.0), pole_r * 1.15, segments=14))
        parts += [csg.tube(path, pole_r, 12)]
        sr = rng.uniform(0.16, 0.24)
        sh = sr * rng.uniform(0.55, 0.9)
        dome = _shade(_shade_curve("dome", sr, sh, rng, closed=True), thin * WALL)
        crown = end - (0.0, 0.04, 0.0)
        parts.append(dome.translate((0.0, crown[1] - sh, crown[2])))
        parts.append(csg.rod(end + (0, pole_r, 0), crown - (0, thin * 2, 0), pole_r * 1.2, segments=12))
        bulb_c = np.array([0.0, crown[1] - sh * 0.55, crown[2]])
        parts += [csg.sphere(bulb_c, sr * 0.25, 16), csg.rod(crown, bulb_c, sr * 0.12, segments=12)]
        params.update(shade="dome", reach=float(reach))
    if cord:
        parts += _floor_cord(rng, (0.0, -base_r * 0.5), parts, rng.uniform(0.35, 0.6))
    params["cord"] = cord
    return parts, params


def _vase_profile(rng: np.random.Generator, body: str, radius: float, height: float) -> np.ndarray:
    """(r, y) half-silhouette of a turned lamp body standing on y = 0."""
    table = {
        "vase": [0.75, 1.0, 0.95, 0.6, 0.3],
        "gourd": [0.7, 1.0, 0.6, 0.75, 0.3],
        "ginger": [0.6, 0.92, 1.0, 0.85, 0.35],
        "cylinder": [1.0, 1.0, 1.0, 1.0, 0.95],
        "column": [0.35, 0.3, 0.3, 0.3, 0.28],
    }
    rel = np.array(table[body]) * rng.uniform(0.9, 1.1, 5)
    rel = np.minimum(rel, 1.05)
    foot_r = radius * (0.7 if body != "column" else 0.9)
    foot_h = height * rng.uniform(0.04, 0.08)
    ys = np.linspace(foot_h, height, len(rel))
    smooth = _catmull_rom(np.stack([radius * rel, ys], 1), 5)
    prof = np.vstack([[0.0, 0.0], [foot_r, 0.0], [foot_r, foot_h * 0.9], smooth, [0.0, height]])
    return prof


def _table(rng: np.random.Generator) -> tuple[list, dict]:
    body = str(rng.choice(["vase", "gourd", "ginger", "cylinder", "column"]))
    br = rng.uniform(0.06, 0.11) * (1.7 if body == "column" else 1.0)
    bh = rng.uniform(0.2, 0.38) * (1.3 if body == "column" else 1.0)
    parts = [csg.revolve_y(_vase_profile(rng, body, br, bh), SEG)]
    style = str(rng.choice(["drum", "cone", "bell", "mushroom"], p=[0.35, 0.3, 0.2, 0.15]))
    neck = rng.uniform(0.03, 0.1)
    if style == "mushroom":
        sr = rng.uniform(0.13, 0.2)
        sh = sr * rng.uniform(0.5, 0.85)
    else:
        # shade about as wide as the lamp is tall up to the socket, a little less high
        sr = min(rng.uniform(max(0.13, br * 1.3), max(0.19, br * 1.8)), 0.55 * (bh + neck))
        sh = sr * rng.uniform(0.75, 1.15)
    span = bh + neck + sh * 1.2
    thin = 0.0058 * max(span, 2 * sr)
    socket_y = bh + neck
    parts.append(csg.rod((0, bh - 0.01, 0), (0, socket_y, 0), thin * 1.6, segments=12))
    parts.append(csg.rod((0, socket_y - 0.012, 0), (0, socket_y + 0.03, 0), thin * 3.2, segments=14))
    harp = False
    if style == "mushroom":
        dome = _shade(_shade_curve("dome", sr, sh, rng, closed=True), thin * WALL)
        y_rim = socket_y + 0.05 - sh * 0.35
        parts.append(dome.translate((0.0, y_rim, 0.0)))
        parts.append(csg.rod((0, socket_y, 0), (0, y_rim + sh - thin, 0), thin * 1.4, segments=12))
        parts += _bulb((0.0, y_rim + sh * 0.4, 0.0), sr * 0.22)
    else:
        y_rim = socket_y - rng.uniform(0.0, 0.04)
        curve = _pole_top_shade(rng, parts, y_rim, thin, thin * 0.9, style, sr, sh)
        parts.append(csg.rod((0, socket_y, 0), (0, y_rim + sh * 0.3, 0), thin * 1.2, segments=10))
        harp = bool(rng.random() < 0.6)
        if harp:  # wire harp: a U from the saddle up to the spider hub, then a finial
            hub = y_rim + sh - 2.5 * thin * WALL
            w = min(0.035, 0.5 * float(curve[:, 0].min()))
            wire = thin * 0.95
            arc = [(w * np.sin(a), hub - w + w * np.cos(a), 0.0) for a in np.linspace(-np.pi / 2, np.pi / 2, 7)]
            pts = [(-w, socket_y + 0.02, 0.0)] + arc + [(w, socket_y + 0.02, 0.0)]
            parts += [csg.tube(pts, wire, 10)]
            # the saddle bar is thicker than the harp wire and runs past it: equal
            # perpendicular cylinders meet tangentially, and a bar ending on the wire's
            # axis cuts it along its facet edges; either way the union keeps a touching seam
            bar = w + 2.0 * wire
            parts.append(csg.rod((-bar, socket_y + 0.02, 0), (bar, socket_y + 0.02, 0), wire * 1.25, segments=10))
            fin = hub + 2.5 * thin + 0.012  # finial screwed on above the shade's crown
            parts.append(csg.rod((0.0, hub - wire, 0.0), (0.0, fin, 0.0), wire * 1.3, segments=10))
            parts.append(csg.sphere((0.0, fin, 0.0), thin * 2.3, 14))
    cord = bool(rng.random() < 0.35)
    if cord:
        parts += _floor_cord(rng, (0.0, -br * 0.3), parts, rng.uniform(0.15, 0.3))
    params = {"kind": "table", "body": body, "shade": style, "harp": harp, "cord": cord}
    return parts, params


def _pendant(rng: np.random.Generator) -> tuple[list, dict]:
    count = int(rng.choice([1, 1, 3]))
    style = str(rng.choice(["dome", "cone", "bell", "globe", "drum"]))
    sr = rng.uniform(0.1, 0.22) * (0.7 if count == 3 else 1.0)
    sh = {"dome": sr * rng.uniform(0.5, 0.9), "globe": 2 * sr, "drum": sr * rng.uniform(0.7, 1.2)}.get(
        style, sr * rng.uniform(0.8, 1.4))
    drops = rng.uniform(0.35, 0.9, count)
    span = float(drops.max() + sh + 0.05)
    span = max(span, count * 2.4 * sr)
    thin = 0.0058 * span
    cord_r = thin * 0.95
    parts = []
    canopy_h = rng.uniform(0.02, 0.04)
    # one canopy cup, or three shades on a bar (in a row) or a round plate (in a ring)
    canopy = "cup" if count == 1 else str(rng.choice(["bar", "plate"]))
    if canopy == "cup":
        spots = [(0.0, 0.0)]
        parts.append(csg.revolve_y(np.array([[0.0, -canopy_h], [0.035, -canopy_h], [0.06, 0.0], [0.0, 0.0]]), 20))
    elif canopy == "bar":
        spots = [((k - 1) * sr * 2.4, 0.0) for k in range(3)]
        parts.append(csg.box((sr * 4.8 + 0.12, canopy_h, 0.08), (0.0, -canopy_h / 2, 0.0)))
    else:
        ring = sr * 1.45
        spots = [(ring * np.sin(a), ring * np.cos(a)) for a in np.radians([0.0, 120.0, 240.0])]
        parts.append(csg.rod((0, -canopy_h, 0), (0, 0, 0), ring + 0.06, segments=24))
    closed = style in ("dome", "globe", "cone", "bell") and rng.random() < 0.75
    for (x, z), drop in zip(spots, drops):
        crown = np.array([x, -canopy_h - drop, z])
        parts.append(csg.rod((x, -canopy_h * 0.5, z), crown, cord_r, segments=10))
        curve = _shade_curve(style, sr, sh, rng, closed=closed or style in ("dome", "globe"))
        y_rim = crown[1] - sh + thin
        parts.append(_shade(curve, thin * WALL).translate((x, y_rim, z)))
        parts.append(csg.rod(crown + (0, thin * 3, 0), crown - (0, sh * 0.25, 0), thin * 2.5, segments=12))
        parts.append(csg.sphere((x, crown[1] - sh * 0.45, z), min(sr, sh) * 0.28, 16))
        parts.append(csg.rod(crown - (0, sh * 0.2, 0), (x, crown[1] - sh * 0.4, z), thin * 1.5, segments=10))
        if not (closed or style in ("dome", "globe")):
            parts += [p.translate((x, 0.0, z)) for p in _spider(curve, sh - 2.2 * thin * WALL, thin * WALL, thin * 0.9, y_rim, 3)]
    params = {"kind": "pendant", "shade": style, "count": count, "canopy": canopy, "closed_crown": bool(closed or style in ("dome", "globe"))}
    return parts, params


@register("lamp")
def generate(rng: np.random.Generator) -> Shape:
    """A random lamp: desk, floor, table or pendant (see the module docstring)."""
    kind = str(rng.choice(["desk", "floor", "table", "pendant"], p=[0.3, 0.28, 0.27, 0.15]))
    parts, params = {"desk": _desk, "floor": _floor, "table": _table, "pendant": _pendant}[kind](rng)
    return Shape(csg.union(parts), params)
