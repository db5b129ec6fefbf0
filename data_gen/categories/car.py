"""Procedural cars: sedan, hatchback, SUV, pickup, sports car and van silhouettes.

Structural variants (recorded in ``params``):

* body ``type``: sedan (three-box), hatchback (two-box, short tail), suv (tall,
  boxy, high ground clearance), pickup (cab plus open cargo bed), sports (low,
  long hood, fastback) and van (one-box, steep windshield).
* wheel size, wheelbase, overhangs, ground clearance, roof height, tumblehome.
* extras: side mirrors (always), rear spoiler, roof rack, roof antenna, spare
  wheel on the tailgate, roll bar behind a pickup cab, bumpers.

The body is the intersection of three extrusions: the side silhouette (z, y),
the front section (x, y) that narrows the glasshouse above the belt line, and
the plan view (x, z) with rounded corners.  Wheel arches are cut into the sides
and the wheels (short cylinders with a recessed rim) sink into the body past the
arch so that they fuse with it.  The car faces +z, +y is up, length is 1.
"""

from __future__ import annotations

import manifold3d as m3
import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register

LENGTH = 1.0

# Ranges per body type: height H, width W, belt line (fraction of H), wheel
# radius, ground clearance, wheelbase, tumblehome (roof width / body width).
TYPES = {
    "sedan": dict(H=(0.27, 0.31), W=(0.37, 0.4), belt=(0.6, 0.66), wr=(0.065, 0.074), gc=(0.028, 0.035),
                  wb=(0.56, 0.6), roof=(0.72, 0.8)),
    "hatchback": dict(H=(0.33, 0.37), W=(0.41, 0.44), belt=(0.58, 0.63), wr=(0.072, 0.08), gc=(0.03, 0.038),
                      wb=(0.6, 0.65), roof=(0.75, 0.82)),
    "suv": dict(H=(0.36, 0.41), W=(0.39, 0.42), belt=(0.58, 0.64), wr=(0.078, 0.09), gc=(0.045, 0.058),
                wb=(0.57, 0.62), roof=(0.8, 0.88)),
    "pickup": dict(H=(0.33, 0.37), W=(0.35, 0.38), belt=(0.66, 0.72), wr=(0.07, 0.08), gc=(0.042, 0.055),
                   wb=(0.6, 0.66), roof=(0.8, 0.86)),
    "sports": dict(H=(0.24, 0.27), W=(0.42, 0.46), belt=(0.56, 0.62), wr=(0.072, 0.08), gc=(0.022, 0.028),
                   wb=(0.56, 0.6), roof=(0.65, 0.74)),
    "van": dict(H=(0.4, 0.45), W=(0.38, 0.41), belt=(0.5, 0.56), wr=(0.065, 0.072), gc=(0.035, 0.045),
                wb=(0.6, 0.66), roof=(0.82, 0.9)),
}


def _u(rng, lo_hi) -> float:
    return float(rng.uniform(*lo_hi))


# ----------------------------------------------------------------------------
# body silhouettes: (s, y) with s = distance from the front bumper
# ----------------------------------------------------------------------------


def _side_profile(kind: str, rng, H: float, yb: float, gc: float) -> tuple[list[tuple[float, float]], dict]:
    """Side silhouette for one body type and the key stations other parts need."""
    front = [(0.0, gc + 0.04), (0.0, yb - 0.045), (0.025, yb - 0.015)]
    bottom = [(1.0, gc + 0.04), (0.97, gc), (0.03, gc)]
    if kind == "sedan":
        ws0 = _u(rng, (0.3, 0.34))
        ws1 = ws0 + _u(rng, (0.12, 0.16))
        r1 = _u(rng, (0.62, 0.68))
        tr0 = _u(rng, (0.78, 0.82))
        deck = yb + _u(rng, (0.01, 0.025))
        top = [(ws0, yb + 0.005), (ws1, H), (r1, H - 0.006), (tr0, deck), (0.975, deck - 0.004), (1.0, yb - 0.035)]
        st = dict(ws0=ws0, roof_front=ws1, roof_back=r1, deck=deck, tail_top=deck)
    elif kind == "hatchback":
        ws0 = _u(rng, (0.24, 0.28))
        ws1 = ws0 + _u(rng, (0.13, 0.16))
        r1 = _u(rng, (0.8, 0.86))
        tail = yb + _u(rng, (0.04, 0.07))
        top = [(ws0, yb + 0.005), (ws1, H), (r1, H - 0.008), (0.975, tail), (1.0, yb - 0.03)]
        st = dict(ws0=ws0, roof_front=ws1, roof_back=r1, deck=tail, tail_top=tail)
    elif kind == "suv":
        ws0 = _u(rng, (0.24, 0.29))
        ws1 = ws0 + _u(rng, (0.09, 0.12))
        r1 = _u(rng, (0.9, 0.94))
        top = [(ws0, yb + 0.01), (ws1, H), (r1, H - 0.005), (0.99, H - 0.04), (1.0, yb - 0.02)]
        st = dict(ws0=ws0, roof_front=ws1, roof_back=r1, deck=H - 0.04, tail_top=H - 0.04)
    elif kind == "pickup":
        ws0 = _u(rng, (0.26, 0.3))
        ws1 = ws0 + _u(rng, (0.08, 0.11))
        r1 = ws1 + _u(rng, (0.14, 0.22))  # single or crew cab
        top = [(ws0, yb + 0.01), (ws1, H), (r1, H - 0.004), (r1 + 0.015, yb + 0.005), (1.0, yb)]
        st = dict(ws0=ws0, roof_front=ws1, roof_back=r1, deck=yb, tail_top=yb, cab_back=r1 + 0.015)
    elif kind == "sports":
        ws0 = _u(rng, (0.38, 0.43))
        ws1 = ws0 + _u(rng, (0.15, 0.19))
        r1 = ws1 + _u(rng, (0.08, 0.14))
        deck = yb + _u(rng, (0.0, 0.015))
        front = [(0.0, gc + 0.035), (0.0, gc + 0.075), (0.04, yb - 0.035)]  # low wedge nose
        top = [(ws0, yb), (ws1, H), (r1, H - 0.006), (0.93, deck + 0.01), (1.0, deck - 0.01), (1.0, deck - 0.05)]
        st = dict(ws0=ws0, roof_front=ws1, roof_back=r1, deck=deck, tail_top=deck)
    else:  # van
        ws0 = _u(rng, (0.09, 0.13))
        ws1 = ws0 + _u(rng, (0.1, 0.13))
        front = [(0.0, gc + 0.04), (0.0, yb - 0.02), (0.03, yb + 0.005)]
        top = [(ws0, yb + 0.03), (ws1, H), (0.98, H - 0.004), (1.0, H - 0.03)]
        st = dict(ws0=ws0, roof_front=ws1, roof_back=0.98, deck=H - 0.03, tail_top=H - 0.03)
    return front + top + bottom, st


def _rounded_rect(half_w: float, z_front: float, z_rear: float, r_front: float, r_rear: float,
                  nose_pinch: float) -> np.ndarray:
    """Plan-view outline (x, z) with rounded corners; the nose is pinched a little narrower."""
    pts = []
    corners = [  # (corner centre x, z, radius, start angle)
        (half_w - r_front - nose_pinch, z_front - r_front, r_front, 0.0),
        (-(half_w - r_front - nose_pinch), z_front - r_front, r_front, 90.0),
        (-(half_w - r_rear), z_rear + r_rear, r_rear, 180.0),
        (half_w - r_rear, z_rear + r_rear, r_rear, 270.0),
    ]
    for cx, cz, r, a0 in corners:
        for a in np.radians(a0 + np.linspace(0.0, 90.0, 6)):
            pts.append((cx + r * np.cos(a), cz + r * np.sin(a)))
    return np.array(pts)


def _extrude_plan(outline_xz: np.ndarray, y0: float, y1: float) -> m3.Manifold:
    """Extrude a plan-view outline (x, z) vertically from y0 to y1."""
    solid = csg.extrude_xy(outline_xz, y1 - y0, y0)  # (x, z_plan, y) as built
    swap_yz = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
    return solid.transform(swap_yz)


def _body(kind: str, rng, H, W, yb, gc, roof_ratio) -> tuple[m3.Manifold, dict]:
    profile, st = _side_profile(kind, rng, H, yb, gc)
    side = csg.extrude_side(np.array([(LENGTH / 2 - s * LENGTH, y) for s, y in profile]), W * 1.2)
    # front section: straight flanks up to the belt line, then the glasshouse leans in
    hw, hr = W / 2, W / 2 * roof_ratio
    # (right half, bottom to top; mirrored below): slight flank bulge, rounded roof edge
    half = [
        (0.46 * W, gc - 0.01), (0.985 * hw, gc + 0.03), (hw, 0.5 * (gc + yb)), (0.985 * hw, yb + 0.008),
        (0.96 * hw, yb + 0.02), (hr, H - 0.03), (hr - 0.012, H - 0.008), (hr - 0.035, H + 0.01),
    ]
    section = np.array(half + [(-x, y) for x, y in reversed(half)])
    front = csg.extrude_xy(section, LENGTH * 1.2, -LENGTH * 0.6)
    r_front = _u(rng, (0.05, 0.1)) * LENGTH if kind != "van" else 0.04 * LENGTH
    plan = _extrude_plan(_rounded_rect(hw, LENGTH / 2, -LENGTH / 2, r_front, _u(rng, (0.03, 0.05)) * LENGTH,
                                       _u(rng, (0.0, 0.02)) * W), gc - 0.02, H + 0.02)
    body = m3.Manifold.batch_boolean([side, front, plan], m3.OpType.Intersect)
    return body, st


# ----------------------------------------------------------------------------
# wheels and details
# ----------------------------------------------------------------------------


def _wheel(x_outer: float, sign: float, z: float, r: float, width: float) -> m3.Manifold:
    """Tyre with rounded shoulders and a dished rim, as one solid of revolution.

    ``sign`` = +1 for the right side (outer face toward +x), -1 for the left.
    """
    w, d = width, 0.3 * width  # d: depth of the rim dish
    # (radius, axial) half-profile; axial 0 is the inner face, w the outer face
    profile = np.array([
        (0.0, 0.0), (0.9 * r, 0.0), (r, 0.12 * w), (r, 0.88 * w), (0.9 * r, w), (0.7 * r, w),
        (0.64 * r, w - d), (0.3 * r, w - d), (0.24 * r, w - 0.4 * d), (0.0, w - 0.4 * d),
    ])
    wheel = csg.revolve_y(profile, segments=20).rotate((0.0, 0.0, -90.0))  # axis y -> +x
    if sign < 0:
        wheel = wheel.mirror((1.0, 0.0, 0.0))
    return wheel.translate((x_outer - sign * w, r, z))


def _mirrors(st_ws0: float, yb: float, W: float, thin: float) -> list[m3.Manifold]:
    """Door mirrors on short stalks at the base of the A-pillars."""
    z = LENGTH / 2 - (st_ws0 + 0.04) * LENGTH
    parts = []
    for sgn in (1.0, -1.0):
        stalk = csg.box((0.1 * W, thin, 0.02), (sgn * (W / 2 + 0.01 * W), yb + 0.015, z))  # sinks into the door
        housing = csg.box((0.09 * W, 0.032, max(thin, 0.018)), (sgn * (W / 2 + 0.07 * W), yb + 0.022, z - 0.004))
        parts += [stalk, housing]
    return parts


def _spoiler(z_tail: float, deck_y: float, W: float, thin: float, height: float) -> list[m3.Manifold]:
    """Rear wing on two posts standing on the boot lid."""
    z = z_tail + 0.045
    wing = csg.hull([
        csg.box((0.86 * W, thin, 0.06), (0.0, deck_y + height, z)),
        csg.box((0.86 * W, 1.8 * thin, 0.01), (0.0, deck_y + height + 0.006, z - 0.028)),
    ])
    posts = [csg.box((1.2 * thin, height + 0.012, 0.03), (s * 0.28 * W, deck_y + height / 2 - 0.006, z)) for s in (1, -1)]
    return [wing, *posts]


def _roof_rack(z0: float, z1: float, roof_y: float, half_w: float, thin: float, bars: int) -> list[m3.Manifold]:
    """Two rails on low feet along the roof, joined by cross bars."""
    parts = []
    rail_h = 1.4 * thin
    y_rail = roof_y + 0.018
    for s in (1.0, -1.0):
        x = s * 0.85 * half_w
        parts.append(csg.box((1.5 * thin, rail_h, z1 - z0), (x, y_rail, (z0 + z1) / 2)))
        for z in (z0 + 0.01, z1 - 0.01):
            # feet narrower than the rail: sharing its side planes, the rail's lower
            # edges would run along the feet's faces and touch them
            parts.append(csg.box((1.3 * thin, 0.03, 0.02), (x, roof_y + 0.004, z)))
    for z in np.linspace(z0 + 0.04, z1 - 0.04, bars):
        parts.append(csg.box((1.7 * half_w, thin, 0.018), (0.0, y_rail + 0.5 * rail_h, float(z))))
    return parts


@register("car")
def generate(rng: np.random.Generator) -> Shape:
    """One car: body type first, then dimensions and optional extras within it."""
    kind = str(rng.choice(list(TYPES), p=[0.26, 0.18, 0.2, 0.14, 0.12, 0.1]))
    rng_t = TYPES[kind]
    H, W = _u(rng, rng_t["H"]), _u(rng, rng_t["W"])
    yb = H * _u(rng, rng_t["belt"])
    wr, gc = _u(rng, rng_t["wr"]), _u(rng, rng_t["gc"])
    wheelbase = _u(rng, rng_t["wb"])
    roof_ratio = _u(rng, rng_t["roof"])
    thin = 0.011 * LENGTH  # smallest part thickness (the car's longest side is its length)

    body, st = _body(kind, rng, H, W, yb, gc, roof_ratio)
    z_front_axle = LENGTH / 2 - _u(rng, (0.17, 0.21)) * LENGTH
    if kind == "van":
        z_front_axle = LENGTH / 2 - _u(rng, (0.13, 0.16)) * LENGTH
    axles = [z_front_axle, z_front_axle - wheelbase]
    tyre_w = _u(rng, (0.075, 0.095)) * W * (1.2 if kind == "sports" else 1.0)

    # wheel arches: cylinders cut into the flanks, less deep than the tyre so it fuses with the body
    arch_r = wr * _u(rng, (1.1, 1.2))
    cutters = []
    for z in axles:
        for s in (1.0, -1.0):
            cutters.append(csg.rod((s * (W / 2 - 0.6 * tyre_w), 1.05 * wr, z), (s * (W / 2 + 0.05), 1.05 * wr, z),
                                   arch_r, segments=18))
    if kind == "sports":
        # the wedge nose sits below the arch tops: bulged front wings cover the wheels
        upper = csg.box((W, 2 * wr, 4 * arch_r), (0.0, 2.0 * wr, axles[0]))  # keep the wing's upper half only
        wings = [csg.ellipsoid((s * (W / 2 - 0.12 * W), 1.05 * wr, axles[0]),
                               (0.12 * W, arch_r + 0.02, 1.35 * arch_r), segments=20) ^ upper for s in (1.0, -1.0)]
        body = m3.Manifold.batch_boolean([body, *wings], m3.OpType.Add)
    tail_z = -LENGTH / 2
    if kind == "pickup":
        # open cargo bed behind the cab; its floor clears the wheel arches
        wall = 0.022 * LENGTH
        cab_back_z = LENGTH / 2 - st["cab_back"] * LENGTH
        floor = max(2.2 * wr + 0.012, yb - 0.12)
        z0, z1 = tail_z + wall, cab_back_z - 0.6 * wall
        cutters.append(csg.box((W - 2 * wall, H, z1 - z0), (0.0, floor + H / 2, (z0 + z1) / 2)))
    body = m3.Manifold.batch_boolean([body, *cutters], m3.OpType.Subtract)

    parts = [body]
    for z in axles:
        for s in (1.0, -1.0):
            parts.append(_wheel(s * (W / 2 - 0.01 * W), s, z, wr, tyre_w))
    parts += _mirrors(st["ws0"], yb, W, thin)

    # bumpers: slightly proud bars at both ends
    bumper_h = _u(rng, (0.025, 0.04))
    for z_end, sgn in ((LENGTH / 2, 1.0), (tail_z, -1.0)):
        parts.append(csg.box((0.86 * W, bumper_h, 0.04), (0.0, gc + 0.045, z_end - sgn * 0.012)))

    params = {
        "type": kind,
        "height": round(H, 4),
        "width": round(W, 4),
        "wheel_radius": round(wr, 4),
        "wheelbase": round(wheelbase, 4),
        "ground_clearance": round(gc, 4),
    }

    spoiler = kind in ("sedan", "sports", "hatchback") and bool(rng.random() < (0.6 if kind == "sports" else 0.25))
    if spoiler:
        if kind == "hatchback":
            # roof spoiler over the hatch: a short plate at the roof's rear edge
            z = LENGTH / 2 - st["roof_back"] * LENGTH
            parts.append(csg.box((W * roof_ratio * 0.95, 1.3 * thin, 0.05), (0.0, H - 0.01, z - 0.015)))
        else:
            parts += _spoiler(tail_z, st["deck"], W, thin, _u(rng, (0.03, 0.06)))
    params["spoiler"] = spoiler

    rack = kind in ("suv", "van", "hatchback") and bool(rng.random() < 0.5)
    if rack:
        z0 = LENGTH / 2 - (st["roof_front"] + 0.04) * LENGTH
        z1 = LENGTH / 2 - (st["roof_back"] - 0.04) * LENGTH
        parts += _roof_rack(z1, z0, H, W / 2 * roof_ratio, thin, int(rng.integers(2, 4)))
    params["roof_rack"] = rack

    antenna = bool(rng.random() < 0.35)
    if antenna:
        z = LENGTH / 2 - (st["roof_back"] - 0.03) * LENGTH
        base = np.array([0.0, H - 0.01, z])
        tip = base + np.array([0.0, _u(rng, (0.07, 0.11)), -0.04])
        parts.append(csg.rod(base, tip, 0.5 * thin, 0.45 * thin, segments=8))
    params["antenna"] = antenna

    spare = kind == "suv" and bool(rng.random() < 0.4)
    if spare:
        yc = max(gc + 0.5 * (H - gc), wr + gc + 0.02)
        parts.append(csg.rod((0.0, yc, tail_z + 0.01), (0.0, yc, tail_z - 0.8 * tyre_w), wr * 0.95, segments=20))
    params["spare_wheel"] = spare

    rollbar = kind == "pickup" and bool(rng.random() < 0.4)
    if rollbar:
        z = LENGTH / 2 - (st["cab_back"] + 0.035) * LENGTH
        top = H - 0.005
        for s in (1.0, -1.0):
            parts.append(csg.box((0.02, top - yb + 0.02, 0.02), (s * (W / 2 - 0.02), (top + yb) / 2, z)))
        parts.append(csg.box((W - 0.02, 0.02, 0.02), (0.0, top, z)))
    params["roll_bar"] = rollbar

    return Shape(csg.union(parts), params)
