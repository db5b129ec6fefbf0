"""The method registry: every reconstruction method by name, with its typed config."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from benchmarks.registry import Registry
from nkf.interface import Method


@dataclass(frozen=True)
class MethodSpec:
    """How to build a method: its config dataclass and a factory taking a config."""

    name: str
    config_type: type
    factory: Callable[[Any], Method]
    description: str


METHODS: Registry[MethodSpec] = Registry("method")


def _neural_splines(config):
    from baselines.neural_splines import NeuralSplines

    return NeuralSplines(config)


def _spsr(config):
    from baselines.spsr import ScreenedPoisson

    return ScreenedPoisson(config)


def _register_builtin() -> None:
    from baselines.neural_splines import NeuralSplinesConfig
    from baselines.spsr import SPSRConfig

    METHODS.add("ns", MethodSpec("ns", NeuralSplinesConfig, _neural_splines,
                                 "Neural Splines: kernel ridge regression with the fixed Neural Spline kernel"))
    METHODS.add("spsr", MethodSpec("spsr", SPSRConfig, _spsr, "screened Poisson surface reconstruction (pymeshlab)"))


_register_builtin()


def config_json(config: Any) -> str:
    """Canonical JSON of a config dataclass."""
    return json.dumps(dataclasses.asdict(config), sort_keys=True)


def config_hash(name: str, config: Any) -> str:
    """Short stable hash of a method name and its config."""
    return hashlib.sha256(f"{name}:{config_json(config)}".encode()).hexdigest()[:12]


def build(name: str, overrides: dict[str, Any] | None = None) -> tuple[Method, Any]:
    """Instantiate method ``name`` with its default config updated by ``overrides``."""
    spec = METHODS[name]
    config = spec.config_type()
    if overrides:
        known = {f.name for f in dataclasses.fields(config)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise KeyError(f"{name}: unknown config fields {', '.join(unknown)} (known: {', '.join(sorted(known))})")
        config = dataclasses.replace(config, **overrides)
    return spec.factory(config), config
