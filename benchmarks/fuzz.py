"""Fuzzing the user-facing entry points with malformed clouds, meshes and files.

Five targets, each a property checked on inputs that ``hypothesis`` draws:

- ``read_cloud``: PLY/XYZ/NPZ/OBJ/OFF/STL files, valid, with NaN/inf, truncated or garbage;
- ``reconstruct``: ``nkf-bench reconstruct`` on clouds that are empty, tiny, collinear, coplanar,
  duplicated, huge or tiny in scale, with NaN/inf points or zero normals;
- ``ingest``: ``datagen --meshes`` on one-face, flipped, open, touching, NaN, truncated and garbage meshes;
- ``metrics``: the metric suite on such meshes as predictions;
- ``report``: the HTML report of stores with odd names, NaN metrics, failed rows and broken files.

The property is the same everywhere: the call succeeds with a sane result, or
fails with the project's own error type, whose message is one line naming the
file, and leaves no file behind.  Anything else (another exception, a crash
of the process, a partial file) is a failure.  The test suite runs a few
dozen examples per target (``tests/test_fuzz.py``); this script runs many::

    python -m benchmarks.fuzz --examples 10000        # split over the five targets

``hypothesis`` is needed (``pip install -e '.[test]'``).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import trimesh

try:
    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st
except ImportError as exc:  # pragma: no cover - the message is the point
    raise SystemExit("benchmarks.fuzz needs hypothesis: pip install -e '.[test]'") from exc

# ---------------------------------------------------------------- arrays and clouds

FLOATS = st.sampled_from([0.0, 1.0, -1.0, 1e-30, 1e30, 1e300, np.nan, np.inf, -np.inf, 0.5, 3.0])


@st.composite
def clouds(draw, max_points: int = 300) -> tuple[np.ndarray, np.ndarray]:
    """(points (n, 3), normals (n, 3)) float64 of a degenerate or hostile kind."""
    n = draw(st.integers(0, max_points))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    kind = draw(st.sampled_from(["sphere", "gaussian", "collinear", "coplanar", "duplicate", "few",
                                 "huge_offset", "tiny", "huge_scale"]))
    if kind == "sphere":
        points = rng.normal(size=(n, 3))
        points /= np.maximum(np.linalg.norm(points, axis=1, keepdims=True), 1e-12)
    elif kind == "collinear":
        points = rng.uniform(-1, 1, (n, 1)) * rng.normal(size=(1, 3)) + rng.normal(size=(1, 3))
    elif kind == "coplanar":
        points = np.column_stack([rng.uniform(-1, 1, (n, 2)), np.zeros(n)]) @ _rotation(rng)
    elif kind == "duplicate":
        points = np.repeat(rng.normal(size=(1, 3)), n, axis=0)
    elif kind == "few":
        points = rng.normal(size=(3, 3))[rng.integers(0, 3, n)]
    else:
        points = rng.normal(size=(n, 3))
        points = {"huge_offset": points * 1e-3 + 1e12, "tiny": points * 1e-12,
                  "huge_scale": points * 1e30}.get(kind, points)
    normals = points - points.mean(axis=0) if n else np.zeros((0, 3))
    if draw(st.booleans()):
        normals = rng.normal(size=(n, 3))
    if n and draw(st.booleans()):  # poison a few entries
        for _ in range(draw(st.integers(1, 4))):
            target = normals if draw(st.booleans()) else points
            target[rng.integers(0, n), rng.integers(0, 3)] = draw(FLOATS)
    if n and draw(st.integers(0, 9)) == 0:
        normals[rng.integers(0, n)] = 0.0
    return np.asarray(points, dtype=np.float64), np.asarray(normals, dtype=np.float64)


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q


@st.composite
def meshes(draw) -> trimesh.Trimesh:
    """A triangle mesh of a degenerate or broken kind (process=False: kept as drawn)."""
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    kind = draw(st.sampled_from(["one_face", "box", "flipped_box", "open_box", "soup", "touching_boxes",
                                 "sphere", "degenerate", "duplicate_faces", "huge", "nan_vertex", "inside_out"]))
    if kind == "one_face":
        mesh = trimesh.Trimesh(rng.normal(size=(3, 3)), [[0, 1, 2]], process=False)
    elif kind == "soup":
        m = draw(st.integers(1, 60))
        mesh = trimesh.Trimesh(rng.normal(size=(3 * m, 3)), np.arange(3 * m).reshape(m, 3), process=False)
    elif kind == "touching_boxes":  # two cubes sharing one edge: non-manifold after a vertex merge
        a = trimesh.creation.box()
        b = trimesh.creation.box()
        b.apply_translation([1.0, 1.0, 0.0])
        mesh = trimesh.util.concatenate([a, b])
    elif kind == "sphere":
        mesh = trimesh.creation.icosphere(subdivisions=draw(st.integers(0, 2)))
    else:
        mesh = trimesh.creation.box(extents=rng.uniform(0.1, 2.0, 3))
    vertices = np.array(mesh.vertices, dtype=np.float64)
    faces = np.array(mesh.faces, dtype=np.int64)
    if kind == "flipped_box":
        flip = rng.random(len(faces)) < 0.5
        faces[flip] = faces[flip][:, ::-1]
    elif kind == "inside_out":
        faces = faces[:, ::-1]
    elif kind == "open_box":
        faces = faces[draw(st.integers(1, len(faces) - 1)):]
    elif kind == "degenerate":
        faces = np.vstack([faces, [[0, 0, 1], [1, 2, 1]]])
        vertices = np.vstack([vertices, vertices[:1], vertices[:1]])
        faces = np.vstack([faces, [[len(vertices) - 2, len(vertices) - 1, 0]]])
    elif kind == "duplicate_faces":
        faces = np.vstack([faces, faces[: draw(st.integers(1, len(faces)))]])
    elif kind == "huge":
        vertices = vertices * draw(st.sampled_from([1e-20, 1e20, 1e150])) + draw(st.sampled_from([0.0, 1e10]))
    elif kind == "nan_vertex":
        vertices[rng.integers(0, len(vertices))] = draw(st.sampled_from([np.nan, np.inf]))
    return trimesh.Trimesh(vertices, faces, process=False)


# ---------------------------------------------------------------- files

def _ply_cloud(points: np.ndarray, normals: np.ndarray | None, binary: bool) -> bytes:
    columns = np.hstack([points, normals]) if normals is not None else points
    names = ["x", "y", "z"] + (["nx", "ny", "nz"] if normals is not None else [])
    header = (f"ply\nformat {'binary_little_endian' if binary else 'ascii'} 1.0\n"
              f"element vertex {len(points)}\n" + "".join(f"property float {n}\n" for n in names) + "end_header\n")
    if binary:
        return header.encode() + np.ascontiguousarray(columns, dtype="<f4").tobytes()
    return header.encode() + "".join(" ".join(repr(float(v)) for v in row) + "\n" for row in columns).encode()


def _mesh_bytes(mesh: trimesh.Trimesh, file_type: str) -> bytes:
    with contextlib.suppress(Exception):  # trimesh may refuse to export a broken mesh: then write garbage
        data = mesh.export(file_type=file_type)
        return data.encode() if isinstance(data, str) else bytes(data)
    return b"\x00not a mesh"


@st.composite
def files(draw, for_meshes: bool = False) -> tuple[str, bytes]:
    """(suffix, content) of a file a user might hand over, damaged or not."""
    suffixes = [".ply", ".obj", ".off", ".stl", ".glb"] if for_meshes else \
        [".ply", ".xyz", ".txt", ".csv", ".npz", ".obj", ".off", ".stl"]
    suffix = draw(st.sampled_from(suffixes))
    style = draw(st.sampled_from(["valid", "valid", "truncated", "corrupted", "garbage", "empty"]))
    if style == "garbage":
        return suffix, draw(st.binary(min_size=1, max_size=400))
    if style == "empty":
        return suffix, b""
    if suffix in (".obj", ".off", ".stl", ".glb") or (suffix == ".ply" and (for_meshes or draw(st.booleans()))):
        content = _mesh_bytes(draw(meshes()), suffix[1:])
    elif suffix == ".ply":
        points, normals = draw(clouds(max_points=60))
        content = _ply_cloud(points, normals if draw(st.booleans()) else None, draw(st.booleans()))
    elif suffix == ".npz":
        points, normals = draw(clouds(max_points=60))
        buffer = io.BytesIO()
        arrays = {"points": points, "normals": normals[:, : draw(st.integers(1, 3))] if len(normals) else normals}
        if draw(st.booleans()):
            arrays.pop(draw(st.sampled_from(["points", "normals"])))
        np.savez(buffer, **arrays)
        content = buffer.getvalue()
    else:
        points, normals = draw(clouds(max_points=60))
        columns = draw(st.integers(1, 7))
        rows = np.hstack([points, normals, np.ones((len(points), 1))])[:, :columns]
        text = "\n".join(("," if suffix == ".csv" else " ").join(repr(float(v)) for v in row) for row in rows)
        if draw(st.booleans()):
            text += "\n1 2 three nan inf\n"
        content = text.encode()
    if style == "truncated" and content:
        content = content[: draw(st.integers(0, len(content) - 1))]
    elif style == "corrupted" and content:
        data = bytearray(content)
        for _ in range(draw(st.integers(1, 8))):
            data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
        content = bytes(data)
    return suffix, content


# ---------------------------------------------------------------- the properties

class FuzzFailure(AssertionError):
    """A target broke its contract on one input."""


def check_message(exc: BaseException, must_name: str | None) -> None:
    text = str(exc)
    if "\n" in text or not text.strip():
        raise FuzzFailure(f"error message is not one line: {text!r}")
    if must_name is not None and must_name not in text:
        raise FuzzFailure(f"error message does not name {must_name}: {text!r}")


def leftovers(folder: Path, keep: set[str]) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name not in keep)


def check_read_cloud(suffix: str, content: bytes) -> str:
    from benchmarks.reconstruct import read_cloud
    from nkf.interface import InputError

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"cloud{suffix}"
        path.write_bytes(content)
        try:
            points, normals = read_cloud(path, mesh_samples=200)
        except InputError as exc:
            check_message(exc, str(path))
            return "error"
    if points.ndim != 2 or points.shape[1] != 3 or (normals is not None and normals.shape != points.shape):
        raise FuzzFailure(f"read_cloud returned shapes {points.shape} / {None if normals is None else normals.shape}")
    return "ok"


def check_reconstruct(points: np.ndarray, normals: np.ndarray, method: str, resolution: int) -> str:
    """``nkf-bench reconstruct`` in-process: a mesh file on success, nothing and one line on failure."""
    from benchmarks import cli

    overrides = {"spsr": ["--set", "spsr.depth=6"]}.get(method, [])
    with tempfile.TemporaryDirectory() as tmp:
        source = Path(tmp) / "scan.ply"
        source.write_bytes(_ply_cloud(points, normals, binary=False))
        out = Path(tmp) / "mesh.ply"
        stderr = io.StringIO()
        with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = cli.main(["reconstruct", str(source), "-o", str(out), "--method", method,
                                 "--resolution", str(resolution), *overrides])
            except SystemExit as exc:  # argparse
                code = exc.code
        extra = leftovers(Path(tmp), {"scan.ply", "mesh.ply"})
        if extra:
            raise FuzzFailure(f"reconstruct left {extra} behind")
        if code == 0:
            mesh = trimesh.load(out, force="mesh")
            if not np.isfinite(mesh.vertices).all() or len(mesh.faces) == 0:
                raise FuzzFailure("reconstruct wrote a mesh with no faces or non-finite vertices")
            return "ok"
        if out.exists():
            raise FuzzFailure(f"reconstruct failed (exit {code}) but wrote {out.name}")
        lines = [line for line in stderr.getvalue().splitlines() if line.strip()]
        if len(lines) != 1 or str(source) not in lines[0]:
            raise FuzzFailure(f"reconstruct failed without one line naming the input: {lines}")
        return "error"


def check_ingest(suffix: str, content: bytes) -> str:
    from data_gen.ingest import IngestError, ingest

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"shape{suffix}"
        path.write_bytes(content)
        try:
            result = ingest(path, resolution=24)
        except IngestError as exc:
            check_message(exc, str(path))
            return "error"
    merged = trimesh.Trimesh(result.mesh.vertices, result.mesh.faces, process=True)
    if not (merged.is_watertight and merged.is_winding_consistent and merged.volume > 0):
        raise FuzzFailure(f"ingest returned a mesh that is not watertight after a vertex merge ({result.repairs})")
    if not np.isfinite(merged.vertices).all() or np.abs(merged.vertices).max() > 0.5 + 1e-6:
        raise FuzzFailure("ingest returned a mesh outside the unit frame")
    return "ok"


def check_datagen(entries: list[tuple[str, bytes]]) -> str:
    """``datagen --meshes DIR`` in-process: good files become shapes, bad ones skipped with a reason."""
    from benchmarks import cli

    with tempfile.TemporaryDirectory() as tmp:
        source = Path(tmp) / "in"
        source.mkdir()
        for i, (suffix, content) in enumerate(entries):
            (source / f"m{i}{suffix}").write_bytes(content)
        out = Path(tmp) / "out"
        with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = cli.main(["--no-progress", "datagen", "build", "--meshes", str(source), "--out", str(out),
                                 "--workers", "1", "--repair-resolution", "16", "--n-surface", "500",
                                 "--n-uniform", "500", "--n-near", "500"])
            except SystemExit as exc:  # argparse's error exit
                code = exc.code
        if code not in (0, 2, 3):
            raise FuzzFailure(f"datagen exited {code}")
        if code == 2:
            return "error"
        manifest = json.loads((out / "manifest.json").read_text())
        for entry in manifest.get("skipped", []):
            check_message(Exception(entry["reason"] if isinstance(entry, dict) else entry), None)
        stray = [p.name for p in (out / "local").glob(".*")] if (out / "local").is_dir() else []
        if stray:
            raise FuzzFailure(f"datagen left temporaries {stray}")
        for shape in (out / "local").glob("*/mesh.ply") if (out / "local").is_dir() else []:
            mesh = trimesh.load(shape)
            if not mesh.is_watertight:
                raise FuzzFailure(f"{shape} is not watertight after trimesh.load")
        return "ok" if code == 0 else "skipped"


_GROUND_TRUTH = None


def _ground_truth():
    global _GROUND_TRUTH
    if _GROUND_TRUTH is None:
        from benchmarks.metrics import GroundTruth
        from data_gen import occupancy

        sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.4)
        rng = np.random.default_rng(0)
        points, face = trimesh.sample.sample_surface(sphere, 2000, seed=rng)
        uniform = rng.uniform(-0.55, 0.55, (2000, 3))
        _GROUND_TRUTH = GroundTruth(points, sphere.face_normals[face], uniform,
                                    occupancy.inside(sphere.vertices, sphere.faces, uniform))
    return _GROUND_TRUTH


def check_metrics(mesh: trimesh.Trimesh) -> str:
    from benchmarks.metrics import evaluate_mesh

    metrics = evaluate_mesh(mesh, _ground_truth(), np.random.default_rng(0), n_samples=2000).as_dict()
    values = np.array(list(metrics.values()), dtype=float)
    if not np.isfinite(values).all():
        raise FuzzFailure(f"non-finite metrics {metrics}")
    if not (0 <= metrics["iou"] <= 1 and -1 <= metrics["normal_consistency"] <= 1 and metrics["chamfer_l1"] >= 0):
        raise FuzzFailure(f"metrics out of range {metrics}")
    return "ok" if metrics["iou"] > 0 else "empty"


@st.composite
def stores(draw) -> dict:
    """Rows (as dicts) and side files of a results folder."""
    names = st.text(min_size=1, max_size=12)
    experiments = st.sampled_from(["table1/noise0", "table1/noise0.005", "table2/partial", "table3/unseen",
                                   "table4/rooms", "table5/ablation", "table6/chairs", "fig9/density1000",
                                   "weighted/noise0.005"]) | names
    metric = st.floats(allow_nan=True, allow_infinity=True) | st.floats(0, 1)
    rows = draw(st.lists(st.fixed_dictionaries({
        "experiment": experiments, "method": st.sampled_from(["nkf", "ns", "spsr", "conv_onet", "onet"]) | names,
        "category": st.sampled_from(["chair", "airplane", "room"]) | names, "shape_id": names,
        "status": st.sampled_from(["ok", "failed"]), "value": metric,
        "mesh": st.sampled_from(["none", "garbage", "nan", "good"])}), min_size=1, max_size=12))
    plan = draw(st.sampled_from(["none", "valid", "wrong", "garbage"]))
    return {"rows": rows, "plan": plan, "compute": draw(st.sampled_from(["none", "valid", "garbage"]))}


def check_report(spec: dict) -> str:
    from benchmarks.metrics import METRICS
    from benchmarks.report import build_report
    from benchmarks.store import ResultRow, ResultStore

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        good = trimesh.creation.icosphere(subdivisions=2, radius=0.4)
        with ResultStore(root / "results.sqlite") as store:
            for i, r in enumerate(spec["rows"]):
                mesh_path = ""
                if r["mesh"] != "none":
                    mesh_path = str(root / f"m{i}.ply")
                    if r["mesh"] == "garbage":
                        Path(mesh_path).write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\n")
                    else:
                        mesh = good.copy()
                        if r["mesh"] == "nan":
                            mesh.vertices[0] = np.nan
                        mesh.export(mesh_path)
                metrics = {m: float(r["value"]) for m in METRICS}
                store.put(ResultRow(key=f"k{i}", experiment=r["experiment"], method=r["method"], config_hash="c",
                                    config={}, checkpoint_hash="none", dataset=str(root), category=r["category"],
                                    shape_id=r["shape_id"], input={"n_points": 1000}, status=r["status"],
                                    error="" if r["status"] == "ok" else "broke", metrics=metrics,
                                    timings={"fit": 0.1}, mesh_path=mesh_path))
        if spec["plan"] != "none":
            (root / "plan.json").write_text({"valid": '{"preset": {"name": "smoke"}, "jobs": {}, "needed": {}}',
                                             "wrong": '{"preset": "smoke", "jobs": [1]}'}.get(spec["plan"], "{x"))
        if spec["compute"] != "none":
            (root / "compute.jsonl").write_text('{"kind": "train", "what": "nkf", "wall_s": 3.0}\n'
                                                if spec["compute"] == "valid" else "[1, 2\n")
        try:
            page = build_report(root, root / "report")
        except (FileNotFoundError, ValueError) as exc:
            check_message(exc, None)
            if (root / "report" / "index.html").exists():
                raise FuzzFailure("the report failed but left an index.html") from None
            return "error"
        HTMLParser().feed(page.read_text())
        if not page.read_text().rstrip().endswith("</html>"):
            raise FuzzFailure("the report is not a complete page")
        return "ok"


# ---------------------------------------------------------------- running them

@dataclass(frozen=True)
class Target:
    name: str
    strategy: st.SearchStrategy
    check: Callable[..., str]
    share: float  # of the examples


TARGETS = (
    Target("read_cloud", files(), lambda v: check_read_cloud(*v), 0.40),
    Target("reconstruct", st.tuples(clouds(), st.sampled_from(["spsr", "ns", "ns", "spsr", "nkf"]),
                                    st.sampled_from([16, 24, 32])),
           lambda v: check_reconstruct(*v[0], v[1], v[2]), 0.20),
    Target("ingest", files(for_meshes=True), lambda v: check_ingest(*v), 0.15),
    Target("datagen", st.lists(files(for_meshes=True), min_size=1, max_size=3), check_datagen, 0.03),
    Target("metrics", meshes(), check_metrics, 0.17),
    Target("report", stores(), check_report, 0.05),
)


def run_target(target: Target, examples: int, seed: int | None = None) -> Counter:
    """Run ``examples`` inputs through one target; raises on the first broken contract."""
    outcomes: Counter = Counter()

    def body(value) -> None:
        outcomes[target.check(value)] += 1

    test = settings(max_examples=examples, deadline=None, database=None, derandomize=seed is None,
                    suppress_health_check=list(HealthCheck), print_blob=True)(given(target.strategy)(body))
    if seed is not None:
        from hypothesis import seed as hypothesis_seed

        test = hypothesis_seed(seed)(test)
    test()
    return outcomes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--examples", type=int, default=10_000, help="inputs in all, split over the targets")
    parser.add_argument("--targets", default=",".join(t.name for t in TARGETS))
    parser.add_argument("--seed", type=int, default=None, help="hypothesis seed (default: derandomised)")
    args = parser.parse_args(argv)
    chosen = [t for t in TARGETS if t.name in args.targets.split(",")]
    total_share = sum(t.share for t in chosen)
    print(f"{'target':12s} {'examples':>8s} {'seconds':>8s}  outcomes")
    failed, total = 0, 0
    for target in chosen:
        n = max(1, round(args.examples * target.share / total_share))
        start = time.perf_counter()
        try:
            outcomes = run_target(target, n, args.seed)
            status = ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items()))
        except Exception as exc:  # report the broken contract and go on with the next target
            failed += 1
            status = f"FAILED: {type(exc).__name__}: {exc}"
            outcomes = Counter()
        total += sum(outcomes.values())
        print(f"{target.name:12s} {n:8d} {time.perf_counter() - start:8.1f}  {status}", flush=True)
    print(f"{total} inputs run, {failed} targets failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
