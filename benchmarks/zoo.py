"""The model zoo: one training recipe per model, and the checkpoints it gave for the paper's jobs.

The zoo's jobs are the models the `quick` experiments need (Tables 1-4 and 6, Fig. 9's 1k
models and NKF's per-density ones, the weighted table).  Each is trained from scratch on the
``zoo`` dataset (the quick splits with 100 training shapes per category; OccNet's all-category
jobs on ``zoo-200``, twice those) with its model's :class:`Recipe`: several shapes per step, a
linear warm-up, a cosine decay and EMA weights, validated on 52 shapes.
A job that differs from its model's all-category noise-free job only
in the inputs it sees (noise, partial clouds, density) or in learned point weights fine-tunes
that job's zoo weights with the shorter :data:`FINETUNE` recipe (its parent, :func:`parent`);
jobs on other categories or on scenes train from scratch, so that no weights they start from
saw their test categories.
A finished entry lives in ``checkpoints/zoo/<job key>/``:

    model.pt       the weights (EMA) and their configs, as every trainer run writes them
    history.csv    the run's curve; curves.png plots it, validation IoU also against CPU hours
    entry.json     the command, steps, CPU hours, sha256 of model.pt and the convergence verdict
                   (a fine-tune's also names its parent and the sha256 of the weights it started from)

``nkf-bench zoo train KEY`` trains (or resumes) a job into ``runs/zoo/KEY``;
``nkf-bench zoo publish KEY`` copies a finished run into the zoo; ``nkf-bench zoo list``
prints every job with its state.  ``reproduce`` uses a zoo entry for its job when the
entry's meta matches the job, and ``reproduce --retrain`` trains the same recipe from scratch.
NKF's per-density Fig. 9 models are fine-tunes of NKF-1k at each density, so that the sweep's claim
compares two converged models.  The Table 5 ablation and the baselines' per-density models are not
in the zoo: they stay shorter, equal-budget runs, and the report labels them so.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from benchmarks.experiments import ABLATION, PRESETS, ModelJob, experiments, finetune_base, jobs
from benchmarks.methods import CHECKPOINTS, MODELS
from data_gen.dataset import PRESETS as DATA_PRESETS
from data_gen.dataset import ROOM_CATEGORY, BuildSummary, build_dataset, wall_free_rooms
from data_gen.files import dumps_json, write_text_atomic
from nkf import parallel
from nkf.learned import config_from_dict, config_with_overrides
from nkf.train import TIMING, TrainConfig, cpu_seconds, read_history, train

ZOO = CHECKPOINTS / "zoo"
# runs stopped before their last step, committed so that another machine continues them
IN_PROGRESS = CHECKPOINTS / "zoo-runs"
DATASET = "zoo"  # the datagen preset (data_gen.dataset.PRESETS) of a recipe that names no other
DATASET_200 = "zoo-200"  # the same categories with twice the training shapes (OccNet trains there)
DATASET_CHAIRS = "zoo-chairs"  # 1300 training chairs: the zoo's shape count, of one category
DATASET_ARMCHAIRS = "zoo-chairs-armchairs"  # 650 chairs and 650 upholstered armchairs
ENTRY = "entry.json"


@dataclass(frozen=True)
class Recipe:
    """How the zoo trains one model: budget, shapes per step, peak step size, warm-up, EMA decay, validation
    cadence, volume points per shape and the datagen preset of its training shapes (``subset_dataset``: the
    preset of its jobs on some of the object categories, where it differs).
    val_shapes: validation shapes per category (4: 52 over the 13 object categories; scene jobs take
    ROOM_VAL_SHAPES)."""

    steps: int
    batch_shapes: int
    lr: float
    warmup: int
    ema: float
    val_every: int
    n_volume: int = 4000
    dataset: str = DATASET
    val_shapes: int = 4
    subset_dataset: str | None = None


# The EMA starts from the first step's weights with no bias correction, so its decay must leave them a
# negligible share by the end: 0.995^1500, 0.998^4000 and 0.9995^24000 are all below 1e-3.
RECIPES: dict[str, Recipe] = {
    "nkf": Recipe(steps=1500, batch_shapes=4, lr=1e-3, warmup=150, ema=0.995, val_every=250),
    "conv_onet": Recipe(steps=4000, batch_shapes=8, lr=1e-3, warmup=200, ema=0.998, val_every=500),
    "conv_onet_pm": Recipe(steps=4000, batch_shapes=8, lr=1e-3, warmup=200, ema=0.998, val_every=500),
    # OccNet: many small steps at a large step size (benchmarks.factor_study, checkpoints/README.md); the
    # recipe it replaced, 4000 steps of 32 shapes at 5e-4, was step-limited (ONET_BEFORE_STUDY). On the
    # zoo's 100 shapes per category its training loss kept falling while validation flattened, so it
    # trains on twice the shapes; but on 6 categories twice the shapes scored lower (validation IoU 0.662
    # against 0.679), so its 6-category job keeps the zoo's. Over 24000 steps both jobs gained more than
    # 0.005 in the last quarter (all: +0.018, 6 categories: +0.017), so they train for 48000 (0.756 and 0.695).
    "onet": Recipe(steps=48000, batch_shapes=4, lr=2e-3, warmup=1000, ema=0.9995, val_every=2000, n_volume=2048,
                   dataset=DATASET_200, subset_dataset=DATASET),
    # LIG: over 3000 steps it gained +0.044 in the last quarter (0.715 at 2000, 0.759 at 3000), so 6000 (0.819,
    # +0.0057). Over 12000 its encoder's validation IoU converged (0.852, +0.0039), but its test-time fits, what
    # reconstruction measures, got worse (Table 3's unseen shapes: 0.674 against 0.752), so it stays at 6000.
    "lig": Recipe(steps=6000, batch_shapes=8, lr=1e-3, warmup=200, ema=0.997, val_every=500),  # 0.997^6000 < 1e-3
}

# OccNet's first zoo recipe, the published one: what its factor study varies
ONET_BEFORE_STUDY = Recipe(steps=4000, batch_shapes=32, lr=5e-4, warmup=200, ema=0.998, val_every=500, n_volume=2048)

# Fine-tunes start from converged weights: a lower peak step size, a short warm-up and a faster EMA
# (0.98^400, 0.993^1000 and 0.998^4000 also leave the starting weights below 1e-3 by the end).
FINETUNE: dict[str, Recipe] = {
    "nkf": Recipe(steps=400, batch_shapes=4, lr=3e-4, warmup=40, ema=0.98, val_every=100),
    "conv_onet": Recipe(steps=1000, batch_shapes=8, lr=3e-4, warmup=50, ema=0.993, val_every=250),
    "conv_onet_pm": Recipe(steps=1000, batch_shapes=8, lr=3e-4, warmup=50, ema=0.993, val_every=250),
    "onet": Recipe(steps=4000, batch_shapes=4, lr=5e-4, warmup=200, ema=0.998, val_every=1000, n_volume=2048,
                   dataset=DATASET_200),
}


def zoo_jobs() -> dict[str, ModelJob]:
    """Every job of the zoo by key: what the quick experiments train, less the ablation and the baselines'
    per-density models (NKF's are in: Fig. 9's claim compares them with NKF-1k, so both must converge)."""
    quick = PRESETS["quick"]
    per_density = {j.key for j in jobs(experiments(quick, ("fig9",))) if j.n_points != 1000 and j.model != "nkf"}
    return {j.key: j for j in jobs(experiments(quick)) if j.tag != ABLATION and j.key not in per_density}


def parent(job: ModelJob) -> ModelJob | None:
    """The zoo job whose weights ``job`` fine-tunes, or None when it trains from scratch."""
    return finetune_base(job)


# a scene model validates on 50 rooms, as an object model on 52 shapes (the zoo dataset builds 50)
ROOM_VAL_SHAPES = 50

# Table 6: a from-scratch job on one object category trains on that category's own dataset, as many
# training shapes as the all-category zoo holds, and validates on 50 of them. Trained on the zoo's 100
# chairs (validated on 4) the chairs-only NKF dropped 0.151 on the other categories, and its drop grew as
# it trained (it specialised to them). With the same budget on 1300 chairs only the categories differ: it
# still drops 0.157, so the drop is not the set's size.
# The chairs-only model calls the deep insides of solids outside (benchmarks.interior_study): no procedural
# chair has one. So a second chairs model trains with upholstered armchairs among its chairs, as ShapeNet's.
CATEGORY_DATASETS = {("chair",): DATASET_CHAIRS, ("chair", "armchair"): DATASET_ARMCHAIRS}
CATEGORY_VAL_SHAPES = 50  # in all, shared out over the job's categories

# Completion is the harder change of inputs, so partial jobs fine-tune for longer, by model. NKF's 400-step
# fine-tune on partial clouds was still gaining (+0.011 validation IoU in its last quarter, 0.484 -> 0.494),
# and at 1500 steps both were (NKF +0.018, Conv-OccNet +0.013). Conv-OccNet converged over 3000 steps;
# NKF reached 0.591 there, still gaining +0.025, while one NKF fine-tune per category over the same 3000
# steps drew level with Conv-OccNet (airplane 0.744, rifle 0.709; benchmarks.percat_study): the
# all-category run sees each category 1/13 as often, so NKF's runs for 12000.
PARTIAL_FINETUNE: dict[str, Recipe] = {
    "conv_onet": dataclasses.replace(FINETUNE["conv_onet"], steps=3000, val_every=250),
    "nkf": dataclasses.replace(FINETUNE["nkf"], steps=12000, val_every=500),
}


# Retrains under a changed recipe, by job key, while they run (over as many sessions as they need):
# `zoo train KEY` follows this recipe and `zoo publish KEY` takes its run, while the entry published under
# the job's current recipe (:func:`recipe`) keeps serving reproduce. Publishing the retrain replaces that
# entry; fold its recipe into RECIPES / FINETUNE / PARTIAL_FINETUNE then, and drop it here (tests/test_zoo.py checks).
RETRAINS: dict[str, Recipe] = {
    # NKF's completion fine-tune gained +0.016 in the last quarter of its 12000 steps; at a fixed budget
    # neither another step size nor more shapes per step beat its recipe (factor_study nkf_partial), so
    # the same recipe over twice the steps
    "nkf,all,noise=0,partial,n=1000": dataclasses.replace(PARTIAL_FINETUNE["nkf"], steps=24000, val_every=1000),
}


def recipe(job: ModelJob) -> Recipe:
    """The zoo's recipe of ``job``: its model's, or its model's fine-tune when it has a parent."""
    if parent(job) is None:
        plan = RECIPES[job.model]
        scene = job.categories == (ROOM_CATEGORY,)
        if scene:
            plan = dataclasses.replace(plan, val_shapes=ROOM_VAL_SHAPES)
        elif job.categories in CATEGORY_DATASETS:
            plan = dataclasses.replace(plan, dataset=CATEGORY_DATASETS[job.categories],
                                       val_shapes=CATEGORY_VAL_SHAPES // len(job.categories))
        elif job.categories and plan.subset_dataset:  # on some of the object categories
            plan = dataclasses.replace(plan, dataset=plan.subset_dataset)
        return plan
    return PARTIAL_FINETUNE[job.model] if job.partial else FINETUNE[job.model]


def training_recipe(job: ModelJob) -> Recipe:
    """The recipe ``zoo train`` follows for ``job``: its retrain's (:data:`RETRAINS`), else :func:`recipe`."""
    return RETRAINS.get(job.key) or recipe(job)


def dataset_of(job: ModelJob, data: Path, plan: Recipe | None = None) -> Path:
    """The zoo dataset a job trains on: its recipe's preset, or ``plan``'s (wall-free scene models: the
    rooms rebuilt without walls)."""
    preset = (plan or recipe(job)).dataset
    return Path(data) / (f"{preset}-rooms-nowalls" if job.walls == "none" else preset)


def build_data(job: ModelJob, data: Path, plan: Recipe | None = None) -> BuildSummary:
    """Build (or finish) the zoo dataset ``job`` trains on under ``data`` (``plan``'s when given, e.g. its
    retrain's, else its recipe's); what was built (``out``: its path).

    Raises RuntimeError if a shape failed to build.
    """
    plan = plan or recipe(job)
    target, config = dataset_of(job, data, plan), DATA_PRESETS[plan.dataset]
    return build_dataset(target, wall_free_rooms(config) if job.walls == "none" else config).check()


def train_config(job: ModelJob, data: Path, threads: int = 2, init: Path | None = None,
                 plan: Recipe | None = None) -> TrainConfig:
    """The zoo's TrainConfig of ``job``: its inputs, its recipe, a cosine schedule.

    init: the weights a fine-tune starts from (default: its parent's zoo entry).
    plan: another recipe for the job's inputs (default: the zoo's, :func:`recipe`).
    """
    spec, base, plan = MODELS[job.model], parent(job), plan or recipe(job)
    if base is not None and init is None:
        init = entry_path(base.key)
    return TrainConfig(
        dataset=str(dataset_of(job, data, plan)), categories=job.categories, n_points=job.n_points, noise=job.noise,
        partial=job.partial, steps=plan.steps, batch_shapes=plan.batch_shapes, lr=plan.lr,
        schedule="cosine", warmup=plan.warmup, ema=plan.ema, n_volume=plan.n_volume,
        l1_weight=spec.l1_weight if job.l1_weight is None else job.l1_weight, val_every=plan.val_every,
        val_shapes=plan.val_shapes, threads=threads, init="" if base is None else str(init))


def model_config(job: ModelJob) -> Any:
    return config_with_overrides(MODELS[job.model].config_type, dict(job.overrides))


def fit(job: ModelJob, config: TrainConfig, run: Path, desc: str, show: bool = True) -> dict[str, Any]:
    """Train ``job``'s model as ``config`` asks into ``run`` (resuming a killed run), seeded as every zoo run;
    rank 0 shows a progress bar named ``desc`` unless ``show`` is off.  Returns the final checkpoint dict."""
    from tqdm import tqdm

    torch.manual_seed(0)
    settings = model_config(job)

    def bar(steps, total, start):
        return tqdm(steps, total=total, initial=start, desc=desc, unit="step", disable=not show)

    main = parallel.launched().main
    return train(MODELS[job.model].build(settings), job.model, settings, config, run, bar if main else None)


def command(key: str) -> str:
    return f"nkf-bench zoo train '{key}'"


def matches(path: Path, job: ModelJob, recipe_only: bool = False, plan: Recipe | None = None) -> bool:
    """Whether the checkpoint at ``path`` was trained as ``job`` asks (model, config, inputs, L1 weight).

    recipe_only: also require the zoo recipe's training settings (for zoo entries): ``plan``'s when given,
    else the job's current recipe (:func:`recipe`).
    """
    meta = torch.load(path, weights_only=True, map_location="cpu")["meta"]
    stored = meta["train_config"]
    wanted = dataclasses.asdict(train_config(job, Path("data"), plan=plan))
    spec = MODELS[job.model]
    same = (meta["model"] == job.model
            # fields added after the checkpoint was written take their defaults, as when it is loaded
            and config_from_dict(spec.config_type, meta["model_config"]) == model_config(job)
            and tuple(stored["categories"]) == job.categories and stored["noise"] == job.noise
            and stored["partial"] == job.partial and stored["n_points"] == job.n_points
            and stored["l1_weight"] == wanted["l1_weight"])
    if same and recipe_only:
        keys = ("steps", "batch_shapes", "lr", "schedule", "warmup", "ema", "n_volume", "seed")
        # the dataset by its folder's name (the recipe's preset), wherever --data put it
        same = all(stored.get(k) == wanted[k] for k in keys) and Path(stored["dataset"]).name == Path(wanted["dataset"]).name
    return same


def take_over(key: str, run: Path) -> bool:
    """Start ``run`` from the committed run in progress of ``key`` (IN_PROGRESS/key) when ``run`` has none yet."""
    source = IN_PROGRESS / key
    if (Path(run) / "last.pt").is_file() or not (source / "last.pt").is_file():
        return False
    Path(run).mkdir(parents=True, exist_ok=True)
    for name in ("last.pt", "best.pt", "history.csv", "curves.png"):
        if (source / name).is_file():
            shutil.copyfile(source / name, Path(run) / name)
    return True


def in_progress(key: str) -> dict[str, Any] | None:
    """How far the committed run in progress of ``key`` (IN_PROGRESS/key) got, from its history.csv.

    Returns {"step": its last step, "val_step", "val_iou": its last validation, "best_step", "best_iou": its
    best (all None before the first validation)}, or None when no run of ``key`` is committed.
    """
    history = IN_PROGRESS / key / "history.csv"
    if not history.is_file():
        return None
    rows = read_history(history)
    validated = [(int(r["step"]), float(r["val_iou"])) for r in rows if r.get("val_iou")]
    last = validated[-1] if validated else (None, None)
    best = max(validated, key=lambda v: v[1]) if validated else (None, None)  # the first of equal bests
    return {"step": int(rows[-1]["step"]) if rows else 0, "val_step": last[0], "val_iou": last[1],
            "best_step": best[0], "best_iou": best[1]}


def state(job: ModelJob, entry: dict[str, Any] | None) -> str:
    """One line on where zoo job ``job`` stands: its published ``entry`` (stale when it no longer
    matches the job's recipe or its parent's weights), and its committed run in progress."""
    parts, current = [], entry is not None and checkpoint(job) is not None
    if entry is not None:
        converged = (entry.get("convergence") or {}).get("converged")
        parts.append(("published" if current else
                      "stale (an earlier recipe or parent; reproduce does not use it)")
                     + f": {entry['steps']} steps, {entry['cpu_hours']:.2f} CPU h, validation IoU "
                     f"{entry['val_iou']:.3f}, {'converged' if converged else 'not converged'}")
    run = in_progress(job.key)
    steps = training_recipe(job).steps
    if run is not None and run["step"] >= steps:  # its model.pt is one `zoo train` away (on the best weights)
        parts.append(f"{'retrain ' if current else 'run '}finished, not published: {steps} steps" + (
            "" if run["best_iou"] is None else f", best validation IoU {run['best_iou']:.3f} at step {run['best_step']}"))
    elif run is not None:  # beside a current entry, a run in progress is its retrain
        parts.append(f"{'retrain ' if current else ''}in progress: step {run['step']} of {steps}" + (
            "" if run["val_iou"] is None else f", validation IoU {run['val_iou']:.3f} at step {run['val_step']}"))
    if job.key in RETRAINS and run is None:
        parts.append(f"retrain to {steps} steps not started")
    return "; ".join(parts) or "not trained"


def listing_line(job: ModelJob, entry: dict[str, Any] | None) -> str:
    """The line ``zoo list`` prints for ``job``: its key, steps x shapes per step, the parent it fine-tunes,
    the dataset folder it trains on (under ``--data``; ``zoo train`` builds it when missing) and its
    :func:`state`."""
    plan, base = training_recipe(job), parent(job)
    start = "" if base is None else f" from {base.key}"
    return (f"{job.key:45s} {plan.steps} x {plan.batch_shapes} shapes{start} on {dataset_of(job, Path(), plan)}  "
            f"{state(job, entry)}")


def entry_path(key: str) -> Path:
    return ZOO / key / "model.pt"


def checkpoint(job: ModelJob) -> Path | None:
    """The zoo's checkpoint of ``job``, if the zoo has one trained as the job and recipe ask.

    A fine-tune counts only while it started from its parent's current zoo weights. The entry of a job in
    :data:`RETRAINS` counts under either recipe: the one it was published under, or its retrain's.
    """
    path = entry_path(job.key)
    plans = [recipe(job)] + ([RETRAINS[job.key]] if job.key in RETRAINS else [])
    if not path.is_file() or not any(matches(path, job, recipe_only=True, plan=p) for p in plans):
        return None
    base = parent(job)
    if base is None:
        return path
    start = checkpoint(base)
    started = torch.load(path, weights_only=True, map_location="cpu")["meta"].get("init_sha256")
    return path if start is not None and started == sha256(start) else None


def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def publish(key: str, run: Path) -> dict[str, Any]:
    """Copy a finished run of zoo job ``key`` (``run/model.pt`` and its curve) into the zoo; returns its entry."""
    job = zoo_jobs()[key]
    model = Path(run) / "model.pt"
    if not model.is_file():
        raise FileNotFoundError(f"{run}: no model.pt (the run has not finished)")
    if not matches(model, job, recipe_only=True, plan=training_recipe(job)):
        raise ValueError(f"{model}: not trained as zoo job {key!r} with its recipe")
    meta = torch.load(model, weights_only=True, map_location="cpu")["meta"]
    base = parent(job)
    if base is not None and (checkpoint(base) is None or meta.get("init_sha256") != sha256(entry_path(base.key))):
        raise ValueError(f"{model}: a fine-tune of {base.key!r} that did not start from its zoo weights "
                         f"(publish {base.key!r} first, then train {key!r} again)")
    folder = ZOO / key
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("model.pt", "history.csv", "curves.png", TIMING):
        if (Path(run) / name).is_file():
            shutil.copyfile(Path(run) / name, folder / name)
    cpu = cpu_seconds(folder / "model.pt")
    threads = meta["train_config"]["threads"]
    entry = {"job": key, "command": command(key), "steps": meta["steps"], "shapes_per_step": meta["train_config"]["batch_shapes"],
             "cpu_hours": None if cpu is None else cpu / 3600, "threads": threads,
             "sha256": sha256(folder / "model.pt"), "val_iou": meta.get("val_iou"),
             "selected_step": meta.get("selected_step"), "convergence": meta.get("convergence"),
             **({} if base is None else {"parent": base.key, "init_sha256": meta["init_sha256"]})}
    write_text_atomic(folder / ENTRY, dumps_json(entry))
    return entry


def entries() -> dict[str, dict[str, Any]]:
    """The published entries by job key."""
    return {p.parent.name: json.loads(p.read_text()) for p in sorted(ZOO.glob(f"*/{ENTRY}"))}
