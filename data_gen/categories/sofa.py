"""Procedural sofas (and, through :func:`upholstered`, one-seat armchairs): 2-4
seat cushions on a box frame; arms none / square (track) / rolled; loose leaning
back cushions or a tight back with a square or rounded top; low or high back;
short legs (round tapered or block), a recessed plinth or a skirt to the floor;
straight, chaise (one seat runs forward) or L-shaped sectional (a return section
with its own side back) layouts.
"""

from __future__ import annotations

import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register

EPS = 0.01  # overlap (m) between touching parts so they fuse; a sofa is ~2 m long
COINCIDE = 0.004  # clearance that keeps cushion faces off coplanar / coincident contact


def _rounded_rect(u0, u1, v0, v1, r, bottom, n=4):
    """Rectangle [u0, u1] x [v0, v1] with its top corners (and the bottom ones if ``bottom``) rounded by r."""
    def arc(cu, cv, a0):
        return [(cu + r * np.cos(a), cv + r * np.sin(a)) for a in np.linspace(a0, a0 + np.pi / 2, n + 1)]
    pts = arc(u1 - r, v1 - r, 0.0) + arc(u0 + r, v1 - r, np.pi / 2)
    pts += arc(u0 + r, v0 + r, np.pi) + arc(u1 - r, v0 + r, 1.5 * np.pi) if bottom else [(u0, v0), (u1, v0)]
    return np.array(pts)


def _rounded_box(x0, x1, y0, y1, z0, z1, r, bottom=True):
    """Cushion: a box with rounded horizontal edges.

    It is the intersection of two extruded rounded rectangles (side profile along
    x, front profile along z). A hull of corner spheres would be simpler, but
    manifold3d's hull of that many coplanar points sometimes returns a mesh with
    a non-manifold edge. Seat cushions pass ``bottom=False``: their bottom sits
    inside the frame, and rounding it would put arc vertices near the frame's top
    plane, where booleans leave zero-volume slivers.
    """
    r = min(r, (x1 - x0) / 2.01, (y1 - y0) / 2.01, (z1 - z0) / 2.01)
    side = csg.extrude_side(_rounded_rect(z0, z1, y0, y1, r, bottom), x1 - x0 + 0.02).translate(((x0 + x1) / 2, 0.0, 0.0))
    # the front profile reaches 1 cm lower so the two prisms do not share the bottom face
    front = csg.extrude_xy(_rounded_rect(x0, x1, y0 - 0.01, y1, r, False), z1 - z0 + 0.02, z0 - 0.01)
    return side ^ front


def _cushions(x0, x1, z0, z1, y0, y1, n, along_x, gap, r, bottom=False):
    """``n`` cushions side by side filling the rectangle, split along x or z, with grooves between."""
    out = []
    lo, hi = (x0, x1) if along_x else (z0, z1)
    step = (hi - lo) / n
    for k in range(n):
        a, b = lo + k * step + (gap / 2 if k else 0.0), lo + (k + 1) * step - (gap / 2 if k < n - 1 else 0.0)
        if along_x:
            out.append(_rounded_box(a, b, y0, y1, z0, z1, r, bottom))
        else:
            out.append(_rounded_box(x0, x1, y0, y1, a, b, r, bottom))
    return out


def _arm(style, x0, x1, y0, y1, z0, z1, outward):
    """Arm block; a rolled arm gets a horizontal roll along z that bulges ``outward`` (+-1 in x)."""
    if style == "square":
        return csg.box_between(x0, x1, y0, y1, z0, z1)
    r = 0.55 * (x1 - x0)
    xc = (x0 + x1) / 2 + outward * 0.25 * (x1 - x0)
    roll = csg.rod((xc, y1 - r, z0), (xc, y1 - r, z1), r, segments=20)
    return csg.union([csg.box_between(x0, x1, y0, y1 - r + EPS, z0, z1), roll])


def _back(x0, x1, y0, y1, z0, z1, top, along_x=True):
    """Back frame; a rounded top is a hull with a horizontal rod along the top edge."""
    if top == "square":
        return csg.box_between(x0, x1, y0, y1, z0, z1)
    if along_x:
        r = (z1 - z0) / 2
        rod = csg.rod((x0, y1 - r, (z0 + z1) / 2), (x1, y1 - r, (z0 + z1) / 2), r, segments=20)
    else:
        r = (x1 - x0) / 2
        rod = csg.rod(((x0 + x1) / 2, y1 - r, z0), ((x0 + x1) / 2, y1 - r, z1), r, segments=20)
    return csg.hull([csg.box_between(x0, x1, y0, y1 - r, z0, z1), rod])


def _legs(rng, rects, leg_h, params):
    """Short legs at the corners of each frame rectangle (plus mid legs under long spans)."""
    style = str(rng.choice(["round", "block"]))
    r = float(rng.uniform(0.02, 0.035))
    inset = r + float(rng.uniform(0.01, 0.05))
    out = []
    for x0, x1, z0, z1 in rects:
        xs = [x0 + inset, x1 - inset]
        zs = [z0 + inset, z1 - inset]
        if x1 - x0 > 1.9:
            xs.append((x0 + x1) / 2)
        if z1 - z0 > 1.9:
            zs.append((z0 + z1) / 2)
        for x in xs:
            for z in zs:
                if style == "round":
                    out.append(csg.rod((x, 0.0, z), (x, leg_h + EPS, z), r * 0.7, r, segments=16))
                else:
                    out.append(csg.box_between(x - r, x + r, 0.0, leg_h + EPS, z - r, z + r))
    params["leg_style"] = style
    return out


@register("sofa")
def generate(rng: np.random.Generator) -> Shape:
    """One sofa: frame + seat cushions + back + arms + base, in one of three layouts."""
    return upholstered(rng, armchair=False)


def upholstered(rng: np.random.Generator, armchair: bool) -> Shape:
    """A sofa, or with ``armchair`` a one-seat upholstered armchair (a club chair: straight layout, a chair's
    seat width and depth, arms more often). A sofa draws the same numbers either way."""
    layout = "straight" if armchair else str(rng.choice(["straight", "chaise", "sectional"], p=[0.55, 0.2, 0.25]))
    n = 1 if armchair else int(rng.integers(2, 4))  # seats (back cushions follow this)
    n_seat = n if armchair else (1 if rng.random() < 0.2 else n)  # sometimes one long bench cushion
    sw = float(rng.uniform(0.5, 0.66) if armchair else rng.uniform(0.55, 0.7))  # width of one seat
    D = float(rng.uniform(0.72, 0.92) if armchair else rng.uniform(0.82, 1.0))
    bt = float(rng.uniform(0.15, 0.25))  # back thickness
    arm_style = str(rng.choice(["none", "square", "rolled"], p=[0.1, 0.5, 0.4] if armchair else [0.15, 0.5, 0.35]))
    aw = float(rng.uniform(0.1, 0.24)) if arm_style != "none" else 0.0
    base = str(rng.choice(["legs", "plinth", "skirt"], p=[0.6, 0.25, 0.15]))
    leg_h = {"legs": float(rng.uniform(0.06, 0.16)), "plinth": float(rng.uniform(0.04, 0.09)), "skirt": 0.0}[base]
    fh = float(rng.uniform(0.18, 0.28))  # frame (under the cushions) height
    ct = float(rng.uniform(0.09, 0.16))  # seat cushion thickness
    seat_y = leg_h + fh  # top of the frame
    seat_top = seat_y + ct
    back_top = seat_top + float(rng.uniform(0.25, 0.5))
    arm_top = seat_top + float(rng.uniform(0.1, 0.24))
    back_top = max(back_top, arm_top + 0.08)
    back_style = str(rng.choice(["cushions", "tight_square", "tight_rounded"], p=[0.5, 0.25, 0.25]))
    gap = float(rng.uniform(0.012, 0.022))  # grooves between cushions
    rr = float(rng.uniform(0.02, 0.05))  # cushion edge rounding
    side = int(rng.choice([-1, 1]))  # which end the chaise / return sits on
    params: dict = {"layout": layout, "seats": n, "seat_cushions": n_seat, "arms": arm_style, "base": base, "back": back_style,
                    "depth": round(D, 3), "back_height": round(back_top, 3)}

    # x extents: [opposite arm][n seats][arm, or the return's side back for a sectional]
    end_w = bt if layout == "sectional" else aw
    W = aw + n * sw + end_w
    xl, xr = -W / 2, W / 2
    if side > 0:
        sx0, sx1 = xl + aw, xr - end_w  # seat span
    else:
        sx0, sx1 = xl + end_w, xr - aw
    # cushions stay a few mm clear of the arms and the frame's ends: a cushion face
    # coplanar with an arm face makes manifold3d leave zero-volume slivers
    ux0, ux1 = sx0 + COINCIDE, sx1 - COINCIDE
    z_back, z_front = -D / 2, D / 2
    z_seat0 = z_back + bt
    y_floor = leg_h

    parts = []
    frames = [(xl, xr, z_back, z_front)]  # frame rectangles (x0, x1, z0, z1), for base and legs
    parts.append(csg.box_between(xl, xr, y_floor, seat_y, z_back, z_front))
    # the back frame stands in the seat frame rather than on the floor line: with a shared
    # bottom face, manifold3d could leave a leg through both as a separate body
    parts.append(_back(xl, xr, y_floor + EPS, back_top, z_back, z_seat0,
                       "square" if back_style == "cushions" else back_style[6:]))
    seat_cushions = _cushions(ux0, ux1, z_seat0 - EPS, z_front + 0.015, seat_y - EPS, seat_top, n_seat, True, gap, rr)

    def add_arm(x_outer, z0, z1):
        # arm on the x side whose outer face is x_outer (inner face aw toward the centre)
        s = 1 if x_outer > 0 else -1
        a, b = sorted((x_outer, x_outer - s * aw))
        parts.append(_arm(arm_style, a, b, y_floor, arm_top, z0, z1, s))

    chaise_len = 0.0
    if layout == "straight":
        if aw:
            add_arm(xl, z_back, z_front)
            add_arm(xr, z_back, z_front)
    elif layout == "chaise":
        # the end seat on ``side`` runs forward: extend the frame and lay a long cushion over it
        chaise_len = float(rng.uniform(1.35, 1.7))
        zc = z_back + chaise_len
        cx0, cx1 = (sx1 - (sx1 - sx0) / n, xr) if side > 0 else (xl, sx0 + (sx1 - sx0) / n)
        frames.append((cx0, cx1, z_front - EPS, zc))
        parts.append(csg.box_between(cx0, cx1, y_floor, seat_y, z_front - EPS, zc))
        ex0, ex1 = (cx0 + gap / 2, ux1) if side > 0 else (ux0, cx1 - gap / 2)
        if n_seat == n:
            # the chaise cushion replaces that seat's cushion (one long cushion)
            seat_cushions.pop(-1 if side > 0 else 0)
            z_start = z_seat0 - EPS
        else:
            # over a single bench cushion: start a little behind its front edge, and keep
            # the rounded sides 4 mm clear of the bench cushion's sides (manifold3d can
            # leave a stray sliver where two identical curved surfaces coincide)
            ex0, ex1, z_start = ex0 + COINCIDE, ex1 - COINCIDE, z_front - 0.05
        parts.append(_rounded_box(ex0, ex1, seat_y - EPS, seat_top, z_start, zc + 0.015, rr))
        if aw:
            add_arm(xl, z_back, z_front if side > 0 else zc)
            add_arm(xr, z_back, zc if side > 0 else z_front)
    else:
        # sectional: a return section on ``side`` with a back along its outer side
        chaise_len = float(rng.uniform(1.5, 2.1))
        zc = z_back + chaise_len
        xo = xr if side > 0 else xl
        rx0, rx1 = sorted((xo, xo - side * D))
        frames.append((rx0, rx1, z_front - EPS, zc))
        parts.append(csg.box_between(rx0, rx1, y_floor, seat_y, z_front - EPS, zc))
        bx0, bx1 = sorted((xo, xo - side * bt))
        side_style = "square" if back_style == "cushions" else back_style[6:]
        parts.append(_back(bx0, bx1, y_floor, back_top, z_back, zc - (aw if aw else 0.0) + EPS, side_style, along_x=False))
        # return cushions: the seat strip in front of the main seats, between the side back and the inner edge
        cx0, cx1 = sorted((xo - side * bt, xo - side * D))
        # with a front arm the cushions run into it: ending flush on its face, their
        # rounded ends would touch it along edges instead of fusing
        z_end = zc - aw + EPS if aw else zc + 0.015
        m = 1 if z_end - z_front < 0.9 else 2
        # inset in x so their rounded sides do not coincide with the corner seat cushion's
        parts += _cushions(cx0 + COINCIDE, cx1 - COINCIDE, z_front - 0.02 + gap, z_end, seat_y - EPS, seat_top, m, False, gap, rr)
        if aw:
            add_arm(-xo, z_back, z_front)
            # arm across the front end of the return
            parts.append(_arm("square", rx0, rx1, y_floor, arm_top, zc - aw, zc, 0))
        params["return_cushions"] = m

    parts += seat_cushions
    if back_style == "cushions":
        # loose back cushions leaning on the back frame, one per seat
        bc_t = float(rng.uniform(0.12, 0.2))
        lean = float(rng.uniform(6.0, 14.0))
        for c in _cushions(ux0, ux1, z_seat0 - 0.03, z_seat0 + bc_t, seat_top - 0.03, back_top - 0.03, n, True, gap, rr * 1.5, bottom=True):
            parts.append(c.translate((0.0, -seat_top, -z_seat0)).rotate((-lean, 0.0, 0.0)).translate((0.0, seat_top, z_seat0)))
        if layout == "sectional":
            xo = xr if side > 0 else xl
            ax0, ax1 = sorted((xo - side * (bt - 0.03), xo - side * (bt + bc_t)))
            z_end = zc - aw - 0.02 if aw else zc - 0.05
            parts.append(_rounded_box(ax0, ax1, seat_top - 0.03, back_top - 0.03, z_seat0 + bc_t * 0.5, z_end, rr * 1.5))
        params["lean"] = round(lean, 1)

    if base == "legs":
        parts += _legs(rng, frames, leg_h, params)
    elif base == "plinth":
        inset = float(rng.uniform(0.03, 0.08))
        for k, (x0, x1, z0, z1) in enumerate(frames):
            z0 = z0 + inset if k == 0 else z_back + inset  # extra sections' plinths run under the main one
            parts.append(csg.box_between(x0 + inset, x1 - inset, 0.0, leg_h + EPS, z0, z1 - inset))
    params.update(width=round(W, 3), chaise_length=round(chaise_len, 3))
    return Shape(csg.union(parts), params)
