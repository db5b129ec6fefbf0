"""The method registry: every reconstruction method by name, with its typed config."""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from benchmarks.registry import Registry
from nkf.interface import Method


@dataclass(frozen=True)
class MethodSpec:
    """How to build a method: a callable giving its default config, and a factory taking a config."""

    name: str
    default_config: Callable[[], Any]
    factory: Callable[[Any], Method]
    description: str


METHODS: Registry[MethodSpec] = Registry("method")


@dataclass(frozen=True)
class ModelSpec:
    """A trainable model: its config dataclass, constructor, and the default L1 surface weight."""

    name: str
    config_type: type
    build: Callable[[Any], Any]
    l1_weight: float
    description: str


MODELS: Registry[ModelSpec] = Registry("model")
CHECKPOINTS = Path(__file__).resolve().parents[1] / "checkpoints"


def default_checkpoint(model: str) -> Path:
    """The weights a learned method uses unless told otherwise: the model zoo's all-category
    noise-free 1k model where the zoo has it, else the shipped ``checkpoints/<model>.pt``."""
    zoo = CHECKPOINTS / "zoo" / f"{model},all,noise=0,n=1000" / "model.pt"  # benchmarks.zoo's folder of that job
    return zoo if zoo.is_file() else CHECKPOINTS / f"{model}.pt"


def _neural_splines(config):
    from baselines.neural_splines import NeuralSplines

    return NeuralSplines(config)


def _spsr(config):
    from baselines.spsr import ScreenedPoisson

    return ScreenedPoisson(config)


def _register_builtin() -> None:
    from baselines.neural_splines import NeuralSplinesConfig
    from baselines.occnet import ConvOccNet, ConvOccNetConfig, OccNet, OccNetConfig
    from baselines.spsr import SPSRConfig
    from nkf.learned import LearnedMethod, LearnedMethodConfig
    from nkf.model import NeuralKernelField, NKFConfig

    MODELS.add("nkf", ModelSpec("nkf", NKFConfig, NeuralKernelField, 0.01,
                                "Neural Kernel Fields: learned kernel + kernel ridge regression"))
    MODELS.add("onet", ModelSpec("onet", OccNetConfig, OccNet, 0.0, "Occupancy Networks (global code)"))
    MODELS.add("conv_onet", ModelSpec("conv_onet", ConvOccNetConfig, ConvOccNet, 0.0,
                                      "Convolutional Occupancy Networks (grid features + MLP)"))
    MODELS.add("conv_onet_pm", ModelSpec(
        "conv_onet_pm", ConvOccNetConfig, lambda c: ConvOccNet(dataclasses.replace(c, plus_minus=True)), 0.0,
        "Conv-OccNet* (encoder also sees the +/- points)"))
    for spec in (MODELS[n] for n in MODELS.names()):
        def factory(config, spec=spec):
            return LearnedMethod(spec.name, spec.build, spec.config_type, config)

        def default_config(spec=spec):
            return LearnedMethodConfig(checkpoint=str(default_checkpoint(spec.name)))

        METHODS.add(spec.name, MethodSpec(spec.name, default_config, factory, spec.description))

    METHODS.add("ns", MethodSpec("ns", NeuralSplinesConfig, _neural_splines,
                                 "Neural Splines: kernel ridge regression with the fixed Neural Spline kernel"))
    METHODS.add("spsr", MethodSpec("spsr", SPSRConfig, _spsr, "screened Poisson surface reconstruction (pymeshlab)"))


_register_builtin()


def config_json(config: Any) -> str:
    """Canonical JSON of a config dataclass."""
    return json.dumps(dataclasses.asdict(config), sort_keys=True)


def config_hash(name: str, config: Any, checkpoint_hash: str = "") -> str:
    """Short stable hash of a method label, its config and its weights.

    A checkpoint enters by the hash of its bytes, not by its path, so the same
    weights give the same hash from any folder.
    """
    values = dataclasses.asdict(config)
    if checkpoint_hash and "checkpoint" in values:
        values["checkpoint"] = checkpoint_hash
    return hashlib.sha256(f"{name}:{json.dumps(values, sort_keys=True)}".encode()).hexdigest()[:12]


def build(name: str, overrides: dict[str, Any] | None = None) -> tuple[Method, Any]:
    """Instantiate method ``name`` with its default config updated by ``overrides``."""
    spec = METHODS[name]
    config = spec.default_config()
    if overrides:
        known = {f.name for f in dataclasses.fields(config)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise KeyError(f"{name}: unknown config fields {', '.join(unknown)} (known: {', '.join(sorted(known))})")
        config = dataclasses.replace(config, **overrides)
    return spec.factory(config), config
