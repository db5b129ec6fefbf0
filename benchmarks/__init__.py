"""Benchmarks: metric suite, experiments, results store, reports and the ``nkf-bench`` CLI."""
