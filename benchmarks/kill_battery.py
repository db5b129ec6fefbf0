"""Kill battery: ``nkf-bench reproduce`` survives SIGKILL at any moment.

    python -m benchmarks.kill_battery --experiments table2 table6 --kills 10 --seed 0 --workdir /tmp/kills

1. runs the reproduction once, uninterrupted, in ``WORKDIR/ref`` and times its phases (data building,
   training, evaluation, report writing) from the lines it prints and the models it writes;
2. runs the same command in ``WORKDIR/kill``, kills its whole process group with SIGKILL at a random
   moment inside a phase drawn so that the kills cover all four (the moment is placed by work done:
   after the n-th shape, inside the n-th model's training, after the n-th row, a share into the
   report), reruns it, and so on ``--kills`` times, then lets the last rerun finish;
3. compares the two results stores (row keys, status and metrics, exactly), the datasets (file
   bytes) and the trained ``model.pt`` files (bytes), and scans both folders for leftovers:
   temporaries, checkpoints ``torch.load`` cannot read, meshes ``trimesh`` cannot read, a report that
   is not a whole HTML page, a plan that is not JSON, shapes with missing or inconsistent arrays.

Every call is ``nkf-bench reproduce`` (as ``python -m benchmarks.cli``) on a copy of the project's
code taken at the start (``WORKDIR/code``), so edits to the working tree meanwhile cannot make the
two folders differ; both use the same relative ``--data data --out out`` in their own folder, so the
paths recorded in checkpoints are equal and a row key depends only on what was computed.  Exit status: 0 when the
stores match and nothing is left over, 1 otherwise.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import math
import os
import queue
import random
import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

PHASES = ("data", "train", "evaluate", "report")
POLL_S = 0.02
SETTING_LINE = re.compile(r"^(\S+): \d+ new rows")


@dataclass(frozen=True)
class BatteryConfig:
    """experiments: what ``reproduce`` runs; preset: its preset; kills: SIGKILLs before the final run;
    seed: the draw of phases and moments; workdir: where ``ref/`` and ``kill/`` go; threads: training
    threads passed to ``reproduce``; share: a kill is drawn uniformly in the first ``share`` of the
    phase time still expected (below 1 so that a draw rarely outlasts a phase that got shorter)."""

    experiments: tuple[str, ...]
    preset: str
    kills: int
    seed: int
    workdir: Path
    threads: int = 1
    share: float = 0.8


@dataclass(frozen=True)
class Layout:
    """What the watcher must know of a reproduction: how many datasets it builds, its last setting."""

    data_lines: int
    last_setting: str

    @staticmethod
    def of(config: BatteryConfig) -> "Layout":
        from benchmarks.experiments import PRESETS, experiments, jobs

        exps = experiments(PRESETS[config.preset], tuple(config.experiments))
        nowalls = any(j.walls == "none" for j in jobs(exps))
        return Layout(1 + int(nowalls), exps[-1].settings[-1].experiment)


class PhaseWatch:
    """The phase a running ``reproduce`` is in, from its stdout lines and its ``models/`` folder.

    data: from start until every ``data ...`` line; train: from a ``train FOLDER`` line until
    ``FOLDER/model.pt`` exists; evaluate: otherwise, until the last setting's line; report: after it
    (plan.json, index.html, the printed table) until the ``report: PATH`` line; exit: the rest.
    """

    def __init__(self, out: Path, layout: Layout) -> None:
        self.out, self.layout = out, layout
        self.mode, self.folder, self.data_seen, self.since = "data", "", 0, 0.0

    def feed(self, line: str, now: float = 0.0) -> None:
        """Take one printed line, seen at ``now`` seconds into the call."""
        if line.startswith("data "):
            self.data_seen += 1
            if self.data_seen >= self.layout.data_lines:
                self.mode = "evaluate"
        elif line.startswith("train "):
            self.mode, self.folder, self.since = "train", line.split()[1], now
        elif (found := SETTING_LINE.match(line)) is not None:
            self.mode = "report" if found.group(1) == self.layout.last_setting else "evaluate"
        elif line.startswith("report: "):
            self.mode = "exit"

    def phase(self) -> str:
        if self.mode == "train" and (self.out / "models" / self.folder / "model.pt").is_file():
            self.mode = "evaluate"
        return self.mode


@dataclass(frozen=True)
class Kill:
    """A planned SIGKILL, placed by work done rather than by seconds (calls run at the speed the
    machine allows; work does not change):

    data: once ``unit`` shapes are built, ``delay`` x (one shape's reference seconds) later;
    train: in the training of the ``unit``-th model (reference order), ``delay`` x its reference
    duration after it started in this call; evaluate: once ``unit`` rows are stored, ``delay`` x
    (one row's reference seconds) later; report: ``delay`` x (the report's seconds) into it.
    ``fallback``: the fraction of the report at which to kill instead when the call reaches its
    report with nothing of the target phase left.  ``at``: its time in the reference call (the order).
    """

    phase: str
    unit: int
    delay: float
    fallback: float
    at: float


@dataclass(frozen=True)
class Reference:
    """What the uninterrupted call tells the planner: shapes, rows, models and their seconds."""

    shapes: int
    rows: int
    jobs: tuple[str, ...]  # training folders, in the order trained
    job_seconds: tuple[float, ...]
    job_starts: tuple[float, ...]
    shape_s: float
    row_s: float
    report_s: float
    samples: tuple[tuple[float, int, int], ...]  # (seconds, shapes built, rows stored)
    report_start: float

    def time_of(self, index: int, value: int) -> float:
        """When the count ``samples[.][index]`` first reached ``value``."""
        return next((row[0] for row in self.samples if row[index] >= value), self.samples[-1][0])


@dataclass
class Run:
    """One call of the command: its log, the seconds it spent in each phase, how it ended."""

    index: int
    target: str = ""
    killed_in: str = ""
    killed_at: float = math.nan
    rc: int | None = None
    seconds: float = 0.0
    in_phase: dict[str, float] = field(default_factory=lambda: dict.fromkeys((*PHASES, "exit"), 0.0))
    segments: list[tuple[str, float, float]] = field(default_factory=list)  # (phase, start s, end s)
    samples: list[tuple[float, int, int]] = field(default_factory=list)  # (s, shapes built, rows stored)
    trainings: list[tuple[str, float, float]] = field(default_factory=list)  # (folder, start s, end s)
    lines: list[str] = field(default_factory=list)
    temporaries_after: int = 0
    rows_after: int = 0


CODE = ("baselines", "benchmarks", "data_gen", "nkf", "checkpoints")


def snapshot_code(work: Path) -> Path:
    """A copy of the project's packages (and shipped checkpoints) for every call of the battery to run:
    the two folders must be built by the same code even if the working tree changes meanwhile."""
    root, code = Path(__file__).resolve().parents[1], work / "code"
    for name in CODE:
        shutil.copytree(root / name, code / name, ignore=shutil.ignore_patterns("__pycache__"))
    return code


def command(config: BatteryConfig) -> list[str]:
    """The reproduction command (``nkf-bench reproduce``), with paths relative to the folder it runs in."""
    return [sys.executable, "-m", "benchmarks.cli", "--no-progress", "reproduce", *config.experiments,
            "--preset", config.preset, "--data", "data", "--out", "out", "--threads", str(config.threads)]


def _reader(stream, lines: queue.Queue) -> None:
    for line in stream:
        lines.put(line.rstrip("\n"))
    lines.put(None)


def count_shapes(data: Path) -> int:
    """Finished shapes under a data folder (each is renamed into place whole)."""
    return sum(1 for meta in data.glob("*/*/*/meta.json") if not meta.parent.name.startswith("."))


def count_rows(db: Path) -> int:
    if not db.is_file():
        return 0
    try:
        with contextlib.closing(sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=1)) as con:
            return con.execute("SELECT count(*) FROM results").fetchone()[0]
    except sqlite3.Error:
        return 0


@dataclass
class Trigger:
    """Decides, poll by poll, whether a call's kill is due."""

    kill: Kill
    ref: Reference
    report_s: float  # the shortest whole report seen so far (a call with nothing new to do is quicker)
    armed: float | None = None  # seconds into the call when the kill's work position was reached

    def due(self, phase: str, now: float, shapes: int, rows: int, watch: PhaseWatch, run: Run) -> bool:
        k, ref = self.kill, self.ref
        if phase == "report":
            share = k.delay if k.phase == "report" else k.fallback  # nothing else of the target can come
            return run.in_phase["report"] >= share * self.report_s
        if phase != k.phase:
            return False
        if phase == "train":
            job = ref.jobs[k.unit] if k.unit < len(ref.jobs) else ""
            if watch.folder != job and (watch.out / "models" / job / "model.pt").is_file():
                job = watch.folder  # the planned model is done already: any later training will do
            seconds = ref.job_seconds[ref.jobs.index(job)] if job in ref.jobs else 1.0
            return watch.folder == job and now - watch.since >= k.delay * seconds
        reached = shapes >= k.unit if phase == "data" else rows >= k.unit
        if reached and self.armed is None:
            self.armed = now
        step = ref.shape_s if phase == "data" else ref.row_s
        return self.armed is not None and now - self.armed >= k.delay * step


def execute(config: BatteryConfig, folder: Path, layout: Layout, run: Run, trigger: Trigger | None,
            log_path: Path) -> Run:
    """Run the command in ``folder``; with ``trigger``, SIGKILL its process group when it is due."""
    folder.mkdir(parents=True, exist_ok=True)
    env = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1"), "PYTHONUNBUFFERED": "1",
           "PYTHONPATH": str(config.workdir / "code")}
    start = time.perf_counter()
    proc = subprocess.Popen(command(config), cwd=folder, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    lines: queue.Queue = queue.Queue()
    threading.Thread(target=_reader, args=(proc.stdout, lines), daemon=True).start()
    watch, last, done = PhaseWatch(folder / "out", layout), start, False
    while True:
        while True:
            try:
                line = lines.get_nowait()
            except queue.Empty:
                break
            if line is None:
                done = True
                break
            run.lines.append(line)
            watch.feed(line, time.perf_counter() - start)
        now = time.perf_counter()
        phase = watch.phase()
        if watch.folder and (not run.trainings or run.trainings[-1][0] != watch.folder):
            run.trainings.append((watch.folder, watch.since, watch.since))
        if phase == "train":
            run.trainings[-1] = (watch.folder, watch.since, now - start)
        if not run.samples or now - start - run.samples[-1][0] >= 0.2:  # the counts cost a glob and a query
            run.samples.append((now - start, count_shapes(folder / "data"), count_rows(folder / "out/results.sqlite")))
        run.in_phase[phase] += now - last
        if run.segments and run.segments[-1][0] == phase:
            run.segments[-1] = (phase, run.segments[-1][1], now - start)
        else:
            run.segments.append((phase, last - start, now - start))
        last = now
        if trigger is not None and trigger.due(phase, now - start, run.samples[-1][1], run.samples[-1][2], watch, run):
            os.killpg(proc.pid, signal.SIGKILL)
            run.killed_in, run.killed_at = phase, now - start
            trigger = None
        if done or proc.poll() is not None:
            break
        time.sleep(POLL_S)
    run.rc = proc.wait()
    run.samples.append((time.perf_counter() - start, count_shapes(folder / "data"),
                        count_rows(folder / "out/results.sqlite")))
    while True:  # the tail the reader had not handed over yet
        try:
            line = lines.get(timeout=1.0)
        except queue.Empty:
            break
        if line is None:
            break
        run.lines.append(line)
    run.seconds = time.perf_counter() - start
    log_path.write_text("\n".join(run.lines) + "\n")
    return run


def reference_of(ref: Run) -> Reference:
    """The planner's view of the uninterrupted call."""
    shapes, rows = ref.samples[-1][1], ref.samples[-1][2]
    report = [begin for phase, begin, _ in ref.segments if phase == "report"]
    return Reference(
        shapes=shapes, rows=rows, jobs=tuple(f for f, _, _ in ref.trainings),
        job_seconds=tuple(max(end - begin, 0.1) for _, begin, end in ref.trainings),
        job_starts=tuple(begin for _, begin, _ in ref.trainings),
        shape_s=ref.in_phase["data"] / max(shapes, 1), row_s=ref.in_phase["evaluate"] / max(rows, 1),
        report_s=max(ref.in_phase["report"], 0.1), samples=tuple(ref.samples),
        report_start=report[0] if report else ref.seconds)


def plan_kills(rng: random.Random, config: BatteryConfig, ref: Reference, weights: tuple[float, float]) -> list[Kill]:
    """``config.kills`` kills: each phase at least ``kills // 4`` times, the rest in training or evaluation
    in proportion to ``weights`` (the reference's seconds in them); each at a uniform work position of its
    phase; in the order the reference met those positions, so the resumed calls reach them in turn."""
    each = config.kills // len(PHASES)
    phases = [p for p in PHASES for _ in range(each)]
    phases += rng.choices(["train", "evaluate"], weights=weights, k=config.kills - len(phases))
    kills = []
    for phase in phases:
        delay, fallback = rng.uniform(0.0, config.share), rng.uniform(0.0, config.share)
        if phase == "data":
            unit = rng.randrange(max(ref.shapes, 1))
            at = ref.time_of(1, unit)
        elif phase == "train":
            unit = rng.randrange(max(len(ref.jobs), 1))
            at = ref.job_starts[unit] + delay * ref.job_seconds[unit] if ref.jobs else ref.report_start
        elif phase == "evaluate":
            unit = rng.randrange(max(ref.rows, 1))
            at = ref.time_of(2, unit)
        else:
            unit, at = 0, ref.report_start + delay * ref.report_s
        kills.append(Kill(phase, unit, delay, fallback, at))
    return sorted(kills, key=lambda k: k.at)


def describe(kill: Kill, ref: Reference) -> str:
    if kill.phase == "data":
        return f"data after shape {kill.unit}/{ref.shapes}"
    if kill.phase == "train":
        return f"train model {kill.unit + 1}/{len(ref.jobs)} at {100 * kill.delay:.0f} %"
    if kill.phase == "evaluate":
        return f"evaluate after row {kill.unit}/{ref.rows}"
    return f"report at {100 * kill.delay:.0f} %"


def temporaries(root: Path) -> list[Path]:
    """Every temporary name under ``root``."""
    from data_gen.files import is_temporary

    return sorted(p for p in root.rglob("*") if is_temporary(p.name))


def store_rows(db: Path) -> dict[str, tuple[str, str, dict]]:
    """'experiment label key' -> (experiment/label/category/shape, status, metrics) of a results store."""
    if not db.is_file():
        return {}
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
        rows = con.execute("SELECT r.key, s.experiment, s.label, r.category, r.shape_id, r.status, r.metrics "
                           "FROM shown AS s JOIN results AS r ON r.key = s.key")
        return {f"{e} {m} {k}": (f"{e} {m} {c}/{s}", st, json.loads(mt)) for k, e, m, c, s, st, mt in rows}


def same_number(a: float, b: float) -> bool:
    """Exact equality, with NaN equal to NaN (the empty-prediction scores hold NaNs)."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def compare_stores(ref: Path, got: Path) -> list[str]:
    """Differences between two stores: keys on one side only, other status, other metrics."""
    a, b = store_rows(ref), store_rows(got)
    problems = [f"row only in the reference: {a[k][0]} ({k[:12]})" for k in sorted(set(a) - set(b))]
    problems += [f"row only in the killed run: {b[k][0]} ({k[:12]})" for k in sorted(set(b) - set(a))]
    for key in sorted(set(a) & set(b)):
        label, status, metrics = a[key]
        if status != b[key][1]:
            problems.append(f"{label}: status {status} vs {b[key][1]}")
        other = b[key][2]
        for name in sorted(set(metrics) | set(other)):
            if name not in metrics or name not in other or not same_number(metrics[name], other[name]):
                problems.append(f"{label}: {name} {metrics.get(name)} vs {other.get(name)}")
    return problems


def digests(root: Path, pattern: str) -> dict[str, str]:
    """relative path -> sha256 of every file under ``root`` matching ``pattern``."""
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob(pattern)) if p.is_file()}


def compare_files(ref: Path, got: Path, pattern: str, what: str) -> list[str]:
    a, b = digests(ref, pattern), digests(got, pattern)
    problems = [f"{what} only in the reference: {k}" for k in sorted(set(a) - set(b))]
    problems += [f"{what} only in the killed run: {k}" for k in sorted(set(b) - set(a))]
    return problems + [f"{what} differs: {k}" for k in sorted(set(a) & set(b)) if a[k] != b[k]]


def _checkpoint_problems(out: Path) -> Iterator[str]:
    import torch

    for path in sorted((out / "models").rglob("*.pt")):
        try:
            state = torch.load(path, weights_only=True, map_location="cpu")
        except Exception as exc:
            yield f"unreadable checkpoint {path}: {type(exc).__name__}"
            continue
        if path.name == "model.pt" and not {"model", "meta"} <= set(state):
            yield f"model.pt without weights or meta: {path}"
        if path.name == "model.pt" and not (path.parent / "timing.json").is_file():
            yield f"model.pt without timing.json: {path}"
    for folder in sorted((out / "models").glob("*")):
        if folder.is_dir() and not (folder / "model.pt").is_file():
            yield f"model folder without model.pt: {folder}"


def _mesh_problems(out: Path) -> Iterator[str]:
    import trimesh

    for path in sorted((out / "meshes").rglob("*.ply")):
        try:
            mesh = trimesh.load(path, force="mesh", process=False)
            if len(mesh.faces) == 0:
                yield f"empty mesh {path}"
        except Exception as exc:
            yield f"unreadable mesh {path}: {type(exc).__name__}"
    with sqlite3.connect(f"file:{out / 'results.sqlite'}?mode=ro", uri=True) as con:
        for (mesh_path,) in con.execute("SELECT mesh_path FROM results WHERE status = 'ok'"):
            if not (out.parent / mesh_path).is_file():
                yield f"a row names a missing mesh: {mesh_path}"
        if con.execute("PRAGMA integrity_check").fetchone()[0] != "ok":
            yield "results.sqlite fails its integrity check"


def _report_problems(out: Path, experiments: tuple[str, ...]) -> Iterator[str]:
    index = out / "report" / "index.html"
    if not index.is_file():
        yield "no report/index.html"
    else:
        text = index.read_text().strip()
        if not (text.startswith("<!DOCTYPE html>") and text.endswith("</html>")):
            yield "report/index.html is not a whole page"
        if oct(index.stat().st_mode & 0o777) != oct(0o644):
            yield f"report/index.html has mode {oct(index.stat().st_mode & 0o777)}, not 0o644"
    try:
        plan = json.loads((out / "plan.json").read_text())
        if plan["experiments"] != list(experiments):
            yield f"plan.json lists {plan['experiments']}"
        missing = set(plan["needed"]) - set(plan["jobs"])
        if missing:
            yield f"plan.json lacks the jobs {sorted(missing)}"
    except (OSError, ValueError, KeyError) as exc:
        yield f"plan.json unreadable: {type(exc).__name__}"


def _dataset_problems(data: Path) -> Iterator[str]:
    from data_gen.shapefiles import is_complete, load_shape

    for dataset in sorted(p for p in data.iterdir() if p.is_dir()):
        if not (dataset / "manifest.json").is_file():
            yield f"{dataset}: no manifest.json"
        for listing in sorted(dataset.glob("*/*.lst")):
            for name in listing.read_text().split():
                shape = listing.parent / name
                if not is_complete(shape):
                    yield f"incomplete shape {shape}"
                    continue
                s = load_shape(shape)
                n, m, k = len(s.surface_points), len(s.uniform_points), len(s.near_points)
                if (s.surface_points.shape != (n, 3) or s.surface_normals.shape != (n, 3) or n == 0
                        or s.uniform_points.shape != (m, 3) or s.uniform_occupancy.shape != (m,) or m == 0
                        or s.near_points.shape != (k, 3) or s.near_occupancy.shape != (k,)
                        or len(s.mesh.faces) == 0):
                    yield f"shape with inconsistent arrays {shape}"


def leftovers(folder: Path, experiments: tuple[str, ...]) -> list[str]:
    """Everything half-written or missing in one reproduction folder."""
    problems = [f"temporary left: {p}" for p in temporaries(folder)]
    problems += list(_checkpoint_problems(folder / "out"))
    problems += list(_mesh_problems(folder / "out"))
    problems += list(_report_problems(folder / "out", experiments))
    problems += list(_dataset_problems(folder / "data"))
    return problems


def summary_of(run: Run) -> str:
    """What a call did: shapes built, trainings started, rows added (counted on disk, so a killed call
    is credited too), and whether it finished its report."""
    first, last = run.samples[0], run.samples[-1]
    trained = sum(line.startswith("train ") for line in run.lines)
    report = any(line.startswith("report: ") for line in run.lines)
    return (f"{last[1] - first[1]} shapes built, {trained} trainings started, {last[2] - first[2]} rows added"
            f"{', report' if report else ''}")


def battery(config: BatteryConfig) -> int:
    """Run the battery; print its table; 0 when everything matches and nothing is left over."""
    from benchmarks.experiments import PRESETS, experiments

    exps = tuple(e.name for e in experiments(PRESETS[config.preset], config.experiments))
    work = config.workdir
    if work.exists():
        shutil.rmtree(work)
    (work / "logs").mkdir(parents=True)
    snapshot_code(work)
    layout = Layout.of(config)
    rng = random.Random(config.seed)
    print(f"command (in {work}/ref and {work}/kill): {' '.join(command(config))}", flush=True)

    ref = execute(config, work / "ref", layout, Run(0), None, work / "logs" / "ref.log")
    print(f"reference: rc {ref.rc}, {ref.seconds:.1f} s; "
          + ", ".join(f"{p} {ref.in_phase[p]:.1f} s" for p in PHASES), flush=True)
    if ref.rc != 0:
        print("the uninterrupted run failed; see logs/ref.log")
        return 1

    runs: list[Run] = []
    reference = reference_of(ref)
    report_s = reference.report_s
    plan = plan_kills(rng, config, reference, (max(ref.in_phase["train"], 1e-3), max(ref.in_phase["evaluate"], 1e-3)))
    print("planned: " + "; ".join(describe(k, reference) for k in plan), flush=True)
    # a call that finishes before its kill is due is followed by another with the same kill (a few at most)
    while len([r for r in runs if r.killed_in]) < config.kills and len(runs) < config.kills + 5:
        kill = plan[len([r for r in runs if r.killed_in])]
        run = execute(config, work / "kill", layout, Run(len(runs) + 1, kill.phase),
                      Trigger(kill, reference, report_s), work / "logs" / f"run{len(runs) + 1:02d}.log")
        if run.rc == 0:
            report_s = min(report_s, max(run.in_phase["report"], 0.05))
        run.temporaries_after = len(temporaries(work / "kill"))
        run.rows_after = len(store_rows(work / "kill" / "out" / "results.sqlite"))
        runs.append(run)
        print(f"run {run.index:2d}: target {describe(kill, reference):32s} -> "
              + (f"killed in {run.killed_in} at {run.killed_at:.1f} s" if run.killed_in else f"exited rc {run.rc}")
              + f"; {summary_of(run)}; {run.rows_after} rows stored, {run.temporaries_after} temporaries",
              flush=True)
    final = execute(config, work / "kill", layout, Run(len(runs) + 1), None, work / "logs" / "final.log")
    runs.append(final)
    return verdict(config, exps, ref, runs)


def verdict(config: BatteryConfig, exps: tuple[str, ...], ref: Run, runs: list[Run]) -> int:
    """Print the table and the comparisons; the exit status."""
    work = config.workdir
    killed = [r for r in runs if r.killed_in]
    final = runs[-1]
    print("\n run  target    killed in   at (s)  outcome of this call                                  rows  temps")
    for r in runs:
        at = f"{r.killed_at:7.1f}" if r.killed_in else "      -"
        outcome = f"{'SIGKILL' if r.killed_in else f'rc {r.rc}'}: {summary_of(r)}"
        print(f" {r.index:3d}  {r.target or '-':8s}  {r.killed_in or '-':10s} {at}  {outcome:52s} "
              f"{r.rows_after if r is not final else len(store_rows(work / 'kill/out/results.sqlite')):5d}  "
              f"{r.temporaries_after if r is not final else len(temporaries(work / 'kill')):5d}")
    per_phase = {p: sum(r.killed_in == p for r in killed) for p in PHASES}
    print(f"\nkills: {len(killed)} ({', '.join(f'{p} {n}' for p, n in per_phase.items())}); "
          f"killed calls {sum(r.seconds for r in killed):.1f} s, final call {final.seconds:.1f} s (rc {final.rc}), "
          f"reference {ref.seconds:.1f} s")
    problems = [] if final.rc == 0 else [f"the final call exited with {final.rc}"]
    problems += [f"no kill landed in {p}" for p, n in per_phase.items() if n == 0]
    a, b = store_rows(work / "ref/out/results.sqlite"), store_rows(work / "kill/out/results.sqlite")
    diffs = compare_stores(work / "ref/out/results.sqlite", work / "kill/out/results.sqlite")
    print(f"store: reference {len(a)} rows, killed run {len(b)} rows, {len(set(a) & set(b))} keys in common, "
          f"{len(diffs)} differences (keys, status and every metric compared exactly)")
    problems += diffs
    data_diffs = compare_files(work / "ref/data", work / "kill/data", "*", "dataset file")
    model_diffs = compare_files(work / "ref/out/models", work / "kill/out/models", "model.pt", "model.pt")
    print(f"datasets: {len(digests(work / 'ref/data', '*'))} files, {len(data_diffs)} differences; "
          f"models: {len(digests(work / 'ref/out/models', 'model.pt'))} model.pt, {len(model_diffs)} differences")
    problems += data_diffs + model_diffs
    for side in ("ref", "kill"):
        found = leftovers(work / side, exps)
        print(f"leftovers in {side}/: {len(found)}")
        problems += found
    for p in problems:
        print(f"  PROBLEM: {p}")
    print("PASS" if not problems else f"FAIL ({len(problems)} problems)")
    return 0 if not problems else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.kill_battery", description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--experiments", nargs="+", default=["table2", "table6"],
                        help="experiments to reproduce (default: table2 table6, cheap on smoke: two fine-tuned "
                             "models and one trained from scratch, two settings, six rows each)")
    parser.add_argument("--preset", default="smoke")
    parser.add_argument("--kills", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--workdir", type=Path, default=Path("results/kill_battery"))
    parser.add_argument("--threads", type=int, default=1, help="training threads of the reproduction")
    args = parser.parse_args(argv)
    config = BatteryConfig(tuple(args.experiments), args.preset, args.kills, args.seed, args.workdir.resolve(),
                           args.threads)
    return battery(config)


if __name__ == "__main__":
    sys.exit(main())
