"""Synthetic rooms after the Convolutional Occupancy Networks recipe.

A thin ground plane, 4-8 procedural objects from {sofa, lamp, chair, table,
cabinet} with a scale range that shrinks as the count grows, random yaw,
non-overlapping footprints, resting on the floor, and each of the four walls
present with probability 0.5 (or forced on/off).  Occupancy is the union of all
parts; surface samples down-weight the floor and walls (see
:func:`surface_weights`).

A room is one solid: objects sink into the floor and walls stand on it, so
the union is a single outward shell.  It may also hold closed inner voids
(inward-facing shells), where an object closes a pocket against the floor, as
an upturned lamp shade does.  Objects are sealed as stand-alone ones are
(:func:`data_gen.csg.sealed_unit`), the union's own contacts are sealed in the
final frame, and the mesh is verified to load closed after a position merge.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import manifold3d as m3
import numpy as np
import trimesh

from data_gen import csg
from data_gen.categories import GENERATORS

ROOM_CATEGORIES = ("sofa", "lamp", "chair", "table", "cabinet")
# longest side of each object (room floor is 1 x 1) as a function of the object count
SCALE_RANGE = {4: (0.30, 0.42), 5: (0.27, 0.38), 6: (0.24, 0.34), 7: (0.22, 0.31), 8: (0.20, 0.28)}
FLOOR_THICKNESS = 0.01
WALL_THICKNESS = 0.01
WALL_HEIGHT = 0.3
SINK = 0.002  # objects sink this far into the floor so the union fuses them
STRUCTURE_WEIGHT = 0.1  # area weight of floor and walls in the surface samples


@dataclass(frozen=True)
class Room:
    """mesh: watertight union in the unit frame; params: layout (JSON-able);
    structure_boxes: (k, 2, 3) min/max corners of floor and wall slabs (unit frame)."""

    mesh: trimesh.Trimesh
    params: dict[str, Any] = field(default_factory=dict)
    structure_boxes: np.ndarray = field(default_factory=lambda: np.zeros((0, 2, 3)))
    objects: tuple[m3.Manifold, ...] = ()


def _footprint(solid: m3.Manifold) -> tuple[float, float, float, float]:
    x0, _, z0, x1, _, z1 = solid.bounding_box()
    return x0, z0, x1, z1


def _overlaps(a: tuple[float, ...], b: tuple[float, ...], gap: float) -> bool:
    return not (a[2] + gap <= b[0] or b[2] + gap <= a[0] or a[3] + gap <= b[1] or b[3] + gap <= a[1])


def _place_objects(rng: np.random.Generator, count: int, max_tries: int = 200):
    """Yield (solid, record) for ``count`` objects placed without footprint overlap on [-0.5, 0.5]^2."""
    placed: list[tuple[float, float, float, float]] = []
    lo, hi = SCALE_RANGE[count]
    for slot in range(count):
        category = ROOM_CATEGORIES[int(rng.integers(len(ROOM_CATEGORIES)))]
        shape = GENERATORS[category](rng)
        yaw = float(rng.uniform(0.0, 360.0))
        size = float(rng.uniform(lo, hi))
        try:
            # sealed in its own unit frame, exactly as a stand-alone object of its category
            unit = csg.sealed_unit(shape.solid, what=f"room object {category}")
        except csg.CSGError:
            continue  # one whose contacts cannot be sealed is left out, like one that does not fit
        base = csg.rotate_y(unit.scale(size), yaw)
        x0, y0, z0, x1, _, z1 = base.bounding_box()
        for _ in range(max_tries):
            # keep the object inside the floor with a margin for the walls
            cx = rng.uniform(-0.5 + WALL_THICKNESS - x0, 0.5 - WALL_THICKNESS - x1) if x1 - x0 < 1 else 0.0
            cz = rng.uniform(-0.5 + WALL_THICKNESS - z0, 0.5 - WALL_THICKNESS - z1) if z1 - z0 < 1 else 0.0
            foot = (x0 + cx, z0 + cz, x1 + cx, z1 + cz)
            if not any(_overlaps(foot, other, 0.01) for other in placed):
                break
        else:
            continue  # no room left for this one; a room keeps the objects that fit
        placed.append(foot)
        solid = base.translate((cx, -y0 - SINK, cz))
        yield solid, {"category": category, "yaw_deg": yaw, "size": size,
                      "position": [float(cx), float(cz)], "params": shape.params}


def generate_room(rng: np.random.Generator, walls: bool | None = None) -> Room:
    """Compose one room; ``walls`` None draws each wall with probability 0.5, else forces all/none."""
    count = int(rng.integers(4, 9))
    objects, records = [], []
    for solid, record in _place_objects(rng, count):
        objects.append(solid)
        records.append(record)
    # floor top at y = 0; walls stand on the floor along its edges
    boxes = [((-0.5, -FLOOR_THICKNESS, -0.5), (0.5, 0.0, 0.5))]
    wall_flags = [bool(rng.random() < 0.5) for _ in range(4)] if walls is None else [walls] * 4
    t, h = WALL_THICKNESS, WALL_HEIGHT
    wall_boxes = [((-0.5, -FLOOR_THICKNESS, -0.5), (-0.5 + t, h, 0.5)),   # -x
                  ((0.5 - t, -FLOOR_THICKNESS, -0.5), (0.5, h, 0.5)),     # +x
                  ((-0.5, -FLOOR_THICKNESS, -0.5), (0.5, h, -0.5 + t)),   # -z
                  ((-0.5, -FLOOR_THICKNESS, 0.5 - t), (0.5, h, 0.5))]     # +z
    boxes += [b for b, on in zip(wall_boxes, wall_flags) if on]
    slabs = [csg.box(np.subtract(hi, lo), np.add(hi, lo) / 2.0) for lo, hi in boxes]
    solid = csg.union(slabs + objects, single_body=False)
    # normalise the whole room into the unit frame; apply the same map to the slabs
    x0, y0, z0, x1, y1, z1 = solid.bounding_box()
    center = np.array([(x0 + x1) / 2, (y0 + y1) / 2, (z0 + z1) / 2])
    scale = 1.0 / max(x1 - x0, y1 - y0, z1 - z0)
    solid = solid.translate(tuple(-center)).scale(scale)
    objects = tuple(o.translate(tuple(-center)).scale(scale) for o in objects)
    structure = (np.asarray(boxes, dtype=np.float64) - center) * scale
    # contacts the union made are sealed like an object's, in the final frame so
    # that no later rounding can reopen them
    solid = csg.seal_contacts(solid, what="room")
    params = {"n_objects": len(records), "n_requested": count, "walls": wall_flags,
              "objects": records, "structure_weight": STRUCTURE_WEIGHT}
    # one connected solid: objects sink into the floor and walls stand on it; an
    # object that closes a void against the floor (an upturned shade) leaves a cavity
    return Room(csg.verified_mesh(solid, "room", single_body=True, cavities=True), params, structure, objects)


def surface_weights(room: Room, tol: float = 1e-4) -> np.ndarray:
    """(f,) area multipliers: STRUCTURE_WEIGHT for faces on the floor or a wall, 1 for objects."""
    centroids = room.mesh.triangles_center
    on_structure = np.zeros(len(centroids), dtype=bool)
    for lo, hi in room.structure_boxes:
        on_structure |= np.all((centroids >= lo - tol) & (centroids <= hi + tol), axis=1)
    return np.where(on_structure, STRUCTURE_WEIGHT, 1.0)
