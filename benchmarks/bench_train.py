"""NKF training throughput: today's code against the reference path, same seed, one run.

    python -m benchmarks.bench_train [--dataset data/smoke] [--steps 300] [--threads 2]

Trains NKF from scratch twice with ``nkf-bench train`` in fresh processes (same
seed, same shapes, one shape per step, 1k points, 4000 volume points):

- reference: the torch kernel (no fused C++), PyTorch's stock 3D convolution
  (contiguous layout) and multi-threaded triangular solves; the code as it was
  before the speed work;
- current: the fused kernel, oneDNN channels-last convolutions (narrow layers as two depth
  slabs when gradients are needed, see nkf.backbone.Conv3d), triangular solves on one thread.

Prints seconds per optimiser step (median over the steps after the first 5),
steps per second and their ratio, and compares the two loss curves: the mean
|difference| of their 25-step running means, against the spread of one curve
about its own running mean (the noise of single-shape steps).
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from benchmarks.provenance import provenance

# patches applied before training for the reference run
REFERENCE = """
import torch
import nkf.backbone, nkf.fused, nkf.solve
nkf.fused.library = lambda: None
nkf.backbone.Conv3d._conv_forward = torch.nn.Conv3d._conv_forward
nkf.backbone.UNet3D.cpu_layout = torch.contiguous_format
nkf.solve.cholesky_solve = torch.cholesky_solve
"""


def run(mode: str, args: argparse.Namespace, out: Path) -> list[dict[str, float]]:
    argv = ["train", "--model", "nkf", "--dataset", str(args.dataset), "--out", str(out), "--steps", str(args.steps),
            "--val-every", str(10 * args.steps), "--threads", str(args.threads), "--seed", "0"]
    code = (REFERENCE if mode == "reference" else "") + \
        f"import sys\nfrom benchmarks.cli import main\nsys.exit(main({argv!r}))\n"
    subprocess.run([sys.executable, "-c", code], check=True, stdout=subprocess.DEVNULL)
    with open(out / "history.csv") as fh:
        return [{k: float(v) for k, v in row.items() if v != ""} for row in csv.DictReader(fh)]


def running_mean(values: np.ndarray, window: int) -> np.ndarray:
    return np.convolve(values, np.ones(window) / window, mode="valid")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--dataset", type=Path, default=Path("data/smoke"))
    parser.add_argument("--steps", type=int, default=300)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    print(f"device: {provenance()['device']}")
    curves, per_step = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for mode in ("reference", "current"):
            history = run(mode, args, Path(tmp) / mode)
            seconds = np.diff([0.0] + [r["seconds"] for r in history])
            per_step[mode] = float(np.median(seconds[5:]))
            curves[mode] = np.array([r["loss"] for r in history])
            print(f"  {mode:9s} {per_step[mode]:.3f} s/step  {1 / per_step[mode]:.2f} steps/s  "
                  f"final 25-step mean loss {curves[mode][-25:].mean():.4f}")
    print(f"  speed-up: {per_step['reference'] / per_step['current']:.2f}x steps per second "
          f"({args.threads} threads, {args.steps} steps, one shape per step)")
    window = 25
    smooth = {m: running_mean(c, window) for m, c in curves.items()}
    gap = float(np.mean(np.abs(smooth["current"] - smooth["reference"])))
    noise = float(np.mean(np.abs(curves["reference"][window - 1 :] - smooth["reference"])))
    print(f"  loss curves: mean |difference| of {window}-step running means {gap:.4f}; "
          f"single-step noise about the running mean {noise:.4f} ({'within' if gap < noise else 'OUTSIDE'} noise)")


if __name__ == "__main__":
    main()
