"""Procedural watercraft: sailboats, motorboats, ships, canoes, kayaks and rowboats.

Structural variants (recorded in ``params``):

* ``sailboat``: sloop / cat / ketch rig (one or two thin masts, boom, triangular
  main and optional jib), fin keel with or without a bulb, or a long keel;
  rudder; low cabin trunk.
* ``motorboat``: deep-V hull with a transom; cuddy cabin with raked windshield,
  cabin cruiser with flybridge, or centre console under a T-top on thin posts;
  optional outboard motor, bow rail, radar mast.
* ``ship``: long boxy hull; cargo ship (container stacks, aft bridge block,
  funnel, optional cranes), liner/ferry (stepped multi-deck superstructure, one to
  three funnels) or warship (turrets with thin gun barrels, midships
  superstructure, lattice mast, funnel).
* ``canoe``: hollowed double-ended open hull with thwarts.
* ``kayak``: slender closed hull with a crowned deck, cockpit recess and coaming.
* ``rowboat``: hollowed open hull with a transom and bench seats.

Hulls are lofts of superellipse sections whose exponent sets the bottom shape
(1 = V, 2 = round bilge, 4 = boxy), beam, sheer and keel line vary along the
length.  The bow points to +z, +y is up, the hull is 1 unit long.
"""

from __future__ import annotations

import manifold3d as m3
import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register

LENGTH = 1.0


# ----------------------------------------------------------------------------
# loft helper
# ----------------------------------------------------------------------------


# ----------------------------------------------------------------------------
# hull
# ----------------------------------------------------------------------------


class Hull:
    """Hull lines: half beam, deck height and keel depth as functions of t (0 stern .. 1 bow)."""

    def __init__(self, beam, depth, draft, p, t_max, bow_fine, stern_fine, transom, bow_sheer,
                 stern_sheer, bow_rise, stern_rise, camber, rake, transom_depth=0.0):
        self.beam, self.depth, self.draft, self.p = beam, depth, draft, p
        self.transom_depth = transom_depth  # keel depth kept at the stern, as a fraction of the draft
        self.t_max, self.bow_fine, self.stern_fine, self.transom = t_max, bow_fine, stern_fine, transom
        self.bow_sheer, self.stern_sheer = bow_sheer, stern_sheer
        self.bow_rise, self.stern_rise = bow_rise, stern_rise  # where the keel starts to rise
        self.camber, self.rake = camber, rake

    @staticmethod
    def z(t: float) -> float:
        return -LENGTH / 2 + t * LENGTH

    def half_beam(self, t: float) -> float:
        if t >= self.t_max:
            u = (t - self.t_max) / (1.0 - self.t_max)
            f = max(0.0, 1.0 - u ** self.bow_fine) ** 0.7
        else:
            u = (self.t_max - t) / self.t_max
            f = self.transom + (1.0 - self.transom) * max(0.0, 1.0 - u ** self.stern_fine) ** 0.7
        return max(self.beam / 2 * f, 0.006 * LENGTH)

    def deck(self, t: float) -> float:
        fwd = max(0.0, (t - 0.5) / 0.5) ** 2
        aft = max(0.0, (0.5 - t) / 0.5) ** 2
        return self.depth + self.bow_sheer * fwd + self.stern_sheer * aft

    def keel(self, t: float) -> float:
        # f = 1: full draft; toward the ends the keel line rises and blends into the stem / stern
        f = 1.0
        if t > self.bow_rise:
            f = 1.0 - ((t - self.bow_rise) / (1.0 - self.bow_rise)) ** 1.6
        elif t < self.stern_rise:
            f = 1.0 - ((self.stern_rise - t) / self.stern_rise) ** 1.6 * (1.0 - self.transom_depth)
        f = max(f, 0.0)
        return -self.draft * f + 0.9 * (self.deck(t) - 0.02 * LENGTH) * (1.0 - f)

    def ring(self, t: float, shrink: float = 0.0, lift: float = 0.0) -> np.ndarray:
        """Section at t; ``shrink`` offsets it inward (hollowing), ``lift`` raises the deck line (cutters)."""
        b = self.half_beam(t) - shrink
        yd = self.deck(t)
        yk = self.keel(t) + shrink
        h = max(yd - yk, 0.004)
        xs = np.linspace(b, -b, 7)
        deck = np.stack([xs, yd + lift + self.camber * b * (1.0 - (xs / b) ** 2)], 1)
        phi = np.linspace(np.pi, 2.0 * np.pi, 19)[1:-1]
        c, s = np.cos(phi), np.abs(np.sin(phi))
        bottom = np.stack([b * np.sign(c) * np.abs(c) ** (2.0 / self.p), yd - h * s ** (2.0 / self.p)], 1)
        pts = np.concatenate([deck, bottom])
        return np.concatenate([pts, np.full((len(pts), 1), self.z(t))], 1)

    def solid(self, pointed_stern: bool, t0: float = 0.0, t1: float = 1.0, shrink: float = 0.0,
              lift: float = 0.0) -> m3.Manifold:
        """Loft from t0 to t1 (shrunk/lifted variants give the cutter for open boats)."""
        lo = t0 + (0.03 if pointed_stern else 0.0)
        hi = t1 - 0.03
        # extra stations near the ends, where beam and keel change fastest
        ts = np.unique(np.concatenate([np.linspace(lo, hi, 14), [lo + 0.01, hi - 0.01, hi - 0.005]]))
        rings = [self.ring(float(t), shrink, lift) for t in ts]
        bow = (0.0, self.deck(t1) + lift, self.z(t1) + self.rake)
        stern = (0.0, self.deck(t0) + lift - 0.3 * self.depth, self.z(t0) - 0.3 * self.rake) if pointed_stern else None
        return csg.loft(rings, start_tip=stern, end_tip=bow)


def _deck_box(hull: Hull, t0: float, t1: float, width: float, height: float, x: float = 0.0) -> m3.Manifold:
    """Box standing on the deck between stations t0 and t1, sunk a little into the hull."""
    base = min(hull.deck(t0), hull.deck(t1), hull.deck(0.5)) - 0.012 * LENGTH
    top = max(hull.deck(t0), hull.deck(t1)) + height
    z0, z1 = hull.z(t0), hull.z(t1)
    return csg.box((width, top - base, z1 - z0), (x, (base + top) / 2, (z0 + z1) / 2))


# ----------------------------------------------------------------------------
# sailboat
# ----------------------------------------------------------------------------


def _sail(points_zy: list[tuple[float, float]], thin: float) -> m3.Manifold:
    return csg.extrude_side(np.array(points_zy), thin)


def _sailboat(rng):
    hull = Hull(beam=LENGTH / float(rng.uniform(2.9, 3.6)), depth=float(rng.uniform(0.05, 0.07)),
                draft=float(rng.uniform(0.04, 0.06)), p=float(rng.uniform(1.6, 2.4)), t_max=float(rng.uniform(0.4, 0.5)),
                bow_fine=2.0, stern_fine=3.0, transom=float(rng.uniform(0.55, 0.8)), bow_sheer=0.025,
                stern_sheer=0.005, bow_rise=0.6, stern_rise=0.3, camber=0.08, rake=0.03, transom_depth=0.2)
    mast_h = float(rng.uniform(1.0, 1.4)) * LENGTH
    keel_kind = str(rng.choice(["fin-bulb", "fin", "long"], p=[0.45, 0.3, 0.25]))
    keel_depth = float(rng.uniform(0.14, 0.22)) * LENGTH if keel_kind != "long" else float(rng.uniform(0.06, 0.09)) * LENGTH
    lmax = max(LENGTH, mast_h + hull.depth + keel_depth + hull.draft)
    thin = 0.011 * lmax
    parts = [hull.solid(pointed_stern=False)]

    # keel: swept plate hanging from the hull bottom amidships
    kz = hull.z(0.48)
    kb = hull.keel(0.48) + 0.01
    if keel_kind == "long":
        chord = 0.5 * LENGTH
        keel = [(kz + 0.3 * chord, kb), (kz - 0.7 * chord, kb), (kz - 0.6 * chord, kb - keel_depth),
                (kz + 0.1 * chord, kb - keel_depth)]
        kw = 0.04 * LENGTH
    else:
        chord = float(rng.uniform(0.12, 0.18)) * LENGTH
        keel = [(kz + 0.5 * chord, kb), (kz - 0.5 * chord, kb), (kz - 0.5 * chord - 0.25 * keel_depth, kb - keel_depth),
                (kz + 0.1 * chord - 0.25 * keel_depth, kb - keel_depth)]
        kw = max(0.022 * LENGTH, 1.4 * thin)
    parts.append(csg.extrude_side(np.array(keel), kw))
    if keel_kind == "fin-bulb":
        bz = kz - 0.25 * keel_depth - 0.15 * chord
        parts.append(csg.ellipsoid((0.0, kb - keel_depth, bz), (0.035, 0.03, 0.7 * chord), segments=16))

    # rudder: a thin plate ahead of the transom
    rz = hull.z(0.07)
    rb = hull.keel(0.07) + 0.012
    rd = float(rng.uniform(0.08, 0.12)) * LENGTH
    parts.append(csg.extrude_side(np.array([(rz + 0.04, rb), (rz - 0.03, rb), (rz - 0.02, rb - rd), (rz + 0.03, rb - rd)]),
                                  max(0.015 * LENGTH, thin)))

    # cabin trunk
    t_mast = float(rng.uniform(0.56, 0.64))
    cabin = bool(rng.random() < 0.8)
    if cabin:
        ct0, ct1 = t_mast - float(rng.uniform(0.25, 0.35)), t_mast + 0.04
        w = 2 * hull.half_beam(0.5) * 0.6
        y0 = hull.deck(0.5) - 0.01
        h = float(rng.uniform(0.035, 0.05))
        parts.append(csg.hull([
            csg.box((w, 0.01, hull.z(ct1) - hull.z(ct0)), (0.0, y0, (hull.z(ct0) + hull.z(ct1)) / 2)),
            csg.box((0.85 * w, 0.01, 0.8 * (hull.z(ct1) - hull.z(ct0))), (0.0, y0 + h, (hull.z(ct0) + hull.z(ct1)) / 2 - 0.02)),
        ]))

    rig = str(rng.choice(["sloop", "cat", "ketch"], p=[0.6, 0.2, 0.2]))
    mast_r = max(0.6 * thin, 0.006 * lmax)

    def mast_and_main(t, height, boom_len):
        z = hull.z(t)
        foot = hull.deck(t) - 0.02
        top = hull.deck(t) + height
        boom_y = hull.deck(t) + 0.07 * LENGTH
        out = [csg.rod((0.0, foot, z), (0.0, top, z), mast_r, 0.75 * mast_r, segments=12),
               csg.rod((0.0, boom_y, z + mast_r), (0.0, boom_y, z - boom_len), 0.8 * mast_r, segments=10)]
        out.append(_sail([(z - 0.3 * mast_r, boom_y), (z - 0.3 * mast_r, top - 0.02 * height),
                          (z - 0.97 * boom_len, boom_y)], thin))
        return out, top

    boom_len = min(float(rng.uniform(0.3, 0.4)) * LENGTH, hull.z(t_mast) - hull.z(0.02))
    main, top = mast_and_main(t_mast, mast_h, boom_len)
    parts += main
    if rig in ("sloop", "ketch"):
        z = hull.z(t_mast)
        hounds = top - float(rng.uniform(0.05, 0.2)) * mast_h
        tack = (hull.z(0.95), hull.deck(0.95) - 0.005)
        clew_z = z - float(rng.uniform(0.0, 0.12)) * LENGTH
        clew_y = hull.deck(t_mast) + 0.06 * LENGTH
        parts.append(_sail([(z + 0.3 * mast_r, hounds), tack, (clew_z, clew_y)], thin))
    if rig == "ketch":
        t_miz = float(rng.uniform(0.17, 0.24))
        miz, _ = mast_and_main(t_miz, 0.55 * mast_h, min(0.18 * LENGTH, hull.z(t_miz) - hull.z(0.0) + 0.05))
        parts += miz
    params = {"type": "sailboat", "rig": rig, "keel": keel_kind, "cabin": cabin,
              "mast_height": round(mast_h, 3), "beam": round(hull.beam, 3)}
    return parts, params


# ----------------------------------------------------------------------------
# motorboat
# ----------------------------------------------------------------------------


def _motorboat(rng):
    hull = Hull(beam=LENGTH / float(rng.uniform(2.7, 3.4)), depth=float(rng.uniform(0.07, 0.1)),
                draft=float(rng.uniform(0.05, 0.07)), p=float(rng.uniform(1.1, 1.6)), t_max=float(rng.uniform(0.35, 0.45)),
                bow_fine=1.8, stern_fine=4.0, transom=float(rng.uniform(0.8, 0.92)), bow_sheer=float(rng.uniform(0.02, 0.05)),
                stern_sheer=0.0, bow_rise=0.55, stern_rise=0.05, camber=0.06, rake=0.05,
                transom_depth=0.85)
    thin = 0.011 * LENGTH
    parts = [hull.solid(pointed_stern=False)]
    layout = str(rng.choice(["cuddy", "cruiser", "console"], p=[0.35, 0.35, 0.3]))
    bw = 2 * hull.half_beam(0.45)

    if layout == "cuddy":
        # low cabin forward with a raked windshield sweeping back over the cockpit
        t0, t1 = float(rng.uniform(0.4, 0.48)), float(rng.uniform(0.72, 0.8))
        y0 = hull.deck(0.5) - 0.01
        h = float(rng.uniform(0.04, 0.06))
        parts.append(csg.hull([
            csg.box((0.85 * bw, 0.01, hull.z(t1) - hull.z(t0)), (0.0, y0, (hull.z(t0) + hull.z(t1)) / 2)),
            csg.box((0.7 * bw, 0.01, 0.1), (0.0, y0 + h, hull.z(t0) + 0.07)),
        ]))
    elif layout == "cruiser":
        t0, t1 = float(rng.uniform(0.2, 0.3)), float(rng.uniform(0.6, 0.7))
        y0 = hull.deck(0.45) - 0.01
        h = float(rng.uniform(0.07, 0.1))
        z0, z1 = hull.z(t0), hull.z(t1)
        parts.append(csg.hull([
            csg.box((0.85 * bw, 0.01, z1 - z0), (0.0, y0, (z0 + z1) / 2)),
            csg.box((0.8 * bw, 0.01, 0.8 * (z1 - z0)), (0.0, y0 + h, (z0 + z1) / 2 - 0.1 * (z1 - z0))),
        ]))
        if rng.random() < 0.6:  # flybridge with a windscreen on the cabin roof
            fz0, fz1 = z0 + 0.1 * (z1 - z0), z0 + 0.55 * (z1 - z0)
            parts.append(csg.hull([
                csg.box((0.7 * bw, 0.01, fz1 - fz0), (0.0, y0 + h - 0.005, (fz0 + fz1) / 2)),
                csg.box((0.6 * bw, 0.01, 0.6 * (fz1 - fz0)), (0.0, y0 + h + 0.035, (fz0 + fz1) / 2 - 0.01)),
            ]))
            layout = "cruiser-flybridge"
    else:
        # centre console under a T-top carried on four thin posts
        tc = float(rng.uniform(0.42, 0.5))
        zc = hull.z(tc)
        y0 = hull.deck(tc) - 0.01
        parts.append(csg.hull([
            csg.box((0.35 * bw, 0.01, 0.12), (0.0, y0, zc)),
            csg.box((0.3 * bw, 0.01, 0.07), (0.0, y0 + 0.07, zc - 0.015)),
        ]))
        roof_y = y0 + float(rng.uniform(0.13, 0.17))
        post_r = 0.6 * thin
        for sx in (1.0, -1.0):
            for dz in (0.05, -0.07):
                parts.append(csg.rod((sx * 0.16 * bw, y0 + 0.02, zc + dz), (sx * 0.18 * bw, roof_y, zc + dz), post_r, segments=8))
        parts.append(csg.box((0.5 * bw, 1.2 * thin, 0.18), (0.0, roof_y, zc - 0.01)))

    outboard = layout == "console" or bool(rng.random() < 0.3)
    if outboard:
        # motor on the transom: cowling block above, leg down below the hull
        zt = hull.z(0.0)
        yt = hull.deck(0.0)
        parts.append(csg.box((0.06, 0.07, 0.06), (0.0, yt + 0.02, zt - 0.025)))
        parts.append(csg.box((0.025, 0.12, 0.03), (0.0, yt - 0.06, zt - 0.035)))
        parts.append(csg.box((0.03, 0.02, 0.05), (0.0, yt - 0.12, zt - 0.04)))
    bow_rail = bool(rng.random() < 0.5)
    if bow_rail:
        # rail on short stanchions following the foredeck edge
        ts = np.linspace(0.62, 0.94, 4)
        rail_h = 0.035
        pts = []
        for t in ts:
            b = hull.half_beam(float(t)) - 0.012
            pts.append((b, hull.deck(float(t)), hull.z(float(t))))
        for sx in (1.0, -1.0):
            prev = None
            for x, y, z in pts:
                top = (sx * x, y + rail_h, z)
                parts.append(csg.rod((sx * x, y - 0.01, z), top, 0.55 * thin, segments=8))
                if prev is not None:
                    parts.append(csg.capsule(prev, top, 0.55 * thin, segments=8))
                prev = top
        tip = (0.0, pts[-1][1] + rail_h, pts[-1][2] + 0.01)
        parts.append(csg.capsule((pts[-1][0], pts[-1][1] + rail_h, pts[-1][2]), tip, 0.55 * thin, segments=8))
        parts.append(csg.capsule((-pts[-1][0], pts[-1][1] + rail_h, pts[-1][2]), tip, 0.55 * thin, segments=8))
    radar = layout != "console" and bool(rng.random() < 0.4)
    if radar:
        # short mast with a radar bar near the aft end of the cabin roof
        bb = parts[1].bounding_box()
        z = bb[2] + 0.05
        roof = bb[4]
        parts.append(csg.rod((0.0, roof - 0.025, z), (0.0, roof + 0.06, z - 0.02), 0.6 * thin, segments=8))
        parts.append(csg.box((0.08, 1.2 * thin, 0.02), (0.0, roof + 0.06, z - 0.02)))
    params = {"type": "motorboat", "layout": layout, "outboard": outboard, "bow_rail": bow_rail,
              "radar_mast": radar, "beam": round(hull.beam, 3), "deadrise_exp": round(hull.p, 3)}
    return parts, params


# ----------------------------------------------------------------------------
# ships
# ----------------------------------------------------------------------------


def _funnel(z: float, y0: float, height: float, r: float, rake_deg: float) -> m3.Manifold:
    """Oval funnel leaning aft: hull of an oval base and top."""
    lean = height * np.tan(np.radians(rake_deg))
    base = csg.ellipsoid((0.0, y0, z), (0.75 * r, 0.005, r), segments=16)
    top = csg.ellipsoid((0.0, y0 + height, z - lean), (0.75 * r, 0.005, r), segments=16)
    return csg.hull([base, top])


def _ship(rng):
    kind = str(rng.choice(["cargo", "liner", "warship"]))
    slender = {"cargo": (6.0, 7.0), "liner": (6.5, 8.0), "warship": (7.5, 9.0)}[kind]
    hull = Hull(beam=LENGTH / float(rng.uniform(*slender)), depth=float(rng.uniform(0.05, 0.07)),
                draft=float(rng.uniform(0.04, 0.05)), p=float(rng.uniform(3.0, 4.5)) if kind != "warship" else 2.2,
                t_max=0.45, bow_fine=2.5 if kind != "warship" else 1.6, stern_fine=4.0,
                transom=float(rng.uniform(0.5, 0.7)), bow_sheer=float(rng.uniform(0.01, 0.025)), stern_sheer=0.0,
                bow_rise=0.85, stern_rise=0.1, camber=0.02, rake=0.03, transom_depth=0.5)
    thin = 0.011 * LENGTH
    parts = [hull.solid(pointed_stern=False)]
    bw = 2 * hull.half_beam(0.45)
    deck = hull.deck(0.45)
    params = {"type": "ship", "ship": kind, "beam": round(hull.beam, 3)}

    if kind == "cargo":
        t_bridge = float(rng.uniform(0.06, 0.12))
        tiers = int(rng.integers(3, 6))
        tier_h = 0.022
        for k in range(tiers):
            w = bw * (0.8 - 0.04 * k) if k < tiers - 1 else bw * 1.05  # top tier: bridge wings
            parts.append(_deck_box(hull, t_bridge, t_bridge + 0.09 - 0.01 * k, w, tier_h * (k + 1)))
        parts.append(_funnel(hull.z(t_bridge) - 0.01, deck + tier_h * tiers - 0.01, 0.05, 0.02, 10.0))
        # container stacks from behind the bridge to the forecastle
        n_bays = int(rng.integers(4, 8))
        span = np.linspace(t_bridge + 0.12, float(rng.uniform(0.8, 0.86)), n_bays + 1)
        for a, b in zip(span[:-1], span[1:]):
            h = float(rng.uniform(0.015, 0.04))
            w = 2 * min(hull.half_beam(float(a)), hull.half_beam(float(b))) * 0.9
            parts.append(_deck_box(hull, float(a) + 0.006, float(b) - 0.006, w, h))
        cranes = bool(rng.random() < 0.4)
        if cranes:
            for t in span[1:-1:2]:
                z = hull.z(float(t))
                post_top = deck + 0.09
                parts.append(csg.rod((0.0, deck - 0.01, z), (0.0, post_top, z), 0.9 * thin, segments=10))
                parts.append(csg.rod((0.0, post_top - 0.02, z), (0.0, deck + 0.05, z + 0.1), 0.6 * thin, segments=8))
        params.update(bridge_tiers=tiers, container_bays=n_bays, cranes=cranes)
    elif kind == "liner":
        decks = int(rng.integers(2, 5))
        t0, t1 = float(rng.uniform(0.12, 0.2)), float(rng.uniform(0.72, 0.8))
        level_h = 0.022
        for k in range(decks):
            inset = 0.03 * k
            w = bw * (0.85 - 0.05 * k)
            parts.append(_deck_box(hull, t0 + inset, t1 - 1.6 * inset, w, level_h * (k + 1)))
        top_y = deck + level_h * decks
        n_funnels = int(rng.integers(1, 4))
        fz = np.linspace(t0 + 0.15, t1 - 0.2, n_funnels) if n_funnels > 1 else [0.5 * (t0 + t1)]
        f_h = float(rng.uniform(0.04, 0.07))
        f_r = float(rng.uniform(0.018, 0.028))
        for t in fz:
            parts.append(_funnel(hull.z(float(t)), top_y - 0.01, f_h, f_r, float(rng.uniform(5.0, 15.0))))
        # a mast forward of the superstructure
        zm = hull.z(t1 - 1.6 * 0.03 * (decks - 1) - 0.02)
        parts.append(csg.rod((0.0, top_y - 0.01, zm), (0.0, top_y + 0.06, zm - 0.01), 0.7 * thin, segments=8))
        params.update(decks=decks, funnels=n_funnels)
    else:  # warship
        t_sup0, t_sup1 = float(rng.uniform(0.4, 0.45)), float(rng.uniform(0.6, 0.66))
        parts.append(_deck_box(hull, t_sup0, t_sup1, 0.7 * bw, 0.03))
        parts.append(_deck_box(hull, t_sup1 - 0.08, t_sup1 - 0.01, 0.5 * bw, 0.055))
        bridge_top = hull.deck(t_sup1) + 0.055
        zm = hull.z(t_sup1 - 0.05)
        mast_top = bridge_top + float(rng.uniform(0.07, 0.11))
        parts.append(csg.rod((0.0, bridge_top - 0.01, zm), (0.0, mast_top, zm), 0.9 * thin, 0.6 * thin, segments=8))
        parts.append(csg.box((0.08, thin, thin * 1.2), (0.0, mast_top - 0.03, zm)))  # yardarm
        parts.append(_funnel(hull.z(t_sup0 + 0.06), hull.deck(t_sup0) + 0.02, 0.04, 0.018, 8.0))
        # gun turrets: fore (one or two) and aft, barrels pointing outboard along the axis
        turret_ts = [0.75] + ([0.83] if rng.random() < 0.5 else []) + ([0.22] if rng.random() < 0.7 else [])
        barrel_len = float(rng.uniform(0.05, 0.08))
        for t in turret_ts:
            z = hull.z(t)
            y = hull.deck(t)
            r = 0.35 * 2 * hull.half_beam(t)
            turret = csg.hull([csg.rod((0.0, y - 0.01, z), (0.0, y + 0.012, z), r, segments=16),
                               csg.rod((0.0, y + 0.012, z), (0.0, y + 0.02, z - 0.2 * r), 0.7 * r, segments=16)])
            direction = 1.0 if t > 0.5 else -1.0
            barrels = int(rng.integers(1, 3))
            for k in range(barrels):
                x = 0.0 if barrels == 1 else (k - 0.5) * 0.5 * r
                start = (x, y + 0.012, z)
                end = (x, y + 0.016, z + direction * (r + barrel_len))
                parts.append(csg.rod(start, end, 0.6 * thin, segments=8))
            parts.append(turret)
        params.update(turrets=len(turret_ts), barrel_length=round(barrel_len, 3))
    return parts, params


# ----------------------------------------------------------------------------
# small craft: canoe, kayak, rowboat
# ----------------------------------------------------------------------------


def _open_boat(rng, kind: str):
    thin = 0.011 * LENGTH
    if kind == "canoe":
        hull = Hull(beam=LENGTH / float(rng.uniform(5.5, 7.0)), depth=float(rng.uniform(0.035, 0.05)),
                    draft=float(rng.uniform(0.03, 0.04)), p=float(rng.uniform(1.8, 2.4)), t_max=0.5, bow_fine=2.0,
                    stern_fine=2.0, transom=0.0, bow_sheer=float(rng.uniform(0.015, 0.035)),
                    stern_sheer=float(rng.uniform(0.015, 0.035)), bow_rise=0.7, stern_rise=0.3, camber=0.0, rake=0.01)
        pointed = True
    else:  # rowboat
        hull = Hull(beam=LENGTH / float(rng.uniform(2.5, 3.0)), depth=float(rng.uniform(0.07, 0.09)),
                    draft=float(rng.uniform(0.06, 0.08)), p=float(rng.uniform(1.5, 2.2)), t_max=0.45, bow_fine=2.0,
                    stern_fine=3.0, transom=float(rng.uniform(0.45, 0.6)), bow_sheer=float(rng.uniform(0.02, 0.04)),
                    stern_sheer=0.01, bow_rise=0.55, stern_rise=0.25, camber=0.0, rake=0.03,
                    transom_depth=0.35)
        pointed = False
    wall = max(0.013 * LENGTH, 1.2 * thin)
    outer = hull.solid(pointed_stern=pointed)
    # the cutter is the same hull shrunk by the wall thickness and lifted through the gunwale
    t0 = 0.06 if pointed else 0.025
    cutter = hull.solid(pointed_stern=pointed, t0=t0, t1=0.93 if pointed else 0.9, shrink=wall, lift=0.05)
    parts = [csg.difference(outer, [cutter])]
    # thwarts / benches span the hull just below the gunwale and sink into both walls
    ts = [0.3, 0.7] if kind == "canoe" else [0.2, 0.45, 0.7]
    if kind == "canoe" and rng.random() < 0.5:
        ts = [0.25, 0.5, 0.75]
    for t in ts:
        w = 2 * hull.half_beam(t) - 0.4 * wall
        y = hull.deck(t) - (0.015 if kind == "canoe" else 0.03)
        # a rowboat bench is 5.8 cm deep, not 6: at 6 the middle bench's front face
        # (t = 0.48) lies in the plane of one of the cutter's loft rings, and the
        # ring's edges touch the face instead of crossing it
        parts.append(csg.box((w, max(thin, 0.012), 0.03 if kind == "canoe" else 0.058), (0.0, y, hull.z(t))))
    params = {"type": kind, "beam": round(hull.beam, 3), "thwarts": len(ts), "wall": round(wall, 4)}
    return parts, params


def _kayak(rng):
    thin = 0.011 * LENGTH
    hull = Hull(beam=LENGTH / float(rng.uniform(8.0, 11.0)), depth=float(rng.uniform(0.02, 0.03)),
                draft=float(rng.uniform(0.025, 0.035)), p=float(rng.uniform(1.6, 2.2)), t_max=0.5, bow_fine=1.6,
                stern_fine=1.6, transom=0.0, bow_sheer=float(rng.uniform(0.005, 0.02)), stern_sheer=0.005,
                bow_rise=0.7, stern_rise=0.3, camber=float(rng.uniform(0.3, 0.6)), rake=0.0)
    body = hull.solid(pointed_stern=True)
    tc = float(rng.uniform(0.42, 0.5))
    zc, yc = hull.z(tc), hull.deck(tc) + hull.camber * hull.half_beam(tc)
    a, b = 0.75 * hull.half_beam(tc), float(rng.uniform(0.06, 0.09))  # cockpit half width / half length
    # cockpit: an oval recess, rimmed by a raised coaming
    recess = csg.ellipsoid((0.0, yc, zc), (a, 0.8 * (yc - hull.keel(tc)), b), segments=20)
    coaming_out = csg.ellipsoid((0.0, yc - 0.004, zc), (a + 1.2 * thin, 0.012, b + 1.2 * thin), segments=20)
    parts = [csg.difference(csg.union([body, coaming_out]), [recess])]
    seat = csg.box((1.4 * a, thin, 0.05), (0.0, hull.keel(tc) + 0.35 * (yc - hull.keel(tc)), zc - 0.2 * b))
    parts.append(seat)
    params = {"type": "kayak", "beam": round(hull.beam, 3), "cockpit_len": round(2 * b, 3)}
    return parts, params


@register("watercraft")
def generate(rng: np.random.Generator) -> Shape:
    """One boat or ship; the type picks hull family and topside layout."""
    kind = str(rng.choice(["sailboat", "motorboat", "ship", "canoe", "kayak", "rowboat"],
                          p=[0.25, 0.22, 0.25, 0.1, 0.08, 0.1]))
    if kind == "sailboat":
        parts, params = _sailboat(rng)
    elif kind == "motorboat":
        parts, params = _motorboat(rng)
    elif kind == "ship":
        parts, params = _ship(rng)
    elif kind == "kayak":
        parts, params = _kayak(rng)
    else:
        parts, params = _open_boat(rng, kind)
    return Shape(csg.union(parts), params)
