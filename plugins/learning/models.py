"""The model component: options of a stack's ``[model]`` table, the loaded model, and
the factory that builds it from a checkpoint.

A stack names its model once::

    [model]
    name = "gcn_itinerary"
    checkpoint = "package:my_package.models/gcn-small.pt"
    device = "cpu"

The stack builds it once (``spec.factory(options)``, the checkpoint read once) and
hands the :class:`LoadedModel` to every bound, heuristic or child order whose spec
says ``uses_model=True``, as ``factory(options, model)``.  Why one object shared:
a checkpoint is read and moved to its device once per stack, not once per
component or per instance.  A plugin registers its model with :func:`model_spec`
(or :func:`model_factory` inside its own ``ModelSpec``); it supplies only the
function that builds the network from the checkpoint's hyperparameters.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from maneuver.errors import ModelError
from maneuver.plugins.learning.checkpoints import (
    CheckpointMetadata,
    check_graph_fingerprint,
    load_checkpoint,
)
from maneuver.plugins.learning.devices import parse_device, resolve_device
from maneuver.plugins.learning.requirements import NEEDS_TORCH
from maneuver.specs import ModelSpec

if TYPE_CHECKING:
    import torch

#: How many key names a state-dict mismatch lists before "... (N more)".
_KEYS_SHOWN = 8


@dataclass(frozen=True, kw_only=True)
class ModelOptions:
    """Options of every model component (a plugin may subclass it to add its own).

    - ``checkpoint``: a file path (``~`` expanded, relative to the current
      directory) or ``package:<dotted.package>/<file>``.
    - ``device``: ``"cpu"`` (default), ``"cuda"`` or ``"cuda:N"``; a CUDA device on
      a torch without CUDA is refused, never replaced by the CPU.
    - ``strict``: every weight of the network must be in the checkpoint and every
      tensor of the checkpoint must be used (``load_state_dict(strict=...)``).
    """

    checkpoint: str
    device: str = "cpu"
    strict: bool = True

    def __post_init__(self) -> None:
        if not self.checkpoint.strip():
            raise ValueError("checkpoint: expected a path or 'package:<package>/<file>'")
        parse_device(self.device)


@dataclass(frozen=True, eq=False)
class LoadedModel:
    """A network ready for inference, as the stack hands it to the components using it.

    ``module`` is in eval mode on ``device``; ``metadata`` is the checkpoint's;
    ``location`` is the checkpoint as the stack named it (used in messages).
    """

    module: torch.nn.Module
    metadata: CheckpointMetadata
    location: str
    device: torch.device

    @property
    def architecture(self) -> str:
        return self.metadata.architecture

    @property
    def problem(self) -> str:
        return self.metadata.problem

    def check_instance(self, fingerprint: str) -> None:
        """Refuse an instance on another graph than the one the checkpoint is bound to
        (a no-op for a checkpoint not bound to a graph); call it in ``prepare``."""
        check_graph_fingerprint(self.metadata, fingerprint, source=self.location)


def load_model(options: ModelOptions, *, architecture: str, problem: str,
               build_module: Callable[..., torch.nn.Module]) -> LoadedModel:
    """Read ``options.checkpoint``, rebuild the network, load its weights, move it to
    ``options.device`` in eval mode.  Every refusal is a :class:`ModelError`."""
    source = options.checkpoint
    device = resolve_device(options.device, source=source)
    state_dict, metadata = load_checkpoint(source, architecture=architecture, problem=problem,
                                           device=str(device))
    module = build_network(build_module, metadata, source, state_dict)
    _load_weights(module, state_dict, strict=options.strict, source=source)
    module.to(device)
    module.eval()
    return LoadedModel(module=module, metadata=metadata, location=source, device=device)


def model_factory(architecture: str, problem: str,
                  build_module: Callable[..., torch.nn.Module],
                  ) -> Callable[[ModelOptions], LoadedModel]:
    """The ``ModelSpec.factory`` of a model: ``factory(options) -> LoadedModel``.

    ``build_module(**metadata.hyperparameters)`` builds the untrained network of
    ``architecture``; the checkpoint must be for ``architecture`` and ``problem``.
    """

    def factory(options: ModelOptions) -> LoadedModel:
        return load_model(options, architecture=architecture, problem=problem,
                          build_module=build_module)

    factory.__name__ = factory.__qualname__ = f"load_{architecture}_model"
    factory.__doc__ = f"Load a {architecture!r} checkpoint for problem {problem!r}."
    return factory


def model_spec(name: str, *, architecture: str, problem: str,
               build_module: Callable[..., torch.nn.Module], config: type = ModelOptions,
               summary: str = "", **fields: Any) -> ModelSpec:
    """A ``ModelSpec`` for ``architecture`` on ``problem``, needing the ``learn`` extra.

    ``config`` is :class:`ModelOptions` or a subclass; other ``ModelSpec`` fields
    may be passed as keywords.
    """
    return ModelSpec(name=name, factory=model_factory(architecture, problem, build_module),
                     config=config, applies_to=(problem,), **NEEDS_TORCH,
                     architecture=architecture, summary=summary, **fields)


def check_sizes(hyperparameters: dict[str, Any], state_dict: dict[str, Any],
                source: str) -> None:
    """Refuse hyperparameters that no network of these weights can have, before any
    network is built.

    Why: ``build_module`` allocates what the metadata asks, so ``hidden: [1e6, 1e6]``
    would try terabytes and ``-5`` would fail deep inside torch.  Every architecture's
    sizes (widths, depths, feature counts) are whole numbers from 1 to the number of
    weights the checkpoint holds (a network never has more units or layers than
    weights), and a drop rate lies in ``[0, 1)``: checked here for every
    architecture, whatever its keys are called.
    """
    weights = sum(int(getattr(t, "numel", lambda: 0)()) for t in state_dict.values())
    for key, value in hyperparameters.items():
        sizes = value if isinstance(value, list) else [value]
        if key == "dropout":
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not 0.0 <= value < 1.0:
                raise ModelError("a drop rate must be a number in [0, 1)", source=source,
                                 field=f"metadata.hyperparameters.{key}", value=value)
            continue
        if not sizes or not all(isinstance(v, int) and not isinstance(v, bool)
                                for v in sizes):
            continue  # not a size (flags, names, normalisation constants, None)
        bad = [v for v in sizes if not 1 <= v <= max(weights, 1)]
        if bad:
            raise ModelError(f"a size must be a whole number from 1 to {weights} (the "
                             "weights this checkpoint holds)", source=source,
                             field=f"metadata.hyperparameters.{key}", value=value)


def build_network(build_module: Callable[..., torch.nn.Module], metadata: CheckpointMetadata,
           source: str, state_dict: dict[str, Any] | None = None) -> torch.nn.Module:
    """The untrained network the checkpoint's hyperparameters describe (sizes checked
    against the weights first, :func:`check_sizes`; a builder's own refusal, a
    ``ValueError``, is a ModelError naming the hyperparameters)."""
    import torch

    hyperparameters = metadata.hyperparameters
    if state_dict is not None:
        check_sizes(hyperparameters, state_dict, source)
    try:
        inspect.signature(build_module).bind(**hyperparameters)
    except TypeError as exc:
        raise ModelError(f"the hyperparameters do not fit {metadata.architecture!r}: {exc}",
                         source=source, field="metadata.hyperparameters",
                         value=hyperparameters) from None
    except ValueError:  # no signature to check (a builtin): let the call decide
        pass
    try:
        module = build_module(**hyperparameters)
    except (ValueError, TypeError, RuntimeError) as exc:
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:200]
        raise ModelError(f"the hyperparameters do not describe a {metadata.architecture!r} "
                         f"network: {reason}", source=source,
                         field="metadata.hyperparameters") from None
    if not isinstance(module, torch.nn.Module):
        raise TypeError(f"build_module of {metadata.architecture!r} returned "
                        f"{type(module).__name__}, not a torch.nn.Module")
    return module


def _load_weights(module: torch.nn.Module, state_dict: dict[str, Any], *, strict: bool,
                  source: str) -> None:
    """``load_state_dict`` with a message naming the keys that do not match."""
    expected = module.state_dict()
    missing = [key for key in expected if key not in state_dict]
    unexpected = [key for key in state_dict if key not in expected]
    if strict and (missing or unexpected):
        parts = []
        if missing:
            parts.append(f"missing keys {_listing(missing)}")
        if unexpected:
            parts.append(f"unexpected keys {_listing(unexpected)}")
        raise ModelError("the weights do not fit the network built from "
                         f"metadata.hyperparameters: {'; '.join(parts)}", source=source,
                         field="state_dict")
    try:
        module.load_state_dict(state_dict, strict=strict)
    except RuntimeError as exc:  # shapes differ
        text = " ".join(str(exc).split())
        raise ModelError(f"the weights do not fit the network built from "
                         f"metadata.hyperparameters: {text}", source=source,
                         field="state_dict") from None


def _listing(keys: list[str]) -> str:
    shown = ", ".join(keys[:_KEYS_SHOWN])
    more = f", ... ({len(keys) - _KEYS_SHOWN} more)" if len(keys) > _KEYS_SHOWN else ""
    return f"[{shown}{more}]"
