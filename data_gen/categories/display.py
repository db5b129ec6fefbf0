"""Procedural displays: flat monitors, TVs, wall panels, curved ultra-wides, all-in-ones and CRTs.

Variants (``params["kind"]`` and the structural keys beside it):

* ``monitor``: a flat panel (16:9, 16:10, 4:3, 5:4 or 21:9) with a rear
  housing bulge, on a neck (flat column, round post or a leaning boom) and a
  foot plate (rectangle, disc, ellipse, V/Y prongs or trapezoid).
* ``tv``: a wide thin panel on two end feet (blades, V legs or
  bent-wire loops), a central pedestal, or a low plinth bar.
* ``wall``: a panel without a stand, with a mounting plate on its back.
* ``curved``: an ultra-wide panel bent round a vertical axis, on a neck and foot.
* ``all_in_one``: a panel with a deep chin on a bent blade foot.
* ``crt``: a tube monitor/TV: a deep tapered back, a bulging glass screen in a
  bezel, an optional swivel base, side knob panel or rabbit-ear antenna.

The screen sits in a bezel as a shallow recess cut out of the front (+z) face.
"""

from __future__ import annotations

import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register

ASPECTS = {"16:9": 16 / 9, "16:10": 1.6, "4:3": 4 / 3, "5:4": 1.25, "21:9": 64 / 27}


# ----------------------------------------------------------------- helpers


def _slab(w: float, h: float, d: float, r: float, center) -> object:
    """Box of size (w, h, d) whose four edges along z are rounded with radius ``r``."""
    cx, cy, cz = center
    r = min(r, 0.49 * min(w, h))
    cyl = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            x, y = cx + sx * (w / 2 - r), cy + sy * (h / 2 - r)
            cyl.append(csg.rod((x, y, cz - d / 2), (x, y, cz + d / 2), r, segments=12))
    return csg.hull(cyl)


def _plate(poly_xz: np.ndarray, thick: float, y0: float = 0.0) -> object:
    """A flat plate: the (x, z) outline ``poly_xz`` extruded upward from ``y0``."""
    poly = np.asarray(poly_xz, float) * np.array([1.0, -1.0])  # local y becomes world -z
    return csg.extrude_xy(poly, thick, y0).rotate((-90.0, 0.0, 0.0))


def _rounded_rect(w: float, d: float, r: float, cz: float = 0.0, n: int = 5) -> np.ndarray:
    """(x, z) outline of a w-by-d rectangle with corner radius ``r``, centred at (0, cz)."""
    r = min(r, 0.49 * min(w, d))
    pts = []
    for (sx, sz, a0) in ((1, 1, 0.0), (-1, 1, 90.0), (-1, -1, 180.0), (1, -1, 270.0)):
        for a in np.radians(np.linspace(a0, a0 + 90.0, n)):
            pts.append((sx * (w / 2 - r) + r * np.cos(a), cz + sz * (d / 2 - r) + r * np.sin(a)))
    return np.array(pts)


def _ellipse(rx: float, rz: float, cz: float = 0.0, n: int = 28) -> np.ndarray:
    a = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.stack([rx * np.cos(a), cz + rz * np.sin(a)], 1)


def _bar(p0, p1, w: float, t: float) -> object:
    """Flat bar (width ``w`` along x, thickness ``t`` along z) between two points of the yz plane."""
    return csg.hull([csg.box((w, 1e-3, t), p0), csg.box((w, 1e-3, t), p1)])


def _screen_recess(panel, w: float, h: float, center_xy, z_front: float, depth: float):
    """Cut the screen, a shallow ``w`` x ``h`` recess, into the front face at ``z_front``."""
    cut = csg.box((w, h, 2 * depth), (center_xy[0], center_xy[1], z_front))
    return csg.difference(panel, [cut])


def _foot(rng: np.random.Generator, style: str, size: float, thick: float, cz: float) -> object:
    """Foot plate of a monitor/pedestal standing on y = 0 (``size`` ~ its width)."""
    if style == "rect":
        return _plate(_rounded_rect(size, size * rng.uniform(0.55, 0.8), size * 0.08, cz), thick)
    if style == "disc":
        return _plate(_ellipse(size / 2, size / 2, cz), thick)
    if style == "ellipse":
        return _plate(_ellipse(size / 2, size * rng.uniform(0.28, 0.4), cz), thick)
    if style == "trapezoid":
        dz = size * rng.uniform(0.5, 0.7)
        back, front = size * rng.uniform(0.35, 0.55), size
        return _plate(np.array([[-front / 2, cz + dz / 2], [-back / 2, cz - dz / 2],
                                [back / 2, cz - dz / 2], [front / 2, cz + dz / 2]]), thick)
    # "v": two flat prongs fanning forward from a round hub under the neck
    hub = np.array([0.0, cz - size * 0.05])
    r = size * 0.06
    prongs = []
    for sx in (-1, 1):
        tip = np.array([sx * size / 2, cz + size * rng.uniform(0.15, 0.3)])
        prongs.append(csg.hull([csg.rod((hub[0], 0, hub[1]), (hub[0], thick, hub[1]), r * 1.4, segments=14),
                                csg.rod((tip[0], 0, tip[1]), (tip[0], thick, tip[1]), r, segments=14)]))
    return csg.union(prongs)


# ------------------------------------------------------------------- kinds


def _flat_panel(rng, w: float, h: float, d: float, center, bezel: float, chin: float, bulge: float):
    """Flat panel centred at ``center`` (front at z = center.z + d/2) with a rear bulge and recessed screen."""
    cx, cy, cz = center
    panel = _slab(w, h, d, w * rng.uniform(0.004, 0.02), center)
    if bulge > 0:  # rear housing: a frustum behind the panel
        bw, bh = w * rng.uniform(0.55, 0.8), h * rng.uniform(0.5, 0.75)
        back = csg.hull([csg.box((bw, bh, 1e-3), (cx, cy - h * 0.05, cz - d / 2 + 1e-3)),
                         csg.box((bw * 0.7, bh * 0.65, 1e-3), (cx, cy - h * 0.08, cz - d / 2 - bulge))])
        panel = csg.union([panel, back])
    sw, sh = w - 2 * bezel, h - bezel - chin
    depth = max(0.25 * d, 0.004 * w)
    return _screen_recess(panel, sw, sh, (cx, cy + (chin - bezel) / 2), cz + d / 2, depth)


def _monitor_stand(rng, parts, w: float, back_z: float, y_hinge: float, thin: float) -> dict:
    """Neck from a foot plate up to a hinge block on the panel's back at height ``y_hinge``."""
    neck = str(rng.choice(["column", "round", "boom"]))
    foot = str(rng.choice(["rect", "disc", "ellipse", "v", "trapezoid"]))
    foot_t = max(thin * 1.6, w * rng.uniform(0.012, 0.02))
    nw = w * rng.uniform(0.06, 0.11)
    nt = max(thin * 2.5, w * rng.uniform(0.02, 0.035))
    z_top = back_z - nt * 0.4
    lean = rng.uniform(0.0, 0.12) * (y_hinge)  # the neck rises from in front and leans back
    z_bot = z_top + lean
    if neck == "boom":  # a post at the back of the foot, a short arm forward to the panel
        z_post = back_z - w * rng.uniform(0.1, 0.18)
        r = max(thin * 1.5, w * 0.016)
        parts.append(csg.rod((0, foot_t * 0.5, z_post), (0, y_hinge, z_post), r, segments=16))
        parts.append(csg.rod((0, y_hinge, z_post), (0, y_hinge, back_z + nt * 0.5), r, segments=16))
        parts.append(csg.sphere((0, y_hinge, z_post), r, 16))
        z_foot = z_post + w * 0.08
    elif neck == "round":
        r = max(thin * 1.5, nw * 0.28)
        parts.append(csg.rod((0, foot_t * 0.5, z_bot), (0, y_hinge, z_top), r, segments=18))
        z_foot = z_bot + w * 0.03
    else:
        parts.append(_bar((0, foot_t * 0.5, z_bot), (0, y_hinge, z_top), nw, nt))
        z_foot = z_bot + w * 0.03
    # hinge block joining the neck to the rear housing
    parts.append(csg.box((nw * 1.4, nw * 1.2, nt * 1.6), (0.0, y_hinge, back_z - nt * 0.3)))
    fsize = w * (rng.uniform(0.35, 0.55) if foot != "v" else rng.uniform(0.5, 0.75))
    parts.append(_foot(rng, foot, fsize, foot_t, z_foot))
    return {"neck": neck, "foot": foot}


def _monitor(rng: np.random.Generator) -> tuple[list, dict]:
    aspect = str(rng.choice(list(ASPECTS), p=[0.4, 0.2, 0.15, 0.1, 0.15]))
    w = rng.uniform(0.45, 0.7) * (1.3 if aspect == "21:9" else 1.0)
    h = w / ASPECTS[aspect]
    d = w * rng.uniform(0.022, 0.04)
    thin = 0.006 * w
    bezel = w * rng.uniform(0.008, 0.04)
    chin = bezel * rng.uniform(1.0, 2.5)
    bulge = w * rng.uniform(0.02, 0.07)
    lift = h * rng.uniform(0.15, 0.45)
    yc = lift + h / 2
    parts = [_flat_panel(rng, w, h, d, (0.0, yc, 0.0), bezel, chin, bulge)]
    info = _monitor_stand(rng, parts, w, -d / 2 - bulge, yc - h * rng.uniform(0.0, 0.15), thin)
    return parts, {"kind": "monitor", "aspect": aspect, **info}


def _tv(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.9, 1.45)
    h = w / ASPECTS["16:9"]
    d = w * rng.uniform(0.018, 0.045)
    thin = 0.006 * w
    bezel = w * rng.uniform(0.005, 0.025)
    stand = str(rng.choice(["feet", "pedestal", "plinth"], p=[0.5, 0.3, 0.2]))
    lift = h * (rng.uniform(0.06, 0.15) if stand != "pedestal" else rng.uniform(0.1, 0.22))
    yc = lift + h / 2
    bulge = w * rng.uniform(0.02, 0.05)
    parts = [_flat_panel(rng, w, h, d, (0.0, yc, 0.0), bezel, bezel * rng.uniform(1.0, 2.0), bulge)]
    info: dict = {"kind": "tv", "stand": stand}
    if stand == "feet":
        feet = str(rng.choice(["blade", "v", "loop"]))
        x_foot = w / 2 - w * rng.uniform(0.06, 0.2)
        reach = w * rng.uniform(0.1, 0.16)
        top = lift + h * 0.04  # feet reach a little way up into the panel
        for sx in (-1, 1):
            x = sx * x_foot
            if feet == "blade":  # a thin tapered fin seen from the side
                t = max(thin * 2, w * 0.012)
                prof = np.array([[-reach * 0.55, 0.0], [reach * 0.6, 0.0], [d * 0.3, top], [-d * 0.3, top]])
                parts.append(csg.extrude_side(prof, t).translate((x, 0.0, 0.0)))
            elif feet == "v":  # two legs splaying front and back, feet on the floor
                r = max(thin * 1.3, w * 0.007)
                for zf in (-reach * 0.6, reach * 0.6):
                    parts.append(csg.rod((x, top, 0.0), (x + sx * w * 0.03, r, zf), r, segments=12))
                    parts.append(csg.sphere((x + sx * w * 0.03, r, zf), r * 1.4, 12))
            else:  # a bent-wire loop: front and back legs joined by a floor rail
                r = max(thin * 1.2, w * 0.006)
                path = [(x, top, -d * 0.2), (x, r, -reach * 0.5), (x, r, reach * 0.6), (x, top, d * 0.2)]
                for a, b in zip(path[:-1], path[1:]):
                    parts.append(csg.rod(a, b, r, segments=12))
                parts += [csg.sphere(p, r, 12) for p in path[1:3]]
        info["feet"] = feet
    elif stand == "pedestal":
        # the column rises into the rear housing (which covers y > yc - 0.25 h)
        parts.append(_bar((0, 0.005, -d * 0.5 - bulge * 0.5), (0, lift + h * 0.38, -d / 2 - bulge * 0.5),
                          w * rng.uniform(0.08, 0.15), max(thin * 2.5, w * 0.02)))
        foot = str(rng.choice(["rect", "ellipse", "trapezoid"]))
        parts.append(_foot(rng, foot, w * rng.uniform(0.3, 0.45), max(thin * 1.6, w * 0.012), -d))
        info["foot"] = foot
    else:  # plinth: a low wide bar the panel rests in
        ph = lift + h * 0.05
        parts.append(_slab(w * rng.uniform(0.35, 0.7), ph * 2, w * rng.uniform(0.12, 0.2), ph * 0.5, (0.0, 0.0, -d * 0.3)))
        parts[-1] = csg.difference(parts[-1], [csg.box((w, ph * 2, w), (0.0, -ph, 0.0))])  # keep the upper half
    return parts, info


def _wall(rng: np.random.Generator) -> tuple[list, dict]:
    aspect = str(rng.choice(["16:9", "16:10", "21:9"], p=[0.7, 0.15, 0.15]))
    w = rng.uniform(0.6, 1.4)
    h = w / ASPECTS[aspect]
    d = w * rng.uniform(0.015, 0.04)
    bezel = w * rng.uniform(0.005, 0.03)
    parts = [_flat_panel(rng, w, h, d, (0.0, h / 2, 0.0), bezel, bezel * rng.uniform(1.0, 1.8), w * rng.uniform(0.0, 0.03))]
    # VESA-style mounting plate with two vertical rails on the back
    plate_d = w * rng.uniform(0.012, 0.025)
    pw, ph = w * rng.uniform(0.25, 0.4), h * rng.uniform(0.3, 0.5)
    z_back = -d / 2 - w * 0.02
    parts.append(csg.box((pw, ph, plate_d + w * 0.04), (0.0, h * 0.5, z_back - plate_d / 2 + w * 0.02)))
    for sx in (-1, 1):
        parts.append(csg.box((w * 0.03, ph * 1.3, plate_d), (sx * pw * 0.35, h * 0.5, z_back - plate_d * 1.4)))
    return parts, {"kind": "wall", "aspect": aspect}


def _arc_band(axis_z: float, r_front: float, r_back: float, half_angle: float, height: float, y0: float,
              n: int = 18) -> object:
    """Vertical curved band between two radii about the vertical axis through (0, axis_z).

    With ``axis_z == r_front`` the front face passes through the origin, concave toward +z.
    """
    a = np.linspace(-half_angle, half_angle, n)
    front = np.stack([r_front * np.sin(a), axis_z - r_front * np.cos(a)], 1)
    back = np.stack([r_back * np.sin(a[::-1]), axis_z - r_back * np.cos(a[::-1])], 1)
    return _plate(np.vstack([front, back]), height, y0)


def _curved(rng: np.random.Generator) -> tuple[list, dict]:
    aspect = str(rng.choice(["21:9", "32:9"], p=[0.65, 0.35]))
    ratio = ASPECTS["21:9"] if aspect == "21:9" else 32 / 9
    w = rng.uniform(0.8, 1.15)
    h = w / ratio
    radius = w * rng.uniform(0.9, 1.6)
    d = w * rng.uniform(0.018, 0.03)
    thin = 0.006 * w
    bezel = w * rng.uniform(0.006, 0.02)
    half = np.arcsin(w / 2 / radius)
    lift = h * rng.uniform(0.25, 0.5)
    panel = _arc_band(radius, radius, radius + d, half, h, lift)
    bulge = w * rng.uniform(0.025, 0.05)
    bw, bh = w * rng.uniform(0.3, 0.45), h * rng.uniform(0.45, 0.65)
    yc = lift + h / 2
    back = csg.hull([csg.box((bw, bh, 1e-3), (0.0, yc - h * 0.05, -d + 1e-3)),
                     csg.box((bw * 0.7, bh * 0.65, 1e-3), (0.0, yc - h * 0.08, -d - bulge))])
    # screen: a thinner band cut a little way into the concave face
    depth = max(0.3 * d, 0.004 * w)
    cutter = _arc_band(radius, radius - w * 0.2, radius + depth, half - bezel / radius, h - bezel * 2.2, lift + bezel * 1.2)
    parts = [csg.difference(csg.union([panel, back]), [cutter])]
    info = _monitor_stand(rng, parts, w * 0.8, -d - bulge, yc - h * 0.05, thin)
    return parts, {"kind": "curved", "aspect": aspect, "radius_over_width": float(radius / w), **info}


def _all_in_one(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.5, 0.7)
    sh = w / ASPECTS["16:9"]
    bezel = w * rng.uniform(0.01, 0.03)
    chin = sh * rng.uniform(0.12, 0.22)
    h = sh + bezel + chin
    d = w * rng.uniform(0.015, 0.03)
    thin = 0.006 * w
    lift = h * rng.uniform(0.12, 0.25)
    yc = lift + h / 2
    parts = [_flat_panel(rng, w, h, d, (0.0, yc, 0.0), bezel, chin, w * rng.uniform(0.0, 0.02))]
    # bent blade foot: an inclined plate from the panel's back down to the floor, then a tongue forward
    t = max(thin * 2, w * 0.012)
    bw = w * rng.uniform(0.22, 0.35)
    attach = np.array([0.0, yc - h * rng.uniform(0.0, 0.15), -d / 2 - t * 0.3])
    heel = np.array([0.0, t * 0.5, -d / 2 - h * rng.uniform(0.25, 0.4)])
    tongue = np.array([0.0, t * 0.5, heel[2] + h * rng.uniform(0.3, 0.45)])
    parts.append(_bar(attach, heel, bw, t))
    parts.append(csg.hull([csg.box((bw, t, t), heel), csg.box((bw, t, t), tongue)]))
    parts.append(csg.rod(heel - (bw / 2, 0, 0), heel + (bw / 2, 0, 0), t * 0.9, segments=12))
    return parts, {"kind": "all_in_one", "chin_ratio": float(chin / h)}


def _crt(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.36, 0.6)
    h = w * rng.uniform(0.78, 0.88)
    fd = w * rng.uniform(0.08, 0.16)  # front bezel depth
    depth = w * rng.uniform(0.75, 1.0)
    thin = 0.006 * max(w, depth)
    base = str(rng.choice(["swivel", "pads", "none"]))
    knobs = bool(rng.random() < 0.3)  # old TV: controls on a strip to the right of the screen
    antenna = bool(rng.random() < 0.3)
    lift = {"swivel": h * rng.uniform(0.1, 0.16), "pads": h * 0.03, "none": 0.0}[base]
    yc = lift + h / 2
    zf = 0.0  # front face
    front = _slab(w, h, fd, w * rng.uniform(0.02, 0.06), (0.0, yc, zf - fd / 2))
    rb = rng.uniform(0.45, 0.65)
    # the tube tapers to the back; its underside stays nearly flat so the set can stand on it
    back_y = lift + h * 0.03 + rb * h / 2 + h * rng.uniform(0.0, 0.05)
    tube = csg.hull([csg.box((w * 0.96, h * 0.94, 1e-3), (0.0, yc, zf - fd + 1e-3)),
                     csg.box((w * rb, h * rb, 1e-3), (0.0, back_y, zf - depth))])
    body = csg.union([front, tube])
    bezel = w * rng.uniform(0.05, 0.1)
    strip = w * rng.uniform(0.18, 0.25) if knobs else 0.0
    sw, sh = w - 2 * bezel - strip, h - 2 * bezel - h * rng.uniform(0.0, 0.06)
    sx, sy = -strip / 2, yc + (h * 0.03 if not knobs else 0.0)
    inset = fd * 0.35
    body = _screen_recess(body, sw, sh, (sx, sy), zf, inset)
    # convex glass: an ellipsoid cap whose section at the recess floor covers the whole
    # recess (semi-axes k*s >= sqrt(2) times the half-sizes), clipped to the recess
    bulge = inset * rng.uniform(1.1, 1.6)
    s_floor, k = 0.9, 1.65
    rz = bulge / (1.0 - np.sqrt(1.0 - s_floor ** 2))
    floor = zf - inset
    glass = csg.ellipsoid((sx, sy, floor - rz * np.sqrt(1.0 - s_floor ** 2)), (k * sw / 2, k * sh / 2, rz), 40)
    clip = csg.box((sw * 1.02, sh * 1.02, bulge * 4), (sx, sy, floor))
    parts = [body, glass ^ clip]
    if knobs:
        kx = w / 2 - bezel * 0.5 - strip / 2
        for i in range(int(rng.integers(2, 4))):
            ky = yc + h * 0.3 - i * h * 0.2
            parts.append(csg.rod((kx, ky, zf - 0.01), (kx, ky, zf + w * 0.03), strip * 0.22, segments=18))
    else:  # a row of small buttons on the chin
        for i in range(int(rng.integers(2, 6))):
            bx = w * 0.3 - i * w * 0.06
            parts.append(csg.rod((bx, yc - h / 2 + bezel * 0.5, zf - 0.005), (bx, yc - h / 2 + bezel * 0.5, zf + thin * 1.5),
                                 max(thin * 1.2, w * 0.012), segments=12))
    if base == "swivel":
        top = lift + h * 0.06
        parts.append(csg.revolve_y(np.array([[0.0, 0.0], [w * 0.33, 0.0], [w * 0.3, lift * 0.5],
                                             [w * 0.22, top], [0.0, top]]), 28).translate((0, 0, -depth * 0.4)))
    elif base == "pads":
        px = min(0.38, rb * 0.4) * w
        for sxp in (-1, 1):
            for pz in (-fd * 0.5, -depth * 0.8):
                parts.append(csg.rod((sxp * px, 0, pz), (sxp * px, lift + h * 0.09, pz), w * 0.03, segments=12))
    if antenna:  # rabbit ears: a dome on the top with two thin telescopic rods in a V
        az = zf - depth * rng.uniform(0.3, 0.5)
        f = (-fd - az) / (depth - fd)  # where az lies along the tapering tube
        top = (1 - f) * (yc + 0.47 * h) + f * (back_y + rb * h / 2) - h * 0.02
        parts.append(csg.ellipsoid((0.0, top, az), (w * 0.09, h * 0.07, w * 0.07), 20))
        length = w * rng.uniform(0.6, 0.9)
        spread = np.radians(rng.uniform(20, 40))
        r = 0.0055 * max(depth, top + length * np.cos(spread))  # thin, but visible once normalised
        for s in (-1, 1):
            tip = (s * length * np.sin(spread), top + length * np.cos(spread), az - length * 0.15)
            parts.append(csg.rod((0.0, top + h * 0.03, az), tip, r * 1.3, r, segments=10))
            parts.append(csg.sphere(tip, r * 1.6, 10))
    return parts, {"kind": "crt", "base": base, "knob_strip": knobs, "antenna": antenna}


@register("display")
def generate(rng: np.random.Generator) -> Shape:
    """A random display (see the module docstring for the variants)."""
    kinds = {"monitor": _monitor, "tv": _tv, "wall": _wall, "curved": _curved, "all_in_one": _all_in_one, "crt": _crt}
    kind = str(rng.choice(list(kinds), p=[0.3, 0.2, 0.1, 0.12, 0.1, 0.18]))
    parts, params = kinds[kind](rng)
    return Shape(csg.union(parts), params)
