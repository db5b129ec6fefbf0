"""Procedural upholstered armchairs (club chairs): one seat of the sofa generator at a chair's width and depth.

ShapeNet's chair category holds many such deep, solid-bodied chairs; the chair generator's are thin parts
throughout (no inside deeper than about 0.07 of the unit box), so a chairs-only model trained on them alone
never sees the inside of a solid (benchmarks/interior_study.py).
"""

from __future__ import annotations

import numpy as np

from data_gen.categories.registry import Shape, register
from data_gen.categories.sofa import upholstered


@register("armchair")
def generate(rng: np.random.Generator) -> Shape:
    """One armchair: a one-seat sofa (cushions, back, arms and base drawn as the sofa's)."""
    return upholstered(rng, armchair=True)
