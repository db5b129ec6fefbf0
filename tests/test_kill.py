"""A training run killed with SIGKILL and rerun with the same command finishes as if never killed."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import torch

from data_gen.files import is_temporary

STEPS = 60  # the CLI checkpoints every 50 steps: a kill after the first last.pt resumes from step 50


def _command(dataset: Path, out: Path) -> list[str]:
    script = Path(sys.executable).with_name("nkf-bench")
    head = [str(script)] if script.is_file() else [sys.executable, "-m", "benchmarks.cli"]
    return [*head, "--no-progress", "train", "--model", "onet", "--dataset", str(dataset), "--out", str(out),
            "--steps", str(STEPS), "--val-every", "30", "--points", "300", "--n-volume", "500",
            "--threads", "1"]


def _env() -> dict[str, str]:
    return {**os.environ, "OMP_NUM_THREADS": "1"}


def test_kill_during_training_then_rerun(tmp_path, tiny_train_dataset):
    once, twice = tmp_path / "once", tmp_path / "twice"
    subprocess.run(_command(tiny_train_dataset, once), check=True, env=_env(), capture_output=True)
    proc = subprocess.Popen(_command(tiny_train_dataset, twice), env=_env(), start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not (twice / "last.pt").exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    killed = proc.poll() is None
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert killed, "the run finished before the kill"
    assert not (twice / "model.pt").exists()
    subprocess.run(_command(tiny_train_dataset, twice), check=True, env=_env(), capture_output=True)
    last = torch.load(twice / "last.pt", weights_only=True)
    assert last["step"] == STEPS and len(last["history"]) == STEPS
    assert torch.load(twice / "model.pt", weights_only=True)["meta"]["model"] == "onet"
    assert (once / "model.pt").read_bytes() == (twice / "model.pt").read_bytes()
    assert not [p.name for p in twice.iterdir() if is_temporary(p.name)]
