"""The embedded 3D mesh viewer of the HTML reports, and the headless-browser helper."""
import html
import json
import os
import re
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest
import trimesh
from markupsafe import Markup  # Markup + str escapes the str

from benchmarks.browser import error_hook_script, find_chromium, open_page
from benchmarks.templating import script_json
from benchmarks.viewer import decimate, decode_payload, mesh_payload, viewer_figure, viewer_script


class _Elements(HTMLParser):
    """Scripts (type, text), figcaption texts and canvases of an HTML fragment."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.scripts, self.captions, self.canvases = [], [], []
        self._open = None

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if tag == "script":
            self._open = ["script", attrs.get("type"), ""]
        elif tag == "figcaption":
            self._open = ["figcaption", None, ""]
        elif tag == "canvas":
            self.canvases.append(attrs)

    def handle_data(self, data):
        if self._open is not None:
            self._open[2] += data

    def handle_endtag(self, tag):
        if self._open is not None and tag == self._open[0]:
            if tag == "script":
                self.scripts.append((self._open[1], self._open[2]))
            else:
                self.captions.append(self._open[2])
            self._open = None


def _parse(fragment: str) -> _Elements:
    parser = _Elements()
    parser.feed(fragment)
    parser.close()
    return parser


def _mesh_blocks(fragment: str) -> list[dict]:
    return [json.loads(text) for kind, text in _parse(fragment).scripts
            if kind == "application/json" and '"faceCount"' in text]


# ---------- payloads ----------

def test_payload_round_trip_small_mesh_is_unchanged():
    mesh = trimesh.creation.icosphere(subdivisions=2)
    payload = mesh_payload(mesh)
    positions, indices = decode_payload(payload)
    assert payload["vertexCount"] == len(mesh.vertices) and payload["faceCount"] == len(mesh.faces)
    assert positions.dtype == np.float32 and indices.dtype == np.uint32
    np.testing.assert_array_equal(positions, np.asarray(mesh.vertices, dtype=np.float32))
    np.testing.assert_array_equal(indices, mesh.faces)
    np.testing.assert_allclose(payload["bounds"], mesh.bounds, atol=1e-6)
    json.dumps(payload)   # plain JSON types only


def test_payload_decimates_large_mesh_deterministically():
    mesh = trimesh.creation.icosphere(subdivisions=5)   # 20480 faces
    payload = mesh_payload(mesh, max_faces=800)
    assert 0 < payload["faceCount"] <= 800
    small = decimate(mesh, 800)
    positions, indices = decode_payload(payload)
    np.testing.assert_array_equal(positions, np.asarray(small.vertices, dtype=np.float32))
    np.testing.assert_array_equal(indices, small.faces)
    assert indices.max() < len(positions)
    assert mesh_payload(mesh, max_faces=800) == payload
    # the shape survives: still a sphere of radius 1
    assert np.allclose(np.linalg.norm(positions, axis=1), 1.0, atol=0.1)


def test_a_decimated_mesh_is_clean_so_decimating_its_copy_again_changes_nothing(monkeypatch):
    from benchmarks import viewer

    mesh = trimesh.creation.icosphere(subdivisions=4)  # 5120 faces
    decimated = viewer.quadric_decimation

    def with_a_duplicate(vertices, faces, max_faces):  # as pymeshlab's decimation now and then leaves one
        v, f = decimated(vertices, faces, max_faces - 1)
        return v, np.vstack([f, f[:1]])

    monkeypatch.setattr(viewer, "quadric_decimation", with_a_duplicate)
    small = decimate(mesh, 1000)
    assert len(np.unique(np.sort(small.faces, axis=1), axis=0)) == len(small.faces)
    again = decimate(small, 1000)
    np.testing.assert_array_equal(again.faces, small.faces)
    np.testing.assert_array_equal(again.vertices, small.vertices)


def test_empty_payloads():
    for mesh in (None, trimesh.Trimesh(), trimesh.Trimesh(vertices=np.zeros((3, 3)),
                                                         faces=np.zeros((0, 3), int))):
        payload = mesh_payload(mesh)
        assert payload["empty"] and payload["faceCount"] == 0 and payload["positions"] == ""


# ---------- HTML ----------

def test_figure_escapes_captions_and_embeds_one_block_per_view():
    nasty = 'A & B <script>alert("x")</script>'
    fragment = viewer_figure([(nasty, trimesh.creation.box()), ("plain", None)],
                             figure_id='fig"1', size=150)
    assert "<script>alert" not in fragment
    assert "A &amp; B &lt;script&gt;" in fragment
    ids = re.findall(r'class="mv-figure" id="([^"]*)"', fragment)  # the quote is escaped, so the attribute holds
    assert [html.unescape(i) for i in ids] == ['fig"1']
    parsed = _parse(fragment)
    assert parsed.captions == [nasty, "plain"]
    assert [c["data-size"] for c in parsed.canvases] == ["150", "150"]
    # the frame block plus one mesh block per view, nothing else
    assert [kind for kind, _ in parsed.scripts] == ["application/json"] * 3
    blocks = _mesh_blocks(fragment)
    assert [b["caption"] for b in blocks] == [nasty, "plain"]
    assert not blocks[0]["empty"] and blocks[1]["empty"]


def test_json_blocks_cannot_close_their_script_element():
    caption = "</script><script>document.title='owned'</script><!--<script>"
    fragment = viewer_figure([(caption, trimesh.creation.box())], figure_id="f")
    assert fragment.lower().count("</script>") == 2   # frame block and mesh block
    parsed = _parse(fragment)
    assert len(parsed.scripts) == 2
    assert _mesh_blocks(fragment)[0]["caption"] == caption
    text = script_json({"s": "a</b>&<!--"})
    assert "<" not in text and ">" not in text and json.loads(text) == {"s": "a</b>&<!--"}


def test_common_frame_covers_all_meshes():
    small = trimesh.creation.box(extents=(1, 1, 1))
    far = trimesh.creation.box(extents=(1, 1, 1))
    far.apply_translation((4, 0, 0))
    parsed = _parse(viewer_figure([("a", small), ("b", far)], figure_id="f"))
    frame = json.loads(parsed.scripts[0][1])
    np.testing.assert_allclose(frame["center"], (2, 0, 0), atol=1e-6)
    assert frame["radius"] == pytest.approx(np.linalg.norm((5, 1, 1)) / 2, rel=1e-6)


def test_viewer_script_can_be_inlined():
    source = viewer_script()
    assert "</script" not in source.lower() and "<!--" not in source
    assert "readPixels" in source and "viewersDrawn" in source


# ---------- in a real browser ----------

@pytest.fixture(scope="module")
def chromium():
    path = find_chromium()
    if path is None:
        if os.geteuid() != 0:
            pytest.skip("chromium is not installed (as root, `make browser` installs it)")
        pytest.fail("chromium is not installed: run `make browser`")
    return path


def _page(tmp_path: Path, body: str, name: str = "page.html") -> Path:
    page = tmp_path / name
    page.write_text(
        "<!doctype html><html><head><meta charset=\"utf-8\">"
        f"<script>{error_hook_script()}</script>"
        f"<script>{viewer_script()}</script></head><body>{body}</body></html>",
        encoding="utf-8")
    return page


def test_viewer_draws_meshes_in_browser(tmp_path, chromium):
    figure = viewer_figure([("box <&>", trimesh.creation.box(extents=(1.0, 0.6, 0.8))),
                            ("icosphere", trimesh.creation.icosphere(subdivisions=3, radius=0.5)),
                            ("failed", None)], figure_id="compare")
    page = _page(tmp_path, f"<h1>viewer</h1>{figure}")
    result = open_page(page, screenshot=tmp_path / "viewer.png", width=900, height=400,
                       chromium=chromium)
    assert result.console_errors == []
    data = result.dataset
    assert data.get("viewersError") is None
    assert data["viewersDrawn"] == "2" and data["viewersTotal"] == "3"
    assert data["viewersEmpty"] == "1"
    assert "no surface" in result.dom
    assert result.screenshot is not None
    png = result.screenshot.read_bytes()
    assert png.startswith(b"\x89PNG\r\n\x1a\n") and len(png) > 5000


def test_dragging_one_view_turns_every_view_of_the_figure(tmp_path, chromium):
    figure = viewer_figure([("a", trimesh.creation.box(extents=(1.0, 0.5, 0.3))),
                            ("b", trimesh.creation.box(extents=(1.0, 0.5, 0.3)))], figure_id="f")
    probe = """<script>
    function snapshot(canvas) {
      var data = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
      var sum = 0;
      for (var i = 0; i < data.length; i += 7) sum = (sum * 31 + data[i]) % 1000000007;
      return sum;
    }
    window.addEventListener("load", function () {
      var canvases = document.querySelectorAll("canvas.mv-canvas");
      var before = Array.prototype.map.call(canvases, snapshot);
      var first = canvases[0];
      var at = {pointerId: 1, bubbles: true, clientX: 50, clientY: 50};
      first.dispatchEvent(new PointerEvent("pointerdown", at));
      first.dispatchEvent(new PointerEvent("pointermove", Object.assign({}, at, {clientX: 110, clientY: 70})));
      first.dispatchEvent(new PointerEvent("pointerup", at));
      // the viewer redraws in an animation frame, which headless Chromium schedules late under
      // load: poll until every view has changed (open_page waits for data-changed)
      var tries = 0;
      (function check() {
        var after = Array.prototype.map.call(canvases, snapshot);
        var changed = before.filter(function (v, i) { return v !== after[i]; }).length;
        if (changed === canvases.length || ++tries >= 40) {
          document.documentElement.dataset.changed = String(changed);
        } else {
          setTimeout(check, 50);
        }
      })();
    });
    </script>"""
    result = open_page(_page(tmp_path, figure + Markup(probe)), chromium=chromium, budget_ms=5000,
                       wait_for="document.documentElement.dataset.changed !== undefined")
    assert result.console_errors == []
    assert result.dataset["viewersDrawn"] == "2"
    assert result.dataset["changed"] == "2"


def test_javascript_errors_are_reported(tmp_path, chromium):
    page = _page(tmp_path, "<p>broken</p><script>undefinedFunction()</script>"
                           "<script>console.error('explicit failure')</script>")
    result = open_page(page, chromium=chromium)
    assert any("undefinedFunction" in e for e in result.console_errors)
    assert any("explicit failure" in e for e in result.console_errors)


def test_error_in_page_without_hook_is_reported(tmp_path, chromium):
    page = tmp_path / "bare.html"
    page.write_text("<html><body><script>undefinedFunction()</script></body></html>")
    result = open_page(page, chromium=chromium)
    assert any("undefinedFunction" in e for e in result.console_errors)


def test_viewer_without_webgl_says_so(tmp_path, chromium):
    page = _page(tmp_path, viewer_figure([("box", trimesh.creation.box())], figure_id="f"))
    result = open_page(page, chromium=chromium, extra_flags=["--disable-webgl"])
    assert result.console_errors == []   # a warning, not an error
    assert result.dataset["viewersError"] == "no webgl"
    assert result.dataset["viewersDrawn"] == "0"
    assert "needs WebGL" in result.dom


def test_hung_browser_is_killed(tmp_path, chromium):
    page = tmp_path / "slow.html"
    page.write_text("<html><body>slow</body></html>")
    with pytest.raises(RuntimeError, match="did not finish"):
        open_page(page, chromium=chromium, timeout_s=0.05)


# ---------- posters ----------

def test_posters_are_pictures_of_each_mesh_and_hide_the_canvas_until_webgl_draws():
    from io import BytesIO

    from PIL import Image

    fragment = viewer_figure([("box", trimesh.creation.box()), ("none", None)], figure_id="f", size=64,
                             posters=True)
    assert fragment.count('class="mv-poster"') == 1  # no poster for "no surface"
    uri = fragment.split('class="mv-poster" src="', 1)[1].split('"', 1)[0]
    assert uri.startswith("data:image/png;base64,")
    import base64
    image = np.asarray(Image.open(BytesIO(base64.b64decode(uri.split(",", 1)[1]))).convert("RGB"))
    assert image.shape == (64, 64, 3)
    assert (image.min(axis=2) < 200).mean() > 0.05  # the box covers part of the picture, not blank
    assert tuple(image[0, 0]) == (240, 240, 240)  # on the viewer's background
    canvases = _parse(fragment).canvases
    assert "display:none" in canvases[0]["style"] and "display:none" not in canvases[1]["style"]
    assert 'class="mv-poster"' not in viewer_figure([("box", trimesh.creation.box())], figure_id="g")


def test_poster_replaces_the_view_without_webgl_and_goes_with_it(tmp_path, chromium):
    figure = viewer_figure([("box", trimesh.creation.box())], figure_id="f", size=96, posters=True)
    page = _page(tmp_path, figure)
    without = open_page(page, chromium=chromium, extra_flags=["--disable-webgl"])
    assert without.console_errors == [] and without.dataset["viewersError"] == "no webgl"
    assert 'class="mv-poster"' in without.dom and '<canvas class="mv-canvas"' not in without.dom
    assert "needs WebGL" in without.dom  # the poster's title says why it is static
    live = open_page(page, chromium=chromium)
    assert live.dataset["viewersDrawn"] == "1"
    assert 'class="mv-poster"' not in live.dom
