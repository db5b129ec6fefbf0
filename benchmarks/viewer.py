"""Interactive 3D mesh views for the static HTML reports.

The pages stay self-contained: mesh data is embedded as base64 in
``<script type="application/json">`` blocks and drawn by a small WebGL viewer
(``benchmarks/static/viewer.js``) that a page inlines once, via
:func:`viewer_script`.  Nothing is fetched when a page is opened.

A figure is a row of views that share one camera, so a reconstruction and the
ground truth can be turned together.  Both functions return
:class:`markupsafe.Markup`; adding a plain ``str`` to it escapes the ``str``::

    page = Markup("<script>%s</script>") % viewer_script() + viewer_figure(
        [("ground truth", gt_mesh), ("NKF", nkf_mesh), ("SPSR", None)], figure_id="chair-3")
"""
from __future__ import annotations

import base64
from functools import lru_cache
from importlib import resources

import numpy as np
import trimesh

from benchmarks.templating import Markup, render
from data_gen.meshclean import clean_trimesh
from data_gen.meshlab import MeshlabError, quadric_decimation
from data_gen.native import NativeCrash

DEFAULT_MAX_FACES = 15000


def _is_empty(mesh: trimesh.Trimesh | None) -> bool:
    return mesh is None or len(mesh.faces) == 0 or len(mesh.vertices) == 0


def decimate(mesh: trimesh.Trimesh, max_faces: int = DEFAULT_MAX_FACES) -> trimesh.Trimesh:
    """``mesh`` cleaned, and quadric-decimated when it has more than ``max_faces`` faces.

    Cleaning (:func:`data_gen.meshclean.clean_trimesh`; a clean mesh comes back
    as itself) drops faces with NaN corners, no area or a duplicate: the viewer
    cannot draw them and pymeshlab's decimation segfaults on them.  The
    decimation runs in a child process, so a crash raises
    :class:`data_gen.native.NativeCrash` instead of ending the report.  The
    result is deterministic (the same input gives the same vertices and faces), clean, and decimating
    it again returns it unchanged, so a page rebuilt from its bundle's copies draws what it drew.
    """
    if max_faces < 1:
        raise ValueError(f"max_faces must be positive, got {max_faces}")
    clean = clean_trimesh(mesh, "mesh to show", allow_empty=True)
    if len(clean.faces) <= max_faces:
        return clean
    vertices, faces = quadric_decimation(clean.vertices, clean.faces, max_faces)
    # the decimation can leave duplicate faces; cleaned once more, a copy decimated again comes back as itself
    return clean_trimesh(trimesh.Trimesh(vertices=vertices, faces=faces, process=False), "decimated mesh",
                         allow_empty=True)


def _b64(array: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(array).tobytes()).decode("ascii")


def mesh_payload(mesh: trimesh.Trimesh | None, max_faces: int = DEFAULT_MAX_FACES) -> dict:
    """JSON-ready description of ``mesh`` for the viewer.

    Keys: ``empty``, ``vertexCount``, ``faceCount``, ``positions`` (base64 of
    little-endian float32 x, y, z per vertex), ``indices`` (base64 of little-endian
    uint32, three per face) and ``bounds`` ([min xyz, max xyz], or None when empty).
    Meshes above ``max_faces`` faces are decimated first (see :func:`decimate`).
    A missing or face-less mesh gives an empty payload, shown as "no surface".
    """
    empty = {"empty": True, "vertexCount": 0, "faceCount": 0, "positions": "", "indices": "", "bounds": None}
    if _is_empty(mesh):
        return empty
    small = decimate(mesh, max_faces)  # cleaned too: the page shows what is left
    if _is_empty(small):
        return empty
    positions = np.asarray(small.vertices, dtype="<f4")
    indices = np.asarray(small.faces, dtype="<u4")
    if not np.isfinite(positions).all():  # finite in float64 but beyond float32
        return empty
    return {
        "empty": False,
        "vertexCount": int(len(positions)),
        "faceCount": int(len(indices)),
        "positions": _b64(positions),
        "indices": _b64(indices),
        "bounds": [positions.min(axis=0).tolist(), positions.max(axis=0).tolist()],
    }


def decode_payload(payload: dict) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of :func:`mesh_payload`: (float32 vertices (V, 3), uint32 faces (F, 3))."""
    positions = np.frombuffer(base64.b64decode(payload["positions"]), dtype="<f4").reshape(-1, 3)
    indices = np.frombuffer(base64.b64decode(payload["indices"]), dtype="<u4").reshape(-1, 3)
    return positions, indices


def _common_frame(payloads: list[dict]) -> dict:
    boxes = [np.asarray(p["bounds"], dtype=np.float64) for p in payloads if not p["empty"]]
    if not boxes:
        return {"center": [0.0, 0.0, 0.0], "radius": 1.0}
    low = np.min([b[0] for b in boxes], axis=0)
    high = np.max([b[1] for b in boxes], axis=0)
    radius = float(np.linalg.norm(high - low) / 2)
    return {"center": ((low + high) / 2).tolist(), "radius": radius if radius > 0 else 1.0}


def poster_uri(payload: dict, frame: dict, size: int) -> str:
    """A ``data:`` URI of a PNG picture of the mesh ``payload`` as the viewer first shows it: the figure's
    shared ``frame`` (centre, radius), seen from the front-right and above
    (:func:`data_gen.render.picture`: pyvista off-screen, or matplotlib without EGL)."""
    from data_gen.render import orbit_camera, picture, png_bytes

    vertices, faces = decode_payload(payload)
    mesh = trimesh.Trimesh(vertices.astype(np.float64), faces.astype(np.int64), process=False)
    camera = orbit_camera(radius=0.8 * frame["radius"], centre=tuple(frame["center"]))
    image, _ = picture(mesh, camera, size, background=(0.94, 0.94, 0.94))  # the viewer's background
    return "data:image/png;base64," + base64.b64encode(png_bytes(image)).decode("ascii")


def viewer_figure(items: list[tuple[str, trimesh.Trimesh | None]], figure_id: str,
                  size: int = 220, *, max_faces: int = DEFAULT_MAX_FACES, posters: bool = False) -> Markup:
    """HTML for a row of 3D views, one per ``(caption, mesh)``; ``None`` shows "no surface".

    All views share one camera (dragging one turns them all) and one bounding box,
    so the meshes appear at the same scale.  The page must include
    :func:`viewer_script` once.  With ``posters`` each view also carries a static PNG
    (:func:`poster_uri`), shown until the viewer draws and kept where WebGL is missing.
    """
    size = int(size)
    if size < 16:
        raise ValueError(f"size must be at least 16 pixels, got {size}")
    payloads, captions = [], []
    for caption, mesh in items:
        try:
            payloads.append(mesh_payload(mesh, max_faces))
            captions.append(str(caption))
        except (NativeCrash, MeshlabError):  # one mesh the decimation cannot take must not cost the whole report
            payloads.append(mesh_payload(None))
            captions.append(f"{caption} (no preview: the decimation failed)")
    frame = _common_frame(payloads)
    views = [{"caption": caption, "data": dict(payload, caption=caption),
              "poster": poster_uri(payload, frame, size) if posters and not payload["empty"] else ""}
             for caption, payload in zip(captions, payloads)]
    return render("viewer.html", figure_id=figure_id, size=size, frame=frame, views=views)


@lru_cache(maxsize=1)
def viewer_script() -> Markup:
    """Source of the viewer, to be placed once per page inside ``<script>...</script>`` (Markup: it is
    checked to hold nothing that could end the element)."""
    source = resources.files("benchmarks").joinpath("static/viewer.js").read_text(encoding="utf-8")
    if "</script" in source.lower() or "<!--" in source:
        raise RuntimeError("viewer.js must not contain '</script' or '<!--' (it is inlined)")
    return Markup(source)
