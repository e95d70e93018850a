"""Learned guidance: checkpoints, their locations, and the model component.

The learned parts of the thesis (the GCN guiding the itinerary search, §3.3.4; the
MPNN ordering the DTNU search, ch. 6) are plugins like any other: a model component
loads a checkpoint once per stack and hands it to the bounds, heuristics or child
orders that declare ``uses_model=True``.  Importing this package needs no torch:
torch is imported inside the functions that use it (the ``learn`` extra), so the
registry can list a model component, and say which extra it needs, on a machine
without torch.

"thesis" means K. Osanlou, *Learning off-road maneuver plans for autonomous
vehicles*, PhD thesis, Université PSL (Paris-Dauphine), 2021.
"""

from maneuver.plugins.learning.checkpoints import (
    FORMAT,
    FORMAT_VERSION,
    CheckpointMetadata,
    check_graph_fingerprint,
    load_checkpoint,
    save_checkpoint,
    training_summary,
)
from maneuver.plugins.learning.devices import parse_device, resolve_device
from maneuver.plugins.learning.locations import PACKAGE_PREFIX, resolve_checkpoint
from maneuver.plugins.learning.models import (
    LoadedModel,
    ModelOptions,
    load_model,
    model_factory,
    model_spec,
)

__all__ = [
    "FORMAT",
    "FORMAT_VERSION",
    "PACKAGE_PREFIX",
    "CheckpointMetadata",
    "LoadedModel",
    "ModelOptions",
    "check_graph_fingerprint",
    "load_checkpoint",
    "load_model",
    "model_factory",
    "model_spec",
    "parse_device",
    "resolve_checkpoint",
    "resolve_device",
    "save_checkpoint",
    "training_summary",
]
