"""A PNG contact sheet of a dataset: a row per category, a few shapes each.

Each tile is drawn by :func:`data_gen.render.picture`: pyvista off-screen with a
real depth buffer, or matplotlib (with a notice) where EGL is missing.
"""

from __future__ import annotations

from pathlib import Path

import trimesh

from data_gen.render import picture

TILE = 240


def _shape_dirs(data: Path, category: str, per_category: int) -> list[Path]:
    dirs = sorted(p for p in (data / category).iterdir() if (p / "mesh.ply").is_file())
    # prefer test shapes, then the others, so the sheet shows what gets evaluated
    dirs.sort(key=lambda p: (not p.name.startswith("test"), p.name))
    return dirs[:per_category]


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
    backends = set()
    for r, category in enumerate(rows):
        for c, shape_dir in enumerate(_shape_dirs(data, category, per_category)):
            ax = fig.add_subplot(len(rows), per_category, r * per_category + c + 1)
            mesh = trimesh.load(shape_dir / "mesh.ply", force="mesh", process=False)
            image, backend = picture(mesh, size=TILE)
            backends.add(backend)
            ax.imshow(image)
            ax.set_axis_off()
            ax.set_title(f"{category}/{shape_dir.name}", fontsize=7)
    drawn = " and ".join(sorted(backends))
    fig.suptitle(f"{data.name}: procedural / local shapes (not ShapeNet), drawn with {drawn}", fontsize=10,
                 y=1 - 0.1 / height, va="top")
    fig.subplots_adjust(left=0, right=1, bottom=0, top=1 - 0.5 / height, wspace=0.02, hspace=0.15)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp.png")
    fig.savefig(tmp, dpi=100)
    plt.close(fig)
    tmp.replace(out)
    return out
