"""Build a dataset on disk: the job list, presets, parallel resumable building, manifest.

Layout (ConvONet-compatible)::

    OUT/dataset.json                  settings that determine every shape
    OUT/manifest.json                 version, settings, counts, skipped files
    OUT/<category>/{train,val,test}.lst
    OUT/<category>/<split>_<index>/   one shape (see data_gen.shapefiles)

A procedural shape is a pure function of (category, split, index, seed), so
counts can grow without changing existing shapes, and a rerun skips every
shape directory that is already complete.
"""

from __future__ import annotations

import hashlib
import json
import multiprocessing as mp
import os
import time
import zlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from data_gen import GENERATOR_VERSION, csg
from data_gen.cluster import TaskFailed, absolute, completed
from data_gen.categories.registry import SHAPENET_CATEGORIES
from data_gen.files import atomic_dir, dumps_json, read_json, remove_stale_temporaries, write_text_atomic
from data_gen.shapefiles import SampleConfig, is_complete, write_shape_files

SPLITS = ("train", "val", "test")
WALL_MODES = ("random", "all", "none")
ROOM_CATEGORY = "room"


class DatasetError(RuntimeError):
    """A dataset cannot be built as asked; the message says why and what to do."""


@dataclass(frozen=True)
class SplitCounts:
    """Shapes per split (per category for objects; in total for rooms)."""

    train: int = 0
    val: int = 0
    test: int = 0

    def items(self) -> list[tuple[str, int]]:
        return [("train", self.train), ("val", self.val), ("test", self.test)]


@dataclass(frozen=True)
class DatasetConfig:
    """Everything that decides what a dataset holds.

    categories:  procedural categories to build (empty for none).
    objects:     shapes per split for each procedural category.
    rooms:       synthetic rooms per split.
    walls:       'random' (each wall with probability 0.5), 'all' or 'none'.
    samples:     sample counts stored per shape.
    seed:        dataset seed; every shape derives its own stream from it.
    meshes:      folder of local mesh files to ingest, or None.
    local_split: split that ingested local meshes go to.
    repair_resolution: grid resolution of the winding-number repair of local meshes.
    """

    categories: tuple[str, ...] = ()
    objects: SplitCounts = SplitCounts()
    rooms: SplitCounts = SplitCounts()
    walls: str = "random"
    samples: SampleConfig = SampleConfig()
    seed: int = 0
    meshes: str | None = None
    local_split: str = "test"
    repair_resolution: int = 128

    def identity(self) -> dict[str, Any]:
        """The settings that determine each shape's bytes (counts and folders excluded), as JSON values."""
        return json.loads(json.dumps({"generator_version": GENERATOR_VERSION, "seed": self.seed, "walls": self.walls,
                                      "samples": asdict(self.samples), "repair_resolution": self.repair_resolution}))


PRESETS: dict[str, DatasetConfig] = {
    "smoke": DatasetConfig(categories=SHAPENET_CATEGORIES, objects=SplitCounts(2, 1, 2), rooms=SplitCounts(2, 1, 2)),
    "quick": DatasetConfig(categories=SHAPENET_CATEGORIES, objects=SplitCounts(48, 4, 10), rooms=SplitCounts(48, 4, 10)),
    "full": DatasetConfig(categories=SHAPENET_CATEGORIES, objects=SplitCounts(2000, 250, 500), rooms=SplitCounts(3750, 250, 1000)),
    # the model zoo's training set: quick's validation and test shapes (the same ones), 100 training shapes per
    # category, and 50 validation rooms (quick's 4 first) so that a scene model's curve rests on 50 shapes
    "zoo": DatasetConfig(categories=SHAPENET_CATEGORIES, objects=SplitCounts(100, 4, 10), rooms=SplitCounts(48, 50, 10)),
    # twice the zoo's training objects, for models whose curves say data (its first 100 per category, its
    # validation and test shapes are the zoo's: a shape's bytes depend on its index, not on the counts)
    "zoo-200": DatasetConfig(categories=SHAPENET_CATEGORIES, objects=SplitCounts(200, 4, 10)),
    # chairs alone, as many training shapes as the zoo has of all 13 categories together (the chairs-only
    # model of Table 6), and 50 validation chairs; its first 100 training, 4 validation and its test chairs
    # are the zoo's
    "zoo-chairs": DatasetConfig(categories=("chair",), objects=SplitCounts(1300, 50, 10)),
    # as many shapes again, half of them upholstered armchairs (data_gen/categories/armchair.py), as ShapeNet's
    # chair category holds such chairs; its chairs are the first of zoo-chairs
    "zoo-chairs-armchairs": DatasetConfig(categories=("chair", "armchair"), objects=SplitCounts(650, 25, 5)),
}


@dataclass(frozen=True)
class Job:
    """One shape to build. kind: 'object' | 'room' | 'local'."""

    kind: str
    category: str
    split: str
    index: int = 0
    source: str = ""

    @property
    def shape_id(self) -> str:
        if self.kind == "local":
            stem = "".join(c if c.isalnum() or c in "-_" else "_" for c in Path(self.source).stem)
            return f"{stem}_{hashlib.sha1(self.source.encode()).hexdigest()[:6]}"
        return f"{self.split}_{self.index:05d}"

    def directory(self, out: Path) -> Path:
        return out / self.category / self.shape_id


@dataclass(frozen=True)
class JobResult:
    """status: 'built' | 'exists' | 'skipped' (unusable local file) | 'failed' (a bug)."""

    job: Job
    status: str
    message: str = ""
    seconds: float = 0.0


@dataclass
class BuildSummary:
    """What a build did; ``failures`` and ``skipped`` hold one-line reasons."""

    out: Path
    built: int = 0
    existing: int = 0
    skipped: list[str] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)
    seconds: float = 0.0

    def check(self) -> "BuildSummary":
        """This summary, or a RuntimeError naming the dataset and its first failure if any shape failed."""
        if self.failures:
            raise RuntimeError(f"{self.out}: {len(self.failures)} shapes failed: {self.failures[0]}")
        return self


def shape_seed(seed: int, category: str, split: str, index: int) -> np.random.SeedSequence:
    """The seed sequence of one shape: stable across runs, processes and Python versions."""
    return np.random.SeedSequence([seed, zlib.crc32(category.encode()), SPLITS.index(split), index])


def plan_jobs(config: DatasetConfig) -> list[Job]:
    """The deterministic list of shapes ``config`` asks for."""
    jobs = [Job("object", category, split, i)
            for category in config.categories for split, n in config.objects.items() for i in range(n)]
    jobs += [Job("room", ROOM_CATEGORY, split, i) for split, n in config.rooms.items() for i in range(n)]
    if config.meshes is not None:
        from data_gen.ingest import find_mesh_files

        root = Path(config.meshes)
        for path in find_mesh_files(root):
            rel = path.relative_to(root)
            category = rel.parts[0] if len(rel.parts) > 1 else "local"
            jobs.append(Job("local", category, config.local_split, source=str(path.resolve())))
    return jobs


def _build_one(args: tuple[Job, DatasetConfig, str]) -> JobResult:
    """Build one shape into its directory (run in a worker process)."""
    job, config, out = args
    target = job.directory(Path(out))
    if is_complete(target):
        return JobResult(job, "exists")
    start = time.perf_counter()
    try:
        base_meta = {"category": job.category, "split": job.split, "shape_id": job.shape_id,
                     "generator_version": GENERATOR_VERSION, "dataset_seed": config.seed}
        face_weight = None
        if job.kind == "local":
            from data_gen.ingest import IngestError, ingest

            try:
                result = ingest(Path(job.source), config.repair_resolution)
            except IngestError as exc:
                return JobResult(job, "skipped", str(exc))
            mesh = result.mesh
            digest = hashlib.sha256(Path(job.source).read_bytes()).hexdigest()
            meta = {**base_meta, "generator": "local", "source_file": job.source, "source_sha256": digest,
                    "repairs": list(result.repairs), "diagnosis": result.diagnosis,
                    "normalisation": {"center": list(result.normalisation.center),
                                      "scale": result.normalisation.scale}}
            sample_seq = np.random.SeedSequence([config.seed, zlib.crc32(digest.encode())])
        else:
            geometry_seq, sample_seq = shape_seed(config.seed, job.category, job.split, job.index).spawn(2)
            geometry_rng = np.random.default_rng(geometry_seq)
            if job.kind == "room":
                from data_gen.rooms import generate_room, surface_weights

                walls = {"random": None, "all": True, "none": False}[config.walls]
                room = generate_room(geometry_rng, walls)
                mesh, face_weight = room.mesh, surface_weights(room)
                meta = {**base_meta, "generator": "room", "index": job.index, "params": room.params,
                        "repairs": []}
            else:
                from data_gen.categories import GENERATORS

                shape = GENERATORS[job.category](geometry_rng)
                # unit frame, contacts between parts sealed, verified to load as a closed solid
                mesh = csg.finish(shape.solid, what=f"{job.category}/{job.shape_id}")
                meta = {**base_meta, "generator": f"procedural.{job.category}", "index": job.index,
                        "params": shape.params, "repairs": []}
        with atomic_dir(target) as tmp:
            write_shape_files(tmp, mesh, meta, config.samples, np.random.default_rng(sample_seq), face_weight)
    except Exception as exc:  # one bad shape must not stop the run; it is reported
        return JobResult(job, "failed", f"{job.category}/{job.shape_id}: {type(exc).__name__}: {exc}")
    return JobResult(job, "built", seconds=time.perf_counter() - start)


def _check_writable(out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as exc:
        raise DatasetError(f"{out}: output folder is not writable ({exc.strerror})") from None


def _check_identity(out: Path, config: DatasetConfig) -> None:
    settings = out / "dataset.json"
    if settings.exists():
        try:
            existing = read_json(settings)
        except ValueError:  # cut short, or not text
            existing = None
        if not isinstance(existing, dict):
            raise DatasetError(f"{settings}: corrupt settings file; remove it or use a new --out")
        if existing != config.identity():
            changed = sorted(k for k in config.identity() if existing.get(k) != config.identity()[k])
            raise DatasetError(f"{out}: holds a dataset built with other settings ({', '.join(changed)}); "
                               "use a new --out folder")
    else:
        write_text_atomic(settings, dumps_json(config.identity()))


def write_index(out: Path, config: DatasetConfig, summary: BuildSummary) -> dict[str, Any]:
    """Rewrite every ``<category>/<split>.lst`` and ``manifest.json`` from what is on disk."""
    counts: dict[str, dict[str, int]] = {}
    for category_dir in sorted(p for p in out.iterdir() if p.is_dir() and not p.name.startswith(".")):
        members: dict[str, list[str]] = {s: [] for s in SPLITS}
        for shape_dir in sorted(category_dir.iterdir()):
            if shape_dir.is_dir() and is_complete(shape_dir):
                split = json.loads((shape_dir / "meta.json").read_text())["split"]
                members[split].append(shape_dir.name)
        if not any(members.values()):
            continue
        for split, names in members.items():
            write_text_atomic(category_dir / f"{split}.lst", "".join(n + "\n" for n in names))
        counts[category_dir.name] = {s: len(n) for s, n in members.items()}
    manifest = {
        **config.identity(),
        "categories": counts,
        "total_shapes": sum(sum(c.values()) for c in counts.values()),
        "last_build": {"categories": list(config.categories), "objects": asdict(config.objects),
                       "rooms": asdict(config.rooms), "meshes": config.meshes, "local_split": config.local_split},
        "skipped": summary.skipped,
        "failures": summary.failures,
        "note": "procedural and local data; not ShapeNet or ScanNet",
    }
    write_text_atomic(out / "manifest.json", dumps_json(manifest))
    return manifest


def _run_on_cluster(args: list[tuple[Job, DatasetConfig, str]], client: Any) -> Iterator[JobResult]:
    """:func:`_build_one` of every job on a Dask cluster, in completion order (see data_gen.cluster)."""
    for i, result in completed(client, _build_one, args):
        if isinstance(result, TaskFailed):
            job = args[i][0]
            result = JobResult(job, "failed", f"{job.category}/{job.shape_id}: {result.reason}{_source(job)}")
        yield result


def _run_jobs(args: list[tuple[Job, DatasetConfig, str]], workers: int) -> Iterator[JobResult]:
    """:func:`_build_one` of every job, in local worker processes, in completion order.

    A worker that dies (a native library's segmentation fault) would hang a
    ``multiprocessing.Pool``; the executor notices instead.  The jobs it left
    unfinished are then run one process each, so only the job that crashes
    fails, with a one-line reason, and the build goes on.
    """
    # libigl and numpy threads would oversubscribe the cores: one thread per worker
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    unfinished = []
    with ProcessPoolExecutor(max(1, min(workers, len(args))), mp_context=mp.get_context("fork")) as pool:
        futures = {pool.submit(_build_one, a): i for i, a in enumerate(args)}
        for future in as_completed(futures):
            try:
                yield future.result()
            except BrokenProcessPool:
                unfinished.append(futures[future])
    for job_args in (args[i] for i in sorted(unfinished)):
        with ProcessPoolExecutor(1, mp_context=mp.get_context("fork")) as alone:
            try:
                yield alone.submit(_build_one, job_args).result()
            except BrokenProcessPool:
                job = job_args[0]
                yield JobResult(job, "failed", f"{job.category}/{job.shape_id}: the worker process crashed "
                                               f"(a native library died on this shape{_source(job)})")


def _source(job: Job) -> str:
    return f", file {job.source}" if job.source else ""


def build_dataset(out: Path, config: DatasetConfig, workers: int = 2,
                  progress: Callable[[Iterable, int], Iterable] | None = None, client: Any = None) -> BuildSummary:
    """Build (or finish building) ``config`` into ``out``; returns what happened.

    workers: local worker processes (when no ``client`` is given).
    progress: optional wrapper around the result iterator (e.g. a tqdm factory taking (iterable, total)).
    client: a ``distributed.Client`` (data_gen.cluster.connect): its workers build the shapes, into
        ``out`` on a filesystem they share; this process alone writes the lists and the manifest.
    """
    out = Path(out)
    _check_writable(out)
    _check_identity(out, config)
    for category_dir in [out, *[p for p in out.iterdir() if p.is_dir()]]:
        remove_stale_temporaries(category_dir)
    jobs = plan_jobs(config)
    summary = BuildSummary(out)
    start = time.perf_counter()
    args = [(job, config, absolute(out) if client else str(out)) for job in jobs]
    results = _run_on_cluster(args, client) if client else _run_jobs(args, workers)
    for result in (progress(results, len(jobs)) if progress else results):
        if result.status == "built":
            summary.built += 1
        elif result.status == "exists":
            summary.existing += 1
        elif result.status == "skipped":
            summary.skipped.append(result.message)
        else:
            summary.failures.append(result.message)
    summary.seconds = time.perf_counter() - start
    write_index(out, config, summary)
    return summary


def with_overrides(base: DatasetConfig, **changes: Any) -> DatasetConfig:
    """``base`` with the non-None entries of ``changes`` replaced."""
    return replace(base, **{k: v for k, v in changes.items() if v is not None})


def wall_free_rooms(config: DatasetConfig) -> DatasetConfig:
    """``config``'s training and validation rooms rebuilt without walls (what wall-free scene models train on)."""
    return replace(config, categories=(), objects=SplitCounts(), walls="none",
                   rooms=SplitCounts(config.rooms.train, config.rooms.val, 0))


def listed_shapes(dataset: Path, split: str, categories: Sequence[str] | None = None) -> list[tuple[str, str]]:
    """(category, shape id) of every shape in ``<category>/<split>.lst``, in a stable order.

    Without ``categories``: every object category; synthetic rooms are scenes
    and are listed only when 'room' is named.  Raises FileNotFoundError for a
    named category without that split.
    """
    dataset = Path(dataset)
    wanted = sorted(categories) if categories else sorted(
        p.name for p in dataset.iterdir() if (p / f"{split}.lst").is_file() and p.name != ROOM_CATEGORY)
    shapes = []
    for category in wanted:
        listing = dataset / category / f"{split}.lst"
        if not listing.is_file():
            raise FileNotFoundError(f"{listing}: no {split} split for category {category!r}")
        shapes += [(category, name) for name in listing.read_text().split()]
    return shapes
