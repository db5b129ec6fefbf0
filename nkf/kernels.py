"""The Neural Spline kernel (paper appendix A, eq. 14-15), shared by NKF and Neural Splines.

For inputs in homogeneous coordinates x~ = (x, 1), with a = |x~|, b = |z~| and
u = <x~, z~>::

    K(x, z) = a b / pi * (sin(theta) + 2 (pi - theta) cos(theta))

Kahan's angle (eq. 15) needs only inner products, because
|b x~ - a z~|^2 = 2ab(ab - u) and |b x~ + a z~|^2 = 2ab(ab + u)::

    theta = 2 atan2(sqrt(ab - u), sqrt(ab + u))

so one matrix product gives every entry, and the rest is per-entry arithmetic.
That arithmetic, not the product, dominates the cost, so it runs in place on
cache-sized row blocks.

The arithmetic runs fused in C++ (nkf/csrc/nsk.cpp via nkf.fused: the cosine
c = <x~, z~> / (a b) of normalised rows from one matrix product, then one square
root and a polynomial per entry); without a C++ compiler the torch code below
does the same, about 5x slower.  :func:`kernel_matvec` evaluates K(x, z) @ w
without forming K when no gradient is needed (the mesh extraction hot path).

Gradients: dK/du and dK/da contain cot(theta) and 1/sin(theta), which are
infinite at theta = 0 although their combination (the gradient with respect to
x) stays bounded.  The forward pass is exact; the backward pass clamps sin(theta)
from below, which only touches pairs of (numerically) coincident points.
"""

from __future__ import annotations

import math

import torch

from nkf import fused

_BLOCK = 1024
_SIN_MIN = 1e-6


def homogeneous(x: torch.Tensor) -> torch.Tensor:
    """(n, d) -> (n, d + 1): append a constant 1 coordinate."""
    return torch.cat([x, torch.ones_like(x[:, :1])], dim=1)


def _entries(u: torch.Tensor, ab: torch.Tensor) -> torch.Tensor:
    """Kernel values from inner products ``u`` and norm products ``ab`` (same shape); in place on ``u``.

    ab - u cancels catastrophically for (nearly) coincident inputs: its rounding
    error, about eps * ab, would enter theta as sqrt(eps) and put noise of that
    relative size on the Gram diagonal (a random, possibly negative ridge).
    Differences below 4 eps * ab are therefore taken as exactly zero, which makes
    K(x, x) = 2 |x~|^2 exact.
    """
    tol = 4.0 * torch.finfo(u.dtype).eps
    gap = ab - u
    gap = gap.masked_fill_(gap <= tol * ab, 0.0).sqrt_()  # sqrt(ab - u)
    theta = (ab + u).clamp_(min=0).sqrt_()         # sqrt(ab + u)
    theta = torch.atan2(gap, theta, out=theta).mul_(2.0)
    cos_t = u.div_(ab)                             # u is consumed: cos(theta) = u / ab
    cos_t.clamp_(-1.0, 1.0)
    sin_t = torch.sin(theta)
    # K = ab/pi * (sin + 2 (pi - theta) cos)
    theta.neg_().add_(math.pi).mul_(cos_t).mul_(2.0).add_(sin_t)
    return theta.mul_(ab).mul_(1.0 / math.pi)


def _torch_forward(x: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    a = x.norm(dim=1)
    b = z.norm(dim=1)
    out = torch.empty(x.shape[0], z.shape[0], dtype=x.dtype, device=x.device)
    for i in range(0, x.shape[0], _BLOCK):
        u = x[i : i + _BLOCK] @ z.T
        ab = a[i : i + _BLOCK, None] * b[None, :]
        out[i : i + _BLOCK] = _entries(u, ab)
    return out


def _fused_forward(x: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    a, b = x.norm(dim=1), z.norm(dim=1)
    out = torch.mm(x / a[:, None], (z / b[:, None]).T)
    # coincident rows snap to k = 2 pi, so K(x, x) = 2 |x~|^2 to rounding and duplicated points give
    # identical rows, as in the torch path
    return fused.gram_(out, a, b)


def _fused_backward(x: torch.Tensor, z: torch.Tensor, grad: torch.Tensor, need_x: bool, need_z: bool):
    """Gradients of sum(grad * K(x, z)) by rows of ``x``, from fused per-entry factors.

    With x^ = x~ / a and z^ = z~ / b:  grad_x_i = 1/pi [ (sum_j g_ij b_j (k - c k')) x^_i + sum_j g_ij b_j k' z^_j ]
    and symmetrically for z (k' is taken as 2 pi on coincident pairs, which makes K(x, x)'s gradient exact).
    """
    a, b = x.norm(dim=1), z.norm(dim=1)
    xn, zn = x / a[:, None], z / b[:, None]
    grad_x = torch.empty_like(x) if need_x else None
    grad_z = torch.zeros_like(z) if need_z else None
    bz = b[:, None] * zn
    for i in range(0, x.shape[0], _BLOCK):
        rows = slice(i, i + _BLOCK)
        c = torch.mm(xn[rows], zn.T)
        g = grad[rows].contiguous().clone()
        fused.grad_(c, g)  # c <- g (k - c k'), g <- g k'
        if grad_x is not None:
            grad_x[rows] = ((c @ b)[:, None] * xn[rows] + g @ bz) * (1.0 / math.pi)
        if grad_z is not None:
            ax = a[rows, None] * xn[rows]
            grad_z += ((c.T @ a[rows])[:, None] * zn + g.T @ ax) * (1.0 / math.pi)
    return grad_x, grad_z


class _KernelMatvec(torch.autograd.Function):
    """f = K(x~, z~) @ w for homogeneous inputs, never forming K: the training path of NKF's evaluation.

    The gradient of sum(g f) has the rank-one weights g_i w_j, so with p = g a and q = w b:
        grad_x_i = g_i / pi [ (P q)_i x^_i + (Q (q z^))_i ],   P = k - c k', Q = k'
        grad_z_j = w_j / pi [ (P^T p)_j z^_j + (Q^T (p x^))_j ],  grad_w = K^T g
    computed ``_BLOCK`` rows at a time from one matrix product and one fused pass per block.
    """

    @staticmethod
    def forward(ctx, x: torch.Tensor, z: torch.Tensor, w: torch.Tensor) -> torch.Tensor:
        ctx.save_for_backward(x, z, w)
        a, b = x.norm(dim=1), z.norm(dim=1)
        return fused.matvec(x / a[:, None], z / b[:, None], b * w, x.dtype) * (a * (1.0 / math.pi))

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        x, z, w = ctx.saved_tensors
        a, b = x.norm(dim=1), z.norm(dim=1)
        xn, zn = x / a[:, None], z / b[:, None]
        q = w * b
        p = grad * a
        need_x, need_z, need_w = ctx.needs_input_grad
        grad_x = torch.empty_like(x) if need_x else None
        pz, px = torch.zeros(len(z), dtype=x.dtype), torch.zeros_like(z)
        qz = q[:, None] * zn
        for i in range(0, x.shape[0], _BLOCK):
            rows = slice(i, i + _BLOCK)
            c = torch.mm(xn[rows], zn.T)
            dk = fused.factors_(c)  # c <- k - c k'
            if need_x:
                grad_x[rows] = (grad[rows] * (1.0 / math.pi))[:, None] * ((c @ q)[:, None] * xn[rows] + dk @ qz)
            if need_z:
                pz += c.T @ p[rows]
                px += dk.T @ (p[rows, None] * xn[rows])
        grad_z = (w * (1.0 / math.pi))[:, None] * (pz[:, None] * zn + px) if need_z else None
        grad_w = None
        if need_w:  # K^T g = b / pi * sum_i (g_i a_i) k(c_ij), fused
            grad_w = fused.matvec(zn, xn, p, x.dtype) * (b * (1.0 / math.pi))
        return grad_x, grad_z, grad_w


class _NeuralSplineKernel(torch.autograd.Function):
    """K(x~, z~) for homogeneous inputs, with a clamped analytic backward."""

    @staticmethod
    def forward(ctx, x: torch.Tensor, z: torch.Tensor, same: bool) -> torch.Tensor:
        ctx.save_for_backward(x, z)
        if fused.library() is None:
            return _torch_forward(x, z)
        return _fused_forward(x, x if same else z)

    @staticmethod
    def backward(ctx, grad: torch.Tensor):
        x, z = ctx.saved_tensors
        if fused.library() is not None:
            return (*_fused_backward(x, z, grad, ctx.needs_input_grad[0], ctx.needs_input_grad[1]), None)
        a = x.norm(dim=1)
        b = z.norm(dim=1)
        tol = 4.0 * torch.finfo(x.dtype).eps
        grad_x = torch.empty_like(x) if ctx.needs_input_grad[0] else None
        grad_z = torch.zeros_like(z) if ctx.needs_input_grad[1] else None
        # pi K = ab sin + 2 (pi - theta) u, with cos = u / ab:
        #   d(pi K)/du = 2 (pi - theta) + cot
        #   d(pi K)/da = b (1 - 2 cos^2) / sin   (and symmetrically for b)
        # evaluated block by block, in place, like the forward pass
        for i in range(0, x.shape[0], _BLOCK):
            xb, ab_ = x[i : i + _BLOCK], a[i : i + _BLOCK]
            u = xb @ z.T
            ab = ab_[:, None] * b[None, :]
            gap = ab - u
            gap = gap.masked_fill_(gap <= tol * ab, 0.0).sqrt_()
            theta = torch.atan2(gap, (ab + u).clamp_(min=0).sqrt_(), out=gap).mul_(2.0)
            cos_t = u.div_(ab).clamp_(-1.0, 1.0)
            inv_sin = torch.sin(theta).clamp_(min=_SIN_MIN).reciprocal_()
            g = grad[i : i + _BLOCK]
            gu = theta.neg_().add_(math.pi).mul_(2.0).addcmul_(cos_t, inv_sin).mul_(g).mul_(1.0 / math.pi)
            gab = cos_t.square_().mul_(-2.0).add_(1.0).mul_(inv_sin).mul_(g).mul_(1.0 / math.pi)
            if grad_x is not None:
                grad_x[i : i + _BLOCK] = gu @ z + (gab @ b)[:, None] * xb / ab_[:, None]
            if grad_z is not None:
                grad_z += gu.T @ xb + (gab.T @ ab_)[:, None] * z / b[:, None]
        return grad_x, grad_z, None


def neural_spline_kernel(x: torch.Tensor, z: torch.Tensor) -> torch.Tensor:
    """Neural Spline kernel matrix between ``x`` : (n, d) and ``z`` : (m, d); returns (n, m).

    The inputs are points (d = 3) or points with features ([x : phi(x)], eq. 8);
    the homogeneous coordinate is appended here.  Differentiable in both inputs.
    """
    hx = homogeneous(x)
    return _NeuralSplineKernel.apply(hx, hx if z is x else homogeneous(z), z is x)


def kernel_matvec(x: torch.Tensor, z: torch.Tensor, w: torch.Tensor, accumulate: torch.dtype | None = None,
                  chunk: int = 65_536) -> torch.Tensor:
    """K(x, z) @ w for ``x`` : (n, d), ``z`` : (m, d), ``w`` : (m,); returns (n,) in ``accumulate``.

    With the fused kernel K is never formed: each entry is made and summed in
    registers, and the gradient (when one is needed) is built block by block.
    Entries are computed in x's dtype, the sum in ``accumulate`` (default x's dtype;
    float64 with float32 entries is supported without gradients).  Otherwise (no
    compiler) K is formed ``chunk`` rows at a time.
    """
    accumulate = accumulate or x.dtype
    needs_grad = torch.is_grad_enabled() and (x.requires_grad or z.requires_grad or w.requires_grad)
    if needs_grad and fused.library() is not None and accumulate == x.dtype and len(x):
        return _KernelMatvec.apply(homogeneous(x), homogeneous(z.to(x.dtype)), w.to(x.dtype))
    if needs_grad or fused.library() is None:
        return torch.cat([(neural_spline_kernel(x[i : i + chunk], z).to(accumulate) @ w.to(accumulate))
                          for i in range(0, len(x), chunk)])
    with torch.no_grad():
        hx, hz = homogeneous(x), homogeneous(z.to(x.dtype))
        a, b = hx.norm(dim=1), hz.norm(dim=1)
        sums = fused.matvec(hx / a[:, None], hz / b[:, None], (b * w.to(b.dtype)), accumulate)
        return sums * (a.to(accumulate) * (1.0 / math.pi))
