"""The R-TDC strategy tree (thesis Definition 4) and its plain-data form.

A node ``N_i = (N_j, O_ji, E_i, <s_i, e_i, R_i>)``: at time ``start`` (``s_i``) the
agent schedules the controllables ``schedule`` (``E_i``), then waits
uninterruptibly until ``end`` (``e_i``); while it waits, whenever an uncontrollable
``u`` of ``reactions`` occurs it immediately schedules ``reactions[u]`` (``R_i``).
At ``end`` the set of uncontrollables that occurred during the wait selects the
child (``children``, keyed by that set: the ``O`` of each child).  A leaf has no
wait: every uncontrollable has occurred and ``leaf_schedule`` gives the absolute
time of every controllable still unscheduled (the DTN leaf of §6.2.2.1), possibly
empty.

Time conventions (shared by the search and the executor): a wait covers the
half-open interval ``[start, end)``; an uncontrollable occurring at exactly
``end`` belongs to the next node.  Every child ``start`` equals its parent's
``end``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from maneuver.plugins.backends.temporal.time_values import Time, time_to_json, to_time


@dataclass
class StrategyNode:
    """One node of an R-TDC strategy."""

    start: Time
    schedule: tuple[str, ...] = ()
    end: Time | None = None
    reactions: dict[str, tuple[str, ...]] = field(default_factory=dict)
    children: dict[frozenset[str], StrategyNode] = field(default_factory=dict)
    leaf_schedule: dict[str, Time] | None = None

    @property
    def is_leaf(self) -> bool:
        """A leaf schedules what remains at fixed times and waits no more."""
        return self.end is None

    def distinct_nodes(self) -> list[StrategyNode]:
        """Every distinct node, root first (a node shared by several parents once)."""
        seen: dict[int, StrategyNode] = {}
        stack = [self]
        while stack:
            node = stack.pop()
            if id(node) in seen:
                continue
            seen[id(node)] = node
            stack.extend(reversed(list(node.children.values())))
        return list(seen.values())

    def count(self) -> int:
        """Distinct nodes in this strategy (shared sub-strategies counted once)."""
        return len(self.distinct_nodes())

    def to_json_dag(self) -> dict[str, Any]:
        """Compact plain data: ``{"root": 0, "nodes": [...]}``, children by node index.

        This is the form results carry: a shared sub-strategy is written once.
        """
        nodes = self.distinct_nodes()
        number = {id(node): i for i, node in enumerate(nodes)}
        rows = []
        for node in nodes:
            row = node._fields()
            if node.end is not None:
                row["children"] = [
                    {"occurred": sorted(key), "node": number[id(child)]}
                    for key, child in sorted(node.children.items(), key=lambda kv: sorted(kv[0]))
                ]
            rows.append(row)
        return {"root": 0, "nodes": rows}

    @classmethod
    def from_json_dag(cls, data: dict[str, Any]) -> StrategyNode:
        """Inverse of :meth:`to_json_dag`."""
        rows = data["nodes"]
        nodes = [cls._from_fields(row) for row in rows]
        for node, row in zip(nodes, rows, strict=True):
            if node.end is not None:
                node.children = {frozenset(item["occurred"]): nodes[item["node"]]
                                 for item in row.get("children", [])}
        return nodes[data.get("root", 0)]

    def _fields(self) -> dict[str, Any]:
        data: dict[str, Any] = {"start": time_to_json(self.start), "schedule": list(self.schedule)}
        if self.end is not None:
            data["end"] = time_to_json(self.end)
            data["reactions"] = {u: list(a) for u, a in sorted(self.reactions.items())}
        if self.leaf_schedule is not None:
            data["leaf_schedule"] = {a: time_to_json(t)
                                     for a, t in sorted(self.leaf_schedule.items())}
        return data

    @classmethod
    def _from_fields(cls, data: dict[str, Any]) -> StrategyNode:
        node = cls(start=to_time(data["start"]), schedule=tuple(data.get("schedule", ())))
        if "end" in data:
            node.end = to_time(data["end"])
            node.reactions = {u: tuple(a) for u, a in data.get("reactions", {}).items()}
        if data.get("leaf_schedule") is not None:
            node.leaf_schedule = {a: to_time(t) for a, t in data["leaf_schedule"].items()}
        return node

    def to_dict(self) -> dict[str, Any]:
        """Nested plain data (a tree: shared sub-strategies are repeated; small strategies
        and hand-written ones only — results use :meth:`to_json_dag`)."""
        data = self._fields()
        if self.end is not None:
            data["children"] = [
                {"occurred": sorted(key), "node": child.to_dict()}
                for key, child in sorted(self.children.items(), key=lambda kv: sorted(kv[0]))
            ]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> StrategyNode:
        """Inverse of :meth:`to_dict`."""
        node = cls._from_fields(data)
        if node.end is not None:
            node.children = {frozenset(item["occurred"]): cls.from_dict(item["node"])
                             for item in data.get("children", [])}
        return node
