"""The options every ``maneuver train`` command shares, declared once.

Why: the trainers (the itinerary GCN, the feasibility MLP, the DTNU MPNN) all run on
the shared trainer (:mod:`maneuver.plugins.learning.trainer`), so ``--max-epochs``,
``--patience``, ``--train-seconds``, ``--out``, ``--resume``, ``--seed``... mean the
same thing in each and must be spelt, typed and explained the same way.  A trainer
names the options it takes, in the order its ``--help`` lists them, with its own
defaults, and may say more in a help text of its own (the thesis' value, what the
seed seeds); its other options sit between the calls.  The values are checked by
:mod:`maneuver.plugins.learning.trainer_checks`.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["TRAINING_OPTIONS", "TrainingOption", "add_training_options"]


@dataclass(frozen=True)
class TrainingOption:
    """One shared option: its flag, its usual help text, its type and metavar;
    ``switch``: an on/off flag (``store_true``, default off)."""

    flag: str
    help: str
    type: Callable[[str], Any] | None = None
    metavar: str | None = None
    switch: bool = False


#: The shared options by destination name, with their usual help texts.
TRAINING_OPTIONS: dict[str, TrainingOption] = {
    "lr": TrainingOption("--lr", "learning rate", float),
    "batch_size": TrainingOption("--batch-size", "mini-batch size", int),
    "max_epochs": TrainingOption("--max-epochs", "epochs at most", int),
    "patience": TrainingOption("--patience", "stop after this many epochs without a lower "
                                             "validation loss", int),
    "train_seconds": TrainingOption("--train-seconds", "start no epoch once training has "
                                                       "taken this long", float, "SECONDS"),
    "out": TrainingOption("--out", "the best checkpoint (resume file and curves beside it)",
                          Path, "FILE"),
    "resume": TrainingOption("--resume", "continue the training of --out from its resume "
                                         "file", switch=True),
    "device": TrainingOption("--device", "torch device: cpu, cuda, cuda:N"),
    "threads": TrainingOption("--threads", "torch CPU threads", int),
    "seed": TrainingOption("--seed", "seed of the data, the split, the initial weights "
                                     "and the shuffles", int),
    "no_progress": TrainingOption("--no-progress", "no progress lines on stderr",
                                  switch=True),
}


def add_training_options(parser: argparse.ArgumentParser | argparse._ArgumentGroup,
                         defaults: Mapping[str, Any],
                         helps: Mapping[str, str] | None = None) -> None:
    """Add the shared options that ``defaults`` names, in its order, each with its
    default there (``False`` for a switch) and the help text of ``helps`` or the
    usual one of :data:`TRAINING_OPTIONS`."""
    texts = dict(helps or {})
    unknown = sorted((set(defaults) | set(texts)) - set(TRAINING_OPTIONS))
    if unknown:
        raise ValueError(f"unknown training options {unknown}; known: "
                         f"{sorted(TRAINING_OPTIONS)}")
    for name, default in defaults.items():
        option = TRAINING_OPTIONS[name]
        text = texts.get(name, option.help)
        if option.switch:
            if default is not False:
                raise ValueError(f"{option.flag} is a switch: its default is off (False)")
            parser.add_argument(option.flag, action="store_true", help=text)
            continue
        extra: dict[str, Any] = {} if option.metavar is None else {"metavar": option.metavar}
        if option.type is not None:
            extra["type"] = option.type
        parser.add_argument(option.flag, default=default, help=text, **extra)
