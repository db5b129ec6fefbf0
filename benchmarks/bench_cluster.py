"""Datagen and evaluation on Dask workers: throughput at 1 and 2 workers against in-process, in one run,
and what the ``full`` preset would cost on a cluster of N machines.

    python -m benchmarks.bench_cluster [--shapes 24] [--cases 12] [--timings results/zoo-t3/results.sqlite]

Datagen builds ``--shapes`` procedural shapes (100k samples each, as the presets do) into fresh
folders: with one local process (the in-process baseline), then on a LocalCluster of 1 and of
2 workers.  Evaluation runs Neural Splines and screened Poisson on the test shapes of that data
(1000 points, quick's resolution and metric samples) into fresh result stores, the same three ways.
A cluster's start-up is timed apart from its work.

The estimate scales the measured per-worker rates to the full preset's 31k shapes and its rows,
with each method's seconds a row taken from a results store (``--timings``: every stored row keeps
its timings) and each model's seconds a shape-step from the model zoo's training histories.
"""

from __future__ import annotations

import argparse
import json
import os
import sqlite3
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
import torch

from benchmarks import zoo
from benchmarks.experiments import PRESETS, Entry, experiments, jobs
from benchmarks.provenance import provenance
from benchmarks.runner import RunConfig, run
from data_gen.categories.registry import SHAPENET_CATEGORIES
from data_gen.cluster import Cluster, connect
from data_gen.dataset import PRESETS as DATA_PRESETS
from data_gen.dataset import DatasetConfig, SplitCounts, build_dataset
from data_gen.inputs import InputSpec
from nkf.extraction import ExtractionConfig
from nkf.train import cpu_hours, read_history

WAYS = (("in-process", Cluster()), ("1 worker", Cluster(workers=1)), ("2 workers", Cluster(workers=2)))


def _datagen(out: Path, shapes: int, cluster: Cluster) -> tuple[float, float]:
    """(cluster start-up seconds, build seconds) of ``shapes`` shapes into ``out``."""
    per = -(-shapes // len(SHAPENET_CATEGORIES))
    config = DatasetConfig(categories=SHAPENET_CATEGORIES, objects=SplitCounts(test=per))
    start = time.perf_counter()
    with connect(cluster) as client:
        ready = time.perf_counter()
        summary = build_dataset(out, config, workers=1, client=client).check()
        assert summary.built == per * len(SHAPENET_CATEGORIES)
        return ready - start, time.perf_counter() - ready


def _evaluate(dataset: Path, results: Path, cases: int, cluster: Cluster) -> tuple[float, float, int]:
    """(start-up seconds, run seconds, rows) of NS and SPSR on ``cases`` test shapes."""
    quick = PRESETS["quick"]
    config = RunConfig(dataset=dataset, entries=(Entry("ns", "ns"), Entry("spsr", "spsr")),
                       categories=SHAPENET_CATEGORIES[:cases], per_category=1, input=InputSpec(n_points=1000),
                       extraction=ExtractionConfig(resolution=quick.resolution), results=results / "r.sqlite",
                       meshes=results / "meshes", metric_samples=quick.metric_samples)
    start = time.perf_counter()
    with connect(cluster) as client:
        ready = time.perf_counter()
        summary = run(config, client=client)
        return ready - start, time.perf_counter() - ready, summary.done


def _train_seconds(dataset: Path, out: Path, ranks: int, threads: int, steps: int, batch: int) -> float:
    """Seconds an NKF step of ``batch`` shapes took (rank 0's optimiser-step wall time, start-up excluded)."""
    from benchmarks.methods import MODELS
    from nkf.train import TrainConfig, write_spec

    config = TrainConfig(dataset=str(dataset), steps=steps, batch_shapes=batch, val_shapes=0, threads=threads,
                         checkpoint_every=steps)
    spec = write_spec(out, "nkf", MODELS["nkf"].config_type(), config)
    launcher = ([sys.executable, "-m", "torch.distributed.run", "--standalone", f"--nproc_per_node={ranks}"]
                if ranks > 1 else [sys.executable])
    subprocess.run([*launcher, "-m", "benchmarks.cli", "--no-progress", "train", "--spec", str(spec)], check=True,
                   stdout=subprocess.DEVNULL, env={**os.environ, "OMP_NUM_THREADS": str(threads)})
    rows = read_history(out / "history.csv")
    return float(rows[-1]["seconds"]) / len(rows)


def full_rows() -> Counter:
    """Rows of the full preset's experiments by registered method (shared computations counted in each table)."""
    preset, data = PRESETS["full"], DATA_PRESETS["full"]
    rows: Counter = Counter()
    for exp in experiments(preset, None):
        for setting in exp.settings:
            if setting.categories == ("room",):
                cases = data.rooms.test
            else:
                per = data.objects.test if setting.per_category is None else min(setting.per_category, data.objects.test)
                cases = per * len(setting.categories or SHAPENET_CATEGORIES)
            for entry in setting.entries:
                rows[entry.method] += cases
    return rows


def row_seconds(store: Path) -> dict[str, float]:
    """Mean seconds of a stored row (reconstruction stages and metrics) by registered method."""
    if not store.is_file():
        return {}
    with sqlite3.connect(store) as db:
        records = db.execute("SELECT registered, timings FROM results WHERE status = 'ok'").fetchall()
    by: dict[str, list[float]] = {}
    for method, timings in records:
        t = json.loads(timings)
        by.setdefault(method, []).append(sum(t.get(k, 0.0) for k in ("normals", "fit", "evaluation",
                                                                        "marching_cubes", "metrics")))
    return {m: float(np.mean(v)) for m, v in by.items() if m}


def shape_step_seconds() -> dict[str, float]:
    """CPU seconds a training shape-step took, by model, from the zoo's histories."""
    out: dict[str, list[float]] = {}
    for folder in sorted(zoo.ZOO.iterdir()) if zoo.ZOO.is_dir() else []:
        entry, history = folder / "entry.json", folder / "history.csv"
        if not (entry.is_file() and history.is_file()):
            continue
        meta = torch.load(folder / "model.pt", weights_only=True, map_location="cpu")["meta"]
        rows = read_history(history)
        config = meta["train_config"]
        cpu = cpu_hours(rows[-1:], config.get("threads", 1))[0] * 3600
        out.setdefault(meta["model"], []).append(cpu / float(rows[-1]["step"]) / config.get("batch_shapes", 1))
    return {m: float(np.median(v)) for m, v in out.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shapes", type=int, default=26, help="shapes each datagen variant builds")
    parser.add_argument("--cases", type=int, default=13, help="test shapes each evaluation variant scores")
    parser.add_argument("--timings", type=Path, default=Path("results/zoo-t3/results.sqlite"),
                        help="a results store whose rows give each method's seconds a row")
    parser.add_argument("--train-data", type=Path, default=Path("data/zoo"),
                        help="a dataset with a train split for the training comparison (skipped if missing)")
    parser.add_argument("--train-steps", type=int, default=6, help="NKF steps of 4 shapes each way (0: skip)")
    parser.add_argument("--machines", default="1,4,16,64", help="cluster sizes of the estimate")
    parser.add_argument("--cores", type=int, default=2, help="workers (cores) per machine in the estimate")
    args = parser.parse_args()
    print(f"device: {provenance()['device']}")
    rates: dict[str, tuple[float, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        print(f"\ndatagen, {args.shapes} shapes ({len(SHAPENET_CATEGORIES)} categories, 100k samples each):")
        print(f"  {'':<11} {'start-up s':>10} {'build s':>8} {'shapes/min':>10}")
        for name, cluster in WAYS:
            up, seconds = _datagen(Path(tmp) / name, args.shapes, cluster)
            rates[name] = (args.shapes / seconds, 0.0)
            print(f"  {name:<11} {up:>10.1f} {seconds:>8.1f} {60 * args.shapes / seconds:>10.1f}")
        print(f"\nevaluation, NS + SPSR on {args.cases} test shapes (1000 points, resolution "
              f"{PRESETS['quick'].resolution}):")
        print(f"  {'':<11} {'start-up s':>10} {'run s':>8} {'rows/min':>10}")
        for name, cluster in WAYS:
            up, seconds, rows = _evaluate(Path(tmp) / "in-process", Path(tmp) / f"eval {name}", args.cases, cluster)
            rates[name] = (rates[name][0], rows / seconds)
            print(f"  {name:<11} {up:>10.1f} {seconds:>8.1f} {60 * rows / seconds:>10.1f}")
        if args.train_steps and (args.train_data / "manifest.json").is_file():
            print(f"\ntraining, NKF steps of 4 shapes on {args.train_data} (seconds a step):")
            for ranks, threads in ((1, 2), (2, 1)):
                seconds = _train_seconds(args.train_data, Path(tmp) / f"train{ranks}", ranks, threads,
                                         args.train_steps, 4)
                print(f"  {ranks} rank{'s' if ranks > 1 else ''} x {threads} thread{'s' if threads > 1 else ''}: "
                      f"{seconds:.2f}")
    one, two = rates["1 worker"], rates["2 workers"]
    print(f"\nscaling from 1 to 2 workers: datagen x{two[0] / one[0]:.2f}, evaluation x{two[1] / one[1]:.2f}")

    data = DATA_PRESETS["full"]
    shapes = len(data.categories) * sum(n for _, n in data.objects.items()) + sum(n for _, n in data.rooms.items())
    rows = full_rows()
    seconds = row_seconds(args.timings)
    measured_ns = 1.0 / one[1]  # a worker's seconds a NS or SPSR row in this run
    row_total = sum(n * seconds.get(m, measured_ns) for m, n in rows.items())
    steps = shape_step_seconds()
    full = PRESETS["full"]
    needed = jobs(experiments(full, None))
    timed = [j for j in needed if j.model in steps]
    train_total = sum(full.steps[j.model] * full.batch_shapes[j.model] * steps[j.model] for j in timed)
    untimed = Counter(j.model for j in needed if j.model not in steps)
    # per-worker rates at 2 workers (what a machine of `cores` cores sustains per core)
    per_worker = (two[0] / 2, two[1] / 2)
    print(f"\nfull preset: {shapes} shapes, {sum(rows.values())} rows "
          f"({', '.join(f'{m} {n}' for m, n in rows.most_common())}), {len(needed)} models")
    print("  seconds a row by method (from " + (str(args.timings) if seconds else "this run only") + "): "
          + ", ".join(f"{m} {s:.1f}" for m, s in sorted(seconds.items()))
          + f"; {', '.join(sorted(set(rows) - set(seconds)))} at this run's NS/SPSR {measured_ns:.1f}")
    print("  CPU seconds a training shape-step (zoo histories): "
          + ", ".join(f"{m} {s:.2f}" for m, s in sorted(steps.items()))
          + f"; training counts {len(timed)} of the {len(needed)} models"
          + (f" (no zoo history: {', '.join(f'{m} x{n}' for m, n in untimed.items())})" if untimed else ""))
    print(f"  {'machines':>8} {'datagen h':>10} {'evaluation h':>13} {'training CPU h / machine':>25}")
    for n in (int(x) for x in args.machines.split(",")):
        workers = n * args.cores
        datagen_h = shapes / per_worker[0] / workers / 3600
        eval_h = row_total / (per_worker[1] / one[1]) / workers / 3600
        print(f"  {n:>8} {datagen_h:>10.1f} {eval_h:>13.1f} {train_total / 3600 / n:>25.0f}")


if __name__ == "__main__":
    main()
