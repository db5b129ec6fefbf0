"""Procedural generators for the 13 ShapeNet-named categories (and :data:`EXTRA_CATEGORIES`).

Importing this package registers every generator in :data:`GENERATORS`.
"""

from data_gen.categories import (  # noqa: F401  (imported for their @register side effect)
    airplane,
    armchair,
    bench,
    cabinet,
    car,
    chair,
    display,
    lamp,
    loudspeaker,
    rifle,
    sofa,
    table,
    telephone,
    watercraft,
)
from data_gen.categories.registry import (ALL_CATEGORIES, EXTRA_CATEGORIES, GENERATORS, SHAPENET_CATEGORIES,
                                          Generator, Shape, register)

if sorted(GENERATORS) != sorted(ALL_CATEGORIES):
    raise RuntimeError(f"generators registered: {sorted(GENERATORS)}; expected the 13 categories and {EXTRA_CATEGORIES}")
CATEGORIES: tuple[str, ...] = SHAPENET_CATEGORIES

__all__ = ["CATEGORIES", "EXTRA_CATEGORIES", "GENERATORS", "Generator", "Shape", "register"]
