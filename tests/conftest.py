import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# small sample counts keep CLI tests fast; the code paths are the same as for 100k
SMALL = ["--n-surface", "3000", "--n-uniform", "3000", "--n-near", "2000"]


def run_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run ``nkf-bench`` in a subprocess, as a user would."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run([sys.executable, "-m", "benchmarks.cli", "--no-progress", *args],
                          capture_output=True, text=True, timeout=timeout, env=env, cwd=ROOT)


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory):
    """Two categories x two test shapes with small sample counts, built once per session."""
    from data_gen.dataset import DatasetConfig, SplitCounts, build_dataset
    from data_gen.shapefiles import SampleConfig

    out = tmp_path_factory.mktemp("tiny") / "data"
    config = DatasetConfig(categories=("chair", "lamp"), objects=SplitCounts(test=2),
                           samples=SampleConfig(n_surface=20_000, n_uniform=20_000, n_near=2000))
    summary = build_dataset(out, config, workers=1)
    assert not summary.failures
    return out


@pytest.fixture(scope="session")
def tiny_train_dataset(tmp_path_factory):
    """One chair for training and one for validation, small samples."""
    from data_gen.dataset import DatasetConfig, SplitCounts, build_dataset
    from data_gen.shapefiles import SampleConfig

    out = tmp_path_factory.mktemp("tinytrain") / "data"
    config = DatasetConfig(categories=("chair",), objects=SplitCounts(train=1, val=1),
                           samples=SampleConfig(n_surface=20_000, n_uniform=20_000, n_near=20_000))
    assert not build_dataset(out, config, workers=1).failures
    return out
