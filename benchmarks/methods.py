"""The method registry: every reconstruction method by name, with its typed config.

Besides the project's own methods it holds the methods of other packages:

- every entry point of the group ``nkf_bench.methods`` (registered under the entry point's
  name when this module is imported), and
- ``module:attr`` or ``path/to/file.py:attr`` references, registered on first use by
  :func:`resolve` (the command line's ``--methods``, ``--method`` and ``--extra-methods``).

Either kind points at a *factory*: called with no argument it returns a
:class:`nkf.interface.Method` with its default config (a dataclass, frozen or not); called with a
config of that type it returns the method with that config.  A :class:`MethodSpec` works too.
An outside method's version (its distribution's, its module's ``__version__``, or the sha256 of
its source file) enters its config hash, so a new version computes new rows.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.util
import json
import re
import sys
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

from benchmarks.registry import Registry
from nkf.interface import Method

ENTRY_POINT_GROUP = "nkf_bench.methods"
BUILTIN = "nkf-bench"
# a name must survive `--methods a,b` and `--set NAME.FIELD=VALUE`
NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]*")


class PluginError(ValueError):
    """An outside method cannot be loaded or does not keep the Method contract; the message says which and why."""


@dataclass(frozen=True)
class MethodSpec:
    """How to build a method: a callable giving its default config, and a factory taking a config.

    origin: where it comes from ('nkf-bench', an entry point's distribution, or a module:attr
    reference); version: the outside method's version ('' for the project's own).
    """

    name: str
    default_config: Callable[[], Any]
    factory: Callable[[Any], Method]
    description: str
    origin: str = BUILTIN
    version: str = ""


METHODS: Registry[MethodSpec] = Registry("method")


@dataclass(frozen=True)
class ModelSpec:
    """A trainable model: its config dataclass, constructor, and the default L1 surface weight.

    method_config: the config of the method that reconstructs with it (nkf.learned.LearnedMethodConfig
    unless given; LIG's adds the part size and the fitting steps).
    """

    name: str
    config_type: type
    build: Callable[[Any], Any]
    l1_weight: float
    description: str
    method_config: type | None = None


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
    from baselines.lig import LIG, LIGConfig, LIGMethodConfig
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
    MODELS.add("lig", ModelSpec("lig", LIGConfig, LIG, 0.0,
                                "Local Implicit Grids: a part autoencoder's decoder, codes fitted at test time",
                                LIGMethodConfig))
    for spec in (MODELS[n] for n in MODELS.names()):
        def factory(config, spec=spec):
            return LearnedMethod(spec.name, spec.build, spec.config_type, config)

        def default_config(spec=spec):
            return (spec.method_config or LearnedMethodConfig)(checkpoint=str(default_checkpoint(spec.name)))

        METHODS.add(spec.name, MethodSpec(spec.name, default_config, factory, spec.description))

    METHODS.add("ns", MethodSpec("ns", NeuralSplinesConfig, _neural_splines,
                                 "Neural Splines: kernel ridge regression with the fixed Neural Spline kernel"))
    METHODS.add("spsr", MethodSpec("spsr", SPSRConfig, _spsr, "screened Poisson surface reconstruction (pymeshlab)"))


_register_builtin()


def _checked(method: Any, where: str) -> Any:
    """``method`` if it keeps the Method contract (name, dataclass config, reconstruct), else PluginError."""
    config = getattr(method, "config", None)
    if not callable(getattr(method, "reconstruct", None)):
        raise PluginError(f"{where}: returned {type(method).__name__}, which has no reconstruct(points, normals, extraction)")
    if config is None or not dataclasses.is_dataclass(config) or isinstance(config, type):
        raise PluginError(f"{where}: the method's .config must be a dataclass instance, got {type(config).__name__}")
    return method


def spec_from(target: Any, name: str, origin: str, version: str) -> MethodSpec:
    """A MethodSpec from a plugin's target: a MethodSpec (renamed to ``name``) or a factory."""
    if isinstance(target, MethodSpec):
        return dataclasses.replace(target, name=name, origin=origin, version=version)
    if not callable(target):
        raise PluginError(f"{origin}: {type(target).__name__} is neither a method factory nor a MethodSpec")
    def make(*config: Any) -> Any:
        try:
            method = target(*config)
        except Exception as exc:  # someone else's constructor: one line naming it
            raise PluginError(f"{origin}: building the method failed: {type(exc).__name__}: {exc}") from None
        return _checked(method, origin)

    doc = (getattr(target, "__doc__", None) or "").strip().splitlines()
    return MethodSpec(name, lambda: make().config, make, doc[0] if doc else f"from {origin}", origin, version)


def _lazy_entry_point(ep: metadata.EntryPoint) -> MethodSpec:
    """The spec of entry point ``ep``, importing its target only when the method is first built."""
    dist = getattr(ep, "dist", None)
    version = dist.version if dist is not None else "unknown"
    origin = f"{dist.name if dist is not None else ep.value} {version} (entry point {ep.name} = {ep.value})"
    loaded: list[MethodSpec] = []

    def spec() -> MethodSpec:
        if not loaded:
            try:
                target = ep.load()
            except Exception as exc:  # any import error of someone else's package, reported on one line
                raise PluginError(f"{origin}: cannot be loaded: {type(exc).__name__}: {exc}") from None
            loaded.append(spec_from(target, ep.name, origin, version))
        return loaded[0]

    return MethodSpec(ep.name, lambda: spec().default_config(), lambda config: spec().factory(config),
                      f"from {dist.name if dist is not None else ep.value} {version}", origin, version)


def _register_entry_points() -> None:
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        if not NAME.fullmatch(ep.name):
            warnings.warn(f"entry point {ep.name!r} ({ep.value}): not a usable method name "
                          "(letters, digits, '_' and '-', starting with a letter); skipped", stacklevel=2)
        elif ep.name in METHODS:
            warnings.warn(f"entry point {ep.name!r} ({ep.value}): the name is taken by "
                          f"{METHODS[ep.name].origin}; skipped", stacklevel=2)
        else:
            METHODS.add(ep.name, _lazy_entry_point(ep))


_register_entry_points()


def _import_target(reference: str) -> tuple[Any, str]:
    """The object ``module:attr`` or ``file.py:attr`` names, and its version."""
    where, _, attr = reference.rpartition(":")
    if not where or not attr:
        raise PluginError(f"{reference!r}: expected a method name or MODULE:FACTORY (or path/to/file.py:FACTORY)")
    try:
        if where.endswith(".py"):
            path = Path(where).resolve()
            if not path.is_file():
                raise PluginError(f"{reference}: no such file {path}")
            module_name = f"nkf_bench_method_{hashlib.sha256(str(path).encode()).hexdigest()[:12]}"
            spec = importlib.util.spec_from_file_location(module_name, path)
            module = importlib.util.module_from_spec(spec)
            sys.modules[module_name] = module
            spec.loader.exec_module(module)
        else:
            module = importlib.import_module(where)
    except PluginError:
        raise
    except Exception as exc:  # whatever the user's module raises on import
        raise PluginError(f"{reference}: cannot import {where}: {type(exc).__name__}: {exc}") from None
    target = module
    for part in attr.split("."):
        if not hasattr(target, part):
            raise PluginError(f"{reference}: {where} has no attribute {attr!r}")
        target = getattr(target, part)
    return target, _module_version(module)


def _module_version(module: Any) -> str:
    """``__version__``, else the version of the distribution that ships the module, else its source's sha256."""
    version = getattr(module, "__version__", None)
    if isinstance(version, str) and version:
        return version
    top = module.__name__.split(".")[0]
    for dist in metadata.packages_distributions().get(top, []):
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            continue
    source = getattr(module, "__file__", None)
    if source and Path(source).is_file():
        return "sha256:" + hashlib.sha256(Path(source).read_bytes()).hexdigest()[:12]
    return "unknown"


def resolve(name: str) -> str:
    """The registered name of ``name``: itself when registered, else the method a ``module:attr``
    reference gives (registered under the method's own ``name`` on first use). Raises KeyError
    for an unknown plain name and PluginError for a reference that does not load."""
    if ":" not in name:
        METHODS[name]  # KeyError listing the known names
        return name
    target, version = _import_target(name)
    spec = spec_from(target, "", name, version)
    registered = target.name if isinstance(target, MethodSpec) else getattr(spec.factory(), "name", None)
    if not isinstance(registered, str) or not NAME.fullmatch(registered):
        raise PluginError(f"{name}: the method's name {registered!r} must be letters, digits, '_' or '-', "
                          "starting with a letter")
    spec = dataclasses.replace(spec, name=registered)
    if registered in METHODS:
        if METHODS[registered].origin != name:
            raise PluginError(f"{name}: its method is named {registered!r}, which {METHODS[registered].origin} "
                              "has taken already")
        return registered
    METHODS.add(registered, spec)
    return registered


def origin(name: str) -> dict[str, str]:
    """What rows record of method ``name``'s source: where it comes from and its version."""
    spec = METHODS[name]
    return {"name": name, "origin": spec.origin, "version": spec.version}


def config_json(config: Any) -> str:
    """Canonical JSON of a config dataclass."""
    return json.dumps(dataclasses.asdict(config), sort_keys=True, default=str)


def config_hash(name: str, config: Any, checkpoint_hash: str = "") -> str:
    """Short stable hash of a method label, its config and its weights.

    A checkpoint enters by the hash of its bytes, not by its path, so the same
    weights give the same hash from any folder.
    """
    values = dataclasses.asdict(config)
    if checkpoint_hash and "checkpoint" in values:
        values["checkpoint"] = checkpoint_hash
    version = METHODS[name].version if name in METHODS else ""
    label = f"{name}@{version}" if version else name  # the project's own methods keep their stored hashes
    return hashlib.sha256(f"{label}:{json.dumps(values, sort_keys=True, default=str)}".encode()).hexdigest()[:12]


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
