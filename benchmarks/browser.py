"""Open report pages in headless Chromium, for tests of the HTML reports.

:func:`open_page` loads a local HTML file in the system's Chromium, driven by
playwright (which downloads no browser of its own), lets its scripts run, and
returns the DOM as it stands afterwards, the JavaScript errors the page
produced and, optionally, a PNG screenshot.  WebGL works without a GPU through
SwiftShader, Chromium's software renderer.  Network access is cut off for the
page (host names do not resolve), so a report that tried to fetch anything
would show up as an error instead of silently depending on the internet.

Errors come as playwright's typed events: uncaught exceptions (``pageerror``),
console messages of level error, failed requests, and WebGL errors (which
Chromium logs as warnings).  Pages that put :func:`error_hook_script` first in
``<head>`` also record them in ``<html data-console-errors="[...]">``, which
the returned DOM carries.
"""
from __future__ import annotations

import json
import re
import shutil
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path
from typing import Sequence

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
DEFAULT_TIMEOUT_S = 60.0

FLAGS = (
    "--no-sandbox",
    "--disable-gpu",
    "--no-first-run",
    "--disable-dev-shm-usage",
    "--hide-scrollbars",
    # WebGL on the CPU: ANGLE on SwiftShader; newer Chromium refuses the software
    # fallback unless it is asked for explicitly
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    # reports must work offline: nothing may be fetched from the network
    "--host-resolver-rules=MAP * ~NOTFOUND",
)

# console warnings that are errors whatever their level
_ERROR_TEXT = re.compile(r"GL_INVALID_|WebGL: INVALID_")

_ERROR_HOOK = r"""(function () {
  var root = document.documentElement;
  var errors = [];
  function text(value) {
    if (value instanceof Error) return value.stack || String(value);
    if (typeof value === "string") return value;
    try { return JSON.stringify(value); } catch (err) { return String(value); }
  }
  function record(message) {
    errors.push(String(message));
    try { root.setAttribute("data-console-errors", JSON.stringify(errors)); } catch (err) { }
  }
  root.setAttribute("data-console-errors", "[]");
  window.addEventListener("error", function (event) {
    var target = event.target;
    if (target && target !== window && target.tagName) {
      var url = target.currentSrc || target.src || target.href || "";
      record("Failed to load <" + target.tagName.toLowerCase() + "> " + url);
      return;
    }
    var where = event.filename ? " (" + event.filename + ":" + event.lineno + ")" : "";
    record((event.message || text(event.error)) + where);
  }, true);
  window.addEventListener("unhandledrejection", function (event) {
    record("Unhandled promise rejection: " + text(event.reason));
  });
  var original = console.error;
  console.error = function () {
    record("console.error: " + Array.prototype.map.call(arguments, text).join(" "));
    return original.apply(console, arguments);
  };
})();"""


def error_hook_script() -> str:
    """JavaScript to place first in a page's ``<head>`` (inside ``<script>``).

    It records uncaught errors, unhandled promise rejections, failed loads of
    scripts, images and style sheets, and ``console.error`` calls as a JSON list
    in ``document.documentElement.dataset.consoleErrors``.
    """
    return _ERROR_HOOK


def find_chromium() -> str | None:
    """Path of a Chromium or Chrome executable on PATH, or None."""
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


@dataclass(frozen=True)
class PageResult:
    dom: str                                  # serialised DOM after the scripts ran
    console_errors: list[str]                 # JavaScript errors, hook and log together
    screenshot: Path | None                   # the PNG, when one was asked for
    console_messages: list[str] = field(default_factory=list)  # every logged console line

    @property
    def dataset(self) -> dict[str, str]:
        """``document.documentElement.dataset`` of the page (camelCase keys)."""
        return root_dataset(self.dom)


class _RootAttributes(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.attributes: dict[str, str] | None = None

    def handle_starttag(self, tag, attrs):
        if tag == "html" and self.attributes is None:
            self.attributes = {name: value or "" for name, value in attrs}


def root_dataset(dom: str) -> dict[str, str]:
    """The ``data-*`` attributes of the ``<html>`` element of ``dom``, keyed like JS ``dataset``."""
    parser = _RootAttributes()
    parser.feed(dom)
    parser.close()
    out = {}
    for name, value in (parser.attributes or {}).items():
        if name.startswith("data-"):
            key = re.sub(r"-([a-z])", lambda m: m.group(1).upper(), name[5:])
            out[key] = value
    return out


def _hook_errors(dom: str) -> list[str]:
    raw = root_dataset(dom).get("consoleErrors")
    if not raw:
        return []
    try:
        values = json.loads(raw)
    except json.JSONDecodeError:
        return [f"unreadable data-console-errors: {raw[:200]}"]
    return [str(v) for v in values] if isinstance(values, list) else [str(values)]


def _merge(*lists: Sequence[str]) -> list[str]:
    seen, out = set(), []
    for values in lists:
        for value in values:
            if value not in seen:
                seen.add(value)
                out.append(value)
    return out


def open_page(html: Path, screenshot: Path | None = None, width: int = 1400, height: int = 2000,
              budget_ms: int = 10000, *, chromium: str | None = None, extra_flags: Sequence[str] = (),
              timeout_s: float = DEFAULT_TIMEOUT_S, wait_for: str | None = None) -> PageResult:
    """Load ``html`` in headless Chromium (a ``width`` x ``height`` window) and report what happened.

    After the load event the page gets two animation frames, or, with ``wait_for`` (a JavaScript
    expression), until that expression is true, for at most ``budget_ms``; then the DOM is read and,
    with ``screenshot``, a PNG of the window written there.  Raises RuntimeError when no browser or
    no playwright is found, when the browser fails, or when it runs longer than ``timeout_s``.
    """
    html = Path(html)
    if not html.is_file():
        raise FileNotFoundError(html)
    binary = chromium or find_chromium()
    if binary is None:
        raise RuntimeError("no chromium found on PATH (tried: " + ", ".join(CANDIDATES) + ")")
    try:
        from playwright.sync_api import Error as PlaywrightError
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise RuntimeError("playwright is not installed (it comes with the test extra: "
                           "pip install -e '.[test]')") from None
    timeout_ms = max(1.0, 1000 * timeout_s)
    errors: list[str] = []
    messages: list[str] = []

    def on_console(message) -> None:
        where = message.location or {}
        line = f"{message.text} ({where.get('url', '')}:{where.get('lineNumber', 0)})"
        messages.append(f"{message.type}: {line}")
        if message.type == "error" or (message.type == "warning" and _ERROR_TEXT.search(message.text)):
            errors.append(line)

    shot = None
    try:
        with sync_playwright() as driver:
            browser = driver.chromium.launch(executable_path=binary, args=[*FLAGS, *extra_flags],
                                             timeout=timeout_ms)
            try:
                page = browser.new_page(viewport={"width": int(width), "height": int(height)})
                page.set_default_timeout(timeout_ms)
                page.on("console", on_console)
                page.on("pageerror", lambda error: errors.append(f"Uncaught {error}"))
                page.on("requestfailed",
                        lambda request: errors.append(f"Failed to load {request.url}: {request.failure}"))
                page.goto(html.resolve().as_uri(), wait_until="load")
                if wait_for is not None:
                    page.wait_for_function(wait_for, timeout=max(1, int(budget_ms)))
                else:
                    page.evaluate("() => new Promise(done => requestAnimationFrame(() => "
                                  "requestAnimationFrame(done)))")
                dom = page.content()
                if screenshot is not None:
                    shot = Path(screenshot).resolve()
                    shot.parent.mkdir(parents=True, exist_ok=True)
                    page.screenshot(path=str(shot))
            finally:
                browser.close()
    except PlaywrightError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        if "Timeout" in type(exc).__name__ or "Timeout" in first:
            raise RuntimeError(f"chromium did not finish within {timeout_s:g} s: {first}") from None
        raise RuntimeError(f"chromium failed: {first}") from None
    return PageResult(dom=dom, console_errors=_merge(_hook_errors(dom), errors), screenshot=shot,
                      console_messages=messages)
