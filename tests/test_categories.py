import json

import numpy as np
import pytest

from data_gen import csg
from data_gen.categories import GENERATORS
from data_gen.categories.registry import ALL_CATEGORIES, SHAPENET_CATEGORIES

SEEDS = range(12)


def test_all_thirteen_categories_registered():
    assert sorted(GENERATORS) == sorted(ALL_CATEGORIES)
    assert len(SHAPENET_CATEGORIES) == 13 and "armchair" in ALL_CATEGORIES and "armchair" not in SHAPENET_CATEGORIES


@pytest.mark.parametrize("category", ALL_CATEGORIES)
def test_shapes_are_watertight_manifold_and_in_frame(category):
    volumes = []
    for seed in SEEDS:
        shape = GENERATORS[category](np.random.default_rng([seed, 99]))
        solid = csg.normalise(shape.solid)
        mesh = csg.to_trimesh(solid)
        assert mesh.is_watertight and mesh.is_winding_consistent, (category, seed)
        assert len(solid.decompose()) == 1, (category, seed)
        lo, hi = mesh.bounds
        assert np.isclose((hi - lo).max(), 1.0) and np.allclose((hi + lo) / 2, 0.0, atol=1e-6)
        assert mesh.volume > 1e-3, (category, seed)  # non-degenerate
        json.dumps(shape.params)  # params must be JSON-able for meta.json
        volumes.append(mesh.volume)
    # structural variety: shapes of one category are not all the same solid
    assert np.std(volumes) > 1e-4


@pytest.mark.parametrize("category", ALL_CATEGORIES)
def test_generator_is_pure_function_of_rng(category):
    a = csg.to_trimesh(GENERATORS[category](np.random.default_rng(5)).solid)
    b = csg.to_trimesh(GENERATORS[category](np.random.default_rng(5)).solid)
    np.testing.assert_array_equal(a.vertices, b.vertices)
    np.testing.assert_array_equal(a.faces, b.faces)


@pytest.mark.parametrize("category", ALL_CATEGORIES)
def test_structural_variety_in_params(category):
    # at least one structural (non-numeric) choice takes more than one value over 30 shapes
    seen: dict[str, set] = {}
    for seed in range(30):
        for key, value in GENERATORS[category](np.random.default_rng([seed, 7])).params.items():
            if isinstance(value, (str, bool, int)) and not isinstance(value, float):
                seen.setdefault(key, set()).add(value)
    assert any(len(v) > 1 for v in seen.values()), f"{category}: params show no structural variety: {seen}"
