"""Procedural rifles: hunting bolt-action, assault rifle, bullpup, pump shotgun and sniper rifle.

Structural variants (recorded in ``params``):

* ``bolt_action``: one-piece wooden stock with a pistol-grip wrist and long
  fore-end, round receiver, bolt handle, optional scope on two mounts.
* ``assault``: upper/lower receiver, pistol grip, straight or curved box
  magazine, round or railed handguard, front sight post, fixed or collapsible
  (buffer tube) stock, carry handle / red-dot / scope on top, optional
  vertical foregrip.
* ``bullpup``: long one-piece body with the magazine behind the pistol grip,
  short exposed barrel, carry handle or optic.
* ``shotgun``: receiver, barrel over a tube magazine, pump fore-end, classic
  stock, bead sight.
* ``sniper``: heavy long barrel with muzzle brake, thumbhole or skeleton
  stock with a cheek rest, short magazine, large scope.

Shared options: bipod (none / folded / deployed), muzzle device, trigger guard
and trigger.  Side-view parts are silhouettes in (z, y) extruded across x; round
parts are rods.  The muzzle points to +z, the butt sits at z = 0, the bore axis
is y = 0 and the rifle is about 1 unit long.
"""

from __future__ import annotations

import manifold3d as m3
import numpy as np

from data_gen import csg
from data_gen.categories.registry import Shape, register

THIN = 0.011  # smallest thickness of any part (the rifle is ~1 long)


def _side(points_zy, width: float, x: float = 0.0) -> m3.Manifold:
    """Side silhouette (z, y) extruded symmetrically across x (optionally shifted)."""
    solid = csg.extrude_side(np.array(points_zy, dtype=float), width)
    return solid.translate((x, 0.0, 0.0)) if x else solid


def _rod_z(z0: float, z1: float, r: float, y: float = 0.0, r1: float | None = None, segments: int = 16, x: float = 0.0):
    """Rod along +z at height y."""
    return csg.rod((x, y, z0), (x, y, z1), r, r1, segments=segments)


def _ellipse(zc: float, yc: float, rz: float, ry: float, n: int = 20) -> list[tuple[float, float]]:
    th = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return [(zc + rz * np.cos(t), yc + ry * np.sin(t)) for t in th]


# ----------------------------------------------------------------------------
# shared parts
# ----------------------------------------------------------------------------


def _trigger_group(z_front: float, z_back: float, y_top: float, depth: float) -> list[m3.Manifold]:
    """Trigger guard loop hanging below ``y_top`` plus the trigger blade inside it."""
    bar = THIN
    outer = _side([(z_back, y_top + 0.006), (z_front, y_top + 0.006), (z_front, y_top - depth + 0.01),
                   (z_front - 0.015, y_top - depth), (z_back + 0.01, y_top - depth), (z_back, y_top - depth + 0.012)],
                  1.2 * THIN)
    inner = _side([(z_back + bar, y_top - 0.001), (z_front - bar, y_top - 0.001), (z_front - bar, y_top - depth + bar + 0.004),
                   (z_back + bar, y_top - depth + bar + 0.004)], 0.1)
    zt = 0.5 * (z_front + z_back) + 0.005
    trigger = _side([(zt + 0.006, y_top + 0.004), (zt - 0.006, y_top + 0.004), (zt - 0.012, y_top - 0.6 * depth),
                     (zt - 0.004, y_top - 0.6 * depth)], THIN)
    return [outer - inner, trigger]


def _scope(rng, z_rear: float, z_front: float, y_axis: float, y_base: float, big: bool) -> list[m3.Manifold]:
    """Telescopic sight: tube with eyepiece and objective bells, turret, two ring mounts down to y_base."""
    r = float(rng.uniform(0.011, 0.014))
    r_obj = r * float(rng.uniform(1.5, 1.9 if big else 1.6))
    length = z_front - z_rear
    parts = [
        _rod_z(z_rear, z_rear + 0.22 * length, 1.35 * r, y_axis, r, segments=16),  # eyepiece
        _rod_z(z_rear + 0.2 * length, z_front - 0.25 * length, r, y_axis, segments=16),
        _rod_z(z_front - 0.27 * length, z_front - 0.18 * length, r, y_axis, r_obj, segments=16),  # bell
        _rod_z(z_front - 0.19 * length, z_front, r_obj, y_axis, segments=16),
    ]
    zc = z_rear + 0.48 * length
    parts.append(csg.rod((0.0, y_axis, zc), (0.0, y_axis + 1.8 * r, zc), 0.7 * r, segments=12))  # elevation turret
    if big:
        parts.append(csg.rod((0.0, y_axis, zc), (1.8 * r, y_axis, zc), 0.7 * r, segments=12))  # windage turret
    for zm in (z_rear + 0.3 * length, z_front - 0.35 * length):
        parts.append(csg.box((1.7 * r, y_axis - y_base, 0.02), (0.0, 0.5 * (y_axis + y_base), zm)))
    return parts


def _bipod(rng, z: float, y: float) -> tuple[list[m3.Manifold], str]:
    """Bipod clamped under the fore-end at (z, y): folded forward or deployed and splayed."""
    mode = str(rng.choice(["none", "folded", "deployed"], p=[0.55, 0.15, 0.3]))
    if mode == "none":
        return [], mode
    leg_r = 0.55 * THIN
    parts = [csg.box((0.035, 0.02, 0.03), (0.0, y - 0.006, z))]
    for s in (1.0, -1.0):
        if mode == "folded":
            a, b = (s * 0.012, y - 0.012, z), (s * 0.012, y - 0.016, z + 0.17)
        else:
            a, b = (s * 0.012, y - 0.012, z), (s * 0.06, y - 0.19, z + 0.05)
        parts.append(csg.rod(a, b, leg_r, segments=10))
        parts.append(csg.sphere(b, 1.4 * leg_r, segments=10))  # foot
    return parts, mode


def _muzzle(rng, z: float, rb: float) -> tuple[list[m3.Manifold], str]:
    kind = str(rng.choice(["none", "flash_hider", "brake"]))
    if kind == "flash_hider":
        return [_rod_z(z - 0.01, z + 0.035, 1.25 * rb, segments=12)], kind
    if kind == "brake":
        return [csg.box((3.2 * rb, 2.4 * rb, 0.05), (0.0, 0.0, z + 0.015))], kind
    return [], kind


# ----------------------------------------------------------------------------
# rifle types
# ----------------------------------------------------------------------------


def _classic_stock(z_front: float, grip_drop: float, butt_h: float, belly: float) -> list[tuple[float, float]]:
    """One-piece wooden stock silhouette from the butt (z=0) to the fore-end tip ``z_front``."""
    return [
        (0.0, -0.025 - butt_h), (0.0, -0.025), (0.2, -0.006), (0.3, -0.012), (0.34, -0.006),
        (z_front - 0.01, -0.006), (z_front, -0.02), (z_front - 0.02, -0.042), (0.47, -0.048),
        (0.38, -0.05), (0.335, -0.06 - grip_drop), (0.29, -0.06 - grip_drop), (0.27, -0.055),
        (0.14, -0.07 - belly),
    ]


def _bolt_action(rng):
    rb = float(rng.uniform(0.008, 0.011))
    muzzle_z = float(rng.uniform(0.95, 1.05))
    fore_z = float(rng.uniform(0.7, 0.8))
    parts = [
        _side(_classic_stock(fore_z, float(rng.uniform(0.0, 0.035)), float(rng.uniform(0.1, 0.13)),
                             float(rng.uniform(0.0, 0.02))), float(rng.uniform(0.036, 0.044))),
        _rod_z(0.32, 0.54, 0.016, segments=16),  # receiver
        _rod_z(0.52, muzzle_z, 1.35 * rb, r1=rb, segments=16),  # tapered barrel
    ]
    # bolt handle sticking out to the right with a round knob
    knob = np.array([0.05, -0.022, 0.35])
    parts += [csg.rod((0.0, 0.0, 0.37), knob, 0.006, segments=10), csg.sphere(knob, 0.011, segments=12)]
    parts += _trigger_group(0.46, 0.37, -0.048, 0.035)
    scope = bool(rng.random() < 0.6)
    if scope:
        parts += _scope(rng, 0.27, float(rng.uniform(0.6, 0.66)), float(rng.uniform(0.045, 0.055)), 0.01, big=False)
    else:
        # open sights: rear notch on the barrel, front post near the muzzle
        parts.append(csg.box((0.012, 0.018, 0.012), (0.0, 1.2 * rb, 0.62)))
        parts.append(_side([(muzzle_z - 0.03, 0.5 * rb), (muzzle_z - 0.01, 0.5 * rb), (muzzle_z - 0.018, 2.2 * rb + 0.01)], THIN))
    bipod, mode = _bipod(rng, fore_z - 0.05, -0.04)
    parts += bipod
    return parts, {"type": "bolt_action", "scope": scope, "bipod": mode, "barrel_length": round(muzzle_z - 0.52, 3)}


def _assault(rng):
    rb = float(rng.uniform(0.007, 0.009))
    rec0, rec1 = 0.3, float(rng.uniform(0.56, 0.6))
    muzzle_z = float(rng.uniform(0.92, 1.02))
    hg_end = rec1 + float(rng.uniform(0.2, 0.28))
    parts = [
        csg.box((0.03, 0.05, rec1 - rec0), (0.0, 0.003, 0.5 * (rec0 + rec1))),  # upper receiver
        _side([(0.33, -0.018), (0.53, -0.018), (0.53, -0.055), (0.46, -0.065), (0.36, -0.06)], 0.028),  # lower
        _rod_z(rec1 - 0.01, muzzle_z, rb, segments=14),
    ]
    rail = bool(rng.random() < 0.5)
    hg_r = float(rng.uniform(0.018, 0.024))
    # 8 segments read as a faceted quad rail; 20 as a round handguard
    parts.append(_rod_z(rec1 - 0.005, hg_end, hg_r, -0.002, segments=8 if rail else 20))
    # pistol grip raked back
    gz = 0.39
    parts.append(_side([(gz - 0.02, -0.04), (gz + 0.025, -0.04), (gz + 0.005, -0.15), (gz - 0.035, -0.145)], 0.028))
    parts += _trigger_group(0.46, gz + 0.02, -0.055, 0.03)
    # magazine: straight box or AK-style curve sweeping forward
    curved = bool(rng.random() < 0.5)
    m0, m1 = 0.465, 0.52
    mag_len = float(rng.uniform(0.14, 0.2))
    if curved:
        R = float(rng.uniform(0.25, 0.4))
        zc, yc = m1 + R, -0.045
        a = np.linspace(0.0, mag_len / R, 8)
        front = [(zc - R * np.cos(t), yc - R * np.sin(t)) for t in a]
        back = [(zc - (R + m1 - m0) * np.cos(t), yc - (R + m1 - m0) * np.sin(t)) for t in a[::-1]]
        mag = [(m1, -0.03)] + front + back + [(m0, -0.03)]
    else:
        rake = float(rng.uniform(0.0, 0.03))
        mag = [(m0, -0.03), (m1, -0.03), (m1 + rake, -0.045 - mag_len), (m0 + rake, -0.045 - mag_len)]
    parts.append(_side(mag, 0.024))
    # stock: fixed A2-style or collapsible on a buffer tube
    stock = str(rng.choice(["fixed", "collapsible"]))
    if stock == "fixed":
        parts.append(_side([(rec0 + 0.01, 0.02), (rec0 + 0.01, -0.035), (0.0, -0.13), (0.0, 0.01), (0.08, 0.012)], 0.036))
    else:
        parts.append(_rod_z(0.06, rec0 + 0.01, 0.014, 0.0, segments=14))
        parts.append(_side([(0.0, -0.11), (0.0, 0.018), (0.14, 0.018), (0.14, -0.01), (0.05, -0.03), (0.03, -0.11)], 0.036))
    # front sight post on the gas block
    fs = hg_end + 0.03
    parts.append(_side([(fs - 0.02, -0.004), (fs + 0.02, -0.004), (fs + 0.006, 0.06), (fs - 0.006, 0.06)], THIN * 1.2))
    top = str(rng.choice(["carry_handle", "red_dot", "scope", "rail"]))
    top_y = 0.028
    if top == "carry_handle":
        parts.append(_side([(rec0 + 0.02, top_y - 0.004), (rec1 - 0.02, top_y - 0.004), (rec1 - 0.03, top_y + 0.05),
                            (rec0 + 0.04, top_y + 0.05), (rec0 + 0.02, top_y + 0.035)], 0.018)
                     - _side([(rec0 + 0.07, top_y + 0.006), (rec1 - 0.05, top_y + 0.006), (rec1 - 0.055, top_y + 0.036),
                              (rec0 + 0.07, top_y + 0.036)], 0.1))
    elif top == "red_dot":
        zc = rec0 + 0.12
        parts.append(csg.box((0.02, 0.02, 0.05), (0.0, top_y + 0.006, zc)))
        parts.append(_rod_z(zc - 0.03, zc + 0.03, 0.016, top_y + 0.028, segments=16))
    elif top == "scope":
        parts += _scope(rng, rec0 - 0.02, rec1 + 0.05, top_y + 0.03, top_y - 0.004, big=False)
    else:  # bare rail: a slim raised strip along the top
        parts.append(csg.box((0.02, 0.012, rec1 - rec0 + 0.1), (0.0, top_y + 0.002, 0.5 * (rec0 + rec1) + 0.05)))
    foregrip = bool(rng.random() < 0.35)
    if foregrip:
        zf = hg_end - 0.08
        parts.append(csg.rod((0.0, -hg_r + 0.006, zf), (0.0, -hg_r - 0.08, zf - 0.01), 0.013, segments=12))
    muz, muz_kind = _muzzle(rng, muzzle_z, rb)
    parts += muz
    bipod, mode = ([], "none") if foregrip else _bipod(rng, hg_end - 0.06, -hg_r)
    parts += bipod
    params = {"type": "assault", "magazine": "curved" if curved else "straight", "stock": stock, "top": top,
              "handguard": "rail" if rail else "round", "foregrip": foregrip, "muzzle": muz_kind, "bipod": mode,
              "barrel_length": round(muzzle_z - rec1, 3)}
    return parts, params


def _bullpup(rng):
    rb = float(rng.uniform(0.008, 0.01))
    body_end = float(rng.uniform(0.58, 0.66))
    muzzle_z = body_end + float(rng.uniform(0.2, 0.3))
    gz = body_end - float(rng.uniform(0.17, 0.22))  # pistol grip well forward of the magazine
    # one-piece body: butt pad at z = 0, cheek line rising to the receiver, belly over the magazine
    body = [(0.0, -0.12), (0.0, 0.012), (0.12, 0.03), (body_end - 0.04, 0.03), (body_end, 0.0), (body_end, -0.035),
            (body_end - 0.08, -0.05), (0.3, -0.05), (0.25, -0.065), (0.1, -0.068), (0.03, -0.12)]
    parts = [_side(body, 0.045), _rod_z(body_end - 0.05, muzzle_z, rb, segments=14)]
    parts.append(_side([(gz - 0.02, -0.045), (gz + 0.025, -0.045), (gz + 0.005, -0.16), (gz - 0.035, -0.155)], 0.03))
    parts += _trigger_group(gz + 0.075, gz + 0.015, -0.048, 0.032)
    mz = float(rng.uniform(0.16, 0.22))
    mag_len = float(rng.uniform(0.1, 0.15))
    parts.append(_side([(mz, -0.06), (mz + 0.055, -0.06), (mz + 0.06, -0.06 - mag_len), (mz + 0.005, -0.06 - mag_len)], 0.024))
    top = str(rng.choice(["carry_handle", "optic"]))
    if top == "carry_handle":
        # integral handle with the sight tube on top (a Steyr-like silhouette)
        parts.append(_side([(0.22, 0.026), (body_end - 0.08, 0.026), (body_end - 0.1, 0.075), (0.26, 0.075)], 0.02)
                     - _side([(0.28, 0.035), (body_end - 0.14, 0.035), (body_end - 0.15, 0.06), (0.29, 0.06)], 0.1))
    else:
        parts += _scope(rng, 0.25, 0.45, 0.06, 0.026, big=False)
    muz, muz_kind = _muzzle(rng, muzzle_z, rb)
    parts += muz
    return parts, {"type": "bullpup", "top": top, "muzzle": muz_kind, "barrel_length": round(muzzle_z - body_end, 3)}


def _shotgun(rng):
    rb = float(rng.uniform(0.01, 0.012))
    muzzle_z = float(rng.uniform(0.95, 1.05))
    tube_end = muzzle_z - float(rng.uniform(0.1, 0.2))
    rt = 0.8 * rb
    grip = str(rng.choice(["straight", "pistol"]))
    stock = _classic_stock(0.36, 0.03 if grip == "pistol" else -0.01, float(rng.uniform(0.1, 0.125)), 0.01)
    # shotguns: the wooden stock stops at the receiver; the fore-end is the pump
    stock = [(z, y) for z, y in stock if z <= 0.36] + [(0.36, -0.05)]
    parts = [
        _side(stock, 0.042),
        # receiver; its back face (z = 0.345) is behind the stock's last top crease
        # (z = 0.35) so the crease runs inside it: a face through the crease touches the stock along an edge
        csg.box((0.034, 0.06, 0.18), (0.0, -0.012, 0.435)),
        _rod_z(0.52, muzzle_z, rb, segments=16),
        _rod_z(0.52, tube_end, rt, -(rb + rt) * 0.85, segments=14),  # magazine tube below, fused
        _rod_z(tube_end - 0.01, tube_end + 0.005, rt * 1.1, -(rb + rt) * 0.85, segments=14),  # tube cap
        csg.sphere((0.0, rb + 0.002, muzzle_z - 0.012), 0.006, segments=10),  # bead sight
    ]
    pump0 = float(rng.uniform(0.58, 0.64))
    pump = _rod_z(pump0, pump0 + float(rng.uniform(0.14, 0.2)), 0.022, -(rb + rt) * 0.6, segments=16)
    # grooves around the pump
    grooves = [_rod_z(pump0 + 0.03 + k * 0.03, pump0 + 0.04 + k * 0.03, 0.03, -(rb + rt) * 0.6, segments=16)
               - _rod_z(pump0, pump0 + 0.3, 0.019, -(rb + rt) * 0.6, segments=16) for k in range(3)]
    parts.append(m3.Manifold.batch_boolean([pump, *grooves], m3.OpType.Subtract))
    parts += _trigger_group(0.47, 0.385, -0.042, 0.035)
    return parts, {"type": "shotgun", "grip": grip, "barrel_length": round(muzzle_z - 0.52, 3)}


def _sniper(rng):
    rb = float(rng.uniform(0.011, 0.014))
    muzzle_z = float(rng.uniform(1.0, 1.12))
    fore_z = float(rng.uniform(0.72, 0.8))
    style = str(rng.choice(["thumbhole", "skeleton"]))
    body = [(0.0, -0.16), (0.0, -0.02), (0.06, -0.02), (0.26, -0.015), (0.34, -0.01),
            (fore_z, -0.01), (fore_z, -0.05), (0.47, -0.055), (0.38, -0.055), (0.34, -0.08), (0.3, -0.16), (0.2, -0.16),
            (0.12, -0.12), (0.06, -0.14), (0.05, -0.16)]
    if style == "thumbhole":
        cut = _side(_ellipse(0.26, -0.065, 0.035, 0.022), 0.1)
    else:
        # skeleton: one big opening in the butt, leaving bars of at least THIN all round
        cut = _side([(0.025, -0.13), (0.025, -0.04), (0.2, -0.035), (0.24, -0.07), (0.1, -0.11)], 0.1)
    parts = [_side(body, 0.044) - cut]
    # cheek rest: raised block on the comb
    parts.append(csg.box((0.04, 0.025, 0.14), (0.0, -0.012, 0.15)))
    parts.append(_rod_z(0.33, 0.56, 0.018, segments=16))  # receiver
    parts.append(_rod_z(0.54, muzzle_z, 1.2 * rb, r1=rb, segments=16))
    parts.append(csg.box((3.0 * rb, 2.2 * rb, 0.06), (0.0, 0.0, muzzle_z + 0.02)))  # muzzle brake
    knob = np.array([0.05, -0.02, 0.37])
    parts += [csg.rod((0.0, 0.0, 0.39), knob, 0.006, segments=10), csg.sphere(knob, 0.011, segments=12)]
    parts.append(_side([(0.42, -0.03), (0.48, -0.03), (0.48, -0.1), (0.425, -0.1)], 0.028))  # short box magazine
    parts += _trigger_group(0.41, 0.35, -0.05, 0.032)
    parts += _scope(rng, 0.26, float(rng.uniform(0.66, 0.74)), float(rng.uniform(0.055, 0.065)), 0.012, big=True)
    bipod, mode = _bipod(rng, fore_z - 0.05, -0.05)
    if mode == "none" and rng.random() < 0.7:
        bipod, mode = _bipod(rng, fore_z - 0.05, -0.05)
    parts += bipod
    return parts, {"type": "sniper", "stock": style, "bipod": mode, "barrel_length": round(muzzle_z - 0.54, 3)}


@register("rifle")
def generate(rng: np.random.Generator) -> Shape:
    """One long gun; the type sets the layout, options vary within it."""
    kind = str(rng.choice(["bolt_action", "assault", "bullpup", "shotgun", "sniper"], p=[0.22, 0.32, 0.12, 0.14, 0.2]))
    build = {"bolt_action": _bolt_action, "assault": _assault, "bullpup": _bullpup, "shotgun": _shotgun,
             "sniper": _sniper}[kind]
    parts, params = build(rng)
    return Shape(csg.union(parts), params)
