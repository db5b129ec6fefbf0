"""LIG: Local Implicit Grids (Jiang et al., CVPR 2020), the test-time-optimisation baseline of Table 3.

The box is covered by overlapping cubic *parts* of side ``patch``.  Their centres lie on a
grid of spacing h = patch / 2, so each point of the box lies in the 8 parts whose centres
are the corners of its grid cell.  One decoder, shared by all parts, maps a part's latent
code and a point's coordinates in that part (scaled to [-1, 1]) to an occupancy logit; the
field at x is the trilinear blend of its 8 parts' decoded values:

    logit(x) = sum over corners c of x's cell:  w_c(x) * decoder(z_c, (x - c) / h)

with w_c the trilinear (tent) weights, which sum to 1.

- Training (``training_outputs``, by nkf.train like the other learned models): a part
  autoencoder.  A PointNet over each part's input points and normals (local coordinates),
  max-pooled per part, gives its code; the blended decoder is supervised with the volume
  occupancy of the training shapes.  The encoder is used in training only.
- Reconstruction (``field``): the codes of the parts that hold input points start at 0 (the
  prior's mean) and Adam fits them, decoder frozen, to the +/-epsilon points along the
  normals (BCE, +epsilon outside) and to the points themselves (|logit| -> 0), plus the latent
  prior ``prior * mean(z^2)``.
- Parts without input points carry one of two learned codes, *outside* or *inside*, in
  training and at test time alike.  Which one: the empty parts, after a one-part dilation of
  the occupied ones, that connect to the grid's border are outside and the enclosed ones
  inside (a flood fill); the empty parts of that dilated ring take the side of the nearest
  input point's normal.  (LIG fixes the far field's sign by a post-process as well; this is
  our version of it.)

Validation during training (``validation_field``) uses the encoder's codes, which is cheap;
the test-time optimisation is what reconstruction measures.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np
import torch
from scipy import ndimage
from scipy.spatial import cKDTree
from torch import nn

from baselines.occnet import mlp
from data_gen.frame import BOX_HALF
from nkf.constraints import offset_constraints
from nkf.learned import LearnedMethodConfig
from nkf.model import TrainOutputs

CORNERS = torch.tensor(list(itertools.product((0, 1), repeat=3)))  # (8, 3) offsets of a cell's corners


@dataclass(frozen=True)
class LIGConfig:
    """patch: side of a part in the unit frame (NKF's Fig. 2 compares 0.1 and 0.3); latent: code size;
    hidden, layers: decoder (and part encoder) width and depth.
    Reconstruction: fit_steps and fit_lr of Adam on the codes; epsilon: offset of the +/- points;
    prior: weight of the latent prior mean(z^2); surface_weight: weight of |logit| at the input points."""

    patch: float = 0.2
    latent: int = 32
    hidden: int = 64
    layers: int = 3
    fit_steps: int = 200
    fit_lr: float = 0.01
    epsilon: float = 0.005
    prior: float = 0.01
    surface_weight: float = 0.1

    def __post_init__(self) -> None:
        if not 0.02 <= self.patch <= 2 * BOX_HALF:
            raise ValueError(f"patch {self.patch} must lie in [0.02, {2 * BOX_HALF}] (the unit frame's box)")
        if self.latent < 1 or self.hidden < 1 or self.layers < 1 or self.fit_steps < 0:
            raise ValueError("latent, hidden and layers must be positive and fit_steps >= 0")


@dataclass(frozen=True)
class LIGMethodConfig(LearnedMethodConfig):
    """LIG as a method: the checkpoint and device, and what reconstruction may change in the trained
    model's config.  patch: part size (0: the trained one; the decoder reads coordinates scaled to the
    part, so one model runs at any size, as in NKF's Fig. 2); fit_steps, fit_lr, prior: the optimisation's
    steps, step size and latent-prior weight (0: the model's)."""

    patch: float = 0.0
    fit_steps: int = 0
    fit_lr: float = 0.0
    prior: float = 0.0


@dataclass(frozen=True)
class PartGrid:
    """The part centres: ``size`` per axis, spacing ``spacing``, the first at -BOX_HALF."""

    spacing: float
    size: int

    @classmethod
    def of(cls, patch: float) -> PartGrid:
        spacing = patch / 2
        return cls(spacing, math.ceil(2 * BOX_HALF / spacing - 1e-9) + 1)

    @property
    def count(self) -> int:
        return self.size ** 3

    def centres(self) -> torch.Tensor:
        """(count, 3) centres, flat index ``(i * size + j) * size + k``."""
        ticks = -BOX_HALF + self.spacing * torch.arange(self.size, dtype=torch.float32)
        return torch.cartesian_prod(ticks, ticks, ticks)

    def corners(self, points: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The 8 parts holding each of ``points`` (n, 3): flat indices (n, 8), local coordinates
        (n, 8, 3) in [-1, 1] and trilinear weights (n, 8).  Points outside the box are clamped to it."""
        u = ((points + BOX_HALF) / self.spacing).clamp(0, self.size - 1)
        cell = u.floor().clamp(max=self.size - 2)
        t = u - cell  # (n, 3) in [0, 1]
        offsets = CORNERS.to(points.device)
        ijk = cell.long()[:, None, :] + offsets  # (n, 8, 3)
        index = (ijk[..., 0] * self.size + ijk[..., 1]) * self.size + ijk[..., 2]
        local = t[:, None, :] - offsets.to(t.dtype)  # (x - centre) / spacing
        weight = torch.where(offsets.bool(), t[:, None, :], 1 - t[:, None, :]).prod(dim=-1)
        return index, local, weight


def empty_sides(grid: PartGrid, occupied: np.ndarray, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """For each part (count,), True where an empty part counts as inside (see the module's docstring)."""
    shape = (grid.size,) * 3
    taken = ndimage.binary_dilation(occupied.reshape(shape), iterations=1)
    labels, _ = ndimage.label(~taken)
    border = np.unique(np.concatenate([labels[0].ravel(), labels[-1].ravel(), labels[:, 0].ravel(),
                                       labels[:, -1].ravel(), labels[:, :, 0].ravel(), labels[:, :, -1].ravel()]))
    inside = (~taken) & ~np.isin(labels, border)
    ring = (taken & ~occupied.reshape(shape)).ravel()
    inside = inside.ravel()
    if ring.any() and len(points):
        centres = grid.centres().numpy()[ring]
        _, nearest = cKDTree(points).query(centres)
        inside[ring] = np.einsum("ij,ij->i", centres - points[nearest], normals[nearest]) < 0
    return inside


class LIG(nn.Module):
    def __init__(self, config: LIGConfig = LIGConfig()) -> None:
        super().__init__()
        self.config = config
        self.grid = PartGrid.of(config.patch)
        h = config.hidden
        self.decoder = mlp(config.latent + 3, h, config.layers, 1)
        self.point_net = mlp(6, h, 2, h)  # per (point, part): local coordinates and normal
        self.code_net = mlp(h, h, 1, config.latent)  # the max-pooled part feature to its code
        self.empty = nn.Parameter(torch.zeros(2, config.latent))  # codes of empty parts: [outside, inside]
        self.last_timings: dict[str, float] = {}
        self.last_objective: list[float] = []  # fit_codes' objective of the last reconstruction, step by step

    # ---- the blended decoder --------------------------------------------------------------------------

    def decode(self, codes: torch.Tensor, queries: torch.Tensor, chunk: int = 65536) -> torch.Tensor:
        """Occupancy logits (n,) at ``queries`` (n, 3) from part ``codes`` (count, latent).

        The decoder's first layer is split: its code half runs once per part, not once per (query, part)."""
        first, rest = self.decoder[0], self.decoder[1:]
        latent = self.config.latent
        per_part = codes @ first.weight[:, :latent].T  # (count, hidden)
        out = []
        for start in range(0, len(queries), chunk):
            index, local, weight = self.grid.corners(queries[start:start + chunk])
            hidden = per_part[index] + local @ first.weight[:, latent:].T + first.bias  # (m, 8, hidden)
            out.append((weight * rest(hidden)[..., 0]).sum(dim=1))
        return torch.cat(out) if out else queries.new_zeros(0)

    # ---- which parts the input fills, and the codes of the empty ones -----------------------------------

    def occupied_parts(self, points: torch.Tensor) -> torch.Tensor:
        """(count,) bool: the parts that hold at least one of ``points``."""
        index, _, _ = self.grid.corners(points)
        occupied = torch.zeros(self.grid.count, dtype=torch.bool, device=points.device)
        occupied[index.reshape(-1)] = True
        return occupied

    def with_empty_codes(self, codes: torch.Tensor, occupied: torch.Tensor, points: torch.Tensor,
                         normals: torch.Tensor) -> torch.Tensor:
        """``codes`` where a part is occupied, else the learned outside or inside code."""
        inside = empty_sides(self.grid, occupied.cpu().numpy(), points.detach().cpu().numpy().astype(np.float64),
                             normals.detach().cpu().numpy().astype(np.float64))
        empty = self.empty[torch.as_tensor(inside, device=codes.device).long()]
        return torch.where(occupied[:, None], codes, empty)

    # ---- training: the part autoencoder ---------------------------------------------------------------

    def encode(self, points: torch.Tensor, normals: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Codes (count, latent) of the occupied parts (0 elsewhere) and the occupied mask (count,)."""
        index, local, _ = self.grid.corners(points)
        features = self.point_net(torch.cat([local, normals[:, None, :].expand_as(local)], dim=-1))  # (n, 8, h)
        flat = index.reshape(-1)
        pooled = features.new_full((self.grid.count, features.shape[-1]), -torch.inf)
        pooled = pooled.scatter_reduce(0, flat[:, None].expand(-1, features.shape[-1]),
                                       features.reshape(len(flat), -1), reduce="amax", include_self=True)
        occupied = torch.isfinite(pooled[:, 0])
        codes = self.code_net(torch.where(occupied[:, None], pooled, torch.zeros_like(pooled)))
        return torch.where(occupied[:, None], codes, torch.zeros_like(codes)), occupied

    def encoded_codes(self, points: torch.Tensor, normals: torch.Tensor) -> torch.Tensor:
        """Every part's code (count, latent): the encoder's where the cloud fills it, else an empty code."""
        codes, occupied = self.encode(points, normals)
        return self.with_empty_codes(codes, occupied, points, normals)

    def training_outputs(self, points, normals, volume, surface) -> TrainOutputs:
        """Occupancy logits at the volume points through the encoder's codes; no surface term."""
        return TrainOutputs(self.decode(self.encoded_codes(points, normals), volume), surface.new_zeros(len(surface)))

    def validation_field(self, points: torch.Tensor, normals: torch.Tensor):
        """The autoencoder's field (encoder codes, no optimisation): f = -logit."""
        codes = self.encoded_codes(points, normals)
        return lambda queries: -self.decode(codes, queries)

    # ---- reconstruction: test-time optimisation of the codes ------------------------------------------

    def fit_codes(self, points: torch.Tensor, normals: torch.Tensor) -> tuple[torch.Tensor, list[float]]:
        """The codes (count, latent) fitted to the cloud (n, 3), and the objective before each step and
        after the last.  Only the occupied parts' codes move; the weights stay as they are."""
        c = self.config
        occupied = self.occupied_parts(points)
        rows = occupied.nonzero()[:, 0]
        constraints = offset_constraints(points, normals, c.epsilon, include_surface=False)
        target = (constraints.labels < 0).to(points.dtype)  # occupancy: 1 at the -epsilon (inside) points
        queries = torch.cat([constraints.points, points])  # one decode: the +/- points, then the cloud itself
        split = len(constraints.points)
        with torch.no_grad():  # empty parts keep their outside / inside code; occupied ones start at 0
            base = self.with_empty_codes(points.new_zeros((self.grid.count, c.latent)), occupied, points, normals)
        free = points.new_zeros((len(rows), c.latent)).requires_grad_(True)
        optimiser = torch.optim.Adam([free], lr=c.fit_lr)
        history: list[float] = []
        with torch.enable_grad():
            for step in range(c.fit_steps + 1):
                codes = base.index_put((rows,), free)
                logits = self.decode(codes, queries)
                loss = (nn.functional.binary_cross_entropy_with_logits(logits[:split], target)
                        + c.surface_weight * logits[split:].abs().mean()
                        + c.prior * free.pow(2).mean())
                history.append(float(loss.detach()))
                if step == c.fit_steps:
                    break
                (free.grad,) = torch.autograd.grad(loss, [free])  # the network's weights get no gradient
                optimiser.step()
        return codes.detach(), history

    def field(self, points: torch.Tensor, normals: torch.Tensor):
        """f = -logit of the codes fitted to the cloud (negative inside)."""
        start = time.perf_counter()
        codes, history = self.fit_codes(points, normals)
        self.last_timings = {"optimisation": time.perf_counter() - start}
        self.last_objective = history
        return lambda queries: -self.decode(codes, queries)
