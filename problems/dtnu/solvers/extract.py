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
    millions of root-to-leaf paths but a few hundred distinct nodes).  The proof is
    walked with a work list, not recursion: a strategy of unit waits is hundreds of
    waits deep.
    """
    if root.resolved().truth is not Truth.TRUE:
        raise ValueError("no strategy: the root is not true")
    shared: dict[tuple[int, tuple[int, ...]], StrategyNode] = {}
    pending: list[tuple[StrategyNode, Record]] = []
    first = _node_for(root, [], compiled, shared, pending)
    while pending:
        node, and_node = pending.pop()
        for child in and_node.witnesses:
            assert child.node.occurred is not None
            key = frozenset(compiled.names[u] for u in child.node.occurred)
            node.children[key] = _node_for(child, [], compiled, shared, pending)
    return first


def _node_for(record: Record, schedule: list[int], compiled: CompiledDtnu,
              shared: dict[tuple[int, tuple[int, ...]], StrategyNode],
              pending: list[tuple[StrategyNode, Record]]) -> StrategyNode:
    """The strategy node of a DTNU record reached after ``schedule`` at its time: the
    run of d-OR choices that schedule controllables is followed to the leaf or the
    chosen wait; a wait's node is returned with its children to fill (``pending``)."""
    names, to_time = compiled.names, compiled.to_time
    keys: list[tuple[int, tuple[int, ...]]] = []  # every step of the run shares the node
    while True:
        proof = record.resolved()
        key = (id(proof), tuple(schedule))
        found = shared.get(key)
        if found is not None:
            break
        keys.append(key)
        state = proof.node.state
        if proof.kind is Kind.LEAF:
            payload = proof.payload
            assert isinstance(payload, LeafPayload)
            found = _leaf(state, schedule, payload, compiled)
            break
        chosen = proof.witnesses[0].resolved().witnesses[0]
        if chosen.node.label != DTNU_NODE:
            and_node = chosen.resolved().witnesses[0].resolved().witnesses[0].resolved()
            found = StrategyNode(
                start=to_time(state.time),
                schedule=tuple(names[a] for a in schedule),
                end=to_time(state.time + and_node.node.duration),
                reactions={names[u]: tuple(names[a] for a in phis)
                           for u, phis in and_node.node.reactions.items() if phis},
            )
            pending.append((found, and_node))
            break
        assert chosen.node.scheduled is not None
        record, schedule = chosen, [*schedule, chosen.node.scheduled]
    for key in keys:
        shared[key] = found
    return found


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
