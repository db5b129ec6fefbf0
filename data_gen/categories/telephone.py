"""Procedural telephones: smartphones, candybar and flip phones, desk, rotary and cordless phones.

Variants (``params["kind"]`` and the structural keys beside it):

* ``smartphone``: a rounded slab standing upright, flat or soft edges; either
  ``modern`` (thin bezel, earpiece slot, camera island with one to three
  lenses) or ``classic`` (wide bezels, home button, single lens); side buttons.
* ``candybar``: a feature phone with a screen, a navigation disc with soft
  keys and a 4 x 3 grid of raised keys; sometimes an antenna stub.
* ``flip``: ``open`` (keypad half below a hinge barrel, the screen half leaning
  back) or ``closed`` (two stacked halves, hinge barrel, outer display).
* ``desk``: an office phone: a wedge base, keys and a display on the slope, a
  handset on the left and a coiled cord down to the base.
* ``rotary``: a vintage phone: a tapered body, a dial with finger holes, a
  handset across twin cradle prongs and a coiled cord.
* ``cordless``: a handset with keys and an antenna nub leaning in a charging dock.

Handheld phones stand upright (long axis +y) with their screen or keys on
+z; desk phones rest on y = 0 with their keys toward the front (+z).
"""

from __future__ import annotations

import manifold3d as m3
import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register


# ----------------------------------------------------------------- helpers


def _slab(w: float, h: float, t: float, r: float, center=(0.0, 0.0, 0.0), soft: bool = False) -> object:
    """Rounded-rectangle slab: w x h in the xy-plane, ``t`` thick along z.

    ``soft`` rounds the rim too: the outline is narrower at both faces.
    """
    cx, cy, cz = center
    r = min(r, 0.49 * min(w, h))
    cyl = []
    layers = [(t / 2, 0.0)] if not soft else [(t * 0.3, 0.0), (t / 2, min(t * 0.3, r * 0.5))]
    for half, shrink in layers:
        for sx in (-1, 1):
            for sy in (-1, 1):
                x, y = cx + sx * (w / 2 - r), cy + sy * (h / 2 - r)
                cyl.append(m3.Manifold.cylinder(2 * half, r - shrink, r - shrink, 16, True).translate((x, y, cz)))
    return csg.hull(cyl)


def _coil(a, b, sag, coil_r: float, wire_r: float, pitch: float) -> object:
    """Coiled cord: a helix wound round the cubic curve a -> a+sag ... b+sag -> b."""
    a, b, sag = (np.asarray(v, float) for v in (a, b, sag))
    ctrl = np.array([a, a + sag, b + sag, b])
    dense = np.linspace(0.0, 1.0, 200)[:, None]
    curve = ((1 - dense) ** 3) * ctrl[0] + 3 * ((1 - dense) ** 2) * dense * ctrl[1] + 3 * (1 - dense) * dense ** 2 * ctrl[2] + dense ** 3 * ctrl[3]
    seg = np.linalg.norm(np.diff(curve, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    turns = max(3, int(arc[-1] / pitch))
    per_turn = 8
    s = np.linspace(0.0, arc[-1], turns * per_turn + 1)
    centre = np.stack([np.interp(s, arc, curve[:, j]) for j in range(3)], 1)
    tang = np.gradient(centre, axis=0)
    tang /= np.linalg.norm(tang, axis=1, keepdims=True)
    u, v = csg.transport_frames(tang)  # a twist-free frame along the curve, then the helix round it
    i = np.arange(len(s))
    phase = 2 * np.pi * i / per_turn
    # the coil tapers to nothing over the first and last turn, so the tube starts
    # and ends on the curve, inside the parts it joins
    k = np.minimum(1.0, np.minimum(i, len(s) - 1 - i) / per_turn)[:, None]
    pts = centre + coil_r * k * (np.cos(phase)[:, None] * u + np.sin(phase)[:, None] * v)
    return csg.tube(pts, wire_r, 6)


def _keypad(rows: int, cols: int, pitch_x: float, pitch_y: float, key_w: float, key_h: float, height: float,
            origin, r: float | None = None) -> list:
    """Raised keys in a grid on a face at z = origin.z (facing +z), top row centred at origin."""
    ox, oy, oz = origin
    keys = []
    for i in range(rows):
        for j in range(cols):
            x = ox + (j - (cols - 1) / 2) * pitch_x
            y = oy - i * pitch_y
            keys.append(_slab(key_w, key_h, height * 2, r if r is not None else min(key_w, key_h) * 0.3, (x, y, oz)))
    return keys


def _screen(body, w: float, h: float, center_xy, z_face: float, depth: float):
    """Cut a shallow screen recess into the face at ``z_face`` (facing +z)."""
    return csg.difference(body, [csg.box((w, h, depth * 2), (center_xy[0], center_xy[1], z_face))])


def _handset(length: float, rng: np.random.Generator) -> tuple[object, dict]:
    """Telephone handset lying along z, cups facing down (-y), its handle's axis through the origin.

    Returns the solid and anchor points (mouth end underside for the cord).
    """
    hr = length * rng.uniform(0.065, 0.085)  # handle radius
    cup_r = length * rng.uniform(0.12, 0.15)
    arch = length * rng.uniform(0.0, 0.06)  # handle bows upward in the middle
    end = length / 2 - cup_r
    handle = [csg.hull([csg.ellipsoid((0.0, 0.0, -end), (hr * 1.2, hr, hr * 1.5), 14),
                        csg.ellipsoid((0.0, arch, 0.0), (hr * 1.1, hr, hr), 14)]),
              csg.hull([csg.ellipsoid((0.0, arch, 0.0), (hr * 1.1, hr, hr), 14),
                        csg.ellipsoid((0.0, 0.0, end), (hr * 1.2, hr, hr * 1.5), 14)])]
    cups = []
    for z in (-end, end):  # ear cup and mouth cup: a flared disc under each end
        cups.append(csg.hull([csg.sphere((0.0, 0.0, z), hr * 1.25, 14),
                              csg.rod((0.0, -hr * 1.6, z), (0.0, -hr * 2.1, z), cup_r, segments=20)]))
    solid = csg.union(handle + cups)
    return solid, {"bottom": -hr * 2.1, "mouth": np.array([0.0, -hr * 0.5, end + cup_r * 0.4]), "radius": hr}


# ------------------------------------------------------------------- kinds


def _smartphone(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.064, 0.08)
    h = w * rng.uniform(1.95, 2.2)
    t = rng.uniform(0.0075, 0.011)
    style = str(rng.choice(["modern", "classic"], p=[0.7, 0.3]))
    soft = bool(rng.random() < 0.5)
    r = w * (rng.uniform(0.1, 0.18) if style == "modern" else rng.uniform(0.12, 0.2))
    y0 = h / 2
    body = _slab(w, h, t, r, (0.0, y0, 0.0), soft)
    bump = 0.0085 * h  # smallest relief that survives normalisation
    zf = t / 2  # front face (a soft slab's faces are flat, only narrower)
    cuts = []
    if style == "modern":
        side = w * rng.uniform(0.025, 0.045)
        cuts.append(csg.box((w - 2 * side, h - 2 * side * 1.2, bump * 2), (0.0, y0, zf)))
        cuts.append(csg.box((w * 0.16, h * 0.008 + 0.0008, bump * 4), (0.0, h - side * 0.6, zf)))  # earpiece slot
    else:
        side = w * rng.uniform(0.05, 0.07)
        top, bot = h * rng.uniform(0.11, 0.14), h * rng.uniform(0.11, 0.14)
        cuts.append(csg.box((w - 2 * side, h - top - bot, bump * 2), (0.0, bot + (h - top - bot) / 2, zf)))
        cuts.append(csg.rod((0, bot / 2, zf - bump), (0, bot / 2, zf + t), bot * 0.3, segments=20))  # home button
        cuts.append(csg.box((w * 0.2, h * 0.01, bump * 4), (0.0, h - top / 2, zf)))
    body = csg.difference(body, cuts)
    parts = [body]
    zb = -zf
    # camera on the back (-z), top right as seen from the front
    lenses = 1 if style == "classic" else int(rng.integers(1, 4))
    lr = w * rng.uniform(0.06, 0.09)
    if lenses > 1:  # a raised island: two lenses stacked, or three in a triangle
        ih = lr * 5.2
        iw = ih if lenses == 3 else lr * 2.6
        cx, cy = w / 2 - w * 0.08 - iw / 2, h - w * 0.08 - ih / 2
        parts.append(_slab(iw, ih, bump * 2, lr * 1.1, (cx, cy, zb)))
        col = cx - iw / 4 if lenses == 3 else cx
        spots = [(col, cy + ih / 4), (col, cy - ih / 4)] + ([(cx + iw / 4, cy)] if lenses == 3 else [])
        for x, y in spots:
            parts.append(csg.rod((x, y, zb - bump * 0.5), (x, y, zb - bump * 2), lr, segments=16))
    else:
        cx, cy = w / 2 - w * 0.12 - lr, h - w * 0.12 - lr
        parts.append(csg.rod((cx, cy, zb + bump), (cx, cy, zb - bump * 1.2), lr * 1.25, segments=16))
    # side buttons: power on +x, volume rocker on -x
    for sx, yc, length in ((1, h * 0.72, h * 0.08), (-1, h * 0.75, h * 0.12)):
        parts.append(csg.box((bump * 2.2, length, t * 0.35), (sx * (w / 2), yc, 0.0)))
    return parts, {"kind": "smartphone", "style": style, "soft_edges": soft, "lenses": lenses}


def _keys_block(w: float, y_top: float, z: float, key_h: float, rng) -> list:
    """Navigation disc, two soft keys and a 4 x 3 key grid below ``y_top`` on the face at ``z``."""
    nav_r = w * rng.uniform(0.14, 0.18)
    ny = y_top - nav_r * 1.1
    parts = [csg.rod((0, ny, z - key_h), (0, ny, z + key_h), nav_r, segments=24)]
    for sx in (-1, 1):  # soft keys either side of the disc
        parts.append(_slab(w * 0.2, nav_r * 0.7, key_h * 2, nav_r * 0.2, (sx * w * 0.32, ny, z)))
    pitch_x = w * 0.27
    kw = pitch_x * rng.uniform(0.72, 0.85)
    pitch_y = kw * rng.uniform(0.65, 0.8)
    parts += _keypad(4, 3, pitch_x, pitch_y, kw, pitch_y * 0.72, key_h, (0.0, ny - nav_r * 1.1 - pitch_y * 0.6, z))
    return parts


def _candybar(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.044, 0.052)
    h = w * rng.uniform(2.1, 2.5)
    t = w * rng.uniform(0.28, 0.4)
    key_h = 0.0085 * h
    body = _slab(w, h, t, w * rng.uniform(0.12, 0.3), (0.0, h / 2, 0.0), soft=True)
    sw, sh = w * 0.78, h * rng.uniform(0.26, 0.32)
    sy = h - h * 0.1 - sh / 2
    body = _screen(body, sw, sh, (0.0, sy), t / 2, key_h)
    body = csg.difference(body, [csg.box((w * 0.25, h * 0.012, t), (0.0, h - h * 0.045, t / 2))])  # earpiece
    parts = [body] + _keys_block(w, sy - sh / 2 - h * 0.02, t / 2, key_h, rng)
    antenna = bool(rng.random() < 0.35)
    if antenna:  # stubby antenna on the top right
        ar = w * rng.uniform(0.06, 0.09)
        parts.append(csg.rod((w * 0.3, h - ar, -t * 0.1), (w * 0.3, h + h * rng.uniform(0.08, 0.18), -t * 0.1), ar, ar * 0.75, segments=14))
    return parts, {"kind": "candybar", "antenna": antenna}


def _flip(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.045, 0.052)
    hl = w * rng.uniform(1.8, 2.1)  # each half's height
    t = w * rng.uniform(0.2, 0.28)  # each half's thickness
    key_h = 0.008 * 2 * hl
    hinge_r = t * 0.6
    state = str(rng.choice(["open", "closed"], p=[0.65, 0.35]))
    if state == "open":
        lower = _slab(w, hl, t, w * 0.15, (0.0, hl / 2, 0.0), soft=True)
        parts = [lower] + _keys_block(w, hl - hl * 0.12, t / 2, key_h, rng)
        hinge_y = hl + hinge_r * 0.2
        parts.append(csg.rod((-w * 0.46, hinge_y, -t * 0.1), (w * 0.46, hinge_y, -t * 0.1), hinge_r, segments=18))
        lean = rng.uniform(10.0, 25.0)
        upper = _slab(w, hl, t * 0.85, w * 0.15, (0.0, hl / 2 + hinge_r * 0.3, 0.0), soft=True)
        upper = _screen(upper, w * 0.8, hl * 0.62, (0.0, hl * 0.58), t * 0.425, key_h)
        # lean the screen half back about the hinge axis (+y tips toward -z)
        parts.append(upper.rotate((-lean, 0.0, 0.0)).translate((0.0, hinge_y, -t * 0.1)))
        info = {"lean_deg": float(lean)}
    else:
        # two halves face to face (overlapping a little so they fuse)
        body = csg.union([_slab(w, hl, t * 1.1, w * 0.15, (0.0, hl / 2, -t / 2), soft=True),
                          _slab(w, hl, t, w * 0.15, (0.0, hl / 2, t / 2), soft=True)])
        # outer display and camera lens on the front of the top half
        body = _screen(body, w * 0.55, hl * 0.3, (0.0, hl * 0.62), t, key_h)
        parts = [body, csg.rod((w * 0.22, hl * 0.9, t - key_h), (w * 0.22, hl * 0.9, t + key_h * 0.8), w * 0.07, segments=14)]
        parts.append(csg.rod((-w * 0.46, hl - hinge_r * 0.6, 0.0), (w * 0.46, hl - hinge_r * 0.6, 0.0), hinge_r * 1.5, segments=18))
        info = {}
    return parts, {"kind": "flip", "state": state, **info}


def _desk(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.18, 0.24)
    d = rng.uniform(0.17, 0.22)
    hf, hb = rng.uniform(0.02, 0.035), rng.uniform(0.065, 0.095)
    span = max(w, d)
    thin = 0.0055 * span
    k = d * 0.12  # flat strip along the back
    prof = np.array([[d / 2, 0.0], [d / 2, hf], [-d / 2 + k, hb], [-d / 2, hb], [-d / 2, 0.0]])
    base = csg.extrude_side(prof, w)
    slope = np.arctan2(hb - hf, d - k)
    slope_len = float(np.hypot(hb - hf, d - k))
    mid = np.array([0.0, (hf + hb) / 2, (d / 2 + (-d / 2 + k)) / 2])

    def on_slope(solid, x: float, s: float):
        """Put a solid built on a local +y-facing plane onto the slope at (x, slope coordinate s)."""
        # local z runs down the slope toward the front; s = 0 is the middle of the slope
        return solid.rotate((np.degrees(slope), 0.0, 0.0)).translate(
            tuple(mid + [x, -np.sin(slope) * s, np.cos(slope) * s]))

    key_h = max(thin, 0.003)
    hs_len = d * rng.uniform(0.9, 1.05)
    left = -w / 2 + hs_len * 0.14 + 0.01  # handset axis x
    pad_w = (w / 2 - (left + hs_len * 0.14)) * 0.75
    pad_x = (left + hs_len * 0.14 + w / 2) / 2
    pitch = pad_w / 3
    keys = []
    for i in range(4):
        for j in range(3):
            ks = slope_len * 0.02 + (i - 1.5) * pitch * 0.85 + slope_len * 0.08
            keys.append(on_slope(csg.box((pitch * 0.7, key_h * 2, pitch * 0.55), (0.0, 0.0, 0.0)), pad_x + (j - 1) * pitch, ks))
    # display window near the back of the slope
    disp = on_slope(csg.box((pad_w, key_h * 2, slope_len * 0.18), (0.0, 0.0, 0.0)), pad_x, -slope_len * 0.3)
    base = csg.difference(base, [disp])
    # function keys in a column beside the pad
    side_keys = [on_slope(csg.box((pitch * 0.4, key_h * 2, pitch * 0.3), (0.0, 0.0, 0.0)), w / 2 - pitch * 0.35, (i - 2) * pitch * 0.55 + slope_len * 0.1)
                 for i in range(int(rng.integers(3, 6)))]
    # handset lying down the slope on the left, cups resting in the base
    hs, anchor = _handset(hs_len, rng)
    lift = -anchor["bottom"] - key_h * 0.8
    parts = [base, on_slope(hs.translate((0.0, lift, 0.0)), left, 0.0)] + keys + side_keys
    # coiled cord from the mouth end down the left side into the base
    a_local = anchor["mouth"] + (0.0, lift, 0.0)
    ca, sa = np.cos(slope), np.sin(slope)
    a = mid + np.array([left, a_local[1] * ca - a_local[2] * sa, a_local[1] * sa + a_local[2] * ca])
    coil_r = max(thin * 1.4, 0.004)
    wire = max(thin * 0.5, 0.0012)
    # into the left side near the front, high enough that the coil clears the desk
    b = np.array([-w / 2 + 0.004, max(hf * 0.6, coil_r + wire + 0.002), d * 0.25])
    sag = np.array([-0.05, 0.0, 0.03])
    parts.append(_coil(a, b, sag, coil_r, wire, wire * 4.0))
    return parts, {"kind": "desk", "side_keys": len(side_keys)}


def _rotary(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.18, 0.23)
    d = w * rng.uniform(0.95, 1.15)
    h = w * rng.uniform(0.42, 0.55)
    thin = 0.0055 * max(w, d, h * 1.6)
    top_w, top_d = w * rng.uniform(0.55, 0.7), d * rng.uniform(0.45, 0.6)
    back = -d * 0.1
    body = csg.hull([csg.box((w, h * 0.1, d), (0.0, h * 0.05, 0.0)),
                     _slab(top_w, top_d, h * 0.1, top_d * 0.2, (0.0, 0.0, 0.0)).rotate((90, 0, 0)).translate((0.0, h, back))])
    # the dial sits on the sloping front face
    # (the face runs from the bottom block's front top edge up to the top slab's front edge)
    slope = np.arctan2(0.95 * h, d / 2 - (back + top_d / 2))
    dial_r = min(w * 0.3, 0.4 * 0.95 * h / np.sin(slope))
    fy = h * 0.55
    fz = d / 2 - (fy - 0.1 * h) / np.tan(slope)
    n = np.array([0.0, np.cos(slope), np.sin(slope)])  # outward normal of the front face
    centre = np.array([0.0, fy, fz])
    tilt = (np.degrees(slope) - 90.0, 0.0, 0.0)  # local +z onto the face normal

    def on_face(solid, lift: float = 0.0):
        return solid.rotate(tilt).translate(tuple(centre + n * lift))

    dial_t = max(thin * 2, dial_r * 0.12)
    dial = csg.rod((0, 0, -dial_t), (0, 0, dial_t), dial_r, segments=32)
    holes = []
    for i in range(10):  # finger holes round most of the dial, a gap at the finger stop
        a = np.radians(60 + i * 28)
        holes.append(csg.rod((dial_r * 0.72 * np.cos(a), dial_r * 0.72 * np.sin(a), 0.0),
                             (dial_r * 0.72 * np.cos(a), dial_r * 0.72 * np.sin(a), dial_t * 2), dial_r * 0.12, segments=12))
    dial = csg.difference(dial, holes)
    parts = [body, on_face(dial), on_face(csg.rod((0, 0, 0), (0, 0, dial_t * 1.6), dial_r * 0.35, segments=24))]
    # cradle: two prongs on top, the handset across them along x
    hs_len = w * rng.uniform(0.95, 1.15)
    hs, anchor = _handset(hs_len, rng)
    prong_h = h * rng.uniform(0.12, 0.2)
    pr = max(thin * 1.6, 0.006)
    for sx in (-1, 1):
        x = sx * top_w * 0.32
        parts.append(csg.rod((x, h - h * 0.05, back), (x, h + prong_h, back), pr, segments=12))
    hr = anchor["radius"]
    hs_y = h + prong_h + hr * 0.6
    parts.append(hs.rotate((0.0, 90.0, 0.0)).translate((0.0, hs_y, back)))  # handset's z onto x
    # cord: from the handset's mouth end (now at +x) to the side of the body
    m = anchor["mouth"]
    a = np.array([m[2], hs_y + m[1], back])
    b = np.array([w / 2 - 0.006, h * 0.08, back + d * 0.2])
    coil_r = max(thin * 1.4, 0.0045)
    wire = max(thin * 0.5, 0.0013)
    parts.append(_coil(a, b, np.array([0.05, -0.02, 0.04]), coil_r, wire, wire * 4.0))
    return parts, {"kind": "rotary", "dial_radius_over_width": float(dial_r / w)}


def _cordless(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.045, 0.055)
    h = w * rng.uniform(2.8, 3.4)
    t = w * rng.uniform(0.4, 0.55)
    key_h = 0.008 * h
    hs = _slab(w, h, t, w * rng.uniform(0.2, 0.45), (0.0, h / 2, 0.0), soft=True)
    sw, sh = w * 0.72, h * rng.uniform(0.18, 0.24)
    sy = h - h * 0.12 - sh / 2
    hs = _screen(hs, sw, sh, (0.0, sy), t / 2, key_h)
    hs = csg.difference(hs, [csg.box((w * 0.3, h * 0.01, t), (0.0, h - h * 0.05, t / 2))])
    keys = _keys_block(w, sy - sh / 2 - h * 0.03, t / 2, key_h, rng)
    nub = bool(rng.random() < 0.5)
    extra = []
    if nub:  # antenna nub on top
        ar = w * 0.12
        extra.append(csg.rod((w * 0.28, h - ar, -t * 0.15), (w * 0.28, h + h * 0.08, -t * 0.15), ar, ar * 0.8, segments=14))
    handset = csg.union([hs] + keys + extra)
    # dock: a low rounded block with a slot the handset leans in
    dw, dd = w * rng.uniform(1.6, 2.2), t * rng.uniform(2.6, 3.5)
    dh = h * rng.uniform(0.12, 0.18)
    dock = csg.hull([csg.rod((sx * (dw / 2 - dd * 0.3), 0.0, sz * (dd / 2 - dd * 0.3)),
                             (sx * (dw / 2 - dd * 0.3), dh, sz * (dd / 2 - dd * 0.3)), dd * 0.3, segments=14)
                     for sx in (-1, 1) for sz in (-1, 1)])
    lean = rng.uniform(8.0, 20.0)
    sink = dh * 0.6  # how deep the handset sits in the dock
    parts = [dock, handset.rotate((-lean, 0.0, 0.0)).translate((0.0, dh - sink, -dd * 0.05))]
    return parts, {"kind": "cordless", "antenna": nub, "lean_deg": float(lean)}


@register("telephone")
def generate(rng: np.random.Generator) -> Shape:
    """A random telephone (see the module docstring for the variants)."""
    kinds = {"smartphone": _smartphone, "candybar": _candybar, "flip": _flip, "desk": _desk,
             "rotary": _rotary, "cordless": _cordless}
    kind = str(rng.choice(list(kinds), p=[0.35, 0.15, 0.13, 0.15, 0.1, 0.12]))
    parts, params = kinds[kind](rng)
    return Shape(csg.union(parts), params)
