"""The Jinja2 layer of the HTML pages: filters and escaping."""
import json
import math

from benchmarks.templating import Markup, fmt, macros, render, script_json, signed


def test_numbers_print_with_a_dash_when_missing_and_a_plus_on_gains():
    assert fmt(0.12345) == "0.123" and fmt(0.12345, 1) == "0.1"
    assert fmt(None) == fmt(math.nan) == fmt(math.inf) == "–"
    assert signed(0.05) == "+0.050" and signed(0.0) == "+0.000" and signed(-0.3) == "-0.300"
    assert signed(math.nan) == "–"


def test_values_are_escaped_and_markup_is_not():
    table = macros("report/tables.html").category_table({
        "caption": "a <b> & 'c'",
        "columns": [{"name": "<script>x</script>", "paper": False}],
        "rows": [{"category": 'chair"<i>', "cells": [{"value": 0.5, "digits": 3, "best": True, "paper": False,
                                                     "paper_value": None}]}]})
    assert isinstance(table, Markup)
    assert "<script>" not in table and "&lt;script&gt;x&lt;/script&gt;" in table
    assert "a &lt;b&gt; &amp; &#39;c&#39;" in table and "chair&#34;&lt;i&gt;" in table
    assert "<td class='best'>0.500</td>" in table
    joined = table + "<img onerror=x>"  # Markup + str escapes the str
    assert "<img" not in joined and "&lt;img onerror=x&gt;" in joined


def test_script_json_cannot_end_its_element_and_reads_back():
    value = {"s": "</script><!--&"}
    text = script_json(value)
    assert isinstance(text, Markup) and "<" not in text and ">" not in text and "&" not in text
    assert json.loads(text) == value


def test_footer_lists_what_did_not_run_or_says_nothing_is_missing():
    empty = render("report/footer.html", lines=[("preset", "quick")], missing=[], procedural="p", paper="x")
    assert "<li>nothing: every section has rows</li>" in empty and "<li>preset: quick</li>" in empty
    some = render("report/footer.html", lines=[], missing=["Table 2 <completion>"], procedural="p", paper="x")
    assert "<li>Table 2 &lt;completion&gt;</li>" in some and "nothing:" not in some
