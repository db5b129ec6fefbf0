"""The feature backbone phi (paper §3.3): points -> M^3 grid -> PointNet per cell -> 3D U-Net -> trilinear features.

Grid layout: (batch, channels, Mx, My, Mz) over the box [-0.55, 0.55]^3 with
cell centres at -0.55 + (i + 1/2) * 1.1 / M.  Empty cells carry zero features.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from data_gen.frame import BOX_HALF
from nkf import fused


@dataclass(frozen=True)
class BackboneConfig:
    """Sizes of phi.

    grid: cells per axis M.
    point_channels: width of the per-cell PointNet (and of the U-Net input).
    unet_channels: channels per U-Net level (one entry per level).
    features: output feature dimension d.
    groups: GroupNorm groups.
    extra_inputs: per-point input channels beyond (offset, normal), e.g. 1 for the +/- label of Conv-OccNet*.
    """

    grid: int = 32
    point_channels: int = 32
    unet_channels: tuple[int, ...] = (16, 32, 64)
    features: int = 16
    groups: int = 4
    extra_inputs: int = 0


def cell_index(points: torch.Tensor, grid: int) -> torch.Tensor:
    """(n,) flat cell index of ``points`` : (n, 3) in the M^3 grid (points outside are clamped)."""
    ijk = ((points + BOX_HALF) / (2 * BOX_HALF) * grid).floor().long().clamp_(0, grid - 1)
    return (ijk[:, 0] * grid + ijk[:, 1]) * grid + ijk[:, 2]


def cell_centres(index: torch.Tensor, grid: int) -> torch.Tensor:
    """(n, 3) centres of flat cell indices ``index`` : (n,)."""
    i = index // (grid * grid)
    j = (index // grid) % grid
    k = index % grid
    ijk = torch.stack([i, j, k], dim=1).to(torch.float32)
    return -BOX_HALF + (ijk + 0.5) * (2 * BOX_HALF / grid)


class CellPointNet(nn.Module):
    """Per-point MLP on (offset from cell centre, normal), max-pooled per cell, twice (local context)."""

    def __init__(self, channels: int, extra_inputs: int = 0) -> None:
        super().__init__()
        self.first = nn.Sequential(nn.Linear(6 + extra_inputs, channels), nn.ReLU(), nn.Linear(channels, channels))
        self.second = nn.Sequential(nn.ReLU(), nn.Linear(2 * channels, channels), nn.ReLU(),
                                    nn.Linear(channels, channels))

    @staticmethod
    def _pool(values: torch.Tensor, index: torch.Tensor, cells: int) -> torch.Tensor:
        out = values.new_full((cells, values.shape[1]), float("-inf"))
        out = out.scatter_reduce(0, index[:, None].expand_as(values), values, reduce="amax", include_self=True)
        return torch.where(torch.isfinite(out), out, torch.zeros_like(out))

    def forward(self, points: torch.Tensor, normals: torch.Tensor, grid: int,
                extra: torch.Tensor | None = None) -> torch.Tensor:
        """points, normals: (n, 3), extra: (n, k) or None -> (C, M, M, M) grid of cell features."""
        index = cell_index(points, grid)
        local = (points - cell_centres(index, grid)) * (grid / (2 * BOX_HALF))  # about [-0.5, 0.5]
        inputs = [local, normals] if extra is None else [local, normals, extra]
        h = self.first(torch.cat(inputs, dim=1))
        pooled = self._pool(h, index, grid**3)
        h = self.second(torch.cat([h, pooled[index]], dim=1))
        pooled = self._pool(h, index, grid**3)
        return pooled.T.reshape(-1, grid, grid, grid)


class Conv3d(nn.Conv3d):
    """``nn.Conv3d`` (same parameters, same checkpoints) that runs oneDNN on channels-last CPU input.

    For one 32^3 grid with 16-32 channels, PyTorch picks its im2col ``slow_conv3d`` (it takes
    oneDNN only for batches or wide inputs: N C D H > 20480), and it makes the same choice again
    for the backward pass.  Here the forward calls oneDNN directly; when gradients are needed and
    PyTorch would pick ``slow_conv3d``, the grid is instead cut into two depth slabs with a halo
    of ``padding`` planes and convolved as a batch of two, for which PyTorch takes oneDNN both ways
    (the same sums, in another order).  One 16-channel 32^3 layer's forward + backward: 195 ms
    with ``slow_conv3d``, 20 ms as slabs.  Other devices, layouts and settings take the stock path.
    """

    def _conv_forward(self, input: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None) -> torch.Tensor:
        if (input.device.type != "cpu" or input.dtype != torch.float32 or self.padding_mode != "zeros"
                or not torch.backends.mkldnn.is_available() or not isinstance(self.padding, tuple)
                or not input.is_contiguous(memory_format=torch.channels_last_3d)):
            return super()._conv_forward(input, weight, bias)
        weight = weight.contiguous(memory_format=torch.channels_last_3d)
        needs_grad = torch.is_grad_enabled() and any(
            t is not None and t.requires_grad for t in (input, weight, bias))
        if needs_grad and self._slabs_apply(input, weight, bias):
            return self._as_two_slabs(input, weight, bias)
        return torch.ops.aten.mkldnn_convolution(input, weight, bias, list(self.padding), list(self.stride),
                                                 list(self.dilation), self.groups)

    def _slabs_apply(self, input: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None) -> bool:
        """Whether PyTorch would run this input's backward on slow_conv3d and the slab form fits."""
        depth, pad = input.shape[2], self.padding[0]
        if (input.shape[0] != 1 or depth % 2 or self.stride != (1, 1, 1) or self.dilation != (1, 1, 1)
                or self.kernel_size[0] != 2 * pad + 1):
            return False
        select = getattr(torch._C, "_select_conv_backend", None)
        if select is None:
            return True
        backend = select(input, weight, bias, list(self.stride), list(self.padding), list(self.dilation), False,
                         [0, 0, 0], self.groups)
        return str(backend).endswith("Slow3d")

    def _as_two_slabs(self, input: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor | None) -> torch.Tensor:
        """The convolution of (1, C, D, H, W) as a batch of its two depth halves, each with its halo."""
        pad, half = self.padding[0], input.shape[2] // 2
        padded = F.pad(input, (0, 0, 0, 0, pad, pad))
        slabs = torch.cat([padded[:, :, : half + 2 * pad], padded[:, :, half:]], dim=0)
        out = F.conv3d(slabs, weight, bias, 1, (0, self.padding[1], self.padding[2]), 1, self.groups)
        return torch.cat([out[:1], out[1:]], dim=2)


def _block(cin: int, cout: int, groups: int) -> nn.Sequential:
    return nn.Sequential(Conv3d(cin, cout, 3, padding=1), nn.GroupNorm(min(groups, cout), cout), nn.ReLU(),
                         Conv3d(cout, cout, 3, padding=1), nn.GroupNorm(min(groups, cout), cout), nn.ReLU())


class UNet3D(nn.Module):
    """A small 3D U-Net from (1, cin, M, M, M) to (1, cout, M, M, M).

    The output layer keeps PyTorch's default initialisation: a zero start would be
    a saddle point, because the kernel's gradient with respect to the features
    vanishes at phi = 0.  NKF starts close to Neural Splines through a small
    feature scale instead (see nkf.model).
    """

    cpu_layout = torch.channels_last_3d  # the fast convolution layout on CPU (see Conv3d)

    def __init__(self, cin: int, channels: tuple[int, ...], cout: int, groups: int) -> None:
        super().__init__()
        self.down = nn.ModuleList()
        prev = cin
        for c in channels:
            self.down.append(_block(prev, c, groups))
            prev = c
        self.up = nn.ModuleList(_block(channels[i] + channels[i + 1], channels[i], groups)
                                for i in range(len(channels) - 1))
        self.out = Conv3d(channels[0], cout, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if x.device.type == "cpu":
            x = x.contiguous(memory_format=self.cpu_layout)
        skips = []
        for i, block in enumerate(self.down):
            x = block(x if i == 0 else F.max_pool3d(x, 2))
            skips.append(x)
        for i in reversed(range(len(self.up))):
            x = F.interpolate(x, scale_factor=2, mode="trilinear", align_corners=False)
            x = self.up[i](torch.cat([x, skips[i]], dim=1))
        # on CPU the grid stays channels-last: trilinear lookups then read a point's d features together
        return self.out(x) if x.device.type == "cpu" else self.out(x).contiguous()


class Backbone(nn.Module):
    """phi(. | X): build the feature grid once per input cloud, then query it anywhere."""

    def __init__(self, config: BackboneConfig = BackboneConfig()) -> None:
        super().__init__()
        if config.grid % 2 ** (len(config.unet_channels) - 1):
            raise ValueError(f"grid {config.grid} must be divisible by 2^(levels - 1)")
        self.config = config
        self.pointnet = CellPointNet(config.point_channels, config.extra_inputs)
        self.unet = UNet3D(config.point_channels, config.unet_channels, config.features, config.groups)

    def grid_features(self, points: torch.Tensor, normals: torch.Tensor,
                      extra: torch.Tensor | None = None) -> torch.Tensor:
        """(n, 3) input points and normals (and (n, k) extra channels) -> (1, d, M, M, M) feature grid."""
        cells = self.pointnet(points, normals, self.config.grid, extra)
        return self.unet(cells[None])


def interpolate(grid: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
    """Trilinear features of ``grid`` (1, d, M, M, M) at ``points`` (n, 3) -> (n, d).

    Without gradients, a float32 CPU grid goes through the C++ loop of nkf/fused.py (the same
    interpolation, about 10x faster than grid_sample's 3D path); otherwise grid_sample.
    """
    needs_grad = torch.is_grad_enabled() and (grid.requires_grad or points.requires_grad)
    cube = grid.shape[2] == grid.shape[3] == grid.shape[4] >= 2
    if (not needs_grad and cube and grid.dtype == torch.float32 and grid.device.type == "cpu"
            and points.device.type == "cpu" and fused.library() is not None):
        return fused.trilinear(grid, points, BOX_HALF)
    # grid_sample indexes (W, H, D) = (z, y, x) and maps [-1, 1] to the outer cell edges
    coords = (points / BOX_HALF).flip(-1).reshape(1, -1, 1, 1, 3).to(grid.dtype)
    sampled = F.grid_sample(grid, coords, mode="bilinear", padding_mode="border", align_corners=False)
    return sampled.reshape(grid.shape[1], -1).T
