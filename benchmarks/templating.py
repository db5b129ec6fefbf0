"""Jinja2 for the HTML pages: one environment, autoescaping every value.

Templates live in ``benchmarks/templates``.  Every value a template prints is
HTML-escaped unless it is :class:`markupsafe.Markup` (markup built by another
template, an inline SVG plot, a script source the project ships).  Sections
are put together in Python from rendered pieces: ``Markup + str`` escapes the
``str``, so text from the data cannot turn into markup on the way.

Filters: ``fmt`` (a number to ``digits`` places, "–" when missing), ``signed``
(the same with a "+" on gains), ``script_json`` (a value as JSON that is safe
inside ``<script>``); test: ``finite``.
"""
from __future__ import annotations

import json
import math
from functools import lru_cache
from typing import Any

import jinja2
from markupsafe import Markup

__all__ = ["Markup", "fmt", "macros", "render", "script_json", "signed"]


def fmt(value: float | None, digits: int = 3) -> str:
    """``value`` to ``digits`` places; "–" for None, NaN or infinity."""
    return "–" if value is None or not math.isfinite(value) else f"{value:.{digits}f}"


def signed(value: float | None, digits: int = 3) -> str:
    """:func:`fmt` with a "+" before a gain (a change of zero counts as one)."""
    text = fmt(value, digits)
    return "+" + text if text != "–" and value >= 0 else text


def finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def script_json(value: Any) -> Markup:
    """``value`` as JSON that is safe inside a ``<script>`` element.

    Every ``<``, ``>`` and ``&`` becomes a ``\\u`` escape, so neither ``</script>``
    nor ``<!--`` can end or upset the element; JSON.parse gives back the same
    value.  It is Markup: HTML entities would not be decoded inside a script.
    """
    text = json.dumps(value, separators=(",", ":"), allow_nan=False)
    return Markup(text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026"))


@lru_cache(maxsize=1)
def environment() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.PackageLoader("benchmarks", "templates"), autoescape=True,
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True)
    env.filters.update(fmt=fmt, signed=signed, script_json=script_json)
    env.tests["finite"] = finite
    return env


def render(template: str, **context: Any) -> Markup:
    """The template ``template`` rendered with ``context``, as Markup (trailing whitespace dropped)."""
    return Markup(environment().get_template(template).render(**context).strip())


def macros(template: str):
    """The macros of ``template`` as attributes (``macros("report/tables.html").method_table(t)``); each
    returns Markup."""
    return environment().get_template(template).module
