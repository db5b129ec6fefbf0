"""Procedural loudspeakers: box cabinets, towers, speakers on stands, smart and portable speakers, sound bars.

Variants (``params["kind"]`` and the structural keys beside it):

* ``bookshelf``: a box cabinet (sharp, rounded-vertical-edge or soft edges)
  with a woofer and a dome tweeter, a front or rear bass port, on pads or not.
* ``tower``: a tall cabinet with a tweeter and two or three woofers, ports,
  standing on a plinth with spikes or on outrigger bars.
* ``stand``: a bookshelf speaker on a stand: top plate, one column, two posts
  or four rods, base plate and spikes.
* ``studio``: a monitor with a horn waveguide tweeter and a slot or round port.
* ``subwoofer``: a cube with one large driver, a large port and feet.
* ``pa``: a trapezoid PA cabinet with a horn and a handle, on a tripod pole
  stand (thin legs and braces) or on the floor.
* ``smart``: a solid of revolution (can, pod, cone, sphere on a foot) with
  grille grooves and top buttons or a light ring.
* ``portable``: a horizontal capsule with passive radiators at both ends.
* ``soundbar``: a long low bar with a row of drivers, on feet.

Drivers are cut into the baffle (+z face): each cutter is the revolved air
space above a driver, so the cut leaves a mounting ring, rolled surround,
cone and dust cap (or a waveguide and dome) behind; ports and horns are cuts too.
"""

from __future__ import annotations

import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register

SEG = 28


# ----------------------------------------------------------------- helpers


def _cabinet(w: float, h: float, d: float, edges: str, r: float, y0: float = 0.0, z0: float = 0.0) -> object:
    """Cabinet box w x h x d standing on ``y0`` (front face at z0 + d/2); ``edges``: sharp, rounded, soft."""
    c = (0.0, y0 + h / 2, z0)
    if edges == "sharp":
        return csg.box((w, h, d), c)
    r = min(r, 0.45 * min(w, h, d))
    xs, zs = (-w / 2 + r, w / 2 - r), (z0 - d / 2 + r, z0 + d / 2 - r)
    if edges == "rounded":  # vertical edges only
        return csg.hull([csg.rod((x, y0, z), (x, y0 + h, z), r, segments=16) for x in xs for z in zs])
    ys = (y0 + r, y0 + h - r)
    return csg.hull([csg.sphere((x, y, z), r, 16) for x in xs for y in ys for z in zs])


def _facing_z(solid):
    """Turn a solid built around +y (a revolved profile) to face +z."""
    return solid.rotate((90.0, 0.0, 0.0))


def _cavity(profile: np.ndarray, segments: int = SEG) -> object:
    """Cutter for a driver: the air above its cone, an (r, y) profile revolved and turned to face +z.

    The profile's upper edge lies well in front of the baffle (y > 0); its
    lower edge is the visible surface the cut leaves behind.  Cutting the
    driver's shape out of the baffle, instead of cutting a hole and setting a
    driver solid into it, keeps the union cheap and cannot trap voids.
    """
    return _facing_z(csg.revolve_y(profile, segments))


def _woofer(radius: float, rng: np.random.Generator) -> object:
    """Cutter for a cone driver facing +z centred on the baffle plane z = 0.

    From the rim inward: a shallow mounting ring, the rolled surround, the
    cone and the domed dust cap.
    """
    r = radius
    e = 0.5 * r  # well clear of the baffle: a cutter grazing it can leave a sealed skin
    cone = r * rng.uniform(0.22, 0.35)
    th = np.linspace(0.0, np.pi, 5)
    roll = np.stack([0.89 * r + 0.06 * r * np.cos(th), -0.09 * r + 0.06 * r * np.sin(th)], 1)
    cap_r = r * rng.uniform(0.22, 0.32)
    ph = np.linspace(0.0, np.pi / 2, 5)
    cap = np.stack([cap_r * np.cos(ph), -cone + 0.03 * r + min(0.55 * cap_r, cone - 0.08 * r) * np.sin(ph)], 1)
    prof = np.vstack([[[0.0, e], [1.1 * r, e], [1.1 * r, -0.03 * r], [0.97 * r, -0.03 * r], [0.97 * r, -0.09 * r]],
                      roll[1:], [[cap_r * 1.08, -cone]], cap])
    return _cavity(prof)


def _tweeter(radius: float) -> object:
    """Cutter for a dome tweeter in a shallow waveguide facing +z."""
    r = radius
    ph = np.linspace(0.0, np.pi / 2, 5)
    dome = np.stack([0.55 * r * np.cos(ph), -0.32 * r + 0.24 * r * np.sin(ph)], 1)
    prof = np.vstack([[[0.0, 0.5 * r], [1.3 * r, 0.5 * r], [1.3 * r, -0.04 * r], [1.0 * r, -0.04 * r],
                       [0.62 * r, -0.32 * r]], dome])
    return _cavity(prof, 20)


def _port(radius: float, length: float, flare: bool) -> object:
    """Cutter for a round bass port into the baffle plane z = 0, optionally with a flared mouth."""
    r = radius
    mouth = 1.45 * r if flare else r
    prof = np.array([[0.0, 0.5 * r], [mouth, 0.5 * r], [mouth, 0.0], [r, -0.35 * r if flare else 0.0],
                     [r, -length], [0.0, -length]])
    return _cavity(prof, 20)


def _horn(w: float, h: float, depth: float) -> object:
    """Cutter for a rectangular horn tapering into the baffle to a small throat."""
    # the mouth starts 1 mm behind the baffle: starting on it, the crease where the
    # taper meets the mouth would lie in the baffle's face and touch it along an edge
    cutter = csg.hull([csg.box((w, h, 3e-3), (0.0, 0.0, 0.5e-3)),
                       csg.box((w * 0.2, h * 0.25, 1e-3), (0.0, 0.0, -depth))])
    throat = csg.rod((0, 0, -depth * 1.4), (0, 0, -depth * 0.9), min(w, h) * 0.12, segments=14)
    return csg.union([cutter, throat])


def _mount(cabinet, cutters: list) -> list:
    """Cut every driver, port and horn out of the cabinet; return it as a one-part list."""
    return [csg.difference(cabinet, cutters)]


def _at(cutter, x: float, y: float, z: float):
    return cutter.translate((x, y, z))


def _spikes(points, radius: float, height: float) -> list:
    """Cone spikes, points down, with their tips on y = 0 and bases at ``height``."""
    return [csg.rod((x, height, z), (x, 0.0, z), radius, radius * 0.12, segments=12) for x, z in points]


def _pads(points, radius: float, height: float) -> list:
    return [csg.rod((x, 0.0, z), (x, height, z), radius, segments=12) for x, z in points]


def _stack(top: float, bottom: float, sizes: list, gap: float) -> tuple[list, float]:
    """Centres, from the top down, of items of half-heights ``sizes`` between ``top`` and ``bottom``.

    Returns (centres, scale): sizes are to be multiplied by ``scale`` (< 1 if they did not fit).
    """
    need = 2 * sum(sizes) + gap * (len(sizes) - 1)
    scale = min(1.0, (top - bottom - gap * (len(sizes) - 1)) / (2 * sum(sizes)))
    centres, y = [], top
    if scale == 1.0:
        y = top - (top - bottom - need) * 0.25  # leave a little more room below than above
    for s in sizes:
        centres.append(y - s * scale)
        y -= 2 * s * scale + gap
    return centres, scale


# ------------------------------------------------------------------- kinds


def _box_speaker(rng, w, h, d, y0, edges, n_woofers, port) -> list:
    """Front-ported or rear-ported box with a tweeter above ``n_woofers`` woofers."""
    cab = _cabinet(w, h, d, edges, w * rng.uniform(0.04, 0.12), y0)
    zf = d / 2
    rw = w * rng.uniform(0.33, 0.42)
    rt = w * rng.uniform(0.09, 0.13)
    rp = w * rng.uniform(0.06, 0.09)
    margin = 0.06 * h
    sizes = [rt * 1.4] + [rw * 1.12] * n_woofers + ([rp * 1.5] if port == "front" else [])
    centres, scale = _stack(y0 + h - margin, y0 + margin, sizes, 0.03 * h)
    feats = [_at(_tweeter(rt * scale), 0.0, centres[0], zf)]
    for c in centres[1:1 + n_woofers]:
        feats.append(_at(_woofer(rw * scale, rng), 0.0, c, zf))
    flare = bool(rng.random() < 0.5)
    if port == "front":
        feats.append(_at(_port(rp * scale, d * 0.5, flare), 0.0, centres[-1], zf))
    elif port == "rear":
        # the port on the back face: turned half a turn about y
        feats.append(_port(rp, d * 0.5, flare).rotate((0, 180, 0)).translate((0, y0 + h * 0.7, -zf)))
    return _mount(cab, feats)


def _bookshelf(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.15, 0.25)
    h = w * rng.uniform(1.4, 1.8)
    d = w * rng.uniform(1.0, 1.4)
    edges = str(rng.choice(["sharp", "rounded", "soft"]))
    port = str(rng.choice(["front", "rear", "none"], p=[0.45, 0.35, 0.2]))
    feet = bool(rng.random() < 0.5)
    y0 = h * 0.03 if feet else 0.0
    parts = _box_speaker(rng, w, h, d, y0, edges, 1, port)
    if feet:
        px, pz = w * 0.36, d * 0.36
        parts += _pads([(sx * px, sz * pz) for sx in (-1, 1) for sz in (-1, 1)], w * 0.06, y0 + h * 0.02)
    return parts, {"kind": "bookshelf", "edges": edges, "port": port, "feet": feet}


def _tower(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.18, 0.26)
    h = w * rng.uniform(3.6, 4.6)
    d = w * rng.uniform(1.2, 1.6)
    edges = str(rng.choice(["sharp", "rounded", "soft"]))
    n = int(rng.integers(2, 4))
    port = str(rng.choice(["front", "rear"]))
    base = str(rng.choice(["plinth", "outriggers"]))
    thin = 0.006 * h
    lift = h * rng.uniform(0.03, 0.05)
    parts = []
    if base == "plinth":
        pt = max(thin * 2, h * 0.02)
        parts.append(_cabinet(w * 1.25, pt, d * 1.15, "rounded", w * 0.05, lift - pt * 0.8))
        px, pz = w * 0.55, d * 0.5
        parts += _spikes([(sx * px, sz * pz) for sx in (-1, 1) for sz in (-1, 1)], w * 0.05, lift - pt * 0.5)
    else:  # two bars under the cabinet reaching out sideways, spikes at their tips
        bt = max(thin * 2, h * 0.018)
        for sz in (-1, 1):
            parts.append(csg.box((w * 1.6, bt, w * 0.12), (0.0, lift - bt * 0.3, sz * d * 0.35)))
        parts += _spikes([(sx * w * 0.74, sz * d * 0.35) for sx in (-1, 1) for sz in (-1, 1)], w * 0.05, lift - bt * 0.5)
    parts += _box_speaker(rng, w, h, d, lift, edges, n, port)
    return parts, {"kind": "tower", "edges": edges, "woofers": n, "port": port, "base": base}


def _stand(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.15, 0.22)
    h = w * rng.uniform(1.4, 1.7)
    d = w * rng.uniform(1.0, 1.3)
    sh = rng.uniform(0.5, 0.68)  # stand height
    thin = 0.006 * (sh + h)
    pt = max(thin * 2, 0.012)
    style = str(rng.choice(["column", "posts", "rods"]))
    parts = [csg.box((w * 1.05, pt, d * 0.9), (0.0, sh - pt / 2, 0.0))]
    bw, bd = w * rng.uniform(1.4, 1.9), d * rng.uniform(1.2, 1.5)
    lift = pt * 1.5
    parts.append(csg.box((bw, pt * 1.6, bd), (0.0, lift + pt * 0.8, 0.0)))
    lo, hi = lift + pt, sh - pt * 0.5
    if style == "column":
        parts.append(csg.box((w * rng.uniform(0.35, 0.6), hi - lo + pt, w * rng.uniform(0.35, 0.6)), (0.0, (lo + hi) / 2, 0.0)))
    elif style == "posts":
        r = w * rng.uniform(0.1, 0.15)
        for sx in (-1, 1):
            parts.append(csg.rod((sx * w * 0.28, lo - pt * 0.5, 0.0), (sx * w * 0.28, hi + pt * 0.3, 0.0), r, segments=16))
    else:
        r = max(thin * 1.4, w * 0.04)
        for sx in (-1, 1):
            for sz in (-1, 1):
                parts.append(csg.rod((sx * w * 0.4, lo - pt * 0.5, sz * d * 0.35), (sx * w * 0.4, hi + pt * 0.3, sz * d * 0.35),
                                     r, segments=12))
    parts += _spikes([(sx * bw * 0.4, sz * bd * 0.4) for sx in (-1, 1) for sz in (-1, 1)], w * 0.06, lift + pt * 0.3)
    port = str(rng.choice(["front", "rear", "none"]))
    parts += _box_speaker(rng, w, h, d, sh - pt * 0.2, str(rng.choice(["sharp", "rounded"])), 1, port)
    return parts, {"kind": "stand", "stand": style, "port": port}


def _studio(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.17, 0.28)
    h = w * rng.uniform(1.3, 1.6)
    d = w * rng.uniform(1.1, 1.4)
    edges = str(rng.choice(["rounded", "soft"]))
    cab = _cabinet(w, h, d, edges, w * rng.uniform(0.06, 0.14))
    zf = d / 2
    rw = w * rng.uniform(0.32, 0.4)
    hw, hh = w * rng.uniform(0.45, 0.6), w * rng.uniform(0.25, 0.35)
    slot = bool(rng.random() < 0.6)
    port_h = h * 0.05
    top, bottom = h * 0.95, h * 0.04 + (port_h * 2 if slot else w * 0.16)
    centres, scale = _stack(top, bottom, [hh / 2 + w * 0.02, rw * 1.12], 0.03 * h)
    feats = [_at(_horn(hw * scale, hh * scale, d * 0.12), 0.0, centres[0], zf),
             _at(_woofer(rw * scale, rng), 0.0, centres[1], zf)]
    if slot:  # a letterbox port under the woofer
        feats.append(csg.box((w * 0.6, port_h, d * 0.6), (0.0, h * 0.04 + port_h, zf)))
    else:
        for sx in (-1, 1):
            feats.append(_at(_port(w * 0.05, d * 0.4, True), sx * w * 0.3, h * 0.1, zf))
    parts = _mount(cab, feats)
    return parts, {"kind": "studio", "edges": edges, "slot_port": slot}


def _subwoofer(rng: np.random.Generator) -> tuple[list, dict]:
    s = rng.uniform(0.3, 0.45)
    w, h, d = s, s * rng.uniform(0.95, 1.15), s * rng.uniform(0.95, 1.15)
    lift = s * 0.04
    cab = _cabinet(w, h, d, str(rng.choice(["sharp", "rounded"])), s * 0.05, lift)
    zf = d / 2
    port = str(rng.choice(["round", "slot", "none"]))
    rw = s * (rng.uniform(0.3, 0.35) if port != "none" else rng.uniform(0.34, 0.4))
    feats = [_at(_woofer(rw, rng), 0.0, lift + h * (0.58 if port != "none" else 0.5), zf)]
    if port == "round":
        feats.append(_at(_port(s * 0.07, d * 0.6, True), w * 0.32, lift + h * 0.12, zf))
    elif port == "slot":
        feats.append(csg.box((w * 0.7, h * 0.05, d), (0.0, lift + h * 0.09, zf)))
    parts = _mount(cab, feats)
    parts += _pads([(sx * w * 0.38, sz * d * 0.38) for sx in (-1, 1) for sz in (-1, 1)], s * 0.05, lift * 1.3)
    return parts, {"kind": "subwoofer", "port": port}


def _pa(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.34, 0.46)
    h = w * rng.uniform(1.45, 1.75)
    d = w * rng.uniform(0.8, 1.0)
    tripod = bool(rng.random() < 0.6)
    y0 = rng.uniform(1.0, 1.35) if tripod else 0.0
    thin = 0.006 * (y0 + h)
    # trapezoid cabinet: narrower at the back, seen from above
    back = rng.uniform(0.55, 0.75)
    outline = np.array([[-w / 2, d / 2], [w / 2, d / 2], [w * back / 2, -d / 2], [-w * back / 2, -d / 2]])
    cab = csg.extrude_xy(outline * [1, -1], h, 0.0).rotate((-90, 0, 0)).translate((0, y0, 0))  # (x, z) outline, up along y
    zf = d / 2
    rw = w * rng.uniform(0.36, 0.42)
    centres, scale = _stack(y0 + h * 0.95, y0 + h * 0.05, [w * 0.15, rw * 1.12], 0.03 * h)
    feats = [_at(_horn(w * 0.55 * scale, w * 0.26 * scale, d * 0.15), 0.0, centres[0], zf),
             _at(_woofer(rw * scale, rng), 0.0, centres[1], zf)]
    parts = _mount(cab, feats)
    # carrying handle on top
    hr = max(thin * 1.4, w * 0.02)
    ht = y0 + h
    path = [(-w * 0.2, ht - hr, 0.0), (-w * 0.15, ht + w * 0.07, 0.0), (w * 0.15, ht + w * 0.07, 0.0), (w * 0.2, ht - hr, 0.0)]
    parts += [csg.rod(a, b, hr, segments=10) for a, b in zip(path[:-1], path[1:])]
    parts += [csg.sphere(p, hr, 10) for p in path[1:3]]
    if tripod:  # pole socket, pole, three legs with braces
        pr = max(thin * 1.8, 0.018)
        hub = rng.uniform(0.45, 0.6)
        parts.append(csg.rod((0, y0 - 0.06, 0), (0, y0 + 0.02, 0), pr * 1.8, segments=16))
        parts.append(csg.rod((0, hub - 0.05, 0), (0, y0 - 0.05, 0), pr, segments=14))
        spread = rng.uniform(0.45, 0.6)
        lr = max(thin * 1.5, 0.014)
        parts.append(csg.rod((0, hub - 0.08, 0), (0, hub + 0.04, 0), pr * 1.7, segments=14))
        for k in range(3):
            a = np.radians(90 + 120 * k)
            foot = np.array([spread * np.cos(a), lr, -spread * np.sin(a)])
            top = np.array([0.0, hub, 0.0])
            parts.append(csg.rod(foot, top, lr, segments=10))
            parts.append(csg.sphere(foot, lr * 1.3, 10))
            mid = foot + (top - foot) * 0.45
            parts.append(csg.rod(mid, (0.0, hub - 0.3, 0.0), lr * 0.8, segments=10))
        parts.append(csg.rod((0, hub - 0.32, 0), (0, hub - 0.05, 0), pr * 1.3, segments=12))
    return parts, {"kind": "pa", "tripod": tripod}


def _smart(rng: np.random.Generator) -> tuple[list, dict]:
    shape = str(rng.choice(["can", "pod", "cone", "sphere"]))
    r = rng.uniform(0.05, 0.09)
    if shape == "can":
        h = r * rng.uniform(1.6, 3.2)
        rb, rt = r * 0.15, r * rng.uniform(0.1, 0.35)
        th = np.linspace(0, np.pi / 2, 5)
        prof = np.vstack([[[0.0, 0.0]], np.stack([r - rb + rb * np.sin(th), rb - rb * np.cos(th)], 1),
                          np.stack([r - rt + rt * np.cos(th), h - rt + rt * np.sin(th)], 1), [[0.0, h]]])
    elif shape == "cone":
        h = r * rng.uniform(1.2, 2.0)
        top = r * rng.uniform(0.55, 0.8)
        prof = np.array([[0.0, 0.0], [r, 0.0], [r, h * 0.08], [top, h], [0.0, h]])
    else:
        # pod: a squashed ball with a flat bottom; sphere: a ball standing on a small foot
        h = r * (rng.uniform(1.0, 1.5) if shape == "pod" else 2.0)
        cut = 0.25 if shape == "pod" else 0.05
        ph = np.linspace(np.arcsin(cut - 1.0), np.pi / 2, 12)  # start where the flat bottom cuts the ball
        ys = (np.sin(ph) - np.sin(ph[0])) * h / (1 - np.sin(ph[0]))
        prof = np.vstack([[[0.0, 0.0]], np.stack([r * np.cos(ph), ys], 1)])
        prof[-1, 0] = 0.0
        h = float(ys[-1])
    body = csg.revolve_y(prof, 36)
    cutters = []
    top_y = h
    grooves = int(rng.integers(0, 4)) if shape in ("can", "cone") else 0
    g = r * 0.03
    for i in range(grooves):  # shallow grille grooves round the body
        y = h * (0.25 + 0.5 * (i + 0.5) / grooves)
        rr = float(np.interp(y, prof[1:-1, 1], prof[1:-1, 0])) if shape != "cone" else r + (top - r) * y / h
        cutters.append(csg.revolve_y(np.array([[rr - g * 1.5, y - g], [rr + g, y - g], [rr + g, y + g], [rr - g * 1.5, y + g]]), 36))
    ring = bool(rng.random() < 0.5)
    top_r = float(prof[-2, 0]) if shape in ("can", "cone") else r * 0.4
    parts_top = []
    if ring and shape in ("can", "cone"):  # light ring: a groove round the top face
        rr = top_r * 0.8
        cutters.append(csg.revolve_y(np.array([[rr - g * 2, top_y - g * 2], [rr + g * 2, top_y - g * 2],
                                               [rr + g * 2, top_y + g], [rr - g * 2, top_y + g]]), 36))
    else:  # four buttons on top
        for k in range(4):
            a = np.pi / 4 + k * np.pi / 2
            bx, bz = top_r * 0.5 * np.cos(a), top_r * 0.5 * np.sin(a)
            parts_top.append(csg.rod((bx, top_y - r * 0.05, bz), (bx, top_y + r * 0.04, bz), r * 0.09, segments=12))
    if cutters:
        body = csg.difference(body, cutters)
    parts = [body] + parts_top
    if shape == "sphere":  # the ball rests on a shallow dish stand
        parts = [p.translate((0.0, r * 0.12, 0.0)) for p in parts]
        parts.append(csg.revolve_y(np.array([[0.0, 0.0], [r * 0.55, 0.0], [r * 0.45, r * 0.22], [0.0, r * 0.22]]), 28))
    return parts, {"kind": "smart", "shape": shape, "grooves": grooves, "light_ring": bool(ring and shape in ("can", "cone"))}


def _portable(rng: np.random.Generator) -> tuple[list, dict]:
    r = rng.uniform(0.03, 0.05)
    length = r * rng.uniform(2.8, 4.2)
    flat = r * 0.15  # the underside is flattened so it lies still
    body = csg.rod((-length / 2, r, 0), (length / 2, r, 0), r, segments=32)
    body = csg.difference(body, [csg.box((length * 2, r, r * 4), (0.0, flat - r / 2, 0.0))])
    feats = []
    for sx in (-1, 1):  # passive radiators in both end faces
        rot = (0.0, 90.0 * sx, 0.0)  # +z onto +x or -x
        feats.append(_woofer(r * 0.8, rng).rotate(rot).translate((sx * length / 2, r, 0.0)))
    parts = _mount(body, feats)
    # a row of buttons along the top
    for i in range(int(rng.integers(2, 5))):
        bx = (i - 1.5) * r * 0.45
        parts.append(csg.rod((bx, r * 1.9, 0.0), (bx, r * 2.06, 0.0), r * 0.12, segments=12))
    strap = bool(rng.random() < 0.5)
    if strap:  # a carrying strap arching over the back of the top, its ends sunk into the body
        t = r * 0.1
        z = -0.5 * r
        pts = [(-0.32 * length, 1.75 * r, z), (-0.24 * length, 2.25 * r, z), (0.24 * length, 2.25 * r, z), (0.32 * length, 1.75 * r, z)]
        for a, b in zip(pts[:-1], pts[1:]):
            parts.append(csg.rod(a, b, t, segments=10))
        parts += [csg.sphere(p, t, 10) for p in pts[1:3]]
    return parts, {"kind": "portable", "strap": strap}


def _soundbar(rng: np.random.Generator) -> tuple[list, dict]:
    w = rng.uniform(0.7, 1.1)
    h = w * rng.uniform(0.055, 0.09)
    d = w * rng.uniform(0.08, 0.12)
    section = str(rng.choice(["rect", "wedge", "pill"]))
    lift = h * 0.08
    zf = d / 2
    if section == "rect":
        body = _cabinet(w, h, d, "rounded", h * 0.15, lift)
    elif section == "wedge":  # the top slopes down to the back
        prof = np.array([[zf, lift], [zf, lift + h], [zf - d * 0.35, lift + h], [-zf, lift + h * 0.6], [-zf, lift]])
        body = csg.extrude_side(prof, w)
    else:  # rounded back, flat front
        rr = h / 2
        body = csg.hull([csg.rod((-w / 2, lift + rr, -zf + rr), (w / 2, lift + rr, -zf + rr), rr, segments=24),
                         csg.box((w, h, d * 0.04), (0.0, lift + rr, zf - d * 0.02))])
    n = int(rng.choice([2, 3, 4, 5]))
    rd = min(h * 0.36, w * 0.8 / (2.6 * n))
    feats = []
    xs = np.linspace(-w * 0.38, w * 0.38, n)
    for x in xs:
        feats.append(_at(_woofer(rd, rng), float(x), lift + h / 2, zf))
    tweeters = bool(rng.random() < 0.5 and n <= 4)
    if tweeters:
        for x in (xs[:-1] + xs[1:]) / 2:
            feats.append(_at(_tweeter(rd * 0.45), float(x), lift + h / 2, zf))
    parts = _mount(body, feats)
    parts += _pads([(sx * w * 0.35, 0.0) for sx in (-1, 1)], h * 0.12, lift * 1.5)
    return parts, {"kind": "soundbar", "section": section, "drivers": n, "tweeters": tweeters}


@register("loudspeaker")
def generate(rng: np.random.Generator) -> Shape:
    """A random loudspeaker (see the module docstring for the variants)."""
    kinds = {"bookshelf": _bookshelf, "tower": _tower, "stand": _stand, "studio": _studio, "subwoofer": _subwoofer,
             "pa": _pa, "smart": _smart, "portable": _portable, "soundbar": _soundbar}
    kind = str(rng.choice(list(kinds), p=[0.2, 0.15, 0.1, 0.1, 0.08, 0.09, 0.12, 0.06, 0.1]))
    parts, params = kinds[kind](rng)
    return Shape(csg.union(parts), params)
