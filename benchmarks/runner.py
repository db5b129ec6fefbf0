"""Reconstruct every case of a dataset split with each method, score it, store one row each."""

from __future__ import annotations

import dataclasses
import datetime as dt
import hashlib
import json
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from benchmarks import methods as method_registry
from benchmarks.experiments import Entry
from benchmarks.metrics import EMPTY, GroundTruth, evaluate_mesh
from benchmarks.provenance import provenance
from benchmarks.reconstruct import write_mesh_atomic
from benchmarks.store import ResultRow, ResultStore
from data_gen.cluster import TaskFailed, absolute, completed
from data_gen.dataset import listed_shapes
from data_gen.files import remove_stale_temporaries
from data_gen.inputs import InputSpec, shape_input, spec_key
from data_gen.meshlab import MeshlabError
from data_gen.native import NativeCrash
from data_gen.render import RenderUnavailable
from data_gen.shapefiles import is_complete, load_shape
from nkf.extraction import ExtractionConfig
from nkf.interface import InputError, ReconstructionError, check_reconstruction

METRIC_VERSION = "convonet-1"


@dataclass(frozen=True)
class Case:
    """One shape of a dataset split; ``fingerprint`` is the hash of its meta.json."""

    dataset: Path
    category: str
    shape_id: str
    fingerprint: str

    @property
    def path(self) -> Path:
        return self.dataset / self.category / self.shape_id

    @property
    def name(self) -> str:
        return f"{self.category}/{self.shape_id}"


def list_cases(dataset: Path, split: str, categories: Iterable[str] | None = None,
               per_category: int | None = None) -> list[Case]:
    """Cases listed in ``<category>/<split>.lst``, in a stable order.

    Without ``categories``: every object category; synthetic rooms are scenes, a
    separate experiment, and are included only when 'room' is named.
    """
    dataset = Path(dataset)
    if not (dataset / "manifest.json").is_file():
        raise FileNotFoundError(f"{dataset}: not a dataset folder (no manifest.json); build one with "
                                "`nkf-bench datagen`")
    cases = []
    counts: dict[str, int] = {}
    for category, name in listed_shapes(dataset, split, categories and list(categories)):
        counts[category] = counts.get(category, 0) + 1
        if per_category is not None and counts[category] > per_category:
            continue
        meta = dataset / category / name / "meta.json"
        if not is_complete(meta.parent):
            raise FileNotFoundError(f"{meta.parent}: listed in {split}.lst but incomplete")
        cases.append(Case(dataset, category, name, hashlib.sha256(meta.read_bytes()).hexdigest()[:16]))
    return cases


@dataclass(frozen=True)
class RunConfig:
    """One benchmark run.

    entries: the methods to run, as experiments define them (label, registered method, config
        overrides, model job); rows are shown under the label, so one run can hold the same method
        twice, e.g. with two checkpoints.
    checkpoints: the weights of each entry's model job, by job key (an entry's own 'checkpoint'
        override serves where it has no job).
    input: how each case's input cloud is derived.
    extraction: grid settings for methods that extract a mesh from a field.
    experiment: the setting every row is shown under (tables and reports group by it).
    metric_samples: points sampled on each predicted surface.
    """

    dataset: Path
    split: str = "test"
    categories: tuple[str, ...] = ()
    per_category: int | None = None
    entries: tuple[Entry, ...] = (Entry("ns", "ns"), Entry("spsr", "spsr"))
    checkpoints: dict[str, Path] = field(default_factory=dict)
    input: InputSpec = InputSpec()
    extraction: ExtractionConfig = ExtractionConfig()
    experiment: str = "default"
    results: Path = Path("results/results.sqlite")
    meshes: Path = Path("results/meshes")
    metric_samples: int = 100_000

    def overrides(self, entry: Entry) -> dict[str, Any]:
        """The method config overrides of ``entry``, its job's checkpoint included."""
        overrides = dict(entry.overrides)
        if entry.job is not None:
            if entry.job.key not in self.checkpoints:
                raise KeyError(f"{entry.label}: no checkpoint for model job {entry.job.key!r}")
            overrides["checkpoint"] = str(self.checkpoints[entry.job.key])
        return overrides


@dataclass
class RunSummary:
    """Counts of what a run did, and the stored path of the results."""

    done: int = 0
    skipped: int = 0
    reused: int = 0
    failed: int = 0
    failures: list[str] = field(default_factory=list)


def row_key(method: str, cfg_hash: str, checkpoint: str, case: Case, spec: InputSpec,
            extraction: ExtractionConfig, metric_samples: int) -> str:
    """Hash of everything that determines a computation (not where it is shown)."""
    # the empty 'experiment' keeps the keys of results stored before experiments moved to a join table
    payload = {"experiment": "", "method": method, "config": cfg_hash, "checkpoint": checkpoint,
               "case": [case.category, case.shape_id, case.fingerprint], "input": spec_key(spec),
               "extraction": dataclasses.asdict(extraction), "metric_samples": metric_samples,
               "metric_version": METRIC_VERSION}
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode()).hexdigest()


def run_case(method, entry: Entry, cfg_hash: str, case: Case, config: RunConfig, key: str) -> ResultRow:
    """Reconstruct and score one case; failures become rows with status 'failed'."""
    shape = load_shape(case.path)
    gt = GroundTruth(shape.surface_points, shape.surface_normals, shape.uniform_points, shape.uniform_occupancy)
    status, error, timings, mesh_path = "ok", "", {}, ""
    try:
        start = time.perf_counter()
        try:
            cloud = shape_input(shape.surface_points, shape.surface_normals, case.name, config.input, shape.mesh)
        except (MeshlabError, NativeCrash, ValueError, RenderUnavailable) as exc:  # normal estimation, scans
            raise InputError(f"input of {case.name}: {exc}") from None
        if config.input.unoriented:
            timings["normals"] = time.perf_counter() - start
        recon = check_reconstruction(method.reconstruct(cloud.points, cloud.normals, config.extraction), entry.method)
        timings.update(recon.timings)
        if len(recon.mesh.faces) == 0:
            status, error = "failed", "empty mesh (the field has no zero crossing in the box)"
        else:
            out = config.meshes / entry.method / case.category / case.shape_id / f"{key[:20]}.ply"
            write_mesh_atomic(recon.mesh, out, file_type="ply")
            mesh_path = str(out)
    except (ReconstructionError, InputError) as exc:
        status, error, recon = "failed", str(exc), None
    except Exception as exc:  # a bug in one method on one case must not stop the run; it is recorded
        status, error, recon = "failed", f"{type(exc).__name__}: {exc}", None
    start = time.perf_counter()
    if status == "ok":
        rng = np.random.default_rng(int(key[:16], 16))
        metrics = evaluate_mesh(recon.mesh, gt, rng, config.metric_samples).as_dict()
    else:
        metrics = EMPTY.as_dict()
    timings["metrics"] = time.perf_counter() - start
    return ResultRow(
        key=key, experiment=config.experiment, method=entry.label, registered=entry.method, config_hash=cfg_hash,
        config=json.loads(method_registry.config_json(method.config)),
        checkpoint_hash=getattr(method, "checkpoint_hash", "none"), dataset=str(case.dataset),
        category=case.category, shape_id=case.shape_id,
        input={**dataclasses.asdict(config.input), "resolution": config.extraction.resolution},
        status=status, error=error, metrics=metrics, timings=timings, mesh_path=mesh_path,
        provenance={**provenance(), "method": method_registry.origin(entry.method)},
        created=dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"))


@dataclass(frozen=True)
class CaseTask:
    """One computation to do: ``entry`` on ``case`` under ``config``, stored under ``key``.

    overrides: the entry's method config overrides (its checkpoint included); origin: where the
    method comes from (METHODS), so that a worker can load a user's method that it has not seen.
    """

    entry: Entry
    overrides: dict[str, Any]
    origin: str
    cfg_hash: str
    case: Case
    config: RunConfig
    key: str


_WORKER_METHODS: dict[str, Any] = {}  # methods a worker process has built, by entry and overrides
_WORKER_CACHE = 8


def _method_of(task: CaseTask) -> Any:
    """The method ``task`` runs, built once per worker process (a model loads its checkpoint once)."""
    ident = json.dumps([task.entry.method, task.origin, task.overrides], sort_keys=True, default=str)
    if ident not in _WORKER_METHODS:
        if task.entry.method not in method_registry.METHODS:
            method_registry.resolve(task.origin)  # a user's MODULE:FACTORY method
        if len(_WORKER_METHODS) >= _WORKER_CACHE:
            _WORKER_METHODS.pop(next(iter(_WORKER_METHODS)))
        _WORKER_METHODS[ident] = method_registry.build(task.entry.method, task.overrides)[0]
    return _WORKER_METHODS[ident]


def run_task(task: CaseTask) -> ResultRow:
    """:func:`run_case` of ``task`` in a cluster worker."""
    return run_case(_method_of(task), task.entry, task.cfg_hash, task.case, task.config, task.key)


def _portable(method: str) -> str:
    """Where ``method`` comes from, with a FILE.py:FACTORY reference's file made absolute for workers."""
    origin = method_registry.METHODS[method].origin
    path, _, attr = origin.rpartition(":")
    return f"{absolute(path)}:{attr}" if path.endswith(".py") else origin


def _on_cluster(config: RunConfig) -> RunConfig:
    """``config`` with absolute paths, as workers on other machines need them."""
    return dataclasses.replace(config, dataset=Path(absolute(config.dataset)), meshes=Path(absolute(config.meshes)),
                               results=Path(absolute(config.results)),
                               checkpoints={k: Path(absolute(v)) for k, v in config.checkpoints.items()})


def run(config: RunConfig, progress: Callable[[Iterable, int], Iterable] | None = None,
        client: Any = None) -> RunSummary:
    """Run every (entry, case) pair not yet shown; a computation stored for another entry or experiment is shown, not redone.

    client: a ``distributed.Client`` (data_gen.cluster.connect): its workers compute the rows, and
        write the meshes to a filesystem they share; this process alone writes the store, one row
        as each arrives.  Without one, rows are computed here, one after another.
    progress: wraps the iterator of computations to do (e.g. a tqdm factory taking (iterable, total)).
    """
    if client is not None:
        config = _on_cluster(config)
    cases = list_cases(config.dataset, config.split, config.categories or None, config.per_category)
    labels = [e.label for e in config.entries]
    if len(set(labels)) != len(labels):
        raise KeyError(f"a run's labels must differ: {', '.join(labels)}")
    built = {e.label: (e, *method_registry.build(e.method, config.overrides(e))) for e in config.entries}
    summary = RunSummary()
    remove_stale_temporaries(config.meshes, recursive=True)  # meshes a kill cut short
    with ResultStore(config.results) as store:
        tasks: dict[str, CaseTask] = {}  # one computation per key, however many labels show it
        shown_as: dict[str, list[str]] = {}
        for label in built:
            entry, method, method_config = built[label]
            checkpoint = getattr(method, "checkpoint_hash", "none")
            cfg_hash = method_registry.config_hash(entry.method, method_config, getattr(method, "checkpoint_hash", ""))
            for case in cases:
                key = row_key(entry.method, cfg_hash, checkpoint, case, config.input, config.extraction,
                              config.metric_samples)
                if store.has(key, config.experiment, label):
                    store.show(key, config.experiment, label)  # current again if another run superseded it
                    summary.skipped += 1
                elif store.has(key):
                    store.show(key, config.experiment, label)
                    summary.reused += 1
                elif key in tasks:
                    shown_as[key].append(label)
                    summary.reused += 1
                else:
                    tasks[key] = CaseTask(entry, config.overrides(entry), _portable(entry.method), cfg_hash, case,
                                          config, key)
                    shown_as[key] = []
        todo = list(tasks.values())
        rows = _computed(todo, built, client)
        for task, row in (progress(rows, len(todo)) if progress else rows):
            if isinstance(row, TaskFailed):  # nothing stored: a rerun tries it again
                summary.failed += 1
                summary.failures.append(f"{task.entry.label} on {task.case.name}: {row.reason}")
                continue
            store.put(row)
            for label in shown_as[task.key]:
                store.show(task.key, config.experiment, label)
            summary.done += 1
            if row.status != "ok":
                summary.failed += 1
                summary.failures.append(f"{task.entry.label} on {task.case.name}: {row.error}")
    return summary


def _computed(tasks: list[CaseTask], built: dict[str, tuple], client: Any) -> Iterator[tuple[CaseTask, Any]]:
    """(task, its row or a TaskFailed) of every task: here in order, or on the cluster as they finish."""
    if client is None:
        for task in tasks:
            yield task, run_case(built[task.entry.label][1], task.entry, task.cfg_hash, task.case, task.config,
                                 task.key)
        return
    for i, row in completed(client, run_task, tasks):
        yield tasks[i], row
