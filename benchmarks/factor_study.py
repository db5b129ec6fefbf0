"""One factor at a time, at a fixed CPU budget: what moves a model's validation IoU?

    python -m benchmarks.factor_study [--model nkf|onet|nkf_partial] --hours 0.5 [--only grid48,width32] [--data data]

Each variant changes one thing of the zoo's recipe for one of the model's all-category jobs
(benchmarks.zoo; for OccNet, the recipe the zoo had before this study).  For NKF: the grid
(32^3 -> 48^3), the feature width (16 -> 32), the U-Net depth (3 -> 4 levels), the supervision
points per shape (4000 -> 8000) or the shapes per step (4 -> 8).  For OccNet, whose zoo run was
still rising at its end: the peak step size (5e-4 -> 1e-3 or 2e-3), the supervision points per
shape (2048 -> 1024) or the shapes per step (32 -> 8 or 4); then, as combinations, 4 shapes a
step at the larger step sizes.  For NKF's completion fine-tune (``nkf_partial``, from the
noise-free zoo weights on partial clouds): the peak step size (3e-4 -> 1e-3 or 1e-4) or the shapes
per step (4 -> 8).  Every run
gets the same CPU hours: the script times a few steps of each variant first, then sets its step
count to fill the budget, so a costlier variant takes fewer steps; the schedule (warm-up 10 %,
cosine, EMA) scales with it.
The plan (steps per variant) and each finished variant's result (validation IoU, its curve, CPU
hours, convergence) go to the model's study file (``checkpoints/factor_study.json`` for NKF,
``checkpoints/factor_study_<study>.json`` otherwise), which is committed: a rerun, on this
machine or another, trains only the variants without a result, resuming those whose run folder
(``runs/study/<study>/<variant>``) is there.  Several processes may share one study file, each
with its own ``--only`` variants (e.g. one per core with ``--threads 1``): each writes only its
variants, under a lock.  A process keeps its variants' training shapes in memory (about 3.5 GB for
the zoo's 1300, float16 as stored), and one that runs several variants in turn may hold two sets:
on 24 GiB, run one variant per process and two processes at a time.  Prints a markdown table of
validation IoU (52 shapes) per variant against the baseline.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import fcntl
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks import zoo
from benchmarks.methods import CHECKPOINTS, MODELS
from data_gen.files import dumps_json, write_text_atomic
from nkf.learned import config_with_overrides
from nkf.train import ShapeCache, TrainConfig, draw_batch, loss_of, read_history, shape_names, train


@dataclass(frozen=True)
class Study:
    """job: the zoo job whose recipe the variants change; variants: name -> (model config overrides,
    training config changes), one factor each; path: the plan and results; combinations: name -> the
    one-factor variants it applies together (measured once the single factors are); recipe: the
    training recipe the variants change (default: the zoo's, which a study's result may replace)."""

    job: str
    variants: dict[str, tuple[dict, dict]]
    path: Path
    combinations: dict[str, tuple[str, ...]] = field(default_factory=dict)
    recipe: zoo.Recipe | None = None

    @property
    def model(self) -> str:
        return self.job.split(",")[0]

    @property
    def names(self) -> list[str]:
        """Every variant: the one-factor ones, then the combinations."""
        return [*self.variants, *self.combinations]

    def changes(self, name: str) -> tuple[dict, dict]:
        """(model config overrides, training config changes) of a variant or a combination."""
        if name in self.variants:
            return self.variants[name]
        overrides, changes = {}, {}
        for part in self.combinations[name]:
            overrides.update(self.variants[part][0])
            changes.update(self.variants[part][1])
        return overrides, changes


STUDIES: dict[str, Study] = {
    "nkf": Study("nkf,all,noise=0,n=1000", {
        "baseline": ({}, {}),
        "grid48": ({"backbone.grid": 48}, {}),
        "width32": ({"backbone.features": 32}, {}),
        "depth4": ({"backbone.unet_channels": [16, 32, 64, 128]}, {}),
        "volume8000": ({}, {"n_volume": 8000}),
        "shapes8": ({}, {"batch_shapes": 8}),
    }, CHECKPOINTS / "factor_study.json"),
    "onet": Study("onet,all,noise=0,n=1000", {
        "baseline": ({}, {}),
        "lr1e-3": ({}, {"lr": 1e-3}),
        "lr2e-3": ({}, {"lr": 2e-3}),
        "volume1024": ({}, {"n_volume": 1024}),
        "shapes8": ({}, {"batch_shapes": 8}),
        "shapes4": ({}, {"batch_shapes": 4}),
    }, CHECKPOINTS / "factor_study_onet.json",
        # the two levers that moved OccNet, together
        {"shapes4+lr1e-3": ("shapes4", "lr1e-3"), "shapes4+lr2e-3": ("shapes4", "lr2e-3")},
        recipe=zoo.ONET_BEFORE_STUDY),
    # NKF's completion fine-tune (Table 2) kept gaining over 12000 steps, its validation IoU noisy
    # (+/-0.02 between validations): does another step size, or a less noisy gradient, adapt it faster?
    "nkf_partial": Study("nkf,all,noise=0,partial,n=1000", {
        "baseline": ({}, {}),
        "lr1e-3": ({}, {"lr": 1e-3}),
        "lr1e-4": ({}, {"lr": 1e-4}),
        "shapes8": ({}, {"batch_shapes": 8}),
    }, CHECKPOINTS / "factor_study_nkf_partial.json"),
}


def variant_configs(study: Study, name: str, data: Path, threads: int, steps: int) -> tuple[Any, TrainConfig]:
    """(model config, TrainConfig) of one variant with ``steps`` steps."""
    overrides, changes = study.changes(name)
    job = zoo.zoo_jobs()[study.job]
    model_config = config_with_overrides(MODELS[study.model].config_type, {**dict(job.overrides), **overrides})
    base = zoo.train_config(job, data, threads, plan=study.recipe)
    config = dataclasses.replace(base, **changes, steps=steps, warmup=max(1, steps // 10),
                                 val_every=max(1, steps // 4), ema=min(base.ema, 1 - 10 / steps))
    return model_config, config


def seconds_per_step(study: Study, name: str, data: Path, threads: int, steps: int = 6) -> float:
    """Least wall seconds of one optimiser step of ``name`` (forward + backward of its shapes)."""
    torch.set_num_threads(threads)
    model_config, config = variant_configs(study, name, data, threads, 100)
    torch.manual_seed(0)
    model = MODELS[study.model].build(model_config)
    optimiser = torch.optim.Adam(model.parameters(), lr=1e-4)
    cache = ShapeCache(Path(config.dataset))
    # every timed step reuses the first step's shapes: a training run soon holds all its shapes in memory,
    # so loading them (which the first step pays for, and which costs as much as a step of 32 OccNet
    # shapes) is not part of a step's price
    names = shape_names(Path(config.dataset), "train", ())[:config.batch_shapes]
    rng = np.random.default_rng(0)
    times = []
    for _ in range(steps + 1):
        start = time.perf_counter()
        optimiser.zero_grad()
        for name in names:
            batch = draw_batch(cache[name], config, rng, torch.device("cpu"))
            loss, _ = loss_of(model, batch, config.l1_weight)
            (loss / config.batch_shapes).backward()
        optimiser.step()
        times.append(time.perf_counter() - start)
    return float(min(times[1:]))  # the least: a busy machine only ever adds time


def run_variant(study: Study, name: str, data: Path, threads: int, steps: int, out: Path) -> dict:
    """Train (or resume, or just read back) one variant in ``out/name``; what the study file keeps of it."""
    model_config, config = variant_configs(study, name, data, threads, steps)
    torch.manual_seed(0)
    final = train(MODELS[study.model].build(model_config), study.model, model_config, config, out / name)
    meta = final["meta"]
    curve = [(int(r["step"]), round(float(r["val_iou"]), 4)) for r in read_history(out / name / "history.csv")
             if r.get("val_iou", "").strip()]
    return {"batch_shapes": config.batch_shapes, "val_iou": round(meta["final_val_iou"], 4), "curve": curve,
            "cpu_hours": round(meta["train_seconds"] * threads / 3600, 3),
            "converged": bool(meta["convergence"]["converged"])}


def table(study: dict, names: list[str]) -> str:
    """Markdown: each variant's budget, validation IoU and its difference from the baseline."""
    done = {n: study["variants"][n] for n in names if "val_iou" in study["variants"].get(n, {})}
    base = done.get("baseline", {}).get("val_iou")
    lines = [f"{study['hours']} CPU hours per variant, planned from a timing of a few steps ({study['threads']} threads)",
             "", "| variant | steps x shapes | s/step (timed) | CPU h of steps | validation IoU (52 shapes) "
             "| vs baseline | converged |", "|---|---|---|---|---|---|---|"]
    for name, v in done.items():
        delta = "" if base is None or name == "baseline" else f"{v['val_iou'] - base:+.4f}"
        lines.append(f"| {name} | {v['steps']} x {v['batch_shapes']} | {v['seconds_per_step']:.2f} | {v['cpu_hours']:.2f} "
                     f"| {v['val_iou']:.4f} | {delta} | {'yes' if v['converged'] else 'no'} |")
    return "\n".join(lines)


# training settings that change what a step computes with, not what it costs
COST_FREE = frozenset({"lr"})


def same_cost_as(study: Study, name: str) -> str:
    """The variant whose timing plans ``name``: the baseline for a variant that changes only a
    cost-free setting (its steps are the baseline's, whatever a busy machine did to a timing), the one
    costly part of a combination whose other parts are cost-free, else itself."""
    if name in study.combinations:
        costly = {same_cost_as(study, part) for part in study.combinations[name]} - {"baseline"}
        if len(costly) > 1:
            return name
        return costly.pop() if costly else "baseline"
    overrides, changes = study.variants[name]
    return "baseline" if not overrides and set(changes) <= COST_FREE else name


@contextlib.contextmanager
def locked(path: Path):
    """Hold an exclusive lock beside ``path`` (processes sharing a study file take turns to update it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path.with_name(path.name + ".lock"), "w") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def read_study(path: Path, hours: float, threads: int) -> dict:
    """The study file at ``path`` (an empty plan for ``hours`` on ``threads`` when there is none).

    Raises ValueError when it was planned for another budget or thread count."""
    study = json.loads(path.read_text()) if path.is_file() else {"hours": hours, "threads": threads, "variants": {}}
    if (study["hours"], study["threads"]) != (hours, threads):
        raise ValueError(f"{path}: planned for {study['hours']} CPU hours on {study['threads']} threads; "
                         "use another --study")
    return study


def update_study(path: Path, hours: float, threads: int, name: str, fields: dict) -> dict:
    """Merge ``fields`` into variant ``name`` of the study file, under its lock; the whole study after."""
    with locked(path):
        study = read_study(path, hours, threads)
        study["variants"].setdefault(name, {}).update(fields)
        write_text_atomic(path, dumps_json(study))
    return study


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", choices=sorted(STUDIES), default="nkf", help="the study: whose recipe to vary")
    parser.add_argument("--hours", type=float, default=0.5, help="CPU hours per variant (threads x wall time)")
    parser.add_argument("--only", help="comma-separated variants (default: all)")
    parser.add_argument("--data", type=Path, default=Path("data"), help="where data/zoo is")
    parser.add_argument("--out", type=Path, default=Path("runs/study"), help="the variants' run folders go in OUT/MODEL")
    parser.add_argument("--study", type=Path, help="plan and results (default: the model's file in checkpoints/)")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args(argv)
    spec = STUDIES[args.model]
    path = args.study or spec.path
    names = [n for n in (args.only.split(",") if args.only else spec.names) if n]
    unknown = sorted(set(names) - set(spec.names))
    if unknown:
        parser.error(f"unknown {args.model} variants {unknown}; known: {', '.join(spec.names)}")
    try:
        with locked(path):
            study = read_study(path, args.hours, args.threads)
    except ValueError as exc:
        parser.error(str(exc))

    for name in names:
        if name not in study["variants"]:
            twin = same_cost_as(spec, name)
            if twin in study["variants"]:
                per_step = study["variants"][twin]["seconds_per_step"]
            else:
                per_step = seconds_per_step(spec, twin, args.data, args.threads)
            steps = max(8, int(args.hours * 3600 / args.threads / per_step))
            study = update_study(path, args.hours, args.threads, name,
                                 {"seconds_per_step": round(per_step, 3), "steps": steps})
            print(f"{name}: {per_step:.2f} s/step -> {steps} steps", flush=True)
    for name in names:
        variant = study["variants"][name]
        if "val_iou" not in variant:
            result = run_variant(spec, name, args.data, args.threads, variant["steps"], args.out / args.model)
            study = update_study(path, args.hours, args.threads, name, result)
            print(f"{name}: validation IoU {result['val_iou']:.4f}", flush=True)
    print("\n" + table(study, [n for n in spec.names if n in study["variants"]]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
