"""Procedural airplanes: airliners, business jets, turboprops, light planes and fighters.

Structural variants (all recorded in ``params``):

* role ``airliner``: swept low wing, 2 or 4 engine pods on pylons under the wing,
  conventional or T-tail, optional winglets.
* role ``bizjet``: slim fuselage, swept low wing, 2 engines mounted on the rear
  fuselage, T-tail.
* role ``turboprop``: straight high or low wing, 2 or 4 wing nacelles with
  propellers, conventional, T- or twin (H) tail.
* role ``light``: single nose propeller, straight high or low wing, wing struts
  under a high wing, optional fixed landing gear, conventional or T-tail.
* role ``fighter``: pointed wide fuselage, bubble canopy, side intakes, delta
  (tailless) or swept wing with a horizontal tail, single or twin canted fins,
  optional wingtip missiles.

The fuselage is a loft of superellipse sections (rounded nose, upswept tail);
wings and tail surfaces are convex hulls of two airfoil-like sections.  Nose
points to +z, +y is up, the fuselage is 1 unit long.
"""

from __future__ import annotations

import manifold3d as m3
import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register

FUSELAGE_LENGTH = 1.0
RING_POINTS = 20  # points per fuselage / nacelle cross-section


# ----------------------------------------------------------------------------
# generic geometry helpers
# ----------------------------------------------------------------------------


def _ring(z: float, cx: float, cy: float, rx: float, ry: float, p: float = 2.0, n: int = RING_POINTS) -> np.ndarray:
    """Superellipse section (exponent ``p``; 2 = ellipse) at height ``z``, counter-clockwise."""
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    c, s = np.cos(th), np.sin(th)
    x = cx + rx * np.sign(c) * np.abs(c) ** (2.0 / p)
    y = cy + ry * np.sign(s) * np.abs(s) ** (2.0 / p)
    return np.stack([x, y, np.full(n, z)], 1)


def _airfoil(le: np.ndarray, chord: float, thick: float, axis: np.ndarray) -> np.ndarray:
    """Points of a blunt airfoil section: chord runs from ``le`` toward -z, thickness along ``axis``."""
    s = np.array([0.0, 0.03, 0.1, 0.25, 0.45, 0.7, 1.0])
    half = 0.5 * thick * np.maximum(0.15, np.sqrt(s) * (1.0 - s) / 0.385)
    along = le[None] + np.outer(-s * chord, [0.0, 0.0, 1.0])
    return np.concatenate([along + np.outer(half, axis), along - np.outer(half, axis)])


def _surface(root_le, root_chord, root_t, tip_le, tip_chord, tip_t, axis=(0.0, 1.0, 0.0)) -> m3.Manifold:
    """Tapered lifting surface (wing, stabiliser, fin) as the hull of root and tip sections."""
    ax = np.asarray(axis, float)
    pts = np.concatenate([
        _airfoil(np.asarray(root_le, float), root_chord, root_t, ax),
        _airfoil(np.asarray(tip_le, float), tip_chord, tip_t, ax),
    ])
    return csg.hull_points(pts)


def _mirror_x(solid: m3.Manifold) -> m3.Manifold:
    return solid.mirror((1.0, 0.0, 0.0))


def _pair(solid: m3.Manifold) -> list[m3.Manifold]:
    """A part and its left/right mirror image."""
    return [solid, _mirror_x(solid)]


def _tube(cx: float, cy: float, zs, rs, front_tip=None) -> m3.Manifold:
    """Round body of revolution along z (nacelle, missile): radii ``rs`` at stations ``zs`` (increasing)."""
    rings = [_ring(z, cx, cy, r, r, n=16) for z, r in zip(zs, rs)]
    return csg.loft(rings, end_tip=front_tip)


# ----------------------------------------------------------------------------
# fuselage
# ----------------------------------------------------------------------------


class Fuselage:
    """Loft of superellipse sections; ``section(z)`` gives (centre y, half width, half height)."""

    def __init__(self, radius, width_ratio, nose_frac, nose_exp, nose_drop, tail_frac, tail_end, upsweep, squareness):
        self.r, self.w = radius, width_ratio
        self.nose_frac, self.nose_exp, self.nose_drop = nose_frac, nose_exp, nose_drop
        self.tail_frac, self.tail_end, self.upsweep = tail_frac, tail_end, upsweep
        self.p = squareness
        self.z_tail, self.z_nose = -FUSELAGE_LENGTH / 2, FUSELAGE_LENGTH / 2

    def section(self, z: float) -> tuple[float, float, float]:
        t = (z - self.z_tail) / FUSELAGE_LENGTH  # 0 at the tail, 1 at the nose
        rf, cy = 1.0, 0.0
        if t > 1.0 - self.nose_frac:
            u = min(1.0, (t - (1.0 - self.nose_frac)) / self.nose_frac)
            rf = (1.0 - u ** self.nose_exp) ** (1.0 / self.nose_exp)
            cy = -self.nose_drop * self.r * u
        elif t < self.tail_frac:
            u = (self.tail_frac - t) / self.tail_frac
            rf = 1.0 - (1.0 - self.tail_end) * u ** 1.4
            cy = self.upsweep * (1.0 - rf) * self.r  # upsweep 1 keeps the crown line straight
        return cy, self.r * self.w * rf, self.r * rf

    def top(self, z: float) -> float:
        cy, _, ry = self.section(z)
        return cy + ry

    def solid(self) -> m3.Manifold:
        nose_start = 1.0 - self.nose_frac
        ts = np.concatenate([
            np.linspace(0.0, self.tail_frac, 7),
            np.linspace(self.tail_frac, nose_start, 4)[1:-1],
            nose_start + self.nose_frac * np.array([0.0, 0.2, 0.4, 0.6, 0.75, 0.87, 0.95]),
        ])
        rings = []
        for t in ts:
            z = self.z_tail + t * FUSELAGE_LENGTH
            cy, rx, ry = self.section(z)
            rings.append(_ring(z, 0.0, cy, rx, ry, self.p))
        cy_nose = -self.nose_drop * self.r
        cy_tail = self.section(self.z_tail)[0]
        tail_tip = (0.0, cy_tail, self.z_tail - 0.3 * self.tail_end * self.r)
        return csg.loft(rings, start_tip=tail_tip, end_tip=(0.0, cy_nose, self.z_nose))


# ----------------------------------------------------------------------------
# wing
# ----------------------------------------------------------------------------


class Wing:
    """Planform of one half wing; ``station(f)`` gives the leading edge point, chord and thickness at span fraction f."""

    def __init__(self, root_le, half_span, root_chord, tip_chord, sweep_deg, dihedral_deg, t_root, t_tip):
        self.root_le = np.asarray(root_le, float)
        self.half_span, self.c_root, self.c_tip = half_span, root_chord, tip_chord
        self.sweep, self.dihedral = np.radians(sweep_deg), np.radians(dihedral_deg)
        self.t_root, self.t_tip = t_root, t_tip

    def station(self, f: float):
        x = f * self.half_span
        le = self.root_le + np.array([x, x * np.tan(self.dihedral), -x * np.tan(self.sweep)])
        chord = self.c_root + (self.c_tip - self.c_root) * f
        thick = self.t_root + (self.t_tip - self.t_root) * f
        return le, chord, thick

    def solids(self) -> list[m3.Manifold]:
        tip_le, _, _ = self.station(1.0)
        half = _surface(self.root_le, self.c_root, self.t_root, tip_le, self.c_tip, self.t_tip)
        return _pair(half)


def _winglet(wing: Wing, height: float, thin: float) -> list[m3.Manifold]:
    """Upturned, slightly canted winglets at both wing tips."""
    le, chord, thick = wing.station(1.0)
    root = le + np.array([-0.3 * thick, 0.0, 0.0])
    tip = root + np.array([0.25 * height, height, -0.6 * chord])
    w = _surface(root, chord, max(thick, thin), tip, 0.45 * chord, thin, axis=(1.0, 0.0, 0.0))
    return _pair(w)


# ----------------------------------------------------------------------------
# engines, propellers, gear
# ----------------------------------------------------------------------------


def _nacelle(x: float, y: float, z_front: float, length: float, r: float) -> m3.Manifold:
    """Turbofan pod: intake lip, fat body, tapering exhaust with a short cone."""
    zs = z_front - length * np.array([1.0, 0.85, 0.5, 0.15, 0.0])
    rs = r * np.array([0.55, 0.8, 1.0, 0.98, 0.88])
    return _tube(x, y, zs, rs)


def _propeller(hub: np.ndarray, radius: float, blades: int, blade_w: float, blade_t: float,
               spinner_r: float, phase_deg: float) -> list[m3.Manifold]:
    """Spinner plus flat, pitched blades in the plane facing +z."""
    parts = [csg.ellipsoid(hub, (spinner_r, spinner_r, 1.6 * spinner_r), segments=12)]
    for k in range(blades):
        blade = csg.box((blade_w, radius, blade_t), (0.0, radius / 2.0, 0.0)).rotate((0.0, 25.0, 0.0))
        blade = blade.rotate((0.0, 0.0, phase_deg + 360.0 * k / blades))
        parts.append(blade.translate(tuple(hub)))
    return parts


def _gear_leg(top: np.ndarray, wheel_c: np.ndarray, wheel_r: float, wheel_w: float, strut_r: float) -> list[m3.Manifold]:
    """Fixed landing gear: strut from the airframe to a wheel (a short cylinder along x)."""
    wheel = csg.rod(wheel_c - np.array([wheel_w / 2, 0, 0]), wheel_c + np.array([wheel_w / 2, 0, 0]),
                    wheel_r, segments=16)
    return [csg.rod(top, wheel_c, strut_r, segments=10), wheel]


# ----------------------------------------------------------------------------
# tail
# ----------------------------------------------------------------------------


def _tail(rng, fus: Fuselage, tail: str, fin_h: float, fin_sweep: float, stab_span: float,
          stab_chord: float, thin: float, fin_cant: float = 0.0) -> list[m3.Manifold]:
    """Vertical fin(s) and horizontal stabiliser for the chosen tail layout."""
    parts = []
    fin_chord = float(rng.uniform(0.13, 0.2)) * FUSELAGE_LENGTH
    fin_root_le_z = fus.z_tail + fin_chord + 0.02
    fin_tip_chord = fin_chord * float(rng.uniform(0.45, 0.7))
    fin_t = max(0.1 * fin_chord, thin * 1.3)
    stab_t = max(0.1 * stab_chord, thin * 1.3)
    stab_sweep = np.radians(fin_sweep * 0.8)

    def fin_at(x, y_root, height, cant=0.0):
        root = np.array([x, y_root, fin_root_le_z])
        sweep_back = height * np.tan(np.radians(fin_sweep))
        tip = root + np.array([height * np.sin(np.radians(cant)), height, -sweep_back])
        return _surface(root, fin_chord, fin_t, tip, fin_tip_chord, max(0.6 * fin_t, thin), axis=(1.0, 0.0, 0.0)), tip

    def stab_at(le_root):
        tip = le_root + np.array([stab_span / 2, 0.03 * stab_span, -stab_span / 2 * np.tan(stab_sweep)])
        half = _surface(le_root, stab_chord, stab_t, tip, 0.5 * stab_chord, max(0.6 * stab_t, thin))
        return _pair(half), tip

    z_te = fin_root_le_z - fin_chord
    y_root = fus.section(z_te)[0] + 0.4 * fus.section(z_te)[2]
    if tail in ("conventional", "t-tail"):
        fin, fin_tip = fin_at(0.0, y_root, fin_h)
        parts.append(fin)
        if tail == "conventional":
            z_le = fus.z_tail + stab_chord + 0.01
            stab, _ = stab_at(np.array([0.0, fus.section(z_le - stab_chord / 2)[0], z_le]))
        else:
            # stabiliser root straddles the fin tip so the two fuse
            stab, _ = stab_at(fin_tip + np.array([0.0, -0.1 * stab_t, 0.02 * fin_tip_chord]))
        parts += stab
    elif tail == "twin":
        # H-tail: fins on the stabiliser tips, reaching a little below it
        z_le = fus.z_tail + stab_chord + 0.01
        stab, stab_tip = stab_at(np.array([0.0, fus.section(z_le - stab_chord / 2)[0], z_le]))
        parts += stab
        root = stab_tip + np.array([-0.3 * fin_t, -0.3 * fin_h, 0.2 * stab_chord])
        tip = root + np.array([0.0, fin_h, -fin_h * np.tan(np.radians(fin_sweep))])
        fin = _surface(root, 0.9 * stab_chord, fin_t, tip, 0.6 * stab_chord, max(0.6 * fin_t, thin), axis=(1.0, 0.0, 0.0))
        parts += _pair(fin)
    elif tail in ("twin-canted", "tailless-canted"):
        # fighter: two fins leaning outward from the rear fuselage shoulders
        _, rx, ry = fus.section(z_te)
        fin, _ = fin_at(0.55 * rx, fus.section(z_te)[0] + 0.5 * ry, fin_h, cant=fin_cant)
        parts += _pair(fin)
    elif tail == "tailless":
        fin, _ = fin_at(0.0, y_root, fin_h)
        parts.append(fin)
    if tail == "twin-canted":
        z_le = fus.z_tail + stab_chord + 0.005
        stab, _ = stab_at(np.array([0.0, fus.section(z_le)[0], z_le]))
        parts += stab
    return parts


# ----------------------------------------------------------------------------
# roles
# ----------------------------------------------------------------------------


def _transport(rng, role: str) -> tuple[list[m3.Manifold], dict]:
    """Airliner, business jet, turboprop or light plane (the tube-and-wing family)."""
    L = FUSELAGE_LENGTH
    if role == "airliner":
        fineness = float(rng.uniform(9.0, 13.0))
        sweep = float(rng.uniform(22.0, 38.0))
        span_ratio = float(rng.uniform(0.85, 1.15))
        wing_pos = "low"
        taper = float(rng.uniform(0.2, 0.35))
    elif role == "bizjet":
        fineness = float(rng.uniform(8.0, 10.5))
        sweep = float(rng.uniform(18.0, 35.0))
        span_ratio = float(rng.uniform(0.85, 1.05))
        wing_pos = "low"
        taper = float(rng.uniform(0.3, 0.45))
    elif role == "turboprop":
        fineness = float(rng.uniform(8.0, 11.0))
        sweep = float(rng.uniform(0.0, 6.0))
        span_ratio = float(rng.uniform(1.05, 1.3))
        wing_pos = str(rng.choice(["high", "low"], p=[0.7, 0.3]))
        taper = float(rng.uniform(0.45, 0.75))
    else:  # light
        fineness = float(rng.uniform(6.0, 8.0))
        sweep = float(rng.uniform(0.0, 4.0))
        span_ratio = float(rng.uniform(1.2, 1.45))
        wing_pos = str(rng.choice(["high", "low"]))
        taper = float(rng.uniform(0.6, 1.0))
    lmax = max(L, span_ratio * L)
    thin = 0.011 * lmax  # smallest thickness of any part, so a coarse grid still sees it

    R = L / fineness / 2.0
    light = role == "light"
    fus = Fuselage(
        radius=R,
        width_ratio=float(rng.uniform(0.92, 1.0)) if not light else float(rng.uniform(0.8, 0.95)),
        nose_frac=float(rng.uniform(0.08, 0.13)) if not light else float(rng.uniform(0.1, 0.16)),
        nose_exp=2.0 if not light else 2.6,
        nose_drop=float(rng.uniform(0.1, 0.3)) if not light else 0.0,
        tail_frac=float(rng.uniform(0.25, 0.35)) if not light else float(rng.uniform(0.45, 0.55)),
        tail_end=float(rng.uniform(0.12, 0.22)),
        upsweep=float(rng.uniform(0.7, 1.0)),
        squareness=2.0 if not light else 2.4,
    )
    parts = [fus.solid()]

    # wing planform
    half_span = span_ratio * L / 2
    aspect = {"airliner": (8.5, 10.5), "bizjet": (7.0, 9.0), "turboprop": (10.0, 12.0), "light": (6.5, 8.0)}[role]
    mean_chord = 2 * half_span / float(rng.uniform(*aspect))
    c_root = 2 * mean_chord / (1 + taper)
    c_tip = max(c_root * taper, 2.2 * thin)
    t_root = max(0.13 * c_root, 2 * thin)
    t_tip = max(0.1 * c_tip, thin)
    wing_z = {"airliner": 0.1, "bizjet": 0.0, "turboprop": 0.12, "light": 0.2}[role] + float(rng.uniform(-0.03, 0.03))
    wing_y = {"low": -0.6 * R, "high": 0.95 * R - t_root / 2}[wing_pos]
    dihedral = float(rng.uniform(4.0, 7.0)) if wing_pos == "low" else float(rng.uniform(-1.0, 2.0))
    wing = Wing((0.0, wing_y, wing_z + c_root / 2), half_span, c_root, c_tip, sweep, dihedral, t_root, t_tip)
    parts += wing.solids()

    params = {
        "role": role,
        "fuselage_fineness": round(fineness, 3),
        "span_ratio": round(span_ratio, 3),
        "wing_sweep_deg": round(sweep, 2),
        "wing_position": wing_pos,
        "wing_taper": round(taper, 3),
    }

    # engines
    engines, mount = 0, "none"
    if role == "airliner":
        engines = int(rng.choice([2, 4], p=[0.7, 0.3]))
        mount = "under-wing"
        nac_r = float(rng.uniform(0.028, 0.04)) * L * (0.8 if engines == 4 else 1.0)
        nac_len = nac_r * float(rng.uniform(4.0, 5.5))
        fracs = [float(rng.uniform(0.3, 0.38))] if engines == 2 else [float(rng.uniform(0.27, 0.33)), float(rng.uniform(0.55, 0.65))]
        for f in fracs:
            le, chord, thick = wing.station(f)
            ny = le[1] - 0.5 * thick - 1.15 * nac_r
            z_front = le[2] + 0.55 * nac_len
            nac = _nacelle(le[0], ny, z_front, nac_len, nac_r)
            pylon_w = max(0.3 * nac_r, thin)
            pylon = csg.hull([
                # 0.58 (not 0.6) of the pod long: ending at 0.85 of its length, the pylon's
                # rear face would lie in the plane of a nacelle ring and touch its edges
                csg.box((pylon_w, 0.4 * nac_r, 0.58 * nac_len), (le[0], ny + 0.75 * nac_r, z_front - 0.55 * nac_len)),
                csg.box((pylon_w, 0.4 * thick, 0.5 * chord), (le[0], le[1], le[2] - 0.3 * chord)),
            ])
            parts += _pair(nac) + _pair(pylon)
    elif role == "bizjet":
        engines, mount = 2, "rear-fuselage"
        nac_r = float(rng.uniform(0.03, 0.04)) * L
        nac_len = nac_r * float(rng.uniform(4.0, 5.0))
        z_front = fus.z_tail + 0.36 * L + float(rng.uniform(0.0, 0.05))
        zc = z_front - 0.5 * nac_len
        cy, rx, ry = fus.section(zc)
        nx = rx + 1.25 * nac_r
        ny = cy + 0.35 * ry
        nac = _nacelle(nx, ny, z_front, nac_len, nac_r)
        pylon = csg.box((nx, max(0.35 * nac_r, thin), 0.5 * nac_len), (nx / 2, ny, zc - 0.05 * nac_len))
        parts += _pair(nac) + _pair(pylon)
    elif role == "turboprop":
        engines = int(rng.choice([2, 4], p=[0.75, 0.25]))
        mount = "wing-propeller"
        nac_r = float(rng.uniform(0.022, 0.03)) * L
        prop_r = float(rng.uniform(0.07, 0.09)) * L
        blades = int(rng.integers(3, 7 if engines == 2 else 5))  # keeps 4-engine builds cheap
        phase = float(rng.uniform(0, 360))
        xs = [R + 1.25 * prop_r]
        if engines == 4:
            xs.append(xs[0] + 2.3 * prop_r)
        for x in xs:
            f = min(x / half_span, 0.8)
            le, chord, thick = wing.station(f)
            nac_len = 1.6 * chord
            z_front = le[2] + 0.45 * nac_len
            nac = _tube(le[0], le[1] - 0.25 * thick, z_front - nac_len * np.array([1.0, 0.6, 0.2, 0.0]),
                        nac_r * np.array([0.35, 0.95, 1.0, 0.8]))
            hub = np.array([le[0], le[1] - 0.25 * thick, z_front + 0.6 * nac_r])
            prop = _propeller(hub, prop_r, blades, max(0.018 * lmax, 0.2 * nac_r), thin, 0.65 * nac_r, phase)
            for p in [nac] + prop:
                parts += _pair(p)
        params["blades"] = blades
    else:  # light: single nose propeller
        engines, mount = 1, "nose-propeller"
        prop_r = float(rng.uniform(0.09, 0.12)) * L
        blades = int(rng.choice([2, 3], p=[0.7, 0.3]))
        hub = np.array([0.0, -0.05 * R, fus.z_nose + 0.01 * L])
        parts += _propeller(hub, prop_r, blades, 0.02 * lmax, thin, 0.45 * R, float(rng.uniform(0, 360)))
        params["blades"] = blades
    params["engines"] = engines
    params["engine_mount"] = mount

    # extras
    winglets = role in ("airliner", "bizjet") and bool(rng.random() < 0.5)
    if winglets:
        parts += _winglet(wing, float(rng.uniform(0.04, 0.07)) * L, thin)
    params["winglets"] = winglets

    struts = light and wing_pos == "high"
    if struts:
        # single strut each side from the lower fuselage to mid-span
        le, chord, thick = wing.station(0.55)
        top = le + np.array([0.0, -0.3 * thick, -0.4 * chord])
        bottom = np.array([0.8 * fus.r * fus.w, -0.55 * R, le[2] - 0.4 * chord])
        parts += _pair(csg.rod(bottom, top, 0.65 * thin, segments=10))
    params["wing_struts"] = struts

    gear = light and bool(rng.random() < 0.7)
    if gear:
        wheel_r = float(rng.uniform(0.035, 0.045)) * L
        wheel_w = max(0.4 * wheel_r, thin * 1.5)
        z_main = wing_z
        main_c = np.array([R * 1.6, -R - 1.3 * wheel_r, z_main])
        leg = _gear_leg(np.array([0.5 * R, -0.6 * R, z_main]), main_c, wheel_r, wheel_w, 0.6 * thin)
        for p in leg:
            parts += _pair(p)
        nose_c = np.array([0.0, -R - 1.3 * wheel_r, fus.z_nose - 0.12 * L])
        parts += _gear_leg(np.array([0.0, -0.5 * R, nose_c[2] + 0.02]), nose_c, 0.85 * wheel_r, wheel_w, 0.6 * thin)
    params["fixed_gear"] = gear

    # tail layout
    if role == "bizjet":
        tail = "t-tail"
    elif role == "airliner":
        tail = str(rng.choice(["conventional", "t-tail"], p=[0.8, 0.2]))
    elif role == "turboprop":
        tail = str(rng.choice(["conventional", "t-tail", "twin"], p=[0.4, 0.4, 0.2]))
    else:
        tail = str(rng.choice(["conventional", "t-tail"], p=[0.8, 0.2]))
    fin_h = float(rng.uniform(0.12, 0.17)) * L * (1.2 if light else 1.0)
    stab_span = float(rng.uniform(0.3, 0.4)) * span_ratio * L
    stab_chord = float(rng.uniform(0.09, 0.12)) * L * (1.3 if light else 1.0)
    fin_sweep = sweep + float(rng.uniform(8.0, 20.0)) if sweep > 10 else float(rng.uniform(10.0, 35.0))
    parts += _tail(rng, fus, tail, fin_h, fin_sweep, stab_span, stab_chord, thin)
    params["tail"] = tail

    # light low-wing planes get a bubble cockpit on top
    if light and wing_pos == "low":
        zc = wing_z + 0.05 * L
        parts.append(csg.ellipsoid((0.0, fus.top(zc) - 0.2 * R, zc), (0.75 * R, 0.6 * R, 0.14 * L), segments=16))
    return parts, params


def _fighter(rng) -> tuple[list[m3.Manifold], dict]:
    """Jet fighter: wide pointed fuselage, canopy, intakes, delta or swept wing."""
    L = FUSELAGE_LENGTH
    delta = bool(rng.random() < 0.5)
    R = float(rng.uniform(0.045, 0.06)) * L
    fus = Fuselage(
        radius=R,
        width_ratio=float(rng.uniform(1.05, 1.3)),
        nose_frac=float(rng.uniform(0.25, 0.33)),
        nose_exp=1.4,
        nose_drop=0.0,
        tail_frac=float(rng.uniform(0.15, 0.25)),
        tail_end=float(rng.uniform(0.55, 0.75)),
        upsweep=0.0,
        squareness=float(rng.uniform(2.0, 2.8)),
    )
    parts = [fus.solid()]

    if delta:
        sweep = float(rng.uniform(48.0, 62.0))
        half_span = float(rng.uniform(0.25, 0.33)) * L
        c_tip = float(rng.uniform(0.03, 0.06)) * L
        c_root = c_tip + half_span * np.tan(np.radians(sweep)) * float(rng.uniform(0.9, 1.05))
    else:
        sweep = float(rng.uniform(35.0, 48.0))
        half_span = float(rng.uniform(0.25, 0.32)) * L
        c_tip = float(rng.uniform(0.05, 0.08)) * L
        c_root = c_tip + half_span * np.tan(np.radians(sweep)) * float(rng.uniform(0.65, 0.85))
    lmax = max(L, 2 * half_span)
    thin = 0.011 * lmax
    t_root = max(0.05 * c_root, 1.8 * thin)
    stab_span = float(rng.uniform(0.3, 0.4)) * L
    stab_chord = float(rng.uniform(0.1, 0.14)) * L
    # the wing trailing edge stops in front of the nozzle, or in front of the tailplane
    root_le_z = fus.z_tail + c_root + (0.05 * L if delta else stab_chord + 0.04 * L)
    wing = Wing((0.0, -0.15 * R, root_le_z), half_span, c_root, c_tip, sweep,
                float(rng.uniform(-4.0, 0.0)), t_root, thin)
    parts += wing.solids()

    # bubble canopy on the forward fuselage
    zc = fus.z_nose - fus.nose_frac * L * float(rng.uniform(0.85, 1.05))
    cy, rx, ry = fus.section(zc)
    parts.append(csg.ellipsoid((0.0, cy + 0.75 * ry, zc), (0.5 * rx, 0.6 * R, float(rng.uniform(0.1, 0.14)) * L), segments=16))

    # side intakes: boxy ducts under the wing root, raked at the front
    in_len = float(rng.uniform(0.25, 0.35)) * L
    in_front = min(root_le_z + 0.06 * L, zc - 0.04 * L)
    iw, ih = 0.55 * R, 0.9 * R
    ix = fus.r * fus.w + 0.25 * iw
    duct = csg.hull([
        csg.box((iw, ih, 0.02 * L), (ix, -0.2 * R, in_front - 0.01 * L)),
        csg.box((0.8 * iw, 0.8 * ih, 0.02 * L), (ix - 0.3 * iw, -0.2 * R, in_front - in_len)),
        csg.box((0.3 * iw, 0.5 * ih, 0.02 * L), (ix - 0.6 * iw, -0.2 * R, in_front - in_len - 0.08 * L)),
    ])
    parts += _pair(duct)

    twin = bool(rng.random() < 0.55)
    tail = ("tailless-canted" if twin else "tailless") if delta else ("twin-canted" if twin else "conventional")
    fin_h = float(rng.uniform(0.1, 0.15)) * L
    parts += _tail(rng, fus, tail, fin_h, float(rng.uniform(40.0, 55.0)), stab_span, stab_chord, thin,
                   fin_cant=float(rng.uniform(10.0, 25.0)))

    missiles = bool(rng.random() < 0.5)
    if missiles:
        le, chord, _ = wing.station(1.0)
        m_r = max(0.008 * L, 0.6 * thin)
        m_len = float(rng.uniform(0.14, 0.2)) * L
        front = le[2] + 0.5 * m_len - 0.5 * chord
        parts += _pair(_tube(le[0] + 0.4 * m_r, le[1], [front - m_len, front - 0.15 * m_len, front],
                             [m_r, m_r, 0.5 * m_r], front_tip=(le[0] + 0.4 * m_r, le[1], front + 0.05 * m_len)))
    params = {
        "role": "fighter",
        "fuselage_fineness": round(L / (2 * R), 3),
        "span_ratio": round(2 * half_span / L, 3),
        "wing_sweep_deg": round(sweep, 2),
        "wing_planform": "delta" if delta else "swept",
        "wing_position": "mid",
        "engines": 0,
        "engine_mount": "internal",
        "tail": tail,
        "tip_missiles": missiles,
    }
    return parts, params


@register("airplane")
def generate(rng: np.random.Generator) -> Shape:
    """One airplane; the role picks the overall layout, the rest is drawn within it."""
    role = str(rng.choice(["airliner", "bizjet", "turboprop", "light", "fighter"], p=[0.3, 0.15, 0.2, 0.15, 0.2]))
    if role == "fighter":
        parts, params = _fighter(rng)
    else:
        parts, params = _transport(rng, role)
    return Shape(csg.union(parts), params)
