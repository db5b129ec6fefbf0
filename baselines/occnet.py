"""The learned baselines that decode occupancy with an MLP, trained by nkf.train.

- OccNet (Mescheder et al. 2019): a global PointNet code for the whole cloud and
  a residual MLP decoder on x to which the code is added before every block.
  The original conditions by conditional batch norm; the additive form is the
  one ConvONet's decoders use.  (A plain MLP on the concatenation [x, code]
  stayed at the occupancy prior for 1000 steps.)
- Conv-OccNet (Peng et al. 2020): the same grid backbone as NKF (per-cell
  PointNet + 3D U-Net) and an MLP decoder on (x, trilinear features).
- Conv-OccNet* : Conv-OccNet whose encoder also receives the +/- points along the
  normals, with a label channel (+1 outside, -1 inside, 0 on the surface), as
  the paper trains it to compare fairly with NKF and Neural Splines.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import torch
from torch import nn

from nkf.backbone import Backbone, BackboneConfig, interpolate
from nkf.constraints import offset_constraints
from nkf.model import TrainOutputs


def mlp(cin: int, hidden: int, layers: int, cout: int = 1) -> nn.Sequential:
    """``layers`` ReLU layers of width ``hidden`` from ``cin`` inputs, then a linear map to ``cout``."""
    mods: list[nn.Module] = [nn.Linear(cin, hidden), nn.ReLU()]
    for _ in range(layers - 1):
        mods += [nn.Linear(hidden, hidden), nn.ReLU()]
    mods.append(nn.Linear(hidden, cout))
    return nn.Sequential(*mods)


class _OccupancyModel(nn.Module):
    """Shared training/inference plumbing: subclasses implement ``encode`` and ``decode``."""

    def encode(self, points: torch.Tensor, normals: torch.Tensor):
        raise NotImplementedError

    def decode(self, code, queries: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def training_outputs(self, points, normals, volume, surface) -> TrainOutputs:
        """Occupancy logits at the volume points; no surface term (its weight is 0 for these models)."""
        code = self.encode(points, normals)
        return TrainOutputs(self.decode(code, volume), surface.new_zeros(len(surface)))

    def field(self, points: torch.Tensor, normals: torch.Tensor):
        """f = -logit (negative inside, zero on the 0.5 occupancy level) as a function of queries."""
        code = self.encode(points, normals)
        return lambda queries: -self.decode(code, queries)


@dataclass(frozen=True)
class OccNetConfig:
    """latent: size of the global code; hidden/layers: PointNet and decoder widths and depth."""

    latent: int = 128
    hidden: int = 128
    layers: int = 4


class _ResidualBlock(nn.Module):
    def __init__(self, width: int) -> None:
        super().__init__()
        self.fc1, self.fc2 = nn.Linear(width, width), nn.Linear(width, width)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.fc2(torch.relu(self.fc1(torch.relu(x))))


class OccNet(_OccupancyModel):
    def __init__(self, config: OccNetConfig = OccNetConfig()) -> None:
        super().__init__()
        self.config = config
        h = config.hidden
        self.point_mlp = nn.Sequential(nn.Linear(6, h), nn.ReLU(), nn.Linear(h, h), nn.ReLU())
        self.point_mlp2 = nn.Sequential(nn.Linear(2 * h, h), nn.ReLU(), nn.Linear(h, config.latent))
        self.fc_point = nn.Linear(3, h)
        self.fc_code = nn.ModuleList(nn.Linear(config.latent, h) for _ in range(config.layers))
        self.blocks = nn.ModuleList(_ResidualBlock(h) for _ in range(config.layers))
        self.fc_out = nn.Linear(h, 1)

    def encode(self, points, normals):
        h = self.point_mlp(torch.cat([points, normals], dim=1))
        h = self.point_mlp2(torch.cat([h, h.max(dim=0, keepdim=True).values.expand_as(h)], dim=1))
        return h.max(dim=0).values  # (latent,)

    def decode(self, code, queries):
        h = self.fc_point(queries)
        for fc_code, block in zip(self.fc_code, self.blocks):
            h = block(h + fc_code(code))
        return self.fc_out(torch.relu(h))[:, 0]


@dataclass(frozen=True)
class ConvOccNetConfig:
    """backbone: the grid encoder (as NKF's, with 32 output features); plus_minus: Conv-OccNet*;
    epsilon: offset of the +/- points; hidden/layers: decoder MLP."""

    backbone: BackboneConfig = field(default_factory=lambda: BackboneConfig(features=32))
    plus_minus: bool = False
    epsilon: float = 0.005
    hidden: int = 64
    layers: int = 3


class ConvOccNet(_OccupancyModel):
    def __init__(self, config: ConvOccNetConfig = ConvOccNetConfig()) -> None:
        super().__init__()
        if config.plus_minus and config.backbone.extra_inputs != 1:
            config = ConvOccNetConfig(**{**config.__dict__,
                                         "backbone": BackboneConfig(**{**config.backbone.__dict__, "extra_inputs": 1})})
        self.config = config
        self.backbone = Backbone(config.backbone)
        self.decoder = mlp(3 + config.backbone.features, config.hidden, config.layers)

    def encode(self, points, normals):
        if not self.config.plus_minus:
            return self.backbone.grid_features(points, normals)
        constraints = offset_constraints(points, normals, self.config.epsilon, include_surface=True)
        return self.backbone.grid_features(constraints.points, normals.repeat(3, 1), constraints.labels[:, None])

    def decode(self, grid, queries):
        return self.decoder(torch.cat([queries, interpolate(grid, queries)], dim=1))[:, 0]
