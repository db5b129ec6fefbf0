"""The unit frame every shape lives in (the ConvONet convention).

A shape is normalised so that its axis-aligned bounding box is centred at the
origin and its longest side is 1.  Queries, occupancy points and meshes live in
the padded box ``[-BOX_HALF, BOX_HALF]^3``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BOX_HALF = 0.55


@dataclass(frozen=True)
class Normalisation:
    """The similarity ``x_unit = (x - center) * scale`` into the unit frame.

    center: (3,) float64 bounding-box centre in the source units.
    scale:  1 / longest bounding-box side.
    """

    center: tuple[float, float, float]
    scale: float

    @staticmethod
    def of(points: np.ndarray) -> "Normalisation":
        """Normalisation that maps ``points`` : (n, 3) into the unit frame."""
        lo, hi = points.min(axis=0), points.max(axis=0)
        extent = float(np.max(hi - lo))
        if not np.isfinite(extent) or extent <= 0:
            raise ValueError("points have no extent")
        center = (lo + hi) / 2.0
        return Normalisation(tuple(float(c) for c in center), 1.0 / extent)

    def apply(self, points: np.ndarray) -> np.ndarray:
        """Source units -> unit frame; ``points`` : (n, 3)."""
        return (points - np.asarray(self.center)) * self.scale

    def invert(self, points: np.ndarray) -> np.ndarray:
        """Unit frame -> source units; ``points`` : (n, 3)."""
        return points / self.scale + np.asarray(self.center)
