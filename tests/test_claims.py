"""Claims as paired effects with bootstrap intervals and three-way verdicts (synthetic rows, no reconstruction)."""

import re
from pathlib import Path

import numpy as np
import pytest

from benchmarks.claims import CONTRADICTED, INCONCLUSIVE, NOT_RUN, SUPPORTED, Cell, Claim, Comparison, check
from benchmarks.experiments import PRESETS, experiments
from benchmarks.report import claims_table, method_table
from tests.test_report import _row

GOLDEN = Path(__file__).parent / "data" / "golden"
A, B = Cell("exp", "a"), Cell("exp", "b")


def cells(delta, n=20, spread=0.02, seed=0, categories=("chair", "lamp")):
    """Rows of two methods on n shapes: b around 0.8, a = b + delta + paired noise of ``spread``."""
    rng = np.random.default_rng(seed)
    out = {A: [], B: []}
    for i in range(n):
        base = 0.8 + 0.05 * rng.standard_normal()
        category = categories[i % len(categories)]
        out[B].append(_row("exp", "b", category, f"s{i}", base))
        out[A].append(_row("exp", "a", category, f"s{i}", base + delta + spread * rng.standard_normal()))
    return out


def claim(*comparisons, test="above", threshold=0.0):
    return Claim("c", "a claim", "paper", comparisons or (Comparison(A, B),), test, threshold)


@pytest.mark.parametrize("delta, verdict", [(0.05, SUPPORTED), (-0.05, CONTRADICTED), (0.0, INCONCLUSIVE)])
def test_a_paired_effect_reads_three_ways(delta, verdict):
    result = check(claim(), cells(delta), {})
    effect = result.effects[0]
    assert result.verdict == verdict and effect.n == 20
    assert effect.low < effect.value < effect.high and abs(effect.value - delta) < 0.015
    # paired: the shapes' own spread (0.05) cancels, so the interval is far narrower than it
    assert effect.high - effect.low < 0.03


def test_thresholds_the_paper_states_are_tested():
    rows = cells(0.03)
    assert check(claim(threshold=0.0), rows, {}).verdict == SUPPORTED
    assert check(claim(threshold=0.05), rows, {}).verdict == CONTRADICTED  # +0.03 is not the +0.05 claimed
    # within: |effect| < t
    assert check(claim(test="within", threshold=0.06), rows, {}).verdict == SUPPORTED
    assert check(claim(test="within", threshold=0.01), rows, {}).verdict == CONTRADICTED
    # a level without a second cell: the class mean of A against the threshold
    assert check(claim(Comparison(A), threshold=0.75), rows, {}).verdict == SUPPORTED
    assert check(claim(Comparison(A), threshold=0.9), rows, {}).verdict == CONTRADICTED


def test_lower_is_better_metrics_and_relative_effects():
    # chamfer_l1 = 1 - iou in these rows: a's higher IoU is a lower Chamfer, which is an improvement
    rows = cells(0.05)
    result = check(claim(Comparison(A, B, "chamfer_l1", relative=True), threshold=0.1), rows, {})
    effect = result.effects[0]
    assert effect.value == pytest.approx(0.05 / 0.2, abs=0.03) and result.verdict == SUPPORTED


def test_too_few_shapes_are_inconclusive_however_large_the_effect():
    result = check(claim(), cells(0.3, n=3), {})
    assert result.verdict == INCONCLUSIVE and np.isnan(result.effects[0].low)


def test_one_contradiction_decides_and_a_missing_comparison_leaves_it_open():
    rows = {**cells(0.05), Cell("exp", "c"): cells(-0.05)[A]}
    worse = Comparison(Cell("exp", "c"), B)
    assert check(claim(Comparison(A, B), worse), rows, {}).verdict == CONTRADICTED
    missing = Comparison(Cell("other", "a"), B)
    assert check(claim(Comparison(A, B), missing), rows, {}).verdict == INCONCLUSIVE
    assert check(claim(missing), rows, {}).verdict == NOT_RUN


def test_a_model_that_has_not_converged_marks_the_claim_budget_limited():
    rows = cells(0.05)
    assert check(claim(), rows, {A: True}).label == SUPPORTED
    assert check(claim(), rows, {A: False}).label == "supported · budget-limited"
    assert check(claim(), rows, {A: None}).budget_limited  # unknown counts as not converged
    assert not check(claim(), rows, {}).budget_limited  # a method without a model (NS, SPSR)


def test_the_smoke_preset_cannot_support_a_claim():
    # three shapes per setting, as the demo runs it: every claim with rows is inconclusive
    exps = experiments(PRESETS["smoke"])
    groups = {}
    for exp in exps:
        for setting in exp.settings:
            for k, entry in enumerate(setting.entries):
                groups.setdefault(setting.experiment, {})[entry.label] = [
                    _row(setting.experiment, entry.label, c, "s0", 0.5 + 0.1 * k) for c in setting.categories]
    html = claims_table(exps, groups, {})
    assert html.count("<tr id='claim-") == sum(len(e.claims) for e in exps)
    assert "class='supported" not in html and "class='contradicted" not in html


def _fixed_rows():
    rng = np.random.default_rng(7)
    groups = {"table6/chairs": {"nkf": [], "nkf_chairs": []}}
    for i in range(12):
        category = ("chair", "table", "sofa")[i % 3]
        base = 0.9 + 0.03 * rng.standard_normal()
        groups["table6/chairs"]["nkf"].append(_row("table6/chairs", "nkf", category, f"s{i:02d}", round(base, 4)))
        groups["table6/chairs"]["nkf_chairs"].append(
            _row("table6/chairs", "nkf_chairs", category, f"s{i:02d}", round(base - 0.01 + 0.01 * rng.standard_normal(), 4)))
    return groups


def _golden(name: str, text: str) -> None:
    path = GOLDEN / name
    if not path.is_file():  # first run: write it, and fail so that it gets looked at
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        pytest.fail(f"wrote {path}; check it and commit it")
    assert text == path.read_text()


def test_golden_claim_and_table():
    groups = _fixed_rows()
    exps = [e for e in experiments(PRESETS["quick"]) if e.name == "table6"]
    plan = {"jobs": {"nkf,chair,noise=0,n=1000": {"converged": True}, "nkf,all,noise=0,n=1000": {"converged": False}}}
    _golden("claim_table6.html", claims_table(exps, groups, plan) + "\n")
    _golden("method_table6.html", method_table(groups["table6/chairs"], ("nkf_chairs", "nkf"), ("iou", "chamfer_l1"),
                                               {"nkf": {"iou": 0.949}}, "golden") + "\n")


def test_an_effect_below_a_thousandth_keeps_its_digits():
    from benchmarks.claims import evidence

    line = evidence(check(claim(), cells(2e-4, spread=1e-4), {}))
    value, low, high = (float(v) for v in re.findall(r"[+-]\d\.\d+", line)[:3])
    assert "0.000 " not in line and low < value < high and value == pytest.approx(2e-4, abs=1e-4)
    assert re.search(r"\+0\.0002\d ", line)  # two significant digits, not a rounded -0.000 [-0.000, +0.000]
    assert re.search(r": \+0\.0\d\d \[", evidence(check(claim(), cells(0.05), {})))  # a usual effect: 3 decimals
