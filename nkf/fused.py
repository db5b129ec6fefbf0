"""The fused Neural Spline kernel (nkf/csrc/nsk.cpp) and trilinear features (trilinear.cpp): build, load, split work.

    python -m nkf.fused            # build the library now (``make install`` does), print where it is

The C++ source is compiled once with the system's C++ compiler into a shared
library named after a hash of the source, beside it in ``nkf/csrc/build`` (or,
when that is read-only, in ``$XDG_CACHE_HOME/nkf-bench``), and loaded with
ctypes.  Each call splits rows between ``torch.get_num_threads()`` threads;
ctypes releases the GIL, so they run in parallel.

When no compiler is found or the build fails, :func:`library` returns None,
one line on stderr says why, and the callers (nkf.kernels) use the plain torch
path; ``NKF_FUSED=0`` asks for that path explicitly.

All functions take *normalised* homogeneous inputs: rows x^ = x~ / |x~|.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import torch

SOURCE_DIR = Path(__file__).with_name("csrc")
SOURCES = ("nsk.cpp", "trilinear.cpp", "coefficients.h", "clones.h")
UNITS = ("nsk.cpp", "trilinear.cpp")  # compiled, then linked into one library
# -ffast-math: reassociation (vectorised sums) and, with -mrecip, a Newton-refined reciprocal
# square root in place of vsqrtps; the inputs are finite by construction (normalised vectors).
# Compile only: linked with -ffast-math, the library would bring crtfastmath.o, which switches the
# whole process to flush-to-zero when it is loaded; the link step below has no math flags.
FLAGS = ("-O3", "-std=c++17", "-fPIC", "-fopenmp-simd", "-ffast-math", "-mrecip=vec-sqrt",
         "-mprefer-vector-width=512")
LINK = ("-shared",)
_ROWS = 8  # the C++ row block: thread ranges start at multiples of it


def _digest() -> str:
    h = hashlib.sha256(" ".join(FLAGS + LINK).encode())
    for name in SOURCES:
        h.update((SOURCE_DIR / name).read_bytes())
    return h.hexdigest()[:12]


def _candidates() -> list[Path]:
    name = f"libnsk-{_digest()}.so"
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "nkf-bench"
    return [SOURCE_DIR / "build" / name, cache / name]


def build() -> Path:
    """Compile the library if no current build exists; returns its path. Raises RuntimeError on failure."""
    for path in _candidates():
        if path.is_file():
            return path
    compiler = os.environ.get("CXX") or shutil.which("g++") or shutil.which("c++") or shutil.which("clang++")
    if compiler is None:
        raise RuntimeError("no C++ compiler found (install g++ or set CXX)")
    errors = []
    for path in _candidates():
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=path.parent) as tmp:
                partial = Path(tmp) / path.name
                objects = [str(Path(tmp) / f"{Path(unit).stem}.o") for unit in UNITS]
                commands = [[compiler, *FLAGS, "-c", str(SOURCE_DIR / unit), "-o", obj]
                            for unit, obj in zip(UNITS, objects)]
                for command in [*commands, [compiler, *LINK, *objects, "-o", str(partial)]]:
                    result = subprocess.run(command, capture_output=True, text=True)
                    if result.returncode != 0:
                        raise RuntimeError(" ".join(result.stderr.split())[:300] or f"{compiler} failed")
                os.replace(partial, path)  # atomic: a concurrent build or a kill never leaves half a library
            return path
        except OSError as exc:
            errors.append(f"{path.parent}: {exc.strerror or exc}")
    raise RuntimeError("; ".join(errors))


_SIGNATURES = {
    "nsk_matvec_f32": ("p", "p", "p", "i", "i", "i", "i", "p"),
    "nsk_matvec_f32_f64": ("p", "p", "p", "i", "i", "i", "i", "p"),
    "nsk_matvec_f64": ("p", "p", "p", "i", "i", "i", "i", "p"),
    "nsk_gram_f32": ("p", "p", "p", "i", "i", "i"),
    "nsk_gram_f64": ("p", "p", "p", "i", "i", "i"),
    "nsk_grad_f32": ("p", "p", "i", "i", "i"),
    "nsk_grad_f64": ("p", "p", "i", "i", "i"),
    "nsk_factors_f32": ("p", "p", "i", "i", "i"),
    "nsk_factors_f64": ("p", "p", "i", "i", "i"),
    "nsk_trilinear_f32": ("p", "i", "i", "f", "p", "i", "i", "p"),
}


@functools.lru_cache(maxsize=1)
def library() -> ctypes.CDLL | None:
    """The loaded library, or None (with a one-line notice on stderr) when it cannot be built."""
    if os.environ.get("NKF_FUSED", "1") == "0":
        return None
    try:
        lib = ctypes.CDLL(str(build()))
    except (RuntimeError, OSError) as exc:
        print(f"nkf: fused kernel unavailable, using the slower torch kernel ({' '.join(str(exc).split())})",
              file=sys.stderr)
        return None
    types = {"p": ctypes.c_void_p, "i": ctypes.c_int64, "f": ctypes.c_float}
    for name, args in _SIGNATURES.items():
        getattr(lib, name).argtypes = [types[a] for a in args]
        getattr(lib, name).restype = None
    return lib


@functools.lru_cache(maxsize=4)
def _pool(threads: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(threads, thread_name_prefix="nsk")


def _split(fn, rows: int, *args) -> None:
    """Run fn(*args, i0, i1) over row ranges covering [0, rows), one per thread."""
    threads = max(1, min(torch.get_num_threads(), rows // (4 * _ROWS)))
    if threads == 1:
        fn(*args, 0, rows)
        return
    step = -(-rows // threads // _ROWS) * _ROWS
    # the calling thread takes the first range itself: one hand-off fewer per call
    futures = [_pool(threads - 1).submit(fn, *args, i, min(i + step, rows)) for i in range(step, rows, step)]
    fn(*args, 0, min(step, rows))
    for future in futures:
        future.result()


def _ptr(t: torch.Tensor) -> int:
    return t.data_ptr()


def matvec(x: torch.Tensor, z: torch.Tensor, w: torch.Tensor, accumulate: torch.dtype) -> torch.Tensor:
    """out_i = sum_j w_j k(<x_i, z_j>) for normalised ``x`` (n, d), ``z`` (m, d) and ``w`` (m,); returns (n,).

    Entries in x's dtype (float32 or float64); the sum in ``accumulate`` (float64 allowed with float32).
    """
    lib = library()
    dtype = x.dtype
    name = {(torch.float32, torch.float32): "nsk_matvec_f32", (torch.float32, torch.float64): "nsk_matvec_f32_f64",
            (torch.float64, torch.float64): "nsk_matvec_f64"}[(dtype, accumulate)]
    x = x.contiguous()
    zt = z.T.contiguous()
    w = w.to(dtype).contiguous()
    out = torch.empty(x.shape[0], dtype=accumulate)
    _split(lambda i0, i1: getattr(lib, name)(_ptr(x), _ptr(zt), _ptr(w), zt.shape[1], x.shape[1], i0, i1,
                                             _ptr(out)), x.shape[0])
    return out


def gram_(c: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """In place on ``c`` (n, m) of inner products of normalised rows: c_ij <- a_i b_j / pi k(c_ij)."""
    lib = library()
    fn = lib.nsk_gram_f32 if c.dtype == torch.float32 else lib.nsk_gram_f64
    a, b = a.to(c.dtype).contiguous(), b.to(c.dtype).contiguous()
    _split(lambda i0, i1: fn(_ptr(c), _ptr(a), _ptr(b), c.shape[1], i0, i1), c.shape[0])
    return c


def grad_(c: torch.Tensor, g: torch.Tensor) -> None:
    """In place, for inner products ``c`` and entry gradients ``g`` (n, m): c <- g (k - c k'), g <- g k'."""
    lib = library()
    fn = lib.nsk_grad_f32 if c.dtype == torch.float32 else lib.nsk_grad_f64
    _split(lambda i0, i1: fn(_ptr(c), _ptr(g), c.shape[1], i0, i1), c.shape[0])


def factors_(c: torch.Tensor) -> torch.Tensor:
    """In place on inner products ``c`` (n, m): c <- k - c k'; returns k' (n, m)."""
    lib = library()
    fn = lib.nsk_factors_f32 if c.dtype == torch.float32 else lib.nsk_factors_f64
    q = torch.empty_like(c)
    _split(lambda i0, i1: fn(_ptr(c), _ptr(q), c.shape[1], i0, i1), c.shape[0])
    return q


def trilinear(grid: torch.Tensor, points: torch.Tensor, half: float) -> torch.Tensor:
    """Features of a float32 ``grid`` (1, d, M, M, M) over [-half, half]^3 at ``points`` (n, 3) -> (n, d).

    grid_sample's trilinear with align_corners=False and border padding; no gradients.
    """
    lib = library()
    d, m = grid.shape[1], grid.shape[2]
    table = grid[0].permute(1, 2, 3, 0).contiguous()  # a view when the grid is channels-last already
    points = points.to(torch.float32).contiguous()
    out = torch.empty(len(points), d)
    _split(lambda i0, i1: lib.nsk_trilinear_f32(_ptr(table), m, d, half, _ptr(points), i0, i1, _ptr(out)),
           len(points))
    return out


if __name__ == "__main__":
    try:
        print(build())
    except RuntimeError as exc:
        sys.exit(f"nkf: building the fused kernel failed: {' '.join(str(exc).split())}")
