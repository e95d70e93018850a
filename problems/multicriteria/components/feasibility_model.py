"""The ``feasibility_mlp`` model component with a hint for a missing checkpoint.

Why a wrapper: a stack may name a checkpoint file of its own (``maneuver train
feasibility`` writes ``feasibility.pt`` by default, thesis §5.2.2) instead of the one
shipped in the package (``package:maneuver.problems.multicriteria.learning/
feasibility-mlp.pt``).  When that file is missing the message must say how to make it,
on one line, rather than only that it cannot be read.  A checkpoint whose weights hold NaN or inf
(a diverged training, a damaged file) is refused here too: its predictions would reach
the MILP backend as non-finite costs, which HiGHS does not reject but may spin on.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from maneuver.errors import ModelError


def load_feasibility_model(options: Any) -> Any:
    """``ModelSpec.factory``: load the checkpoint (learning/networks.py), or refuse a
    missing file naming the command that trains one."""
    location = str(options.checkpoint)
    if not location.startswith("package:") and not Path(location).expanduser().exists():
        raise ModelError("no feasibility checkpoint there; train one with 'maneuver train "
                         f"feasibility --out {location}' (extra 'learn'), or set "
                         "[model] checkpoint to an existing file", source=location,
                         field="model.checkpoint", value=location)
    from maneuver.problems.multicriteria.learning.networks import load_feasibility_mlp

    model = load_feasibility_mlp(options)
    check_finite_weights(model)
    return model


def check_finite_weights(model: Any) -> None:
    """Refuse a loaded model whose parameters or buffers hold NaN or inf, naming the
    checkpoint and the first such tensor."""
    import torch

    for name, tensor in model.module.state_dict().items():
        if not torch.is_floating_point(tensor) or bool(torch.isfinite(tensor).all()):
            continue
        kind = "NaN" if bool(torch.isnan(tensor).any()) else "inf"
        raise ModelError(f"the weights hold {kind} values, so every prediction would; "
                         "retrain the model or use another checkpoint",
                         source=str(model.location), field=f"weights.{name}", value=kind)
