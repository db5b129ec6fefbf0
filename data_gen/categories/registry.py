"""The registry of procedural shape generators, one per category."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import manifold3d as m3
import numpy as np


@dataclass(frozen=True)
class Shape:
    """A generated solid before normalisation.

    solid:  the watertight manifold3d solid, +y up, facing +z, any scale.
    params: the structural choices and dimensions that produced it (JSON-able),
            recorded in the shape's ``meta.json``.
    """

    solid: m3.Manifold
    params: dict[str, Any] = field(default_factory=dict)


# the 13 ShapeNet categories the paper evaluates on, by their common names
SHAPENET_CATEGORIES: tuple[str, ...] = (
    "airplane", "bench", "cabinet", "car", "chair", "display", "lamp",
    "loudspeaker", "rifle", "sofa", "table", "telephone", "watercraft",
)

# generators beyond those 13, for datasets that name them (no paper table tests on them): "armchair", the
# upholstered chairs ShapeNet's chair category holds and the chair generator's thin-part chairs leave out
EXTRA_CATEGORIES: tuple[str, ...] = ("armchair",)
ALL_CATEGORIES: tuple[str, ...] = SHAPENET_CATEGORIES + EXTRA_CATEGORIES

Generator = Callable[[np.random.Generator], Shape]

GENERATORS: dict[str, Generator] = {}


def register(category: str) -> Callable[[Generator], Generator]:
    """Decorator that adds a generator under ``category``."""

    def add(fn: Generator) -> Generator:
        if category in GENERATORS:
            raise ValueError(f"category {category!r} registered twice")
        GENERATORS[category] = fn
        return fn

    return add
