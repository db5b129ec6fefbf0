"""`nkf-bench reproduce`: data, training and evaluation for the paper's experiments, resumably.

Layout under ``out`` (default ``results/<preset>``):

    results.sqlite        every evaluated row (the runner skips rows already stored)
    meshes/               predicted meshes, by experiment / method / category
    models/<job key>/     trained models (``model.pt`` when finished, ``last.pt`` while training)
    plan.json             the experiments, jobs and checkpoints of every call into ``out`` with
                          the same preset and data (each call re-resolves the jobs it needs)
    compute.jsonl         wall-clock seconds of every training and evaluation this folder has seen
    report/               the HTML report (``nkf-bench report``)

Datasets go to ``<data>/<preset>`` (built with the datagen preset of the same
name) and, for the wall-free scene models, ``<data>/<preset>-rooms-nowalls``.
Every stage skips finished work, so rerunning after a kill continues.
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import json
import shlex
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from benchmarks import zoo
from benchmarks.zoo import model_config
from benchmarks.experiments import (ABLATION, ModelJob, Preset, Setting, experiments, finetune_base, jobs,
                                    with_extra_methods)
from benchmarks.methods import CHECKPOINTS, MODELS, origin
from benchmarks.provenance import stored_path
from benchmarks.report import read_plan
from benchmarks.runner import RunConfig, run
from data_gen.dataset import PRESETS as DATA_PRESETS
from data_gen.dataset import ROOM_CATEGORY, build_dataset, wall_free_rooms
from data_gen.files import dumps_json, remove_stale_temporaries, write_text_atomic
from nkf.extraction import ExtractionConfig
from nkf.train import TrainConfig, cpu_seconds, train_seconds, write_spec

Log = Callable[[str], None]


@dataclass(frozen=True)
class Paths:
    """Where a reproduction reads and writes."""

    out: Path
    objects: Path
    nowalls: Path

    @staticmethod
    def of(preset: Preset, out: Path | None, data: Path) -> "Paths":
        out = Path(out) if out else Path("results") / preset.name
        return Paths(out, Path(data) / preset.dataset, Path(data) / f"{preset.dataset}-rooms-nowalls")


def record_compute(paths: Paths, kind: str, what: str, seconds: float, **extra: Any) -> None:
    """Append one line to ``compute.jsonl`` (appends of one short line keep concurrent runs apart)."""
    line = json.dumps({"kind": kind, "what": what, "wall_s": round(seconds, 2), **extra,
                       "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")})
    with open(paths.out / "compute.jsonl", "a") as f:
        f.write(line + "\n")


def checkpoint_summary(path: Path) -> dict[str, Any]:
    """What plan.json says of a checkpoint: where, whether shipped or from the zoo, budget, convergence, curve."""
    meta = torch.load(path, weights_only=True, map_location="cpu")["meta"]
    history = path.with_name("history.csv")
    return {"checkpoint": stored_path(path), "shipped": CHECKPOINTS in path.parents, "zoo": zoo.ZOO in path.parents,
            "fine_tuned": bool(meta["train_config"].get("init")), "steps": meta.get("steps"), "batch_shapes": meta["train_config"].get("batch_shapes", 1),
            "threads": meta["train_config"].get("threads", 1), "train_seconds": train_seconds(path),
            "cpu_seconds": cpu_seconds(path),
            "val_iou": meta.get("val_iou"), "converged": (meta.get("convergence") or {}).get("converged"),
            "history": stored_path(history) if history.is_file() else None}


def ensure_data(preset: Preset, paths: Paths, need_nowalls: bool, log: Log, client: Any = None) -> None:
    """Build (or finish) the datasets the preset needs (on ``client``'s cluster when given)."""
    config = preset.data_config or DATA_PRESETS[preset.dataset]
    summary = build_dataset(paths.objects, config, client=client).check()
    log(f"data {paths.objects}: {summary.built} built, {summary.existing} present")
    if need_nowalls:
        summary = build_dataset(paths.nowalls, wall_free_rooms(config), client=client).check()
        log(f"data {paths.nowalls}: {summary.built} built, {summary.existing} present")


def train_config(job: ModelJob, preset: Preset, paths: Paths, threads: int, init: Path | None = None) -> TrainConfig:
    spec = MODELS[job.model]
    steps = preset.steps[job.model] if init is None else preset.finetune_steps[job.model]
    if job.tag == ABLATION and preset.ablation_steps:
        steps = preset.ablation_steps
    dataset = paths.nowalls if job.walls == "none" else paths.objects
    if outside_dataset(job, preset):
        dataset = zoo.dataset_of(job, paths.objects.parent)
    return TrainConfig(
        dataset=str(dataset), categories=job.categories, n_points=job.n_points, noise=job.noise,
        partial=job.partial, steps=steps, batch_shapes=preset.batch_shapes[job.model], init=str(init or ""),
        lr=preset.lr[job.model], l1_weight=spec.l1_weight if job.l1_weight is None else job.l1_weight,
        val_every=preset.val_every, checkpoint_every=min(50, preset.val_every), threads=threads)


def outside_dataset(job: ModelJob, preset: Preset) -> bool:
    """Whether ``job`` trains on a category the preset's dataset does not build (Table 6's armchairs): such a
    job trains on its zoo dataset instead."""
    built = (preset.data_config or DATA_PRESETS[preset.dataset]).categories
    return bool(set(job.categories) - set(built) - {ROOM_CATEGORY})


def shipped_match(job: ModelJob, preset: Preset) -> Path | None:
    """The checkpoint that stands in for ``job``: its zoo entry, else the legacy shipped one trained as it asks."""
    if not preset.shipped or job.tag:
        return None
    entry = zoo.checkpoint(job)
    if entry is not None:
        return entry
    path = CHECKPOINTS / f"{job.model}.pt"
    if not path.is_file() or job.walls != "random":
        return None
    return path if zoo.matches(path, job) else None


def zoo_data(job: ModelJob, paths: Paths, log: Log) -> None:
    """Build (or finish) the zoo dataset ``job`` trains on, for ``--retrain`` and for a job on a category the
    preset's dataset does not build."""
    summary = zoo.build_data(job, paths.objects.parent)
    log(f"data {summary.out}: {summary.built} built, {summary.existing} present")


def train_job(job: ModelJob, config: TrainConfig, folder: Path, launcher: str = "") -> None:
    """Train ``job`` into ``folder`` (resuming a killed run): in this process, or through ``launcher``.

    launcher: a command prefix that runs a Python module, e.g. ``torchrun --nproc_per_node=4`` or
        ``srun -N2 torchrun --nnodes=2 ...``; it is given ``-m benchmarks.cli train --spec FOLDER/train.json``.
    """
    if not launcher:
        zoo.fit(job, config, folder, job.key, show=False)
        return
    spec = write_spec(folder, job.model, model_config(job), config)
    command = [*shlex.split(launcher), "-m", "benchmarks.cli", "train", "--spec", str(spec.resolve())]
    result = subprocess.run(command)
    if result.returncode != 0 or not (folder / "model.pt").is_file():
        raise RuntimeError(f"{folder.name}: the training launcher failed (exit {result.returncode}): "
                           f"{shlex.join(command)}")


def ensure_model(job: ModelJob, preset: Preset, paths: Paths, threads: int, log: Log, retrain: bool = False,
                 launcher: str = "") -> Path:
    """The checkpoint of ``job``: from the zoo (or shipped), already trained, or trained now (resuming a killed run).

    retrain: train zoo jobs from scratch with the zoo's recipe and data instead of using the zoo's weights.
    launcher: how training runs (:func:`train_job`).
    """
    if retrain and job.key in zoo.zoo_jobs():
        folder = paths.out / "models" / (job.key + ",zoo-recipe")
        if not (folder / "model.pt").is_file():
            base = zoo.parent(job)
            init = None if base is None else ensure_model(base, preset, paths, threads, log, retrain, launcher)
            zoo_data(job, paths, log)
            config = zoo.train_config(job, paths.objects.parent, threads, init)
            log(f"train {folder.name} ({config.steps} steps of {config.batch_shapes} shapes, the zoo recipe"
                f"{f', from {init}' if init else ''})")
            resumed, start = (folder / "last.pt").is_file(), time.perf_counter()
            train_job(job, config, folder, launcher)
            record_compute(paths, "train", folder.name, time.perf_counter() - start, steps=config.steps, resumed=resumed)
        return folder / "model.pt"
    shipped = None if retrain else shipped_match(job, preset)
    if shipped is not None:
        return shipped
    base = finetune_base(job) if preset.finetune_steps else None
    folder = run_folder(job, preset, paths)
    final = folder / "model.pt"
    if final.is_file():
        return final
    init = ensure_model(base, preset, paths, threads, log, retrain, launcher) if base else None
    if outside_dataset(job, preset):
        zoo_data(job, paths, log)
    config = train_config(job, preset, paths, threads, init)
    log(f"train {folder.name} ({config.steps} steps{f' from {init}' if init else ''})")
    resumed = (folder / "last.pt").is_file()
    start = time.perf_counter()
    train_job(job, config, folder, launcher)
    record_compute(paths, "train", folder.name, time.perf_counter() - start, steps=config.steps, resumed=resumed)
    return final


def run_setting(setting: Setting, preset: Preset, paths: Paths, checkpoints: dict[str, Path], log: Log,
                client: Any = None) -> None:
    """Evaluate one setting (rows already shown are skipped; computations another setting stored are shown here too).

    client: a ``distributed.Client``; its workers compute the rows (benchmarks.runner.run)."""
    config = RunConfig(
        dataset=paths.objects, split="test", categories=setting.categories, per_category=setting.per_category,
        entries=setting.entries, checkpoints=checkpoints, input=setting.input,
        extraction=ExtractionConfig(resolution=preset.resolution), experiment=setting.experiment,
        results=paths.out / "results.sqlite", meshes=paths.out / "meshes", metric_samples=preset.metric_samples)
    start = time.perf_counter()
    summary = run(config, client=client)
    if summary.done:
        record_compute(paths, "evaluate", setting.experiment, time.perf_counter() - start, rows=summary.done)
    log(f"{setting.experiment}: {summary.done} new rows, {summary.reused} reused from other tables, "
        f"{summary.skipped} stored, {summary.failed} failed")


def run_folder(job: ModelJob, preset: Preset, paths: Paths) -> Path:
    """Where this results folder trains ``job`` under the preset's budget (',finetuned' when it starts from its base)."""
    base = finetune_base(job) if preset.finetune_steps else None
    return paths.out / "models" / (job.key + (",finetuned" if base else ""))


def trained_model(job: ModelJob, preset: Preset, paths: Paths) -> Path | None:
    """The checkpoint of ``job`` if one exists without training: the zoo's, the shipped one, or a finished run here."""
    found = shipped_match(job, preset)
    if found is not None:
        return found
    final = run_folder(job, preset, paths) / "model.pt"
    return final if final.is_file() else None


def same_run(previous: dict[str, Any], plan: dict[str, Any]) -> bool:
    """Whether the plan an earlier call wrote is of ``plan``'s preset and data (so its rows are this plan's too)."""
    # compared as JSON reads them back: the preset's tuples are lists there
    return bool(previous) and all(json.loads(dumps_json(plan[k])) == previous.get(k) for k in ("preset", "data"))


def carry_over(previous: dict[str, Any], plan: dict[str, Any]) -> dict[str, Any]:
    """``plan`` (a call's fresh plan, no jobs resolved yet) with what an earlier call into the same folder recorded.

    The rows of earlier calls stay in results.sqlite, so the report needs their models' provenance and
    convergence too: their experiments, needs, resolved jobs and untrained jobs are kept, except the jobs
    ``plan`` needs, which this call resolves again. A previous plan of another preset or data is dropped.
    """
    if not same_run(previous, plan):
        return plan
    needed = plan["needed"]
    return {**plan, "experiments": [*(e for e in previous["experiments"] if e not in plan["experiments"]),
                                    *plan["experiments"]],
            "needed": {**previous.get("needed", {}), **needed},
            "jobs": {k: v for k, v in previous.get("jobs", {}).items() if k not in needed},
            "extra_methods": {**previous.get("extra_methods", {}), **plan.get("extra_methods", {})},
            "untrained": [k for k in previous.get("untrained", []) if k not in needed]}


def reproduce(names: tuple[str, ...] | None, preset: Preset, paths: Paths, threads: int = 2,
              log: Log = print, retrain: bool = False, trained_only: bool = False,
              extra_methods: tuple[str, ...] = (), client: Any = None, train_launcher: str = "") -> dict[str, Any]:
    """Data, models and rows for the experiments ``names`` (default all); returns the plan written.

    client: a ``distributed.Client`` (data_gen.cluster.connect): its workers build the data and
        compute the rows; this process alone writes the store and the plan.
    train_launcher: a command prefix that trains each model (:func:`train_job`), e.g. on a Slurm cluster.

    retrain: train the zoo's jobs from scratch with its recipe (see :func:`ensure_model`).
    trained_only: train nothing; methods whose model is not trained yet are left out of the tables
        (and listed in the plan's ``untrained``).
    extra_methods: registered methods (e.g. a user's, benchmarks.methods.resolve) evaluated beside the
        paper's in every setting but the ablation's; the plan keeps them for the report.
    """
    exps = with_extra_methods(experiments(preset, names), extra_methods)
    needed = jobs(exps)
    plan_jobs = {j.key: {"model": j.model, "overrides": dict(j.overrides), "categories": j.categories,
                         "noise": j.noise, "partial": j.partial, "points": j.n_points, "walls": j.walls}
                 for j in needed}
    paths.out.mkdir(parents=True, exist_ok=True)
    # what a killed call left half-written (plan, report, meshes, checkpoints) is never read, only removed
    remove_stale_temporaries(paths.out, recursive=True)
    ensure_data(preset, paths, any(j.walls == "none" for j in needed), log, client)
    checkpoints: dict[str, Path] = {}
    plan = {"preset": dataclasses.asdict(preset), "experiments": [e.name for e in exps],
            "data": {"objects": str(paths.objects), "rooms_without_walls": str(paths.nowalls)}, "jobs": {},
            "needed": plan_jobs, "untrained": [],
            "extra_methods": {n: origin(n) for n in extra_methods}}
    previous = read_plan(paths.out / "plan.json")
    # a model an earlier call trained here and whose file is gone (a fresh clone of a bundle): its rows stay
    # in the store, and shown, so --trained-only keeps its record instead of listing it as never trained
    earlier = previous.get("jobs", {}) if same_run(previous, plan) else {}
    plan = carry_over(previous, plan)

    def write_plan() -> None:
        write_text_atomic(paths.out / "plan.json", dumps_json(plan))

    # setting by setting: train what it needs, then evaluate it, so a partial run has finished tables
    for exp in exps:
        for setting in exp.settings:
            for entry in setting.entries:
                job = entry.job
                if job is None or job.key in checkpoints or job.key in plan["untrained"] or job.key in plan["jobs"]:
                    continue
                path = (trained_model(job, preset, paths) if trained_only
                        else ensure_model(job, preset, paths, threads, log, retrain, train_launcher))
                if path is None and job.key in earlier:
                    log(f"{job.key}: its model is not here; its stored rows and their record kept (--trained-only)")
                    plan["jobs"][job.key] = earlier[job.key]  # no new rows are computed with it
                    continue
                if path is None:
                    log(f"{job.key}: not trained yet, left out (--trained-only)")
                    plan["untrained"].append(job.key)
                    continue
                checkpoints[job.key] = path
                plan["jobs"][job.key] = checkpoint_summary(path)
                write_plan()
            ready = tuple(e for e in setting.entries if e.job is None or e.job.key in checkpoints)
            run_setting(dataclasses.replace(setting, entries=ready), preset, paths, checkpoints, log, client)
    write_plan()
    return plan

