"""Procedural tables: dining / coffee / side / tall bar proportions; rectangular
(square or rounded corners), square, round or oval tops; bases of four legs
(straight / tapered / splayed, square or round, optional apron, stretchers and
lower shelf), a turned pedestal on a foot disc or on 3-4 cross feet (double
pedestal for long tops), trestle ends with a long stretcher, or slab ends.
"""

from __future__ import annotations

import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register

EPS = 0.006  # overlap between touching parts so they fuse

# (height range, rectangular length range, width / length range, round diameter range)
KINDS = {
    "dining": ((0.72, 0.78), (1.2, 2.0), (0.5, 0.7), (0.9, 1.3)),
    "coffee": ((0.35, 0.48), (0.9, 1.4), (0.45, 0.7), (0.7, 1.0)),
    "side": ((0.5, 0.65), (0.45, 0.65), (0.7, 1.0), (0.4, 0.6)),
    "bar": ((1.0, 1.1), (1.0, 1.5), (0.45, 0.6), (0.6, 0.8)),
}


def _top(shape, L, W, t, h, corner):
    """Table top of thickness t whose upper face is at y = h.

    rect: optional rounded corners (hull of corner cylinders); round / oval:
    an upright cylinder, scaled in z for the oval.
    """
    if shape in ("round", "oval"):
        disc = csg.rod((0.0, h - t, 0.0), (0.0, h, 0.0), L / 2, segments=48)
        return disc.scale((1.0, 1.0, W / L)) if shape == "oval" else disc
    if corner <= 0:
        return csg.box_between(-L / 2, L / 2, h - t, h, -W / 2, W / 2)
    return csg.hull([
        csg.rod((sx * (L / 2 - corner), h - t, sz * (W / 2 - corner)), (sx * (L / 2 - corner), h, sz * (W / 2 - corner)), corner, segments=12)
        for sx in (-1, 1)
        for sz in (-1, 1)
    ])


def _leg_spots(shape, L, W, inset):
    """(x, z) leg positions: rectangle corners, or on the 45-degree diagonals of round / oval tops."""
    if shape in ("round", "oval"):
        a, b = L / 2 - inset, W / 2 - inset
        return [(sx * a * np.sqrt(0.5), sz * b * np.sqrt(0.5)) for sx in (-1, 1) for sz in (-1, 1)]
    return [(sx * (L / 2 - inset), sz * (W / 2 - inset)) for sx in (-1, 1) for sz in (-1, 1)]


def _four_legs(rng, shape, L, W, t, h, params):
    parts = []
    scale = max(L, W)
    r = float(rng.uniform(0.018, 0.03)) * (1.0 if scale < 1.5 else 1.2) * (0.75 if scale < 0.7 else 1.0)
    square = bool(rng.random() < 0.5)
    style = str(rng.choice(["straight", "tapered", "splayed"], p=[0.4, 0.35, 0.25]))
    r_bot = r * (float(rng.uniform(0.55, 0.8)) if style != "straight" else 1.0)
    splay = float(rng.uniform(0.03, 0.08)) * (h / 0.75) if style == "splayed" else 0.0
    inset = r + float(rng.uniform(0.02, 0.08)) * (scale / 1.2)
    spots = _leg_spots(shape, L, W, inset)
    under = h - t + EPS
    apron = shape in ("rect", "square") and bool(rng.random() < 0.6) and style != "splayed"
    if apron:
        # apron boards between the legs, just under the top
        ah = float(rng.uniform(0.06, 0.12)) * min(1.0, h / 0.72)
        at = 0.02
        xl, zl = L / 2 - inset, W / 2 - inset
        for sz in (-1, 1):
            parts.append(csg.box_between(-xl, xl, under - ah - EPS, under, sz * zl - at / 2, sz * zl + at / 2))
        for sx in (-1, 1):
            parts.append(csg.box_between(sx * xl - at / 2, sx * xl + at / 2, under - ah - EPS, under, -zl, zl))
    axes = []
    for x, z in spots:
        d = np.array([x, z]) / max(np.hypot(x, z), 1e-9)  # splay outward along the diagonal
        top = np.array([x, under, z])
        bot = np.array([x + d[0] * splay, 0.0, z + d[1] * splay])
        axes.append((top, bot))
        if square:
            pts = [(c[0] + sx * rr, c[1], c[2] + sz * rr) for c, rr in ((top, r), (bot, r_bot)) for sx in (-1, 1) for sz in (-1, 1)]
            parts.append(csg.hull_points(np.array(pts)))
        else:
            parts.append(csg.rod(bot, top, r_bot, r, segments=16))
    # small side tables get a shelf or nothing: four legs + stretchers under a
    # small top would read as a stool
    small = max(L, W) < 0.7
    lower = str(rng.choice(["none", "stretchers", "shelf"], p=[0.4, 0.0, 0.6] if small else [0.5, 0.25, 0.25]))
    if lower != "none":
        ys = float(rng.uniform(0.1, 0.3)) * h
        pts = [bot + (top - bot) * (ys / under) for top, bot in axes]  # order: (-,-), (-,+), (+,-), (+,+)
        if lower == "stretchers":
            sr = max(0.01, 0.5 * r_bot)
            for a, b in ((0, 1), (2, 3), (0, 2), (1, 3)):
                parts.append(csg.rod(pts[a], pts[b], sr, segments=12))
        else:
            # shelf spanning the leg axes at that height (it bites into every leg)
            xs = max(abs(p[0]) for p in pts)
            zs = max(abs(p[2]) for p in pts)
            st = max(0.018, 0.02 * scale)
            parts.append(csg.box_between(-xs, xs, ys - st / 2, ys + st / 2, -zs, zs))
    params.update(leg_style=style, leg_section="square" if square else "round", apron=apron, lower=lower)
    return parts


def _pedestal_column(rng, x, z, y0, y1, r):
    """Turned column from y0 to y1: a revolved profile with a collar at each end and a swell."""
    hgt = y1 - y0
    swell = float(rng.uniform(1.0, 1.6))
    prof = [
        (0.0, 0.0), (r * 1.6, 0.0), (r * 1.6, 0.04 * hgt), (r, 0.1 * hgt), (r * swell, 0.35 * hgt),
        (r, 0.7 * hgt), (r, 0.9 * hgt), (r * 1.5, 0.95 * hgt), (r * 1.5, hgt), (0.0, hgt),
    ]
    return csg.revolve_y(np.array(prof), segments=24).translate((x, y0, z))


def _pedestal(rng, shape, L, W, t, h, params):
    """One central pedestal (two for long tops) on a foot disc or cross feet.

    ``shape`` is unused (any top shape sits on a pedestal); the signature matches _four_legs.
    """
    parts = []
    long_top = L > 1.4
    xs = [-L * 0.28, L * 0.28] if long_top else [0.0]
    r = float(rng.uniform(0.035, 0.07))
    foot = str(rng.choice(["disc", "cross"]))
    n_feet = int(rng.choice([3, 4])) if not long_top else 2
    under = h - t + EPS
    for x in xs:
        if foot == "disc":
            fr = float(rng.uniform(0.5, 0.75)) * min(W, L if not long_top else W) / 2
            prof = [(0.0, 0.0), (fr, 0.0), (fr, 0.015), (fr * 0.6, 0.05), (0.0, 0.06)]
            parts.append(csg.revolve_y(np.array(prof), segments=32).translate((x, 0.0, 0.0)))
            y0 = 0.04
        else:
            # tapered feet radiating from the column base; a long top gets feet along z only
            reach = float(rng.uniform(0.35, 0.45)) * (W if long_top else min(L, W))
            for k in range(n_feet):
                ang = 360.0 * k / n_feet if long_top else 45.0 + 360.0 * k / n_feet  # 0 deg points along +z
                foot_arm = csg.hull([
                    csg.box_between(-0.035, 0.035, 0.0, 0.07, -0.035, 0.035),
                    csg.box_between(-0.02, 0.02, 0.0, 0.03, reach - 0.04, reach),
                ])
                parts.append(csg.rotate_y(foot_arm, ang).translate((x, 0.0, 0.0)))
            y0 = 0.03
        parts.append(_pedestal_column(rng, x, 0.0, y0, under, r))
    if long_top:
        # a stretcher between the two columns keeps the base rigid
        ys = float(rng.uniform(0.15, 0.3)) * h
        parts.append(csg.rod((xs[0], ys, 0.0), (xs[1], ys, 0.0), max(0.02, r * 0.5), segments=16))
    # a cleat under the top spreads the load (and gives the column a firm joint)
    parts.append(csg.rod((0.0, under - 0.03, 0.0), (0.0, under, 0.0), min(W, L) * 0.25, segments=24) if not long_top
                 else csg.box_between(xs[0] - 0.08, xs[1] + 0.08, under - 0.03, under, -0.05, 0.05))
    params.update(pedestals=len(xs), foot=foot, feet=n_feet if foot == "cross" else 0)
    return parts


def _trestle(rng, L, W, t, h, params):
    """Two trestle ends (post, foot bar, cleat along z) and a long stretcher along x."""
    parts = []
    pw = float(rng.uniform(0.05, 0.09))
    xe = L / 2 - float(rng.uniform(0.12, 0.25)) * L / 1.5
    under = h - t + EPS
    fz = W / 2 - 0.04
    double = bool(rng.random() < 0.4)  # two posts per end, or one
    for sx in (-1, 1):
        x = sx * xe
        if double:
            for z in (-W * 0.25, W * 0.25):
                parts.append(csg.box_between(x - pw / 2, x + pw / 2, 0.0, under, z - pw / 2, z + pw / 2))
        else:
            parts.append(csg.box_between(x - pw / 2, x + pw / 2, 0.0, under, -pw / 1.3, pw / 1.3))
        parts.append(csg.box_between(x - pw / 2 - 0.01, x + pw / 2 + 0.01, 0.0, 0.06, -fz, fz))
        # the cleat is a little wider than the post: flush, the post's corner edges
        # would run along the cleat's side faces and the union keep them touching
        parts.append(csg.box_between(x - pw / 2 - 0.005, x + pw / 2 + 0.005, under - 0.05, under, -fz + 0.03, fz - 0.03))
    ys = float(rng.uniform(0.2, 0.45)) * h
    for z in ((-W * 0.25, W * 0.25) if double else (0.0,)):  # one stretcher through each post line
        parts.append(csg.box_between(-xe, xe, ys - 0.04, ys + 0.04, z - 0.02, z + 0.02))
    params.update(double_posts=double)
    return parts


def _slab_ends(rng, L, W, t, h, params):
    """Two slab ends (waterfall style), optionally joined by a low shelf."""
    pt = float(rng.uniform(0.03, 0.06))
    # a "flush" waterfall end still stops 3 mm short of the top's end: with coplanar
    # end faces the slab's corner edges lie in the top's face and touch it
    xe = L / 2 - (float(rng.uniform(0.0, 0.1)) if rng.random() < 0.6 else 0.003) - pt / 2
    under = h - t + EPS
    parts = [csg.box_between(sx * xe - pt / 2, sx * xe + pt / 2, 0.0, under, -W / 2 + 0.02, W / 2 - 0.02) for sx in (-1, 1)]
    shelf = bool(rng.random() < 0.4)
    if shelf:
        ys = float(rng.uniform(0.1, 0.3)) * h
        parts.append(csg.box_between(-xe, xe, ys - 0.012, ys + 0.012, -W / 2 + 0.04, W / 2 - 0.04))
    params.update(shelf=shelf)
    return parts


@register("table")
def generate(rng: np.random.Generator) -> Shape:
    """One table: proportions from its kind, a top shape, then a base."""
    kind = str(rng.choice(list(KINDS), p=[0.4, 0.25, 0.15, 0.2]))
    (h0, h1), (l0, l1), (r0, r1), (d0, d1) = KINDS[kind]
    h = float(rng.uniform(h0, h1))
    shape = str(rng.choice(["rect", "square", "round", "oval"], p=[0.4, 0.15, 0.3, 0.15]))
    if shape == "rect":
        L = float(rng.uniform(l0, l1))
        W = L * float(rng.uniform(r0, r1))
    elif shape == "square":
        L = W = float(rng.uniform(d0, d1)) * 0.9
    elif shape == "round":
        L = W = float(rng.uniform(d0, d1))
    else:
        L = float(rng.uniform(l0, l1))
        W = L * float(rng.uniform(max(r0, 0.55), max(r1, 0.75)))
    t = float(rng.uniform(0.022, 0.05)) * (1.0 if max(L, W) < 1.5 else 1.2)
    corner = float(rng.uniform(0.02, 0.12)) if shape in ("rect", "square") and rng.random() < 0.4 else 0.0
    params: dict = {"kind": kind, "top": shape, "height": round(h, 3), "length": round(L, 3), "width": round(W, 3)}

    bases = ["four_legs", "pedestal"]
    if shape in ("rect", "oval") and L > 0.9:
        bases.append("trestle")
    if shape in ("rect", "square") and kind != "bar":
        bases.append("slab")
    weights = {"four_legs": 0.5, "pedestal": 0.25, "trestle": 0.15, "slab": 0.12}
    p = np.array([weights[b] for b in bases])
    base = str(rng.choice(bases, p=p / p.sum()))
    builder = {"four_legs": _four_legs, "pedestal": _pedestal}.get(base)
    if builder is not None:
        parts = builder(rng, shape, L, W, t, h, params)
    else:
        parts = (_trestle if base == "trestle" else _slab_ends)(rng, L, W, t, h, params)
    parts.append(_top(shape, L, W, t, h, corner))
    params["base"] = base
    return Shape(csg.trim_below(csg.union(parts)), params)
