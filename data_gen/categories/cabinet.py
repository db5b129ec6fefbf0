"""Procedural cabinets: wardrobes (2-4 tall doors, optional drawer row, cornice),
nightstands (drawers, drawer over door, or drawer over an open shelf),
sideboards (columns of doors and drawer stacks, optional top drawer row),
chests of drawers (1-2 columns of 3-6 drawers) and bookcases (open compartment
grid cut out of the carcass, optionally over a row of doors). Doors and drawer
fronts are thin raised plates (flat or with a recessed shaker panel) with bar,
knob or lip handles; bases are a recessed plinth, short legs, bun feet or flush.
"""

from __future__ import annotations

import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register

EPS = 0.005  # overlap between touching parts so they fuse

# (height, width, depth) ranges per kind, in metres
KINDS = {
    "wardrobe": ((1.8, 2.1), (0.9, 1.6), (0.52, 0.62)),
    "nightstand": ((0.5, 0.65), (0.4, 0.55), (0.35, 0.45)),
    "sideboard": ((0.75, 0.9), (1.3, 2.0), (0.4, 0.5)),
    "dresser": ((0.8, 1.3), (0.7, 1.5), (0.42, 0.55)),
    "bookcase": ((0.9, 2.0), (0.6, 1.2), (0.28, 0.4)),
}


def _stack(kinds, heights, x0, x1, y0, y1):
    """Cells (x0, x1, y0, y1, kind) stacked bottom-to-top in one column, heights as fractions."""
    hs = np.asarray(heights, float)
    edges = y0 + (y1 - y0) * np.concatenate([[0.0], np.cumsum(hs / hs.sum())])
    return [(x0, x1, float(a), float(b), k) for k, a, b in zip(kinds, edges[:-1], edges[1:])]


def _columns(widths, x0, x1):
    """x-edges of columns with the given relative widths."""
    ws = np.asarray(widths, float)
    e = x0 + (x1 - x0) * np.concatenate([[0.0], np.cumsum(ws / ws.sum())])
    return [(float(a), float(b)) for a, b in zip(e[:-1], e[1:])]


def _layout(rng, kind, x0, x1, y0, y1, params):
    """Front cells for one cabinet kind: a list of (x0, x1, y0, y1, 'door' | 'drawer' | 'open')."""
    W, H = x1 - x0, y1 - y0
    cells = []
    if kind == "wardrobe":
        n = int(rng.integers(2, 4)) if W < 1.3 else int(rng.integers(2, 5))
        drawers = int(rng.choice([0, 0, 1, 2]))
        dh = 0.2 / H  # fraction of the front taken by one bottom drawer row
        for a, b in _columns([1] * n, x0, x1):
            cells += _stack(["drawer"] * drawers + ["door"], [dh] * drawers + [1 - dh * drawers], a, b, y0, y1)
        params.update(doors=n, drawers=drawers * n)
    elif kind == "nightstand":
        style = str(rng.choice(["drawers", "drawer_door", "drawer_shelf"]))
        if style == "drawers":
            k = int(rng.integers(2, 4))
            cells = _stack(["drawer"] * k, [1] * k, x0, x1, y0, y1)
        else:
            cells = _stack(["door" if style == "drawer_door" else "open", "drawer"], [0.65, 0.35], x0, x1, y0, y1)
        params.update(front=style)
    elif kind == "sideboard":
        n = int(rng.integers(2, 5))
        top_row = bool(rng.random() < 0.35)
        col_kinds = [str(rng.choice(["doors", "drawers", "open"], p=[0.6, 0.3, 0.1])) for _ in range(n)]
        if "doors" not in col_kinds:
            col_kinds[0] = "doors"
        for (a, b), ck in zip(_columns([1] * n, x0, x1), col_kinds):
            if ck == "drawers":
                cells += _stack(["drawer"] * 3, [1, 1, 1], a, b, y0, y1)
            else:
                body = "door" if ck == "doors" else "open"
                cells += _stack([body, "drawer"], [0.75, 0.25], a, b, y0, y1) if top_row else _stack([body], [1], a, b, y0, y1)
        params.update(columns=n, column_kinds=",".join(col_kinds), top_drawers=top_row)
    elif kind == "dresser":
        cols = 2 if W > 1.0 and rng.random() < 0.6 else 1
        rows = int(rng.integers(3, 7))
        split_top = int(rng.choice([0, 2, 3])) if cols == 1 else 0
        heights = list(np.linspace(1.25, 0.85, rows))  # deeper drawers at the bottom
        for a, b in _columns([1] * cols, x0, x1):
            stack = _stack(["drawer"] * rows, heights, a, b, y0, y1)
            if split_top:
                _, _, ty0, ty1, _ = stack.pop()
                stack += [(c0, c1, ty0, ty1, "drawer") for c0, c1 in _columns([1] * split_top, a, b)]
            cells += stack
        params.update(drawer_columns=cols, drawer_rows=rows, split_top=split_top)
    else:  # bookcase
        cols = 1 if W < 0.8 else int(rng.integers(1, 4))
        lower = float(rng.uniform(0.3, 0.45)) if H > 1.3 and rng.random() < 0.35 else 0.0
        rows = max(2, int(round(H * (1 - lower) / float(rng.uniform(0.3, 0.42)))))
        for a, b in _columns([1] * cols, x0, x1):
            if lower:
                cells += _stack(["door"] + ["open"] * rows, [lower] + [(1 - lower) / rows] * rows, a, b, y0, y1)
            else:
                cells += _stack(["open"] * rows, [1] * rows, a, b, y0, y1)
        params.update(columns=cols, shelves=rows, lower_doors=bool(lower))
    return cells


def _bar(p0, p1, z_face, stand, r):
    """Bar handle from p0 to p1 ((x, y) on the front face) on two standoff posts.

    The posts start well behind ``z_face`` so they stay rooted in the plate even
    where it has a recessed (shaker) panel.
    """
    z = z_face + stand
    parts = [csg.rod((p0[0], p0[1], z), (p1[0], p1[1], z), r, segments=12)]
    for t in (0.12, 0.88):
        x, y = p0[0] + t * (p1[0] - p0[0]), p0[1] + t * (p1[1] - p0[1])
        parts.append(csg.rod((x, y, z_face - 0.012), (x, y, z + r * 0.5), r * 0.8, segments=10))
    return parts


def _knob(x, y, z_face, r):
    """Knob: a ball on a short neck (rooted behind the face, like the bar posts)."""
    return [csg.rod((x, y, z_face - 0.012), (x, y, z_face + 1.6 * r), r * 0.5, segments=10), csg.sphere((x, y, z_face + 1.6 * r), r, segments=12)]


def _fronts(rng, cells, z_face, size, params):
    """Raised door / drawer plates, their handles, and cutters for open cells."""
    gap = max(0.01, 0.007 * size)  # gaps between plates, still visible at grid resolution
    pt = max(0.012, 0.008 * size)  # plate thickness (how far it stands proud)
    hr = max(0.006, 0.0045 * size)  # handle bar radius
    handle = str(rng.choice(["bar", "knob", "lip"], p=[0.5, 0.3, 0.2]))
    shaker = bool(rng.random() < 0.35)
    parts, plates = [], []
    zf = z_face + pt  # front of the plates
    for x0, x1, y0, y1, kind in cells:
        if kind == "open":
            continue
        a0, a1, b0, b1 = x0 + gap / 2, x1 - gap / 2, y0 + gap / 2, y1 - gap / 2
        plate = csg.box_between(a0, a1, b0, b1, z_face - EPS, zf)
        border = min(0.06, 0.18 * min(a1 - a0, b1 - b0))
        if shaker and kind == "door" and border > 0.03:
            # shaker door: a shallow recessed panel inside a frame
            plate = csg.difference(plate, [csg.box_between(a0 + border, a1 - border, b0 + border, b1 - border, zf - pt * 0.5, zf + 0.01)])
        plates.append(plate)
        cx, cy = (a0 + a1) / 2, (b0 + b1) / 2
        if kind == "door":
            # handle on the edge that meets the neighbouring door, or toward the middle
            side = -1.0 if cx > 0 else 1.0
            hx = cx + side * ((a1 - a0) / 2 - max(0.04, 0.06 * (a1 - a0)))
            hl = min(0.3, 0.25 * (b1 - b0))
            hy = cy if b1 - b0 < 0.9 else min(cy, 1.0)  # tall doors: handle at hand height
            hy = float(np.clip(hy, b0 + hl, b1 - hl))
            if handle == "knob":
                parts += _knob(hx, hy, zf, 1.6 * hr)
            else:
                parts += _bar((hx, hy - hl / 2), (hx, hy + hl / 2), zf, 0.025, hr)
        else:
            hl = min(0.25, 0.4 * (a1 - a0))
            hy = cy + 0.15 * (b1 - b0)
            if handle == "bar":
                parts += _bar((cx - hl / 2, hy), (cx + hl / 2, hy), zf, 0.025, hr)
            elif handle == "knob":
                for x in ([cx] if a1 - a0 < 0.6 else [cx - (a1 - a0) / 4, cx + (a1 - a0) / 4]):
                    parts += _knob(x, hy, zf, 1.6 * hr)
            else:
                # lip pull: a thin strip along the drawer's top edge
                lh = max(0.012, 0.008 * size)
                parts.append(csg.box_between(cx - hl / 2, cx + hl / 2, b1 - lh - 0.005, b1 - 0.005, zf - EPS, zf + 0.02))
    params.update(handles=handle if plates else "none", shaker=shaker and bool(plates))
    return plates + parts


def _base(rng, kind, W, D, params):
    """Plinth, legs, bun feet or nothing; returns (parts, height of the carcass bottom)."""
    choices = {"wardrobe": ["plinth", "flush", "feet"], "bookcase": ["plinth", "flush"],
               "nightstand": ["legs", "legs", "plinth", "flush"], "sideboard": ["legs", "plinth", "feet"],
               "dresser": ["plinth", "legs", "feet", "flush"]}[kind]
    base = str(rng.choice(choices))
    parts = []
    if base == "plinth":
        bh = float(rng.uniform(0.05, 0.11))
        inset = float(rng.uniform(0.015, 0.05))
        parts.append(csg.box_between(-W / 2 + inset, W / 2 - inset, 0.0, bh + EPS, -D / 2 + inset, D / 2 - inset))
    elif base == "legs":
        bh = float(rng.uniform(0.1, 0.25))
        r = float(rng.uniform(0.015, 0.025))
        splay = float(rng.uniform(0.0, 0.04)) if rng.random() < 0.5 else 0.0
        for sx in (-1, 1):
            for sz in (-1, 1):
                x, z = sx * (W / 2 - r - 0.02), sz * (D / 2 - r - 0.02)
                parts.append(csg.rod((x + sx * splay, 0.0, z + sz * splay), (x, bh + EPS, z), r * 0.6, r, segments=12))
    elif base == "feet":
        bh = float(rng.uniform(0.04, 0.08))
        fr = max(bh * 0.6, 0.03)
        for sx in (-1, 1):
            for sz in (-1, 1):
                x, z = sx * (W / 2 - fr - 0.01), sz * (D / 2 - fr - 0.01)
                parts.append(csg.rod((x, 0.0, z), (x, bh + EPS, z), fr * 0.7, fr, segments=16))
    else:
        bh = 0.0
    params["base"] = base
    return parts, bh


@register("cabinet")
def generate(rng: np.random.Generator) -> Shape:
    """One cabinet: proportions from its kind, a carcass, a front layout, a base and a top."""
    kind = str(rng.choice(list(KINDS), p=[0.2, 0.2, 0.2, 0.2, 0.2]))
    (h0, h1), (w0, w1), (d0, d1) = KINDS[kind]
    H, W, D = float(rng.uniform(h0, h1)), float(rng.uniform(w0, w1)), float(rng.uniform(d0, d1))
    size = max(H, W)
    params: dict = {"kind": kind, "height": round(H, 3), "width": round(W, 3), "depth": round(D, 3)}
    base_parts, y0 = _base(rng, kind, W, D, params)
    # overhanging top slab (cornice for wardrobes), or a flush top
    top_t = float(rng.uniform(0.02, 0.045)) if rng.random() < 0.6 else 0.0
    over = float(rng.uniform(0.0, 0.03)) if top_t else 0.0
    y1 = H - top_t
    wt = max(0.018, 0.01 * size)  # carcass wall / shelf thickness
    carcass = csg.box_between(-W / 2, W / 2, y0, y1 + (EPS if top_t else 0.0), -D / 2, D / 2)
    cells = _layout(rng, kind, -W / 2 + wt, W / 2 - wt, y0 + wt, y1 - wt, params)
    # open cells are cut out of the carcass (leaving the back panel and dividers)
    cuts = [
        csg.box_between(x0 + wt / 2, x1 - wt / 2, c0 + wt / 2, c1 - wt / 2, -D / 2 + wt, D / 2 + 0.1)
        for x0, x1, c0, c1, k in cells if k == "open"
    ]
    parts = [csg.difference(carcass, cuts) if cuts else carcass]
    parts += _fronts(rng, cells, D / 2, size, params)
    if top_t:
        parts.append(csg.box_between(-W / 2 - over, W / 2 + over, y1, H, -D / 2 - min(over, 0.01), D / 2 + over + 0.012))
    parts += base_parts
    params.update(top_overhang=round(over, 3))
    return Shape(csg.trim_below(csg.union(parts)), params)
