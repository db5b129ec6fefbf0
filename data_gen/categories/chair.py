"""Procedural chairs: four-legged (straight / tapered / splayed, square or round,
optional H / box / side stretchers), tubular sled or cantilever frames, and
office swivel chairs (gas column, five-star base with caster balls); backs that
are solid (flat or arched top), vertical slats, a single central splat,
horizontal (ladder) slats, an open frame, or a low stool-like rail; optional
arms; reclined or upright backs.
"""

from __future__ import annotations

import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register

# Joins overlap by this much (metres; the whole chair is ~0.8-1.0 m tall) so
# that manifold3d fuses the parts into one body instead of leaving touching faces.
EPS = 0.006

def _tilt_back(solid, degrees: float, pivot_y: float, pivot_z: float):
    """Recline ``solid`` by ``degrees`` about the x-axis through (pivot_y, pivot_z).

    A positive x rotation would tip the top toward +z (the front), so reclining
    rotates by the negative angle.
    """
    if degrees == 0:
        return solid
    return solid.translate((0.0, -pivot_y, -pivot_z)).rotate((-degrees, 0.0, 0.0)).translate((0.0, pivot_y, pivot_z))


def _leg(top, bottom, r_top: float, r_bot: float, square: bool):
    """A straight, tapered or splayed leg from ``bottom`` to ``top`` (3-vectors)."""
    if square:
        # hull of two axis-aligned squares: a tapered square-section leg that
        # stays axis-aligned at both ends even when splayed
        pts = [
            (c[0] + sx * r, c[1], c[2] + sz * r)
            for c, r in ((top, r_top), (bottom, r_bot))
            for sx in (-1.0, 1.0)
            for sz in (-1.0, 1.0)
        ]
        return csg.hull_points(np.array(pts))
    return csg.rod(bottom, top, r_bot, r_top, segments=16)


def _post(x: float, z: float, y0: float, y1: float, half: float, round_: bool):
    """Vertical back post of half-width ``half`` from y0 to y1."""
    if round_:
        return csg.rod((x, y0, z), (x, y1, z), half, segments=16)
    return csg.box((2 * half, y1 - y0, 2 * half), (x, (y0 + y1) / 2, z))


def _seat(w: float, t: float, d: float, top: float, corner: float):
    """Seat slab, optionally with rounded corners (hull of four vertical cylinders)."""
    if corner <= 0:
        return csg.box((w, t, d), (0.0, top - t / 2, 0.0))
    cyls = [
        csg.rod((sx * (w / 2 - corner), top - t, sz * (d / 2 - corner)), (sx * (w / 2 - corner), top, sz * (d / 2 - corner)), corner, segments=16)
        for sx in (-1, 1)
        for sz in (-1, 1)
    ]
    return csg.hull(cyls)


def _arched_panel(width: float, y0: float, y1: float, arch: float, thick: float, z: float):
    """Flat back panel seen from the front, with an arched top edge, centred at depth z."""
    n = 9
    xs = np.linspace(width / 2, -width / 2, n)
    top = y1 - arch + arch * np.cos(np.linspace(-np.pi / 2, np.pi / 2, n))  # arch rises in the middle
    poly = np.concatenate([[[-width / 2, y0], [width / 2, y0]], np.stack([xs, top], 1)])
    return csg.extrude_xy(poly, thick, z - thick / 2)


def _back(rng, kind: str, xb: float, zb: float, seat_top: float, bh: float, post: float, round_posts: bool, params: dict):
    """Back parts in the upright pose; posts at (+-xb, zb) from inside the seat to seat_top + bh."""
    parts = []
    y0, y1 = seat_top - 0.02, seat_top + bh  # posts start inside the seat so they fuse
    if kind == "solid":
        thick = float(rng.uniform(0.025, 0.06))
        arch = float(rng.uniform(0.0, 0.07)) if rng.random() < 0.6 else 0.0
        parts.append(_arched_panel(2 * (xb + post), y0, y1, arch, thick, zb))
        params.update(back_thickness=round(thick, 3), arch=round(arch, 3))
        return parts
    parts += [_post(sx * xb, zb, y0, y1, post, round_posts) for sx in (-1, 1)]
    rail_t = 1.5 * post  # rails and slats sit a little inside the post depth
    inner = 2 * (xb - post)  # clear span between the posts
    span = 2 * xb  # rails run from post centre to post centre (overlapping both)
    if kind == "low":
        # stool-like low back: one wide rail on short posts
        rh = min(bh * 0.6, float(rng.uniform(0.06, 0.1)))
        parts.append(csg.box((span, rh, rail_t), (0.0, y1 - rh / 2 - 0.005, zb)))
        return parts
    rail_h = float(rng.uniform(0.045, 0.09))
    parts.append(csg.box((span, rail_h, rail_t), (0.0, y1 - rail_h / 2, zb)))
    rail_lo = seat_top  # where slats end at the bottom
    if kind in ("vertical_slats", "splat", "open_frame") and rng.random() < 0.5:
        brh = float(rng.uniform(0.03, 0.05))
        by = seat_top + float(rng.uniform(0.06, 0.12))
        parts.append(csg.box((span, brh, rail_t), (0.0, by, zb)))
        rail_lo = by
        params["bottom_rail"] = True
    slat_t = max(0.016, 0.7 * rail_t)
    if kind == "vertical_slats":
        sw = float(rng.uniform(0.022, 0.045))
        n_max = max(2, int((inner - 0.03) // (sw + 0.03)))
        n = int(rng.integers(2, min(n_max, 7) + 1))
        for x in np.linspace(-inner / 2, inner / 2, n + 2)[1:-1]:
            parts.append(csg.box((sw, y1 - rail_h - rail_lo + 2 * EPS + 0.01, slat_t), (float(x), (y1 - rail_h + rail_lo) / 2, zb)))
        params["slats"] = n
    elif kind == "splat":
        # one wide central splat, classic for wooden dining chairs
        sw = float(rng.uniform(0.25, 0.45)) * inner
        parts.append(csg.box((sw, y1 - rail_h - rail_lo + 0.02, slat_t), (0.0, (y1 - rail_h + rail_lo) / 2, zb)))
        params["slats"] = 1
    elif kind == "horizontal_slats":
        n = int(rng.integers(2, 6))
        sh = float(rng.uniform(0.025, 0.05))
        lo, hi = seat_top + 0.08, y1 - rail_h - 0.02
        n = max(1, min(n, int((hi - lo) // (sh + 0.035)) + 1))
        for y in np.linspace(lo, hi - sh, n) if n > 1 else [lo]:
            parts.append(csg.box((span, sh, slat_t), (0.0, float(y) + sh / 2, zb)))
        params["slats"] = n
    # "open_frame": posts + top rail (+ optional bottom rail) and nothing else
    return parts


def _four_legs(rng, w, d, h, t, params):
    square = bool(rng.random() < 0.55)
    style = str(rng.choice(["straight", "tapered", "splayed"], p=[0.4, 0.35, 0.25]))
    r = float(rng.uniform(0.014, 0.024))
    r_bot = r * (float(rng.uniform(0.55, 0.8)) if style != "straight" else 1.0)
    splay = float(rng.uniform(0.025, 0.06)) if style == "splayed" else 0.0
    inset = r + float(rng.uniform(0.005, 0.03))
    xl, zl = w / 2 - inset, d / 2 - inset
    top_y = h - t / 2  # legs end half way into the seat
    legs, feet = [], {}
    for sx in (-1, 1):
        for sz in (-1, 1):
            top = np.array([sx * xl, top_y, sz * zl])
            bot = np.array([sx * (xl + splay), 0.0, sz * (zl + splay)])
            legs.append(_leg(top, bot, r, r_bot, square))
            feet[(sx, sz)] = (top, bot)
    stretch = str(rng.choice(["none", "H", "box", "side"], p=[0.4, 0.2, 0.2, 0.2]))
    if stretch != "none":
        ys = float(rng.uniform(0.1, 0.22))
        sr = max(0.008, 0.5 * r_bot)

        def at(key):  # leg axis point at stretcher height
            top, bot = feet[key]
            return bot + (top - bot) * (ys / top_y)

        pairs = [((sx, -1), (sx, 1)) for sx in (-1, 1)]  # side stretchers (front to back)
        if stretch == "box":
            pairs += [((-1, sz), (1, sz)) for sz in (-1, 1)]
        for a, b in pairs:
            legs.append(csg.rod(at(a), at(b), sr, segments=12))
        if stretch == "H":
            mid = [(at((sx, -1)) + at((sx, 1))) / 2 for sx in (-1, 1)]
            legs.append(csg.rod(mid[0], mid[1], sr, segments=12))
    params.update(leg_style=style, leg_section="square" if square else "round", stretchers=stretch)
    return legs, xl, -zl, r, not square


def _tube_base(rng, kind, w, d, h, t, params):
    """Sled (two floor runners) or cantilever (the seat hangs off a bent tube)."""
    r = float(rng.uniform(0.011, 0.016))
    xs = w / 2 - r - 0.015
    ys = h - t / 2
    zf, zb = d / 2 - 0.05, -d / 2 + 0.05
    parts = []
    for sx in (-1, 1):
        x = sx * xs
        if kind == "sled":
            pts = [(x, ys, zf), (x, r, zf + float(rng.uniform(0.0, 0.05))), (x, r, zb - 0.04), (x, ys, zb)]
        else:
            # cantilever: along the seat side, down at the front, back along the floor
            pts = [(x, ys, zb), (x, ys, zf), (x, r, zf + 0.02), (x, r, zb - 0.08)]
        for a, b in zip(pts[:-1], pts[1:]):
            parts.append(csg.capsule(a, b, r, segments=12))
    params.update(tube_radius=round(r, 4))
    return parts, xs, zb, r * 1.2, True


def _swivel_base(rng, h, t, params):
    """Gas column on a five-star base with caster balls."""
    cr = float(rng.uniform(0.02, 0.028))  # caster radius
    reach = float(rng.uniform(0.25, 0.32))
    n_legs = 5
    hub_y = 2 * cr + float(rng.uniform(0.03, 0.06))
    leg_h, leg_w = 0.035, 0.04
    parts = [csg.rod((0.0, hub_y - 0.03, 0.0), (0.0, hub_y + 0.03, 0.0), 0.05, segments=20)]
    for k in range(n_legs):
        a = 2 * np.pi * k / n_legs
        # rotate_y turns +z toward +x: the arm built along +z ends at (sin a, cos a) * reach
        dx, dz = float(np.sin(a)), float(np.cos(a))
        tip_y = 2 * cr + 0.012
        # tapered arm: hull of a section at the hub and a smaller one at the tip
        arm = csg.hull([
            csg.box((leg_w, leg_h, leg_w), (0.0, hub_y, 0.0)),
            csg.box((leg_w * 0.7, leg_h * 0.6, leg_w * 0.7), (0.0, tip_y, reach)),
        ])
        parts.append(csg.rotate_y(arm, float(np.degrees(a))))
        tip = (reach * dx, 0.0, reach * dz)
        parts.append(csg.sphere((tip[0], cr, tip[2]), cr, segments=16))
        parts.append(csg.rod((tip[0], cr, tip[2]), (tip[0], tip_y + 0.01, tip[2]), 0.4 * cr, segments=12))
    col_r = float(rng.uniform(0.018, 0.026))
    parts.append(csg.rod((0.0, hub_y, 0.0), (0.0, hub_y + 0.18, 0.0), col_r * 1.5, segments=20))  # sleeve
    parts.append(csg.rod((0.0, hub_y + 0.1, 0.0), (0.0, h - t + EPS, 0.0), col_r, segments=20))  # column
    parts.append(csg.box((0.2, 0.05, 0.2), (0.0, h - t - 0.02, 0.0)))  # tilt mechanism under the seat
    params.update(star_legs=n_legs, reach=round(reach, 3))
    return parts


def _office_back(rng, w, d, h, t, params):
    """Office back: arched panel floating above the seat on a spine bar."""
    gap = float(rng.uniform(0.02, 0.1))
    bh = float(rng.uniform(0.38, 0.6))
    thick = float(rng.uniform(0.04, 0.07))
    bw = w * float(rng.uniform(0.8, 1.0))
    zb = -d / 2 - thick / 2 + 0.01
    tilt = float(rng.uniform(0.0, 12.0))
    back = [_arched_panel(bw, h + gap, h + gap + bh, float(rng.uniform(0.0, 0.08)), thick, zb)]
    # spine: a vertical bar behind the panel (biting 4 mm into it) down to below the seat
    spine_t = 0.025
    spine_z = zb - thick / 2 - spine_t / 2 + 0.004
    spine_y0, spine_y1 = h - t - 0.015, h + gap + 0.12
    back.append(csg.box((0.07, spine_y1 - spine_y0, spine_t), (0.0, (spine_y0 + spine_y1) / 2, spine_z)))
    parts = [_tilt_back(csg.union(back), tilt, h, zb)]
    # horizontal arm of the spine: under the seat (biting into its underside) back past the
    # spine, long enough to catch the spine's foot whatever the recline
    z0, z1 = spine_z - 0.04, -d / 2 + 0.15
    # a little wider than the spine: with the same width their side faces are coplanar
    # and the spine's tilted edges lie in the arm's faces, touching them
    parts.append(csg.box((0.076, 0.03, z1 - z0), (0.0, h - t - 0.005, (z0 + z1) / 2)))
    params.update(back="office", back_height=round(bh, 3), tilt=round(tilt, 1))
    return parts


@register("chair")
def generate(rng: np.random.Generator) -> Shape:
    """One chair: pick a base, a back and optional arms, then fuse the parts."""
    base = str(rng.choice(["four_legs", "sled", "cantilever", "swivel"], p=[0.55, 0.1, 0.1, 0.25]))
    w = float(rng.uniform(0.42, 0.56))
    d = float(rng.uniform(0.40, 0.52))
    h = float(rng.uniform(0.42, 0.48)) if base != "swivel" else float(rng.uniform(0.45, 0.52))
    t = float(rng.uniform(0.025, 0.06)) if base != "swivel" else float(rng.uniform(0.06, 0.09))
    corner = float(rng.uniform(0.02, 0.08)) if rng.random() < 0.35 else 0.0
    params: dict = {"base": base, "width": round(w, 3), "depth": round(d, 3), "seat_height": round(h, 3)}
    parts = [_seat(w, t, d, h, corner)]

    if base == "swivel":
        parts += _swivel_base(rng, h, t, params)
        parts += _office_back(rng, w, d, h, t, params)
        arms = bool(rng.random() < 0.6)
        if arms:
            ah, aw = float(rng.uniform(0.18, 0.26)), float(rng.uniform(0.03, 0.045))
            pad_l = float(rng.uniform(0.2, 0.28))
            for sx in (-1, 1):
                x = sx * (w / 2 + aw / 2 - 0.012)  # post bites 12 mm into the seat side
                parts.append(csg.box((aw, ah + t * 0.8, 0.05), (x, h - t * 0.8 + (ah + t * 0.8) / 2, -0.03)))
                parts.append(csg.box((aw + 0.025, 0.028, pad_l), (x, h + ah, -0.03)))
        params["arms"] = arms
        return Shape(csg.trim_below(csg.union(parts)), params)

    if base == "four_legs":
        legs, xb, zb, post, round_posts = _four_legs(rng, w, d, h, t, params)
    else:
        legs, xb, zb, post, round_posts = _tube_base(rng, base, w, d, h, t, params)
    parts += legs

    back = str(rng.choice(["solid", "vertical_slats", "splat", "horizontal_slats", "open_frame", "low"], p=[0.22, 0.2, 0.12, 0.2, 0.14, 0.12]))
    bh = float(rng.uniform(0.12, 0.22)) if back == "low" else float(rng.uniform(0.33, 0.55))
    tilt = 0.0 if back == "low" else float(rng.uniform(0.0, 14.0))
    params.update(back=back, back_height=round(bh, 3), tilt=round(tilt, 1))
    back_parts = _back(rng, back, xb, zb, h, bh, post, round_posts, params)
    parts.append(_tilt_back(csg.union(back_parts), tilt, h, zb))

    arms = back != "low" and bool(rng.random() < 0.35)
    if arms:
        ah = min(float(rng.uniform(0.18, 0.25)), bh - 0.05)
        ar = max(0.012, post * 0.8)
        z_front = d / 2 - (w / 2 - xb)  # above the front legs
        z_rear = zb - ah * np.tan(np.radians(tilt))  # where the reclined post is at arm height
        for sx in (-1, 1):
            x = sx * xb
            parts.append(_post(x, z_front, h - 0.02, h + ah, ar, round_posts))
            bar_len = z_front + 0.04 - z_rear
            parts.append(csg.box((2.6 * ar, 0.028, bar_len), (x, h + ah, z_rear + bar_len / 2)))
    params["arms"] = arms
    return Shape(csg.trim_below(csg.union(parts)), params)
