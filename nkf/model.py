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

Far-field constraints (our addition, not in the paper): the +/- eps centres pin f only near
the data.  Far from it, f of the lifted kernel grows linearly (K is positively homogeneous)
along directions the features open, and nothing in the fit fixes that trend's sign: on a thin
slab (smoke telephone/test_00000) the shipped weights put f < 0 on 40 % of the box below it
(IoU 0.06) while NS, on the same centres without features, is right (0.95).  So ``far_field``
adds the 26 points of the padded box's boundary lattice as centres with target +0.05 (they lie
outside every shape of the unit frame; nkf.constraints.far_field_constraints); with the same
weights that slab's IoU is 0.97 and the other 27 smoke test shapes move by -0.02 to +0.07 (the rooms gain most).

Inference on large clouds (``field`` without gradients, more than
``InferenceSolver.dense_max_centres`` centres) solves the same ridge regression
over Nyström centres [x : s phi(x)] of x_k +/- eps n_k for a subset of the points
(nkf.nystrom: the kernel is the same function of the lifted rows); training and
smaller clouds use the dense differentiable solve.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from nkf.backbone import Backbone, BackboneConfig, interpolate
from nkf.constraints import Constraints, far_field_constraints, offset_constraints
from nkf.kernels import kernel_matvec, neural_spline_kernel
from nkf.nystrom import NystromConfig, centre_points, group_centres, nystrom_ridge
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
    far_field: lattice size of the far-field constraints on the box boundary (3: 26 points; 0: none).
    """

    backbone: BackboneConfig = field(default_factory=BackboneConfig)
    epsilon: float = 0.005
    regularization: float = 1e-4
    feature_scale: float = 0.05
    weighted: bool = False
    logit_scale: float = 3.0
    eval_chunk: int = 4096
    far_field: int = 3


@dataclass(frozen=True)
class InferenceSolver:
    """How ``field`` solves a cloud at inference.

    Kept out of NKFConfig on purpose: checkpoints store NKFConfig and the shipped weights are
    matched to experiment jobs by it, while this changes no weight.

    dense_max_centres: the dense float32 solve is used up to this many centres (2 per input point:
        10,000 centres = 5000 points, a 400 MB Gram); Nyström above.  Dense at 10,000 points (20,000
        centres) took 200 s to a 256^3 room mesh and 18 GB peak RSS (its float32 Cholesky failed and the
        float64 retry doubled the matrices).
    nystrom: the Nyström solve (centres count whole, two per selected point).  On that room with the
        shipped weights, 8000 centres gave IoU 0.772 against the dense 0.776 in 37 s and 1.8 GB;
        4000 gave 0.720 in 17 s.
    """

    dense_max_centres: int = 10_000
    nystrom: NystromConfig = NystromConfig(centres=8000)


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
    coefficients: (m,) = w * alpha (w = 1 unweighted); accumulate: dtype of the sums over centres
    at evaluation (None: the lifted rows' dtype; the Nyström fit sums in float64).
    """

    grid: torch.Tensor
    centres: torch.Tensor
    lifted: torch.Tensor
    coefficients: torch.Tensor
    accumulate: torch.dtype | None = None


class NeuralKernelField(nn.Module):
    """phi + kernel ridge regression; ``fit`` solves for one cloud, ``evaluate`` queries the field."""

    def __init__(self, config: NKFConfig = NKFConfig(), solver: InferenceSolver = InferenceSolver()) -> None:
        super().__init__()
        self.config = config
        self.solver = solver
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

    def point_weights(self, grid: torch.Tensor, points: torch.Tensor) -> torch.Tensor:
        """The weighted variant's w (n,) > 0 at ``points`` (n, 3); softplus(0) * 2 / ln 4 = 1: they start at one."""
        return nn.functional.softplus(self.weight_net(interpolate(grid, points))[:, 0]) / 0.6931471805599453

    def constraints(self, points: torch.Tensor, normals: torch.Tensor) -> tuple[Constraints, int]:
        """The centres of a cloud (n, 3): [X+, X-, far field]; and how many of them are far-field points."""
        offsets = offset_constraints(points, normals, self.config.epsilon, include_surface=False)
        far = far_field_constraints(self.config.far_field, points.dtype, points.device)
        return Constraints(*(torch.cat([a, b]) for a, b in zip((offsets.points, offsets.labels, offsets.targets),
                                                               (far.points, far.labels, far.targets)))), len(far.points)

    def centre_weights(self, grid: torch.Tensor, centres: torch.Tensor, far: int) -> torch.Tensor:
        """w (m,) at ``centres`` (m, 3) whose last ``far`` are far-field points (weight one)."""
        w = self.point_weights(grid, centres[: len(centres) - far])
        return torch.cat([w, w.new_ones(far)])

    def fit(self, points: torch.Tensor, normals: torch.Tensor) -> FittedField:
        """Solve for one oriented cloud ``points``, ``normals`` : (n, 3) float32 (differentiable)."""
        start = time.perf_counter()
        grid = self.backbone.grid_features(points, normals)
        encoded = time.perf_counter()
        constraints, far = self.constraints(points, normals)
        centres, targets = constraints.points, constraints.targets
        lifted = self.lift(grid, centres)
        gram = neural_spline_kernel(lifted, lifted)
        if self.weight_net is None:
            alpha = ridge_solve_differentiable(gram, targets, self.config.regularization)
            coefficients = alpha
        else:
            w = self.centre_weights(grid, centres, far)
            alpha = ridge_solve_differentiable(w[:, None] * gram * w[None, :], w * targets, self.config.regularization)
            coefficients = w * alpha
        # wall-clock split of the last fit (for the timing table; CUDA work is asynchronous,
        # so on a GPU these are only meaningful after a synchronise, which LearnedMethod does)
        self.last_timings = {"encoder": encoded - start, "solve": time.perf_counter() - encoded}
        return FittedField(grid, centres, lifted, coefficients)

    def fit_nystrom(self, points: torch.Tensor, normals: torch.Tensor) -> FittedField:
        """The ridge regression of ``fit`` over Nyström centres, for inference (no gradients).

        ``points``, ``normals`` : (n, 3).  The constraints are all of X+ and X- (2n) and the far
        field, lifted as in ``fit``; the centres are the lifted x_k +/- eps n_k of
        solver.nystrom.centres / 2 selected points and the far-field points; kernel entries in the model's dtype, sums in float64.  The weighted
        variant minimises ||W (K_NM beta - y)||^2 + lambda beta^T K_MM beta, which with M = N is
        eq. 13.  Sets ``last_timings`` as ``fit`` does, and ``last_solve`` (centres, CG steps).
        """
        config = self.solver.nystrom
        start = time.perf_counter()
        with torch.no_grad():
            grid = self.backbone.grid_features(points, normals)
            encoded = time.perf_counter()
            constraints, far = self.constraints(points, normals)
            lifted = self.lift(grid, constraints.points)
            selected = centre_points(points.detach().cpu().double().numpy(), config, 2)
            rows = np.concatenate([group_centres(selected, len(points), 2), 2 * len(points) + np.arange(far)])
            rows = torch.as_tensor(rows, device=points.device)
            weights = None if self.weight_net is None else self.centre_weights(grid, constraints.points, far)
            fit = nystrom_ridge(lifted.cpu(), constraints.targets.cpu(), lifted[rows].cpu(),
                                self.config.regularization, config, weights=None if weights is None else weights.cpu(),
                                entries=lifted.dtype)
        self.last_timings = {"encoder": encoded - start, "solve": time.perf_counter() - encoded}
        self.last_solve = {"solver": "nystrom", "centres": len(rows), "cg_iterations": fit.iterations,
                           "cg_residual": fit.residual}
        return FittedField(grid, constraints.points[rows], lifted[rows],
                           fit.coefficients.to(device=lifted.device), accumulate=torch.float64)

    def evaluate(self, fitted: FittedField, queries: torch.Tensor) -> torch.Tensor:
        """f at ``queries`` (q, 3) -> (q,); differentiable, in blocks of ``eval_chunk``.

        Without gradients all queries go in one call (the fused kernel splits them between
        threads; fewer, larger calls spend less on hand-offs), K formed ``eval_chunk`` rows at a
        time only on the torch fallback.
        """
        if not torch.is_grad_enabled():
            return kernel_matvec(self.lift(fitted.grid, queries), fitted.lifted, fitted.coefficients,
                                 fitted.accumulate, chunk=self.config.eval_chunk)
        out = [kernel_matvec(self.lift(fitted.grid, queries[i : i + self.config.eval_chunk]), fitted.lifted,
                             fitted.coefficients, fitted.accumulate)
               for i in range(0, len(queries), self.config.eval_chunk)]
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
        """The implicit f (negative inside) of one cloud, as a function of queries (q, 3) -> (q,).

        Without gradients and above ``solver.dense_max_centres`` centres the fit is Nyström's
        (``fit_nystrom``); otherwise the dense ``fit``.
        """
        if not torch.is_grad_enabled() and 2 * len(points) > self.solver.dense_max_centres:
            fitted = self.fit_nystrom(points, normals)
        else:
            fitted = self.fit(points, normals)
            self.last_solve = {"solver": "dense", "centres": len(fitted.centres)}
        return lambda queries: self.evaluate(fitted, queries)

