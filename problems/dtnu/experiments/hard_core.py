"""Which part of an R-TDC solve gave its answer, and the "hard core" of a benchmark
(thesis §6.2.2-§6.2.3, §6.2.6): the instances the strong check did not settle.

A ``dtnu/ts`` solve runs, in order, the exact strong-controllability check (one
fixed schedule for every realization), the tree search with the periods of the
wait rules, and the tree search with waits of at most one time unit (within the
rest of the time when the first search is cut short, ``stats.unit_wait_search``,
or after it proves that no strategy of its class exists, ``stats.widened_search``).
On the thesis' benchmarks most instances are strongly controllable, so a decided
count over all of them mostly measures the strong check; the columns
``answered_by`` and ``proof`` of every row, and the block of
:func:`hard_core_lines`, say what the searches did on the others.

``answered_by`` is read from the Result's stats
(:func:`~maneuver.problems.dtnu.dynamic_only.answered_by`, which also names the
labels of ``maneuver generate dtnu --label``):

- ``strong_check``: a strategy that is one fixed schedule, found before any node;
- ``rule_wait_search`` / ``unit_wait_search``: the search whose outcome the status
  rests on (for ``not_controllable``: the class ``stats.proof`` speaks of);
- ``none``: nothing answered (time-out, a leaf left undecided, a strategy the
  validator rejected, a crash).

Rows read back from a CSV written without these columns hold them empty: the block
leaves them out and says how many.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from maneuver.problems.dtnu.dynamic_only import ANSWERED_BY, answered_by
from maneuver.problems.dtnu.experiments.generated_benchmarks import is_dynamic
from maneuver.problems.dtnu.status import DtnuStatus

__all__ = ["ANSWERED_BY", "HARD_CORE_FIELDS", "answered_by", "hard_core_cells",
           "hard_core_lines", "proof_label"]

#: The columns every row of ``dtnu.csv`` and ``dtnu-guided.csv`` ends with (a CSV
#: without them is still read by ``--resume``: its rows hold them empty).
HARD_CORE_FIELDS = ("answered_by", "proof")
_WIDTH = 40


def hard_core_cells(status: str, stats: Mapping[str, Any]) -> dict[str, str]:
    """The ``answered_by`` and ``proof`` cells of a row (``proof``: ``stats.proof`` of a
    ``not_controllable`` answer, on one line; empty otherwise)."""
    proof = str(stats.get("proof", "")) if status == DtnuStatus.NOT_CONTROLLABLE.value else ""
    return {"answered_by": answered_by(status, stats), "proof": proof.replace("\n", " ")}


def proof_label(proof: str) -> str:
    """A short name of a ``proof`` cell for the report (the CSV holds the words)."""
    if not proof:
        return "no proof text"
    unit = re.search(r"at most one time unit \(([^)]*)\)", proof)
    label = (f"no R-TDC strategy with waits of at most one time unit (= {unit[1]})" if unit
             else "no R-TDC strategy with the rule waits" if "no R-TDC strategy" in proof
             else proof[:60])
    if "not strongly controllable either" in proof:
        label += ", not strongly controllable either"
    return label


def _settled_by_strong_check(rows: Iterable[Mapping[str, Any]]) -> set[int]:
    return {int(r["instance"]) for r in rows if r.get("answered_by") == "strong_check"}


def _stack_line(stack: str, rows: Sequence[Mapping[str, Any]]) -> list[str]:
    """One stack's counts on the hard core, then what answered and which proofs."""
    status = Counter(str(r["status"]) for r in rows)
    strategies = Counter(str(r.get("answered_by") or "") for r in rows
                         if r["status"] == DtnuStatus.CONTROLLABLE.value)
    proofs = Counter(str(r.get("proof") or "") for r in rows
                     if r["status"] == DtnuStatus.NOT_CONTROLLABLE.value)
    open_ = sum(n for s, n in status.items()
                if s not in (DtnuStatus.CONTROLLABLE.value, DtnuStatus.NOT_CONTROLLABLE.value,
                             "error"))
    lines = [f"{stack:<{_WIDTH}}{len(rows):>10}{sum(strategies.values()):>10}"
             f"{sum(proofs.values()):>11}{open_:>10}{status['error']:>7}"]
    if strategies:
        lines.append("    strategy by: " + ", ".join(
            f"{name or 'unrecorded'} {n}" for name, n in sorted(strategies.items())))
    for proof, n in sorted(proofs.items(), key=lambda item: (-item[1], item[0])):
        lines.append(f"    not R-TDC, {n}: {proof_label(proof)}")
    return lines


def hard_core_lines(name: str, by_stack: Mapping[str, Sequence[Mapping[str, Any]]]
                    ) -> list[str]:
    """The "hard core" block of one benchmark: for each stack, among the instances no
    row answered by the strong check, how many got a (validated) strategy, how many
    were proven not R-TDC and by which proof, how many remain open (time-out,
    undecided), how many crashed; the four add up to the instances of the block."""
    rows = [r for members in by_stack.values() for r in members]
    recorded = [r for r in rows if r.get("answered_by")]
    settled = _settled_by_strong_check(recorded)
    instances = {int(r["instance"]) for r in rows}
    core = instances - settled
    of = (f"every one of the {len(core)} instances was proven not strongly controllable "
          "when drawn" if is_dynamic(name) else
          f"{len(core)} of the {len(instances)} instances: those no row answered by the "
          "strong check")
    lines = [f"hard core of {name}: {of}",
             f"{'stack':<{_WIDTH}}{'instances':>10}{'strategy':>10}{'not R-TDC':>11}"
             f"{'open':>10}{'error':>7}"]
    for stack, members in by_stack.items():
        mine = [r for r in members if r.get("answered_by") and int(r["instance"]) in core]
        lines.extend(_stack_line(stack, mine))
    lines.append("  strategy: found and validated; not R-TDC: proven, by the class each "
                 "proof names (the CSV's proof column holds its words); open: time-out or "
                 "undecided")
    missing = len(rows) - len(recorded)
    if missing:
        lines.append(f"  {missing} row(s) without answered_by (read from a CSV lacking "
                     "the column) are left out")
    return lines
