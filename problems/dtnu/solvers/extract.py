"""The R-TDC strategy as a :class:`StrategyNode` tree (thesis Definition 4, §6.2.2.1).

The strategy is the subtree of the search tree obtained by selecting, from the root,
the true child of every d-OR and w-OR node and every child of each AND node.  A run
of d-OR choices that schedule controllables at the same time ``t`` becomes the
schedule ``E`` of one strategy node; the chosen WAIT and reactive strategy give its
wait ``[t, t + Δ)`` and reactions ``R``; each outcome ``Λ`` of the AND node is a child.
"""

from __future__ import annotations

from maneuver.problems.dtnu.solvers.state import CompiledDtnu, DtnuState
from maneuver.problems.dtnu.solvers.tree_search import DTNU_NODE, LeafPayload, RtdcNode
from maneuver.problems.dtnu.strategies.tree import StrategyNode
from maneuver.search.and_or import Kind, SearchRecord, Truth

Record = SearchRecord[RtdcNode]


def extract_strategy(root: Record, compiled: CompiledDtnu) -> StrategyNode:
    """The strategy proved by a true root record.

    Outcomes that reach the same settled search state (a transposition) share one
    sub-strategy object, so the strategy is a DAG as small as the proof: expanding
    it into a tree can be exponential (the perroquet maneuver with 20 pairs has
    millions of root-to-leaf paths but a few hundred distinct nodes).
    """
    if root.resolved().truth is not Truth.TRUE:
        raise ValueError("no strategy: the root is not true")
    return _from_dtnu(root, [], compiled, {})


def _from_dtnu(record: Record, schedule: list[int], compiled: CompiledDtnu,
               shared: dict[tuple[int, tuple[int, ...]], StrategyNode]) -> StrategyNode:
    proof = record.resolved()
    key = (id(proof), tuple(schedule))
    found = shared.get(key)
    if found is None:
        found = shared[key] = _build(proof, schedule, compiled, shared)
    return found


def _build(proof: Record, schedule: list[int], compiled: CompiledDtnu,
           shared: dict[tuple[int, tuple[int, ...]], StrategyNode]) -> StrategyNode:
    names, to_time = compiled.names, compiled.to_time
    state = proof.node.state
    if proof.kind is Kind.LEAF:
        payload = proof.payload
        assert isinstance(payload, LeafPayload)
        return _leaf(state, schedule, payload, compiled)
    d_or = proof.witnesses[0].resolved()
    chosen = d_or.witnesses[0]
    if chosen.node.label == DTNU_NODE:
        assert chosen.node.scheduled is not None
        return _from_dtnu(chosen, [*schedule, chosen.node.scheduled], compiled, shared)
    wait = chosen.resolved()
    w_or = wait.witnesses[0].resolved()
    and_node = w_or.witnesses[0].resolved()
    node = and_node.node
    children: dict[frozenset[str], StrategyNode] = {}
    for child in and_node.witnesses:
        assert child.node.occurred is not None
        key = frozenset(names[u] for u in child.node.occurred)
        children[key] = _from_dtnu(child, [], compiled, shared)
    return StrategyNode(
        start=to_time(state.time),
        schedule=tuple(names[a] for a in schedule),
        end=to_time(state.time + node.duration),
        reactions={names[u]: tuple(names[a] for a in phis)
                   for u, phis in node.reactions.items() if phis},
        children=children,
    )


def _leaf(state: DtnuState, schedule: list[int], payload: LeafPayload,
          compiled: CompiledDtnu) -> StrategyNode:
    """A leaf; a "free" leaf (``C'`` empty) with uncontrollables still to occur ends
    with one wait long enough for all of them, so every leaf has them all occurred."""
    names, to_time = compiled.names, compiled.to_time
    start = to_time(state.time)
    done = tuple(names[a] for a in schedule)
    leaf_times = {names[a]: to_time(v) for a, v in sorted(payload.times.items())}
    if payload.kind == "dtn" or not state.waiting:
        return StrategyNode(start=start, schedule=done, leaf_schedule=leaf_times)
    windows = dict(state.activated)
    latest = state.time
    for u in state.waiting:
        last = windows[u][-1][1] if u in windows else (
            state.time + compiled.link_intervals[u][-1][1])
        latest = max(latest, last)
    if isinstance(latest, float):  # an unbounded link: nothing to wait for
        return StrategyNode(start=start, schedule=done, leaf_schedule=leaf_times)
    end = int(latest) + 1
    last = StrategyNode(start=to_time(end), leaf_schedule={})
    return StrategyNode(start=start, schedule=done + tuple(leaf_times), end=to_time(end),
                        children={frozenset(names[u] for u in state.waiting): last})
