"""One trainer for NKF and the learned baselines.

Every step draws ``batch_shapes`` training shapes, derives a fresh input cloud
for each from its stored surface samples (seeded by the trainer's generator),
and supervises the model with volume occupancy (a ``uniform_fraction`` of the
points uniform in the box, the rest near the surface) and, with ``l1_weight`` > 0,
the L1 surface term of eq. 12, averaged over the shapes of the step:

    loss = BCE(logits(volume), occupancy) + l1_weight * mean |surface value|

The step size follows ``schedule``: 'step' (constant, times ``lr_drop_factor`` from
``lr_drop_at`` on) or 'cosine' (linear warm-up over ``warmup`` steps, then a cosine decay
to ``min_lr_factor`` * lr at the last step).  With ``ema`` > 0 an exponential moving average
of the weights (torch.optim.swa_utils) is what validation sees and what ``model.pt`` holds.
A run has converged when, under a decayed step size, the last quarter of its budget gained
less than ``CONVERGED_GAIN`` validation IoU (:func:`convergence`).

Checkpoints hold everything needed to resume after a kill (model, optimiser,
step, RNG states, history) and the configs and data the model was trained on;
they load with ``torch.load(..., weights_only=True)``.  Under ``torchrun`` the shapes of a step are
shared between the ranks (nkf.parallel) and rank 0 alone writes files.  Histories and
``timing.json`` keep optimiser-step wall seconds (``seconds``) and CPU seconds (``cpu_seconds``:
wall x threads x ranks, summed as they were when each step ran, so a run resumed with other
threads or ranks still adds up).  With one shape per step
the weights wander, so the shipped ``model.pt`` holds the weights of the best
validation IoU (validation shapes only; the test split is never looked at).
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from data_gen import occupancy
from data_gen.files import atomic_path, dumps_json, remove_stale_temporaries, write_text_atomic
from data_gen.dataset import listed_shapes
from data_gen.inputs import InputSpec, make_input, shape_input
from data_gen.shapefiles import ShapeData, load_shape
from nkf import parallel
from nkf.device import resolve_device

TIMING = "timing.json"  # wall-clock seconds of a finished run, beside its model.pt
SPEC = "train.json"  # a run's model and settings, for a launcher to start it with `nkf-bench train --spec`
RESUMABLE_FIELDS = ("steps", "val_every", "checkpoint_every", "threads", "device", "lr_drop_at")
SCHEDULES = ("step", "cosine")
CONVERGED_GAIN = 0.005  # validation IoU the last quarter of a converged run may still gain


@dataclass(frozen=True)
class TrainConfig:
    """A training run.

    dataset: dataset folder; categories: which to train on (empty: every object category).
    n_points, noise, partial: how input clouds are drawn (fresh every step).
    steps: optimiser steps; batch_shapes: shapes per step (their losses are averaged).
    lr, clip: Adam step size and gradient-norm clip.
    schedule: 'step' (lr, times lr_drop_factor from lr_drop_at on; 0: never) or 'cosine' (warm-up over
    ``warmup`` steps, then cosine decay to min_lr_factor * lr at ``steps``; the budget is then part of
    the run's path, so a resumed cosine run must keep its ``steps``).
    ema: decay of the exponential moving average of the weights that validation and model.pt use (0: off).
    n_volume: volume supervision points per shape; uniform_fraction: the share of them uniform in
    the box (the rest near the surface).
    init: a ``model.pt`` whose weights start the run ('' : fresh initialisation).
    n_surface: surface points for the L1 term; l1_weight: its weight (0 switches it off).
    val_every: steps between validations; val_shapes: validation shapes per category (4: 52 over the 13).
    checkpoint_every: steps between checkpoints; seed: the trainer's RNG seed.
    threads: CPU threads; device: 'auto' (CUDA when present), 'cpu' or 'cuda'.
    """

    dataset: str
    categories: tuple[str, ...] = ()
    n_points: int = 1000
    noise: float = 0.0
    partial: bool = False
    steps: int = 2000
    batch_shapes: int = 1
    lr: float = 1e-3
    clip: float = 10.0
    lr_drop_at: int = 0
    lr_drop_factor: float = 0.1
    schedule: str = "step"
    warmup: int = 0
    min_lr_factor: float = 0.02
    ema: float = 0.0
    n_volume: int = 4000
    uniform_fraction: float = 0.5
    n_surface: int = 1000
    l1_weight: float = 0.01
    val_every: int = 200
    val_shapes: int = 4
    checkpoint_every: int = 50
    seed: int = 0
    threads: int = 2
    device: str = "auto"
    init: str = ""

    def __post_init__(self) -> None:
        if self.batch_shapes < 1 or self.steps < 1 or self.n_volume < 2 or self.n_points < 8:
            raise ValueError("steps, batch_shapes must be >= 1, n_volume >= 2 and n_points >= 8")
        if not 0.0 <= self.uniform_fraction <= 1.0:
            raise ValueError(f"uniform_fraction {self.uniform_fraction} is not in [0, 1]")
        if self.schedule not in SCHEDULES:
            raise ValueError(f"schedule {self.schedule!r} is not one of {', '.join(SCHEDULES)}")
        if not 0.0 <= self.ema < 1.0 or self.warmup < 0 or not 0.0 <= self.min_lr_factor <= 1.0:
            raise ValueError("ema must be in [0, 1), warmup >= 0 and min_lr_factor in [0, 1]")


def step_size(config: TrainConfig, step: int) -> float:
    """The step size of optimiser step ``step`` (0-based) under ``config.schedule``."""
    if config.schedule == "step":
        return config.lr * (config.lr_drop_factor if 0 < config.lr_drop_at <= step else 1.0)
    if step < config.warmup:
        return config.lr * (step + 1) / config.warmup
    span = max(1, config.steps - 1 - config.warmup)
    progress = min(1.0, (step - config.warmup) / span)
    return config.lr * (config.min_lr_factor + (1 - config.min_lr_factor) * 0.5 * (1 + math.cos(math.pi * progress)))


def convergence(history: list[dict[str, float]], config: TrainConfig) -> dict[str, Any]:
    """Whether a run converged: its step size was decayed by the last quarter, which gained < CONVERGED_GAIN.

    gain: the best validation IoU after 3/4 of the steps minus the last one at or before it
    (None without validations on both sides); decayed: the step size at 3/4 is at most half the peak.
    """
    quarter = 0.75 * config.steps
    val = [(r["step"], r["val_iou"]) for r in history if "val_iou" in r and not math.isnan(r["val_iou"])]
    before = [v for step, v in val if step <= quarter]
    after = [v for step, v in val if step > quarter]
    gain = max(after) - before[-1] if before and after else None
    decayed = step_size(config, int(quarter)) <= 0.5 * config.lr
    return {"converged": bool(decayed and gain is not None and gain < CONVERGED_GAIN),
            "last_quarter_gain": gain, "decayed": decayed}


def shape_names(dataset: Path, split: str, categories: tuple[str, ...]) -> list[str]:
    """'category/shape_id' of every listed shape of ``split`` (object categories unless named)."""
    names = [f"{category}/{name}" for category, name in listed_shapes(dataset, split, categories)]
    if not names:
        raise FileNotFoundError(f"{dataset}: no {split} shapes in categories {', '.join(categories) or 'any'}")
    return names


class ShapeCache:
    """Loads shapes on first use and keeps them as the files store them: float16 points, half the
    memory of float32 (about 2.6 MB a shape), so that a process holds twice the training shapes.
    Its users widen what they take (:func:`draw_batch`, :func:`validation_iou`)."""

    def __init__(self, dataset: Path) -> None:
        self.dataset = Path(dataset)
        self._shapes: dict[str, ShapeData] = {}

    def __getitem__(self, name: str) -> ShapeData:
        if name not in self._shapes:
            self._shapes[name] = load_shape(self.dataset / name, dtype=np.float16)
        return self._shapes[name]

    @property
    def nbytes(self) -> int:
        """Bytes of the point and occupancy arrays held."""
        return sum(shape.nbytes for shape in self._shapes.values())


@dataclass(frozen=True)
class Batch:
    """One shape's tensors: input points/normals (n, 3), volume (v, 3) with occupancy (v,), surface (s, 3)."""

    points: torch.Tensor
    normals: torch.Tensor
    volume: torch.Tensor
    occupancy: torch.Tensor
    surface: torch.Tensor


def draw_batch(shape: ShapeData, config: TrainConfig, rng: np.random.Generator, device: torch.device) -> Batch:
    """A fresh input and supervision sample of ``shape``."""
    spec = InputSpec(n_points=config.n_points, noise=config.noise, partial=config.partial)
    cloud = make_input(shape.surface_points, shape.surface_normals, spec, rng)
    half = int(round(config.n_volume * config.uniform_fraction))
    iu = rng.integers(0, len(shape.uniform_points), half)
    inear = rng.integers(0, len(shape.near_points), config.n_volume - half)
    volume = np.concatenate([shape.uniform_points[iu], shape.near_points[inear]])
    occ = np.concatenate([shape.uniform_occupancy[iu], shape.near_occupancy[inear]])
    surface = shape.surface_points[rng.integers(0, len(shape.surface_points), config.n_surface)]

    def t(a):
        return torch.as_tensor(np.asarray(a, dtype=np.float32), device=device)

    return Batch(t(cloud.points), t(cloud.normals), t(volume), t(occ), t(surface))


def loss_of(model: nn.Module, batch: Batch, l1_weight: float) -> tuple[torch.Tensor, dict[str, float]]:
    """Eq. 12 for one shape; returns the loss and its parts."""
    out = model.training_outputs(batch.points, batch.normals, batch.volume, batch.surface)
    bce = nn.functional.binary_cross_entropy_with_logits(out.volume_logits, batch.occupancy)
    l1 = out.surface_values.abs().mean()
    loss = bce + l1_weight * l1
    return loss, {"loss": loss.item(), "bce": bce.item(), "l1": l1.item()}


@torch.no_grad()
def validation_iou(model: nn.Module, cache: ShapeCache, names: list[str], config: TrainConfig,
                   device: torch.device, n_queries: int = 20_000) -> float:
    """Mean IoU of the sign of the logits on each validation shape's uniform points (no meshing).

    A model whose reconstruction is slow by design (LIG's test-time optimisation) may offer a cheaper
    ``validation_field(points, normals)``, which is then what validation measures."""
    model.eval()
    make_field = getattr(model, "validation_field", model.field)
    ious = []
    spec = InputSpec(n_points=config.n_points, noise=config.noise, partial=config.partial, seed=12345)
    for name in names:
        shape = cache[name]
        cloud = shape_input(shape.surface_points, shape.surface_normals, name, spec)
        field = make_field(torch.as_tensor(cloud.points, dtype=torch.float32, device=device),
                           torch.as_tensor(cloud.normals, dtype=torch.float32, device=device))
        queries = torch.as_tensor(shape.uniform_points[:n_queries], dtype=torch.float32, device=device)
        inside = (field(queries) < 0).cpu().numpy()
        ious.append(occupancy.iou(inside, shape.uniform_occupancy[:n_queries]))
    model.train()
    return float(np.mean(ious))


def _save_atomic(obj: dict[str, Any], path: Path) -> None:
    """``torch.save`` through :func:`atomic_path`: a kill leaves the old file or the new one, never half."""
    # through a file object: given a path, torch.save names the archive's folder after the (random)
    # temporary name, and the bytes, which the result keys hash, would differ from save to save
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        torch.save(obj, fh)


def read_history(path: Path) -> list[dict[str, str]]:
    """The rows of a run's ``history.csv`` (values as written; empty where a row has no such column)."""
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def cpu_hours(history: list[dict[str, Any]], threads: int) -> np.ndarray:
    """CPU hours at each history row: its ``cpu_seconds``, or (rows written before them) wall seconds x ``threads``."""
    return np.array([float(r["cpu_seconds"]) if r.get("cpu_seconds") not in (None, "") else float(r["seconds"]) * threads
                     for r in history]) / 3600.0


def write_curves(history: list[dict[str, float]], out: Path, threads: int = 1) -> None:
    """history.csv and curves.png: training loss and validation IoU against step, and IoU against CPU hours."""
    if not history:
        return
    keys = sorted({k for row in history for k in row})
    with atomic_path(out / "history.csv") as tmp, open(tmp, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys)
        writer.writeheader()
        writer.writerows(history)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([r["step"] for r in history])
    trained = [i for i, r in enumerate(history) if "loss" in r]  # a fine-tune's step-0 row has no loss
    loss = np.array([history[i]["loss"] for i in trained])
    fig, (ax, right) = plt.subplots(1, 2, figsize=(11, 3.6), gridspec_kw={"width_ratios": (3, 2)})
    window = max(1, len(loss) // 50)
    smooth = np.convolve(loss, np.ones(window) / window, mode="valid")
    ax.plot(steps[trained][window - 1 :], smooth, color="tab:blue", label="training loss (smoothed)")
    ax.set_xlabel("step")
    ax.set_ylabel("loss")
    ax.set_yscale("log")
    rows = [i for i, r in enumerate(history) if "val_iou" in r and not np.isnan(r["val_iou"])]
    if rows:
        ax2 = ax.twinx()
        ax2.plot(steps[rows], [history[i]["val_iou"] for i in rows], "o-", color="tab:orange", label="validation IoU")
        ax2.set_ylabel("validation IoU")
        right.plot(cpu_hours(history, threads)[rows], [history[i]["val_iou"] for i in rows], "o-", color="tab:orange")
    right.set_xlabel("CPU hours (threads x ranks x wall time)")
    right.set_ylabel("validation IoU")
    right.grid(alpha=0.3)
    # one legend above the axes, where it covers neither curve
    fig.legend(loc="upper center", ncol=2, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    try:
        with atomic_path(out / "curves.png") as tmp:
            fig.savefig(tmp, dpi=90)
    finally:
        plt.close(fig)


def train(model: nn.Module, model_name: str, model_config: Any, config: TrainConfig, out: Path,
          progress: Callable | None = None) -> dict[str, Any]:
    """Train ``model`` (resuming from ``out/last.pt`` if present); returns the final checkpoint dict.

    Writes ``out/last.pt`` (resumable), ``out/best.pt`` (best validation weights),
    ``out/model.pt`` (the best weights + configs, for inference; its bytes depend only on the run's
    settings and data, not on timing or on kills), ``out/timing.json`` (optimiser-step seconds),
    ``out/history.csv``, ``out/curves.png``.  The returned meta also holds ``train_seconds``.
    """
    torch.set_num_threads(config.threads)
    if parallel.launched().size > config.batch_shapes:
        raise ValueError(f"{parallel.launched().size} ranks share steps of {config.batch_shapes} shapes: give "
                         "every rank at least one (raise batch_shapes or start fewer ranks)")
    ranks, device = parallel.join(resolve_device(config.device))
    if config.init:
        init = torch.load(config.init, weights_only=True, map_location="cpu")
        if init.get("meta", {}).get("model") != model_name:
            raise ValueError(f"{config.init}: holds a {init.get('meta', {}).get('model')!r} model, not {model_name!r}")
        # parts the init lacks keep their fresh initialisation (e.g. NKF's point-weight net,
        # zero-initialised so that the weighted model starts as the unweighted one)
        try:
            result = model.load_state_dict(init["model"], strict=False)
        except RuntimeError as exc:
            raise ValueError(f"{config.init}: weights do not fit this model's config ({str(exc).splitlines()[0]})") from None
        if result.unexpected_keys or any(not k.startswith("weight_net.") for k in result.missing_keys):
            raise ValueError(f"{config.init}: weights do not fit this model's config (missing "
                             f"{result.missing_keys[:3]}, unexpected {result.unexpected_keys[:3]})")
    out = Path(out)
    cache = ShapeCache(Path(config.dataset))
    train_names = shape_names(Path(config.dataset), "train", config.categories)
    val_names = []
    for category in sorted({n.split("/")[0] for n in train_names}):
        try:
            val_names += shape_names(Path(config.dataset), "val", (category,))[: config.val_shapes]
        except FileNotFoundError:
            pass
    if ranks.main:
        out.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(out)  # half-written checkpoints or curves of a killed run
    model.to(device)
    parallel.broadcast_weights(model, ranks)  # ranks start alike even if their seeds were not
    optimiser = torch.optim.Adam(model.parameters(), lr=config.lr)
    averaged = (torch.optim.swa_utils.AveragedModel(
        model, multi_avg_fn=torch.optim.swa_utils.get_ema_multi_avg_fn(config.ema), use_buffers=True)
        if config.ema > 0 else None)
    judged = model if averaged is None else averaged.module  # the weights validation sees and model.pt holds
    rng = np.random.default_rng(config.seed)
    torch.manual_seed(config.seed)
    step, history = 0, []
    stored_threads = config.threads  # of the steps in a resumed history (rows written before cpu_seconds)
    best_iou, best_step = -1.0, 0
    meta = {"model": model_name, "model_config": json.loads(json.dumps(dataclasses.asdict(model_config))),
            "train_config": json.loads(json.dumps(dataclasses.asdict(config))),
            "train_shapes": len(train_names), "categories": sorted({n.split("/")[0] for n in train_names}),
            **({"init_sha256": hashlib.sha256(Path(config.init).read_bytes()).hexdigest()} if config.init else {})}
    last = out / "last.pt"
    if last.exists():
        state = torch.load(last, weights_only=True, map_location=device)
        defaults = json.loads(json.dumps(dataclasses.asdict(TrainConfig(dataset=config.dataset))))

        def settings(m):  # budget, validation cadence and threads do not change the weights' path
            stored = {**defaults, **m["train_config"]}  # fields added later take their defaults
            free = RESUMABLE_FIELDS if stored["schedule"] == "step" else set(RESUMABLE_FIELDS) - {"steps"}
            keep = {k: v for k, v in stored.items() if k not in free}
            # the weights a fine-tune started from by their bytes, wherever this checkout put them
            keep["init"] = m.get("init_sha256", keep["init"])
            return m["model"], m["model_config"], keep

        old_drop = state["meta"]["train_config"].get("lr_drop_at", 0)
        # a step-size drop still ahead of the checkpoint leaves the path so far unchanged
        drop_ok = old_drop == config.lr_drop_at or (
            (old_drop == 0 or old_drop > state["step"]) and (config.lr_drop_at == 0 or config.lr_drop_at > state["step"]))
        if settings(state["meta"]) != settings(meta) or not drop_ok:
            raise ValueError(f"{last}: holds a run with other settings; use a new output folder")
        model.load_state_dict(state["model"])
        optimiser.load_state_dict(state["optimiser"])
        if averaged is not None:
            averaged.load_state_dict(state["ema"])
        step, history = state["step"], state["history"]
        stored_threads = state["meta"]["train_config"].get("threads", 1)
        best_iou, best_step = state.get("best_iou", -1.0), state.get("best_step", 0)
        rng.bit_generator.state = json.loads(state["numpy_rng"])
        torch.set_rng_state(state["torch_rng"])
    if config.init and not history and val_names and ranks.main:
        # a fine-tune's curve starts from its initial weights' validation IoU (step 0), so it shows what it gained
        history.append({"step": 0, "lr": 0.0, "seconds": 0.0, "cpu_seconds": 0.0,
                        "val_iou": validation_iou(judged, cache, val_names, config, device)})
        best_iou = history[0]["val_iou"]
        _save_atomic({"model": {k: v.detach().cpu().clone() for k, v in judged.state_dict().items()},
                      "step": 0, "val_iou": best_iou}, out / "best.pt")
    seconds = history[-1]["seconds"] if history else 0.0
    cpu = float(cpu_hours(history[-1:], stored_threads)[0] * 3600) if history else 0.0
    steps = range(step, config.steps)
    iterator = progress(steps, config.steps, step) if progress else steps
    shown = next((r["val_iou"] for r in reversed(history) if "val_iou" in r), float("nan"))  # the bar's last validation
    model.train()
    for step in iterator:
        start = time.perf_counter()
        for group in optimiser.param_groups:
            group["lr"] = step_size(config, step)
        optimiser.zero_grad(set_to_none=True)
        parts = {"loss": 0.0, "bce": 0.0, "l1": 0.0}
        mine = ranks.slots(config.batch_shapes)
        for slot in range(config.batch_shapes):  # gradients accumulate; one shape in memory at a time
            # every rank draws every shape of the step, so the generator stays the same on all of them
            name = train_names[int(rng.integers(len(train_names)))]
            batch = draw_batch(cache[name], config, rng, device)
            if slot not in mine:
                continue
            loss, shape_parts = loss_of(model, batch, config.l1_weight)
            (loss / config.batch_shapes).backward()
            for key, value in shape_parts.items():
                parts[key] = parts.get(key, 0.0) + value / config.batch_shapes
        parts = parallel.sum_gradients(model, parts, ranks)
        nn.utils.clip_grad_norm_(model.parameters(), config.clip)
        optimiser.step()
        if averaged is not None:
            averaged.update_parameters(model)
        wall = time.perf_counter() - start
        seconds += wall
        cpu += wall * config.threads * ranks.size
        record = {"step": step + 1, **parts, "lr": optimiser.param_groups[0]["lr"], "seconds": seconds,
                  "cpu_seconds": cpu}
        if ranks.main and val_names and ((step + 1) % config.val_every == 0 or step + 1 == config.steps):
            record["val_iou"] = validation_iou(judged, cache, val_names, config, device)
            if record["val_iou"] > best_iou:
                best_iou, best_step = record["val_iou"], step + 1
                _save_atomic({"model": {k: v.detach().cpu().clone() for k, v in judged.state_dict().items()},
                              "step": best_step, "val_iou": best_iou}, out / "best.pt")
        history.append(record)
        if hasattr(iterator, "set_postfix"):
            shown = record.get("val_iou", shown)
            iterator.set_postfix(loss=f"{parts['loss']:.3f}", val=f"{shown:.3f}")
        if ranks.main and ((step + 1) % config.checkpoint_every == 0 or step + 1 == config.steps):
            _save_atomic({"model": model.state_dict(), "optimiser": optimiser.state_dict(), "step": step + 1,
                          "history": history, "numpy_rng": json.dumps(rng.bit_generator.state),
                          "torch_rng": torch.get_rng_state(), "meta": meta, "best_iou": best_iou,
                          "best_step": best_step, **({} if averaged is None else {"ema": averaged.state_dict()})},
                         last)
            write_curves(history, out, stored_threads)
    if not ranks.main:  # rank 0 writes model.pt; the others return what it wrote
        parallel.leave(ranks)
        final = torch.load(out / "model.pt", weights_only=True, map_location="cpu")
        return {**final, "meta": {**final["meta"], "train_seconds": seconds}}
    weights = {k: v.cpu() for k, v in judged.state_dict().items()}
    selected = config.steps
    if (out / "best.pt").exists():
        best = torch.load(out / "best.pt", weights_only=True)
        weights, selected = best["model"], best["step"]
    final = {"model": weights, "meta": {
        **meta, "steps": config.steps, "selected_step": selected,
        "val_iou": next((r["val_iou"] for r in history if r["step"] == selected and "val_iou" in r), None),
        "final_val_iou": next((r["val_iou"] for r in reversed(history) if "val_iou" in r), None),
        "convergence": convergence(history, config)}}
    # model.pt's bytes name the model in result keys (its hash), so they must not hold wall-clock time:
    # the same run, killed and resumed or not, writes the same file; its seconds go to timing.json, first,
    # so that a finished model.pt always has them
    write_text_atomic(out / TIMING, dumps_json({"train_seconds": seconds, "cpu_seconds": cpu, "steps": config.steps}))
    _save_atomic(final, out / "model.pt")
    write_curves(history, out, stored_threads)
    parallel.leave(ranks)
    return {**final, "meta": {**final["meta"], "train_seconds": seconds}}


@dataclass(frozen=True)
class RunSpec:
    """A run as another process (a launcher's) starts it: model name and config values, settings,
    run folder, and the torch seed its fresh weights are drawn with."""

    model: str
    model_config: dict[str, Any]
    config: TrainConfig
    out: Path
    torch_seed: int = 0


def write_spec(out: Path, model_name: str, model_config: Any, config: TrainConfig, torch_seed: int = 0) -> Path:
    """Write ``out/train.json``: the :class:`RunSpec` of this run, for ``nkf-bench train --spec``."""
    path = Path(out) / SPEC
    path.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(path, dumps_json({"model": model_name, "model_config": dataclasses.asdict(model_config),
                                        "train_config": dataclasses.asdict(config), "out": str(Path(out).resolve()),
                                        "torch_seed": torch_seed}))
    return path


def read_spec(path: Path) -> RunSpec:
    """The :class:`RunSpec` of a ``train.json``; ValueError naming the file if it is not one."""
    try:
        spec = json.loads(Path(path).read_text())
        values = {**spec["train_config"], "categories": tuple(spec["train_config"].get("categories", ()))}
        return RunSpec(spec["model"], spec["model_config"], TrainConfig(**values), Path(spec["out"]),
                       int(spec.get("torch_seed", 0)))
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not a training spec written by nkf-bench ({type(exc).__name__}: {exc})") from None


def cpu_seconds(checkpoint: Path) -> float | None:
    """CPU seconds of a ``model.pt`` (all ranks and threads): from its ``timing.json``, else wall x threads."""
    timing = Path(checkpoint).with_name(TIMING)
    if timing.is_file() and "cpu_seconds" in json.loads(timing.read_text()):
        return json.loads(timing.read_text())["cpu_seconds"]
    seconds = train_seconds(checkpoint)
    threads = torch.load(checkpoint, weights_only=True, map_location="cpu")["meta"]["train_config"].get("threads", 1)
    return None if seconds is None else seconds * threads


def train_seconds(checkpoint: Path) -> float | None:
    """Optimiser-step seconds of a ``model.pt``: from its ``timing.json``, else its meta (older files)."""
    timing = Path(checkpoint).with_name(TIMING)
    if timing.is_file():
        return json.loads(timing.read_text())["train_seconds"]
    return torch.load(checkpoint, weights_only=True, map_location="cpu")["meta"].get("train_seconds")
