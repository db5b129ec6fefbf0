"""Neural Spline kernel throughput against the machine, in one run.

    python -m benchmarks.bench_kernel [--queries 65536] [--centres 2000] [--dim 19] [--repeats 5]

Prints G kernel entries per second (queries x centres / seconds, best of
``--repeats``) for:

- fused   ``kernel_matvec(q, c, alpha)``: the extraction hot path, K never formed;
- torch   the same product through the plain torch kernel (today's fallback);
- gemm    a bare float32 matrix product q @ c^T of the same shape (d + 1 columns), into a
          preallocated output (a fresh 0.5 GB result would time page faults, not arithmetic);
- sin     one ``torch.sin`` pass over as many entries (in place, 2^20-entry blocks);
- fwd+bwd the training path: K(q, c) @ alpha formed in blocks, then the gradient
          with respect to q, c and alpha, fused and torch.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import torch

from benchmarks.provenance import provenance
from nkf import fused
from nkf.kernels import kernel_matvec, neural_spline_kernel


def best_seconds(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up (library load, thread pool, allocator)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def torch_only(fn: Callable[[], object]) -> Callable[[], object]:
    """``fn`` run with the fused library switched off."""
    def run():
        saved = fused.library
        fused.library = lambda: None
        try:
            return fn()
        finally:
            fused.library = saved
    return run


def formed_matvec_backward(q: torch.Tensor, c: torch.Tensor, alpha: torch.Tensor, chunk: int = 4096) -> None:
    q, c, alpha = (t.detach().requires_grad_(True) for t in (q, c, alpha))
    f = torch.cat([neural_spline_kernel(q[i : i + chunk], c) @ alpha for i in range(0, len(q), chunk)])
    f.sum().backward()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--queries", type=int, default=65_536)
    parser.add_argument("--centres", type=int, default=2000)
    parser.add_argument("--dim", type=int, default=19, help="input dimension before the homogeneous 1 (NKF: 3 + 16)")
    parser.add_argument("--train-queries", type=int, default=5000, help="queries of the fwd+bwd (training) figure")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    info = provenance()
    print(f"device: {info['device']}; torch {torch.__version__}, {torch.get_num_threads()} threads; "
          f"fused kernel: {'yes' if fused.library() is not None else 'NO (torch fallback)'}")
    g = torch.Generator().manual_seed(0)
    q = torch.randn(args.queries, args.dim, generator=g) * 0.3
    c = torch.randn(args.centres, args.dim, generator=g) * 0.3
    alpha = torch.randn(args.centres, generator=g)
    entries = args.queries * args.centres
    hq = torch.cat([q, torch.ones(len(q), 1)], dim=1)
    hc = torch.cat([c, torch.ones(len(c), 1)], dim=1)
    block = torch.empty(1 << 20)
    product = torch.empty(len(hq), len(hc))

    def sin_pass():
        for _ in range(0, entries, len(block)):
            torch.sin(block, out=block)

    rows = {
        "fused": best_seconds(lambda: kernel_matvec(q, c, alpha), args.repeats),
        "torch": best_seconds(torch_only(lambda: kernel_matvec(q, c, alpha, chunk=1024)), max(1, args.repeats // 2)),
        "gemm": best_seconds(lambda: torch.mm(hq, hc.T, out=product), args.repeats),
        "sin": best_seconds(sin_pass, args.repeats),
    }
    rate = {name: entries / seconds / 1e9 for name, seconds in rows.items()}
    print(f"\n{args.queries} queries x {args.centres} centres, d = {args.dim} (+1), float32, best of {args.repeats}:")
    for name, value in rate.items():
        print(f"  {name:6s} {value:6.2f} G entries/s   {rows[name] * 1000:8.1f} ms")
    print(f"  fused / torch {rate['fused'] / rate['torch']:.1f}x; fused is {rate['sin'] / rate['fused']:.2f}x the "
          f"time of one sin pass and {rate['gemm'] / rate['fused']:.1f}x that of the GEMM")

    tq = q[: args.train_queries]
    train_entries = len(tq) * args.centres
    fb = {"fused": best_seconds(lambda: formed_matvec_backward(tq, c, alpha), args.repeats),
          "torch": best_seconds(torch_only(lambda: formed_matvec_backward(tq, c, alpha)), args.repeats)}
    print(f"\nfwd+bwd, {len(tq)} queries x {args.centres} centres (gradients for queries, centres, alpha):")
    for name, seconds in fb.items():
        print(f"  {name:6s} {train_entries / seconds / 1e9:6.2f} G entries/s   {seconds * 1000:8.1f} ms")
    print(f"  fused / torch {fb['torch'] / fb['fused']:.1f}x")


if __name__ == "__main__":
    main()
