"""DTNUs that no fixed schedule solves: drawn, proven, labelled (thesis §2.6, §6.2.5, §6.2.6).

A strongly controllable DTNU (§2.6) is solved by one fixed schedule, found exactly
before any tree search (:mod:`maneuver.problems.dtnu.solvers.strong`); on the
generator's DTNUs of §6.2.5 with the sizes of B1-B3 about 95% are. A set meant to
measure *reactive* strategies must leave those out, and must do so by proof:

- :func:`draw_not_strong` draws DTNUs of the §6.2.5 generator, one random stream per
  draw (seeded by ``(seed, draw)``, so draw ``k`` is the same DTNU whatever the
  count, and the DTNU named ``B2-417`` is draw 417), and keeps a DTNU only when
  :func:`~maneuver.problems.dtnu.solvers.strong.check_strong` answers
  ``not_strong``: no schedule satisfies the constraints even for a finite set of
  realizations (an exact proof). DTNUs it proves strong are rejected, and so are
  those it leaves undecided (its round cap, its combination cap, its time limit):
  each is counted. The check runs on the DTN backend of the stack that labels the
  set (``dtnu/ts``: ``dtn_auto``), as inside that stack's solves.
- :func:`label` solves each kept DTNU with a stack through :meth:`Stack.solve`
  (the only way to solve, docs/architecture.md), one CSV row as each finishes,
  so an interruption keeps every row written and a rerun solves only the rest.

The proof classes of a row (``proof_class``) follow ``stats`` of the Result
(docs/problems/dtnu.md, "What each verdict proves").
"""

from __future__ import annotations

import json
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.batch import read_rows, run_into_csv
from maneuver.budget import Budget
from maneuver.errors import ConfigError, InputError
from maneuver.json_data import no_duplicate_keys
from maneuver.problems.dtnu.generators import GeneratorConfig, generate_dtnu
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.solvers.rtdc import UNIT_WAITS
from maneuver.problems.dtnu.solvers.state import compile_dtnu
from maneuver.problems.dtnu.solvers.strong import check_strong
from maneuver.problems.dtnu.status import DtnuStatus
from maneuver.progress import Progress
from maneuver.result import Result

__all__ = ["ANSWERED_BY", "LABEL_FIELDS", "DrawCounts", "answered_by", "draw_not_strong",
           "label", "label_summary", "leaf_solver_of", "proof_class", "read_manifest",
           "write_manifest"]

#: The files of an output folder.
DTNUS_JSON, DTNUS_TEXT, MANIFEST = "dtnus.json", "dtnus.txt", "generation.json"
LABELS_CSV, LABELS_JSON = "labels.csv", "labels.json"

#: Drawing that takes longer than this shows a progress line (a quick run shows none).
PROGRESS_AFTER_SECONDS = 1.0

LABEL_FIELDS = ("index", "name", "controllables", "uncontrollables", "stack", "time_limit",
                "status", "proof_class", "seconds", "nodes", "strategy_nodes",
                "validated_realizations", "proof", "message")


@dataclass
class DrawCounts:
    """What :func:`draw_not_strong` drew: ``kept`` proven not strongly controllable,
    ``strong`` proven strongly controllable, ``undecided`` by reason."""

    drawn: int = 0
    kept: int = 0
    strong: int = 0
    undecided: Counter[str] = field(default_factory=Counter)

    def to_json(self) -> dict[str, Any]:
        """The counts as JSON data (``undecided`` in total and by reason)."""
        return {"drawn": self.drawn, "kept": self.kept, "rejected_strong": self.strong,
                "undecided": sum(self.undecided.values()),
                "undecided_reasons": dict(sorted(self.undecided.items()))}

    def line(self) -> str:
        """One line for people."""
        reasons = ", ".join(f"{n} {r}" for r, n in sorted(self.undecided.items()))
        undecided = sum(self.undecided.values())
        return (f"drawn {self.drawn}: {self.kept} kept (proven not strongly controllable), "
                f"{self.strong} rejected as strongly controllable, {undecided} undecided"
                + (f" ({reasons})" if reasons else ""))


LeafSolver = Callable[[Any, Any], Any]


def leaf_solver_of(stack: Any) -> LeafSolver:
    """The DTN backend a DTNU stack's solves give the strong check (``solve(dtn,
    deadline)``); a stack without one is refused."""
    backend = getattr(stack.components, "backend", None)
    if backend is None or not callable(getattr(backend, "solve", None)):
        raise ConfigError("the strong-controllability check needs a stack with a DTN "
                          "backend (the 'dtn' capability)", field="--stack", value=stack.name)
    return backend.solve


def draw_not_strong(count: int, seed: int, config: GeneratorConfig, leaf_solver: LeafSolver,
                    *, strong_time_limit: float, max_draws: int, name_prefix: str = "random",
                    progress: Progress | None = None) -> tuple[list[DTNU], DrawCounts]:
    """``count`` DTNUs proven not strongly controllable, and the counts of the draws.

    Draw ``k`` is ``generate_dtnu(default_rng([seed, k]), config)``, named
    ``{name_prefix}-{k}``; draws stop at ``count`` kept. Past ``max_draws`` draws a
    :class:`ConfigError` names ``--max-draws`` and the counts. A DTNU left undecided
    by ``strong_time_limit`` could be decided on a faster machine: the only way the
    kept set may depend on the machine, which is why that reason is counted apart.
    ``progress`` (stderr) advances per DTNU kept, shown once drawing has taken over
    :data:`PROGRESS_AFTER_SECONDS`.
    """
    counts = DrawCounts()
    kept: list[DTNU] = []
    while len(kept) < count:
        if counts.drawn >= max_draws:
            raise ConfigError(f"{counts.drawn} draws kept {len(kept)} of the {count} DTNUs "
                              f"asked for ({counts.line()}); allow more draws or ask for "
                              "fewer DTNUs", field="--max-draws", value=max_draws)
        draw = counts.drawn
        dtnu = generate_dtnu(np.random.default_rng([seed, draw]), config,
                             name=f"{name_prefix}-{draw}")
        counts.drawn += 1
        outcome = check_strong(compile_dtnu(dtnu), leaf_solver,
                               Budget(time_limit=strong_time_limit).start())
        if outcome.status == "not_strong":
            kept.append(dtnu)
            counts.kept += 1
        elif outcome.status == "strong":
            counts.strong += 1
        else:
            counts.undecided[outcome.reason or "undecided"] += 1
        if progress is not None:
            progress.enabled = time.perf_counter() - progress.started > PROGRESS_AFTER_SECONDS
            progress.advance(1 if outcome.status == "not_strong" else 0,
                             note=f"drawn {counts.drawn}")
    return kept, counts


# -- the output folder's record of what made it ----------------------------------------


def write_manifest(folder: Path, options: dict[str, Any], counts: DrawCounts | None) -> None:
    """``generation.json``: the options that made the folder's DTNUs, and the counts."""
    data = {"options": options, "counts": None if counts is None else counts.to_json()}
    (folder / MANIFEST).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")


def read_manifest(folder: Path, options: dict[str, Any]) -> dict[str, Any] | None:
    """The manifest of ``folder`` when its DTNUs were made with ``options`` (then they
    are read, not drawn again); ``None`` when there is none. Other options are refused
    on one line naming the first that differs."""
    path = folder / MANIFEST
    if not path.exists() or not (folder / DTNUS_JSON).exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"), object_pairs_hook=no_duplicate_keys)
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read it ({exc}); move the folder away or choose another "
                         "--output", source=str(path)) from None
    before = data.get("options") if isinstance(data, dict) else None
    if not isinstance(before, dict):
        raise InputError("expected an object with 'options'", source=str(path),
                         field="options")
    for key in sorted(set(before) | set(options)):
        if before.get(key) != options.get(key):
            raise ConfigError(f"{folder} holds DTNUs made with other options ({key} "
                              f"{before.get(key)!r} there, {options.get(key)!r} here); "
                              "choose another --output or remove the folder",
                              field="--output", value=str(folder))
    return data


# -- labels --------------------------------------------------------------------------


#: What answered a solve (:func:`answered_by`).
ANSWERED_BY = ("strong_check", "rule_wait_search", "unit_wait_search", "none")
#: What ``stats.proof`` says when the unit-wait search's class is the one proven empty.
_UNIT_WAIT_PROOF = UNIT_WAITS.split(" (", 1)[0]


def _search_truth(stats: Mapping[str, Any], key: str) -> str:
    found = stats.get(key)
    return str(found.get("truth", "")) if isinstance(found, Mapping) else ""


def answered_by(status: str, stats: Mapping[str, Any]) -> str:
    """Which part of the solve gave ``status`` (one of :data:`ANSWERED_BY`).

    A strategy with ``strong_controllability == "strong"`` and no search node is
    the strong check's fixed schedule; one found while the unit-wait search (after a
    failed rule search, ``widened_search``, or in the rest of the limit of one cut
    short, ``unit_wait_search``) ended true is that search's; any other strategy is
    the rule-wait search's.  A ``not_controllable`` proof names its class in
    ``stats.proof``.
    """
    if status == DtnuStatus.CONTROLLABLE.value:
        if stats.get("strong_controllability") == "strong" and not stats.get("nodes"):
            return "strong_check"
        if "true" in (_search_truth(stats, "unit_wait_search"),
                      _search_truth(stats, "widened_search")):
            return "unit_wait_search"
        return "rule_wait_search"
    if status == DtnuStatus.NOT_CONTROLLABLE.value:
        proof = str(stats.get("proof", ""))
        return "unit_wait_search" if _UNIT_WAIT_PROOF in proof else "rule_wait_search"
    return "none"


def proof_class(result: Result) -> str:
    """What the verdict rests on, in one word group (docs/problems/dtnu.md):
    ``strong_schedule``, ``rtdc_strategy`` or ``rtdc_strategy_unit_waits`` for
    ``controllable``; ``no_rtdc_rule_waits`` or ``no_rtdc_unit_waits`` for
    ``not_controllable`` (no strategy of that class exists); ``budget``,
    ``validator_rejected`` or ``undecided_leaf`` for ``unknown``."""
    status = str(result.status)
    answered = answered_by(status, result.stats)
    if status == DtnuStatus.CONTROLLABLE.value:
        return {"strong_check": "strong_schedule",
                "unit_wait_search": "rtdc_strategy_unit_waits"}.get(answered, "rtdc_strategy")
    if status == DtnuStatus.NOT_CONTROLLABLE.value:
        return "no_rtdc_unit_waits" if answered == "unit_wait_search" else "no_rtdc_rule_waits"
    if (result.message or "").startswith("strategy rejected"):
        return "validator_rejected"
    return "undecided_leaf" if result.stats.get("complete") else "budget"


def _row(index: int, dtnu: DTNU, result: Result, stack: str, time_limit: float
         ) -> dict[str, Any]:
    stats = result.stats
    return {"index": index, "name": dtnu.name, "controllables": len(dtnu.controllables),
            "uncontrollables": len(dtnu.uncontrollables), "stack": stack,
            "time_limit": time_limit, "status": str(result.status),
            "proof_class": proof_class(result),
            "seconds": round(float(stats.get("total_seconds") or 0.0), 4),
            "nodes": stats.get("nodes", ""), "strategy_nodes": stats.get("strategy_nodes", ""),
            "validated_realizations": stats.get("validated_realizations", ""),
            "proof": str(stats.get("proof", "")).replace("\n", " "),
            "message": (result.message or "").replace("\n", " ")}


def _same_run(stack: str, time_limit: float) -> Callable[[dict[str, Any]], bool]:
    return lambda row: row["stack"] == stack and float(row["time_limit"]) == time_limit


def label(stack: Any, stack_name: str, dtnus: Sequence[DTNU], time_limit: float,
          folder: Path) -> list[dict[str, Any]]:
    """Solve every DTNU of ``dtnus`` not yet labelled in ``folder/labels.csv`` with
    ``stack`` and ``time_limit`` seconds each, a row per DTNU as it finishes; the rows
    of the CSV afterwards (``KeyboardInterrupt`` passes through, the rows stay)."""
    path = folder / LABELS_CSV
    previous = read_rows(path, LABEL_FIELDS)
    same = _same_run(stack_name, time_limit)
    done = {row["name"] for row in previous if same(row)}
    todo = [(i, d) for i, d in enumerate(dtnus) if d.name not in done]

    def solve(job: tuple[int, DTNU]) -> dict[str, Any]:
        index, dtnu = job
        return _row(index, dtnu, stack.solve(dtnu, Budget(time_limit=time_limit)),
                    stack_name, time_limit)

    return run_into_csv(None, solve, todo, path, LABEL_FIELDS, previous=previous,
                        label=f"labelling with {stack_name}",
                        describe=lambda row: f"{row['name']}: {row['status']}")


def label_summary(rows: Sequence[dict[str, Any]], stack: str, time_limit: float,
                  count: int) -> dict[str, Any]:
    """``labels.json``: the rows of this stack and time limit, counted by status and
    by proof class."""
    mine = sorted((r for r in rows if _same_run(stack, time_limit)(r)),
                  key=lambda r: int(r["index"]))
    return {"stack": stack, "time_limit": time_limit, "dtnus": count, "labelled": len(mine),
            "status": dict(Counter(r["status"] for r in mine)),
            "proof_class": dict(Counter(r["proof_class"] for r in mine)),
            "labels": [{"index": int(r["index"]), "name": r["name"], "status": r["status"],
                        "proof_class": r["proof_class"], "seconds": float(r["seconds"])}
                       for r in mine]}
