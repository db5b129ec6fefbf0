"""Procedural benches: park benches (slatted seat and reclined slatted back on
2-3 side frames, optional arms), backless benches (plank or slatted top on four
legs, slab ends with an arched cut-out, or trestles; optional stretchers and a
lower shelf), picnic benches (plank seat on A-frame legs with braces), and
storage benches (a chest with raised front panels, drawers or open cubbies,
plinth / feet / flush base, optional back, arms and seat cushion).
"""

from __future__ import annotations

import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register

EPS = 0.006  # overlap between touching parts so they fuse (bench length ~1-1.8 m)


def _strip(p0, p1, width, thick, x):
    """Flat bar seen from the side: from p0 to p1 (each (z, y)), ``width`` across, ``thick`` along x.

    The ends are extended by width / 2 so that bars meeting at a joint overlap.
    """
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    u = (p1 - p0) / np.linalg.norm(p1 - p0)
    n = np.array([-u[1], u[0]]) * width / 2
    a, b = p0 - u * width / 2, p1 + u * width / 2
    return csg.extrude_side(np.array([a + n, b + n, b - n, a - n]), thick).translate((x, 0.0, 0.0))


def _frame_xs(length, inset, pairs):
    return [float(x) for x in np.linspace(-length / 2 + inset, length / 2 - inset, pairs)]


def _seat_slats(rng, length, z0, z1, y_top, params):
    """Slats along x covering z0..z1 with gaps; returns the parts."""
    n = int(rng.integers(3, 7))
    gap = float(rng.uniform(0.015, 0.03))
    sw = (z1 - z0 - (n - 1) * gap) / n
    st = float(rng.uniform(0.022, 0.035))
    params.update(seat_slats=n)
    return [csg.box_between(-length / 2, length / 2, y_top - st, y_top, z0 + k * (sw + gap), z0 + k * (sw + gap) + sw) for k in range(n)], st


def _park(rng, params):
    """Slatted seat and reclined slatted back carried by 2-3 cast side frames."""
    L = float(rng.uniform(1.2, 1.9))
    D = float(rng.uniform(0.45, 0.6))
    h = float(rng.uniform(0.42, 0.47))
    bh = float(rng.uniform(0.35, 0.55))
    tilt = np.radians(float(rng.uniform(8.0, 20.0)))
    pairs = 3 if L > 1.55 and rng.random() < 0.7 else 2
    ft = float(rng.uniform(0.035, 0.06))  # frame thickness along x
    fw = float(rng.uniform(0.04, 0.06))  # frame bar width
    arms = bool(rng.random() < 0.5)
    ah = float(rng.uniform(0.2, 0.26))
    slats, st = _seat_slats(rng, L, -D / 2 + 0.02, D / 2, h, params)
    parts = list(slats)
    zf, zb = D / 2 - 0.07, -D / 2 + 0.06
    y_sup = h - st - fw / 2 + EPS  # seat support bar just under the slats
    back0 = np.array([zb, y_sup])
    back_dir = np.array([-np.sin(tilt), np.cos(tilt)])
    back1 = back0 + back_dir * (bh + (h - y_sup))
    foot_r = np.array([zb - float(rng.uniform(0.0, 0.12)), 0.0])
    inset = float(rng.uniform(0.06, 0.16))
    for k, x in enumerate(_frame_xs(L, inset, pairs)):
        end = k in (0, pairs - 1)
        front_top = h + ah if (arms and end) else y_sup
        bars = [
            _strip((zf + 0.02, -0.05), (zf, front_top), fw, ft, x),  # front leg (cut at the floor)
            _strip(foot_r - (0.0, 0.05), back0, fw, ft, x),  # rear leg
            _strip(back0, back1, fw, ft, x),  # back support
            _strip((zf + 0.03, y_sup), (zb, y_sup), fw, ft, x),  # seat support
        ]
        if arms and end:
            # armrest from the front post back to the reclined support at the same height
            t = (h + ah - back0[1]) / back_dir[1]
            zr = back0[0] + back_dir[0] * t
            bars.append(_strip((zf + 0.05, h + ah), (zr, h + ah), fw * 0.9, ft * 1.4, x))
        parts += bars  # trimmed at the floor at the end
    # back slats: boards along x, laid on the front of the reclined supports
    nb = int(rng.integers(2, 6))
    bsh = float(rng.uniform(0.05, 0.1)) if nb <= 3 else float(rng.uniform(0.04, 0.07))
    bst = float(rng.uniform(0.02, 0.03))
    normal = np.array([np.cos(tilt), np.sin(tilt)])  # forward-facing normal of the back line
    run = np.linalg.norm(back1 - back0)
    for s in np.linspace(run - bsh / 2 - 0.01, h - y_sup + 0.1 + bsh / 2, nb):
        c = back0 + back_dir * s + normal * (fw / 2 + bst / 2 - EPS)
        slat = csg.box((L, bsh, bst), (0.0, 0.0, 0.0)).rotate((-np.degrees(tilt), 0.0, 0.0))
        parts.append(slat.translate((0.0, float(c[1]), float(c[0]))))
    params.update(length=round(L, 3), leg_pairs=pairs, back_slats=nb, arms=arms, tilt=round(float(np.degrees(tilt)), 1))
    return parts


def _plank_top(rng, L, D, h, cleat_x, params):
    """Solid plank, or slats on two cross cleats at +-cleat_x (right over the supports)."""
    if rng.random() < 0.65:
        t = float(rng.uniform(0.04, 0.08))
        params["top"] = "plank"
        return [csg.box_between(-L / 2, L / 2, h - t, h, -D / 2, D / 2)], t
    slats, st = _seat_slats(rng, L, -D / 2, D / 2, h, params)
    cleat = 0.04
    for x in (-cleat_x, cleat_x):
        slats.append(csg.box_between(x - 0.035, x + 0.035, h - st - cleat, h - st + EPS, -D / 2 + 0.01, D / 2 - 0.01))
    params["top"] = "slatted"
    return slats, st + cleat


def _backless(rng, params):
    """Flat bench: plank/slatted top on four legs, slab ends or trestles."""
    # long and narrow (depth < 1/3 of the length) so it does not read as a coffee table
    L = float(rng.uniform(1.2, 1.9))
    D = float(rng.uniform(0.28, 0.4))
    h = float(rng.uniform(0.4, 0.48))
    legs = str(rng.choice(["four_legs", "slab", "trestle"]))
    overhang = float(rng.uniform(0.03, 0.15))
    xe = L / 2 - overhang
    r = float(rng.uniform(0.018, 0.03))  # four-leg radius
    parts, t = _plank_top(rng, L, D, h, xe - r if legs == "four_legs" else xe, params)
    under = h - t + EPS  # legs reach this high (into the top)
    shelf = bool(rng.random() < 0.2) and legs != "trestle"  # shoe-bench shelf
    if legs == "four_legs":
        splay = float(rng.uniform(0.0, 0.06)) if rng.random() < 0.4 else 0.0
        ze = D / 2 - r - 0.02
        for sx in (-1, 1):
            for sz in (-1, 1):
                top = (sx * (xe - r), under, sz * ze)
                bot = (sx * (xe - r + splay), 0.0, sz * (ze + splay * 0.5))
                parts.append(csg.rod(bot, top, r * 0.8, r, segments=16))
        ys = float(rng.uniform(0.1, 0.18))
        f = ys / under
        shelf_x = xe - r + splay * (1 - f)  # leg axis at stretcher height: the shelf rests there
        if rng.random() < 0.5 or shelf:
            for sx in (-1, 1):
                z = ze + splay * 0.5 * (1 - f)
                parts.append(csg.rod((sx * shelf_x, ys, -z), (sx * shelf_x, ys, z), max(0.012, r * 0.6), segments=12))
            params["stretchers"] = True
    elif legs == "slab":
        pt = float(rng.uniform(0.035, 0.06))
        ys = float(rng.uniform(0.1, 0.16))
        arch = bool(rng.random() < 0.6)
        rc = float(rng.uniform(0.3, 0.42)) * D
        if arch:
            ys = max(ys, rc + 0.04)  # a shelf goes above the arch
        for sx in (-1, 1):
            slab = csg.box_between(sx * xe - pt / 2, sx * xe + pt / 2, 0.0, under, -D / 2 + 0.01, D / 2 - 0.01)
            if arch:
                # arched opening at the foot of the slab: a cylinder along x
                slab = csg.difference(slab, [csg.rod((sx * xe - 0.1, 0.0, 0.0), (sx * xe + 0.1, 0.0, 0.0), rc, segments=24)])
            parts.append(slab)
        params["arch"] = arch
        shelf_x = xe
    else:
        # trestle: post on a foot bar, capped by a cleat under the top, and a long stretcher
        pw = float(rng.uniform(0.05, 0.08))
        for sx in (-1, 1):
            x = sx * xe
            parts.append(csg.box_between(x - pw / 2, x + pw / 2, 0.0, under, -pw / 2, pw / 2))
            parts.append(csg.box_between(x - pw / 2, x + pw / 2, 0.0, 0.05, -D / 2 + 0.01, D / 2 - 0.01))
            parts.append(csg.box_between(x - pw / 2, x + pw / 2, under - 0.04, under, -D / 2 + 0.03, D / 2 - 0.03))
        ys = float(rng.uniform(0.12, 0.25))
        parts.append(csg.box_between(-xe, xe, ys - 0.025, ys + 0.025, -0.015, 0.015))
        shelf_x = xe
    if shelf:
        parts.append(csg.box_between(-shelf_x, shelf_x, ys - 0.015, ys + 0.015, -D / 2 + 0.035, D / 2 - 0.035))
    params.update(length=round(L, 3), legs=legs, shelf=shelf)
    return parts


def _picnic(rng, params):
    """Plank seat on A-frame legs (inverted V seen from the side), with braces."""
    L = float(rng.uniform(1.2, 2.0))
    h = float(rng.uniform(0.42, 0.47))
    n = int(rng.integers(2, 4))
    pw = float(rng.uniform(0.1, 0.15))  # plank width
    gap = float(rng.uniform(0.01, 0.02))
    pt = float(rng.uniform(0.03, 0.045))
    D = n * pw + (n - 1) * gap
    parts = [csg.box_between(-L / 2, L / 2, h - pt, h, -D / 2 + k * (pw + gap), -D / 2 + k * (pw + gap) + pw) for k in range(n)]
    lw, lt = float(rng.uniform(0.06, 0.09)), float(rng.uniform(0.035, 0.05))
    spread = float(rng.uniform(0.5, 0.8)) * D + 0.1
    pairs = 3 if L > 1.7 else 2
    y_cl = h - pt - lw / 2 + EPS  # seat cleat under the planks
    yb = float(rng.uniform(0.12, 0.2))  # brace height, shared by all frames and the stretcher
    inset = float(rng.uniform(0.1, 0.25))
    for x in _frame_xs(L, inset, pairs):
        bars = [
            _strip((0.0, y_cl), (spread, -0.05), lw, lt, x),
            _strip((0.0, y_cl), (-spread, -0.05), lw, lt, x),
            _strip((D / 2 - 0.01, y_cl), (-D / 2 + 0.01, y_cl), lw, lt * 1.6, x),
        ]
        half = spread * (1 - (yb + 0.05) / (y_cl + 0.05))  # half-width of the A at the brace height
        bars.append(_strip((half, yb), (-half, yb), lw * 0.7, lt, x))
        parts += bars  # trimmed at the floor at the end
    # a longitudinal stretcher resting on the braces ties the A-frames together
    xs = _frame_xs(L, inset, pairs)
    parts.append(csg.box_between(xs[0] - 0.05, xs[-1] + 0.05, yb, yb + lw * 0.35 + 0.04, -0.025, 0.025))
    params.update(length=round(L, 3), planks=n, leg_pairs=pairs)
    return parts


def _storage(rng, params):
    """Chest-style storage bench, optionally with back and arms."""
    L = float(rng.uniform(1.0, 1.7))
    D = float(rng.uniform(0.38, 0.5))
    h = float(rng.uniform(0.42, 0.5))
    base = str(rng.choice(["plinth", "feet", "flush"]))
    bh = {"plinth": float(rng.uniform(0.04, 0.08)), "feet": float(rng.uniform(0.06, 0.12)), "flush": 0.0}[base]
    lid = float(rng.uniform(0.025, 0.045))
    over = float(rng.uniform(0.01, 0.03))
    y0, y1 = bh, h - lid
    parts = [csg.box_between(-L / 2, L / 2, y0, y1 + EPS, -D / 2, D / 2), csg.box_between(-L / 2 - over, L / 2 + over, y1, h, -D / 2 - over, D / 2 + over)]
    front = str(rng.choice(["panels", "drawers", "cubbies"]))
    n = int(rng.integers(2, 4)) if L < 1.3 else int(rng.integers(3, 5))
    margin = 0.03
    cw = (L - 2 * margin - (n - 1) * 0.025) / n
    cx = [-L / 2 + margin + cw / 2 + k * (cw + 0.025) for k in range(n)]
    fy0, fy1 = y0 + 0.04, y1 - 0.03
    if front == "cubbies":
        cut = [csg.box_between(x - cw / 2, x + cw / 2, fy0, fy1, -D / 2 + 0.03, D / 2 + 0.1) for x in cx]
        parts[0] = csg.difference(parts[0], cut)
    else:
        for x in cx:
            # raised front: a thin plate proud of the chest face
            parts.append(csg.box_between(x - cw / 2, x + cw / 2, fy0, fy1, D / 2 - EPS, D / 2 + 0.012))
            if front == "drawers":
                parts.append(csg.sphere((x, (fy0 + fy1) / 2, D / 2 + 0.02), 0.018, segments=12))
    if base == "plinth":
        parts.append(csg.box_between(-L / 2 + 0.03, L / 2 - 0.03, 0.0, bh + EPS, -D / 2 + 0.03, D / 2 - 0.03))
    elif base == "feet":
        fr = float(rng.uniform(0.025, 0.04))
        for sx in (-1, 1):
            for sz in (-1, 1):
                parts.append(csg.rod((sx * (L / 2 - fr - 0.02), 0.0, sz * (D / 2 - fr - 0.02)), (sx * (L / 2 - fr - 0.02), bh + EPS, sz * (D / 2 - fr - 0.02)), fr * 0.7, fr, segments=16))
    back = str(rng.choice(["none", "panel", "slats"], p=[0.3, 0.35, 0.35]))
    arms = back != "none" and bool(rng.random() < 0.6)
    top = h
    if rng.random() < 0.4:
        ct = float(rng.uniform(0.04, 0.08))
        parts.append(csg.box_between(-L / 2 + 0.01, L / 2 - 0.01, h - EPS, h + ct, -D / 2 + 0.02, D / 2))
        top = h + ct
        params["cushion"] = True
    if back != "none":
        bk = float(rng.uniform(0.3, 0.45))  # back height above the seat
        bt = 0.03
        zb = -D / 2 - over + bt / 2
        if back == "panel":
            parts.append(csg.box_between(-L / 2 - over, L / 2 + over, y1, top + bk, zb - bt / 2, zb + bt / 2))
        else:
            pw = 0.05
            for sx in (-1, 1):
                parts.append(csg.box_between(sx * (L / 2 + over) - pw / 2, sx * (L / 2 + over) + pw / 2, y1, top + bk, zb - 0.025, zb + 0.025))
            parts.append(csg.box_between(-L / 2 - over, L / 2 + over, top + bk - 0.07, top + bk, zb - 0.02, zb + 0.02))
            k = int(rng.integers(4, 10))
            for x in np.linspace(-L / 2 - over + pw, L / 2 + over - pw, k + 2)[1:-1]:
                parts.append(csg.box_between(float(x) - 0.02, float(x) + 0.02, top - 0.01, top + bk - 0.06, zb - 0.012, zb + 0.012))
            params["back_slats"] = k
        if arms:
            ah = float(rng.uniform(0.15, 0.25))
            for sx in (-1, 1):
                x = sx * (L / 2 + over - 0.02)
                parts.append(csg.box_between(x - 0.02, x + 0.02, y1, top + ah, zb, D / 2 + over))
    params.update(length=round(L, 3), base=base, front=front, compartments=n, back=back, arms=arms)
    return parts


@register("bench")
def generate(rng: np.random.Generator) -> Shape:
    """One bench of a randomly chosen style."""
    style = str(rng.choice(["park", "backless", "picnic", "storage"], p=[0.3, 0.3, 0.2, 0.2]))
    params: dict = {"style": style}
    parts = {"park": _park, "backless": _backless, "picnic": _picnic, "storage": _storage}[style](rng, params)
    return Shape(csg.trim_below(csg.union(parts)), params)
