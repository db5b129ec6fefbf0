"""Where a result came from: code version, package versions, hardware."""

from __future__ import annotations

import functools
import os
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("numpy", "scipy", "torch", "trimesh", "manifold3d", "libigl", "pymeshlab", "scikit-image")


def git_commit() -> str:
    """HEAD of the project's checkout, with '-dirty' for uncommitted changes; 'unknown' outside git."""
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return head + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _in_checkout(path: str | Path) -> str | None:
    """``path`` relative to the project's checkout, or None when it lies outside it."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except (ValueError, OSError):
        return None


def shown_path(path: str | Path) -> str:
    """``path`` as a page shows it: relative to the project's checkout when inside it, else as given."""
    return _in_checkout(path) or str(path)


def stored_path(path: str | Path) -> str:
    """``path`` as plan.json records it: relative to the project's checkout when inside it, so that a clone at
    another path reads it, else absolute."""
    return _in_checkout(path) or str(Path(path).resolve())


def stored_file(recorded: str) -> Path:
    """The file a path recorded by :func:`stored_path` names (a relative one lies in the checkout)."""
    path = Path(recorded)
    return path if path.is_absolute() else ROOT / path


def cpu_name() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


@functools.lru_cache(maxsize=1)
def provenance() -> dict[str, Any]:
    """Facts recorded with every result row (computed once per process)."""
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "missing"
    device = f"CPU: {cpu_name()}, {os.cpu_count()} cores"
    try:
        import torch

        device += f", torch threads {torch.get_num_threads()}"
        if torch.cuda.is_available():
            device += f"; GPU: {torch.cuda.get_device_name(0)}"
    except ImportError:
        pass
    return {"git_commit": git_commit(), "packages": versions, "device": device,
            "python": platform.python_version(), "platform": platform.platform()}
