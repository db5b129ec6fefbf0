"""Reconstruction with a trained model: load a checkpoint, fit/encode the cloud, extract the mesh.

Works for every model with a ``field(points, normals)`` method (NKF and the
learned baselines).  Checkpoints are loaded with ``weights_only=True``.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import time
import typing
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from nkf.device import resolve_device
from nkf.extraction import ExtractionConfig, extract_mesh
from nkf.interface import InputError, Reconstruction, validate_cloud


def config_from_dict(config_type: type, values: dict[str, Any]) -> Any:
    """Rebuild a (nested) frozen config dataclass from its ``asdict`` form."""
    hints = typing.get_type_hints(config_type)
    kwargs = {}
    for f in dataclasses.fields(config_type):
        if f.name not in values:
            continue
        value, hint = values[f.name], hints[f.name]
        if dataclasses.is_dataclass(hint):
            value = config_from_dict(hint, value)
        elif isinstance(value, list):
            value = tuple(value)
        kwargs[f.name] = value
    return config_type(**kwargs)


def config_with_overrides(config_type: type, overrides: dict[str, Any]) -> Any:
    """The default ``config_type`` with dotted-field overrides, e.g. {"backbone.features": 32}.

    Raises KeyError naming the unknown group or field.
    """
    values = json.loads(json.dumps(dataclasses.asdict(config_type())))
    for name, value in overrides.items():
        *groups, leaf = name.split(".")
        holder = values
        for key in groups:
            if not isinstance(holder.get(key), dict):
                raise KeyError(f"{name!r}: no config group {key!r}")
            holder = holder[key]
        if leaf not in holder:
            raise KeyError(f"{name!r}: no field {leaf!r} (fields: {', '.join(holder)})")
        holder[leaf] = value
    return config_from_dict(config_type, values)


@dataclass(frozen=True)
class LearnedMethodConfig:
    """checkpoint: path of a ``model.pt`` written by ``nkf-bench train``; device: 'auto', 'cpu' or 'cuda'."""

    checkpoint: str = ""
    device: str = "auto"


@functools.lru_cache(maxsize=8)
def _file_hash(path: str, mtime: float) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


class LearnedMethod:
    """A trained model as a reconstruction method (``nkf``, ``onet``, ``conv_onet``, ``conv_onet_pm``)."""

    def __init__(self, name: str, build: Callable[[Any], nn.Module], config_type: type,
                 config: LearnedMethodConfig) -> None:
        self.name, self.config = name, config
        path = Path(config.checkpoint)
        if not path.is_file():
            raise InputError(f"{name}: checkpoint {path} not found; train one with `nkf-bench train --model {name}` "
                             f"or pass --set {name}.checkpoint=PATH")
        try:
            state = torch.load(path, weights_only=True, map_location="cpu")
            meta = state["meta"]
        except Exception as exc:
            raise InputError(f"{path}: not a checkpoint written by nkf-bench train ({type(exc).__name__})") from None
        if meta.get("model") != name:
            raise InputError(f"{path}: holds a {meta.get('model')!r} model, not {name!r}")
        self.meta = meta
        model_config = config_from_dict(config_type, meta["model_config"])
        # fields the method's config shares with the model's replace the trained values where set (LIG's patch)
        shared = {f.name for f in dataclasses.fields(model_config)} & {f.name for f in dataclasses.fields(config)}
        overrides = {k: getattr(config, k) for k in sorted(shared) if getattr(config, k)}
        self.model = build(dataclasses.replace(model_config, **overrides) if overrides else model_config)
        self.model.load_state_dict(state["model"])
        self.model.eval()
        self.device = resolve_device(config.device)
        self.model.to(self.device)
        self.checkpoint_hash = _file_hash(str(path.resolve()), path.stat().st_mtime)

    @torch.no_grad()
    def reconstruct(self, points: np.ndarray, normals: np.ndarray,
                    extraction: ExtractionConfig = ExtractionConfig()) -> Reconstruction:
        points, normals = validate_cloud(points, normals)
        start = time.perf_counter()
        p = torch.as_tensor(points, dtype=torch.float32, device=self.device)
        n = torch.as_tensor(normals, dtype=torch.float32, device=self.device)
        field = self.model.field(p, n)
        if self.device.type == "cuda":
            torch.cuda.synchronize()
        fitted = time.perf_counter()

        def evaluate(queries: np.ndarray) -> np.ndarray:
            return field(torch.as_tensor(queries, device=self.device)).float().cpu().numpy()

        result = extract_mesh(evaluate, extraction, hint_points=points)
        return Reconstruction(result.mesh, evaluate,
                              {"fit": fitted - start, **getattr(self.model, "last_timings", {}),
                               "evaluation": result.seconds_evaluation,
                               "marching_cubes": result.seconds_marching_cubes},
                              {"evaluations": result.evaluations, "checkpoint": self.config.checkpoint})
