"""A small run of the fuzzing targets (``python -m benchmarks.fuzz`` runs thousands).

Each target feeds generated malformed clouds, meshes, files and stores to a
user-facing entry point and fails on any exception other than the project's
own one-line errors, on a result that breaks its contract, and on files left
behind (see ``benchmarks/fuzz.py`` for the properties).
"""

import pytest

from benchmarks.fuzz import TARGETS, run_target

EXAMPLES = {"read_cloud": 80, "reconstruct": 25, "ingest": 40, "datagen": 4, "metrics": 50, "report": 10}


@pytest.mark.parametrize("target", TARGETS, ids=[t.name for t in TARGETS])
def test_fuzz_target_keeps_its_contract(target):
    outcomes = run_target(target, EXAMPLES[target.name])
    assert sum(outcomes.values()) >= EXAMPLES[target.name] // 2  # the inputs really ran
