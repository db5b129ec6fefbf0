"""A PNG contact sheet of a dataset: a row per category, a few shapes each."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh


_LIGHT = np.array([0.35, 0.8, 0.5]) / np.linalg.norm([0.35, 0.8, 0.5])


def _shape_dirs(data: Path, category: str, per_category: int) -> list[Path]:
    dirs = sorted(p for p in (data / category).iterdir() if (p / "mesh.ply").is_file())
    # prefer test shapes, then the others, so the sheet shows what gets evaluated
    dirs.sort(key=lambda p: (not p.name.startswith("test"), p.name))
    return dirs[:per_category]


def _draw(ax, mesh: trimesh.Trimesh, title: str) -> None:
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    v, f = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, max_edge=0.04)
    m = trimesh.Trimesh(v, f, process=False)
    # plot axes (z, x, y): world +y is up on the page, the object's front (+z) faces the viewer
    tri = m.vertices[m.faces][:, :, [2, 0, 1]]
    shade = 0.35 + 0.65 * np.clip(m.face_normals @ _LIGHT, 0.0, 1.0)
    colours = np.stack([0.55 * shade, 0.65 * shade, 0.85 * shade, np.ones_like(shade)], axis=1)
    ax.add_collection3d(Poly3DCollection(tri, facecolors=colours, edgecolor="none"))
    for setter in (ax.set_xlim, ax.set_ylim, ax.set_zlim):
        setter(-0.5, 0.5)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev=22, azim=30)
    ax.set_axis_off()
    ax.set_title(title, fontsize=7)


def write_preview(data: Path, out: Path, per_category: int = 6, categories: list[str] | None = None) -> Path:
    """Render up to ``per_category`` meshes of each category of dataset ``data`` into PNG ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = Path(data)
    available = sorted(p.name for p in data.iterdir() if p.is_dir() and (p / "test.lst").exists())
    rows = [c for c in (categories or available) if c in available]
    if not rows:
        raise FileNotFoundError(f"{data}: no categories with shapes (is this a dataset folder?)")
    height = 1.9 * len(rows) + 0.5
    fig = plt.figure(figsize=(1.9 * per_category, height))
    for r, category in enumerate(rows):
        for c, shape_dir in enumerate(_shape_dirs(data, category, per_category)):
            ax = fig.add_subplot(len(rows), per_category, r * per_category + c + 1, projection="3d")
            mesh = trimesh.load(shape_dir / "mesh.ply", force="mesh", process=False)
            _draw(ax, mesh, f"{category}/{shape_dir.name}")
    fig.suptitle(f"{data.name}: procedural / local shapes (not ShapeNet)", fontsize=10, y=1 - 0.1 / height, va="top")
    fig.subplots_adjust(left=0, right=1, bottom=0, top=1 - 0.5 / height, wspace=0, hspace=0.15)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp.png")
    fig.savefig(tmp, dpi=80)
    plt.close(fig)
    tmp.replace(out)
    return out
