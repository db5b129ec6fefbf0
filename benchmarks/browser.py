"""Open report pages in headless Chromium, for tests of the HTML reports.

:func:`open_page` loads a local HTML file, lets its scripts run, and returns the
DOM as it stands afterwards, the JavaScript errors the page produced and,
optionally, a PNG screenshot.  WebGL works without a GPU through SwiftShader,
Chromium's software renderer.  Network access is cut off for the page (host
names do not resolve), so a report that tried to fetch anything would show up
as an error instead of silently depending on the internet.

Errors are collected two ways:

* Chromium's log on stderr (``--enable-logging=stderr``) carries every console
  message, but without its level; uncaught exceptions, unhandled promise
  rejections, failed resource loads and WebGL errors are recognised by their text.
* Pages that put :func:`error_hook_script` first in ``<head>`` record uncaught
  errors, unhandled rejections, failed loads and ``console.error`` calls in
  ``<html data-console-errors="[...]">``, which the dumped DOM carries.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import tempfile
from dataclasses import dataclass, field
from html.parser import HTMLParser
from pathlib import Path
from typing import Sequence

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
DEFAULT_TIMEOUT_S = 60.0

BASE_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-extensions",
    "--disable-dev-shm-usage",
    "--mute-audio",
    "--hide-scrollbars",
    "--password-store=basic",
    # WebGL on the CPU: ANGLE on SwiftShader; newer Chromium refuses the software
    # fallback unless it is asked for explicitly
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    # reports must work offline: nothing may be fetched from the network
    "--host-resolver-rules=MAP * ~NOTFOUND",
    "--run-all-compositor-stages-before-draw",
    "--enable-logging=stderr",
    "--v=0",
)

# console messages (from the stderr log) that are errors whatever their level
_ERROR_TEXT = re.compile(
    r"^(Uncaught\b|Failed to load resource|Not allowed to load local resource)"
    r"|GL_INVALID_|WebGL: INVALID_")
_CONSOLE_LINE = re.compile(
    r"^\[[^\]\n]*:CONSOLE[^\]\n]*\] \"(?P<message>.*?)\", source: (?P<source>\S*) \((?P<line>\d+)\)$",
    re.MULTILINE | re.DOTALL)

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


def _console_lines(stderr: str) -> list[tuple[str, str]]:
    """(message, "message (source:line)") for every console line in Chromium's log."""
    out = []
    for match in _CONSOLE_LINE.finditer(stderr):
        message = match.group("message")
        out.append((message, f"{message} ({match.group('source')}:{match.group('line')})"))
    return out


def _run(command: list[str], timeout_s: float) -> subprocess.CompletedProcess:
    # own process group, so that a hung browser and all its helpers can be ended together
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               stdin=subprocess.DEVNULL, text=True, errors="replace",
                               start_new_session=True)
    try:
        stdout, stderr = process.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        process.communicate()
        raise RuntimeError(f"chromium did not finish within {timeout_s:.0f} s and was killed: "
                           f"{' '.join(command[:1] + command[-1:])}") from None
    return subprocess.CompletedProcess(command, process.returncode, stdout, stderr)


def _merge(*lists: Sequence[str]) -> list[str]:
    seen, out = set(), []
    for values in lists:
        for value in values:
            if value not in seen:
                seen.add(value)
                out.append(value)
    return out


def open_page(html: Path, screenshot: Path | None = None, width: int = 1400, height: int = 2000,
              budget_ms: int = 10000, *, chromium: str | None = None,
              extra_flags: Sequence[str] = (), timeout_s: float = DEFAULT_TIMEOUT_S) -> PageResult:
    """Load ``html`` in headless Chromium and report what happened.

    ``budget_ms`` is the virtual time the page gets before the DOM is dumped (and
    the screenshot taken); a page that goes idle earlier finishes earlier.  With
    ``screenshot`` a second run writes a ``width`` x ``height`` PNG there.
    Raises RuntimeError when no browser is found, when it fails or when it runs
    longer than ``timeout_s``.
    """
    html = Path(html)
    if not html.is_file():
        raise FileNotFoundError(html)
    binary = chromium or find_chromium()
    if binary is None:
        raise RuntimeError("no chromium found on PATH (tried: " + ", ".join(CANDIDATES) + ")")
    url = html.resolve().as_uri()
    common = [*BASE_FLAGS, f"--virtual-time-budget={int(budget_ms)}",
              f"--window-size={int(width)},{int(height)}", *extra_flags]

    def launch(mode: list[str]) -> subprocess.CompletedProcess:
        profile = tempfile.mkdtemp(prefix="report-chromium-")
        try:
            return _run([binary, *common, f"--user-data-dir={profile}", *mode, url], timeout_s)
        finally:
            shutil.rmtree(profile, ignore_errors=True)

    dumped = launch(["--dump-dom"])
    if dumped.returncode != 0 or not dumped.stdout.strip():
        raise RuntimeError(f"chromium --dump-dom failed (exit {dumped.returncode}):\n"
                           f"{dumped.stderr[-3000:]}")
    logs = [dumped.stderr]

    shot = None
    if screenshot is not None:
        shot = Path(screenshot).resolve()
        shot.parent.mkdir(parents=True, exist_ok=True)
        shot.unlink(missing_ok=True)
        taken = launch([f"--screenshot={shot}"])
        if taken.returncode != 0 or not shot.is_file():
            raise RuntimeError(f"chromium --screenshot failed (exit {taken.returncode}):\n"
                               f"{taken.stderr[-3000:]}")
        logs.append(taken.stderr)

    lines = [line for log in logs for line in _console_lines(log)]
    logged_errors = [full for message, full in lines if _ERROR_TEXT.search(message)]
    errors = _merge(_hook_errors(dumped.stdout), logged_errors)
    return PageResult(dom=dumped.stdout, console_errors=errors, screenshot=shot,
                      console_messages=_merge([full for _, full in lines]))
