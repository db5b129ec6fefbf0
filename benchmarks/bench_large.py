"""Large inputs: the Nyström solve of Neural Splines and NKF beside the dense one, with time and peak memory.

    python -m benchmarks.bench_large [--objects] [--room] [--scan] [--cli]   (no flag: all four)

--objects  at ``--object-points`` (5000) points on a few test shapes: NS dense vs NS Nyström
           (fit seconds, mesh IoU of the two against each other and each against the ground truth
           occupancy of the shape's stored uniform points), at ``--object-resolution``^3.
--room     a ``--room-points`` (10,000) point smoke room to a 256^3 mesh with NKF (``--checkpoint``)
           and with NS: seconds by stage, peak RSS, IoU against the room's occupancy.
--scan     a ``--scan-points`` (100,000) point cloud sampled from a mesh (default: the smoke room's)
           through NS at each of ``--scan-resolutions`` (256 and 512).
--cli      the same 100k cloud written to an .npz and run through ``nkf-bench reconstruct --method ns``.

Every case runs in a fresh process, so its peak RSS (ru_maxrss) is its own; the peak before
extraction starts is reported beside it, to show which stage sets the peak.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import resource
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OBJECTS = ("airplane/test_00000", "chair/test_00000", "table/test_00000")


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _in_fresh_process(fn, *args) -> Any:
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def _iou_against(mesh, points: np.ndarray, reference: np.ndarray) -> float:
    from data_gen import occupancy

    if len(mesh.faces) == 0:
        return 0.0
    return occupancy.iou(occupancy.inside(mesh.vertices, mesh.faces, points), reference)


def _occupancy(mesh, points: np.ndarray) -> np.ndarray:
    from data_gen import occupancy

    return occupancy.inside(mesh.vertices, mesh.faces, points) if len(mesh.faces) else np.zeros(len(points), bool)


def _cloud(dataset: Path, shape: str, n: int) -> tuple[np.ndarray, np.ndarray]:
    from data_gen.inputs import InputSpec, shape_input
    from data_gen.shapefiles import load_shape

    s = load_shape(dataset / shape)
    cloud = shape_input(s.surface_points, s.surface_normals, shape, InputSpec(n))
    return cloud.points, cloud.normals


def sampled_cloud(mesh_path: Path, n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """``n`` area-uniform points with face normals from the mesh at ``mesh_path``, float64."""
    import trimesh

    mesh = trimesh.load(mesh_path, force="mesh", process=False)
    points, face = trimesh.sample.sample_surface(mesh, n, seed=np.random.default_rng(seed))
    return np.asarray(points, dtype=np.float64), np.asarray(mesh.face_normals[face], dtype=np.float64)


def _reconstruct_case(method: str, overrides: dict, points: np.ndarray, normals: np.ndarray, resolution: int,
                      threads: int, reference: tuple[np.ndarray, np.ndarray] | None,
                      keep_mesh: bool = False) -> dict[str, Any]:
    """One reconstruction in this (fresh) process: stage seconds, peak RSS, IoU against ``reference``.

    reference: (uniform points (k, 3), occupancy (k,)) of the ground truth, or None.
    keep_mesh: also return the mesh's 'vertices' and 'faces' arrays.
    """
    import torch

    torch.set_num_threads(threads)
    import baselines.neural_splines as ns_module
    import nkf.learned as learned_module
    from benchmarks.methods import build
    from nkf.extraction import ExtractionConfig

    # the peak RSS when extraction starts is the fit's: the methods look extract_mesh up in their own
    # modules, so a wrapper there notes it (in this throw-away process only)
    before: list[float] = []
    real_extract = ns_module.extract_mesh

    def extract(field, config, hint_points=None):
        before.append(_peak_mb())
        return real_extract(field, config, hint_points)

    ns_module.extract_mesh = learned_module.extract_mesh = extract
    overrides = dict(overrides)
    dense = overrides.pop("dense", False)
    nkf_centres = overrides.pop("nkf_centres", None)
    runner, _ = build(method, overrides)
    model = getattr(runner, "model", None)
    if model is not None and (dense or nkf_centres):
        solver = model.solver
        if dense:
            solver = dataclasses.replace(solver, dense_max_centres=2**62)
        if nkf_centres:
            solver = dataclasses.replace(solver, nystrom=dataclasses.replace(solver.nystrom, centres=nkf_centres))
        model.solver = solver
    start = time.perf_counter()
    result = runner.reconstruct(points, normals, ExtractionConfig(resolution=resolution))
    row: dict[str, Any] = {"method": method, "points": len(points), "resolution": resolution,
                           "total_s": time.perf_counter() - start,
                           **{f"{k}_s": v for k, v in result.timings.items()},
                           "evaluations": result.info.get("evaluations"), "faces": len(result.mesh.faces),
                           "peak_rss_mb": _peak_mb(), "peak_before_extraction_mb": before[0] if before else float("nan"),
                           "grid_mb": (resolution + 1) ** 3 * 4 / 2**20}
    info = dict(getattr(model, "last_solve", {})) if model is not None else dict(result.info)
    row.update({k: info[k] for k in ("solver", "centres", "cg_iterations", "cg_residual") if k in info})
    if reference is not None:
        row["iou_gt"] = _iou_against(result.mesh, *reference)
    if keep_mesh:
        row["vertices"], row["faces_array"] = np.asarray(result.mesh.vertices), np.asarray(result.mesh.faces)
    return row


def _print_row(label: str, row: dict[str, Any]) -> None:
    stages = ", ".join(f"{k[:-2]} {row[k]:.1f}s" for k in ("fit_s", "encoder_s", "solve_s", "evaluation_s",
                                                              "marching_cubes_s") if k in row)
    solver = row.get("solver", "?")
    extra = f", {row['centres']} centres" if "centres" in row else ""
    if "cg_iterations" in row:
        extra += f", {row['cg_iterations']} CG steps (residual {row['cg_residual']:.0e})"
    iou = f", IoU vs GT {row['iou_gt']:.4f}" if "iou_gt" in row else ""
    before = row.get("peak_before_extraction_mb")
    print(f"  {label:<24} {row['total_s']:7.1f}s total ({stages}); {solver}{extra}; {row['evaluations']} evaluations"
          f"{iou}; peak RSS {row['peak_rss_mb'] / 1024:.2f} GB (before extraction {before / 1024:.2f} GB, "
          f"grid {row['grid_mb']:.0f} MB)", flush=True)


def objects(args) -> None:
    import trimesh

    from data_gen import occupancy
    from data_gen.shapefiles import load_shape

    print(f"\n== objects: {args.object_points} points, NS dense vs Nyström, {args.object_resolution}^3 ==")
    gaps = []
    for shape in args.shapes.split(","):
        s = load_shape(args.dataset / shape)
        points, normals = _cloud(args.dataset, shape, args.object_points)
        rows = {solver: _in_fresh_process(_reconstruct_case, "ns", {**_ns_overrides(args), "solver": solver}, points,
                                          normals, args.object_resolution, args.threads,
                                          (s.uniform_points, s.uniform_occupancy), True)
                for solver in ("dense", "nystrom")}
        occ = {k: _occupancy(trimesh.Trimesh(r.pop("vertices"), r.pop("faces_array"), process=False), s.uniform_points)
               for k, r in rows.items()}
        print(f"{shape}:")
        for solver in ("dense", "nystrom"):
            _print_row(solver, rows[solver])
        gap = rows["dense"]["iou_gt"] - rows["nystrom"]["iou_gt"]
        gaps.append(gap)
        print(f"  IoU(Nyström mesh, dense mesh) {occupancy.iou(occ['nystrom'], occ['dense']):.4f}; IoU vs GT: dense "
              f"{rows['dense']['iou_gt']:.4f}, Nyström {rows['nystrom']['iou_gt']:.4f} (gap {gap:+.4f}); "
              f"fit {rows['dense']['fit_s']:.1f}s dense, {rows['nystrom']['fit_s']:.1f}s Nyström", flush=True)
    print(f"IoU vs GT, dense - Nyström: largest {max(gaps):+.4f}, mean {np.mean(gaps):+.4f} "
          f"(target: within 0.005)")


def _ns_overrides(args) -> dict:
    return {} if args.ns_centres is None else {"nystrom_centres": args.ns_centres}


def room(args) -> None:
    from data_gen.shapefiles import load_shape

    print(f"\n== room: {args.room_shape} at {args.room_points} points to {args.room_resolution}^3 ==")
    s = load_shape(args.dataset / args.room_shape)
    points, normals = _cloud(args.dataset, args.room_shape, args.room_points)
    reference = (s.uniform_points, s.uniform_occupancy)
    nkf = {"checkpoint": str(args.checkpoint), "device": "cpu"}
    if args.nkf_centres is not None:
        nkf["nkf_centres"] = args.nkf_centres
    cases = {"nkf": ("nkf", nkf), "ns": ("ns", _ns_overrides(args)), "nkf-dense": ("nkf", {**nkf, "dense": True})}
    for method in args.room_methods.split(","):
        row = _in_fresh_process(_reconstruct_case, *cases[method], points, normals, args.room_resolution,
                                args.threads, reference)
        _print_row(method, row)
        print(f"  {method}: {'within' if row['total_s'] <= 100 else 'over'} the 100 s target, peak RSS "
              f"{'within' if row['peak_rss_mb'] <= 8192 else 'over'} 8 GB", flush=True)


def _scan_cloud(args) -> tuple[np.ndarray, np.ndarray]:
    mesh = args.scan_mesh or (args.dataset / args.room_shape / "mesh.ply")
    return sampled_cloud(mesh, args.scan_points)


def scan(args) -> None:
    points, normals = _scan_cloud(args)
    print(f"\n== scan: {len(points)} points sampled from {args.scan_mesh or args.dataset / args.room_shape / 'mesh.ply'}, NS ==")
    for resolution in (int(r) for r in args.scan_resolutions.split(",")):
        row = _in_fresh_process(_reconstruct_case, "ns", _ns_overrides(args), points, normals, resolution,
                                args.threads, None)
        _print_row(f"ns at {resolution}^3", row)


def cli(args) -> None:
    points, normals = _scan_cloud(args)
    with tempfile.TemporaryDirectory() as tmp:
        cloud = Path(tmp) / "scan.npz"
        np.savez(cloud, points=points, normals=normals)
        out = Path(tmp) / "scan.ply"
        command = [str(Path(sys.executable).with_name("nkf-bench")), "reconstruct", str(cloud), "-o", str(out),
                   "--method", "ns", "--resolution", str(args.cli_resolution)]
        if args.ns_centres is not None:
            command += ["--set", f"ns.nystrom_centres={args.ns_centres}"]
        print(f"\n== cli: {' '.join(command[1:])} ({len(points)} points) ==", flush=True)
        timed = ["/usr/bin/time", "-v", *command] if Path("/usr/bin/time").is_file() else command
        env = {**os.environ, "OMP_NUM_THREADS": str(args.threads)}
        start = time.perf_counter()
        done = subprocess.run(timed, capture_output=True, text=True, env=env)
        wall = time.perf_counter() - start
        peak = next((line.split(":")[-1].strip() for line in done.stderr.splitlines()
                     if "Maximum resident set size" in line), None)
        peak_gb = f"{int(peak) / 2**20:.2f} GB" if peak else \
            f"{resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20:.2f} GB"
        print(f"  exit {done.returncode} in {wall:.1f}s, peak RSS {peak_gb}: {done.stdout.strip()}")
        if done.returncode:
            print("  " + "\n  ".join(done.stderr.strip().splitlines()[-5:]))
        print(f"  {'within' if wall <= 600 else 'over'} the 10 min target", flush=True)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    for flag in ("objects", "room", "scan", "cli"):
        parser.add_argument(f"--{flag}", action="store_true", help=f"run the {flag} section")
    parser.add_argument("--dataset", type=Path, default=ROOT / "data" / "smoke")
    parser.add_argument("--shapes", default=",".join(OBJECTS), help="comma-separated test shapes of --objects")
    parser.add_argument("--object-points", type=int, default=5000)
    parser.add_argument("--object-resolution", type=int, default=128)
    parser.add_argument("--room-shape", default="room/test_00000")
    parser.add_argument("--room-points", type=int, default=10_000)
    parser.add_argument("--room-resolution", type=int, default=256)
    parser.add_argument("--room-methods", default="nkf,ns",
                        help="of nkf, ns, nkf-dense (NKF with its dense solve, for the IoU it gives up; slow)")
    parser.add_argument("--nkf-centres", type=int, help="override NKF's InferenceSolver nystrom centres")
    parser.add_argument("--checkpoint", type=Path, default=ROOT / "checkpoints" / "nkf.pt")
    parser.add_argument("--scan-mesh", type=Path, help="mesh to sample the scan from (default: the room's)")
    parser.add_argument("--scan-points", type=int, default=100_000)
    parser.add_argument("--scan-resolutions", default="256,512")
    parser.add_argument("--cli-resolution", type=int, default=256)
    parser.add_argument("--ns-centres", type=int, help="override NeuralSplinesConfig.nystrom_centres")
    parser.add_argument("--threads", type=int, default=2, help="torch threads per case (default 2)")
    args = parser.parse_args(argv)
    sections = [name for name in ("objects", "room", "scan", "cli") if getattr(args, name)] or \
        ["objects", "room", "scan", "cli"]
    import torch

    torch.set_num_threads(args.threads)
    from benchmarks.provenance import cpu_name

    print(f"machine: {cpu_name()}, {os.cpu_count()} cores; torch threads {args.threads} per case; "
          f"load average {os.getloadavg()[0]:.1f} at start (timings are indicative on a shared machine)")
    for name in sections:
        globals()[name](args)


if __name__ == "__main__":
    main()
