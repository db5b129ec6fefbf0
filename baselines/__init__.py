"""Baseline reconstruction methods: Neural Splines, screened Poisson, OccNet, Conv-OccNet."""
