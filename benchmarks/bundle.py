"""A results folder that rebuilds its report anywhere: the rows its page shows and the meshes it draws.

``nkf-bench report RESULTS -o OUT --bundle`` writes, beside ``OUT/index.html``:

- ``results.sqlite``: every row the page shows (the current one of each case; superseded rows stay behind);
- ``plan.json`` and ``compute.jsonl`` of RESULTS, as they are;
- ``pictured/``: the meshes the page's figures draw (reconstructions and ground truth), decimated as drawn,
  and ``meshes.json``, which maps the path a row (or its dataset) names to its copy there;
- ``datasets.json``: the settings (``dataset.json``) of each dataset the rows name, for the page's footer;
- ``curves.json``: the validations of each training history that plan.json names, for the convergence figure.

So OUT is a results folder itself: ``nkf-bench report OUT -o DIR`` rebuilds the same page on a machine that
has neither the datasets, the meshes nor the training histories (nor the checkout at the same path), and ``reproduce`` into a copy of OUT computes only the rows it does
not hold.  ``docs/leaderboard`` is one.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from pathlib import Path

import trimesh

from benchmarks.reconstruct import write_mesh_atomic
from benchmarks.store import ResultRow, ResultStore
from benchmarks.viewer import decimate
from data_gen.files import atomic_path, read_json, write_text_atomic
from data_gen.meshlab import MeshlabError
from data_gen.native import NativeCrash

INDEX = "meshes.json"
DATASETS = "datasets.json"
CURVES = "curves.json"
PICTURED = "pictured"
CARRIED = ("plan.json", "compute.jsonl")  # what the report reads beside the store


def read_index(folder: Path) -> dict[str, Path]:
    """The mesh copies of the bundle at ``folder``: the path a row names -> its copy ({} when it holds none).

    ValueError naming the file when ``meshes.json`` is not an index of copies inside ``folder``.
    """
    path = Path(folder) / INDEX
    names = read_json(path, {})
    if not isinstance(names, dict) or not all(isinstance(k, str) and v == copy_name(k) for k, v in names.items()):
        raise ValueError(f"{path}: not a mesh index written by `nkf-bench report --bundle`")
    return {named: Path(folder) / copy for named, copy in names.items()}


def read_datasets(folder: Path) -> dict[str, dict]:
    """The dataset settings the bundle at ``folder`` keeps: dataset folder a row names -> its dataset.json.

    {} when it keeps none; ValueError naming the file when ``datasets.json`` is not such a map.
    """
    path = Path(folder) / DATASETS
    settings = read_json(path, {})
    if not isinstance(settings, dict) or not all(isinstance(v, dict) for v in settings.values()):
        raise ValueError(f"{path}: not a map of dataset settings written by `nkf-bench report --bundle`")
    return settings


def read_curves(folder: Path) -> dict[str, list[dict[str, str]]]:
    """The validations the bundle at ``folder`` keeps: history.csv path plan.json names -> its validated rows.

    Each row holds ``step``, ``val_iou`` and the time columns of ``history.csv`` (``seconds``, ``cpu_seconds``), as
    written. {} when it keeps none; ValueError naming the file when ``curves.json`` is not such a map.
    """
    path = Path(folder) / CURVES
    curves = read_json(path, {})
    if not isinstance(curves, dict) or not all(
            isinstance(v, list) and all(isinstance(r, dict) and "val_iou" in r for r in v) for v in curves.values()):
        raise ValueError(f"{path}: not a map of validation curves written by `nkf-bench report --bundle`")
    return curves


def copy_name(named: str) -> str:
    """Where a bundle keeps its copy of the mesh a row names at ``named`` (relative to the bundle)."""
    return f"{PICTURED}/{hashlib.sha256(named.encode()).hexdigest()[:16]}.ply"


def write_bundle(rows: Sequence[ResultRow], drawn: dict[str, Path], datasets: dict[str, dict],
                 curves: dict[str, list[dict[str, str]]], source: Path, out: Path, max_faces: int) -> None:
    """Make ``out`` the bundle of a page built from the results folder ``source``.

    rows: the rows the page shows; drawn: every mesh its figures drew, the path named -> the file read;
    datasets: the settings of the datasets the page read (dataset folder -> its dataset.json), kept for the
    ones the rows name; curves: the validated rows of each training history the page drew (history path -> rows);
    max_faces: the faces a figure draws at most (copies are decimated to it: what the page shows).
    ``out`` may be ``source``: every mesh is read before any file of ``out`` is replaced.
    """
    source, out = Path(source), Path(out)
    copies: dict[str, tuple[str, trimesh.Trimesh]] = {}
    for named, path in sorted(drawn.items()):
        try:
            mesh = decimate(trimesh.load(path, force="mesh", process=False), max_faces)
        except (NativeCrash, MeshlabError):  # its view reads "no preview": nothing to keep
            continue
        if len(mesh.faces):
            copies[copy_name(named)] = (named, mesh)
    for name, (_, mesh) in copies.items():
        write_mesh_atomic(mesh, out / name, file_type="ply")
    for old in sorted((out / PICTURED).glob("*.ply")):
        if f"{PICTURED}/{old.name}" not in copies:  # a copy the page no longer draws
            old.unlink()
    write_text_atomic(out / INDEX, json.dumps({named: name for name, (named, _) in copies.items()},
                                              indent=1, sort_keys=True) + "\n", mode=0o644)
    named = {r.dataset for r in rows}
    write_text_atomic(out / DATASETS, json.dumps({d: v for d, v in datasets.items() if d in named},
                                                 indent=1, sort_keys=True) + "\n", mode=0o644)
    write_text_atomic(out / CURVES, json.dumps(curves, indent=1, sort_keys=True) + "\n", mode=0o644)
    with atomic_path(out / "results.sqlite", mode=0o644) as tmp:
        with ResultStore(tmp) as store:
            for row in rows:
                store.put(row)
    for name in CARRIED:
        if (source / name).is_file() and (source / name).resolve() != (out / name).resolve():
            write_text_atomic(out / name, (source / name).read_text(), mode=0o644)
