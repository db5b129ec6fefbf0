"""Per-category completion: what Table 2's one-model-for-all-categories deviation costs, a category at a time.

    torchrun --nproc_per_node=2 -m benchmarks.percat_study train airplane [--data data] [--runs runs/percat]
    python -m benchmarks.percat_study score airplane [--data data] [--runs runs/percat] [--workers 2]

The paper trains one completion model per category; the zoo trains one for all 13 (a declared deviation).
``train`` builds a dataset of one category alone (:data:`SHAPES`: 400 training shapes, 50 validation ones)
into ``DATA/percat-<category>`` and fine-tunes both completion entries of the zoo on it, NKF's and
Conv-OccNet's, each with its model's zoo fine-tune recipe over :data:`RECIPES`' steps, into
``RUNS/<model>-<category>`` (a killed run resumes; a finished one is kept).  ``score`` scores the zoo's
entries and the fine-tunes on the same partial validation clouds (``RUNS/<category>.sqlite``; finished
rows are kept), copies each fine-tune's weights and curve to ``checkpoints/percat/<model>-<category>/``,
and records the category in :data:`STUDY` (committed; the report shows it under Table 2): each model's
IoU, the paired gap NKF - Conv-OccNet under both protocols and the change of that gap, with 95 % bootstrap
intervals, and each fine-tune's steps, CPU hours, sha256 and convergence.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as dt
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from benchmarks import zoo
from benchmarks.claims import Cell, Comparison, measure
from benchmarks.experiments import Entry, ModelJob
from benchmarks.methods import CHECKPOINTS
from benchmarks.store import ResultRow
from benchmarks.summary import MIN_SHAPES, bootstrap_interval, class_weights, stat, weighted_means
from data_gen.dataset import SHAPENET_CATEGORIES, DatasetConfig, SplitCounts, build_dataset
from data_gen.files import dumps_json, read_json, write_text_atomic
from nkf.train import TIMING, TrainConfig, cpu_seconds

STUDY = CHECKPOINTS / "percat_completion.json"
COPIES = CHECKPOINTS / "percat"
STUDIED = ("nkf", "conv_onet")  # Table 2's two learned methods; the gap is the first's IoU less the second's
SHAPES = SplitCounts(train=400, val=50, test=1)  # a split may not be empty; the study reads the validation split
VAL_SHAPES = 50  # validation shapes of the training curve (all of the category's)
# Each model's zoo fine-tune recipe over more steps: on airplanes NKF was still gaining at 1000 and 1500 steps
# (+0.035 in the last third of 1500), Conv-OccNet was flat after 750 of its 1000.
RECIPES: dict[str, zoo.Recipe] = {
    "nkf": dataclasses.replace(zoo.FINETUNE["nkf"], steps=3000, val_every=500, val_shapes=VAL_SHAPES),
    "conv_onet": dataclasses.replace(zoo.FINETUNE["conv_onet"], steps=1000, val_every=250, val_shapes=VAL_SHAPES),
}
ALL, ONE = "all", "one"  # the two protocols: the zoo's all-category model, a model fine-tuned on the category


def completion_job(model: str) -> ModelJob:
    """The zoo's all-category completion job of ``model`` (the one Table 2 uses)."""
    found = [j for j in zoo.zoo_jobs().values() if j.model == model and j.partial and not j.categories]
    if len(found) != 1:
        raise LookupError(f"the zoo has {len(found)} all-category completion jobs of {model!r}, expected 1")
    return found[0]


def dataset_folder(data: Path, category: str) -> Path:
    return Path(data) / f"percat-{category}"


def dataset_config(category: str) -> DatasetConfig:
    """The study's dataset of ``category`` alone (the zoo's generator settings, :data:`SHAPES` per split)."""
    if category not in SHAPENET_CATEGORIES:
        raise ValueError(f"{category!r} is not a procedural category (known: {', '.join(SHAPENET_CATEGORIES)})")
    return DatasetConfig(categories=(category,), objects=SHAPES)


def run_folder(runs: Path, model: str, category: str) -> Path:
    return Path(runs) / f"{model}-{category}"


def train_config(model: str, category: str, data: Path, threads: int = 1) -> TrainConfig:
    """The fine-tune of ``model``'s completion entry on ``category``: the zoo's fine-tune recipe and inputs
    of the completion job (partial clouds), :data:`RECIPES`' budget, the category's dataset alone."""
    job = completion_job(model)
    config = zoo.train_config(job, data, threads, init=zoo.entry_path(job.key), plan=RECIPES[model])
    return dataclasses.replace(config, dataset=str(dataset_folder(data, category)), categories=(category,))


def finished(run: Path, config: TrainConfig) -> bool:
    """Whether ``run`` holds a finished fine-tune as ``config`` asks: its steps, on its category, from the
    weights ``config.init`` holds now (a run started by hand with the same settings counts)."""
    path = Path(run) / "model.pt"
    if not path.is_file():
        return False
    meta = torch.load(path, weights_only=True, map_location="cpu")["meta"]
    stored = meta["train_config"]
    return (meta["steps"] == config.steps and tuple(stored["categories"]) == config.categories
            and stored["partial"] == config.partial and Path(stored["dataset"]).name == Path(config.dataset).name
            and all(stored[k] == getattr(config, k) for k in ("batch_shapes", "lr", "warmup", "ema", "schedule"))
            and meta.get("init_sha256") == zoo.sha256(Path(config.init)))


def train(category: str, data: Path, runs: Path, threads: int = 1, progress: bool = True,
          models: Sequence[str] = STUDIED) -> list[Path]:
    """Build the category's dataset (what is missing of it) and fine-tune each of ``models`` that has no
    finished run, in that order; under torchrun the ranks share each step.  Returns the run folders."""
    from nkf import parallel
    from nkf.device import resolve_device

    configs = {m: train_config(m, category, data, threads) for m in models}

    def prepare() -> None:
        built = build_dataset(dataset_folder(data, category), dataset_config(category)).check()
        if built.built:
            print(f"{built.out}: {built.built} shapes built, {built.existing} present")

    parallel.main_first(resolve_device(next(iter(configs.values())).device), prepare)
    folders = []
    for model, config in configs.items():
        run = run_folder(runs, model, category)
        folders.append(run)
        if not finished(run, config):
            zoo.fit(completion_job(model), config, run, f"{model}-{category}", show=progress)
    return folders


def labels(category: str) -> dict[tuple[str, str], str]:
    """The stored method label of each (model, protocol)."""
    return {(m, p): f"{m}·{'all categories' if p == ALL else category}" for m in STUDIED for p in (ALL, ONE)}


def score(category: str, data: Path, runs: Path, workers: int = 2, shapes: int | None = None) -> dict[str, Any]:
    """Score the zoo's completion entries and the category's fine-tunes on its validation clouds (the first
    ``shapes``; default all), copy the fine-tunes to :data:`COPIES` and record the category in :data:`STUDY`;
    returns its record."""
    from benchmarks.runner import RunConfig, list_cases, run
    from benchmarks.store import ResultStore
    from data_gen import cluster
    from data_gen.inputs import InputSpec

    weights = {}
    for model in STUDIED:
        folder, config = run_folder(runs, model, category), train_config(model, category, data)
        if not finished(folder, config):
            raise FileNotFoundError(f"{folder}: no finished fine-tune of {config.steps} steps from the zoo's "
                                    f"completion entry (run `benchmarks.percat_study train {category}` first)")
        weights[(model, ALL)], weights[(model, ONE)] = Path(config.init), folder / "model.pt"
    names = labels(category)
    entries = tuple(Entry(names[k], k[0], overrides=(("checkpoint", str(w)),)) for k, w in weights.items())
    results = Path(runs) / f"{category}.sqlite"
    config = RunConfig(dataset=dataset_folder(data, category), split="val", categories=(category,), per_category=shapes,
                       entries=entries, input=InputSpec(partial=True), experiment=f"percat/{category}", results=results,
                       meshes=Path(runs) / "meshes")
    with cluster.connect(cluster.Cluster(workers=workers if workers > 1 else 0)) as client:
        summary = run(config, client=client)
    if summary.failures:
        print(f"{len(summary.failures)} reconstructions failed (they count with empty scores); first: "
              f"{summary.failures[0]}", file=sys.stderr)
    with ResultStore(results) as store:
        rows = store.rows(experiment=config.experiment)
    scored = {(c.category, c.shape_id) for c in list_cases(config.dataset, config.split, config.categories, shapes)}
    record = summarise(category, [r for r in rows if (r.category, r.shape_id) in scored])
    record["fine_tunes"] = {m: copy_fine_tune(run_folder(runs, m, category), m, category) for m in STUDIED}
    record["recorded"] = dt.date.today().isoformat()
    record_category(record)
    return record


def copy_fine_tune(run: Path, model: str, category: str) -> dict[str, Any]:
    """Copy a finished fine-tune's weights and curve to ``COPIES/<model>-<category>``; what it took."""
    target = COPIES / f"{model}-{category}"
    target.mkdir(parents=True, exist_ok=True)
    for name in ("model.pt", "history.csv", "curves.png", TIMING):
        if (Path(run) / name).is_file():
            shutil.copyfile(Path(run) / name, target / name)
    meta = torch.load(target / "model.pt", weights_only=True, map_location="cpu")["meta"]
    cpu = cpu_seconds(target / "model.pt")
    return {"steps": meta["steps"], "shapes_per_step": meta["train_config"]["batch_shapes"],
            "cpu_hours": None if cpu is None else cpu / 3600, "val_iou": meta.get("val_iou"),
            "convergence": meta.get("convergence"), "sha256": zoo.sha256(target / "model.pt"),
            "init_sha256": meta.get("init_sha256")}


def summarise(category: str, rows: Sequence[ResultRow], seed: int = 0) -> dict[str, Any]:
    """The study's numbers for one category from its scored ``rows`` (labels as :func:`labels` names them):

    iou: {model: {protocol: class-mean IoU}}, on the shapes all four models share (n: how many);
    gap: {protocol: {value, low, high}}, the paired NKF - Conv-OccNet IoU gap with its 95 % interval (None
    below MIN_SHAPES shapes); change: the gap's change from the all-category to the per-category protocol,
    paired over the same shapes; ahead: on how many shapes the per-category NKF beats the per-category
    Conv-OccNet.
    """
    names = labels(category)
    by = {k: {(r.category, r.shape_id): r for r in rows if r.method == label} for k, label in names.items()}
    shared = sorted(set.intersection(*(set(v) for v in by.values())))
    if not shared:
        raise ValueError(f"percat/{category}: no validation shape was scored by all four models")
    cells = {Cell("percat", names[k]): [by[k][c] for c in shared] for k in names}
    first, second = STUDIED
    gap = {}
    for protocol in (ALL, ONE):
        effect = measure(Comparison(Cell("percat", names[(first, protocol)]), Cell("percat", names[(second, protocol)])),
                         cells, "above", 0.0, seed)
        gap[protocol] = _interval(effect.value, effect.low, effect.high)
    # (4, n): NKF and Conv-OccNet all-category, then per-category; the change is the difference of the gaps
    order = [(first, ALL), (second, ALL), (first, ONE), (second, ONE)]
    values = np.array([[by[k][c].metrics["iou"] for c in shared] for k in order], dtype=float)
    codes = np.zeros(len(shared), dtype=int)

    def change(drawn: np.ndarray, weights: np.ndarray) -> float:
        a_all, b_all, a_one, b_one = weighted_means(drawn, weights)
        return float((a_one - b_one) - (a_all - b_all))

    value = change(values, class_weights(codes))
    low, high = bootstrap_interval(change, values, codes, seed) if len(shared) >= MIN_SHAPES else (np.nan, np.nan)
    iou = {m: {p: stat(cells[Cell("percat", names[(m, p)])], "iou").mean for p in (ALL, ONE)} for m in STUDIED}
    return {"category": category, "n": len(shared), "iou": iou, "gap": gap,
            "change": _interval(value, low, high),
            "ahead": int((values[2] > values[3]).sum())}


def _interval(value: float, low: float, high: float) -> dict[str, float | None]:
    """An effect and its interval as the study file stores them (no interval: None, which JSON can hold)."""
    bounds = (float(low), float(high)) if np.isfinite(low) and np.isfinite(high) else (None, None)
    return {"value": float(value), "low": bounds[0], "high": bounds[1]}


def read_study(path: Path | None = None) -> dict[str, dict[str, Any]]:
    """The recorded categories of the study file (default :data:`STUDY`) by name ({} when nothing is
    recorded); ValueError naming the file if it is not a study file."""
    path = STUDY if path is None else Path(path)
    study = read_json(path, {}, "; rerun `python -m benchmarks.percat_study score CATEGORY`")
    if not isinstance(study, dict) or not all(isinstance(v, dict) and {"iou", "gap", "change", "n"} <= set(v)
                                              for v in study.values()):
        raise ValueError(f"{path}: not a per-category completion study (see benchmarks/percat_study.py)")
    return study


def record_category(record: dict[str, Any], path: Path | None = None) -> None:
    """Add or replace ``record``'s category in the study file (default :data:`STUDY`)."""
    path = STUDY if path is None else Path(path)
    study = read_study(path)
    study[record["category"]] = record
    write_text_atomic(path, dumps_json(dict(sorted(study.items()))))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.percat_study", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("action", choices=("train", "score"))
    parser.add_argument("category", help="a procedural category, e.g. airplane")
    parser.add_argument("--data", type=Path, default=Path("data"), help="where DATA/percat-CATEGORY is or goes")
    parser.add_argument("--runs", type=Path, default=Path("runs/percat"), help="run folders and the scored rows")
    parser.add_argument("--models", default=",".join(STUDIED),
                        help=f"train: the models to fine-tune, in order (default {','.join(STUDIED)})")
    parser.add_argument("--threads", type=int, default=1, help="CPU threads per process when training")
    parser.add_argument("--workers", type=int, default=2, help="worker processes when scoring")
    parser.add_argument("--shapes", type=int, default=None, help="score: only the first N validation shapes")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        dataset_config(args.category)
        models = tuple(m for m in args.models.split(",") if m)
        if not models or set(models) - set(STUDIED):
            parser.error(f"--models {args.models!r}: expected some of {', '.join(STUDIED)}")
        if args.action == "train":
            from nkf.parallel import launched

            folders = train(args.category, args.data, args.runs, args.threads, not args.no_progress, models)
            for folder in folders if launched().main else ():
                print(f"{folder / 'model.pt'}: finished")
            return 0
        record = score(args.category, args.data, args.runs, args.workers, args.shapes)
    except (FileNotFoundError, ValueError, RuntimeError, LookupError) as exc:
        print(f"percat_study: error: {exc}", file=sys.stderr)
        return 2
    iou, gap = record["iou"], record["gap"]
    print(f"{args.category} ({record['n']} shapes): NKF {iou['nkf'][ALL]:.3f} -> {iou['nkf'][ONE]:.3f}, "
          f"Conv-OccNet {iou['conv_onet'][ALL]:.3f} -> {iou['conv_onet'][ONE]:.3f}; gap "
          f"{gap[ALL]['value']:+.3f} -> {gap[ONE]['value']:+.3f} [{gap[ONE]['low']:+.3f}, {gap[ONE]['high']:+.3f}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
