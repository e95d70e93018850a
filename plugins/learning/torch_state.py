"""The torch part of a training run's state: weights, optimiser, random generators, threads.

Why one module: every trainer on the shared driver (:mod:`.trainer`: the itinerary GCN
and its policy gradient, the DTNU MPNN, the feasibility MLP) must save the same things
for ``resume=True`` to continue exactly: the network's and the optimiser's states, and
torch's random generators, from which the next epoch's dropout masks are drawn (the
CUDA ones too when training on a GPU).  Written once, every resume file holds them
under the same keys (``model``, ``optimizer``, ``torch_rng``, ``cuda_rng``) as plain
tensors and dicts, readable with ``torch.load(weights_only=True)``, and every trainer
reads them back the same way.

torch is imported inside the functions: a component module (the GCN heuristics) may
import this one without making the registry import torch.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import torch

__all__ = ["restore_training_state", "torch_threads", "training_state", "weights_copy"]


def training_state(module: torch.nn.Module, optimizer: torch.optim.Optimizer,
                   device: torch.device, *, weights: dict[str, torch.Tensor] | None = None,
                   torch_rng: torch.Tensor | None = None) -> dict[str, Any]:
    """The resume-file keys that put ``module`` and ``optimizer`` back as they are now.

    ``weights`` / ``torch_rng`` (default: the module's and torch's current ones) let a
    run cut in the middle of a step save those of before the step, so that the resumed
    run redoes it with the same dropout masks.  ``cuda_rng`` is ``None`` off CUDA.
    """
    import torch

    return {"model": module.state_dict() if weights is None else weights,
            "optimizer": optimizer.state_dict(),
            "torch_rng": torch.get_rng_state() if torch_rng is None else torch_rng,
            "cuda_rng": torch.cuda.get_rng_state_all() if device.type == "cuda" else None}


def restore_training_state(payload: dict[str, Any], module: torch.nn.Module,
                           optimizer: torch.optim.Optimizer, device: torch.device) -> None:
    """Load what :func:`training_state` saved into ``module``, ``optimizer`` and torch's
    generators (the CUDA ones when training on CUDA and the file has them)."""
    import torch

    module.load_state_dict(payload["model"])
    optimizer.load_state_dict(payload["optimizer"])
    torch.set_rng_state(payload["torch_rng"])
    if device.type == "cuda" and payload.get("cuda_rng") is not None:
        torch.cuda.set_rng_state_all(payload["cuda_rng"])


def weights_copy(module: torch.nn.Module) -> dict[str, torch.Tensor]:
    """A detached copy of ``module``'s state dict: the best epoch's weights must not
    follow the training that goes on after it."""
    return {key: value.detach().clone() for key, value in module.state_dict().items()}


@contextlib.contextmanager
def torch_threads(count: int | None) -> Iterator[None]:
    """Run the block with ``count`` torch intra-op threads, then restore the setting
    (``None`` or ``0``: leave it).  Why: the networks here are small, and on a loaded
    machine torch's threads mostly wait for each other (one thread was about 100 times
    faster than two on the development machine)."""
    if count is None or count <= 0:
        yield
        return
    import torch

    before = torch.get_num_threads()
    if before != count:
        torch.set_num_threads(count)
    try:
        yield
    finally:
        if before != count:
            torch.set_num_threads(before)
