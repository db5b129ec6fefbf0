"""TEMPORARY development init (replaced by the strict one once all categories exist)."""
import importlib
from data_gen.categories.registry import GENERATORS, SHAPENET_CATEGORIES, Shape, register
for _name in SHAPENET_CATEGORIES:
    try:
        importlib.import_module(f"data_gen.categories.{_name}")
    except Exception:
        pass
CATEGORIES = tuple(sorted(GENERATORS))
