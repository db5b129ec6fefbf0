"""Neural Kernel Fields (paper §3.3): a learned data-dependent kernel fitted by kernel ridge regression.

For an input cloud X with normals, the centres are X' = X+ u X- (x +/- eps n,
targets +/- eps; NKF drops the surface points themselves).  With features
phi(x) from the backbone and a learnable scale s:

    K(x, z) = K_NS([x : s phi(x)], [z : s phi(z)])            (eq. 8)
    alpha   = (G + lambda I)^-1 y                             (eq. 9)
    f(x)    = sum_j alpha_j K(x, x_j)                          (eq. 10)

Weighted variant (eq. 13): w_j = rho(phi(x_j)) > 0, alpha = (W G W + lambda I)^-1 W y
and f(x) = sum_j w_j alpha_j K(x, x_j), i.e. the ridge fit of W f(X') to W y.

A small initial feature scale (s = 0.05) makes an untrained NKF behave like
Neural Splines on the same centres; with s = 0 it is exactly that fit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import torch
from torch import nn

from nkf.backbone import Backbone, BackboneConfig, interpolate
from nkf.constraints import offset_constraints
from nkf.kernels import kernel_matvec, neural_spline_kernel
from nkf.solve import ridge_solve_differentiable


@dataclass(frozen=True)
class NKFConfig:
    """NKF settings.

    backbone: sizes of phi.
    epsilon: offset of the +/- centres along the normals (unit frame).
    regularization: ridge lambda relative to the mean Gram diagonal (float32 solve).
    feature_scale: initial value of the learnable scale s on phi.
    weighted: learn per-point weights (eq. 13) for noisy inputs.
    logit_scale: occupancy logit = -logit_scale * f / epsilon (f = +eps is 5 % inside at 3).
    eval_chunk: query points per kernel block at evaluation.
    """

    backbone: BackboneConfig = field(default_factory=BackboneConfig)
    epsilon: float = 0.005
    regularization: float = 1e-4
    feature_scale: float = 0.05
    weighted: bool = False
    logit_scale: float = 3.0
    eval_chunk: int = 4096


@dataclass(frozen=True)
class TrainOutputs:
    """What the trainer needs from any learned model for one shape.

    volume_logits: (q_v,) occupancy logits (positive inside) at the volume points;
    surface_values: (q_s,) what the L1 surface term drives to zero (f / epsilon for NKF).
    """

    volume_logits: torch.Tensor
    surface_values: torch.Tensor


@dataclass(frozen=True)
class FittedField:
    """The solved field of one input: centres' features and coefficients.

    grid: (1, d, M, M, M) feature grid; centres: (m, 3); lifted: (m, 3 + d) = [x : s phi(x)];
    coefficients: (m,) = w * alpha (w = 1 unweighted).
    """

    grid: torch.Tensor
    centres: torch.Tensor
    lifted: torch.Tensor
    coefficients: torch.Tensor


class NeuralKernelField(nn.Module):
    """phi + kernel ridge regression; ``fit`` solves for one cloud, ``evaluate`` queries the field."""

    def __init__(self, config: NKFConfig = NKFConfig()) -> None:
        super().__init__()
        self.config = config
        self.backbone = Backbone(config.backbone)
        self.log_scale = nn.Parameter(torch.tensor(float(torch.log(torch.tensor(config.feature_scale)))))
        d = config.backbone.features
        self.weight_net = (nn.Sequential(nn.Linear(d, 32), nn.ReLU(), nn.Linear(32, 1))
                           if config.weighted else None)
        if self.weight_net is not None:
            nn.init.zeros_(self.weight_net[-1].weight)
            nn.init.zeros_(self.weight_net[-1].bias)

    def lift(self, grid: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        """[x : s phi(x)] for ``points`` (n, 3) -> (n, 3 + d)."""
        return torch.cat([points, self.log_scale.exp() * interpolate(grid, points)], dim=1)

    def fit(self, points: torch.Tensor, normals: torch.Tensor) -> FittedField:
        """Solve for one oriented cloud ``points``, ``normals`` : (n, 3) float32 (differentiable)."""
        eps = self.config.epsilon
        start = time.perf_counter()
        grid = self.backbone.grid_features(points, normals)
        encoded = time.perf_counter()
        constraints = offset_constraints(points, normals, eps, include_surface=False)
        centres, targets = constraints.points, constraints.targets
        lifted = self.lift(grid, centres)
        gram = neural_spline_kernel(lifted, lifted)
        if self.weight_net is None:
            alpha = ridge_solve_differentiable(gram, targets, self.config.regularization)
            coefficients = alpha
        else:
            # softplus(0) * 2 / ln 4 = 1: the weights start at one
            w = nn.functional.softplus(self.weight_net(interpolate(grid, centres))[:, 0]) / 0.6931471805599453
            alpha = ridge_solve_differentiable(w[:, None] * gram * w[None, :], w * targets, self.config.regularization)
            coefficients = w * alpha
        # wall-clock split of the last fit (for the timing table; CUDA work is asynchronous,
        # so on a GPU these are only meaningful after a synchronise, which LearnedMethod does)
        self.last_timings = {"encoder": encoded - start, "solve": time.perf_counter() - encoded}
        return FittedField(grid, centres, lifted, coefficients)

    def evaluate(self, fitted: FittedField, queries: torch.Tensor) -> torch.Tensor:
        """f at ``queries`` (q, 3) -> (q,); differentiable, in blocks of ``eval_chunk``."""
        out = [kernel_matvec(self.lift(fitted.grid, queries[i : i + self.config.eval_chunk]), fitted.lifted,
                             fitted.coefficients) for i in range(0, len(queries), self.config.eval_chunk)]
        return torch.cat(out)

    def logits(self, f: torch.Tensor) -> torch.Tensor:
        """Occupancy logits (positive inside) from field values f (negative inside)."""
        return -self.config.logit_scale * f / self.config.epsilon

    def training_outputs(self, points: torch.Tensor, normals: torch.Tensor, volume: torch.Tensor,
                         surface: torch.Tensor) -> TrainOutputs:
        """One fit, then the field at the volume (q_v, 3) and surface (q_s, 3) supervision points."""
        fitted = self.fit(points, normals)
        f = self.evaluate(fitted, torch.cat([volume, surface]))
        return TrainOutputs(self.logits(f[: len(volume)]), f[len(volume):] / self.config.epsilon)

    def field(self, points: torch.Tensor, normals: torch.Tensor):
        """The implicit f (negative inside) of one cloud, as a function of queries (q, 3) -> (q,)."""
        fitted = self.fit(points, normals)
        return lambda queries: self.evaluate(fitted, queries)

